"""The RVE of the paper (sec. 3.2): Fig. 8 (a, b), 9, 11 and 12 equivalents and the
rheology table that the process models read.

    .venv/bin/python examples/rve.py                      # 'medium' mesh, 5 arrangements
    .venv/bin/python examples/rve.py --preset paper       # the paper's resolution
    .venv/bin/python examples/rve.py --quick              # coarse, 2 arrangements: what the test runs
    .venv/bin/mpiexec -n 2 .venv/bin/python examples/rve.py --quick

A 40 × 40 µm NNA packing (≈ 60 %, mean diameter 5.2 µm) is sheared to 5 % strain by
platens gripping its North and South rows; every other fibre is held by friction springs
(F_s = μ_f F_N = 0.01 µN). Per arrangement: the sweep with springs (quasi-steady, and
for the first also transient), and without springs for the first. Writes one HDF5 file
per run, table.h5, rve.png and rve_deformed.png into --out.
"""

import argparse
from pathlib import Path

import numpy as np

from micro.calibration import peek_380C
from micro.plots import plot_rve
from micro.rve import DEFAULT_RATES, RVEModel, RVESetup
from micro.table import RheologyTable

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", default="results/rve", help="output folder")
parser.add_argument("--preset", default="medium", help="mesh preset: coarse, medium, fine, paper")
parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4], help="packing seeds")
parser.add_argument("--quick", action="store_true", help="coarse mesh, seeds 0 and 1, 7 rates")
args = parser.parse_args()
out = Path(args.out)
if args.quick:
    args.preset, args.seeds = "coarse", [0, 1]
rates = np.logspace(-3, 3, 7) if args.quick else DEFAULT_RATES

runs = []
for n, seed in enumerate(args.seeds):
    model = RVEModel(RVESetup(seed=seed), law="maxwell", mesh=args.preset)
    runs.append(model.run(rates))
    if n == 0:
        transient = model.run(rates, analysis="transient", n_steps=20)
        no_springs = model.run(rates, springs=False, analysis="quasi-steady")
    model.close()
table = RheologyTable.from_results(runs)

if model.comm.rank == 0:
    for seed, r in zip(args.seeds, runs):
        r.save(out / f"rve_seed{seed}.h5")
    transient.save(out / f"rve_seed{args.seeds[0]}_transient.h5")
    no_springs.save(out / f"rve_seed{args.seeds[0]}_no_springs.h5")
    table.save(out / "table.h5")
    law = peek_380C("maxwell")
    figs = plot_rve(runs[0], out / "rve.png", no_springs=no_springs, table=table,
                    eta_melt=lambda g: law.shear_viscosity(g, strain=0.05))
    r = runs[0]
    print(f"{'rate 1/s':>9} {'eta_RVE Pa.s':>13} {'tau_RVE Pa':>11} {'R_f':>6} {'f_move':>7} {'transient':>10} "
          f"{'no springs':>11} {'std log eta':>12} {'banded':>7}")
    for i, g in enumerate(rates):
        print(f"{g:9.3g} {r.eta_RVE[i]:13.4g} {r.tau_RVE[i]:11.4g} {r.R_f[i]:6.3f} {r.f_move[i]:7.3f} "
              f"{transient.eta_RVE[i]:10.4g} {no_springs.eta_RVE[i]:11.4g} {table.log_eta_std[i]:12.3f} "
              f"{str(bool(r.banded[i])):>7}")
    s = table.summary()
    print(f"tau_y,max = {s['tau_y_max_Pa']:.4g} Pa at {s['rate_y_max_1_per_s']:.3g} 1/s; yield regime up to "
          f"{s['rate_yield_end_1_per_s']:.3g} 1/s; last fibres to move: {r.last_to_move()[-2:]}")
    print("figures:", *figs)
