"""Rate-indexed results: pick rates out of a sweep, merge two sweeps, find what is missing.

Every sweep result of :mod:`micro` (:class:`~micro.two_fibre_result.TwoFibreResult`,
:class:`~micro.rve_result.RVEResult`) is a dataclass whose ``ARRAYS`` all have the rate as
their first axis, ``gamma_dot`` (1/s). The rates of a quasi-steady or transient sweep
are independent runs, so a sweep can be cut and joined by rate: a cache keeps what was
computed and only the missing rates are run again (:mod:`micro.sweeps`).

A record that holds more than per-rate arrays (the strain path's
:class:`~micro.rve_path_result.RVEPathResult`: its step rows and contacts table, indexed
by rate) cuts and joins itself: it has the ``gamma_dot`` (1/s) and ``provenance``
properties and the methods ``select(rates)`` and ``merge(newer)``, which
:func:`select_rates` and :func:`merge_rates` call when a record has them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["PAPER_RATES", "missing_rates", "select_rates", "merge_rates", "same_rate", "find_rate"]

#: The rates of the paper's sweeps (1/s): 13 log-spaced over 10⁻³ … 10³, plus its
#: reference rates 0.5 and 4 (15 in all, sorted).
PAPER_RATES = np.unique(np.concatenate([np.logspace(-3, 3, 13), [0.5, 4.0]]))

_RTOL = 1e-9


def same_rate(a, b) -> np.ndarray:
    """|log a − log b| ≤ 1e-9 elementwise (rates equal to round-off)."""
    return np.abs(np.log(np.asarray(a, dtype=float)) - np.log(np.asarray(b, dtype=float))) <= _RTOL


def find_rate(have, rate) -> int | None:
    """The index of ``rate`` (1/s) in the rates ``have`` (to round-off), or None."""
    hit = np.nonzero(same_rate(have, rate))[0]
    return int(hit[0]) if hit.size else None


_index = find_rate


def missing_rates(result, rates) -> np.ndarray:
    """The ``rates`` (1/s) that ``result`` (or None) does not hold."""
    rates = np.atleast_1d(np.asarray(rates, dtype=float))
    if result is None:
        return rates
    return np.array([r for r in rates if _index(result.gamma_dot, r) is None])


def select_rates(result, rates):
    """A copy of ``result`` holding exactly ``rates`` (1/s), in that order; KeyError if
    one is missing. A record with its own ``select`` (see the module docstring) cuts
    itself."""
    if hasattr(result, "select"):
        return result.select(rates)
    idx = []
    for r in np.atleast_1d(rates):
        i = _index(result.gamma_dot, r)
        if i is None:
            raise KeyError(f"rate {r:g} 1/s is not in the result")
        idx.append(i)
    idx = np.array(idx, dtype=int)
    return dataclasses.replace(result, **{k: np.asarray(getattr(result, k))[idx] for k in result.ARRAYS})


def merge_rates(a, b):
    """The union of two sweeps of the same inputs, sorted by rate; ``b`` wins where both
    hold a rate. Non-array fields (setup, law, mesh, provenance) are taken from ``b``,
    with the rates kept from each in ``provenance['merged_from']``. A record with its
    own ``merge`` (see the module docstring) joins itself: ``a.merge(b)``."""
    if a is None:
        return b
    if hasattr(a, "merge"):
        return a.merge(b)
    keep = [i for i, r in enumerate(a.gamma_dot) if _index(b.gamma_dot, r) is None]
    arrays = {k: np.concatenate([np.asarray(getattr(a, k))[keep], np.asarray(getattr(b, k))]) for k in a.ARRAYS}
    order = np.argsort(arrays["gamma_dot"], kind="stable")
    out = dataclasses.replace(b, **{k: v[order] for k, v in arrays.items()})
    prov = dict(getattr(b, "provenance", {}) or {})
    prov["merged_from"] = {"kept_rates": [float(a.gamma_dot[i]) for i in keep],
                           "new_rates": [float(r) for r in b.gamma_dot]}
    if hasattr(out, "provenance"):
        out = dataclasses.replace(out, provenance=prov)
    return out
