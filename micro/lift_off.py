"""Lift-off of a fibre from its contact, followed in time.

Fibre 2 rests on fibre 1 with the surface gap d_cl under the normal load F_N (µN per µm
of fibre, pushing it onto fibre 1). While in contact the melt's normal force F_FM (the
force of the melt on fibre 2 along the line of centres, away from fibre 1: the lift) and
the contact force share the load,

    F_FM + N = F_N,   N ≥ 0.

When the melt's lift at the contact velocity exceeds F_N, N would be negative: fibre 2
leaves the contact. It then moves along the line of centres with the separation speed u
(µm/s) that balances the load, F_FM(g, u) = F_N, and the opening g (µm, the gap beyond
d_cl) grows as dg/dt = u. When g comes back to 0 with u < 0 the fibres touch again and
the contact carries the difference.

:class:`LiftOff` integrates that with the trapezoidal rule, second order in the step:

    g^{n+1} = g^n + Δt (u^n + u^{n+1})/2,   F_FM(g^{n+1}, u^{n+1}) = F_N,

The step that leaves the contact starts where the lift crossed F_N. If the last step
ended in contact with the lift F⁰_n ≤ F_N and this one's, with the contact held, is
F⁰_{n+1} > F_N, the lift crossed F_N at t* = t_{n+1} − φΔt, φ = (F⁰_{n+1} − F_N)/(F⁰_{n+1} − F⁰_n)
(linear interpolation), where the balancing speed is 0: g^{n+1} = φΔt u^{n+1}/2, the
trapezoidal rule over [t*, t_{n+1}]. Without a step in contact before (the first step,
or a lift that jumps above F_N at once) the speed at the step's start is not known: that
step takes backward Euler, g^{n+1} = Δt u^{n+1}, which costs O(Δt²) once. Leaving at the
next step's end instead (the lift-off time to within a step) would cost O(Δt) in the
opening.

the new speed found by a secant iteration on u^{n+1} (the melt's force is affine in u at
a fixed configuration for a linear or linearised melt, and changes only slowly with the
configuration: three to five force evaluations a step at the default tolerance, measured on
the closed-form case of tests/test_lift_off.py). The caller supplies the force:
``balance(g, u)`` moves its model to the opening g and solves the melt with the
separation speed u, returning F_FM. Nothing here knows the mesh or the melt law.

What is followed is the position g, not a velocity: with a viscoelastic melt and a step
far shorter than its relaxation times, the force responds to u through the algorithmic
viscosity G·Δt/2, so u scales with 1/Δt while the opening per step (an elastic response)
does not, and g converges as Δt → 0.

Units: µm, s, µN per µm of fibre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .checks import positive
from .errors import InputError
from .nonlinear import ConvergenceError

__all__ = ["LiftOffState", "LiftOff"]


@dataclass
class LiftOffState:
    """Where the contact stands after a step: ``gap`` the opening beyond d_cl (µm, ≥ 0),
    ``speed`` the separation speed u (µm/s, 0 in contact), ``in_contact``, ``N`` the
    contact force (µN/µm, 0 when apart), ``F_FM`` the melt's normal force (µN/µm), and
    ``evaluations`` the force evaluations the step took."""

    gap: float = 0.0
    speed: float = 0.0
    in_contact: bool = True
    N: float = 0.0
    F_FM: float = 0.0
    evaluations: int = 0
    history: list = field(default_factory=list, repr=False)


class LiftOff:
    """Follows the contact of fibre 2 on fibre 1 under the load ``F_N`` (µN/µm, ≥ 0)
    step by step (module docstring).

    Args:
        F_N: the normal load, µN per µm.
        rtol: the force balance's tolerance, relative to max(F_N, |F_FM|).
        max_iter: secant iterations a step.
        max_opening: the largest change of the opening in one step, relative to the gap
            d_cl + g it starts from: beyond it the step is refused (the gap's resistance
            changes as (d_cl + g)^{-3/2}, and a step that opens the gap by a large
            fraction of itself does not resolve that).
        d_cl: the contact clearance (µm), for that bound.
    """

    def __init__(self, F_N: float, *, d_cl: float, rtol: float = 1e-10, max_iter: int = 30,
                 max_opening: float = 0.5):
        self.F_N = positive("F_N", F_N, "µN/µm", allow_zero=True)
        self.d_cl = positive("d_cl", d_cl, "µm")
        self.rtol = positive("rtol", rtol)
        self.max_opening = positive("max_opening", max_opening)
        if int(max_iter) < 2:
            raise InputError(f"max_iter must be ≥ 2 (a secant needs two evaluations), got {max_iter!r}")
        self.max_iter = int(max_iter)
        self.state = LiftOffState()
        self._slope = None  # dF/du of the last secant (µN s/µm²), the next step's first guess
        self._lift_in_contact = None  # the lift at the end of the last step if it ended in contact (µN/µm)

    def step(self, dt: float, balance, case: str = "lift-off") -> LiftOffState:
        """Advance over ``dt`` (s): ``balance(g, u)`` is the melt's normal force on
        fibre 2 (µN/µm) with the opening g (µm) and the separation speed u (µm/s) at the
        end of the step. Returns (and keeps) the new :class:`LiftOffState`.

        Raises:
            ConvergenceError: the balance did not converge, or the step opens the gap
                by more than ``max_opening`` of itself (both name ``case``).
        """
        dt = positive("dt", dt, "s")
        old = self.state
        n_eval = 0
        w_new, w_old = 0.5, 0.5  # the trapezoidal rule
        if old.in_contact:
            F0 = float(balance(0.0, 0.0))
            n_eval += 1
            before, self._lift_in_contact = self._lift_in_contact, F0
            if F0 <= self.F_N:
                return self._keep(LiftOffState(0.0, 0.0, True, self.F_N - F0, F0, n_eval))
            # leaving: from where the lift crossed F_N (speed 0 there), or backward Euler
            # over the whole step when that is not known (module docstring)
            w_old = 0.0
            w_new = 0.5 * (F0 - self.F_N) / (F0 - before) if before is not None and before <= self.F_N else 1.0
        self._lift_in_contact = None
        g0, u0 = old.gap, old.speed

        def residual(u):
            g = g0 + dt * (w_new * u + w_old * u0)
            if g < 0.0:  # closed within the step: the contact's side of the balance
                return None, g
            return float(balance(g, u)) - self.F_N, g

        scale = max(self.F_N, 1e-300)
        a = u0
        if old.in_contact:  # u = 0 on leaving is the contact's own trial, already solved
            ra, ga = F0 - self.F_N, 0.0
        else:
            ra, ga = residual(a)
            n_eval += ra is not None
        if ra is None:  # the old speed already closes the gap: touch again
            return self._contact_again(balance, n_eval)
        slope = self._slope
        if slope is not None and slope != 0.0 and math.isfinite(slope):
            b = a - ra / slope  # the last step's secant slope: the balance changes slowly from step to step
        else:
            b = u0 + max(abs(u0), 1e-6 * (self.d_cl + g0) / dt)  # a trial speed of the gap's scale
        for _ in range(self.max_iter):
            rb, gb = residual(b)
            if rb is None:
                return self._contact_again(balance, n_eval)
            n_eval += 1
            scale = max(scale, abs(rb + self.F_N))
            if abs(rb) <= self.rtol * scale:
                if abs(gb - g0) > self.max_opening * (self.d_cl + g0):
                    raise ConvergenceError(f"{case}: one step opens the gap from {g0:.4g} to {gb:.4g} µm beyond "
                                           f"d_cl = {self.d_cl:g} µm (more than {self.max_opening:g} of itself); "
                                           "take more steps")
                return self._keep(LiftOffState(gb, b, False, 0.0, rb + self.F_N, n_eval))
            if rb == ra:
                break
            self._slope = (rb - ra) / (b - a)
            a, ra, b = b, rb, b - rb / self._slope
            if not math.isfinite(b):
                break
        raise ConvergenceError(f"{case}: the lift-off balance did not converge in {self.max_iter} iterations "
                               f"(residual {rb:.3e} µN/µm against F_N = {self.F_N:g})")

    def _contact_again(self, balance, n_eval) -> LiftOffState:
        """The gap closes within the step: the fibres touch again at its end."""
        F0 = float(balance(0.0, 0.0))
        N = max(self.F_N - F0, 0.0)
        self._lift_in_contact = F0
        return self._keep(LiftOffState(0.0, 0.0, True, N, F0, n_eval + 1))

    def _keep(self, st: LiftOffState) -> LiftOffState:
        st.history = self.state.history + [(st.gap, st.speed, st.in_contact)]
        self.state = st
        return st
