"""Error against run time for the RVE (issue 4): η_RVE and f_move at 0.01, 4 and
1000 1/s on the mesh presets coarse → medium → fine → paper (packing seed 0, springs,
quasi-steady), the error of each against the finest, the wall time of each rung
(meshing, set-up, basis and the sweep), and the difference between the quasi-steady and
the transient analysis (20 steps; and 5 and 80 steps on the coarsest mesh, the
time-step ladder).

    .venv/bin/python bench/rve_convergence.py [--levels coarse medium fine paper]
    .venv/bin/python bench/rve_convergence.py --package-data-only   # no FE: convert the last results

Writes bench/results/rve_convergence.json and docs/results/rve_convergence.png, and
the mesh errors the run report quotes into the package, macro/data/rve_mesh_errors.json
(read by macro/report.py through importlib.resources). ``--package-data-only`` writes
that file from the existing bench/results/rve_convergence.json without running
anything.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from _common import RESULTS, finish, machine, peak_rss_mb, write_json  # first: micro sets one BLAS thread per MPI rank before numpy loads
import numpy as np

PACKAGE_DATA = Path(__file__).resolve().parents[1] / "macro" / "data" / "rve_mesh_errors.json"


def package_mesh_errors(conv: dict) -> dict:
    """The figures of a rve_convergence result that the run report needs: per mesh
    preset its size and its relative error in η_RVE (and absolute error in f_move)
    against the finest rung, at the ladder's rates (1/s)."""
    levels = conv["levels"]
    return {
        "what": "RVE mesh ladder (packing seed 0, springs, quasi-steady): error of each mesh preset against the "
                "finest rung",
        "command": ".venv/bin/python bench/rve_convergence.py",
        "written_from": "bench/results/rve_convergence.json",
        "rates_1_per_s": [float(r) for r in conv["rates"]],
        "reference_level": levels[-1]["level"],
        "levels": [{"level": lev["level"], "triangles": int(lev["triangles"]), "dofs": int(lev["dofs"]),
                    "wall_s": float(lev["wall_s"]),
                    "eta_rel_error": [float(e) for e in lev["eta_rel_error"]],
                    "f_move_abs_error": [float(e) for e in lev["f_move_abs_error"]]} for lev in levels],
        "mpi_ranks": int(conv.get("mpi_ranks", 1)),
        "versions": conv.get("versions", {}),
        "machine": conv.get("machine", {}),
    }


def write_package_data(conv: dict, path=PACKAGE_DATA) -> Path:
    """Write :func:`package_mesh_errors` of ``conv`` to ``path`` (atomically)."""
    return write_json(path, package_mesh_errors(conv))


p = argparse.ArgumentParser()
p.add_argument("--levels", nargs="+", default=["coarse", "medium", "fine", "paper"])
p.add_argument("--package-data-only", action="store_true",
               help="write macro/data/rve_mesh_errors.json from bench/results/rve_convergence.json and stop")
p.add_argument("--package-data", default=str(PACKAGE_DATA), help="where to write the package-data JSON")
args = p.parse_args()
if args.package_data_only:
    print(f"wrote {write_package_data(json.loads((RESULTS / 'rve_convergence.json').read_text()), args.package_data)}")
    sys.exit(0)

from micro.fe import MPI, versions  # noqa: E402
from micro.rve import MESH_PRESETS, RVEModel, RVESetup  # noqa: E402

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
result = finish("rve_convergence", {"wall_s": sum(r["wall_s"] for r in rows),
                                    "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM), "mpi_ranks": comm.size,
                                    "rates": RATES.tolist(), "levels": rows, "versions": versions(),
                                    "machine": machine()},
                rank=comm.rank)
if comm.rank == 0 and args.levels == p.get_default("levels"):  # the full ladder: what the report quotes
    write_package_data(json.loads(json.dumps(result, default=float)), args.package_data)
