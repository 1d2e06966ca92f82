"""How long the RVE's linear algebra takes at the paper's resolution (groundwork for
issue 4): an NNA packing (seed 0), meshed like the paper (0.08 µm seed, finer between
close fibres), Newtonian melt; times for meshing, the constraint map, the first solve
(assembly + PtAP + MUMPS factorisation + solve), and a re-solve with the factors.

    .venv/bin/python bench/rve_factorisation.py [--preset paper|coarse]
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_factorisation.py

Writes bench/results/rve_factorisation[_preset][_npN].json.
"""

import argparse
import time

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro._dolfinx import MPI, versions
from micro.fibre_flow import FibreFlowSolver
from micro.melt import Newtonian
from micro.mesh import MeshSpec, mesh_cell
from micro.packing import nna_packing

PRESETS = {"paper": MeshSpec(h_max=0.08, h_min=0.02, gap_elements=2.0),
           "coarse": MeshSpec(h_max=0.4, h_min=0.02, gap_elements=1.0)}
p = argparse.ArgumentParser()
p.add_argument("--preset", default="paper", choices=sorted(PRESETS))
args = p.parse_args()
comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)

cell = nna_packing(seed=0)
# warm-up on a coarse mesh (JIT)
FibreFlowSolver(mesh_cell(cell, PRESETS["coarse"], comm=comm), Newtonian(421.0)).solve(np.zeros((len(cell.fibres), 2)))

t0 = time.perf_counter()
cm = mesh_cell(cell, PRESETS[args.preset], comm=comm)
t_mesh = time.perf_counter() - t0
t0 = time.perf_counter()
s = FibreFlowSolver(cm, Newtonian(421.0))
t_setup = time.perf_counter() - t0
U = np.zeros((len(cell.fibres), 2))
top = int(np.argmax([f.y for f in cell.fibres]))
U[top, 0] = 1.0
info = s.solve(U)
t_first = info.wall_s
U[top, 0] = 2.0
info2 = s.solve(U)
say(f"{args.preset}: {cm.info['triangles']} triangles, {s.num_dofs} dofs, {len(cell.fibres)} fibres, "
    f"vf {cell.volume_fraction:.3f}")
say(f"  mesh {t_mesh:.2f} s, FE set-up + constraint map {t_setup:.2f} s, first solve (assemble, PtAP, factorise, "
    f"solve) {t_first:.2f} s, re-solve {info2.wall_s:.3f} s (refactorised: {info2.refactorised})")
name = "rve_factorisation" + ("" if args.preset == "paper" else f"_{args.preset}") + ("" if comm.size == 1 else f"_np{comm.size}")
finish(name, {
    "wall_s": t_mesh + t_setup + t_first, "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM),
    "mpi_ranks": comm.size, "preset": args.preset, "triangles": cm.info["triangles"], "dofs": s.num_dofs,
    "fibres": len(cell.fibres), "mesh_s": t_mesh, "setup_s": t_setup, "first_solve_s": t_first,
    "resolve_s": info2.wall_s, "paper_elements": 250000, "versions": versions(), "machine": machine(),
}, rank=comm.rank)
