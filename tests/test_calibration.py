"""Calibration: CSV input, the fits, the shipped PEEK 380 °C defaults."""

import numpy as np
import pytest

from micro.calibration import (
    PROTOCOL_STRAIN,
    FitError,
    fit,
    fit_cross,
    peek_380C,
    peek_380C_data,
    read_viscosity_csv,
)

KINDS = ["cross", "carreau-yasuda", "maxwell"]


def test_shipped_data_and_source():
    d = peek_380C_data()
    assert d.gamma_dot.min() == pytest.approx(1e-3) and d.gamma_dot.max() == pytest.approx(1e3)
    assert np.all(np.diff(d.gamma_dot) > 0)
    assert "Deignan" in d.source and "reconstruct" in d.source.lower()


@pytest.mark.parametrize("kind", KINDS)
def test_shipped_parameters_are_the_fit_of_the_shipped_data(kind):
    d = peek_380C_data()
    r = fit(kind, d)
    shipped = peek_380C(kind)
    strain = r.strain
    dev = np.abs(np.log10(shipped.shear_viscosity(d.gamma_dot, strain)) - np.log10(r.law.shear_viscosity(d.gamma_dot, strain)))
    assert dev.max() < 1e-5
    # the fit reproduces the data to better than 0.25 % (rms) and 0.5 % (worst point)
    assert r.rms_log10 < 1.1e-3 and r.max_abs_log10 < 2.2e-3
    assert shipped.eta0 == pytest.approx(421.0, rel=0.002)
    if kind == "maxwell":
        assert r.strain == PROTOCOL_STRAIN and shipped.n_modes == 4


def test_fit_user_csv_roundtrip(tmp_path):
    g = np.logspace(-2, 4, 20)
    eta = 1000.0 / (1.0 + (2e-3 * g) ** 0.6)
    p = tmp_path / "melt.csv"
    p.write_text("# my rheometer\nshear_rate_1_per_s,viscosity_Pa_s\n" + "\n".join(f"{a},{b}" for a, b in zip(g, eta)))
    r = fit("cross", p)
    assert r.law.eta_0 == pytest.approx(1000.0, rel=1e-6)
    assert r.law.lam == pytest.approx(2e-3, rel=1e-5)
    assert r.law.m == pytest.approx(0.6, rel=1e-6)
    assert r.rms_log10 < 1e-9 and r.data_source == "my rheometer"


@pytest.mark.parametrize(
    "text, match",
    [
        ("rate,eta\n1,2\n", "missing column"),
        ("shear_rate_1_per_s,viscosity_Pa_s\n1,nan\n2,3\n", "viscosity_Pa_s must be finite"),
        ("shear_rate_1_per_s,viscosity_Pa_s\n1,400\n-2,3\n", "shear_rate_1_per_s must be positive"),
        ("shear_rate_1_per_s,viscosity_Pa_s\n1,400\n2,abc\n", "row 3, column viscosity_Pa_s: not a number"),
        ("shear_rate_1_per_s,viscosity_Pa_s\n1,400\n2\n", "row 3 has 1 fields"),
        ("shear_rate_1_per_s,viscosity_Pa_s\n1,400\n", "at least 2 points"),
        ("# only comments\n", "no header"),
    ],
)
def test_bad_csv_is_rejected_with_a_clear_message(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_viscosity_csv(p)


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="not found"):
        read_viscosity_csv("/nonexistent/peek.csv")


def test_fit_that_does_not_converge_raises():
    d = peek_380C_data()
    with pytest.raises(FitError, match="did not converge"):
        fit_cross(d, max_nfev=1)


def test_unknown_law():
    with pytest.raises(ValueError, match="unknown melt law"):
        fit("bingham", peek_380C_data())
    with pytest.raises(ValueError, match="unknown melt law"):
        peek_380C("bingham")


# --- data that do not determine a law -------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_constant_data_give_the_newtonian_law_of_the_data(kind, caplog):
    """Constant data once gave a Cross law with eta_0 = 840 Pa·s (m → 0, twice the data)
    and a Carreau-Yasuda fit that did not converge; now every fit returns η = the data,
    says why in the note and in a warning."""
    from micro.melt import Newtonian

    g = np.logspace(-2, 3, 8)
    with caplog.at_level("WARNING", logger="micro.calibration"):
        r = fit(kind, g, np.full(8, 420.0))
    assert isinstance(r.law, Newtonian) and r.law.eta0 == 420.0 and r.rms_log10 == 0.0
    assert "no rate dependence" in r.note and "Newtonian law eta = 420 Pa·s" in r.note
    assert any("no rate dependence" in m for m in caplog.messages)
    np.testing.assert_array_equal(r.law.shear_viscosity(g, r.strain), 420.0)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n, scatter, seed", [(12, 0.005, 1)] + [(8, 0.02, s) for s in range(6)])
def test_flat_data_with_scatter_give_the_newtonian_law_within_the_data(kind, n, scatter, seed):
    """Data scattered round a constant (±0.5 % on 12 points, four significant figures;
    ±2 % on 8, where a Maxwell or Carreau-Yasuda fit may not converge at all) do not
    determine the thinning parameters either: the law is Newtonian, inside the data."""
    rng = np.random.default_rng(seed)
    g = np.logspace(-2, 3, n)
    eta = np.round(420.0 * (1 + scatter * rng.standard_normal(n)), 1)
    r = fit(kind, g, eta)
    assert r.law.kind == "newtonian" and eta.min() < r.law.eta0 < eta.max() and r.note


def test_a_fit_that_fails_on_thinning_data_still_fails(monkeypatch):
    """The Newtonian answer is for data without a trend: when the fit itself fails (made
    to, here), data that clearly thin still raise FitError; flat scattered data give the
    Newtonian law and say the fit did not converge."""
    import micro.calibration as cal

    def no_convergence(law, data, res, strain):
        raise cal.FitError(f"{law.kind} fit did not converge: forced")

    monkeypatch.setattr(cal, "_finish", no_convergence)
    g = np.logspace(-2, 3, 8)
    for kind in KINDS:
        with pytest.raises(cal.FitError, match="forced"):
            fit(kind, g, 1000.0 / (1.0 + (2e-2 * g) ** 0.6))
        flat = 420.0 * (1 + 0.02 * (-1.0) ** np.arange(8))  # ±2 % about one value, no trend
        r = fit(kind, g, flat)
        assert r.law.kind == "newtonian" and "did not converge (" in r.note
