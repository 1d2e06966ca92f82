"""Calibrate the PEEK melt and draw the equivalents of the paper's Fig. 3.

    .venv/bin/python examples/peek_melt.py                      # shipped PEEK 380 °C data
    .venv/bin/python examples/peek_melt.py --data my_melt.csv   # your (rate, viscosity) CSV
    .venv/bin/python examples/peek_melt.py --quick              # coarse: what the test runs

The CSV needs the columns ``shear_rate_1_per_s,viscosity_Pa_s``. Each law (Cross,
Carreau-Yasuda, four-mode linear viscoelastic) is fitted to the data by least squares
on log η, then the paper's single-element tests run through the finite-element solver:
viscosity against rate at 1 % strain, and against strain up to 300 % at 10 1/s, in
shear and in planar extension. Output: ``peek_melt.png`` and ``melt_summary.json``.
"""

import argparse
from pathlib import Path

import numpy as np

from micro.melt_report import DEFAULT_RATES, DEFAULT_STRAINS, run_melt_checks

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", help="CSV of shear_rate_1_per_s,viscosity_Pa_s (default: shipped PEEK 380 °C)")
parser.add_argument("--out", default="results/peek_melt", help="output folder")
parser.add_argument("--quick", action="store_true", help="7 rates and 5 strains instead of 26 and 16")
args = parser.parse_args()

rates = np.logspace(-3, 3, 7) if args.quick else DEFAULT_RATES
strains = np.array([0.01, 0.1, 0.5, 1.0, 3.0]) if args.quick else DEFAULT_STRAINS
summary = run_melt_checks(args.out, data=args.data, rates=rates, strains=strains)

for kind, r in summary["laws"].items():
    f = r["figures"]
    print(f"{kind:15s} plateau {f['plateau_Pa_s']:7.1f} Pa·s  Newtonian to {f['newtonian_limit_1_per_s']:6.3g} 1/s  "
          f"Trouton {f['trouton_newtonian'][1]:.3f}  fit rms(log10 η) {f['fit_rms_log10']:.1e}")
print("figure:", Path(args.out) / "peek_melt.png")
