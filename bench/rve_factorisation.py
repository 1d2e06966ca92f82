"""How long the RVE's linear algebra takes at the paper's resolution (groundwork for
issue 4): an NNA packing (seed 0), meshed like the paper (0.08 µm seed, finer between
close fibres), Newtonian melt; times for meshing, the constraint map, the first solve
(assembly + PtAP + MUMPS factorisation + solve), and a re-solve with the factors. Then
the MUMPS ordering: the same reduced matrix factorised (LDLᵀ) with METIS, MUMPS'
default, and with AMF, the library's choice, each with its analysis (symbolic) and
factorisation (numeric) time from PETSc's log, its flops and the residual of a solve.

    .venv/bin/python bench/rve_factorisation.py [--preset paper|coarse]
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_factorisation.py

Writes bench/results/rve_factorisation[_preset][_npN].json.
"""

import argparse
import time

from _common import finish, machine, peak_rss_mb  # first: micro sets one BLAS thread per MPI rank before numpy loads
import numpy as np

from micro.fe import MPI, PETSc, versions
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
PETSc.Log.begin()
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

# the ordering: METIS (MUMPS' default) against AMF (icntl 7 = 2, 12 = 1: the library's)
Ar = s._Ar
b = Ar.createVecLeft()
b.setRandom()
x, res = b.duplicate(), b.duplicate()
opts = PETSc.Options()
orderings = {}
for name, icntl in (("metis", {7: 5}), ("amf", {7: 2, 12: 1})):
    ev = {k: PETSc.Log.Event(k).getPerfInfo()["time"] for k in ("MatCholFctrSym", "MatCholFctrNum")}
    ksp = PETSc.KSP().create(comm)
    ksp.setOptionsPrefix(f"order_{name}_")
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("cholesky")
    pc.setFactorSolverType("mumps")
    ksp.setOperators(Ar)
    pc.setFactorSetUpSolverType()
    F = pc.getFactorMatrix()
    for k, v in icntl.items():
        F.setMumpsIcntl(k, v)
    t0 = time.perf_counter()
    ksp.setUp()
    t_fact = time.perf_counter() - t0
    ksp.solve(b, x)
    Ar.mult(x, res)
    res.axpy(-1.0, b)
    after = {k: PETSc.Log.Event(k).getPerfInfo()["time"] for k in ev}
    orderings[name] = {"factorisation_s": t_fact, "analysis_s": after["MatCholFctrSym"] - ev["MatCholFctrSym"],
                       "numeric_s": after["MatCholFctrNum"] - ev["MatCholFctrNum"], "flops": F.getMumpsRinfog(3),
                       "factor_mb": F.getMumpsInfog(21), "residual": res.norm() / b.norm()}
    say(f"  MUMPS LDLT, {name}: {t_fact:.2f} s (analysis {orderings[name]['analysis_s']:.2f} s, factorisation "
        f"{orderings[name]['numeric_s']:.2f} s), {orderings[name]['flops']:.3g} flops, "
        f"{orderings[name]['factor_mb']} MB, residual {orderings[name]['residual']:.1e}")
    ksp.destroy()

name = "rve_factorisation" + ("" if args.preset == "paper" else f"_{args.preset}") + ("" if comm.size == 1 else f"_np{comm.size}")
finish(name, {
    "wall_s": t_mesh + t_setup + t_first, "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM),
    "mpi_ranks": comm.size, "preset": args.preset, "triangles": cm.info["triangles"], "dofs": s.num_dofs,
    "fibres": len(cell.fibres), "mesh_s": t_mesh, "setup_s": t_setup, "first_solve_s": t_first,
    "resolve_s": info2.wall_s, "orderings": orderings, "paper_elements": 250000, "versions": versions(), "machine": machine(),
}, rank=comm.rank)
