"""Temperature shift factors a_T, their fit from multi-temperature data, the CSV's
temperature column, and the proof that the RVE at (γ̇, T) is the RVE at (a_T γ̇, T_ref):
coarse RVE runs with the melt scaled by a_T against the shifted table."""

import math

import numpy as np
import pytest

from macro.laws import LawError, TableLaw
from micro.calibration import ViscosityData, fit, peek_380C, read_viscosity_csv
from micro.errors import DataError, InputError
from micro.fe import MPI
from micro.table import RheologyTable
from micro.temperature import (PEEK_E_A, PEEK_T_REF, R_GAS, WLF, Arrhenius, ShiftError, SpringThreshold,
                               fit_with_temperature, kelvin, melt_at_temperature, peek_shift)

COMM = MPI.COMM_WORLD
T_HOT = kelvin(420.0)  # a_T ≈ 0.454 with the default


# --------------------------------------------------------------------------------------
# a_T and its validation
# --------------------------------------------------------------------------------------


def test_shift_forms_and_their_validation():
    s = peek_shift()
    assert s.T_ref == PEEK_T_REF and s.E_a == PEEK_E_A
    assert s.a_T(PEEK_T_REF) == 1.0  # exactly, so the table at T_ref is the table
    T = kelvin(np.array([350.0, 400.0, 450.0]))
    np.testing.assert_allclose(s.a_T(T), np.exp(PEEK_E_A / R_GAS * (1 / T - 1 / PEEK_T_REF)), rtol=1e-13)
    assert np.all(np.diff(s.a_T(T)) < 0)  # the melt thins as it heats
    w = WLF(T_ref=PEEK_T_REF, C1=8.86, C2=101.6)
    assert w.a_T(PEEK_T_REF) == 1.0
    np.testing.assert_allclose(w.a_T(700.0), 10 ** (-8.86 * (700.0 - PEEK_T_REF) / (101.6 + 700.0 - PEEK_T_REF)))
    # Arrhenius is the WLF form with C2 = T_ref, C1 = E_a/(R ln10 T_ref)
    eq = WLF(T_ref=PEEK_T_REF, C1=PEEK_E_A / (R_GAS * math.log(10) * PEEK_T_REF), C2=PEEK_T_REF)
    np.testing.assert_allclose(eq.a_T(T), s.a_T(T), rtol=1e-12)
    with pytest.raises(ShiftError, match="singular at T_ref − C2 = 551.55 K"):
        w.a_T(551.0)
    with pytest.raises(ShiftError, match="temperature must be positive"):
        s.a_T(-10.0)
    with pytest.raises(ShiftError, match="E_a must be a finite number ≥ 0"):
        Arrhenius(T_ref=PEEK_T_REF, E_a=-1.0)
    with pytest.raises(ShiftError, match="C2"):
        WLF(T_ref=PEEK_T_REF, C1=8.86, C2=0.0)
    with pytest.raises(ShiftError, match="outside floating point"):
        Arrhenius(T_ref=PEEK_T_REF, E_a=1e9).a_T(300.0)
    assert kelvin(380.0) == PEEK_T_REF


def test_melt_at_temperature_scales_viscosity_and_times():
    a = 0.37
    g = np.logspace(-2, 4, 9)
    for kind in ("cross", "carreau-yasuda", "maxwell"):
        law = peek_380C(kind)
        hot = melt_at_temperature(law, a)
        for strain in (None, 0.01):
            np.testing.assert_allclose(hot.shear_viscosity(g, strain), a * law.shear_viscosity(a * g, strain),
                                       rtol=1e-12)
    m = melt_at_temperature(peek_380C("maxwell"), a)
    np.testing.assert_allclose(m.G, peek_380C("maxwell").G, rtol=0)  # moduli kept: b_T = 1
    with pytest.raises(ShiftError, match="a_T"):
        melt_at_temperature(peek_380C("cross"), 0.0)


# --------------------------------------------------------------------------------------
# The fit: time–temperature superposition of η(γ̇, T)
# --------------------------------------------------------------------------------------


def _synthetic(shift, temps_C, rates=np.logspace(-2, 3, 11), noise=0.0, seed=0):
    law = peek_380C("cross")
    T = kelvin(np.asarray(temps_C, float))
    G, TT = np.meshgrid(rates, T)
    a = shift.a_T(TT.ravel())
    eta = a * law.viscosity(a * G.ravel())
    if noise:
        eta = eta * 10 ** (noise * np.random.default_rng(seed).standard_normal(eta.size))
    return ViscosityData(G.ravel(), eta, source="synthetic", temperature=TT.ravel())


def test_fit_recovers_a_known_activation_energy():
    true = Arrhenius(T_ref=PEEK_T_REF, E_a=60e3)
    f = fit_with_temperature("cross", _synthetic(true, [360, 380, 400, 420]))
    assert f.shift.shift.T_ref == PEEK_T_REF  # the middle temperature (lower of the two middles)
    assert abs(f.shift.shift.E_a / 60e3 - 1) < 1e-8
    assert f.shift.rms_log10_a < 1e-10 and f.shift.rms_log10_eta < 1e-8
    np.testing.assert_allclose(f.law_at(T_HOT).eta0, true.a_T(T_HOT) * peek_380C("cross").eta0, rtol=1e-8)
    # with 1 % noise in η (0.0043 in log10): E_a within 3 %, and the residual says how good
    n = fit_with_temperature("cross", _synthetic(true, [360, 380, 400, 420], noise=0.0043))
    assert abs(n.shift.shift.E_a / 60e3 - 1) < 0.03
    assert 0.002 < n.shift.rms_log10_eta < 0.008
    # WLF data are recovered by the WLF form (C2 kept above T_ref − min T of the data)
    w = WLF(T_ref=PEEK_T_REF, C1=5.0, C2=150.0)
    fw = fit_with_temperature("cross", _synthetic(w, [350, 365, 380, 400, 430]), form="wlf")
    assert abs(fw.shift.shift.C1 / 5 - 1) < 1e-6 and abs(fw.shift.shift.C2 / 150 - 1) < 1e-6
    # the Maxwell modes at the 1 % start-up strain shift too (their fit to Cross data is not exact)
    fm = fit_with_temperature("maxwell", _synthetic(true, [360, 380, 400]), n_modes=4)
    assert abs(fm.shift.shift.E_a / 60e3 - 1) < 0.01 and fm.strain == 0.01


def test_fit_refuses_what_it_cannot_do():
    one = _synthetic(peek_shift(), [380])
    with pytest.raises(InputError, match="≥ 2 temperatures"):
        fit_with_temperature("cross", one)
    two = _synthetic(peek_shift(), [380, 400])
    with pytest.raises(ShiftError, match="WLF fit .* needs data at ≥ 3 temperatures"):
        fit_with_temperature("cross", two, form="wlf")
    with pytest.raises(InputError, match="T_ref = 600 K is not one of the data's temperatures"):
        fit_with_temperature("cross", two, T_ref=600.0)
    with pytest.raises(InputError, match="at 2 temperatures .* an isothermal fit needs one"):
        fit("cross", two)
    stiffening = _synthetic(Arrhenius(T_ref=PEEK_T_REF, E_a=50e3), [380, 400])
    flipped = ViscosityData(stiffening.gamma_dot, stiffening.eta, temperature=stiffening.temperature[::-1].copy())
    with pytest.raises(Exception, match="rises with temperature"):
        fit_with_temperature("cross", flipped)


# --------------------------------------------------------------------------------------
# The CSV with and without a temperature column
# --------------------------------------------------------------------------------------


def test_csv_with_and_without_a_temperature_column(tmp_path):
    tmp_path = COMM.bcast(tmp_path, root=0)
    plain = tmp_path / f"plain{COMM.rank}.csv"
    plain.write_text("# 380 °C\nshear_rate_1_per_s,viscosity_Pa_s\n1,420\n0.1,421\n10,410\n", encoding="utf-8")
    d = read_viscosity_csv(plain)
    assert d.temperature is None and d.temperatures.size == 0
    np.testing.assert_array_equal(d.gamma_dot, [0.1, 1, 10])
    assert fit("cross", plain).law == fit("cross", d).law
    data = _synthetic(Arrhenius(T_ref=PEEK_T_REF, E_a=60e3), [360, 380, 400])
    rows = "\n".join(f"{T - 273.15:.6f},{g:.17g},{e:.17g}" for g, e, T in
                     zip(data.gamma_dot, data.eta, data.temperature))
    multi = tmp_path / f"multi{COMM.rank}.csv"
    multi.write_text(f"# synthetic\ntemperature_C,shear_rate_1_per_s,viscosity_Pa_s\n{rows}\n", encoding="utf-8")
    m = read_viscosity_csv(multi)
    np.testing.assert_allclose(m.temperatures, kelvin(np.array([360.0, 380, 400])), rtol=1e-12)
    f = fit_with_temperature("cross", multi)
    assert abs(f.shift.shift.E_a / 60e3 - 1) < 1e-6
    kcol = tmp_path / f"kelvin{COMM.rank}.csv"
    kcol.write_text("temperature_K,shear_rate_1_per_s,viscosity_Pa_s\n653.15,1,420\n653.15,10,410\n", "utf-8")
    assert read_viscosity_csv(kcol).temperatures.tolist() == [653.15]
    assert fit("cross", kcol).law.kind in ("cross", "newtonian")  # one temperature: the isothermal fit takes it
    both = tmp_path / f"both{COMM.rank}.csv"
    both.write_text("temperature_C,temperature_K,shear_rate_1_per_s,viscosity_Pa_s\n380,653.15,1,420\n", "utf-8")
    with pytest.raises(DataError, match="both temperature_C and temperature_K"):
        read_viscosity_csv(both)
    bad = tmp_path / f"bad{COMM.rank}.csv"
    bad.write_text("temperature_C,shear_rate_1_per_s,viscosity_Pa_s\n380,1,420\n-300,10,410\n", "utf-8")
    with pytest.raises(DataError, match="row 3, column temperature_C: -300.0 is not a temperature above"):
        read_viscosity_csv(bad)
    nan = tmp_path / f"nan{COMM.rank}.csv"
    nan.write_text("temperature_C,shear_rate_1_per_s,viscosity_Pa_s\nhot,1,420\n", "utf-8")
    with pytest.raises(DataError, match="column temperature_C: not a number"):
        read_viscosity_csv(nan)


# --------------------------------------------------------------------------------------
# The proof: the RVE with the melt scaled by a_T against the shifted table
# --------------------------------------------------------------------------------------

RATES = np.array([0.01, 0.3, 4.0, 100.0])  # the yield branch, the transition, the viscous branch


@pytest.fixture(scope="module")
def models():
    from micro.rve import RVEModel, RVESetup

    a = peek_shift().a_T(T_HOT)
    ref = RVEModel(RVESetup(), law="maxwell", mesh="coarse", comm=COMM)
    hot = RVEModel(RVESetup(), law=melt_at_temperature(peek_380C("maxwell"), a), mesh="coarse", comm=COMM)
    yield a, ref, hot
    ref.close()
    hot.close()


def _same(x, y, scale):
    """x = y to 1e-9 of ``scale`` (an array broadcast against them, or a number)."""
    x, y = np.asarray(x), np.asarray(y)
    err = np.abs(x - y) / np.broadcast_to(np.reshape(scale, np.shape(scale) + (1,) * (x.ndim - np.ndim(scale))),
                                          x.shape)
    assert np.all(err <= 1e-9), f"relative difference {err.max():.3g}"


def test_rve_at_temperature_is_the_reference_at_the_shifted_rate(models):
    a, ref, hot = models
    for analysis in ("quasi-steady", "transient"):
        kw = dict(analysis=analysis, n_steps=8, F_s=0.01, show_progress=False)
        r = ref.run(a * RATES, **kw)  # the reference melt at a_T γ̇
        h = hot.run(RATES, **kw)  # the melt at T (η, λ times a_T) at γ̇
        _same(h.tau_RVE, r.tau_RVE, r.tau_RVE)  # the same stresses, to round-off relative to τ
        _same(h.tau_fric, r.tau_fric, r.tau_RVE)
        np.testing.assert_array_equal(h.f_move, r.f_move)
        _same(h.U * a, r.U, np.abs(r.U).max())  # the fibres' velocities scale by 1/a_T
        if analysis == "transient":
            _same(h.displacement, r.displacement, np.abs(r.displacement).max())  # the same path in strain
        # and the table at T is the shifted reference table
        tab = RheologyTable.from_results([r]).at_temperature(T_HOT, peek_shift())
        tab_hot = RheologyTable.from_results([h])
        np.testing.assert_allclose(tab.gamma_dot, tab_hot.gamma_dot, rtol=1e-14)
        _same(tab.tau_runs, tab_hot.tau_runs, tab_hot.tau_runs)
        np.testing.assert_allclose(tab.eta_runs, tab_hot.eta_runs, rtol=1e-9)
        assert tab.provenance["temperature"]["a_T"] == a


def test_a_temperature_dependent_threshold_is_a_shift_of_rate_and_stress(models):
    a, ref, hot = models
    F_N = lambda T: 0.2 * (1 + (T - PEEK_T_REF) / 100.0)  # noqa: E731  µN/µm, rising with T (fibre contact)
    th = SpringThreshold(F_N=F_N, mu_f=0.05)
    r_F = th.F_s(T_HOT) / 0.01
    assert r_F == pytest.approx(1.4)
    g_ref = RATES * a / r_F  # the table's rates: the state at T is the reference's at a_T γ̇ / r
    q = ref.run(g_ref, analysis="quasi-steady", F_s=0.01, show_progress=False)
    h = hot.run(RATES, analysis="quasi-steady", F_s=th.F_s(T_HOT), show_progress=False)
    tab = RheologyTable.from_results([q]).at_temperature(T_HOT, peek_shift(), th)
    np.testing.assert_allclose(tab.gamma_dot, RATES, rtol=1e-14)
    _same(tab.tau_runs[0], h.tau_RVE, h.tau_RVE)
    np.testing.assert_array_equal(tab.f_move_runs[0], h.f_move)
    # with the melt's memory a change of F_s is not a shift: refused, naming why
    t = ref.run(g_ref, analysis="transient", n_steps=4, F_s=0.01, show_progress=False)
    with pytest.raises(ShiftError, match="melt has memory .* relaxation times would have to shift"):
        RheologyTable.from_results([t]).at_temperature(T_HOT, peek_shift(), th)
    # the same threshold at every T: allowed on the transient table (r = 1), a pure rate shift
    RheologyTable.from_results([t]).at_temperature(T_HOT, peek_shift(), SpringThreshold(F_N=0.2, mu_f=0.05))


_MPI_CODE = """
import json
import numpy as np
from micro.calibration import peek_380C
from micro.rve import RVEModel, RVESetup
from micro.table import RheologyTable
from micro.temperature import kelvin, melt_at_temperature, peek_shift
rates = np.array([0.01, 0.3, 4.0, 100.0])
a = peek_shift().a_T(kelvin(420.0))
ref = RVEModel(RVESetup(), law="maxwell", mesh="coarse")
hot = RVEModel(RVESetup(), law=melt_at_temperature(peek_380C("maxwell"), a), mesh="coarse")
h = hot.run(rates, F_s=0.01, show_progress=False)
tab = RheologyTable.from_results([ref.run(a * rates, F_s=0.01, show_progress=False)]).at_temperature(
    kelvin(420.0), peek_shift())
from micro.fe import MPI
if MPI.COMM_WORLD.rank == 0:  # one line of JSON, not one per rank
    print(json.dumps({"hot": h.tau_RVE.tolist(), "table": tab.tau_runs[0].tolist(), "f_move": h.f_move.tolist()}))
"""


def test_one_and_two_ranks_give_the_same_shift(mpiexec, models):
    from conftest import mpi_job

    if COMM.size > 1:
        pytest.skip("runs its own two ranks")
    job = mpi_job(mpiexec, 2, _MPI_CODE)  # runs while this process computes the serial answer
    a, ref, hot = models
    h = hot.run(RATES, F_s=0.01, analysis="quasi-steady", show_progress=False)
    two = job.json()
    _same(two["hot"], h.tau_RVE, h.tau_RVE)
    _same(two["table"], h.tau_RVE, h.tau_RVE)
    assert two["f_move"] == h.f_move.tolist()


# --------------------------------------------------------------------------------------
# The table and its law at T_ref and at T
# --------------------------------------------------------------------------------------


def _table():
    from macro.data import shipped_table

    return RheologyTable.load(shipped_table())


def test_table_law_at_the_reference_temperature_is_the_table_law():
    tab = _table()
    base = TableLaw.from_table(tab)
    same = TableLaw.from_table(tab, temperature=PEEK_T_REF, shift=peek_shift())
    g = np.logspace(-4, 4, 41)
    np.testing.assert_array_equal(same.tau(g), base.tau(g))  # a_T = 1 exactly: bit for bit
    np.testing.assert_array_equal(same.gamma_dot(base.tau(g)), base.gamma_dot(base.tau(g)))
    assert same.tau_y == base.tau_y and same.rate_y == base.rate_y
    # at T: τ(γ̇, T) = τ_ref(a_T γ̇), the yield stress kept, the transition at γ̇_t/a_T
    a = peek_shift().a_T(T_HOT)
    hot = TableLaw.from_table(tab, temperature=T_HOT, shift=peek_shift())
    np.testing.assert_allclose(hot.tau(g), base.tau(a * g), rtol=1e-12)
    assert hot.tau_y == pytest.approx(base.tau_y, rel=1e-12)
    assert hot.rate_y == pytest.approx(base.rate_y / a, rel=1e-12)
    assert "at 693.15 K" in hot.source
    with pytest.raises(LawError, match="needs both temperature"):
        TableLaw.from_table(tab, temperature=T_HOT)


def test_table_shift_refusals_and_round_trip(tmp_path):
    tab = _table()
    hot = tab.at_temperature(T_HOT, peek_shift())
    with pytest.raises(ShiftError, match="already shifted"):
        hot.at_temperature(T_HOT, peek_shift())
    with pytest.raises(ShiftError, match="ShiftFactor"):
        tab.at_temperature(T_HOT, 0.5)
    with pytest.raises(ShiftError, match="singular"):
        tab.at_temperature(500.0, WLF(T_ref=PEEK_T_REF, C1=8.86, C2=101.6))
    with pytest.raises(ShiftError, match="mu_f at 693.15 K must be positive"):
        tab.at_temperature(T_HOT, peek_shift(), SpringThreshold(F_N=0.2, mu_f=lambda T: 0.0))
    bare = RheologyTable(gamma_dot=tab.gamma_dot, eta_runs=tab.eta_runs, tau_runs=tab.tau_runs,
                         tau_fric_runs=tab.tau_fric_runs, R_f_runs=tab.R_f_runs, f_move_runs=tab.f_move_runs,
                         seeds=tab.seeds)
    with pytest.raises(ShiftError, match="does not record its runs' spring threshold"):
        bare.at_temperature(T_HOT, peek_shift(), SpringThreshold(F_N=0.2, mu_f=0.05))
    p = COMM.bcast(tmp_path, root=0) / f"hot{COMM.rank}.h5"
    hot.save(p)
    back = RheologyTable.load(p)
    np.testing.assert_array_equal(back.gamma_dot, hot.gamma_dot)
    assert back.provenance["temperature"]["T_K"] == T_HOT
