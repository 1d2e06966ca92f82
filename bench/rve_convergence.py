"""Error against run time for the RVE (issue 4): η_RVE and f_move at 0.01, 4 and
1000 1/s on the mesh presets coarse → medium → fine → paper (packing seed 0, springs,
quasi-steady), the error of each against the finest, the wall time of each rung
(meshing, set-up, basis and the sweep), and the difference between the quasi-steady and
the transient analysis (20 steps; and 5 and 80 steps on the coarsest mesh, the
time-step ladder).

    .venv/bin/python bench/rve_convergence.py [--levels coarse medium fine paper]

Writes bench/results/rve_convergence.json and docs/results/rve_convergence.png.
"""

import argparse
import time
from pathlib import Path

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro._dolfinx import MPI, versions
from micro.rve import MESH_PRESETS, RVEModel, RVESetup

p = argparse.ArgumentParser()
p.add_argument("--levels", nargs="+", default=["coarse", "medium", "fine", "paper"])
args = p.parse_args()
comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)
RATES = np.array([0.01, 4.0, 1000.0])

RVEModel(RVESetup(), mesh="coarse", comm=comm).run([1.0], show_progress=False)  # JIT warm-up
rows = []
for level in args.levels:
    t0 = time.perf_counter()
    m = RVEModel(RVESetup(seed=0), mesh=level, comm=comm)
    qs = m.run(RATES, show_progress=False)
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    tr = m.run(RATES, analysis="transient", n_steps=20, show_progress=False)
    t_tr = time.perf_counter() - t1
    steps = {}
    if level == args.levels[0]:
        for n in (5, 80):
            steps[n] = m.run(RATES, analysis="transient", n_steps=n, show_progress=False).eta_RVE.tolist()
    rows.append({"level": level, "spec": MESH_PRESETS[level], "triangles": m.mesh_info["triangles"],
                 "dofs": m.mesh_info["dofs"], "wall_s": wall, "transient_extra_s": t_tr, "eta": qs.eta_RVE.tolist(),
                 "f_move": qs.f_move.tolist(), "eta_transient": tr.eta_RVE.tolist(),
                 "f_move_transient": tr.f_move.tolist(), "eta_steps": steps, "mesh_s": m.wall["mesh_s"],
                 "basis_s": m.wall["basis_s"]})
    m.close()
    say(f"{level:>7}: {rows[-1]['triangles']:7d} triangles {rows[-1]['dofs']:8d} dofs {wall:6.1f} s  "
        f"eta {np.array2string(qs.eta_RVE, precision=5)}  f_move {np.round(qs.f_move, 3)}  "
        f"transient/qs {np.round(tr.eta_RVE / qs.eta_RVE, 4)}")
ref = rows[-1]
for r in rows:
    r["eta_rel_error"] = (np.abs(np.array(r["eta"]) / np.array(ref["eta"]) - 1)).tolist()
    r["f_move_abs_error"] = (np.abs(np.array(r["f_move"]) - np.array(ref["f_move"]))).tolist()
    r["transient_over_qs"] = (np.array(r["eta_transient"]) / np.array(r["eta"])).tolist()

if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micro.io import atomic_path

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    w = [r["wall_s"] for r in rows[:-1]]
    for j, g in enumerate(RATES):
        a.loglog(w, [r["eta_rel_error"][j] for r in rows[:-1]], "o-", label=f"η_RVE at {g:g} 1/s")
        b.semilogx(w, [r["f_move_abs_error"][j] for r in rows[:-1]], "s-", label=f"f_move at {g:g} 1/s")
    for r, x in zip(rows[:-1], w):
        a.annotate(r["level"], (x, max(r["eta_rel_error"])), fontsize=7)
    a.set_xlabel("wall time of the rung (s): mesh + basis + 3 rates")
    a.set_ylabel("relative error against the paper mesh")
    b.set_xlabel("wall time of the rung (s)")
    b.set_ylabel("|f_move − f_move(paper mesh)|")
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("RVE, seed 0, springs, quasi-steady: error against run time")
    fig.tight_layout()
    out = Path(__file__).resolve().parents[1] / "docs" / "results" / "rve_convergence.png"
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
finish("rve_convergence", {"wall_s": sum(r["wall_s"] for r in rows),
                           "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM), "mpi_ranks": comm.size,
                           "rates": RATES.tolist(), "levels": rows, "versions": versions(), "machine": machine()},
       rank=comm.rank)
