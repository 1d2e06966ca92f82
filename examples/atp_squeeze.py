"""ATP squeeze flow of a CF/PEEK tape under the roller: the table law against a Newtonian one.

    .venv/bin/python examples/atp_squeeze.py                 # the shipped paper-resolution table
    .venv/bin/python examples/atp_squeeze.py --table results/default/table.h5   # the table `make run` writes
    .venv/bin/python examples/atp_squeeze.py --quick         # a 4 × 4 window: what the test runs

The law is the paper's recommendation built from the RVE table (yield branch τ_y,max
below the transition rate, the viscous RVE branch above). The Newtonian law it is
compared with has the table's viscous-branch viscosity at 100 1/s: what a process model
without a yield stress would use. For each law and for 6.35 and 12.7 mm tapes
(0.14 mm thick):

1. σ_y = τ_y W/h, the least roller pressure at which the whole tape yields;
2. one pass under a compliant roller (--pressure, --speed): thickness reduction,
   spreading, peak wall shear rate and the degree of intimate contact of an
   illustrative asperity surface (rectangles a₀ = 5 µm, b₀ = w₀ = 20 µm; measure your
   own tape's surface);
3. one pass under a rigid roller closing the gap by 10 %: the pressure it needs;
4. the highest speed at which one pass brings D_ic to 1, and the process window over
   speed × pressure, with the pressure needed for D_ic = 1.

Writes summary.json, window_table.h5, window_newtonian.h5, window.png and pass.png
into --out.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from macro.data import shipped_table
from macro.intimate_contact import RectangularSurface, critical_speed
from macro.laws import Newtonian, TableLaw
from macro.plots import plot_process_window, plot_roller_pass
from macro.process_window import pass_at, process_window
from macro.roller import CompliantRoller, RigidRoller, Tape, roller_pass
from macro.thin_film import FlowCurve, squeeze_under_gap
from micro.io import write_json

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--table", default=str(shipped_table()), help="rheology table (HDF5) from micro")
parser.add_argument("--out", default="results/atp", help="output folder")
parser.add_argument("--pressure", type=float, default=180e3, help="compliant roller mean pressure, Pa")
parser.add_argument("--speed", type=float, default=0.1, help="placement speed, m/s")
parser.add_argument("--quick", action="store_true", help="a 4 x 4 window")
args = parser.parse_args()
out = Path(args.out)
t_start = time.perf_counter()

table_law = TableLaw.from_table(args.table)
eta_N = float(table_law.eta(np.array([100.0]))[0])
laws = {"table law": table_law, "Newtonian": Newtonian(eta_N)}
curves = {lname: FlowCurve(law) for lname, law in laws.items()}  # a law's flow curve, built once for every stage
surface = RectangularSurface(a0=5e-6, b0=20e-6, w0=20e-6)
tapes = {"6.35 mm": Tape(0.14e-3, 6.35e-3), "12.7 mm": Tape(0.14e-3, 12.7e-3)}
summary = {"table": str(args.table), "tau_y_Pa": table_law.tau_y, "rate_y_1_per_s": table_law.rate_y,
           "eta_newtonian_Pa_s": eta_N, "pressure_Pa": args.pressure, "speed_m_per_s": args.speed,
           "surface": surface.describe(), "tapes": {}}
print(f"table law: tau_y = {table_law.tau_y:.4g} Pa below {table_law.rate_y:.3g} 1/s; "
      f"Newtonian comparison: eta = {eta_N:.4g} Pa.s (the table at 100 1/s)")

print(f"\n{'tape':>8} {'law':>10} {'sigma_y kPa':>12} {'dh/h0 %':>8} {'dW/W0 %':>8} {'peak rate':>10} {'D_ic':>6} "
      f"{'rigid -10% gap: peak mean p kPa':>32}")
passes = {}
for tname, tape in tapes.items():
    rows = {}
    for lname, law in laws.items():
        r = pass_at(law, tape, args.pressure, args.speed, surface=surface, n_steps=60, curve=curves[lname])
        sq, ic = r["squeeze"], r["contact"]
        rp = roller_pass(RigidRoller(gap=0.9 * tape.thickness), tape, args.speed)
        rig = squeeze_under_gap(law, rp.gap, tape.half_width, rp.t_end, n_steps=60, gap_rate=rp.gap_rate,
                                curve=curves[lname])
        row = {"sigma_y_Pa": law.tau_y * tape.half_width / tape.thickness,
               "thickness_reduction": float(1 - sq.h[-1] / sq.h[0]), "spreading": float(sq.W[-1] / sq.W[0] - 1),
               "peak_wall_rate_1_per_s": float(sq.gamma_dot_max.max()), "D_ic": ic.final,
               "full_contact_ms": None if ic.t_full is None else ic.t_full * 1e3,
               "time_under_roller_s": r["pass"].t_end,
               "rigid_peak_mean_pressure_Pa": float(np.max(rig.F / (2 * rig.W))),
               "rigid_peak_wall_rate_1_per_s": float(rig.gamma_dot_max.max())}
        rows[lname] = row
        if tname == "6.35 mm":
            passes[lname] = r
        print(f"{tname:>8} {lname:>10} {row['sigma_y_Pa'] / 1e3:12.1f} {100 * row['thickness_reduction']:8.3f} "
              f"{100 * row['spreading']:8.3f} {row['peak_wall_rate_1_per_s']:10.3g} {row['D_ic']:6.3f} "
              f"{row['rigid_peak_mean_pressure_Pa'] / 1e3:32.4g}")
    summary["tapes"][tname] = rows

tape = tapes["6.35 mm"]
summary["critical_speed_m_per_s"] = {}
for lname, law in laws.items():  # the highest speed at which one pass still brings D_ic to 1
    U = critical_speed(law, surface, lambda U: roller_pass(CompliantRoller(pressure=args.pressure), tape, U),
                       curve=curves[lname])
    summary["critical_speed_m_per_s"][lname] = U
    print(f"\n{lname}: D_ic reaches 1 in one pass at {args.pressure / 1e3:g} kPa up to "
          + ("no speed" if U is None else f"{U:.4g} m/s"))
n = 4 if args.quick else 10
speeds, pressures = np.logspace(-2, 0, n), np.logspace(5, np.log10(7.5e5), n)
wins = {}
for lname, law in laws.items():
    wins[lname] = process_window(law, tape, speeds, pressures, surface=surface, find_required=True,
                                 curve=curves[lname])
    print(f"\nwindow ({lname}, {n} x {n} in {wins[lname].wall_s:.2f} s): pressure for D_ic = 1 by speed")
    for U, p in zip(speeds, wins[lname].required_pressure):
        print(f"   U = {U:7.4f} m/s: {'beyond the Hertz range of this roller' if not np.isfinite(p) else f'{p / 1e3:8.1f} kPa'}")
summary["window"] = {lname: {"speeds_m_per_s": w.speeds, "wall_s": w.wall_s,
                             "required_pressure_Pa": [float(p) if np.isfinite(p) else None  # None: out of reach
                                                      for p in w.required_pressure]}
                     for lname, w in wins.items()}
wins["table law"].save(out / "window_table.h5")
wins["Newtonian"].save(out / "window_newtonian.h5")
plot_process_window(wins["table law"], out / "window.png", reference=wins["Newtonian"])
plot_roller_pass(passes, out / "pass.png")
summary["wall_s"] = time.perf_counter() - t_start
write_json(out / "summary.json", json.loads(json.dumps(summary, default=lambda o: np.asarray(o).tolist())))
print(f"\nwrote {out}/summary.json, window_table.h5, window_newtonian.h5, window.png, pass.png "
      f"in {summary['wall_s']:.1f} s")
