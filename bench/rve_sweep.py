"""Speed, memory and results of the RVE (issue 4) at a mesh preset, default the paper's.

    .venv/bin/python bench/rve_sweep.py [--preset paper|fine|medium|coarse] [--seeds 0 1 2 3 4]
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_sweep.py --group-size 1   # arrangements in parallel

For the first seed: the 15-rate sweep (13 log-spaced over 10⁻³…10³ 1/s plus 0.5 and 4)
with springs, quasi-steady and transient (20 steps), and without springs, each timed with
meshing and the basis included; one assembly + LU factorisation of the same mesh's linear
Stokes system (the floor any method pays once), and each sweep as a multiple of it. Then
every seed (meshing included; all 15 rates, which cost no more than 0.01 and 1000 1/s
once the basis is built), split over groups of ranks with --group-size (e.g.
``mpiexec -n 2 ... --group-size 1``: one arrangement per rank), for the table.

Writes bench/results/rve_sweep_PRESET[_npN].json (the figures), and the RVE results and
the rheology table to bench/results/rve_PRESET/ (HDF5), which docs/rve.md and the
example's plots read.
"""

import argparse
import time

from _common import RESULTS, finish, machine, peak_rss_mb  # first: micro sets one BLAS thread per MPI rank before numpy loads
import numpy as np

from micro.fe import MPI, versions
from micro.rve import DEFAULT_RATES, RVEModel, RVESetup, run_arrangements
from micro.fe import direct_solver
from micro.table import RheologyTable

p = argparse.ArgumentParser()
p.add_argument("--preset", default="paper")
p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
p.add_argument("--steps", type=int, default=20)
p.add_argument("--group-size", type=int, default=None,
               help="ranks per arrangement group (default: all ranks split each mesh)")
args = p.parse_args()
comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)
out_dir = RESULTS / f"rve_{args.preset}"

# warm-up (JIT of the forms) on the coarse mesh
RVEModel(RVESetup(), mesh="coarse", comm=comm).run([1.0], show_progress=False)

seed0 = args.seeds[0]
t0 = time.perf_counter()
m = RVEModel(RVESetup(seed=seed0), mesh=args.preset, comm=comm)
qs = m.run(DEFAULT_RATES, springs=True, analysis="quasi-steady", show_progress=False)
t_qs = time.perf_counter() - t0
t0 = time.perf_counter()
tr = m.run(DEFAULT_RATES, springs=True, analysis="transient", n_steps=args.steps, show_progress=False)
t_tr_sweep = time.perf_counter() - t0
t0 = time.perf_counter()
ns = m.run(DEFAULT_RATES, springs=False, analysis="quasi-steady", show_progress=False)
t_ns_sweep = time.perf_counter() - t0
wall = dict(m.wall)
# the floor: one assembly + LU (analysis and factorisation, fresh solver) of this mesh's
# linear Stokes system, reduced by the constraints
s = m._solver
basis_timings = dict(s.basis_timings)
t0 = time.perf_counter()
s._factorise(s.forms.J)
ksp = direct_solver(comm, "floor_")
ksp.setOperators(s._Ar)
ksp.setUp()
t_floor = time.perf_counter() - t0
ksp.destroy()
mesh_info = m.mesh_info
m.close()
if comm.rank == 0:
    out_dir.mkdir(parents=True, exist_ok=True)
for name, r in (("springs_qs", qs), ("springs_transient", tr), ("no_springs_qs", ns)):
    if comm.rank == 0:
        r.save(out_dir / f"seed{seed0}_{name}.h5")
t_basis = wall["mesh_s"] + wall["setup_s"] + wall["basis_s"]
say(f"{args.preset}: {mesh_info['triangles']} triangles, {mesh_info['dofs']} dofs; mesh {wall['mesh_s']:.1f} s, "
    f"set-up {wall['setup_s']:.1f} s, basis {wall['basis_s']:.1f} s; floor (assemble + LU) {t_floor:.1f} s")
say(f"  quasi-steady sweep with springs (incl. mesh + basis): {t_qs:.1f} s = {t_qs / t_floor:.1f} x floor")
say(f"  transient sweep ({args.steps} steps) on the same basis: {t_tr_sweep:.2f} s "
    f"(from scratch {t_basis + t_tr_sweep:.1f} s = {(t_basis + t_tr_sweep) / t_floor:.1f} x floor)")

# five arrangements: every rate of the sweep (the rates after the basis are nearly free,
# so 0.01 and 1000 1/s cost the same as all 15), split over groups of ranks
t0 = time.perf_counter()
results, info = run_arrangements(args.seeds, rates=DEFAULT_RATES, mesh=args.preset, group_size=args.group_size,
                                 comm=comm, show_progress=False)
t_arr = time.perf_counter() - t0
per_seed = []
for seed, r in zip(args.seeds, results):
    if comm.rank == 0:
        r.save(out_dir / f"seed{seed}_springs_qs.h5")
    per_seed.append({"seed": seed, "fibres": r.setup["cell"]["n_fibres"], "volume_fraction": r.setup["cell"]["volume_fraction"],
                     "spring_fibres": len(r.setup["spring_fibres"]), "triangles": r.mesh["triangles"],
                     "eta_0.01": r.at(0.01)["eta_RVE"], "eta_1000": r.at(1000.0)["eta_RVE"],
                     "f_move_0.01": r.at(0.01)["f_move"], "wall_s": r.wall_s["total_s"]})
table = RheologyTable.from_results(results)
if comm.rank == 0:
    table.save(out_dir / "table.h5")
say(f"  {len(args.seeds)} arrangements, {DEFAULT_RATES.size} rates each, {comm.size // (args.group_size or comm.size)} "
    f"group(s) of ranks: {t_arr:.1f} s")
say("  table: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in table.summary().items()))


paper = {}
for g in (0.01, 0.5, 4.0, 100.0, 1000.0):
    a = qs.at(g)
    paper[f"{g:g}"] = {"f_move": a["f_move"], "R_f": a["R_f"], "tau_RVE_Pa": a["tau_RVE"], "eta_RVE": a["eta_RVE"],
                       "P_min_Pa": a["P_min"], "transient_f_move": tr.at(g)["f_move"],
                       "transient_eta": tr.at(g)["eta_RVE"], "no_springs_eta": ns.at(g)["eta_RVE"]}
last = qs.last_to_move()[-3:]
suffix = "" if comm.size == 1 else f"_np{comm.size}" + ("" if args.group_size is None else f"_g{args.group_size}")
finish(f"rve_sweep_{args.preset}{suffix}", {
    "wall_s": t_qs, "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM), "mpi_ranks": comm.size,
    "preset": args.preset, "triangles": mesh_info["triangles"], "dofs": mesh_info["dofs"],
    "fibres": qs.setup["cell"]["n_fibres"], "spring_fibres": len(qs.setup["spring_fibres"]),
    "north": len(qs.setup["north"]), "south": len(qs.setup["south"]), "rates": int(qs.gamma_dot.size),
    "mesh_s": wall["mesh_s"], "setup_s": wall["setup_s"], "basis_s": wall["basis_s"], "basis_parts_s": basis_timings,
    "floor_s": t_floor,
    "quasi_steady_sweep_s": t_qs, "quasi_steady_over_floor": t_qs / t_floor,
    "transient_sweep_on_basis_s": t_tr_sweep, "transient_from_scratch_s": t_basis + t_tr_sweep,
    "transient_steps": args.steps, "no_springs_sweep_on_basis_s": t_ns_sweep,
    "arrangements_s": t_arr, "arrangement_groups": comm.size // (args.group_size or comm.size), "per_seed": per_seed, "table": table.summary(),
    "log_eta_std_0.01": float(table.log_eta_std[np.argmin(abs(np.log(table.gamma_dot / 0.01)))]),
    "log_eta_std_1000": float(table.log_eta_std[-1]), "at": paper, "last_to_move": last,
    "eta_PEEK": 421.0, "viscous_ratio_eta_RVE_over_eta0_at_10": ns.at(10.0)["eta_RVE"] / 421.0,
    "paper_hours_per_rate": [1, 90], "paper_cores": 96, "versions": versions(), "machine": machine(),
}, rank=comm.rank)
