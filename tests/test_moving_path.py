"""The moving two-fibre path: the ALE mesh motion (micro.ale), the periodic upwind DG
advection of the mode stresses (micro.advection) and the transient on the moving path
(TwoFibreModel(path="moving")).

Every test here also runs with the mesh split over two ranks
(tests/test_examples_and_mpi.py), and those that compare COMM_WORLD with COMM_SELF
check that the split changes nothing.
"""

import math

import numpy as np
import pytest

from micro.fe import MPI

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402

from micro.advection import PeriodicDGAdvection  # noqa: E402
from micro.calibration import peek_380C  # noqa: E402
from micro.ale import ContactPathMotion, MeshMotionError  # noqa: E402
from micro.geometry import PeriodicCell, two_fibre_cell  # noqa: E402
from micro.mesh import MeshSpec, mesh_cell  # noqa: E402
from micro.two_fibre import TwoFibreModel, TwoFibreSetup  # noqa: E402

COARSE = MeshSpec(h_max=0.2, h_min=0.02, gap_elements=0.5)


# --------------------------------------------------------------------------------------
# advection
def _advect_wave(h, comm, n_steps=10):
    """A smooth periodic field carried by a uniform velocity round a pure-melt cell:
    the L2 error against the exact translate, relative to its norm."""
    L, b, T = 2.0, np.array([1.0, 0.5]), 2.0

    def exact(x, t):
        return np.sin(2 * np.pi * (x[0] - b[0] * t) / L) * np.cos(2 * np.pi * (x[1] - b[1] * t) / L)

    cm = mesh_cell(PeriodicCell(L, L, ()), MeshSpec(h, h, 1.0, 2), comm=comm, ghost_facets=True)
    S = fem.functionspace(cm.mesh, ("DG", 1, (2, 2)))
    V = fem.functionspace(cm.mesh, ("Lagrange", 2, (2,)))
    beta = fem.Function(V)
    beta.interpolate(lambda x: np.vstack([np.full(x.shape[1], b[0]), np.full(x.shape[1], b[1])]))
    f, g = fem.Function(S), fem.Function(S)
    f.interpolate(lambda x: np.vstack([exact(x, 0.0), 2 * exact(x, 0.0), -exact(x, 0.0), 0 * x[0]]))
    f2 = fem.Function(S)
    f2.x.array[:] = 3.0 * f.x.array
    adv = PeriodicDGAdvection(cm, S, beta, cfl=0.2)
    for _ in range(n_steps):
        adv.advect([f, f2], T / n_steps)
    g.interpolate(lambda x: np.vstack([exact(x, T), 2 * exact(x, T), -exact(x, T), 0 * x[0]]))
    err = math.sqrt(comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(f - g, f - g) * ufl.dx)), op=MPI.SUM))
    err /= math.sqrt(comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(g, g) * ufl.dx)), op=MPI.SUM))
    lin = np.abs(f2.x.array - 3.0 * f.x.array).max()  # the fields are advanced together, independently
    adv.destroy()
    return err, lin


def test_dg_advection_carries_a_wave_round_the_periodic_cell_at_second_order():
    errs = []
    for h in (0.2, 0.1):
        e, lin = _advect_wave(h, MPI.COMM_WORLD)
        assert lin < 1e-10
        errs.append(e)
    # the wave crosses the cell once in x and half in y: periodic inflow works, DG1 +
    # SSP-RK2 converges at second order
    assert errs[1] < 0.015
    assert errs[0] / errs[1] > 3.5


def test_dg_advection_same_on_every_rank_split():
    e_world, _ = _advect_wave(0.2, MPI.COMM_WORLD, n_steps=3)
    e_self, _ = _advect_wave(0.2, MPI.COMM_SELF, n_steps=3)
    assert e_world == pytest.approx(e_self, rel=1e-10)


def test_dg_advection_partner_map_needs_the_straight_sides():
    """Built on a moved mesh (side nodes off the sides), the partner map would be empty
    and the sides silently turned into inflow boundaries: it refuses, on every rank."""
    cm = mesh_cell(two_fibre_cell(d_cl=0.01), COARSE, ghost_facets=True)
    m = ContactPathMotion(cm)
    m.move_to(math.asin(-0.1 / m.R))
    S = fem.functionspace(cm.mesh, ("DG", 1, (2, 2)))
    V = fem.functionspace(cm.mesh, ("Lagrange", 2, (2,)))
    with pytest.raises(RuntimeError, match="periodic sides"):
        PeriodicDGAdvection(cm, S, fem.Function(V))
    m.destroy()


def test_dg_advection_stops_an_unstable_step():
    """A field that grows under advection (here: a velocity so large for the sub-steps
    that SSP-RK2 diverges) raises instead of returning a blown-up number."""
    cm = mesh_cell(PeriodicCell(2.0, 2.0, ()), MeshSpec(0.2, 0.2, 1.0, 2), ghost_facets=True)
    S = fem.functionspace(cm.mesh, ("DG", 1))
    V = fem.functionspace(cm.mesh, ("Lagrange", 2, (2,)))
    beta = fem.Function(V)
    beta.interpolate(lambda x: np.vstack([0 * x[0], np.ones(x.shape[1])]))
    f = fem.Function(S)
    f.interpolate(lambda x: np.sin(np.pi * x[1]) + 0.3 * np.cos(3 * np.pi * x[0]))
    adv = PeriodicDGAdvection(cm, S, beta)
    adv.cfl = 0.9  # past the limit the constructor enforces, to make it diverge
    with pytest.raises(FloatingPointError, match="grew"):
        for _ in range(50):
            adv.advect([f], 0.5)
    adv.destroy()


def test_dg_advection_rejects_bad_input():
    cm = mesh_cell(PeriodicCell(2.0, 2.0, ()), MeshSpec(0.5, 0.5, 1.0, 2), ghost_facets=True)
    V = fem.functionspace(cm.mesh, ("Lagrange", 2, (2,)))
    with pytest.raises(ValueError, match="DG1"):
        PeriodicDGAdvection(cm, fem.functionspace(cm.mesh, ("DG", 0)), fem.Function(V))
    S = fem.functionspace(cm.mesh, ("DG", 1))
    with pytest.raises(ValueError, match="cfl"):
        PeriodicDGAdvection(cm, S, fem.Function(V), cfl=0.0)
    with pytest.raises(ValueError, match="cfl"):
        PeriodicDGAdvection(cm, S, fem.Function(V), cfl=0.3)
    with pytest.raises(ValueError, match="DG1"):
        PeriodicDGAdvection(cm, fem.functionspace(cm.mesh, ("Lagrange", 1)), fem.Function(V))
    adv = PeriodicDGAdvection(cm, S, fem.Function(V))
    with pytest.raises(ValueError, match="step"):
        adv.advect([fem.Function(S)], -1.0)
    assert adv.advect([fem.Function(S)], 1.0) == 0  # no flow: nothing to do
    adv.destroy()


# --------------------------------------------------------------------------------------
# mesh motion
@pytest.fixture(scope="module")
def motion():
    cm = mesh_cell(two_fibre_cell(d_cl=0.01), COARSE)
    m = ContactPathMotion(cm)
    yield m
    m.destroy()


def _surface_radius_error(m, theta, gap=0.0):
    """Largest distance of the fibre-surface geometry nodes from their circles."""
    import dolfinx

    from micro.mesh import FIBRE_TAG0

    msh, x = m.cm.mesh, m.cm.mesh.geometry.x[:, :2]
    f1 = m.cm.cell.fibres[0]
    worst = 0.0
    for k, centre in ((0, np.array([f1.x, f1.y])), (1, m.centre(theta, gap))):
        facets = m.cm.facet_tags.find(FIBRE_TAG0 + k)
        nodes = np.unique(np.asarray(dolfinx.mesh.entities_to_geometry(msh, 1, facets)).ravel())
        if nodes.size:
            worst = max(worst, float(np.abs(np.hypot(*(x[nodes] - centre).T) - m.cm.cell.fibres[k].r).max()))
    return worst


def test_mesh_motion_keeps_the_fibres_round_and_comes_back_exactly(motion):
    m = motion
    x0 = m.cm.mesh.geometry.x.copy()
    th = math.asin(-0.3 / m.R)
    dD = m.move_to(th)
    assert np.abs(dD).max() > 0.2  # fibre 2 has moved by 0.3 µm
    # both surfaces are on their circles (fibre 2's round its new centre)
    assert _surface_radius_error(m, th) < 1e-9
    lo, hi = m.area_ratio
    assert 0.8 < lo <= hi < 1.25
    # the contact region is turned rigidly with the contact: fibre-surface nodes within
    # 20° of it on either fibre sit where the rotation about fibre 1's centre puts them
    import dolfinx

    from micro.mesh import FIBRE_TAG0

    x = m.cm.mesh.geometry.x[:, :2]
    c1, n = m.c1, m.arm / m.R
    ct, st = math.cos(th), math.sin(th)
    rot = np.array([[ct, st], [-st, ct]])  # clockwise by θ
    checked = 0
    for k, centre, direction in ((0, c1, n), (1, m.c2_ref, -n)):
        nodes = np.unique(np.asarray(dolfinx.mesh.entities_to_geometry(
            m.cm.mesh, 1, m.cm.facet_tags.find(FIBRE_TAG0 + k))).ravel())
        rel = x0[nodes, :2] - centre
        near = nodes[(rel @ direction) / np.hypot(*rel.T) > math.cos(math.radians(20.0)) + 1e-9]
        np.testing.assert_allclose(x[near], c1 + (x0[near, :2] - c1) @ rot.T, atol=1e-13 * m.cm.cell.Ly)
        checked += near.size
    assert m.comm.allreduce(checked, op=MPI.SUM) > 10
    # periodic: nodes on the west side move as their east partners
    Lx = m.cm.cell.Lx
    w = np.nonzero(np.abs(x0[:, 0]) < 1e-9)[0]
    e = np.nonzero(np.abs(x0[:, 0] - Lx) < 1e-9)[0]
    if w.size and e.size:
        from scipy.spatial import cKDTree

        dist, k = cKDTree(x0[e, :2] - [Lx, 0.0]).query(x0[w, :2])
        ok = dist < 1e-9
        np.testing.assert_allclose((x - x0[:, :2])[w[ok]], (x - x0[:, :2])[e[k[ok]]], atol=1e-13 * Lx)
    m.move_to(0.0)
    assert np.array_equal(m.cm.mesh.geometry.x, x0)
    m.move_to(th)
    m.restore()
    assert np.array_equal(m.cm.mesh.geometry.x, x0)


def test_mesh_motion_opens_the_contact_like_a_fresh_mesh_at_the_wider_gap():
    """Fibre 2 lifted off by ``gap`` along the line of centres: its surface stays round
    about the moved centre, and the squeeze resistance of the moved mesh is the fresh
    mesh's at d_cl + gap (measured: 0.08 % and 0.10 % at +0.005 and +0.0025 µm on this
    mesh; the gap's cells are stretched, the fresh ones are not)."""
    from micro.fibre_flow import FibreFlowSolver
    from micro.melt import Newtonian

    law = Newtonian(eta=421.0)

    def squeeze(cm):  # fibre 2 moving up at 1 µm/s: the melt's force on it, µN/µm
        s = FibreFlowSolver(cm, law)
        s.solve([[0.0, 0.0], [0.0, 1.0]])
        f = float(s.forces()["total"][1, 1])
        s.destroy()
        return f

    cm = mesh_cell(two_fibre_cell(d_cl=0.01), COARSE)
    m = ContactPathMotion(cm)
    x0 = cm.mesh.geometry.x.copy()
    f_ref = squeeze(cm)
    for gap in (0.0025, 0.005):
        m.move_to(0.0, gap=gap)
        assert _surface_radius_error(m, 0.0) > 0.5 * gap  # off its contact circle, round about the new centre
        assert _surface_radius_error(m, 0.0, gap) < 1e-9
        f = squeeze(cm)
        fresh = squeeze(mesh_cell(two_fibre_cell(d_cl=0.01 + gap), COARSE))
        assert abs(f / fresh - 1.0) < 3e-3 and abs(f) < abs(f_ref)
    th = math.asin(-0.2 / m.R)  # with the path's angle too
    m.move_to(th, gap=0.004)
    assert _surface_radius_error(m, th, 0.004) < 1e-9
    np.testing.assert_allclose(m.centre(th, 0.004) - m.c1, (m.centre(th) - m.c1) * (1.0 + 0.004 / m.R), rtol=1e-14)
    m.restore()
    assert np.array_equal(cm.mesh.geometry.x, x0) and m.gap == 0.0
    for bad in (-1e-3, float("nan")):
        with pytest.raises(ValueError, match="opening"):
            m.move_to(0.0, gap=bad)
    m.destroy()


def test_mesh_motion_refuses_a_crushed_mesh_and_a_straight_one():
    cm = mesh_cell(two_fibre_cell(d_cl=0.01), COARSE)
    m = ContactPathMotion(cm, min_area_ratio=0.95)
    x0 = cm.mesh.geometry.x.copy()
    with pytest.raises(MeshMotionError, match="contact angle"):
        m.move_to(math.asin(-1.0 / m.R))
    assert np.array_equal(cm.mesh.geometry.x, x0)  # nothing moved
    m.destroy()
    with pytest.raises(ValueError, match="order 2"):
        ContactPathMotion(mesh_cell(two_fibre_cell(d_cl=0.01), MeshSpec(0.2, 0.02, 0.5, order=1)))
    with pytest.raises(ValueError, match="blend"):
        ContactPathMotion(cm, blend=(60.0, 20.0))
    m = ContactPathMotion(cm)
    for bad in (float("nan"), 2.0):
        with pytest.raises(ValueError, match="contact angle"):
            m.move_to(bad)
    m.destroy()


def test_set_step_needs_one_finite_coefficient_pair_per_mode():
    from micro.stokes import MeltForms

    cm = mesh_cell(PeriodicCell(2.0, 2.0, ()), MeshSpec(0.5, 0.5, 1.0, 2))
    fm = MeltForms(cm.mesh, peek_380C("maxwell"))
    with pytest.raises(ValueError, match="one per mode"):
        fm.set_step([1.0], [0.5])
    with pytest.raises(ValueError, match="finite"):
        fm.set_step([np.nan] * len(fm.modes), [0.5] * len(fm.modes))


# --------------------------------------------------------------------------------------
# the transient on the moving path
def _moving(rate, comm=None, n_steps=4, offset=0.1, **kw):
    m = TwoFibreModel(TwoFibreSetup(start_offset=offset), law="maxwell", mesh=COARSE, analysis="transient",
                      n_steps=n_steps, path="moving", comm=comm, **kw)
    r = m.run([rate], show_progress=False)
    m.close()
    return r


def test_moving_path_keeps_the_drag_and_balances(transient_aligned_coarse):
    r = _moving(1000.0)
    a = transient_aligned_coarse
    # the path's geometry changes the drag at alignment by well under 1 % (0.1 µm slide)
    assert r.F_x_FM[0] == pytest.approx(a.F_x_FM[0], rel=5e-3)
    # the memory of the converging gap pulls fibre 2 on: a suction of the order of the drag
    assert -1.0 < r.F_y_FM[0] / r.F_x_FM[0] < -0.3
    # and the contact carries it: the balances still hold, friction on the larger load
    assert r.F_y_FF[0] == pytest.approx(0.2 - r.F_y_FM[0], rel=1e-12)
    assert r.F_x_FF[0] == pytest.approx(0.05 * r.F_y_FF[0], rel=1e-12)
    np.testing.assert_allclose(r.F_x, r.F_x_FM + r.F_x_FF, rtol=1e-6)
    np.testing.assert_allclose(r.F_N_check, 0.2, rtol=1e-6)
    info = r.provenance["moving_path"]["1000"]
    assert info["advection_substeps"] > 0 and 0.9 < info["area_ratio"][0] <= info["area_ratio"][1] < 1.1
    assert r.provenance["path"] == "moving"


@pytest.fixture(scope="module")
def transient_aligned_coarse():
    m = TwoFibreModel(TwoFibreSetup(start_offset=0.1), law="maxwell", mesh=COARSE, analysis="transient", n_steps=4)
    r = m.run([1000.0], show_progress=False)
    m.close()
    return r


def test_moving_path_converges_at_second_order_in_the_steps():
    lifts = [_moving(1000.0, n_steps=n).F_y_FM[0] for n in (4, 8, 16)]
    d = np.abs(np.diff(lifts))
    assert d[0] / d[1] > 3.2  # observed order above 1.7
    assert d[1] < 0.01 * abs(lifts[-1])


def test_moving_path_of_a_relaxed_melt_is_the_quasi_steady_answer():
    """At 0.01 1/s the slide takes t_s = 2 s, hundreds of the longest relaxation time: the
    drag is the viscous one, and what is left of the lift is the retarded-motion lag
    τ ≈ 2η(D − λ dD/dt), of the order of the path's Deborah number λ_max/t_s or less."""
    r = _moving(0.01)
    q = TwoFibreModel(TwoFibreSetup(start_offset=0.1), law="maxwell", mesh=COARSE).run([0.01], show_progress=False)
    assert r.F_x_FM[0] == pytest.approx(q.F_x_FM[0], rel=1e-4)
    t_s = 0.1 / (0.01 * r.setup.h_f)
    assert abs(r.F_y_FM[0]) < max(peek_380C("maxwell").lam) / t_s * r.F_x_FM[0]


def test_moving_path_the_same_on_every_rank_split():
    w = _moving(1000.0, MPI.COMM_WORLD, n_steps=3)
    s = _moving(1000.0, MPI.COMM_SELF, n_steps=3)
    for k in ("F_x_FM", "F_y_FM", "F_x", "F_N_check"):
        np.testing.assert_allclose(getattr(w, k), getattr(s, k), rtol=1e-9, err_msg=k)


def test_moving_path_bad_input():
    with pytest.raises(ValueError, match="path"):
        TwoFibreModel(path="sideways", analysis="transient")
    with pytest.raises(ValueError, match="transient"):
        TwoFibreModel(path="moving")
    from micro import two_fibre
    from micro.advection import CFL_MAX

    assert two_fibre._CFL_MAX == CFL_MAX
    with pytest.raises(ValueError, match="cfl"):
        TwoFibreModel(path="moving", analysis="transient", cfl=0.3)
    with pytest.raises(ValueError, match="n_steps"):
        TwoFibreModel(path="moving", analysis="transient", n_steps=1)
    with pytest.raises(ValueError, match="order 2"):
        TwoFibreModel(path="moving", analysis="transient", mesh=MeshSpec(0.2, 0.02, 0.5, order=1))
    with pytest.raises(ValueError, match="follow_lift_off must be True or False, got 'no'"):
        TwoFibreModel(path="moving", analysis="transient", follow_lift_off="no")
