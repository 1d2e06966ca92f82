"""Small helpers shared by the macro modules: input checks and a bisection in log space."""

from __future__ import annotations

import math

from .laws import LawError

__all__ = ["positive", "log_bisect"]


def positive(name: str, v, unit: str = "") -> float:
    """``v`` as a float if it is positive and finite, else a LawError naming it."""
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise LawError(f"{name} must be positive and finite, got {v!r}" + (f" {unit}" if unit else ""))
    return v


def log_bisect(pred, lo: float, hi: float, rtol: float) -> tuple[float, float]:
    """The bracket (a, b), lo ≤ a < b ≤ hi with b/a ≤ e^rtol, round the switch of a
    predicate that is monotone in x (pred(a) == pred(lo), pred(b) == pred(hi) ≠ pred(lo)),
    by bisection in log x."""
    side_lo = pred(lo)
    a, b = math.log(lo), math.log(hi)
    while b - a > rtol:
        m = 0.5 * (a + b)
        if pred(math.exp(m)) == side_lo:
            a = m
        else:
            b = m
    return math.exp(a), math.exp(b)
