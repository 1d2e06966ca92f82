"""The RVE along its strain path (issue 15, first stage): one arrangement, the paper's 15
rates, coarse mesh, 0 → 5 % (micro.rve_path), beside the fixed-packing quasi-steady and
transient (elastic springs) analyses on the same mesh.

    .venv/bin/python bench/rve_path.py [--rates 0.01 1] [--seed 0] [--mesh coarse] [--no-contact]
                                       [--contact-friction 0.05]
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_path.py     # the rates split over the ranks
    .venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_path.py --memory  # also the path with the melt's memory

``--memory`` also runs every rate along the path with the Maxwell modes' memory
(``RVEPath(memory=True)``, :mod:`micro.rve_path_memory`): the row "path + memory" beside
"path", the transfers of the modes at the remeshes per rate, written to
bench/results/rve_path_memory.json (the default run's file is left alone).

Fibre contact at the clearance is on (``RVEPath(contact=True)``); ``--no-contact`` runs
the path without it, where a rate whose gaps would close below d_cl is recorded and
skipped. The default run (the coarse mesh, the paper's rates) also draws the results
page's figures, ``docs/results/rve_path.png`` (τ_RVE, f_move and |P|_min against γ per rate)
and ``docs/results/rve_path_packing.png`` (the packing at 5 % at 0.001, 0.5 and 1000 1/s,
moved fibres hatched, contacts drawn). Prints per rate the steps, remeshes, wall time, the pairs in contact (from which
strain, their force at 5 %) and the cost of a step over one assembly + LU of that step's
mesh; then the table numbers at 5 % (γ̇3 where f_move reaches 0.955,
τ_y,max, the melt's share 1 − R_f there, f_move at 0.01, 0.5 and 4 1/s, the last movers)
for the path and the two fixed-packing analyses. Wall times are of the work after the
imports (DOLFINx's forms compiled on first use are included in the first rate of each
rank). Last line: the JSON of CONVENTIONS.md, also in bench/results/rve_path.json.
"""

import argparse
import json
import math
import time
from pathlib import Path

from _common import RESULTS, finish, machine, peak_rss_mb  # first: micro sets one BLAS thread per MPI rank before numpy loads
import numpy as np

from micro.fe import MPI, direct_solver, versions
from micro.plots import plot_rve_path_curves, plot_rve_path_packing
from micro.rates import PAPER_RATES, merge_rates
from micro.rve import RVEModel
from micro.rve_path import ClearanceError, RVEPath, RVEPathResult
from micro.rve_setup import RVESetup
from micro.table import RheologyTable

p = argparse.ArgumentParser()
p.add_argument("--rates", type=float, nargs="+", default=list(PAPER_RATES))
p.add_argument("--seed", type=int, default=0)
p.add_argument("--mesh", default="coarse")
p.add_argument("--steps", type=int, default=20, help="time steps of the fixed-packing transient")
p.add_argument("--no-contact", action="store_true", help="the path without fibre contact (ClearanceError)")
p.add_argument("--contact-friction", type=float, default=0.0, help="μ, Coulomb friction at fibre contacts")
p.add_argument("--memory", action="store_true", help="also the path with the melt's memory (the Maxwell modes)")
args = p.parse_args()
ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "results"
world = MPI.COMM_WORLD
say = print if world.rank == 0 else (lambda *a, **k: None)
rates = np.sort(np.asarray(args.rates, dtype=float))


def summary(res) -> dict:
    """The table's numbers of one analysis (one arrangement); with one rate only its
    per-rate values (a table needs two rates)."""
    per_rate = {"f_move": res.f_move.tolist(), "tau_RVE_Pa": res.tau_RVE.tolist(), "R_f": res.R_f.tolist()}
    if res.gamma_dot.size < 2:
        return per_rate
    t = RheologyTable.from_results([res])
    g = t.gamma_dot
    ry = t.rate_y_max
    share = 1.0 - float(np.interp(math.log10(ry), np.log10(g), t.R_f)) if math.isfinite(ry) else math.nan
    order = res.last_to_move()
    last_rate = order[-1][1] if order else math.nan
    at = {f"{x:g}": float(res.f_move[int(np.argmin(abs(np.log(g / x))))]) for x in (0.01, 0.5, 4.0)}
    return {"rate_y_max_1_per_s": ry, "tau_y_max_Pa": t.tau_y_max, "melt_share_of_tau_y_max": share,
            "f_move_at": at, "last_movers": {"rate_1_per_s": last_rate, "fibres": [k for k, v in order if v == last_rate]},
            **per_rate}


# the rates over the ranks: each rank its own path model, largest step counts spread
mine = rates[world.rank::world.size]
t0 = time.perf_counter()
setup = RVESetup(seed=args.seed)


def joined(results):
    """One path record of several (their rates distinct), its rates in order: each path's
    steps and contacts (step rows counted within the path) through RVEPathResult.from_steps."""
    results = [r for r in results if r is not None]
    if not results:
        return None
    paths = []
    for r in results:
        c = np.asarray(r.contacts, dtype=float).reshape(-1, 4)
        for i, rate in enumerate(r.end.gamma_dot):
            rows = np.nonzero(r.rate_index == i)[0]
            mine = c[(c[:, 0] >= rows[0]) & (c[:, 0] <= rows[-1])] - [rows[0], 0, 0, 0]
            paths.append((float(rate), r.of_rate(i), r.info[i], mine))
    paths.sort(key=lambda x: x[0])
    end = None
    for r in results:
        end = merge_rates(end, r.end)
    return RVEPathResult.from_steps(end, [x[1] for x in paths], [x[2] for x in paths], results[0].controls,
                                    [x[3] for x in paths])


def run_paths(memory: bool):
    """This rank's rates along the path: (its joined RVEPathResult or None, the rates not
    run to 5 %)."""
    model = RVEPath(setup, law="maxwell", mesh=args.mesh, contact=not args.no_contact,
                    contact_friction=args.contact_friction, memory=memory, comm=MPI.COMM_SELF)
    done, failed = [], []
    for rate in mine:  # a rate whose gaps would close below d_cl and that contact did not hold: recorded, skipped
        try:
            done.append(model.run([rate], show_progress=False))
        except ClearanceError as e:
            failed.append({"rate_1_per_s": float(rate), "error": str(e)})
    model.close()
    return joined(done), failed


res, failed = run_paths(False)
failed = sum(world.allgather(failed), [])
wall_mine = time.perf_counter() - t0
parts = world.gather(res, root=0)
walls = world.gather(wall_mine, root=0)
wall_path = time.perf_counter() - t0
if args.memory:  # the same rates with the melt's memory
    t_m = time.perf_counter()
    res_m, failed_m = run_paths(True)
    failed_m = sum(world.allgather(failed_m), [])
    parts_m = world.gather(res_m, root=0)
    wall_memory = time.perf_counter() - t_m
if world.rank == 0:
    parts = [r for r in parts if r is not None]
    whole = joined(parts)
    if whole.problem() is not None:
        raise RuntimeError(f"the joined path record is implausible: {whole.problem()}")
    end = whole.end
    banding = []  # the banding criterion along each path (every step records it)
    for i, rate in enumerate(end.gamma_dot):
        s = whole.of_rate(i)
        banding.append({"rate_1_per_s": float(rate), "steps_banded": int(s["banded"].sum()), "steps": int(s["dt"].size),
                        "P_min_Pa_first_last": [float(s["P_min"][0]), float(s["P_min"][-1])]})
    per_rate = sorted((dict(i) for r in parts for i in r.info), key=lambda d: d["rate"])
    ratios = []
    for r in parts:
        s = r.steps
        keep = ~s["remeshed"]
        ratios.append(s["wall_s"][keep] / s["factorise_s"][keep])
    ratios = np.concatenate(ratios)
    step_walls = np.concatenate([r.steps["wall_s"][~r.steps["remeshed"]] for r in parts])
    tot_steps = sum(d["steps"] for d in per_rate)
    tot_fact = sum(float(r.steps["factorise_s"].sum()) for r in parts)
    tot_wall = sum(float(r.steps["wall_s"].sum()) for r in parts)
    for d in per_rate:
        say(f"{d['rate']:8.3g} 1/s: {d['steps']:3d} steps, {d['remeshes']} remeshes, {d['floor_steps']} at the floor, "
            f"{d['wall_s']:.1f} s" + "".join(f"; fibres {c['pair'][0]} and {c['pair'][1]} in contact from γ = "
                                             f"{c['from_gamma']:.4g}, λ = {c['force_end']:.3g} µN/µm at 5 %"
                                             for c in d["contacts"])
            + (f" (their share of τ_RVE {d['tau_contact_end']:.4g} Pa)" if d["contacts"] else ""))
    for f in failed:
        say(f"{f['rate_1_per_s']:8.3g} 1/s: not run to 5 %: {f['error']}")
    say(f"step cost / (assembly + LU): median {np.median(ratios):.2f}, max {ratios.max():.2f} (steps without a "
        f"remesh); all steps with the remeshes: {tot_wall / tot_fact:.2f}")
    t1 = time.perf_counter()
    fixed = RVEModel(setup, law="maxwell", mesh=args.mesh, comm=MPI.COMM_SELF)
    qs = fixed.run(end.gamma_dot, show_progress=False)  # the rates the path reached 5 % at
    tr = fixed.run(end.gamma_dot, analysis="transient", n_steps=args.steps, show_progress=False)
    # the floor as bench/rve_sweep.py measures it: one assembly + LU (analysis and
    # factorisation, a fresh solver) of the initial mesh's reduced Stokes system; the
    # path's steps refactorise with the analysis kept, so their own factorise_s is less
    fs = fixed._solver
    t_f = time.perf_counter()
    fs._factorise(fs.forms.J)
    ksp = direct_solver(MPI.COMM_SELF, "floor_")
    ksp.setOperators(fs._Ar)
    ksp.setUp()
    t_floor = time.perf_counter() - t_f
    ksp.destroy()
    fixed.close()
    wall_fixed = time.perf_counter() - t1
    rows = {"path": summary(end), "fixed_quasi_steady": summary(qs), f"fixed_transient_{args.steps}_steps": summary(tr)}
    memory = None
    if args.memory:
        parts_m = [r for r in parts_m if r is not None]
        end_m = parts_m[0].end
        for r in parts_m[1:]:
            end_m = merge_rates(end_m, r.end)
        rows["path + memory"] = summary(end_m)
        per_rate_m = sorted((dict(i) for r in parts_m for i in r.info), key=lambda d: d["rate"])
        transfers = [dict(rate_1_per_s=d["rate"], **t) for d in per_rate_m for t in d["memory"]["transfers"]]
        for d in per_rate_m:
            say(f"{d['rate']:8.3g} 1/s with memory: {d['steps']:3d} steps, {d['remeshes']} remeshes, "
                f"{d['wall_s']:.1f} s, {d['memory']['advection_substeps']} advection sub-steps"
                + "".join(f"; transfer at γ = {t['gamma']:.3g}: ∫τ change {t['integral_change']:.2g}, round trip "
                          f"L2 {t['round_trip_L2']:.2g}" for t in d["memory"]["transfers"]))
        for f in failed_m:
            say(f"{f['rate_1_per_s']:8.3g} 1/s with memory: not run to 5 %: {f['error']}")
        memory = {"wall_s": wall_memory, "per_rate": per_rate_m, "rates_needing_contact": failed_m,
                  "transfers": transfers,
                  "transfer_max": {k: max((t[k] for t in transfers), default=0.0)
                                   for k in ("integral_change", "round_trip_L2")}}
    coarse = RESULTS / "rve_path.json"
    estimate = None
    if args.mesh != "coarse" and coarse.exists():  # the table's cost at this mesh, from the coarse run's steps
        c = json.loads(coarse.read_text())
        per_step = float(np.median(step_walls))
        remesh_s = float(np.median([d["wall_s"] for d in per_rate])) - per_step * np.median([d["steps"] for d in
                                                                                           per_rate])
        n_remesh = sum(d["remeshes"] for d in c["per_rate"])
        estimate = {"per_step_s": per_step, "steps_per_arrangement_coarse": c["steps_total"],
                    "remeshes_per_arrangement_coarse": n_remesh, "arrangements": 5,
                    "table_s_one_rank": 5 * (c["steps_total"] * per_step + n_remesh * max(remesh_s, 0.0)),
                    "note": "the coarse run's step and remesh counts with this mesh's step cost; one rank"}
        say(f"estimated five-arrangement table at the {args.mesh} mesh: {estimate['table_s_one_rank'] / 3600:.2f} h "
            f"on one rank ({c['steps_total']} steps and {n_remesh} remeshes per arrangement at {per_step:.1f} s a step)")
    for name, r in rows.items() if all("rate_y_max_1_per_s" in r for r in rows.values()) else ():
        say(f"{name:>26}: γ̇3 {r['rate_y_max_1_per_s']:.3g} 1/s, τ_y,max {r['tau_y_max_Pa']:.4g} Pa, melt share "
            f"{r['melt_share_of_tau_y_max']:.3f}, f_move {r['f_move_at']}, last movers {r['last_movers']}")
    figures = {"wall_s": wall_path, "wall_per_rank_s": walls, "wall_fixed_packing_s": wall_fixed,
               "peak_rss_mb": peak_rss_mb(), "ranks": world.size, "seed": args.seed, "mesh": args.mesh,
               "dofs": end.mesh.get("dofs"), "rates": rates.tolist(), "per_rate": per_rate,
               "contact": not args.no_contact, "contact_friction": args.contact_friction,
               "rates_needing_contact": failed, "steps_total": tot_steps, "banding_along_the_path": banding,
               "pairs_in_contact": [dict(rate_1_per_s=d["rate"], **c) for d in per_rate for c in d["contacts"]],
               "step_cost_over_assembly_lu": {"median": float(np.median(ratios)), "max": float(ratios.max()),
                                              "all_steps_with_remeshes": tot_wall / tot_fact},
               "floor_fresh_assembly_lu_s": t_floor,
               "step_cost_over_fresh_assembly_lu": {"median": float(np.median(step_walls)) / t_floor,
                                                    "max": float(step_walls.max()) / t_floor},
               "targets": {"wall_s": 180.0, "step_cost_over_assembly_lu": 2.0},
               "controls": parts[0].controls, "analyses": rows, "table_cost_estimate": estimate,
               **({"memory": memory} if args.memory else {}),
               "paper": {"rate_y_max_1_per_s": 4.0, "f_move_at_0.5": 0.63},
               "machine": machine(), "versions": versions()}
    # the default run (coarse mesh, the paper's rates) is the one the docs render; any other
    # writes beside it, named by its mesh and its number of rates
    full = args.mesh == "coarse" and np.array_equal(np.sort(rates), np.sort(np.asarray(PAPER_RATES)))
    if full and not args.memory:  # the figures of the results page: the curves per rate, the packing at 5 % (Fig. 9 insets)
        g = whole.end.gamma_dot
        insets = sorted({int(np.argmin(abs(np.log(g / x)))) for x in (0.001, 0.5, 1000.0)})
        figures["figures"] = [str(plot_rve_path_curves(whole, DOCS / "rve_path.png").relative_to(ROOT)),
                              str(plot_rve_path_packing(whole, insets, DOCS / "rve_path_packing.png").relative_to(ROOT))]
        figures["figure_rates_1_per_s"] = [float(g[i]) for i in insets]
    name = "rve_path_memory" if args.memory else "rve_path"
    finish(name if full else f"{name}_{args.mesh}_{rates.size}_rates", figures)
