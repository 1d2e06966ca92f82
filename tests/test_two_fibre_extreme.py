"""Stiff and extreme two-fibre cases: each gives a finite answer (or a named error)."""

import numpy as np
import pytest

from micro.mesh import MeshSpec
from micro.two_fibre import TwoFibreModel, TwoFibreSetup

RATES = np.array([1e-3, 1e-1, 10.0, 1000.0, 2500.0])  # friction/viscous force ratio over > 6 decades
COARSE = MeshSpec(h_max=0.2, h_min=0.01, gap_elements=1.0)


def _finite(r):
    for k in ("F_x", "F_x_FM", "F_x_FF", "F_y_FM", "F_y_FF", "eta", "separation_rate"):
        assert np.all(np.isfinite(getattr(r, k))), k


@pytest.mark.parametrize("d_cl", [0.1, 0.05, 0.01, 0.005])
def test_clearance_range(d_cl):
    m = TwoFibreModel(TwoFibreSetup(d_cl=d_cl), mesh=COARSE)
    r = m.run(RATES, show_progress=False)
    m.close()
    _finite(r)
    np.testing.assert_allclose(r.F_N_check, r.setup.F_N, rtol=1e-6)
    ratio = r.F_x_FM[-1] / r.setup.F_s
    assert ratio > 1e3  # the melt dominates at 2500 1/s whatever the gap


def test_narrower_gap_resists_more():
    f = []
    for d_cl in (0.1, 0.01):
        m = TwoFibreModel(TwoFibreSetup(d_cl=d_cl), mesh=COARSE)
        f.append(m.run([1.0], show_progress=False).F_x_FM[0])
        m.close()
    assert f[1] > f[0]


@pytest.mark.parametrize("mu_f", [0.0, 0.05, 0.5, 1.0])
@pytest.mark.parametrize("F_N", [0.0, 0.2, 10.0])
def test_friction_and_load_range(mu_f, F_N):
    st = TwoFibreSetup(mu_f=mu_f, F_N=F_N)
    m = TwoFibreModel(st, mesh=COARSE)
    r = m.run(RATES, show_progress=False)
    m.close()
    _finite(r)
    np.testing.assert_allclose(r.F_x - r.F_x_FM - r.F_x_FF, 0.0, atol=1e-9 * np.abs(r.F_x).max())
    big = np.abs(r.F_x).max() + np.abs(r.F_y_FM).max() + F_N  # round-off relative to the melt's forces
    np.testing.assert_allclose(r.F_y_FM + r.F_y_FF, F_N, rtol=1e-6, atol=1e-12 * big)
    # without load or friction, only the melt resists
    if mu_f == 0.0 or F_N == 0.0:
        np.testing.assert_allclose(r.F_x_FF, 0.0, atol=1e-12 * np.abs(r.F_x).max())


def test_cross_melt_at_the_extremes():
    m = TwoFibreModel(TwoFibreSetup(d_cl=0.005), law="cross", mesh=COARSE)
    r = m.run([1e-3, 2500.0], show_progress=False)
    m.close()
    _finite(r)
    assert r.F_x[1] > r.F_x[0]


def test_without_polymer_any_load():
    for mu_f, F_N in ((0.0, 0.0), (1.0, 10.0)):
        r = TwoFibreModel(TwoFibreSetup(mu_f=mu_f, F_N=F_N, polymer=False)).run(RATES, show_progress=False)
        np.testing.assert_allclose(r.F_x, mu_f * F_N)
