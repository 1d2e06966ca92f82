"""The two-fibre model against the paper's numbers (issue 3, PAPER-TARGETS.md):
default mesh, linear PRF melt (quasi-steady and transient), Cross melt, no polymer,
spring variant; and the transient's sensitivity to how far fibre 2 slides.

    .venv/bin/python bench/two_fibre_paper.py

Writes bench/results/two_fibre_paper.json (docs/results/two_fibre.md renders it).
"""

import time

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro.fe import MPI, versions
from micro.two_fibre import DEFAULT_RATES, TwoFibreModel, TwoFibreSetup

comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)
t0 = time.perf_counter()
runs = {}
m = TwoFibreModel(TwoFibreSetup(), law="maxwell")
runs["PRF quasi-steady"] = m.run(DEFAULT_RATES, show_progress=False)
runs["PRF quasi-steady, spring"] = m.run(DEFAULT_RATES, friction="spring", show_progress=False)
R = m._R[0][1]  # melt resistance of fibre 2 (rows: force x, y; columns: velocity x, y), uN/um per um/s
resistance = {"R_xx": float(R[0, 0]), "R_xy": float(R[0, 1]), "R_yx": float(R[1, 0]), "R_yy": float(R[1, 1]),
              "R_yy_over_R_xx": float(R[1, 1] / R[0, 0])}
say("fibre 2 resistance (uN/um per um/s): " + ", ".join(f"{k} {v:.4g}" for k, v in resistance.items()))
m.close()
m = TwoFibreModel(TwoFibreSetup(), law="maxwell", analysis="transient")
runs["PRF transient"] = m.run(DEFAULT_RATES, show_progress=False)
runs["PRF transient, spring"] = m.run(DEFAULT_RATES, friction="spring", show_progress=False)
m.close()
m = TwoFibreModel(TwoFibreSetup(), law="cross")
runs["Cross quasi-steady"] = m.run(DEFAULT_RATES, show_progress=False)
m.close()
runs["no polymer"] = TwoFibreModel(TwoFibreSetup(polymer=False)).run(DEFAULT_RATES, show_progress=False)

mu_fn = TwoFibreSetup().F_s
table = {}
for name, r in runs.items():
    sel = (r.gamma_dot >= 0.1) & (r.gamma_dot <= 100)
    slope = float(np.polyfit(np.log(r.gamma_dot[sel]), np.log(r.eta[sel]), 1)[0])
    hi = r.gamma_dot >= 100
    slope_hi = float(np.polyfit(np.log(r.gamma_dot[hi]), np.log(r.eta[hi]), 1)[0])
    table[name] = {
        "F_x_over_muFN_at_0.001": r.at(1e-3)["F_x"] / mu_fn, "F_x_over_muFN_at_0.01": r.at(1e-2)["F_x"] / mu_fn,
        "F_x_at_0.1_uN": r.at(0.1)["F_x"], "F_x_over_muFN_at_1000": r.at(1000.0)["F_x"] / mu_fn,
        "eta_slope_0.1_to_100": slope, "eta_slope_100_to_1000": slope_hi,
        "F_y_FM_at_1000_uN": r.at(1000.0)["F_y_FM"], "F_y_FM_at_0.01_uN": r.at(0.01)["F_y_FM"],
        "d_at_1000_um": r.at(1000.0)["d"], "eta_at_4_Pa_s": r.at(4.0)["eta"],
        "curves": {"gamma_dot": r.gamma_dot.tolist(), "F_x": r.F_x.tolist(), "eta": r.eta.tolist(),
                   "F_x_FM": r.F_x_FM.tolist(), "F_x_FF": r.F_x_FF.tolist(), "F_y_FM": r.F_y_FM.tolist(),
                   "F_y_FF": r.F_y_FF.tolist()},
    }
    say(f"{name:26s} F_x/muF_N @0.001 {table[name]['F_x_over_muFN_at_0.001']:.4f}  @0.01 "
        f"{table[name]['F_x_over_muFN_at_0.01']:.4f}  F_x@0.1 {table[name]['F_x_at_0.1_uN']:.4f} uN  "
        f"@1000 {table[name]['F_x_over_muFN_at_1000']:.4g}x  slope(0.1-100) {slope:+.3f}  slope(100-1000) {slope_hi:+.3f}")
spring_dev = float(np.max(np.abs(runs["PRF quasi-steady, spring"].F_x / runs["PRF quasi-steady"].F_x - 1)))
spring_dev_t = float(np.max(np.abs(runs["PRF transient, spring"].F_x / runs["PRF transient"].F_x - 1)))
say(f"spring vs friction, max |dF_x|/F_x: quasi-steady {spring_dev:.2e}, transient {spring_dev_t:.2e}")

sens = []
for off in (0.1, 0.25, 0.5, 1.0):
    m = TwoFibreModel(TwoFibreSetup(start_offset=off), law="maxwell", analysis="transient")
    r = m.run([100.0, 1000.0], show_progress=False)
    m.close()
    q = runs["PRF quasi-steady"]
    sens.append({"start_offset_um": off, "ratio_at_100": r.F_x[0] / q.at(100.0)["F_x"], "ratio_at_1000": r.F_x[1] / q.at(1000.0)["F_x"]})
    say(f"start_offset {off:4.2f} um: F_x transient/quasi-steady at 100 1/s {sens[-1]['ratio_at_100']:.4f}, "
        f"at 1000 1/s {sens[-1]['ratio_at_1000']:.4f}")

m = TwoFibreModel(TwoFibreSetup(), law="maxwell")
step1 = {n: m.step1_approach(n_points=n) for n in (7, 13)}
m.close()
for n, s1 in step1.items():
    say(f"step 1 (squeeze from 2 d_cl to d_cl under F_N, {n} gaps): t1 = {s1['t1_s']:.4g} s = "
        f"{s1['t1_over_lambda_max']:.1f} x the longest relaxation time")

finish("two_fibre_paper", {
    "step1": {str(n): {"t1_s": s1["t1_s"], "t1_over_lambda_max": s1["t1_over_lambda_max"],
                       "gaps_um": s1["gaps_um"].tolist(), "velocity_um_per_s": s1["velocity_um_per_s"].tolist()}
              for n, s1 in step1.items()},
    "wall_s": time.perf_counter() - t0,
    "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM),
    "mpi_ranks": comm.size,
    "runs": table,
    "resistance_fibre2": resistance,
    "spring_vs_friction_max_rel": {"quasi-steady": spring_dev, "transient": spring_dev_t},
    "start_offset_sensitivity": sens,
    "paper": {"F_x_at_0.1_uN": 0.02, "F_x_over_muFN_at_1000": "> 1000", "eta": "near-Newtonian 0.1-100, thinning above",
              "lift": "small negative below 100 1/s, positive above", "d_at_1000_um": 0.01015},
    "versions": versions(), "machine": machine(),
}, rank=comm.rank)
