"""The RVE along its strain path (micro.rve_path): Stokes reversibility and the step's
order, the fixed-packing limits, the spring limits, clearance and force balance on every
step, the same path on 1 and 2 ranks, the record, bad input. Coarse mesh, small strains."""

import math

import numpy as np
import pytest

from micro.errors import InputError
from micro.fe import MPI
from micro.geometry import PeriodicCell
from micro.melt import Newtonian
from micro.rve import RVEModel
from micro.rve_path import ClearanceError, RVEPath, RVEPathResult
from micro.rve_setup import RVESetup, rve_cell
from micro.table import RheologyTable

from conftest import mpi_jsons

COMM = MPI.COMM_WORLD
NEWT = Newtonian(421.0)


@pytest.fixture(scope="module")
def newt():
    m = RVEPath(RVESetup(seed=0, springs=False), law=NEWT, mesh="coarse", gap_fraction=0.99, comm=COMM)
    yield m
    m.close()


def _fixed_steps(m, n):
    m.min_steps = m.max_steps = n


def test_rigid_fibre_motion_translates_the_fibres_and_keeps_the_sides_straight(newt):
    """Every fibre surface node moves with its fibre; the South and North side nodes
    keep their y exactly (x free); the reference comes back exactly."""
    m = newt._first_mesh()
    mo, cm = m.motion, m.cm
    rng = np.random.default_rng(1)
    shift = 0.003 * rng.standard_normal(newt.X0.shape)  # µm: well inside the narrowest gaps (0.02 µm)
    x0 = mo.x_ref[:, :2]
    side = (np.abs(x0[:, 1]) < 1e-9) | (np.abs(x0[:, 1] - newt.setup.cell.Ly) < 1e-9)
    try:
        mo.move_to(shift)
        x = cm.mesh.geometry.x[:, :2]
        assert side.any() and np.all(x[side, 1] == x0[side, 1])
        assert np.abs(x[side, 0] - x0[side, 0]).max() > 0  # the side nodes slide along the sides
        for k, f in enumerate(newt.setup.cell.fibres):  # surface nodes: on the translated circle
            c = newt.X0[k] + shift[k]
            dx = x0[:, 0] - newt.X0[k, 0]
            dx -= newt.setup.cell.Lx * np.round(dx / newt.setup.cell.Lx)
            on = np.abs(np.hypot(dx, x0[:, 1] - newt.X0[k, 1]) - f.r) < 1e-9
            np.testing.assert_allclose(x[on] - x0[on], np.broadcast_to(shift[k], (on.sum(), 2)), atol=1e-12)
        lo, hi = mo.area_ratio
        assert 0.2 < lo <= 1.0 <= hi < 5.0
    finally:
        mo.restore()
    assert np.array_equal(cm.mesh.geometry.x, mo.x_ref)
    del c


def test_stokes_reversibility_at_second_order(newt):
    """Newtonian melt, no springs: sheared to γ and back, every fibre returns to its
    start within the step error, which falls at the AB2 order."""
    errs, steps = [], (4, 8)
    X0 = newt.X0
    for n in steps:
        _fixed_steps(newt, n)
        fwd = newt.path(1.0, strain=2e-3, show_progress=False)
        back = newt.path(1.0, strain=2e-3, start=fwd["state"], reverse=True, show_progress=False)
        travel = np.abs(fwd["state"]["X"] - X0).max()
        assert travel > 1e-3  # the packing did move
        errs.append(np.abs(back["state"]["X"] - X0).max())
    order = math.log(errs[0] / errs[1]) / math.log(steps[1] / steps[0])
    assert errs[1] < 1e-2 * travel, f"return error {errs} µm for {steps} steps (travel {travel:.3g} µm)"
    assert order > 1.7, f"observed order {order:.2f} (return errors {errs} µm for {steps} steps each way)"


def test_small_strain_path_gives_the_fixed_packing_numbers():
    """At γ = 1e-6 the packing hardly moves: the path's end values are the fixed
    packing's, quasi-steady (rigid-plastic springs, the path's δ_s tiny) and transient (a
    Newtonian melt with elastic springs, the same steps)."""
    rates = [0.01, 100.0]
    st = RVESetup(seed=0, strain=1e-6, spring_travel=1e-12)
    path = RVEPath(st, law="maxwell", mesh="coarse", gap_fraction=0.99, min_steps=4, max_steps=4, comm=COMM)
    fixed = RVEModel(st, law="maxwell", mesh="coarse", comm=COMM)
    try:
        a = path.run(rates, show_progress=False).end
        b = fixed.run(rates, show_progress=False)
        np.testing.assert_array_equal(a.f_move, b.f_move)
        np.testing.assert_allclose(a.tau_RVE, b.tau_RVE, rtol=2e-3)
        np.testing.assert_allclose(a.tau_fric, b.tau_fric, rtol=2e-3, atol=2e-3 * b.tau_RVE.max())
        # transient: a Newtonian melt, the paper's elastic springs (δ_s scaled to the
        # strain: the North row travels 20 δ_s), 6 equal steps in both
        st2 = RVESetup(seed=0, strain=1e-6, spring_travel=2e-6)
        path.variant(spring_travel=2e-6)
        path.law = fixed.law = NEWT
        path.min_steps = path.max_steps = 6
        a = path.run(rates, show_progress=False).end
        fixed.setup = st2
        fixed._basis = None  # the law changed: a new basis on the same mesh
        b = fixed.run(rates, analysis="transient", n_steps=6, show_progress=False)
        np.testing.assert_array_equal(a.moved, b.moved)
        np.testing.assert_allclose(a.tau_RVE, b.tau_RVE, rtol=2e-3)
        # the transient sums Euler steps of the velocity, the path AB2 steps: the
        # displacements differ by O(Δt) where the velocity changes (stick → slip)
        np.testing.assert_allclose(a.displacement, b.displacement, rtol=0, atol=2e-2 * np.abs(b.displacement).max())
    finally:
        path.close()
        fixed.close()


def test_spring_limits(newt):
    """F_s huge: no free fibre moves (the elastic creep of a spring of stiffness F_s/δ_s
    only); F_s = 0 with springs on: the force-free packing, every fibre counted moved."""
    _fixed_steps(newt, 3)
    free = newt.setup.free
    try:
        newt.variant(springs=True, F_s=1e3)
        p = newt.path(1.0, strain=2e-3, show_progress=False)
        assert not p["end"]["mv"][free].any()
        # what the free fibres travel is their springs' stretch, force/(F_s/δ_s)
        creep = np.abs(p["state"]["X"][free] - newt.X0[free]).max()
        stiff = newt.setup.F_s / newt.setup.spring_travel
        assert creep <= 2.0 * np.abs(p["end"]["spring"][free]).max() / stiff
        assert creep < 1e-2 * newt.setup.spring_travel
        newt.variant(springs=True, F_s=0.0)
        p0 = newt.path(1.0, strain=2e-3, show_progress=False)
        newt.variant(springs=False, F_s=0.01)
        pf = newt.path(1.0, strain=2e-3, show_progress=False)
        np.testing.assert_array_equal(p0["state"]["X"], pf["state"]["X"])
        assert p0["end"]["f_move"] == 1.0
        melt = p0["end"]["force"][free, :2]
        assert np.abs(melt).max() < 1e-9 * np.abs(p0["end"]["force"]).max()
    finally:
        newt.variant(springs=False, F_s=0.01)


def test_clearance_and_force_balance_on_every_step(tmp_path):
    st = RVESetup(seed=0, strain=5e-3)
    m = RVEPath(st, law="maxwell", mesh="coarse", comm=COMM)
    try:
        res = m.run([0.1, 10.0], show_progress=False)
    finally:
        m.close()
    s = res.steps
    assert np.all(s["min_gap"] >= st.cell.clearance * (1 - 1e-6))
    assert np.all(s["balance"] <= 1e-8), f"force balance {s['balance'].max():.3g} of the forces"
    assert np.all(np.abs(s["spring_force"]) <= st.F_s * (1 + 1e-9))
    assert np.all(np.diff(s["f_move"][res.rate_index == 0]) >= 0)  # f_move counts fibres that ever slid
    last = [int(np.nonzero(res.rate_index == i)[0][-1]) for i in range(res.end.gamma_dot.size)]
    np.testing.assert_array_equal(s["D_p"][last], res.end.D_p)  # the drags per fibre at every step, the last
    np.testing.assert_array_equal(s["D_s"][last], res.end.D_s)  # step's those at 5 %
    # the record: saved, checked and read back; the end values make a table
    f = tmp_path / "path.h5"
    res.save(f)
    back = RVEPathResult.load(f, require_digest=True)
    np.testing.assert_array_equal(back.steps["positions"], s["positions"])
    assert back.end.analysis == "path"
    t = RheologyTable.from_results([back.end])
    assert t.provenance["runs"][0]["analysis"] == "path"


def test_a_gap_closing_below_the_clearance_names_the_pair():
    base = rve_cell(0)
    g = base.min_gap()[0]
    tight = PeriodicCell(base.Lx, base.Ly, base.fibres, base.periodic, clearance=0.999 * g)
    m = RVEPath(RVESetup(cell=tight, strain=0.05), law="maxwell", mesh="coarse", comm=COMM)
    try:
        with pytest.raises(ClearanceError, match=r"fibres? \d+ and .*strain γ = .*only with contact=True"):
            m.run([1.0], show_progress=False)
    finally:
        m.close()


_MPI_CODE = """
import json, sys
import numpy as np
from micro.fe import MPI
from micro.rve_path import RVEPath
from micro.rve_setup import RVESetup
m = RVEPath(RVESetup(seed=0, strain=2e-3), law="maxwell", mesh="coarse", min_steps=3, max_steps=3, gap_fraction=0.99)
p = m.path(1.0, show_progress=False)
m.close()
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"X": p["state"]["X"].tolist(), "tau": p["steps"]["tau_RVE"].tolist(),
                      "moved": p["state"]["moved"].tolist(), "P_min": p["steps"]["P_min"].tolist(),
                      "stats": p["steps"]["pressure_stats"].tolist()}))
"""


def test_one_and_two_ranks_give_the_same_path(mpiexec):
    if COMM.size > 1:
        pytest.skip("runs its own two ranks")
    out = mpi_jsons(mpiexec, _MPI_CODE)
    np.testing.assert_allclose(out[1]["X"], out[2]["X"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[1]["tau"], out[2]["tau"], rtol=1e-8)
    assert out[1]["moved"] == out[2]["moved"]
    np.testing.assert_allclose(out[1]["stats"], out[2]["stats"], rtol=1e-8)  # per-step pressure statistics
    np.testing.assert_allclose(out[1]["P_min"], out[2]["P_min"], rtol=1e-7)


def test_bad_input_is_refused(newt):
    with pytest.raises(InputError, match="positive"):
        newt.path(-1.0)
    with pytest.raises(InputError, match="positive"):
        newt.run([0.0, 1.0])
    with pytest.raises(InputError, match="strain"):
        newt.path(1.0, strain=0.0)
    with pytest.raises(InputError, match="strain"):
        newt.path(1.0, strain=-0.01)
    with pytest.raises(ValueError, match="strain"):
        RVESetup(seed=0, strain=0.0)
    with pytest.raises(TypeError, match="linear melt law"):
        RVEPath(RVESetup(seed=0), law="cross")
    with pytest.raises(InputError, match="periodic"):
        RVEPath(RVESetup(cell=PeriodicCell(10.0, 10.0, ()), loading="periodic", springs=False), memory=True)
    with pytest.raises(InputError, match="remesh_quality"):
        RVEPath(RVESetup(seed=0), remesh_quality=1.0)
    with pytest.raises(InputError, match="gap_fraction"):
        RVEPath(RVESetup(seed=0), gap_fraction=1.5)
    with pytest.raises(InputError, match="variant"):
        newt.variant(seed=3)


def test_the_first_mesh_frees_its_solver_while_a_remeshed_one_works_and_solves_the_same_after():
    """A path that remeshes frees the first mesh's solver and motion (memory: the first
    mesh is kept for the next rate's start); the next path makes them again and gives
    the same numbers, to round-off."""
    m = RVEPath(RVESetup(seed=0, springs=False, strain=2e-3), law=NEWT, mesh="coarse", remesh_area_ratio=0.995,
                min_steps=4, max_steps=4, comm=COMM)
    try:
        a = m.path(1.0, show_progress=False)
        assert a["remeshes"] >= 1
        assert m._mesh0.solver is None and m._mesh0.motion is None  # released while the new mesh worked
        b = m.path(1.0, show_progress=False)
    finally:
        m.close()
    assert b["remeshes"] == a["remeshes"]
    np.testing.assert_allclose(b["steps"]["tau_RVE"], a["steps"]["tau_RVE"], rtol=1e-10)
    np.testing.assert_allclose(b["state"]["X"], a["state"]["X"], rtol=0, atol=1e-12 * np.abs(a["state"]["X"]).max())


def test_the_iterative_mesh_motion_gives_the_direct_path():
    """mesh_motion='iterative' (CG + algebraic multigrid, for memory) moves the mesh as
    the factorised extension does, to its tolerance: the same path."""
    st = RVESetup(seed=0, strain=4e-3)
    out = {}
    for mm in ("direct", "iterative"):
        m = RVEPath(st, law=NEWT, mesh="coarse", mesh_motion=mm, min_steps=3, max_steps=3, comm=COMM)
        try:
            out[mm] = m.path(1.0, show_progress=False)
        finally:
            m.close()
    a, b = out["direct"], out["iterative"]
    travel = float(np.abs(a["state"]["X"] - m.X0).max())  # the largest fibre travel over the path, µm
    np.testing.assert_allclose(b["steps"]["tau_RVE"], a["steps"]["tau_RVE"], rtol=1e-8)
    np.testing.assert_allclose(b["state"]["X"], a["state"]["X"], rtol=0, atol=1e-6 * travel)
    with pytest.raises(InputError, match="mesh_motion must be"):
        RVEPath(st, law=NEWT, mesh="coarse", mesh_motion="cg")
