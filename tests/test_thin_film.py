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
