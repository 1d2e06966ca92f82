"""Speed of the two-fibre sweep (issue 3): 15 rates (13 log-spaced + 0.5 and 4 1/s),
with and without polymer, friction and spring variants, at the default mesh.

    .venv/bin/python bench/two_fibre_speed.py
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/two_fibre_speed.py

Wall time after a warm-up run (forms JIT-compiled), meshing included; peak memory of
the whole process. The paper: 80 min (high rate) to 4 h (low rate) per rate on 48 cores.
Writes bench/results/two_fibre_speed[_npN].json.
"""

import time

from _common import finish, machine, peak_rss_mb

from micro.fe import MPI, versions
from micro.two_fibre import DEFAULT_MESH, DEFAULT_RATES, TwoFibreModel, TwoFibreSetup

comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)


def sweep(law, analysis="quasi-steady"):
    t0 = time.perf_counter()
    m = TwoFibreModel(TwoFibreSetup(), law=law, mesh=DEFAULT_MESH, analysis=analysis)
    a = m.run(DEFAULT_RATES, show_progress=False)
    b = m.run(DEFAULT_RATES, friction="spring", show_progress=False)
    m.close()
    c = TwoFibreModel(TwoFibreSetup(polymer=False)).run(DEFAULT_RATES, show_progress=False)
    return time.perf_counter() - t0, a, b, c


sweep("maxwell")  # warm-up
figs = {}
for law in ("maxwell", "cross"):
    wall, a, b, c = sweep(law)
    figs[law] = {"wall_s": wall, "rates": len(DEFAULT_RATES), "triangles": a.mesh["triangles"], "dofs": a.mesh["dofs"],
                 "per_rate_s": wall / len(DEFAULT_RATES)}
    say(f"{law:8s} quasi-steady sweep: {len(DEFAULT_RATES)} rates x (friction, spring, no polymer) in {wall:.2f} s "
        f"({a.mesh['triangles']} triangles, {a.mesh['dofs']} dofs) on {comm.size} rank(s)")
wall, a, b, c = sweep("maxwell", "transient")
q = sweep("maxwell")[1]
figs["maxwell_transient"] = {"wall_s": wall, "rates": len(DEFAULT_RATES), "n_steps": 5, "per_rate_s": wall / len(DEFAULT_RATES),
                             "F_x_transient_over_quasi_steady": (a.F_x / q.F_x).tolist(), "rates_1_per_s": a.gamma_dot.tolist()}
say(f"maxwell  transient sweep:    {len(DEFAULT_RATES)} rates x (friction, spring, no polymer) in {wall:.2f} s "
    f"(5 implicit steps per rate)")
say("F_x transient / quasi-steady: " + ", ".join(f"{g:g}: {x:.4f}" for g, x in zip(a.gamma_dot, a.F_x / q.F_x)))
say("paper (Abaqus, transient): 80 min to 4 h per rate on 48 cores")
name = "two_fibre_speed" + ("" if comm.size == 1 else f"_np{comm.size}")
finish(name, {
    "wall_s": figs["maxwell"]["wall_s"],
    "wall_transient_s": figs["maxwell_transient"]["wall_s"],
    "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM),
    "mpi_ranks": comm.size,
    "quasi_steady": figs,
    "target_quasi_steady_s": 10.0,
    "target_transient_s": 120.0,
    "paper_per_rate": "80 min to 4 h on 48 cores",
    "versions": versions(),
    "machine": machine(),
}, rank=comm.rank)
