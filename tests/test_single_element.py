"""The paper's single-element checks (Fig. 3), through the FE solver."""

import numpy as np
import pytest

from micro.calibration import peek_380C
from micro.melt import MultiModeMaxwell
from micro.melt_report import check_law
from micro.single_element import HomogeneousCell, shear_rate_sweep

KINDS = ["cross", "carreau-yasuda", "maxwell"]


@pytest.fixture(scope="module", params=KINDS)
def checked(request):
    return request.param, check_law(request.param, show_progress=False)


def test_plateau(checked):
    kind, r = checked
    assert r["figures"]["plateau_Pa_s"] == pytest.approx(421.0, rel=0.01)


def test_newtonian_up_to_about_10_per_s(checked):
    """η within 2 % of the plateau up to the onset, shear-thinning above it."""
    kind, r = checked
    onset = r["figures"]["newtonian_limit_1_per_s"]
    assert 5.0 <= onset <= 20.0
    cur = r["curves"]["shear_rate"]
    g, eta = np.array(cur["rate_1_per_s"]), np.array(cur["eta_fe_Pa_s"])
    assert np.all(np.diff(eta) <= 1e-9 * eta[0])  # non-increasing: shear-thinning, never thickening
    assert eta[g >= 1000][0] < 0.75 * eta[0]  # clearly thinned by 1000 1/s


def test_trouton_ratio(checked):
    kind, r = checked
    lo, hi = r["figures"]["trouton_newtonian"]
    assert 3.9 <= lo <= hi <= 4.1  # the paper: 3.97, theory 4
    assert r["figures"]["extensional_plateau_Pa_s"] == pytest.approx(4 * 421.0, rel=0.01)  # paper: ≈ 1672


def test_constant_viscosity_to_300_percent_at_10_per_s(checked):
    """Fig. 3b. A generalized Newtonian law has no memory: exactly constant. The linear
    law was fitted at 1 % strain, where at 10 1/s the data sit 1.9 % below the plateau,
    so its viscosity must rise by that much as its stress builds up to steady state:
    constant to within 2.5 %."""
    kind, r = checked
    tol = 1e-12 if kind != "maxwell" else 0.025
    assert r["figures"]["strain_constancy"] <= tol
    assert np.max(r["curves"]["shear_strain"]["strain"]) == pytest.approx(3.0)


def test_fe_equals_closed_form(checked):
    kind, r = checked
    assert r["figures"]["max_rel_error_fe"] < 1e-10


def test_fe_curves_cover_the_paper_range(checked):
    kind, r = checked
    g = np.array(r["curves"]["shear_rate"]["rate_1_per_s"])
    assert g.min() <= 1e-3 and g.max() >= 2500.0
    for key in ("shear_rate", "extension_rate", "shear_strain", "extension_strain"):
        assert np.all(np.isfinite(r["curves"][key]["eta_fe_Pa_s"]))


@pytest.mark.parametrize("dt_over_lam", [1e-3, 1e-1, 1.0, 10.0, 1e3, 1e6])
def test_viscoelastic_time_steps_far_below_and_above_relaxation(dt_over_lam):
    """Steps from 10⁻³ to 10⁶ shortest relaxation times: finite, and exact for a
    constant rate (the exponential integrator), including the viscous limit."""
    law = peek_380C("maxwell")
    lam_min = min(law.lam)
    rate = 100.0
    n_steps = 5
    strain = n_steps * dt_over_lam * lam_min * rate
    cell = HomogeneousCell(law)
    ladder = strain * np.arange(1, n_steps + 1) / n_steps
    eta = cell.run("shear", rate, ladder)
    assert np.all(np.isfinite(eta))
    np.testing.assert_allclose(eta, law.shear_viscosity(rate, ladder), rtol=1e-10)


def test_stiff_single_mode_far_beyond_its_relaxation_time():
    law = MultiModeMaxwell(G=(1e9,), lam=(1e-9,))  # η = 1 Pa·s, λ = 1 ns
    cell = HomogeneousCell(law)
    eta = cell.run("planar-extension", 2500.0, [0.01, 1.0])  # steps of 4 µs and 0.4 ms
    np.testing.assert_allclose(eta, 4.0, rtol=1e-10)


def test_bad_inputs():
    law = peek_380C("cross")
    with pytest.raises(ValueError, match="rate"):
        shear_rate_sweep(law, [1.0, -1.0], show_progress=False)
    with pytest.raises(ValueError, match="strain"):
        shear_rate_sweep(law, [1.0], strain=0.0, show_progress=False)
    with pytest.raises(ValueError, match="n_steps"):
        shear_rate_sweep(law, [1.0], n_steps=0, show_progress=False)
    cell = HomogeneousCell(law)
    with pytest.raises(ValueError, match="increasing"):
        cell.run("shear", 1.0, [0.02, 0.01])
    with pytest.raises(ValueError, match="mode"):
        cell.run("torsion", 1.0, [0.01])
    with pytest.raises(ValueError, match="n"):
        HomogeneousCell(law, n=0)
