"""The macro shear laws: the interface a squeeze-flow solver uses, the table law built
from a rheology table, and the errors for bad input."""

import subprocess
import sys

import numpy as np
import pytest

from macro.laws import Bingham, Cross, HerschelBulkley, LawError, Newtonian, PowerLaw, TableLaw
from micro.table import RheologyTable

G = np.logspace(-3, 3, 25)


def _table(runs=3):
    g = np.array([0.001, 0.01, 0.1, 0.5, 1.0, 4.0, 10.0, 100.0, 1000.0])
    f_move = np.array([0.2, 0.3, 0.5, 0.9, 1.0, 1.0, 1.0, 1.0, 1.0])
    R_f = np.array([1.0, 1.0, 1.0, 0.9, 0.7, 0.3, 0.1, 0.01, 0.001])
    tau = np.array([2e3, 3e3, 5e3, 9e3, 1.2e4, 4e4, 9e4, 8e5, 8e6])
    rng = np.random.default_rng(1)
    eta = np.array([tau / g * 10 ** (0.05 * rng.normal(size=g.size)) for _ in range(runs)])
    return RheologyTable(gamma_dot=g, eta_runs=eta, tau_runs=eta * g, tau_fric_runs=eta * g * R_f,
                         R_f_runs=[R_f] * runs, f_move_runs=[f_move] * runs, seeds=list(range(runs)))


LAWS = [Newtonian(421.0), PowerLaw(2e3, 0.4), Bingham(1e4, 500.0), HerschelBulkley(5e3, 800.0, 0.6),
        Cross(421.0, 0.01, 0.3), TableLaw.from_table(_table())]


@pytest.mark.parametrize("law", LAWS, ids=lambda law: type(law).__name__)
def test_interface_is_consistent(law):
    t = law.tau(G)
    assert np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0)  # non-decreasing
    # the inverse: γ̇(τ(γ̇)) = γ̇ above the yield stress
    above = t > law.tau_y * (1 + 1e-9)
    np.testing.assert_allclose(law.gamma_dot(t[above]), G[above], rtol=1e-7)
    assert np.all(law.gamma_dot(np.array([0.0, law.tau_y])) == 0.0)
    # the tangent against a central difference (away from the transition kink)
    h = 1e-6
    fd = (law.tau(G * (1 + h)) - law.tau(G * (1 - h))) / (2 * h * G)
    smooth = np.ones_like(G, dtype=bool)
    if isinstance(law, TableLaw):
        smooth = np.abs(np.log(G / law.rate_y)) > 0.05 if law.rate_y else smooth
        smooth &= np.min(np.abs(np.log(G[:, None] / law._g[None, :])), axis=1) > 1e-3  # kinks at the table points
    np.testing.assert_allclose(law.dtau(G)[smooth], fd[smooth], rtol=2e-4)
    np.testing.assert_allclose(law.eta(G), t / G)
    with pytest.raises(LawError, match="≥ 0"):
        law.tau([-1.0])


def test_closed_forms():
    np.testing.assert_allclose(Newtonian(421.0).eta(G), 421.0)
    np.testing.assert_allclose(PowerLaw(10.0, 0.5).tau([4.0]), 20.0)
    b = Bingham(100.0, 2.0)
    assert b.tau_y == 100.0 and b.tau([0.0])[0] == 100.0 and b.eta([0.0])[0] == np.inf
    np.testing.assert_allclose(b.gamma_dot([150.0]), 25.0)
    c = Cross(421.0, 0.01, 0.3)
    np.testing.assert_allclose(c.eta([1e-8]), 421.0, rtol=1e-6)


def test_herschel_bulkley_fit_recovers_its_parameters():
    true = HerschelBulkley(3e3, 250.0, 0.7)
    fit = HerschelBulkley.fit(G, true.tau(G))
    np.testing.assert_allclose([fit.tau_y, fit.K, fit.n], [3e3, 250.0, 0.7], rtol=1e-6)
    b = HerschelBulkley.fit(G, Bingham(50.0, 3.0).tau(G), bingham=True)
    np.testing.assert_allclose([b.tau_y, b.K, b.n], [50.0, 3.0, 1.0], rtol=1e-6)
    with pytest.raises(LawError, match="positive"):
        HerschelBulkley.fit([0.0, 1.0, 2.0], [1.0, 2.0, 3.0])


def test_regularisation_error_is_known_and_vanishes():
    law = Bingham(1e4, 500.0)
    for m in (1e2, 1e4, 1e6):
        r = law.regularised(m)
        err = np.abs(r.tau(G) - law.tau(G))
        np.testing.assert_allclose(err, 1e4 * np.exp(-m * G), rtol=1e-9, atol=1e-9)
        assert r.tau_y == 0.0 and np.isfinite(r.eta([0.0])[0])
        np.testing.assert_allclose(r.eta([0.0]), 500.0 + m * 1e4)  # finite viscosity m τ_y at rest
    assert law.regularised(10.0).describe()["m_s"] == 10.0
    with pytest.raises(LawError, match="regularisation"):
        law.regularised(0.0)


def test_table_law_follows_the_papers_recipe():
    tab = _table()
    law = TableLaw.from_table(tab)
    assert law.tau_y == pytest.approx(tab.tau_y_max) and law.rate_y == pytest.approx(tab.rate_y_max)
    below = G < law.rate_y
    np.testing.assert_allclose(law.tau(G[below]), tab.tau_y_max)  # the yield branch: τ = τ_y,max
    np.testing.assert_allclose(law.eta(G[below]), tab.tau_y_max / G[below])  # η_y,max
    # continuous at the transition, the viscous RVE branch above (at the table's rates)
    r = law.rate_y
    assert law.tau([r * (1 - 1e-9)])[0] == pytest.approx(law.tau([r * (1 + 1e-9)])[0], rel=1e-6)
    at = tab.gamma_dot > r
    np.testing.assert_allclose(law.tau(tab.gamma_dot[at]), tab.tau_RVE[at], rtol=1e-12)
    # ±1σ variants bracket the mean
    hi, lo = TableLaw.from_table(tab, sigma=1.0), TableLaw.from_table(tab, sigma=-1.0)
    assert np.all(hi.tau(G) >= law.tau(G) * (1 - 1e-12)) and np.all(lo.tau(G) <= law.tau(G) * (1 + 1e-12))
    # extrapolation: said, or refused
    assert "power law" in law.describe()["above_table"]
    strict = TableLaw.from_table(tab, extrapolate="refuse")
    with pytest.raises(LawError, match="above the table"):
        strict.tau([2000.0])


def test_table_law_from_the_hdf5_file(tmp_path):
    tab = _table()
    tab.save(tmp_path / "t.h5")
    a, b = TableLaw.from_table(tab), TableLaw.from_table(tmp_path / "t.h5")
    np.testing.assert_allclose(a.tau(G), b.tau(G))
    with pytest.raises(FileNotFoundError):
        TableLaw.from_table(tmp_path / "missing.h5")


@pytest.mark.parametrize("g, t, match", [
    ([1, 2, 3], [1, 3, 2], "decreases between rows 1 and 2"),
    ([1, 1, 3], [1, 2, 3], "increase strictly"),
    ([1, 2, 3], [1, np.nan, 3], "row 1"),
    ([1, 2, 3], [1, -2, 3], "row 1"),
    ([1], [1], "≥ 2 points"),
])
def test_bad_tables_are_refused_with_the_place(g, t, match):
    with pytest.raises(LawError, match=match):
        TableLaw(g, t)


def test_macro_laws_import_no_finite_elements():
    code = ("import sys, macro.laws, micro.table; "
            "assert not any(m.startswith(('dolfinx', 'petsc4py', 'gmsh')) for m in sys.modules), 'FE stack imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
