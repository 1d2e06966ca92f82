"""The two-fibre model of the paper (sec. 3.1): Fig. 6 (a-d) and 7 (a, b) equivalents.

    .venv/bin/python examples/two_fibre.py                 # default mesh, 15 rates
    .venv/bin/python examples/two_fibre.py --quick         # coarse: what the test runs
    .venv/bin/mpiexec -n 2 .venv/bin/python examples/two_fibre.py

Fibre 2 (d_f = 5 µm) is pressed on fibre 1 by F_N = 0.2 µN and slides round it; the
forces are read at vertical alignment (quasi-steady analysis). Runs: with polymer and
Coulomb friction (μ_f = 0.05), the same with the threshold spring instead of friction,
the transient analysis (the melt's memory over the slide to alignment) on the aligned
configuration and on the moving path (fibre 2 sliding round fibre 1 on an ALE mesh: the
lift), without polymer, and with the shear-thinning Cross melt instead of the linear
PRF melt. Writes one HDF5 file per run and two_fibre.png into --out.
"""

import argparse
from pathlib import Path

import numpy as np

from micro.mesh import MeshSpec
from micro.plots import plot_two_fibre
from micro.two_fibre import DEFAULT_RATES, TwoFibreModel, TwoFibreSetup, no_polymer_path

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", default="results/two_fibre", help="output folder")
parser.add_argument("--quick", action="store_true", help="coarse mesh and 7 rates")
args = parser.parse_args()
out = Path(args.out)

rates = np.logspace(-3, 3, 7) if args.quick else DEFAULT_RATES
mesh = MeshSpec(h_max=0.2, h_min=0.02, gap_elements=1.0) if args.quick else None
setup = TwoFibreSetup()

model = TwoFibreModel(setup, law="maxwell", mesh=mesh)
results = {"friction": model.run(rates), "spring": model.run(rates, friction="spring")}
model.close()
transient = TwoFibreModel(setup, law="maxwell", mesh=mesh, analysis="transient")
results["transient"] = transient.run(rates)
transient.close()
moving = TwoFibreModel(setup, law="maxwell", mesh=mesh, analysis="transient", path="moving", n_steps=10)
results["moving path"] = moving.run(rates)
moving.close()
results["no polymer"] = TwoFibreModel(TwoFibreSetup(polymer=False)).run(rates)
cross = TwoFibreModel(setup, law="cross", mesh=mesh)
results["Cross melt"] = cross.run(rates)
cross.close()

rank0 = model.comm is None or model.comm.rank == 0
for name, r in results.items():
    if rank0:
        r.save(out / f"two_fibre_{name.replace(' ', '_')}.h5")
path = no_polymer_path(setup, np.linspace(-2.5, 2.5, 201))
if rank0:
    plot_two_fibre(results, out / "two_fibre.png", path_curves=path)
    mu_fn = setup.F_s
    print(f"{'rate 1/s':>9} {'F_x/muF_N':>10} {'eta Pa.s':>10} {'spring/friction':>16} {'transient/q-s':>14} "
          f"{'moving lift/drag':>17} {'Cross F_x/muF_N':>16}")
    for i, g in enumerate(rates):
        print(f"{g:9.3g} {results['friction'].F_x[i] / mu_fn:10.4g} {results['friction'].eta[i]:10.4g} "
              f"{results['spring'].F_x[i] / results['friction'].F_x[i]:16.6f} "
              f"{results['transient'].F_x[i] / results['friction'].F_x[i]:14.5f} "
              f"{results['moving path'].F_y_FM[i] / results['moving path'].F_x_FM[i]:17.4g} "
              f"{results['Cross melt'].F_x[i] / mu_fn:16.4g}")
    print("figure:", out / "two_fibre.png")
