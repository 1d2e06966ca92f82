"""Fully periodic cells driven by a macroscopic velocity gradient (the control nodes):
pure melt gives the melt's law exactly; a dilute non-rotating disk gives the 2D
Einstein coefficient and its torque."""

import numpy as np
import pytest

from micro.geometry import Fibre, PeriodicCell
from micro.melt import Cross, Newtonian
from micro.mesh import MeshSpec, mesh_cell
from micro.fibre_flow import FibreFlowSolver


@pytest.fixture(scope="module")
def melt_cell():
    return mesh_cell(PeriodicCell(2.0, 1.0, ()), MeshSpec(h_max=0.2, h_min=0.2))


@pytest.mark.parametrize("law", [Newtonian(421.0), Cross(eta_0=421.0, lam=3.87e-4, m=0.7)], ids=["newtonian", "cross"])
@pytest.mark.parametrize("rate", [1e-3, 10.0, 2500.0])
def test_pure_melt_gives_the_melt_viscosity(melt_cell, law, rate):
    s = FibreFlowSolver(melt_cell, law)
    s.solve(np.zeros((0, 2)), G=[[0.0, rate], [0.0, 0.0]])
    S = s.macro_stress()
    assert S[0, 1] / rate == pytest.approx(float(law.viscosity(rate)), rel=1e-9)
    assert S[1, 0] == pytest.approx(S[0, 1], rel=1e-9)
    s.solve(np.zeros((0, 2)), G=[[rate, 0.0], [0.0, -rate]])  # planar extension
    S = s.macro_stress()
    assert (S[0, 0] - S[1, 1]) / rate == pytest.approx(float(law.planar_extensional_viscosity(rate)), rel=1e-9)
    s.destroy()


def test_dilute_non_rotating_disk():
    """Σ_xy = η(1 + 3φ), Σ_yx = η(1 + φ) as φ → 0: the symmetric part 1 + 2φ (the 2D
    Einstein coefficient of a rigid disk) plus the torque 2φ of a disk held against
    rotation (Jeffery: T = 4πηa²·γ̇/2)."""
    c = PeriodicCell(1.0, 1.0, (Fibre(0.5, 0.5, 0.1),))
    s = FibreFlowSolver(mesh_cell(c, MeshSpec(h_max=0.02, h_min=0.005)), Newtonian(1.0))
    s.solve(np.zeros((1, 2)), G=[[0.0, 1.0], [0.0, 0.0]])
    S, phi = s.macro_stress(), c.volume_fraction
    assert (S[0, 1] - 1.0) / phi == pytest.approx(3.0, rel=0.01)
    assert (S[1, 0] - 1.0) / phi == pytest.approx(1.0, rel=0.03)
    F = s.forces()["total"]
    # no net force without a pressure gradient (round-off of the torque's size)
    np.testing.assert_allclose(F[:, :2], 0.0, atol=1e-8 * abs(F[0, 2]) / 0.05)
    # the torque that holds it: −4πηa²·γ̇/2 (isolated disk), in µN·µm per µm (η = 1 Pa·s, a = 0.05 µm)
    assert F[0, 2] == pytest.approx(-2 * np.pi * 0.05**2 * 1e-6, rel=0.03)
    s.destroy()


def test_gradient_needs_a_periodic_side():
    c = PeriodicCell(2.0, 1.0, (), periodic=(True, False))
    s = FibreFlowSolver(mesh_cell(c, MeshSpec(h_max=0.25, h_min=0.25)), Newtonian(1.0))
    with pytest.raises(ValueError, match="periodic in y"):
        s.solve(np.zeros((0, 2)), G=[[0.0, 1.0], [0.0, 0.0]])
    s.destroy()


def test_dilute_torque_free_disk_spins_with_the_vorticity():
    """A free disk in simple shear turns at ω = −γ̇/2 (Jeffery) and adds only its
    stresslet: Σ symmetric, (Σ_xy − η)/(ηφ) → 2, the 2D Einstein coefficient."""
    c = PeriodicCell(1.0, 1.0, (Fibre(0.5, 0.5, 0.1),))
    s = FibreFlowSolver(mesh_cell(c, MeshSpec(h_max=0.02, h_min=0.005)), Newtonian(1.0))
    G = [[0.0, 1.0], [0.0, 0.0]]
    U, _ = s.solve_loads(np.zeros((1, 3)), free=[(0, 2)], F_ext=np.zeros((1, 3)), G=G)
    assert U[0, 2] == pytest.approx(-0.5, rel=0.01)
    held = 2 * np.pi * 0.05**2 * 1e-6  # the torque that would hold it (µN·µm per µm)
    assert abs(s.forces()["total"][0, 2]) < 1e-6 * held
    S, phi = s.macro_stress(), c.volume_fraction
    assert S[0, 1] == pytest.approx(S[1, 0], rel=1e-6)
    assert (S[0, 1] - 1.0) / phi == pytest.approx(2.0, rel=0.02)
    s.destroy()


# --- where the cell's origin is put must not matter ------------------------------------
# A fibre that crosses a periodic side appears as images shifted by s = (i Lx, j Ly); in
# a macroscopic gradient Ḡ an image moves with U + Ḡ·s. The same lattice with its origin
# moved (so that other fibres cross the sides) is the same material: the same Σ to the
# mesh's discretisation error (≈ 5e-5 here; the images moving with U alone gave factors
# of several, a torque-free disk spinning the wrong way and an asymmetric Σ).

def _shifted(cell, dx, dy):
    return PeriodicCell(cell.Lx, cell.Ly, tuple(Fibre((f.x - dx) % cell.Lx, (f.y - dy) % cell.Ly, f.d)
                                                for f in cell.fibres), clearance=cell.clearance)


def _random_packing():
    rng = np.random.default_rng(3)
    fib = []
    while len(fib) < 6:
        x, y, d = rng.uniform(0, 2), rng.uniform(0, 2), rng.uniform(0.4, 0.6)
        if all(np.hypot(f.x + sx - x, f.y + sy - y) >= 0.5 * (f.d + d) + 0.05
               for f in fib for sx in (-2, 0, 2) for sy in (-2, 0, 2)):
            fib.append(Fibre(x, y, d))
    return PeriodicCell(2.0, 2.0, tuple(fib))


_H = np.sqrt(3.0)
_LATTICES = {
    "square": (PeriodicCell(1.0, 1.0, (Fibre(0.5, 0.5, 0.6),)), [(0.45, 0.3)]),
    "hexagonal": (PeriodicCell(1.0, _H, (Fibre(0.25, 0.25 * _H, 0.7), Fibre(0.75, 0.75 * _H, 0.7))),
                  [(0.3, 0.1), (0.0, 0.5)]),
    "random": (_random_packing(), [(0.7, 1.1)]),
}
_FLOWS = {"shear": [[0.0, 1.0], [0.0, 0.0]], "planar extension": [[1.0, 0.0], [0.0, -1.0]]}


def _effective_stress(cell, G, torque_free):
    """Σ of a force-free packing (fibre 0 carried on the affine flow at its centre, which
    fixes the free translation; the others force-free), rotation prevented or free."""
    s = FibreFlowSolver(mesh_cell(cell, MeshSpec(h_max=0.06, h_min=0.02)), Newtonian(1.0))
    n = len(cell.fibres)
    G = np.asarray(G, dtype=float)
    U0 = np.zeros((n, 3))
    U0[0, :2] = G @ np.array([cell.fibres[0].x, cell.fibres[0].y])
    free = [(k, d) for k in range(1, n) for d in (0, 1)] + ([(k, 2) for k in range(n)] if torque_free else [])
    U, _ = s.solve_loads(U0, free=free, F_ext=np.zeros((n, 3)), G=G)
    S = s.macro_stress()
    s.destroy()
    return S, U


@pytest.mark.parametrize("torque_free", [False, True], ids=["rotation-prevented", "torque-free"])
@pytest.mark.parametrize("flow", list(_FLOWS))
@pytest.mark.parametrize("lattice", list(_LATTICES))
def test_effective_stress_does_not_depend_on_the_origin(lattice, flow, torque_free):
    cell, shifts = _LATTICES[lattice]
    S0, U0 = _effective_stress(cell, _FLOWS[flow], torque_free)
    scale = np.abs(S0).max()
    for dx, dy in shifts:
        moved = _shifted(cell, dx, dy)
        assert any(len(moved.images(k)) > 1 for k in range(len(moved.fibres)))  # a fibre crosses a side
        S1, U1 = _effective_stress(moved, _FLOWS[flow], torque_free)
        np.testing.assert_allclose(S1, S0, atol=1e-3 * scale)
        assert np.trace(S1) == pytest.approx(0.0, abs=1e-12 * scale)  # deviatoric (periodic on all sides)
        if torque_free:  # every fibre turns alike wherever it sits (rates scaled by the flow's, 1/s)
            np.testing.assert_allclose(U1[:, 2], U0[:, 2], atol=1e-3 * np.abs(_FLOWS[flow]).max())
            assert S1[0, 1] == pytest.approx(S1[1, 0], rel=1e-9)  # torque-free fibres: Σ symmetric


def test_torque_free_disk_crossing_a_corner_spins_with_the_vorticity():
    """The dilute free disk of the test above, its centre now near a corner so that
    four images make its surface: still ω = −γ̇/2 and Σ symmetric."""
    c = PeriodicCell(1.0, 1.0, (Fibre(0.02, 0.97, 0.2),))
    assert len(c.images(0)) == 4
    s = FibreFlowSolver(mesh_cell(c, MeshSpec(h_max=0.02, h_min=0.005)), Newtonian(1.0))
    U, _ = s.solve_loads(np.zeros((1, 3)), free=[(0, 2)], F_ext=np.zeros((1, 3)), G=[[0.0, 1.0], [0.0, 0.0]])
    assert U[0, 2] == pytest.approx(-0.5, rel=0.01)
    S = s.macro_stress()
    assert S[0, 1] == pytest.approx(S[1, 0], rel=1e-6)
    s.destroy()
