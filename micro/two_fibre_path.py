"""The two-fibre model's moving path, with lift-off followed in time (step 2, Fig. 4b).

Fibre 2 is driven in +x at v from ``start_offset`` left of vertical alignment to
alignment in ``n_steps`` steps: its centre's x at t_k is x_k = −start_offset + v t_k
(x_n = 0). Its y is free. It rests on fibre 1 at the clearance d_cl under the load F_N
(−y), or has left the contact by the opening g (µm) along the line of centres, so that
its centre is at the distance h_f + g from fibre 1's, at the contact angle
θ = asin(x/(h_f + g)) from the vertical. Its velocity is (v, U_y), and the opening's rate
is u = dg/dt = v sin θ + U_y cos θ: in contact (u = 0) U_y = −v tan θ, it slides round
fibre 1; apart, U_y = (u − v sin θ)/cos θ.

Each step, :class:`~micro.lift_off.LiftOff` decides the contact: the melt's lift F_y,FM
(the y force of the melt on fibre 2) at u = 0 on the contact circle, and if it exceeds
F_N, the opening and speed with F_y,FM = F_N (trapezoidal in time; the y balance of
fibre 2, whose load F_N is vertical). In contact the contact force carries the rest,
F_y,FF = F_N − F_y,FM (its y component). Each trial (g, u) of that balance is a whole
step from the step's start: the mesh moved to the trial configuration (:mod:`micro.ale`),
the melt's state carried from its start along the melt's paths on the half-way mesh
(:mod:`micro.advection`), and the melt solved with fibre 2 at (v, U_y). While fibre 2
stays in contact one trial is the step, and the path is the one without lift-off.

What differs between the melt laws is the step itself (:class:`PathStep`): the linear
modes' (:class:`LinearModesStep`, here) or the objective modes'
(:class:`micro.objective_forms.ObjectivePathStep`).

Units: µm, s, µN per µm of fibre.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod

import numpy as np

from .lift_off import LiftOff

__all__ = ["PathStep", "LinearModesStep", "moving_path_forces"]

log = logging.getLogger(__name__)


class PathStep(ABC):
    """A melt law's part of one moving-path step. ``carried()``: the DG fields the step
    carries along the melt's paths (advected in place); ``after_advection()``: what the
    law does to them after (returns the points it changed); ``solve(U, j, case)``: the
    melt at t_{j+1} with the fibre velocities U (µm/s); ``commit(j)``: the accepted step
    made the history of the next; ``state()``/``set_state(s)``: a copy of the law's state
    at the step's start, and putting it back (for another trial of the same step);
    ``reset()``: the melt at rest."""

    @abstractmethod
    def reset(self) -> None:
        """(See the class.)"""

    @abstractmethod
    def carried(self) -> list:
        """(See the class.)"""

    def after_advection(self) -> int:
        return 0

    @abstractmethod
    def solve(self, U, j: int, case: str) -> None:
        """(See the class.)"""

    def commit(self, j: int) -> None:
        pass

    def state(self) -> list:
        return [f.x.array.copy() for f in self._state_fields()]

    def set_state(self, saved) -> None:
        for f, a in zip(self._state_fields(), saved):
            f.x.array[:] = a

    @abstractmethod
    def _state_fields(self) -> list:
        """(See the class.)"""


class LinearModesStep(PathStep):
    """The linear modes' step, second order: τ^{n+1} = h^n(departure point) +
    b1 · 2η D^{n+1}, with the history h^n = a τ^n + b0 · 2η D^n (the exact update for a
    rate linear over the step, :meth:`~micro.melt.MultiModeMaxwell.step_coefficients_linear`;
    the first step, from rest to the impulsive start, takes the constant-rate one)."""

    def __init__(self, model, solver, dt: float):
        self.model, self.solver, self.fm = model, solver, solver.forms
        law = model.law
        self.a, self.b = law.step_coefficients(dt)
        _, self.b1, self.b0 = law.step_coefficients_linear(dt)
        self.n = model.n_steps

    def reset(self) -> None:
        self.solver.reset()

    def carried(self) -> list:
        return self.model._carried(self.fm)

    _state_fields = carried

    def solve(self, U, j: int, case: str) -> None:
        if j == 0:
            self.fm.set_step(self.a, self.b)
        else:
            self.fm.set_step(np.ones_like(self.a), self.b1)
        self.solver.solve(U, case=case)

    def commit(self, j: int) -> None:
        if j < self.n - 1:
            self.model._mode_history(self.fm, self.a, self.b0, self.b0 + self.b1)


def moving_path_forces(model, solver, rate: float, v: float, step: PathStep, label: str = ""):
    """Step 2 on the moving path (module docstring) for ``model`` (a
    :class:`~micro.two_fibre.TwoFibreModel`) at the rate ``rate`` (1/s, fibre 2 at
    v = rate h_f µm/s), the law's step ``step``. The relative velocity of the advection is
    the melt's velocity extrapolated to the half step (1.5 u^n − 0.5 u^{n−1}, nodal
    values, what an ALE node carries) minus the mesh's.

    ``model.follow_lift_off`` False holds the contact along the whole path (one trial a
    step) and takes the separation rate of the last step's linear response
    (:meth:`~micro.two_fibre.TwoFibreModel._final_forces`).

    Returns the melt forces at alignment (2 × 2, µN/µm) and fibre 2's separation rate
    there (µm/s; 0 in contact); ``model.path_info[rate]`` gets the mesh's extreme area
    ratios, the advection's sub-steps, the opening at every step, the steps apart and
    the trials."""
    st = model.setup
    motion, adv = model._path_tools()
    R = motion.R
    n = model.n_steps
    dt = st.start_offset / v / n
    contact = LiftOff(st.F_N, d_cl=st.d_cl)

    def x(k):  # fibre 2's centre at t_k (alignment exactly at the end)
        return -st.start_offset + v * k * dt if k < n else 0.0

    def angle(xk, g):
        return math.asin(xk / (R + g)) if xk != 0.0 else 0.0

    w_of_v = model._w_of_v
    u_old = u_now = None
    lo, hi, nsub, changed, trials = 1.0, 1.0, 0, 0, 0
    gaps, speeds, U = [], [], None
    step.reset()
    try:
        motion.move_to(angle(x(0), 0.0))  # the start, checked for crushed cells like every later configuration
        lo, hi = motion.area_ratio
        for j in model._steps(rate):  # the step to t_{j+1}
            D_old, g_old = motion.D.copy(), contact.state.gap
            saved = step.state() if j > 0 else None
            u_mid = None if j == 0 else (u_now if u_old is None else 1.5 * u_now - 0.5 * u_old)
            case = f"two-fibre moving path{label} at {rate:g} 1/s, step {j + 1}/{n}"

            def balance(g, u):
                nonlocal lo, hi, nsub, changed, trials, U
                th = angle(x(j + 1), g)
                if j == 0:  # from rest: nothing carried yet
                    motion.move_to(th, gap=g)
                else:
                    step.set_state(saved)
                    D_new = motion.displacement(th, g)
                    g_mid = 0.5 * (g_old + g)
                    motion.move_to(angle(0.5 * (x(j) + x(j + 1)), g_mid), gap=g_mid)
                    lo, hi = min(lo, motion.area_ratio[0]), max(hi, motion.area_ratio[1])
                    model._beta.x.array[:] = (u_mid - (D_new - D_old) / dt).ravel()
                    nsub += adv.advect(step.carried(), dt)
                    changed += step.after_advection()
                    motion.move_to(th, D=D_new, gap=g)
                lo, hi = min(lo, motion.area_ratio[0]), max(hi, motion.area_ratio[1])
                solver.geometry_changed()
                U = np.array([[0.0, 0.0], [v, (u - v * math.sin(th)) / math.cos(th)]])
                trials += 1
                step.solve(U, j, case if g == 0.0 and u == 0.0 else case + f", opening {g:.4g} µm")
                F = solver.forces()["total"][1, 1]
                log.debug("%s: trial opening %.6g µm, speed %.6g µm/s: lift %.6g µN/µm (F_N %g)", case, g, u, F, st.F_N)
                return F

            if model.follow_lift_off:
                s = contact.step(dt, balance, case=case)
            else:  # the contact held along the whole path
                balance(0.0, 0.0)
                s = contact.state
            gaps.append(s.gap)
            speeds.append(s.speed)
            with solver.x.localForm() as lf:
                u_old, u_now = (u_now if j > 0 else None), np.asarray(lf.array)[w_of_v].copy()
            step.commit(j)
        if model.follow_lift_off:
            M, uy = np.array(solver.forces()["total"]), (0.0 if contact.state.in_contact else float(U[1, 1]))
        else:  # at alignment, the last step's linear response in fibre 2's y velocity
            M, uy = model._final_forces(solver, U)
    finally:
        motion.restore()
        solver.geometry_changed()
    s = contact.state
    model.path_info[rate] = {
        "area_ratio": [lo, hi], "advection_substeps": nsub, "points_changed_after_advection": changed,
        "lift_off": {"followed": model.follow_lift_off, "opening_um": gaps, "speed_um_per_s": speeds,
                     "opening_at_alignment_um": s.gap, "max_opening_um": max(gaps),
                     "steps_apart": int(sum(not c for _, _, c in s.history)),
                     "in_contact_at_alignment": bool(s.in_contact), "trials": trials}}
    return M, uy
