"""The rheology table: its rules on hand-made data, the file round trip, reading it
without DOLFINx, and the errors for bad tables."""

import subprocess
import sys

import numpy as np
import pytest

from micro.table import RheologyTable, TableError

G = np.array([0.01, 0.1, 1.0, 10.0, 100.0])


def _table(f_move=(0.2, 0.5, 0.9, 1.0, 1.0), R_f=(1.0, 0.99, 0.95, 0.5, 0.05), runs=1, noise=0.0):
    tau = np.array([2e3, 4e3, 8e3, 2e4, 2e5])
    rng = np.random.default_rng(0)
    eta = np.array([tau / G * 10 ** (noise * rng.normal(size=G.size)) for _ in range(runs)])
    return RheologyTable(gamma_dot=G, eta_runs=eta, tau_runs=eta * G, tau_fric_runs=eta * G * np.array(R_f),
                         R_f_runs=[R_f] * runs, f_move_runs=[f_move] * runs, seeds=list(range(runs)))


def test_rules_on_hand_made_data():
    t = _table()
    # f_move reaches 0.955 between 1 (0.9) and 10 (1.0) 1/s: 55 % of the way in log10
    assert t.rate_y_max == pytest.approx(10 ** 0.55)
    # τ interpolated log-log there: log10 τ = log10 8e3 + 0.55 (log10 2e4 − log10 8e3)
    assert t.tau_y_max == pytest.approx(10 ** (np.log10(8e3) + 0.55 * np.log10(2e4 / 8e3)))
    np.testing.assert_allclose(t.eta_y_max, t.tau_y_max / G)
    # the law: η_y,max below the transition, η_RVE above
    np.testing.assert_allclose(t.eta_law[:3], t.tau_y_max / G[:3])
    np.testing.assert_allclose(t.eta_law[3:], t.eta_RVE[3:])
    assert t.rate_yield_end == 1.0  # R_f ≥ 0.9 up to 1 1/s
    np.testing.assert_allclose(t.tau_y[:3], [2e3, 4e3, 8e3])
    assert np.all(np.isnan(t.tau_y[3:]))
    assert np.all(t.log_eta_std == 0)  # one arrangement


def test_spread_over_arrangements():
    t = _table(runs=5, noise=0.1)
    logs = np.log10(t.eta_runs)
    np.testing.assert_allclose(t.log_eta_std, logs.std(axis=0, ddof=1))
    np.testing.assert_allclose(t.eta_RVE, 10 ** logs.mean(axis=0))
    assert np.all(t.log_eta_std > 0)


def test_never_all_moving_gives_nan_and_says_so():
    t = _table(f_move=(0.2, 0.3, 0.4, 0.5, 0.6))
    assert np.isnan(t.rate_y_max) and np.isnan(t.tau_y_max)
    np.testing.assert_allclose(t.eta_law, t.eta_RVE)  # the law falls back to the viscous branch


def test_round_trip_and_reading_without_dolfinx(tmp_path):
    t = _table(runs=3, noise=0.05)
    p = tmp_path / "table.h5"
    t.save(p)
    back = RheologyTable.load(p)
    for k in t.ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(t, k))
    assert back.tau_y_max == t.tau_y_max
    code = ("import sys; from micro.table import RheologyTable; t = RheologyTable.load(sys.argv[1]); "
            "print(t.tau_y_max); assert 'dolfinx' not in sys.modules and 'petsc4py' not in sys.modules")
    out = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, check=True)
    assert float(out.stdout) == pytest.approx(t.tau_y_max)
    import h5py  # and the derived curves are there for any HDF5 reader

    with h5py.File(p) as h:
        np.testing.assert_allclose(h["derived/eta_law"][()], t.eta_law)
        assert h["derived/eta_law"].attrs["unit"] == "Pa s"


@pytest.mark.parametrize("kw, match", [
    (dict(gamma_dot=[0.1, 0.1, 1, 10, 100]), "increase strictly"),
    (dict(gamma_dot=[-0.1, 0.2, 1, 10, 100]), "positive"),
    (dict(eta_runs=[[1, 2, -3, 4, 5]]), "eta_runs must be positive"),
    (dict(eta_runs=[[1, 2, np.nan, 4, 5]]), "not finite"),
    (dict(eta_runs=[[1, 2, 3]]), "rates per run"),
])
def test_bad_tables_are_rejected_with_the_place(kw, match):
    base = dict(gamma_dot=G, eta_runs=[[1.0] * 5], tau_runs=[G], tau_fric_runs=[G], R_f_runs=[[1.0] * 5],
                f_move_runs=[[1.0] * 5], seeds=[0])
    base.update(kw)
    with pytest.raises(TableError, match=match):
        RheologyTable(**base)


def test_missing_or_foreign_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        RheologyTable.load(tmp_path / "nope.h5")
    (tmp_path / "junk.h5").write_text("not hdf5")
    with pytest.raises(TableError, match="not a readable HDF5"):
        RheologyTable.load(tmp_path / "junk.h5")
    import h5py

    with h5py.File(tmp_path / "other.h5", "w") as h:
        h.attrs["kind"] = "something else"
    with pytest.raises(TableError, match="not a cfpeek rheology table"):
        RheologyTable.load(tmp_path / "other.h5")


# --- implausible tables are refused on load, naming the file, the dataset and the value ----------

def _tampered(tmp_path, edit):
    import h5py

    p = tmp_path / "table.h5"
    _table(runs=2, noise=0.05).save(p)
    with h5py.File(p, "r+") as h:
        edit(h)
    return p


@pytest.mark.parametrize("edit, needle", [
    (lambda h: h["f_move_runs"].__setitem__((0, 2), 1.2), r"f_move_runs is outside \[0, 1\].*1\.2 in run 0 at 1 1/s"),
    (lambda h: h["R_f_runs"].__setitem__((1, 0), np.nan), "R_f_runs is not finite in run 1 at 0.01 1/s: nan"),
    (lambda h: h.attrs.__setitem__("f_move_all", np.nan), r"f_move_all must be a number in \(0, 1\], got nan"),
    (lambda h: h.attrs.__setitem__("R_f_yield", 1.5), r"R_f_yield must be a number in \(0, 1\], got 1.5"),
    (lambda h: h["eta_runs"].__setitem__((0, 3), 10 * h["eta_runs"][0, 3]), "eta_runs is not tau_runs / gamma_dot"),
    (lambda h: h["tau_fric_runs"].__setitem__((0, 1), -h["tau_fric_runs"][0, 1]), "tau_fric_runs must be ≥ 0"),
    (lambda h: h["R_f_runs"].__setitem__((0, 4), 0.5), "R_f_runs is not tau_fric_runs / tau_runs"),
    (lambda h: h["seeds"].__setitem__(0, -7), "seeds must be ≥ 0"),
    (lambda h: h.attrs.__setitem__("provenance", "{not json"), "unreadable content"),
    (lambda h: h.attrs.__delitem__("R_f_yield"), r"missing attributes \['R_f_yield'\]"),
])
def test_implausible_table_files_are_refused_naming_the_file(tmp_path, edit, needle):
    """f_move > 1, a NaN attribute, a scaled array, a negative friction stress ... in a
    table file: TableError naming the file, the dataset and the value (was: loaded, and
    straight into the law)."""
    p = _tampered(tmp_path, edit)
    with pytest.raises(TableError, match=needle) as err:
        RheologyTable.load(p)
    assert str(err.value).startswith(str(p))


def test_the_command_line_refuses_an_implausible_table_with_exit_2(tmp_path):
    p = _tampered(tmp_path, lambda h: h["f_move_runs"].__setitem__((0, 2), 1.2))
    out = subprocess.run([sys.executable, "-m", "macro.cli", "law", str(p)], capture_output=True, text=True)
    assert out.returncode == 2 and str(p) in out.stderr and "f_move_runs" in out.stderr, out.stderr


def test_what_physics_allows_is_not_refused():
    """f_move need not rise with the rate for one packing (seed 1 at the paper mesh:
    0.359 at 0.01, 0.333 at 0.0316 1/s); R_f can exceed 1 slightly where the springs
    carry the load (the shipped table's runs: up to 1.0034)."""
    from macro.data import shipped_table

    t = _table(f_move=(0.2, 0.359, 0.333, 1.0, 1.0), R_f=(1.003, 0.99, 0.95, 0.5, 0.05))
    assert t.f_move[2] < t.f_move[1]
    shipped = RheologyTable.load(shipped_table())
    assert 1.0 < shipped.R_f_runs.max() < 1.01
    assert np.any(np.diff(shipped.f_move_runs, axis=1) < 0)  # seed 1's dip, kept


@pytest.mark.parametrize("kw, match", [
    (dict(f_move_runs=[[0.2, 0.5, 1.0 + 1e-3, 1.0, 1.0]]), "f_move_runs is outside"),
    (dict(R_f_runs=[[1.2] * 5], tau_fric_runs=[1.2 * G]), r"R_f_runs is outside \[0, 1.05\]"),
    (dict(R_f_yield=0.0), "R_f_yield must be"),
    (dict(f_move_all=float("inf")), "f_move_all must be"),
    (dict(seeds=[0.5]), "seeds must be integers"),
])
def test_implausible_tables_are_refused_when_made(kw, match):
    base = dict(gamma_dot=G, eta_runs=[[1.0] * 5], tau_runs=[G], tau_fric_runs=[G], R_f_runs=[[1.0] * 5],
                f_move_runs=[[1.0] * 5], seeds=[0])
    base.update(kw)
    with pytest.raises(TableError, match=match):
        RheologyTable(**base)


def test_a_table_rounded_to_six_digits_by_hand_is_accepted():
    """Every number of a made table rounded to six significant digits, as a table typed
    or exported by hand would be: the identities then hold to ≈ 1e-5 and the table is
    accepted (a 1e-6 slack refused most such tables); a scaled η is still refused."""
    rng = np.random.default_rng(4)
    r6 = lambda a: np.array([float(f"{x:.6g}") for x in np.ravel(a)]).reshape(np.shape(a))  # noqa: E731
    for _ in range(200):
        g = np.sort(10 ** rng.uniform(-3, 3, 6))
        tau = np.sort(10 ** rng.uniform(3, 6, 6))
        R_f = rng.uniform(0.0, 1.0, 6)
        t = RheologyTable(gamma_dot=r6(g), eta_runs=[r6(tau / g)], tau_runs=[r6(tau)], tau_fric_runs=[r6(tau * R_f)],
                          R_f_runs=[r6(R_f)], f_move_runs=[r6(rng.uniform(0, 1, 6))], seeds=[0])
        assert t.n_runs == 1
    with pytest.raises(TableError, match="eta"):
        RheologyTable(gamma_dot=g, eta_runs=[10 * tau / g], tau_runs=[tau], tau_fric_runs=[tau * R_f], R_f_runs=[R_f],
                      f_move_runs=[rng.uniform(0, 1, 6)], seeds=[0])
