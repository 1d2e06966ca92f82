"""One quasi-steady solve of the FE squeeze (:mod:`macro.fe_squeeze`): the flow on one
mesh of the quarter domain for one closing speed V (m/s), and the load it carries.

A Newtonian law is one linear solve. Otherwise Newton's method with a backtracking line
search (:func:`micro.nonlinear.newton`) from the Newtonian (η_ref) predictor, with
secant (Picard) steps where it stalls or crawls, and, if that fails, continuation in
the regularisation parameter m (for yield-stress laws) before a
:class:`~macro.fe_model.FEConvergenceError` naming the case is raised. A rate floor δ
(γ̇_e = sqrt(γ̇² + δ²), δ = 1e-9 γ̇_ref by default) keeps η finite at rest.

The load F (N/m) is the force per unit depth that one roller (wall) carries across the
whole width 2W: twice the quarter's wall reaction, from the discrete power balance
(:mod:`macro.fe_problem`).

The FE squeeze logs on one logger, ``macro.fe_squeeze`` (its public module's name, where
a user sets the level), from this module too: Newton's iterations at debug level.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from micro.fe import MPI
from micro.nonlinear import NewtonOps, newton

from .fe_model import FEConvergenceError, is_newtonian
from .fe_problem import QuarterProblem

__all__ = ["Solve", "solve"]

log = logging.getLogger("macro.fe_squeeze")  # the FE squeeze's one logger (see above)

@dataclass
class Solve:
    """A converged solve. ``problem`` holds the state (scaled); the caller destroys it."""

    F: float  # N/m, full width, one wall
    gamma_dot_max: float  # 1/s, the largest at a quadrature point
    yielded_fraction: float  # area fraction with τ_eq > τ_y of the unregularised law
    iterations: int  # Newton (1 for a Newtonian law)
    problem: QuarterProblem
    rate_scale: float  # 1/s per scaled rate, V/L
    eta_ref: float  # Pa·s, the viscosity scale
    m: float | None  # s, the Papanastasiou parameter solved with (None: no yield stress)


def _newton(prob: QuarterProblem, law, rate_scale, eta_ref, floor_hat, *, rtol, max_iter, case, start_newtonian):
    """Newton with a backtracking line search and secant (Picard) steps where it stalls
    (:func:`micro.nonlinear.newton`), from the Newtonian predictor or from the current
    state; returns the iterations. Raises FEConvergenceError."""
    if start_newtonian:  # predictor: η = η_ref everywhere
        prob.w.x.array[:] = 0.0
        prob.apply_bcs()
        prob.eta.x.array[:] = 1.0
        prob.c.x.array[:] = 0.0
        prob.residual()
        prob.factorise()
        prob.direction(case)
        prob.update(1.0)
    else:
        prob.apply_bcs()
    scale = prob.reference_residual()
    prob.set_material(law, rate_scale, eta_ref, floor_hat)
    r = prob.residual()
    if not math.isfinite(r):
        raise FEConvergenceError(f"{case}: non-finite residual at the start of Newton")

    def material_and_residual():
        prob.set_material(law, rate_scale, eta_ref, floor_hat)
        return prob.residual()

    def secant():  # the secant viscosity alone: a descent direction for any monotone law
        prob.c.x.array[:] = 0.0
        prob.residual()

    ops = NewtonOps(prob.factorise, lambda: prob.direction(case), prob.update, material_and_residual,
                    prob.w.x.petsc_vec, prob.w.x.scatter_forward, secant=secant)
    k, _ = newton(ops, r, scale, rtol=rtol, max_iter=max_iter, case=case, halvings=16, picard=True,
                  error=FEConvergenceError, logger=log)
    return k


def solve(prob: QuarterProblem, law_exact, law_solve, m, *, V, L, W_ref, h, rtol, max_iter, case,
          warm=False, rate_floor=1e-9) -> Solve:
    """Solve on ``prob`` for the closing speed V (m/s), reference length L (m), the
    thickness h (m) and the half-width W_ref (m) of the reference rate γ̇_ref = 3 V W_ref/h²:
    ``law_solve`` (``law_exact`` regularised with m, s, for a yield stress), Newton to
    ``rtol`` in ``max_iter`` iterations, from the state on ``prob`` if ``warm``.
    ``case`` names the solve in errors and the log."""
    gd_ref = 3.0 * V * W_ref / h ** 2
    eta_ref = float(law_solve.tau(np.array([gd_ref]))[0]) / gd_ref
    if not (math.isfinite(eta_ref) and eta_ref > 0):
        raise FEConvergenceError(f"{case}: the law has no positive viscosity at the reference rate {gd_ref:g} 1/s")
    rate_scale = V / L
    floor_hat = rate_floor * gd_ref / rate_scale
    prob.eta_ref = eta_ref
    if is_newtonian(law_solve):
        prob.w.x.array[:] = 0.0
        prob.apply_bcs()
        prob.set_material(law_solve, rate_scale, eta_ref, floor_hat, newtonian=True)
        prob.residual()
        prob.factorise()
        prob.direction(case)
        prob.update(1.0)
        its = 1
    else:
        try:
            its = _newton(prob, law_solve, rate_scale, eta_ref, floor_hat, rtol=rtol, max_iter=max_iter,
                          case=case, start_newtonian=not warm)
        except FEConvergenceError as first:
            if m is None:
                raise
            # continuation in m from a weak regularisation (m γ̇_ref = 1) up to m
            log.info("%s: Newton failed (%s); continuation in m", case, first)
            m0 = 1.0 / gd_ref
            if m0 >= m:  # m is already weak (m γ̇_ref ≤ 1): there is nothing to continue from
                raise
            ms = np.geomspace(m0, m, max(2, int(math.ceil(math.log10(max(m / m0, 10.0)) * 2)) + 1))
            its = 0
            for j, mj in enumerate(ms):
                lj = law_exact.regularised(float(mj))
                try:
                    its += _newton(prob, lj, rate_scale, eta_ref, floor_hat, rtol=rtol, max_iter=max_iter,
                                   case=f"{case} (continuation m = {mj:.3g} s)", start_newtonian=(j == 0))
                except FEConvergenceError as e:
                    raise FEConvergenceError(f"{case}: did not converge, even with continuation in m: {e}") from e
    if not prob.comm.allreduce(bool(np.all(np.isfinite(prob.w.x.array))), op=MPI.MIN):
        raise FEConvergenceError(f"{case}: non-finite solution")
    if is_newtonian(law_solve):
        prob.gd.interpolate(prob.gd_expr)
    else:
        prob.set_material(law_solve, rate_scale, eta_ref, floor_hat)
    diss = prob.dissipation_hat()
    F = 4.0 * eta_ref * V * diss  # 2 × (quarter wall reaction) = 2 × Diss/(V/2), Diss = η_ref V² diss
    if not math.isfinite(F):
        raise FEConvergenceError(f"{case}: non-finite load")
    _, frac, gmax = prob.quadrature_fields(law_exact, rate_scale)
    return Solve(F=F, gamma_dot_max=gmax, yielded_fraction=frac, iterations=its, problem=prob,
                 rate_scale=rate_scale, eta_ref=eta_ref, m=m)


