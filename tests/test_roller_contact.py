"""The roller, the pressure-driven squeeze, intimate contact and the process window,
against closed forms."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from macro.intimate_contact import (CantorSurface, RectangularSurface, critical_speed, intimate_contact,
                                    lee_springer_newtonian)
from macro.laws import Bingham, HerschelBulkley, LawError, Newtonian, PowerLaw
from macro.process_window import ProcessWindow, process_window, required_pressure
from macro.roller import CompliantRoller, RigidRoller, Tape, roller_pass
from macro.thin_film import FlowCurve, squeeze, squeeze_under_pressure

H, W = 0.14e-3, 6.35e-3 / 2
SURF = RectangularSurface(a0=5e-6, b0=20e-6, w0=20e-6)


# --- the roller ---------------------------------------------------------------------------

def test_compliant_roller_hertz_footprint_and_profiles():
    r = CompliantRoller(pressure=180e3, radius=0.03, modulus=4e6)
    a = 8 * 0.03 * 180e3 / (math.pi * 4e6)
    assert r.half_contact == pytest.approx(a, rel=1e-14)
    rp = roller_pass(r, Tape(), 0.1)
    assert rp.contact_length == pytest.approx(2 * a) and rp.t_end == pytest.approx(2 * a / 0.1)
    assert rp.force_per_length == pytest.approx(2 * a * 180e3)
    # the same footprint from the force: F′ = π E* a²/(4R)
    rf = CompliantRoller(pressure=None, force=rp.force_per_length, radius=0.03, modulus=4e6)
    assert rf.half_contact == pytest.approx(a, rel=1e-12) and rf.mean_pressure == pytest.approx(180e3, rel=1e-12)
    # both profiles have the mean p̄; the Hertz one peaks at 4p̄/π
    hz = roller_pass(CompliantRoller(profile="hertz"), Tape(), 0.1)
    for q in (rp, hz):
        assert quad(q.pressure, 0, q.t_end, limit=200)[0] / q.t_end == pytest.approx(180e3, rel=1e-6)
    assert hz.pressure(hz.t_end / 2) == pytest.approx(4 * 180e3 / math.pi)
    assert rp.pressure(-1.0) == 0.0 and rp.pressure(2 * rp.t_end) == 0.0


def test_rigid_roller_gap_history():
    rr = RigidRoller(gap=0.11e-3, radius=0.03)
    rp = roller_pass(rr, Tape(), 0.05)
    L = math.sqrt(0.03**2 - (0.03 - 0.03e-3) ** 2)
    assert rp.contact_length == pytest.approx(L) and rp.t_end == pytest.approx(L / 0.05)
    assert rp.gap(0.0) == pytest.approx(H, rel=1e-12) and rp.gap(rp.t_end) == pytest.approx(0.11e-3, rel=1e-12)
    t = np.linspace(0.01, 0.99, 7) * rp.t_end
    e = 1e-7 * rp.t_end
    fd = (rp.gap(t + e) - rp.gap(t - e)) / (2 * e)
    np.testing.assert_allclose(rp.gap_rate(t), fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    assert np.all(rp.gap_rate(t) < 0)


def test_roller_inputs_are_checked():
    with pytest.raises(LawError, match="not below the tape thickness"):
        roller_pass(RigidRoller(gap=0.2e-3), Tape(), 0.1)
    with pytest.raises(LawError, match="not both"):
        CompliantRoller(pressure=1e5, force=100.0)
    with pytest.raises(LawError, match="line contact does not hold"):
        roller_pass(CompliantRoller(pressure=5e6, modulus=4e6), Tape(), 0.1)
    with pytest.raises(LawError, match="placement speed"):
        roller_pass(CompliantRoller(), Tape(), -1.0)
    with pytest.raises(LawError, match="tape width"):
        Tape(width=0.0)
    with pytest.raises(LawError, match="prescribes the pressure"):
        roller_pass(CompliantRoller(), Tape(), 0.1).gap(0.0)


# --- the pressure-driven squeeze ---------------------------------------------------------------

@pytest.mark.parametrize("law", [Newtonian(421.0), PowerLaw(2e3, 0.4), Bingham(5e3, 300.0),
                                 HerschelBulkley(3e3, 800.0, 0.6)])
def test_tabulated_closing_speed_inverts_the_exact_load(law):
    curve = FlowCurve(law)
    for V in (1e-7, 1e-5, 1e-3):
        F = squeeze(law, H, W, V, n=400).F
        assert curve.closing_speed(H, W, F) == pytest.approx(V, rel=2e-4)
    if law.tau_y > 0:
        assert curve.closing_speed(H, W, 0.999 * 2 * law.tau_y * W**2 / H) == 0.0


def test_newtonian_strip_under_constant_pressure():
    """F = 2Wp = 8ηVW³/h³ with W h = A: h⁻⁴ = h₀⁻⁴ + p t/(η A²)."""
    law, p = Newtonian(421.0), 1.8e5
    res = squeeze_under_pressure(law, H, W, lambda t: p, 0.2, n_steps=40)
    A = W * H
    np.testing.assert_allclose(res.h, (H**-4 + p * res.t / (421.0 * A**2)) ** -0.25, rtol=2e-3)


def test_yield_stress_strip_stops_where_the_pressure_meets_sigma_y():
    """p = σ_y = τ_y W/h with W h = A: h_stop = (τ_y A/p)^{1/2}."""
    law = Bingham(2e3, 50.0)
    A = W * H
    p = 1.5 * 2e3 * W / H
    res = squeeze_under_pressure(law, H, W, lambda t: p, 5000.0, n_steps=20)
    h_stop = math.sqrt(2e3 * A / p)
    assert res.h[-1] == pytest.approx(h_stop, rel=1e-3) and np.all(res.h >= h_stop * (1 - 1e-9))
    below = squeeze_under_pressure(law, H, W, lambda t: 0.99 * 2e3 * W / H, 1.0, n_steps=4)
    assert not below.flowing.any()


# --- intimate contact ----------------------------------------------------------------------

def test_newtonian_rectangles_follow_lee_and_springer():
    eta, p = 8000.0, 1.8e5
    ic = intimate_contact(Newtonian(eta), SURF, lambda t: p, 3.0, n_steps=60)
    np.testing.assert_allclose(ic.D_ic, lee_springer_newtonian(SURF, eta, p * ic.t), atol=5e-5)
    r = SURF.period / SURF.b0
    t_full = (r**5 - 1) / (5 * r * (SURF.a0 / SURF.b0) ** 2 * p / eta)
    assert ic.t_full == pytest.approx(t_full, rel=1e-3) and ic.D_ic[0] == pytest.approx(0.5)
    assert np.all(np.diff(ic.D_ic) >= -1e-15) and ic.final == 1.0 and not ic.stalled


def test_lee_and_springer_under_the_hertz_pressure_of_a_roller():
    eta = 2000.0
    rp = roller_pass(CompliantRoller(profile="hertz"), Tape(), 0.05)
    ic = intimate_contact(Newtonian(eta), SURF, rp.pressure, rp.t_end, n_steps=40)
    I = np.array([quad(rp.pressure, 0, t, limit=200)[0] for t in ic.t])
    np.testing.assert_allclose(ic.D_ic, lee_springer_newtonian(SURF, eta, I), atol=2e-4)


def test_a_yield_stress_stops_the_asperities():
    """The asperity stops when p L₀ = 2τ_y(b/2)²/a with a b = a₀b₀: b³ = 2 p L₀ a₀ b₀/τ_y."""
    ty, p = 5e4, 1e5
    law = Bingham(ty, 8000.0)
    F_y0 = 2 * ty * (SURF.b0 / 2) ** 2 / SURF.a0
    ic = intimate_contact(law, SURF, lambda t: 0.9 * F_y0 / SURF.period, 10.0, n_steps=10)
    assert ic.stalled and np.all(ic.D_ic == SURF.D_ic0)  # below the asperity's yield load: no contact gained
    ic = intimate_contact(law, SURF, lambda t: p, 300.0, n_steps=30)
    b_stop = (2 * p * SURF.period * SURF.a0 * SURF.b0 / ty) ** (1 / 3)
    assert ic.final == pytest.approx(b_stop / SURF.period, rel=1e-3) and ic.stalled and ic.t_full is None
    # the same pressure with the Newtonian branch alone reaches full contact
    assert intimate_contact(Newtonian(8000.0), SURF, lambda t: p, 300.0, n_steps=30).t_full is not None


def test_cantor_surface_stage_times_are_stefan_squeezes():
    c = CantorSurface(D=1.4, f=1.5, h0=10e-6, L0=200e-6, n_gen=6)
    eta, p = 5000.0, 2e5
    st = c.stages()
    assert len(st) == 6 and st[0].width * st[0].n_per_L0 / c.L0 == pytest.approx(c.D_ic0)
    # each stage: rectangles widen f-fold, their area kept; the next is taller by the layer left
    for k, (a, b) in enumerate(zip(st[:-1], st[1:])):
        n_b = c.n_gen - 1 - k  # the generation of stage b
        assert b.height == pytest.approx(c.h0 / c.f**n_b + a.height / c.f)
        assert a.width_end * a.n_per_L0 == pytest.approx(b.width * b.n_per_L0)  # covers the tops below
    t_exact = sum((c.f**5 - 1) * eta * s.width**3 / (5 * (p * c.L0 / s.n_per_L0) * s.height**2) for s in st)
    ic = intimate_contact(Newtonian(eta), c, lambda t: p, 2 * t_exact, n_steps=50)
    assert ic.t_full == pytest.approx(t_exact, rel=2e-3)
    assert ic.D_ic[0] == pytest.approx(c.f**-6) and np.all(np.diff(ic.D_ic) >= -1e-15) and ic.final == 1.0
    assert sorted(set(ic.stage.tolist())) == list(range(6))


def test_critical_speed_of_a_newtonian_contact_scales_with_the_pressure_integral():
    eta = 3000.0
    law = Newtonian(eta)
    r = SURF.period / SURF.b0
    # uniform 180 kPa over the footprint: full contact when p t = (r⁵ − 1) η/(5 r (a₀/b₀)²)
    L = roller_pass(CompliantRoller(), Tape(), 1.0).contact_length
    U_exact = L * 180e3 * 5 * r * (SURF.a0 / SURF.b0) ** 2 / ((r**5 - 1) * eta)
    U = critical_speed(law, SURF, lambda U: roller_pass(CompliantRoller(), Tape(), U), rtol=1e-4)
    assert U == pytest.approx(U_exact, rel=2e-3)
    assert critical_speed(Bingham(1e6, 1.0), SURF, lambda U: roller_pass(CompliantRoller(), Tape(), U)) is None


def test_surface_inputs_are_checked():
    with pytest.raises(LawError, match="fractal dimension"):
        CantorSurface(D=2.1, f=1.5, h0=1e-5, L0=1e-4)
    with pytest.raises(LawError, match="scaling ratio"):
        CantorSurface(D=1.5, f=0.9, h0=1e-5, L0=1e-4)
    with pytest.raises(LawError, match="a0"):
        RectangularSurface(a0=-1e-6, b0=1e-5, w0=1e-5)
    with pytest.raises(LawError, match="contact pressure"):
        intimate_contact(Newtonian(1e3), SURF, lambda t: -1.0, 1.0)
    with pytest.raises(LawError, match="speed bracket"):
        critical_speed(Newtonian(1e3), SURF, lambda U: roller_pass(CompliantRoller(), Tape(), U), lo=1.0, hi=0.1)
    with pytest.raises(LawError, match="pressure bracket"):
        required_pressure(Newtonian(1e3), Tape(), SURF, 0.1, p_min=1e6, p_max=1e5)


# --- the process window ---------------------------------------------------------------------

def test_process_window_trends_and_the_yield_threshold(tmp_path):
    law = Bingham(2e3, 2000.0)
    tape = Tape()
    speeds, pressures = np.array([0.01, 0.1]), np.array([30e3, 50e3, 120e3, 400e3])
    win = process_window(law, tape, speeds, pressures, surface=SURF, find_required=True)
    assert win.sigma_y == pytest.approx(2e3 * W / H)
    below = pressures < win.sigma_y
    assert below.sum() == 1 and win.flow_threshold == win.sigma_y  # 30 kPa < σ_y = 45 kPa
    assert not win.flows[below].any() and np.all(win.thickness_reduction[below] == 0)
    assert win.flows[~below].all()
    assert np.all(np.diff(win.thickness_reduction[~below], axis=1) < 0)  # faster: less squeeze
    assert np.all(np.diff(win.D_ic, axis=0) >= 0) and np.all(np.diff(win.D_ic, axis=1) <= 0)
    assert np.all(win.spreading >= 0) and np.all(np.isfinite(win.peak_rate))
    # the required pressure is where full contact begins
    for j, U in enumerate(speeds):
        pr = win.required_pressure[j]
        assert math.isfinite(pr)
        rp = roller_pass(CompliantRoller(pressure=pr * 1.002), tape, U)
        assert intimate_contact(law, SURF, rp.pressure, rp.t_end, n_steps=40).t_full is not None
        rp = roller_pass(CompliantRoller(pressure=pr * 0.99), tape, U)
        assert intimate_contact(law, SURF, rp.pressure, rp.t_end, n_steps=40).t_full is None
    win.save(tmp_path / "w.h5")
    back = ProcessWindow.load(tmp_path / "w.h5")
    np.testing.assert_array_equal(back.D_ic, win.D_ic)
    np.testing.assert_array_equal(back.required_pressure, win.required_pressure)
    assert back.flows.dtype == bool and back.params["law"] == law.describe()
    assert not list(tmp_path.glob("*.tmp*"))
    with pytest.raises(LawError, match="speeds"):
        process_window(law, tape, [], pressures)
    with pytest.raises(LawError, match="needs a surface"):
        process_window(law, tape, speeds, pressures, find_required=True)
    assert math.isinf(required_pressure(Bingham(1e7, 1.0), tape, SURF, 0.1))


@pytest.mark.parametrize("Bn", [0.0, 1e-3, 1.0, 1e2, 1e4])
def test_bingham_numbers_up_to_1e4_give_finite_histories(Bn):
    """Bn = τ_y h/(η V): the squeeze under a pressure well above σ_y at every Bn."""
    eta, V = 1000.0, 1e-3
    ty = Bn * eta * V / H
    law = Bingham(ty, eta) if ty > 0 else Newtonian(eta)
    p = max(3 * ty * W / H, 1e5)
    res = squeeze_under_pressure(law, H, W, lambda t: p, 0.05, n_steps=10)
    assert np.all(np.isfinite(res.h)) and np.all(np.isfinite(res.gamma_dot_max)) and res.h[-1] < H
    ic = intimate_contact(law, SURF, lambda t: p, 0.05, n_steps=10)
    assert np.all(np.isfinite(ic.D_ic)) and np.all((ic.D_ic > 0) & (ic.D_ic <= 1))


def test_half_the_thickness_squeezed_out_and_rates_to_2500():
    law = Newtonian(421.0)
    A = W * H
    p = 20e6  # a metal roller
    t_half = ((H / 2) ** -4 - H**-4) * 421.0 * A**2 / p  # h⁻⁴ = h₀⁻⁴ + p t/(η A²)
    res = squeeze_under_pressure(law, H, W, lambda t: p, t_half, n_steps=20)
    assert res.h[-1] == pytest.approx(H / 2, rel=3e-3)
    assert res.gamma_dot_max.max() > 2500  # wall rates through the range the paper quotes
    assert np.all(np.isfinite(res.gamma_dot_max))


# --- the shipped table and the example -----------------------------------------------------

def test_shipped_table_is_the_paper_sweeps_table():
    from conftest import ROOT

    from macro.data import shipped_table

    bench = ROOT / "bench" / "results" / "rve_paper" / "table.h5"
    assert shipped_table().read_bytes() == bench.read_bytes()  # one table, two places: kept identical


def test_atp_squeeze_example(tmp_path):
    import json
    import sys

    from conftest import ROOT, run_cmd

    out = tmp_path / "atp"
    p = run_cmd([sys.executable, str(ROOT / "examples" / "atp_squeeze.py"), "--quick", "--out", str(out)])
    s = json.loads((out / "summary.json").read_text())
    narrow = s["tapes"]["6.35 mm"]
    # 180 kPa is below the table law's σ_y of a 6.35 mm tape: it does not spread; the Newtonian tape does
    assert narrow["table law"]["sigma_y_Pa"] > 180e3 and narrow["table law"]["thickness_reduction"] == 0.0
    assert narrow["Newtonian"]["thickness_reduction"] > 0
    assert s["tapes"]["12.7 mm"]["table law"]["sigma_y_Pa"] == pytest.approx(2 * narrow["table law"]["sigma_y_Pa"])
    win = ProcessWindow.load(out / "window_table.h5")
    assert win.D_ic.shape == (4, 4) and (out / "window.png").stat().st_size > 20_000
    assert (out / "pass.png").stat().st_size > 10_000 and "pressure for D_ic = 1" in p.stdout


def test_atomic_writes_leave_a_readable_file_and_nothing_on_failure(tmp_path):
    import os
    import stat

    from micro.io import atomic_path

    target = tmp_path / "r.json"
    with atomic_path(target) as tmp:
        tmp.write_text("{}")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask  # not the private mode of mkstemp
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "{}" and [p.name for p in tmp_path.iterdir()] == ["r.json"]


def test_review_edge_cases_give_clear_errors_or_right_flags():
    """march refuses a stop width it has already passed and unordered times; a table
    law that refuses to extrapolate still has a flow curve; a Hertz footprint past
    a/R = 0.5 is refused and the window marks such pressures invalid; the yield limit
    is reported as a stall under a Hertzian pressure too."""
    from macro.laws import TableLaw
    from macro.thin_film import march

    curve = FlowCurve(Newtonian(1e3))
    with pytest.raises(LawError, match="W_stop"):
        march(curve, H, W, lambda t, w: 1e6, np.linspace(0, 1, 3), W_stop=0.9 * W)
    with pytest.raises(LawError, match="output times"):
        march(curve, H, W, lambda t, w: 1e6, np.array([0.0, 1.0, 0.5]))
    g = np.logspace(-1, 3, 9)
    strict = TableLaw(g, 1e3 * g**0.8, extrapolate="refuse")
    assert FlowCurve(strict).rate_hi == pytest.approx(1e3)
    res = squeeze_under_pressure(strict, H, W, lambda t: 2e5, 1e-3, n_steps=4)
    assert np.all(np.isfinite(res.h))
    r = CompliantRoller(pressure=1.0)
    with pytest.raises(LawError, match="line contact does not hold"):
        roller_pass(CompliantRoller(pressure=1.01 * r.max_pressure), Tape(), 0.1)
    win = process_window(Newtonian(1e3), Tape(), [0.1], [1e5, 2 * r.max_pressure])
    assert win.valid.tolist() == [[True], [False]] and np.isnan(win.thickness_reduction[1, 0])
    law = Bingham(5e4, 10.0)
    for prof in ("uniform", "hertz"):
        rp = roller_pass(CompliantRoller(profile=prof), Tape(), 1e-3)
        ic = intimate_contact(law, SURF, rp.pressure, rp.t_end, n_steps=40)
        assert ic.stalled and ic.final < 1, prof
    hz = process_window(Bingham(2e3, 2000.0), Tape(), [0.1], [0.9 * 2e3 * W / H], roller_kw={"profile": "hertz"})
    assert hz.flow_threshold == pytest.approx(math.pi / 4 * hz.sigma_y) and hz.flows[0, 0]  # the peak exceeds σ_y


def test_a_process_run_builds_one_flow_curve_per_law(tmp_path, monkeypatch):
    """The [process] stage builds the flow curve of each law once and passes it to every
    width and stage (passes, rigid passes, critical speed, window, required pressure);
    a curve of another law is refused."""
    import macro.thin_film as tf
    from macro.data import shipped_table
    from macro.pipeline import _process
    from macro.scene import parse_scene
    from micro.table import RheologyTable

    built = []
    init = tf.FlowCurve.__init__

    def counted(self, law, **kw):
        built.append(law)
        init(self, law, **kw)

    monkeypatch.setattr(tf.FlowCurve, "__init__", counted)
    scene = parse_scene('name = "curves"\n[table]\nsource = "shipped"\n[process]\nwidths = [6.35e-3, 12.7e-3]\n'
                        'speeds = [0.1]\npressures = [1e5]\nn_steps = 4\n[process.surface]\nkind = "rectangular"\n')
    summary, _ = _process(scene, RheologyTable.load(shipped_table()), tmp_path, {}, progress=False)
    assert len(built) == 2 and len(summary["passes"]["12.7 mm"]) == 2 and summary["critical_speed_m_per_s"]
    with pytest.raises(LawError, match="another law"):
        process_window(Newtonian(1e3), Tape(), [0.1], [1e5], curve=FlowCurve(Newtonian(2e3)))
    process_window(Newtonian(1e3), Tape(), [0.1], [1e5], curve=FlowCurve(Newtonian(1e3)))  # an equal law is fine
