"""Input checks, written once for both packages: a number, an array of numbers, a whole
count. Each raises an :class:`~micro.errors.InputError` (or the subclass a module passes
as ``error``, e.g. :class:`macro.laws.LawError`) whose message names the quantity, the
rule and the bad value, with its unit when one is given.

Importing this module is light (numpy only).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InputError

__all__ = ["positive", "positive_array", "rates_array", "whole_number"]


def _with(unit: str) -> str:
    return f" {unit}" if unit else ""


def positive(name: str, value, unit: str = "", *, allow_zero: bool = False,
             error: type[InputError] = InputError) -> float:
    """``value`` as a float if it is a finite number > 0 (≥ 0 with ``allow_zero``):
    an int, a float, a numpy scalar or a 0-d array; not a bool, a string or ``None``."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value[()]
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a number, got {value!r}")
    f = float(value)
    if not math.isfinite(f) or (f < 0 if allow_zero else f <= 0):
        raise error(f"{name} must be {'≥ 0' if allow_zero else 'positive'} and finite, got {value!r}{_with(unit)}")
    return f


def positive_array(name: str, value, unit: str = "", *, allow_zero: bool = False, allow_empty: bool = False,
                   error: type[InputError] = InputError) -> np.ndarray:
    """``value`` as a float array (any shape) if every entry is finite and > 0 (≥ 0 with
    ``allow_zero``); an empty one is refused unless ``allow_empty``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be numbers, got {value!r}") from None
    if arr.size == 0:
        if allow_empty:
            return arr
        raise error(f"{name} is empty")
    bad = ~np.isfinite(arr)
    if bad.any():
        raise error(f"{name} must be finite, got {arr[bad].ravel()[0]!r}{_with(unit)}")
    bad = arr < 0 if allow_zero else arr <= 0
    if bad.any():
        raise error(f"{name} must be {'≥ 0' if allow_zero else 'positive'}, got {arr[bad].ravel()[0]!r}{_with(unit)}")
    return arr


def rates_array(gamma_dot, name: str = "shear rate", *, allow_zero: bool = False, allow_empty: bool = False,
                error: type[InputError] = InputError) -> np.ndarray:
    """Strain rates (1/s): finite and > 0 (≥ 0 with ``allow_zero``), as a float array."""
    return positive_array(name, gamma_dot, "1/s", allow_zero=allow_zero, allow_empty=allow_empty, error=error)


def whole_number(name: str, value, *, minimum: int = 1, error: type[InputError] = InputError) -> int:
    """``value`` as an int if it is a whole number (an ``int`` or a numpy integer, not a
    bool or a float) ≥ ``minimum``: a float such as ``1e9`` is refused with the integer
    to write instead."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        hint = ""
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            hint = f" (write it as the integer {int(value)})"
        raise error(f"{name} must be a whole number ≥ {minimum}, got {value!r} ({type(value).__name__}){hint}")
    if value < minimum:
        raise error(f"{name} must be a whole number ≥ {minimum}, got {value!r}")
    return int(value)
