"""The one nonlinear solver of both packages: Newton's method with a backtracking line
search on the residual norm, and, as an option, secant (Picard) steps where Newton
stalls.

The solver works through a small protocol, so that it serves the fibre-scale melt
solvers (:mod:`micro.stokes`, :mod:`micro.fibre_flow`) and the tape-scale FE squeeze
(:mod:`macro.fe_squeeze`) alike. ``ops`` provides

* ``factorise()``: the tangent at the current state, factorised;
* ``direction()``: the update for the current residual, solved with that tangent;
* ``step(alpha)``: state −= alpha × update;
* ``residual()``: refresh the residual at the current state (and whatever it depends
  on, e.g. the material at the quadrature points) and return its norm;
* ``snapshot()``, ``restore(s)``, ``drop(s)``: keep, put back and free a state;
* with ``picard=True`` also ``secant()``: make the next ``factorise()`` use the secant
  tangent (the viscosity alone, a descent direction for any monotone law) and refresh
  the residual.

:class:`NewtonOps` builds such an ``ops`` from a solver's own methods and its PETSc state
vector. Importing this module is light (numpy only).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .errors import RunError

__all__ = ["ConvergenceError", "NewtonOps", "newton"]

log = logging.getLogger(__name__)


class ConvergenceError(RunError):
    """A solve that did not converge; the message names the case and the residual."""


class NewtonOps:
    """Adapter from a solver's own methods to :func:`newton`; ``vec`` is the PETSc state
    vector, ``sync`` refreshes its ghosts, ``secant`` (optional) prepares a secant
    step."""

    def __init__(self, factorise, direction, step, residual, vec, sync, secant=None):
        self.factorise, self.direction, self.step, self.residual = factorise, direction, step, residual
        self._vec, self._sync = vec, sync
        if secant is not None:
            self.secant = secant

    def snapshot(self):
        return self._vec.copy()

    def restore(self, s):
        s.copy(self._vec)
        self._sync()

    def drop(self, s):
        s.destroy()


#: Secant (Picard) steps taken at one stall at most, and in all per max_iter Newton steps.
PICARD_STEPS, PICARD_BUDGET = 20, 3


def newton(ops, r: float, scale: float, *, rtol: float, max_iter: int, case: str, halvings: int = 12,
           picard: bool = False, error: type[ConvergenceError] = ConvergenceError,
           logger: logging.Logger | None = None) -> tuple[int, float]:
    """Newton's method from the current state, whose residual norm is ``r``, until the
    residual is at most ``rtol × scale`` (``scale``: the load scale it is measured
    against). Returns (iterations, r/scale); 0 iterations if ``r`` already satisfies it.

    Each step is damped by a backtracking line search: the step is halved, at most
    ``halvings`` times, until the residual falls by the Armijo fraction 1e-4·alpha.

    * Without ``picard``: when no step length gives a decrease, the smallest one is taken
      and Newton goes on (the fibre-scale melt solvers).
    * With ``picard``: a Newton tangent can be inconsistent where a law has a kink (a
      table law's points, the end of its yield branch). When the line search finds no
      decrease, or Newton crawls (five Newton steps that together have not halved the
      residual), secant steps are taken (``ops.secant()``) until the residual has fallen
      tenfold, at most :data:`PICARD_STEPS` at a time and ``PICARD_BUDGET × max_iter`` in
      all; then Newton again. A stall that secant steps cannot get past either ends the
      solve. ``max_iter`` counts Newton steps only.

    The iterations are logged (debug) on ``logger``, the caller's (default this module's).

    Raises:
        ``error`` (a :class:`ConvergenceError`): no convergence in ``max_iter`` Newton
        steps, no decrease found (with ``picard``), or a non-finite residual; the message
        names ``case`` and the residual.
    """
    log_ = logger or log
    picard_left = 0  # secant steps still to take after Newton stalled
    budget = PICARD_BUDGET * max_iter if picard else 0  # secant steps allowed in all
    crawl: list = []  # the residuals of the Newton steps since the last secant steps
    r_stall = r
    k = newton_its = 0
    while True:
        if r <= rtol * scale:
            return k, r / scale
        if newton_its >= max_iter and picard_left == 0:
            break
        k += 1
        secant = picard_left > 0
        if secant:
            ops.secant()
        else:
            newton_its += 1
        ops.factorise()
        ops.direction()
        snap = ops.snapshot()
        alpha, r_new, decreased = 1.0, np.inf, False
        for _ in range(halvings):
            ops.step(alpha)
            r_new = ops.residual()
            if math.isfinite(r_new) and r_new <= (1.0 - 1e-4 * alpha) * r:
                decreased = True
                break
            ops.restore(snap)
            alpha *= 0.5
        if not decreased and not picard:  # no decrease found: take the smallest step and go on
            ops.step(alpha)
            r_new = ops.residual()
        ops.drop(snap)
        if not decreased and picard:
            ops.residual()  # at the state the line search restored
            if not secant and budget > 0:
                log_.debug("%s: Newton stalled at %.3e; Picard steps", case, r / scale)
                picard_left, r_stall, crawl = min(PICARD_STEPS, budget), r, []
                continue
            raise error(f"{case}: Newton line search found no decrease at iteration {k}, "
                        f"residual {r / scale:.3e} (relative)")
        if not math.isfinite(r_new):
            raise error(f"{case}: Newton residual became {r_new} at iteration {k}")
        r = r_new
        if picard and not secant:
            crawl.append(r)
            if len(crawl) >= 6 and crawl[-1] > 0.5 * crawl[-6] and budget > 0:
                log_.debug("%s: Newton crawling at %.3e; Picard steps", case, r / scale)
                picard_left, r_stall, crawl = min(PICARD_STEPS, budget), r, []
                continue
        if secant:
            picard_left -= 1
            budget -= 1
            if r <= 0.1 * r_stall:
                picard_left = 0
            elif picard_left == 0:
                budget = 0  # secant steps did not get far enough either: the next stall is final
        log_.debug("%s: %s %d, |F|/|F0| = %.3e, step %.3g", case, "Picard" if secant else "Newton", k, r / scale, alpha)
    if picard:
        raise error(f"{case}: Newton did not converge in {newton_its} Newton (+ {k - newton_its} Picard) iterations, "
                    f"residual {r / scale:.3e} (relative)")
    raise error(f"{case}: Newton did not converge in {max_iter} iterations, residual {r / scale:.3e} (relative)")
