"""The numbers of one row of the ingredient tables (``bench/rve_ingredients.py``,
``bench/rve_path_ingredients.py``): what the rheology table and the process law take from
a set of RVE results (one per arrangement), and the counting variants.

Units: γ̇ 1/s, stresses Pa, viscosities as a ratio to the melt's η₀.
"""

import math
from dataclasses import replace

import numpy as np

from micro.table import RheologyTable


def interp_log(g, y, at):
    """y at rate ``at`` (1/s), linear in log γ̇ (NaN outside or for a NaN ``at``)."""
    if not math.isfinite(at):
        return math.nan
    return float(np.interp(math.log10(at), np.log10(g), y))


def summarise(runs, eta_peek: float, *, count=None) -> dict:
    """The table's numbers of one row: ``runs`` the RVE results of every arrangement,
    ``eta_peek`` the melt's η₀ (Pa·s); ``count`` (optional) a function result → f_move
    array replacing the results' own (the last movers are then the free fibres')."""
    table = RheologyTable.from_results(runs)
    if count is not None:
        table = replace(table, f_move_runs=np.array([count(r) for r in runs]))
    g = table.gamma_dot
    ry = table.rate_y_max
    tau_y = table.tau_y_max
    melt_share = 1.0 - interp_log(g, table.R_f, ry)
    last = []
    for r in runs:
        order = r.last_to_move() if count is None else last_free(r)
        rate = order[-1][1] if order else math.nan
        last.append({"seed": int(r.setup["seed"]), "rate_1_per_s": rate if math.isfinite(rate) else None,  # None: never
                     "fibres": [k for k, v in order if v == rate]})
    at = {f"{x:g}": float(table.f_move[int(np.argmin(abs(np.log(g / x))))]) for x in (0.01, 0.5, 4.0)}
    visc = {f"{x:g}": float(table.eta_RVE[int(np.argmin(abs(np.log(g / x))))] / eta_peek) for x in (10.0, 100.0)}
    return {"rate_y_max_1_per_s": ry, "tau_y_max_Pa": tau_y, "melt_share_of_tau_y_max": melt_share,
            "f_move_at": at, "last_movers": last, "eta_over_eta_PEEK_at": visc,
            "f_move": table.f_move.tolist(), "tau_RVE_Pa": table.tau_RVE.tolist(), "R_f": table.R_f.tolist(),
            "spring_fibres": int(np.mean([len(r.setup["spring_fibres"]) for r in runs])),
            "fibres": int(np.mean([r.setup["cell"]["n_fibres"] for r in runs]))}


def free_fibres(r) -> list:
    """The spring fibres that are not in the North row."""
    return [k for k in r.setup["spring_fibres"] if k not in set(r.setup["north"])]


def count_free(r) -> np.ndarray:
    """f_move per rate counted over the free fibres only."""
    return r.moved[:, free_fibres(r)].mean(axis=1)


def last_free(r) -> list:
    """:meth:`~micro.rve_result.RVEResult.last_to_move` restricted to the free fibres."""
    return [(k, v) for k, v in r.last_to_move() if k in set(free_fibres(r))]
