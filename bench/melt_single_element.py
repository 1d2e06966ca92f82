"""Benchmark of the melt stage (issue 2): calibration + single-element checks through
the FE solver for the three shipped laws, and a mesh ladder of the non-homogeneous
Poiseuille verification (error against run time).

    .venv/bin/python bench/melt_single_element.py
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/melt_single_element.py

Wall times are measured after a warm-up run (forms JIT-compiled and cached).
Writes bench/results/melt_single_element[_np2].json.
"""

import time

from _common import finish, machine, peak_rss_mb  # first: micro sets one BLAS thread per MPI rank before numpy loads
import numpy as np

from micro.fe import MPI, versions
from micro.calibration import peek_380C
from micro.melt_report import check_law
from micro.verification import poiseuille_fe

comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)

# warm-up: compile every form once
for kind in ("cross", "carreau-yasuda", "maxwell"):
    check_law(kind, rates=[1.0], strains=[0.01, 0.02], show_progress=False)
law = peek_380C("cross")
G = float(law.viscosity(1e4) * 1e4)
for q in (2, 4, 8):
    poiseuille_fe(law, G, ny=4, quadrature_degree=q)

figs = {}
t_all = time.perf_counter()
for kind in ("cross", "carreau-yasuda", "maxwell"):
    t0 = time.perf_counter()
    r = check_law(kind, show_progress=False)
    f = r["figures"]
    wall = time.perf_counter() - t0
    say(f"{kind:15s} plateau {f['plateau_Pa_s']:.2f} Pa.s  Newtonian (2 %) to {f['newtonian_limit_1_per_s']:.3g} 1/s  "
        f"Trouton {f['trouton_newtonian'][0]:.4f}..{f['trouton_newtonian'][1]:.4f}  "
        f"eta_E {f['extensional_plateau_Pa_s']:.0f} Pa.s  constancy(1-300 %) {100 * f['strain_constancy']:.2f} %  "
        f"FE-vs-exact {f['max_rel_error_fe']:.1e}  fit rms log10 {f['fit_rms_log10']:.1e}  [{wall:.2f} s]")
    figs[kind] = {**f, "wall_s": wall, "fe_points": 2 * 26 + 2 * 16}
melt_wall = time.perf_counter() - t_all

say("\nPoiseuille flow of the Cross melt, wall rate 1e4 1/s: error against run time")
say(f"{'ny':>4} {'dofs':>7} {'Newton':>6} {'max|u-u_exact|/u0':>18} {'|dp/dx err|':>12} {'wall s':>8} {'order':>6}")
ladder = []
for ny in (8, 16, 32, 64, 128):
    r = poiseuille_fe(law, G, ny=ny)
    if ladder:
        r["order"] = float(np.log2(ladder[-1]["u_max_rel_error"] / r["u_max_rel_error"]))
    ladder.append(r)
    say(f"{ny:4d} {r['dofs']:7d} {r['newton_iterations']:6d} {r['u_max_rel_error']:18.3e} {r['dpdx_rel_error']:12.3e} "
        f"{r['wall_s']:8.3f} {r.get('order', float('nan')):6.2f}")

say("\nquadrature degree of the non-linear viscous term (ny = 64)")
quad = []
for q in (2, 4, 8):
    r = poiseuille_fe(law, G, ny=64, quadrature_degree=q)
    quad.append(r)
    say(f"  degree {q}: max|u-u_exact|/u0 {r['u_max_rel_error']:.3e}  |dp/dx err| {r['dpdx_rel_error']:.3e}  "
        f"{r['wall_s']:.3f} s")

name = "melt_single_element" + ("" if comm.size == 1 else f"_np{comm.size}")
finish(name, {
    "wall_s": melt_wall,
    "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM),
    "mpi_ranks": comm.size,
    "laws": figs,
    "poiseuille_ladder": ladder,
    "poiseuille_quadrature": quad,
    "paper": {"plateau_Pa_s": 421.0, "newtonian_to_1_per_s": 10.0, "trouton": 3.97, "eta_E_Pa_s": 1672.0,
              "strain_constancy": "constant up to 300 % at 10 1/s"},
    "versions": versions(),
    "machine": machine(),
    "note": "wall_s: the three laws' checks (26 rates x 2 modes + 16 strains x 2 modes each), warm JIT",
}, rank=comm.rank)
