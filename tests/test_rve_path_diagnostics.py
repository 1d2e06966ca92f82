"""The RVE path's per-step diagnostics (issue 15 item 5): the melt pressure statistics of
Fig. 12 and the banding criterion at every step, checked on load, and the path's plots
(τ_RVE–γ and f_move–γ per rate, the deformed packing with its contacts). Coarse mesh,
seed 0, a short path with contact at 0.001 and 10 1/s."""

import dataclasses

import numpy as np
import pytest

from micro.errors import DataError
from micro.fe import MPI
from micro.plots import plot_rve_path_curves, plot_rve_path_packing
from micro.rve_balance import p_min_and_banded
from micro.rve_path import RVEPath, RVEPathResult
from micro.rve_path_result import STEP_ARRAYS
from micro.rve_setup import RVESetup, rve_cell
from micro.geometry import PeriodicCell

COMM = MPI.COMM_WORLD


@pytest.fixture(scope="module")
def res():
    """Seed 0 with d_cl just below its narrowest gap, so that pairs touch early: 3 steps
    to γ = 0.3 % at 0.001 and 10 1/s."""
    base = rve_cell(0)
    tight = PeriodicCell(base.Lx, base.Ly, base.fibres, base.periodic, clearance=0.999 * base.min_gap()[0])
    m = RVEPath(RVESetup(cell=tight, strain=3e-3), law="maxwell", mesh="coarse", contact=True, min_steps=3,
                max_steps=3, comm=COMM)
    try:
        yield m.run([0.001, 10.0], show_progress=False)
    finally:
        m.close()


def test_pressure_statistics_and_banding_on_every_step(res):
    s = res.steps
    n = s["dt"].size
    assert {"pressure_stats", "P_min", "banded"} <= set(STEP_ARRAYS)
    assert s["pressure_stats"].shape == (n, 6) and s["P_min"].shape == (n,) and s["banded"].dtype == bool
    frac = s["pressure_stats"][:, [0, 3]]
    assert np.all(frac > 0) and np.allclose(frac.sum(axis=1), 1.0, atol=1e-6)  # both signs, nearly all the area
    for k in range(n):  # each step's |P|_min and banding from its own statistics
        pm, banded = p_min_and_banded(s["pressure_stats"][k], res.end.dP_req, "platens")
        assert s["P_min"][k] == pm and s["banded"][k] == banded
    for i in range(res.end.gamma_dot.size):  # the path's last step is its end value
        np.testing.assert_array_equal(res.of_rate(i)["pressure_stats"][-1], res.end.pressure_stats[i])
        assert res.of_rate(i)["P_min"][-1] == res.end.P_min[i]
    # the statistics change along the path (the packing moves), and grow with the rate
    assert np.ptp(res.of_rate(0)["pressure_stats"][:, 4]) > 0
    assert res.of_rate(1)["P_min"].min() > 100 * res.of_rate(0)["P_min"].max()


def test_the_record_keeps_and_checks_the_per_step_statistics(res, tmp_path):
    f = tmp_path / "path.h5"
    res.save(f)
    back = RVEPathResult.load(f, require_digest=True)
    for k in ("pressure_stats", "P_min", "banded"):
        np.testing.assert_array_equal(back.steps[k], res.steps[k])

    def spoilt(**arrays):
        return dataclasses.replace(res, steps={**res.steps, **arrays}).problem()

    flipped = res.steps["banded"].copy()
    flipped[1] = not flipped[1]
    assert "banded" in spoilt(banded=flipped)
    ps = res.steps["pressure_stats"].copy()
    ps[0, 3] = 1.5
    assert "outside [0, 1]" in spoilt(pressure_stats=ps)
    ps = res.steps["pressure_stats"].copy()
    ps[2, 5] = np.nan
    assert "not finite" in spoilt(pressure_stats=ps)
    ps = res.steps["pressure_stats"].copy()
    ps[-1, 1] += 0.1
    assert "end values" in spoilt(pressure_stats=ps)
    assert "P_min" in spoilt(P_min=-res.steps["P_min"])
    assert "shape" in spoilt(P_min=res.steps["P_min"][:-1])
    old = tmp_path / "old.h5"  # a record without the per-step statistics is refused on load
    dataclasses.replace(res, steps={k: v for k, v in res.steps.items() if k != "P_min"}).save(old)
    with pytest.raises(DataError, match="incomplete RVE path record"):
        RVEPathResult.load(old)


def test_the_path_plots(res, tmp_path):
    import matplotlib.image as mpimg

    assert res.contacts.shape[0] > 0  # contacts to draw
    curves = plot_rve_path_curves(res, tmp_path / "curves.png")
    packing = plot_rve_path_packing(res, [0, 1], tmp_path / "packing.png")
    one = plot_rve_path_packing(res, 1, tmp_path / "one.png")
    for p in (curves, packing, one):
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 400
        assert np.ptp(img[..., :3]) > 0.5  # something drawn
    assert mpimg.imread(packing).shape[1] > 1.5 * mpimg.imread(one).shape[1]  # one panel per rate
    with pytest.raises(IndexError, match="rate index"):
        plot_rve_path_packing(res, 2, tmp_path / "bad.png")
