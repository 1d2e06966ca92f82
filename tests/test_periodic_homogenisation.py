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
    np.testing.assert_allclose(F[:, :2], 0.0, atol=1e-12)  # no net force without a pressure gradient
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
    assert abs(s.forces()["total"][0, 2]) < 1e-10
    S, phi = s.macro_stress(), c.volume_fraction
    assert S[0, 1] == pytest.approx(S[1, 0], rel=1e-6)
    assert (S[0, 1] - 1.0) / phi == pytest.approx(2.0, rel=0.02)
    s.destroy()
