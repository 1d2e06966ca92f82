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
