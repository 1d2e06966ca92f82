"""Issue 15's check "on the two-fibre cell, the path machinery reproduces the two-fibre
moving path": the RVE path's meshes and memory (micro.rve_path_mesh.PrescribedPath: the
mesh moved with the fibres' rigid translations and meshed anew when a cell would be
crushed, the Maxwell modes carried by micro.rve_path_memory.PathMemory and transferred at
every remesh) driven along the two-fibre model's moving path (fibre 2 sliding along its
contact circle round fibre 1 to vertical alignment, 0.01 µm gap), against
TwoFibreModel(path="moving") (its own contact-following mesh motion, no remesh, second
order in the step).

bench/rve_path_two_fibre.py measures the ladders (rates 1-1000 1/s, 20-160 steps, two
remesh thresholds) that docs/rve.md cites.
"""

import math

import numpy as np
import pytest

import micro.fe  # noqa: F401  (the guarded DOLFINx import)
from micro.calibration import peek_380C
from micro.errors import InputError
from micro.geometry import two_fibre_cell
from micro.mesh import MeshSpec
from micro.rve_path_mesh import PrescribedPath
from micro.two_fibre import TwoFibreModel, TwoFibreSetup

COARSE = MeshSpec(h_max=0.2, h_min=0.02, gap_elements=1.0)


def two_fibre_path(st, rate):
    """The two-fibre moving path as a trajectory: (cell, t_s, X(t), V(t))."""
    cell = two_fibre_cell(d_f=st.d_f, d_l=st.d_l, volume_fraction=st.volume_fraction, d_cl=st.d_cl)
    c1 = np.array([cell.fibres[0].x, cell.fibres[0].y])
    hf, v = st.h_f, rate * st.h_f

    def theta(t):
        return math.asin((-st.start_offset + v * t) / hf)

    def X(t):
        th = theta(t)
        return np.array([c1, c1 + hf * np.array([math.sin(th), math.cos(th)])])

    def V(t):
        return np.array([[0.0, 0.0], [v, -v * math.tan(theta(t))]])

    return cell, st.start_offset / v, X, V


def _both(rate, n, law, **criteria):
    st = TwoFibreSetup()
    tf = TwoFibreModel(st, law=law, mesh=COARSE, analysis="transient", n_steps=n, path="moving")
    try:
        M, uy = tf.melt_forces(rate)
    finally:
        tf.close()
    assert uy == 0.0  # the melt sucks fibre 2 down at these rates: no lift-off to compare
    cell, ts, X, V = two_fibre_path(st, rate)
    pp = PrescribedPath(cell, law, COARSE, moving=[1], min_area_ratio=0.1, **criteria)
    try:
        r = pp.run(np.linspace(0.0, ts, n + 1), X, V)
    finally:
        pp.close()
    return np.asarray(M)[1], r


@pytest.fixture(scope="module")
def ladder():
    law = peek_380C("maxwell")
    return {n: _both(1000.0, n, law, remesh_area_ratio=0.5, remesh_quality=0.5) for n in (20, 40)}


@pytest.mark.long
def test_the_path_machinery_gives_the_two_fibre_drag_and_converges_to_its_lift(ladder):
    """At 1000 1/s (the strongest memory), remeshing also on the cells' shape quality
    (``remesh_quality=0.5``): the drag on fibre 2 at alignment within 0.5 % of the
    two-fibre model's (measured 0.22-0.26 %: the two meshes differ), the lift (a
    suction, −1.47 × the drag) approached as the step is refined: the difference shrinks
    from 20 to 40 steps (measured 0.35 → 0.21 of the drag; the path's memory is first
    order in the step, the two-fibre's second order)."""
    d = {}
    for n, (M, r) in ladder.items():
        F = r["force"][-1, 1]
        assert abs(F[0] - M[0]) <= 5e-3 * abs(M[0]), (n, F, M)
        d[n] = abs(F[1] - M[1]) / abs(M[0])
        assert r["remeshes"] > 0 and r["memory"]["transfers"]  # the remesh and its transfer were exercised
        assert np.all(r["force"][:, 0] == pytest.approx(-r["force"][:, 1], rel=1e-6, abs=1e-9 * abs(M[0])))
    assert d[40] < 0.8 * d[20], d
    assert d[40] < 0.3, d


def test_a_prescribed_path_refuses_bad_input():
    cell = two_fibre_cell()
    with pytest.raises(InputError, match="moving"):
        PrescribedPath(cell, "maxwell", COARSE, moving=[2])
    with pytest.raises(InputError, match="remesh_area_ratio"):
        PrescribedPath(cell, "maxwell", COARSE, moving=[1], remesh_area_ratio=0.1, min_area_ratio=0.2)


def test_the_area_ratio_alone_misses_the_sheared_gap_and_the_lift_with_it():
    """The reason for ``remesh_quality``: on the area ratio alone (0.5, the RVE path's
    default) the gap's cells shear at constant area as fibre 2 slides, and the lift at
    alignment does not converge (measured at 1 1/s, quasi-steady: lift/drag +0.77
    against the symmetric configuration's ≈ 0, bench/rve_path_two_fibre.py for the
    ladders); with the quality floor it is ≈ 0 (measured 0.0017)."""
    st = TwoFibreSetup()
    cell, ts, X, V = two_fibre_path(st, 1.0)
    out = {}
    for qq in (0.0, 0.5):
        pp = PrescribedPath(cell, "maxwell", COARSE, moving=[1], memory=False, min_area_ratio=0.1, remesh_quality=qq)
        try:
            r = pp.run(np.linspace(0.0, ts, 41), X, V)
        finally:
            pp.close()
        F = r["force"][-1, 1]
        out[qq] = (F[1] / abs(F[0]), r["remeshes"])
    assert abs(out[0.0][0]) > 0.3, out
    assert abs(out[0.5][0]) < 0.02, out
    assert out[0.5][1] > out[0.0][1], out


def test_the_quality_ratio_sees_a_shear_at_constant_area():
    """A fibre slid along the gap to its neighbour: the area ratio stays near 1 while the
    shape quality of the gap's cells falls."""
    from micro.ale import RigidFibreMotion
    from micro.mesh import mesh_cell
    from micro.fe import MPI

    cell = two_fibre_cell()
    cm = mesh_cell(cell, COARSE, comm=MPI.COMM_SELF)
    mo = RigidFibreMotion(cm, min_area_ratio=0.05)
    try:
        D = mo.displacement(np.array([[0.0, 0.0], [0.02, 0.0]]))  # 2 gap widths along the gap
        lo, hi = mo.area_ratios(D)
        q = mo.quality_ratio(D)
        assert mo.quality_ratio(np.zeros_like(D)) == pytest.approx(1.0, abs=1e-12)
    finally:
        mo.destroy()
    assert q < 0.6 and q < lo, (q, lo, hi)
