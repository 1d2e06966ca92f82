"""The lift-off integrator (micro.lift_off) on a lubrication model with a closed form:
the melt's normal force on fibre 2 F(g, u) = F_L − C u / (d + g)^{3/2} (a squeeze film of
clearance d + g resisting the separation speed u, and a lift F_L). Under the load F_N the
opening follows dg/dt = (F_L − F_N)(d + g)^{3/2}/C, whose solution is
g(t) = 1/(1/√(d + g0) − k t/2)² − d, k = (F_L − F_N)/C."""

import math

import numpy as np
import pytest

from micro.errors import InputError
from micro.lift_off import LiftOff
from micro.nonlinear import ConvergenceError

D, C, F_N = 0.01, 1e-3, 0.2  # µm, µN s/µm^{1/2}·µm..., µN/µm


def _model(F_L):
    calls = []

    def balance(g, u):
        calls.append((g, u))
        return F_L(len(calls)) - C * u / (D + g) ** 1.5 if callable(F_L) else F_L - C * u / (D + g) ** 1.5

    return balance, calls


def _exact(t, F_L, g0=0.0):
    k = (F_L - F_N) / C
    return 1.0 / (1.0 / math.sqrt(D + g0) - 0.5 * k * t) ** 2 - D


def _run(n, T, F_L):
    lo = LiftOff(F_N, d_cl=D)
    balance, calls = _model(F_L)
    for _ in range(n):
        st = lo.step(T / n, balance)
    return st, len(calls) / n


def test_a_lift_below_the_load_keeps_the_contact_and_its_force():
    lo = LiftOff(F_N, d_cl=D)
    st = lo.step(1e-3, _model(0.15)[0])
    assert st.in_contact and st.gap == 0.0 and st.N == pytest.approx(0.05) and st.evaluations == 1


def test_the_opening_follows_the_closed_form_at_second_order():
    F_L, T = 0.25, 0.02  # the gap opens to ≈ 0.25 d over T
    g_T = _exact(T, F_L)
    assert 0.1 * D < g_T < D
    errs = []
    for n in (10, 20, 40, 80):
        st, per_step = _run(n, T, F_L)
        assert not st.in_contact and per_step <= 5.0  # measured 4.3-4.6 at rtol 1e-10
        errs.append(abs(st.gap - g_T))
    orders = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
    assert min(orders) > 1.8, (errs, orders)
    assert errs[-1] < 1e-4 * g_T


def test_the_fibres_touch_again_when_the_lift_falls_below_the_load():
    """Lift F_L = 0.25 for 20 steps, then 0.1: the gap opens, closes, and the contact
    takes the difference (N = F_N − F_L)."""
    lo = LiftOff(F_N, d_cl=D)
    seen_apart = False
    for j in range(200):
        F_L = 0.25 if j < 20 else 0.1
        st = lo.step(1e-3, lambda g, u, F_L=F_L: F_L - C * u / (D + g) ** 1.5)
        seen_apart |= not st.in_contact
    assert seen_apart and st.in_contact and st.gap == 0.0 and st.N == pytest.approx(0.1)
    gaps = np.array([h[0] for h in lo.state.history])
    assert gaps.max() > 0 and np.all(gaps >= 0.0)


def test_a_step_that_opens_the_gap_too_far_and_a_balance_that_fails_are_refused():
    lo = LiftOff(F_N, d_cl=D)
    with pytest.raises(ConvergenceError, match="take more steps"):
        lo.step(0.06, lambda g, u: 0.25 - C * u / (D + g) ** 1.5)  # opens it by ≈ 0.6 d in one step
    lo = LiftOff(F_N, d_cl=D, max_iter=3)
    with pytest.raises(ConvergenceError, match="did not converge"):
        lo.step(1e-3, lambda g, u: 0.25 + math.sin(1e6 * u))  # no speed balances this
    with pytest.raises(InputError):
        LiftOff(F_N, d_cl=D, max_iter=1)
    with pytest.raises(InputError):
        LiftOff(-1.0, d_cl=D)


def test_a_lift_that_crosses_the_load_within_a_step_leaves_from_the_crossing_at_second_order():
    """F_L(t) = F_N + a (t − t*): in contact until t* (not a step's end on any rung), then
    dg/dt = a τ (d + g)^{3/2}/C, τ = t − t*, so g = 1/(1/√d − a τ²/(4C))² − d. The
    leaving step starts at the interpolated crossing with speed 0: order 2.00 (measured
    2.00-2.00 on 10…160 steps; leaving by backward Euler over the whole step gave 1.4-2.9,
    errors 3.6-6 × larger)."""
    a, t_star, T = 42.2, 0.0037, 0.0137
    tau = T - t_star
    g_T = 1.0 / (1.0 / math.sqrt(D) - a * tau ** 2 / (4 * C)) ** 2 - D
    errs = []
    for n in (10, 20, 40, 80):
        lo, dt = LiftOff(F_N, d_cl=D), T / n
        for k in range(n):
            t1 = (k + 1) * dt
            st = lo.step(dt, lambda g, u, t1=t1: F_N + a * (t1 - t_star) - C * u / (D + g) ** 1.5)
            if t1 < t_star:
                assert st.in_contact and st.N == pytest.approx(a * (t_star - t1))
        assert not st.in_contact
        errs.append(abs(st.gap - g_T))
    orders = [math.log2(x / y) for x, y in zip(errs, errs[1:])]
    assert min(orders) > 1.9, (errs, orders)
    assert errs[-1] < 1e-4 * g_T
