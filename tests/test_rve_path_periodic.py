"""The periodic loading along the strain path (issue 15 item 1, "the fully periodic mode
too"): the cell periodic in x and y on a lattice that shears with the flow, (Lx, 0) and
(s, Ly) with the Lees–Edwards offset s = s₀ + γ Ly. Its pieces: the Lees–Edwards cell
(micro.geometry.PeriodicCell(offset=...), its mesh and periodic partners), the mesh
motion with the lattice's shear (micro.ale.RigidFibreMotion.displacement(shear=...)),
the remesh onto the sheared lattice (micro.rve_path_mesh.PathMeshes.remesh), and the path
itself (RVEPath with loading="periodic": quasi-steady melt, the paper's elastic-plastic
springs anchored in the affine frame, contact on the lattice).
"""

import numpy as np
import pytest

from micro.fe import MPI

from micro.ale import RigidFibreMotion  # noqa: E402
from micro.errors import InputError  # noqa: E402
from micro.fibre_flow import FibreFlowSolver  # noqa: E402
from micro.geometry import Fibre, GeometryError, PeriodicCell  # noqa: E402
from micro.melt import Newtonian  # noqa: E402
from micro.mesh import MeshSpec, mesh_cell  # noqa: E402
from micro.packing import nna_packing  # noqa: E402
from micro.rve import RVEModel  # noqa: E402
from micro.rve_path import ClearanceError, RVEPath  # noqa: E402
from micro.rve_setup import RVESetup  # noqa: E402

from conftest import mpi_jsons  # noqa: E402

LAW = Newtonian(421.0)
SPEC = MeshSpec(h_max=0.4, h_min=0.05, gap_elements=1.0)
G = np.array([[0.0, 1.0], [0.0, 0.0]])


def small_cell():
    """3 fibres in a 12 µm periodic cell, the narrowest gap 0.096 µm."""
    return nna_packing(Lx=12.0, Ly=12.0, volume_fraction=0.4, periodic=(True, True), seed=2)


def test_a_lees_edwards_cell_is_checked():
    with pytest.raises(GeometryError, match="periodic in x and y"):
        PeriodicCell(10.0, 8.0, (), (True, False), offset=1.0)
    with pytest.raises(GeometryError, match="offset"):
        PeriodicCell(10.0, 8.0, (), (True, True), offset=10.0)
    c = PeriodicCell(10.0, 8.0, (Fibre(9.0, 7.0, 3.0),), (True, True), offset=2.5)
    # a point (x, y) has its image across the South side at (x − s, y − Ly) and across the
    # West side at (x − Lx, y): both intersect the cell here
    imgs = {(round(x, 9), round(y, 9)) for x, y, _, _ in c.images(0)}
    assert imgs == {(9.0, 7.0), (6.5, -1.0), (-1.0, 7.0)}, imgs


def test_a_lees_edwards_cell_meshes_and_a_pure_melt_shears_exactly():
    """No fibres: the melt's velocity is γ̇ y exactly, Σ_xy = η γ̇ (to round-off)."""
    cm = mesh_cell(PeriodicCell(10.0, 8.0, (), (True, True), offset=1.3), SPEC, comm=MPI.COMM_WORLD)
    s = FibreFlowSolver(cm, LAW)
    try:
        s.solve(np.zeros((0, 2)), G=G)
        S = s.macro_stress()
    finally:
        s.destroy()
    assert S[0, 1] == pytest.approx(421.0, rel=1e-10)


def test_the_sheared_mesh_and_a_fresh_lees_edwards_mesh_give_the_same_flow():
    """Two fibres moved with the affine shear γ = 0.1 on a mesh of the rectangular lattice
    (the lattice sheared by the mesh motion) and meshed anew on the Lees–Edwards lattice
    of offset γ Ly: the forces agree to the mesh error (measured 1.7e-4 relative), Σ_xy to
    6e-6."""
    Lx, Ly, g = 10.0, 8.0, 0.1
    F0 = [(2.0, 2.0), (6.5, 5.5)]
    U = np.array([[y, 0.0] for _, y in F0])  # the affine velocity at γ̇ = 1 1/s
    cell0 = PeriodicCell(Lx, Ly, tuple(Fibre(x, y, 3.0) for x, y in F0), (True, True))
    cm0 = mesh_cell(cell0, SPEC, comm=MPI.COMM_WORLD)
    sa = FibreFlowSolver(cm0, LAW)
    mo = RigidFibreMotion(cm0, min_area_ratio=0.1)
    shift = np.array([[g * y, 0.0] for _, y in F0])
    try:
        mo.move_to(shift, mo.displacement(shift, shear=g))
        sa.geometry_changed()
        sa.solve(U, G=G)
        fa, Sa = sa.forces()["total"][:, :2], sa.macro_stress()
    finally:
        mo.destroy()
        sa.destroy()
    cle = PeriodicCell(Lx, Ly, tuple(Fibre((x + g * y) % Lx, y, 3.0) for x, y in F0), (True, True), offset=g * Ly)
    sb = FibreFlowSolver(mesh_cell(cle, SPEC, comm=MPI.COMM_WORLD), LAW)
    try:
        sb.solve(U, G=G)
        fb, Sb = sb.forces()["total"][:, :2], sb.macro_stress()
    finally:
        sb.destroy()
    assert np.abs(fa - fb).max() <= 1e-3 * np.abs(fb).max()
    assert Sa[0, 1] == pytest.approx(Sb[0, 1], rel=1e-4)
    with pytest.raises(ValueError, match="periodic in x and y"):
        cm = mesh_cell(PeriodicCell(Lx, Ly, cell0.fibres, (True, False)), SPEC, comm=MPI.COMM_SELF)
        m = RigidFibreMotion(cm)
        try:
            m.displacement(np.zeros((2, 2)), shear=0.1)
        finally:
            m.destroy()


def _path(st, rate=0.1, **kw):
    m = RVEPath(st, law=LAW, mesh="coarse", **kw)
    try:
        return m.path(rate, show_progress=False), m.X0.copy()
    finally:
        m.close()


def test_the_periodic_path_on_a_vanishing_strain_is_the_fixed_packing():
    """Over a strain of 1e-6 the path's τ, f_move and fibre velocities are the fixed
    periodic packing's (the same basis on the same mesh; the path's springs with a tiny
    δ_s, the rigid-plastic limit, against the fixed packing's rigid-plastic floating
    springs: the fixed-anchor problem with R's null space is the same problem)."""
    st = RVESetup(cell=small_cell(), loading="periodic", F_s=0.01, strain=1e-6, spring_travel=1e-12)
    p, _ = _path(st, min_steps=1, max_steps=1)
    r = RVEModel(st, law=LAW, mesh="coarse").run([0.1], show_progress=False)
    # (the springs' step stiffness F_s/δ_s Δt is large but finite: measured 1.3e-8 off)
    assert p["end"]["tau"] == pytest.approx(float(r.tau_RVE[0]), rel=1e-6)
    assert p["end"]["f_move"] == r.f_move[0]
    np.testing.assert_allclose(p["end"]["U"], r.U[0], rtol=0, atol=1e-6 * np.abs(r.U[0]).max())


def test_a_newtonian_periodic_path_sheared_forward_and_back_returns_the_packing():
    """Stokes reversibility on the sheared lattice: no springs, forward to 2 % and back;
    the fibres return (common translation aside: the periodic cell's is free) within
    the step error, which falls with the step (AB2)."""
    st = RVESetup(cell=small_cell(), loading="periodic", springs=False, strain=0.02)
    err = {}
    for n in (5, 10):
        m = RVEPath(st, law=LAW, mesh="coarse", min_steps=n, max_steps=n)
        try:
            fwd = m.path(0.1, show_progress=False)
            back = m.path(0.1, start=fwd["state"], reverse=True, show_progress=False)
        finally:
            m.close()
        assert fwd["state"]["offset"] == pytest.approx(0.02 * 12.0, rel=1e-12)
        assert back["state"]["offset"] == pytest.approx(0.0, abs=1e-12)
        d = back["state"]["X"] - m.X0
        d -= d.mean(axis=0)
        err[n] = float(np.abs(d).max())
        travel = float(np.abs(fwd["state"]["X"] - m.X0).max())
    assert err[10] < 1e-2 * travel, err
    assert err[10] < 0.5 * err[5], err


def test_stiff_springs_move_the_periodic_packing_affinely_and_no_springs_not():
    """F_s → ∞: every fibre moves with the affine shear at its centre (a common
    translation aside); F_s = 0 and no springs: the force-free packing, which does not."""
    cell = nna_packing(Lx=12.0, Ly=12.0, volume_fraction=0.3, periodic=(True, True), seed=3)
    out = {}
    for name, st in (("stiff", RVESetup(cell=cell, loading="periodic", F_s=1e6, strain=0.02)),
                     ("free", RVESetup(cell=cell, loading="periodic", springs=False, strain=0.02))):
        p, X0 = _path(st)
        aff = X0.copy()
        aff[:, 0] += 0.02 * X0[:, 1]
        d = p["state"]["X"] - aff
        d -= d.mean(axis=0)
        out[name] = float(np.abs(d).max())
        assert np.all(p["steps"]["min_gap"] >= cell.clearance)
    assert out["stiff"] < 1e-6 * 0.02 * 12.0, out
    assert out["free"] > 1e-3, out


def test_a_remesh_onto_the_sheared_lattice_changes_little():
    """The path remeshed at every step (remesh_area_ratio 0.999: each mesh a Lees–Edwards
    cell of the moment's offset) against the path on one moving mesh: τ within 1 %."""
    st = RVESetup(cell=small_cell(), loading="periodic", F_s=0.01, strain=0.02)
    one, _ = _path(st, min_steps=4, max_steps=4)
    many, _ = _path(st, min_steps=4, max_steps=4, remesh_area_ratio=0.999, min_area_ratio=0.5)
    assert one["remeshes"] == 0 and many["remeshes"] == 3
    np.testing.assert_allclose(many["steps"]["tau_RVE"], one["steps"]["tau_RVE"], rtol=1e-2)


def test_the_periodic_path_refuses_memory():
    st = RVESetup(cell=small_cell(), loading="periodic")
    with pytest.raises(InputError, match="periodic"):
        RVEPath(st, law="maxwell", memory=True)


@pytest.mark.long
def test_contact_on_the_lattice_holds_the_pairs_and_tau_does_not_depend_on_the_cut():
    """A 40 µm periodic packing at 0.01 1/s, where without contact a pair closes below d_cl
    (test below): with contact it reaches 5 %, every gap ≥ d_cl. The same packing cut
    3 µm lower (the same lattice, another unit cell) puts a touching pair across the
    South/North faces: τ_contact, the contact's force times the lattice's jump, then
    carries most of τ, and τ is the same as on the first cut (measured within 3.2e-3;
    the meshes differ); with the opposite sign it would be off by twice τ_contact."""
    a_cell = nna_packing(Lx=40.0, Ly=40.0, volume_fraction=0.6, periodic=(True, True), seed=0)
    b_cell = PeriodicCell(a_cell.Lx, a_cell.Ly, tuple(Fibre(f.x, (f.y - 3.0) % a_cell.Ly, f.d) for f in a_cell.fibres),
                          (True, True), a_cell.clearance)
    out = {}
    for name, cell in (("a", a_cell), ("b", b_cell)):
        p, _ = _path(RVESetup(cell=cell, loading="periodic"), rate=0.01, contact=True)
        out[name] = p["steps"]
        assert np.all(p["steps"]["min_gap"] >= cell.clearance * (1 - 1e-6))
        assert p["steps"]["n_contacts"].max() >= 1
    a, b = out["a"], out["b"]
    assert np.abs(a["tau_contact"]).max() <= 1e-9 * a["tau_RVE"].max()  # no touching pair across the faces
    assert b["tau_contact"][-1] > 0.5 * b["tau_RVE"][-1]
    np.testing.assert_allclose(b["tau_RVE"], a["tau_RVE"], rtol=1e-2)


def test_a_closing_gap_without_contact_is_a_clear_error():
    st = RVESetup(cell=nna_packing(Lx=20.0, Ly=20.0, volume_fraction=0.5, periodic=(True, True), seed=2),
                  loading="periodic", F_s=1e6)
    with pytest.raises(ClearanceError, match="contact=True"):
        _path(st)
    with pytest.raises(ClearanceError, match="contact=True"):  # the 40 µm packing of the test above
        _path(RVESetup(cell=nna_packing(Lx=40.0, Ly=40.0, volume_fraction=0.6, periodic=(True, True), seed=0),
                       loading="periodic"), rate=0.01)


_MPI_CODE = """
import json
from micro.fe import MPI
from micro.melt import Newtonian
from micro.packing import nna_packing
from micro.rve_path import RVEPath
from micro.rve_setup import RVESetup
cell = nna_packing(Lx=12.0, Ly=12.0, volume_fraction=0.4, periodic=(True, True), seed=2)
st = RVESetup(cell=cell, loading="periodic", F_s=0.01, strain=0.02)
m = RVEPath(st, law=Newtonian(421.0), mesh="coarse", min_steps=4, max_steps=4, remesh_area_ratio=0.9,
            comm=MPI.COMM_WORLD)
p = m.path(0.1, show_progress=False)
m.close()
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps(dict(tau=p["steps"]["tau_RVE"].tolist(), X=p["state"]["X"].tolist(), remeshes=p["remeshes"])))
"""


def test_one_and_two_ranks_give_the_same_periodic_path(mpiexec):
    one, two = mpi_jsons(mpiexec, _MPI_CODE).values()
    assert one["remeshes"] == two["remeshes"]
    np.testing.assert_allclose(two["tau"], one["tau"], rtol=1e-6)
    np.testing.assert_allclose(two["X"], one["X"], rtol=0, atol=1e-9 * 12.0)
