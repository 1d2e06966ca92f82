"""Thin-film squeeze flow against closed forms: Newtonian, power law, Bingham."""

import math

import numpy as np
import pytest

from macro.laws import Bingham, HerschelBulkley, LawError, Newtonian, PowerLaw, TableLaw
from macro.thin_film import flow_rate, pressure_gradient, squeeze, yield_load

H, W = 0.14e-3, 6.35e-3 / 2  # the tape: 0.14 mm thick, 6.35 mm wide


def test_newtonian_flow_rate_and_plane_squeeze_load():
    law = Newtonian(421.0)
    G = np.array([1e3, 1e6, 1e9])
    np.testing.assert_allclose(flow_rate(law, G, H), G * H**3 / (12 * 421.0), rtol=1e-12)
    for V in (1e-6, 1e-3):
        s = squeeze(law, H, W, V)
        assert s.F == pytest.approx(8 * 421.0 * V * W**3 / H**3, rel=1e-10)  # F = 8 η V W³/h³
        # parabolic pressure p = 6ηV(W² − x²)/h³
        np.testing.assert_allclose(s.p, 6 * 421.0 * V * (W**2 - s.x**2) / H**3, rtol=2e-3)


@pytest.mark.parametrize("n", [0.3, 0.6, 1.0])
def test_power_law_against_its_closed_form(n):
    K = 2e3
    law = PowerLaw(K, n)
    G = np.array([1e5, 1e7, 1e9])
    q_exact = 2 * n / (2 * n + 1) * (G / K) ** (1 / n) * (H / 2) ** ((2 * n + 1) / n)
    np.testing.assert_allclose(flow_rate(law, G, H), q_exact, rtol=1e-10)
    np.testing.assert_allclose(pressure_gradient(law, q_exact, H), G, rtol=1e-9)
    V = 1e-4
    # G(x) = K (V x (2n+1)/(2n))^n / (h/2)^(2n+1); F = 2∫ G x dx
    c = K * (V * (2 * n + 1) / (2 * n)) ** n / (H / 2) ** (2 * n + 1)
    F_exact = 2 * c * W ** (n + 2) / (n + 2)
    assert squeeze(law, H, W, V).F == pytest.approx(F_exact, rel=1e-8)


def test_bingham_plug_and_the_load_to_flow_at_all():
    law = Bingham(1e4, 500.0)
    Gy = 2 * 1e4 / H
    assert flow_rate(law, np.array([0.5 * Gy, Gy]), H).tolist() == [0.0, 0.0]  # unyielded: no flow
    # Buckingham-Reiner for the plane slot: q = (G h³/12η)(1 − 3/2 r + 1/2 r³), r = τ_y/τ_w
    G = np.array([1.5 * Gy, 10 * Gy, 1e3 * Gy])
    r = Gy / G
    q_exact = G * H**3 / (12 * 500.0) * (1 - 1.5 * r + 0.5 * r**3)
    np.testing.assert_allclose(flow_rate(law, G, H), q_exact, rtol=1e-10)
    Fy = yield_load(law, H, W)
    assert Fy == pytest.approx(2 * 1e4 * W**2 / H)
    loads = [squeeze(law, H, W, V).F for V in (1e-12, 1e-9, 1e-6)]
    assert loads[0] == pytest.approx(Fy, rel=1e-3) and loads[0] < loads[1] < loads[2]
    s = squeeze(law, H, W, 1e-6)
    assert np.all(s.plug > 0) and np.all(s.plug <= H / 2)
    assert s.mean_pressure == pytest.approx(s.F / (2 * W))


def test_yield_stress_dominating_and_vanishing():
    """Bingham numbers from 1e-3 to 1e4: the load goes from the viscous to the plastic limit."""
    V = 1e-4
    visc = 8 * 500.0 * V * W**3 / H**3
    for Bn in (1e-3, 1.0, 1e4):
        ty = Bn * 500.0 * V / H  # τ_y over the viscous stress scale η V/h
        F = squeeze(Bingham(ty, 500.0), H, W, V).F
        assert math.isfinite(F) and F >= visc * (1 - 1e-9)
        assert F >= yield_load(Bingham(ty, 500.0), H, W) * (1 - 1e-9)


def test_herschel_bulkley_and_table_laws_are_monotone_in_speed():
    for law in (HerschelBulkley(3e3, 800.0, 0.5), TableLaw([1e-3, 1.0, 1e3], [1e3, 1e4, 1e6], tau_y=1e4, rate_y=1.0)):
        loads = [squeeze(law, H, W, V, n=64).F for V in (1e-9, 1e-6, 1e-3)]
        assert np.all(np.diff(loads) > 0) and loads[0] >= yield_load(law, H, W) * (1 - 1e-6)


def test_bad_input():
    law = Newtonian(421.0)
    with pytest.raises(LawError, match="gap h"):
        squeeze(law, 0.0, W, 1e-3)
    with pytest.raises(LawError, match="half-width W"):
        squeeze(law, H, -1.0, 1e-3)
    with pytest.raises(LawError, match="closing speed"):
        squeeze(law, H, W, -1e-3)
    with pytest.raises(LawError, match="≥ 0"):
        flow_rate(law, [-1.0], H)


@pytest.mark.parametrize("law", [Newtonian(421.0), PowerLaw(2e3, 0.4), Bingham(1e4, 500.0),
                                 TableLaw([1e-3, 1.0, 1e3], [1e3, 1e4, 1e6], tau_y=1e4, rate_y=1.0)],
                         ids=["newtonian", "power", "bingham", "table"])
def test_flow_curve_matches_the_exact_inverse(law):
    from macro.thin_film import FlowCurve

    c = FlowCurve(law)
    for h in (0.05e-3, 0.14e-3, 1e-3):
        q = np.logspace(-14, -6, 30)
        exact = pressure_gradient(law, q, h)
        np.testing.assert_allclose(c.pressure_gradient(q, h), exact, rtol=2e-4)


def test_stefan_squeeze_of_a_newtonian_strip_under_constant_load():
    """h⁻⁵ = h₀⁻⁵ + 5 F t/(8 η A³) with the volume A = W h kept."""
    from macro.thin_film import squeeze_under_load

    law, F = Newtonian(421.0), 1.8e5 * 2 * W  # 180 kPa over the width
    res = squeeze_under_load(law, H, W, lambda t: F, 0.05, n_steps=50)
    A = W * H
    h_exact = (H**-5 + 5 * F * res.t / (8 * 421.0 * A**3)) ** -0.2
    np.testing.assert_allclose(res.h, h_exact, rtol=2e-3)
    np.testing.assert_allclose(res.W * res.h, A, rtol=1e-12)  # volume kept
    assert np.all(res.flowing) and np.all(np.diff(res.h) < 0)


def test_a_yield_stress_strip_stops_where_the_load_meets_its_yield_load():
    from macro.thin_film import squeeze_under_load

    law = Bingham(2e3, 50.0)
    A = W * H
    F = 1.5 * float(yield_load(law, H, W))  # flows at first
    res = squeeze_under_load(law, H, W, lambda t: F, 500.0, n_steps=20)
    h_stop = (2 * 2e3 * A**2 / F) ** (1 / 3)  # F_y(h) = 2 τ_y A²/h³ = F
    assert res.h[-1] == pytest.approx(h_stop, rel=1e-3) and np.all(res.h >= h_stop * (1 - 1e-9))
    assert res.V[-1] < 1e-3 * res.V[0]  # creeping to a stop: the load only just exceeds the yield load
    below = squeeze_under_load(law, H, W, lambda t: 0.9 * float(yield_load(law, H, W)), 1.0, n_steps=5)
    assert not below.flowing.any() and np.all(below.h == H)  # below the yield load nothing moves


def test_prescribed_gap_history_gives_the_load_it_needs():
    from macro.thin_film import squeeze_under_gap

    V0, law = 1e-3, Newtonian(421.0)
    res = squeeze_under_gap(law, lambda t: H - V0 * t, W, 0.05, n_steps=20, gap_rate=lambda t: -V0)
    A = W * H
    np.testing.assert_allclose(res.F, 8 * 421.0 * V0 * (A / res.h) ** 3 / res.h**3, rtol=1e-3)
    np.testing.assert_allclose(res.W * res.h, A, rtol=1e-12)
    # the central difference gives the same
    fd = squeeze_under_gap(law, lambda t: H - V0 * t, W, 0.05, n_steps=20)
    np.testing.assert_allclose(fd.F, res.F, rtol=1e-6)
    # the wall shear rate at the edge: 6 V W / h² for a Newtonian film
    np.testing.assert_allclose(res.gamma_dot_max, 6 * V0 * res.W / res.h**2, rtol=1e-3)
    with pytest.raises(LawError, match="gap opens"):
        squeeze_under_gap(law, lambda t: H + V0 * t, W, 0.05, n_steps=5)


def test_history_step_counts_are_checked():
    from macro.thin_film import squeeze_under_gap, squeeze_under_load

    with pytest.raises(LawError, match="n_steps"):
        squeeze_under_load(Newtonian(421.0), H, W, lambda t: 1.0, 1.0, n_steps=0)
    with pytest.raises(LawError, match="n_steps"):
        squeeze_under_gap(Newtonian(421.0), lambda t: H, W, 1.0, n_steps=-2)
