"""The FE cross-section of a tape through one rigid-roller pass, with fields for ParaView.

    .venv/bin/python examples/fe_pass.py                   # mesh 0.2 h, 10 steps (about a minute)
    .venv/bin/python examples/fe_pass.py --quick           # mesh 0.5 h, 4 steps: what the test runs
    .venv/bin/mpiexec -n 2 .venv/bin/python examples/fe_pass.py --quick

A 0.14 mm × 6.35 mm tape with the table law (the shipped paper-resolution table, or
--table) passes under a rigid 30 mm roller set 10 % below its thickness at 0.1 m/s.
The quarter cross-section is solved with its free lateral surface (remeshed every
step), the yield branch regularised (Papanastasiou, --m). Compared with the thin-film
model on the same gap history. Writes into --out:

* fields/fe_squeeze_NNNN.xdmf (+ .h5): velocity, pressure, shear rate and the
  yielded indicator at every step (one file a step, since the mesh changes; meshio.read
  reads each), and fields/fe_squeeze_series.xdmf, the steps as one time series (open it
  in ParaView or with pyvista);
* fe_pass.h5 (the history), fe_pass.png (load against the thin film, the free
  surface, the yielded fraction).
"""

import argparse
from pathlib import Path

import numpy as np

from macro.data import shipped_table
from macro.fe_squeeze import fe_squeeze_under_gap
from macro.laws import TableLaw
from macro.roller import RigidRoller, Tape, roller_pass
from macro.thin_film import squeeze_under_gap
from micro.io import atomic_path

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--table", default=str(shipped_table()), help="rheology table (HDF5)")
parser.add_argument("--out", default="results/fe_pass", help="output folder")
parser.add_argument("--m", type=float, default=1.0, help="Papanastasiou parameter, s")
parser.add_argument("--quick", action="store_true", help="mesh 0.5 h and 4 steps")
args = parser.parse_args()
out = Path(args.out)

law = TableLaw.from_table(args.table)
tape = Tape(0.14e-3, 6.35e-3)
rp = roller_pass(RigidRoller(gap=0.9 * tape.thickness, radius=0.03), tape, 0.1)
mesh, steps = (0.5, 4) if args.quick else (0.2, 10)
hist = fe_squeeze_under_gap(law, rp.gap, tape.half_width, rp.t_end, n_steps=steps, gap_rate=rp.gap_rate,
                            mesh_size=mesh, m=args.m, out_dir=out / "fields")
thin = squeeze_under_gap(law, rp.gap, tape.half_width, rp.t_end, n_steps=steps, gap_rate=rp.gap_rate)

from micro.fe import MPI  # noqa: E402  (already imported by the FE model)

if MPI.COMM_WORLD.rank == 0:
    hist.save(out / "fe_pass.h5")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8), constrained_layout=True)
    ax[0].plot(hist.t * 1e3, hist.F / 1e6, "o-", label="FE")
    ax[0].plot(thin.t * 1e3, thin.F / 1e6, "--", label="thin film")
    ax[0].set(xlabel="time under the roller (ms)", ylabel="load on the roller (MN/m)", title="load per unit depth")
    ax[0].legend()
    for i in sorted({0, len(hist.t) // 2, len(hist.t) - 1}):
        fs = hist.free_surface[i] * 1e3
        ax[1].plot(fs[:, 0], fs[:, 1] * 1e3, label=f"t = {hist.t[i] * 1e3:.2f} ms")
    ax[1].set(xlabel="x (mm)", ylabel="y (µm)", title="free surface (quarter)")
    ax[1].legend(fontsize=8)
    ax[2].plot(hist.t * 1e3, hist.yielded_fraction, "o-")
    ax[2].set(xlabel="time under the roller (ms)", ylabel="yielded area fraction", ylim=(0, 1.05),
              title=f"τ_eq > τ_y = {law.tau_y:.0f} Pa")
    with atomic_path(out / "fe_pass.png") as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
    k = int(np.argmax(hist.F))
    print(f"rigid roller: {rp.t_end * 1e3:.2f} ms under the roller, gap {tape.thickness * 1e3:.3f} -> "
          f"{hist.h[-1] * 1e3:.3f} mm; mesh {mesh} h, {steps} steps, m = {args.m:g} s")
    print(f"peak load FE {hist.F[k]:.4g} N/m, thin film {thin.F[k]:.4g} N/m (ratio {hist.F[k] / thin.F[k]:.4f})")
    print(f"final half-width: mean {hist.W[-1] * 1e3:.4f} mm, edge {hist.x_max[-1] * 1e3:.4f} mm, thin film "
          f"{thin.W[-1] * 1e3:.4f} mm; max area drift {np.max(np.abs(hist.area_drift)):.2e}; "
          f"yielded fraction >= {hist.yielded_fraction.min():.3f}; status {hist.status}")
    print(f"wrote {out}/fe_pass.h5, fe_pass.png and {len(list((out / 'fields').glob('*.xdmf')))} XDMF files in "
          f"{out}/fields")
