"""Small helpers shared by the macro modules: the input check with macro's error class
(:func:`micro.checks.positive` raising LawError) and a bisection in log space."""

from __future__ import annotations

import math
from functools import partial

from micro.checks import positive as _positive

from .laws import LawError

__all__ = ["positive", "log_bisect"]

positive = partial(_positive, error=LawError)  # ``positive(name, v, unit="")``: finite and > 0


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
