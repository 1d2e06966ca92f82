"""Speed of the thin-film squeeze (issue 5, groundwork): building the flow curve, and a
50-step history of a 0.14 mm × 6.35 mm tape under a constant 180 kPa load and under a
gap closing by 20 %, for a Newtonian melt, a Bingham law and the table law of
bench/results/rve_paper/table.h5 (if present).

    .venv/bin/python bench/thin_film_speed.py

Writes bench/results/thin_film_speed.json.
"""

import time
from pathlib import Path

from _common import finish, machine

from macro.laws import Bingham, Newtonian, TableLaw
from macro.thin_film import FlowCurve, squeeze_under_gap, squeeze_under_load

H, W, P, T = 0.14e-3, 6.35e-3 / 2, 1.8e5, 0.05
laws = {"newtonian": Newtonian(421.0), "bingham": Bingham(2e3, 500.0)}
table = Path(__file__).resolve().parent / "results" / "rve_paper" / "table.h5"
if table.exists():
    laws["table"] = TableLaw.from_table(table)
rows = {}
for name, law in laws.items():
    t0 = time.perf_counter()
    curve = FlowCurve(law)
    t_curve = time.perf_counter() - t0
    t0 = time.perf_counter()
    load = squeeze_under_load(law, H, W, lambda t: P * 2 * W, T, n_steps=50, curve=curve)
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    gap = squeeze_under_gap(law, lambda t: H * (1 - 0.2 * t / T), W, T, n_steps=50, curve=curve)
    t_gap = time.perf_counter() - t0
    rows[name] = {"curve_s": t_curve, "load_history_s": t_load, "gap_history_s": t_gap,
                  "h_end_over_h0_under_load": float(load.h[-1] / H), "flows_under_load": bool(load.flowing.any()),
                  "peak_wall_rate_gap_history_1_per_s": float(gap.gamma_dot_max.max())}
    print(f"{name:>10}: curve {t_curve * 1e3:.1f} ms, load history {t_load:.3f} s, gap history {t_gap:.4f} s, "
          f"h/h0 under load {rows[name]['h_end_over_h0_under_load']:.4f}")
finish("thin_film_speed", {"wall_s": sum(r["load_history_s"] for r in rows.values()), "laws": rows,
                           "target_roller_pass_s": 0.1, "machine": machine()})
