"""Which ingredient of the paper's RVE does what (issue 15, item 6), on the fixed packing:
each ingredient the library has switched on alone and then together, over the five
arrangements, with the numbers the rheology table and the process law take from them.

    .venv/bin/python bench/rve_ingredients.py [--mesh paper|fine|medium|coarse] [--seeds 0 1 2 3 4]
    .venv/bin/python bench/rve_ingredients.py --part gaps     # only the viscous level's gap ladder

Rows (every one from the same packings; nothing fitted, nothing tuned):

* ``quasi-steady``: the shipped table's analysis, the melt relaxed (η₀), rigid-plastic
  springs.
* ``memory``: the transient ramp to 5 % with the linear PRF modes' memory, springs still
  rigid-plastic (their elastic travel δ_s made 10⁻⁴ µm, 1/1000 of the paper's).
* ``elastic springs``: the transient ramp with the paper's springs (elastic over
  δ_s = 0.1 µm, then F_s), the melt Newtonian at the PRF law's η₀ (no memory).
* ``memory + elastic springs``: both (the library's transient analysis).
* ``memory + elastic springs, δ_s = 0.05 µm`` and ``0.2 µm``: how strongly the result
  depends on the paper's δ_s (half and twice it): a sensitivity, not a fit.
* ``no North springs``: quasi-steady, the North fibres without springs (the platen's
  frictional n_N F_s removed from τ_RVE; f_move over the free fibres).
* ``counted: free fibres only``: quasi-steady, f_move counted over the free fibres (the
  North fibres, which always slide, left out of the count).
* ``clearance 0.05 µm``, ``φ = 0.55``: the packing's statistics changed (new packings from
  the same seeds), quasi-steady.

For each row: γ̇3 (where the mean f_move reaches 0.955), τ_y,max (τ_RVE there), the melt's
share of it (1 − R_f at γ̇3), f_move at 0.01, 0.5 and 4 1/s, the last movers of every
arrangement, and η_RVE/η_PEEK at 10 and 100 1/s. The transient rows also get a step
ladder on the first arrangement (n_steps 10, 20, 40, 80).

Part ``gaps``: the viscous level against a mesh that refines *inside* the narrowest gaps
(the arrangement with the narrowest fibre–fibre gap, no springs, quasi-steady): h_min and
the elements across a gap (h_min 0.02 → 0.0025 µm, 1 → 8 elements across) at the coarse
h_max, and at the preset's h_max for the two ends.

Writes bench/results/rve_ingredients.json (rendered into docs/results/rve.md); with
``--part gaps`` at the paper mesh it replaces only the gap ladder in that file.
"""

import argparse
import time
from dataclasses import replace

from _common import finish, machine, peak_rss_mb  # first: micro sets one BLAS thread per MPI rank before numpy loads
from _rve_rows import count_free, summarise
import numpy as np

from micro.fe import MPI, versions
from micro.melt import Newtonian
from micro.mesh import MeshSpec
from micro.rates import PAPER_RATES
from micro.rve import MESH_PRESETS, RVEModel, RVESetup, rve_cell

p = argparse.ArgumentParser()
p.add_argument("--mesh", default="paper", choices=sorted(MESH_PRESETS))
p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
p.add_argument("--steps", type=int, default=20, help="time steps of the transient rows")
p.add_argument("--part", choices=["all", "ingredients", "gaps"], default="all")
args = p.parse_args()
comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)
RATES = PAPER_RATES
RIGID_TRAVEL = 1e-4  # µm: the springs' elastic travel in the 'memory' row (1/1000 of the paper's 0.1 µm)
ETA_PEEK = None  # the PRF law's η₀, set below


def ingredients() -> tuple[dict, dict]:
    global ETA_PEEK
    rows = {}
    ladder = {}
    walls = {}
    by = {name: [] for name in ("quasi-steady", "memory", "elastic springs", "memory + elastic springs",
                                "memory + elastic springs, δ_s = 0.05 µm", "memory + elastic springs, δ_s = 0.2 µm",
                                "no North springs", "clearance 0.05 µm", "φ = 0.55")}
    for seed in args.seeds:
        t0 = time.perf_counter()
        m = RVEModel(RVESetup(seed=seed), mesh=args.mesh, comm=comm)
        ETA_PEEK = m.law.eta0
        by["quasi-steady"].append(m.run(RATES, show_progress=False))
        base = m.setup
        m.setup = replace(base, spring_travel=RIGID_TRAVEL)
        by["memory"].append(m.run(RATES, analysis="transient", n_steps=args.steps, show_progress=False))
        if seed == args.seeds[0]:
            ladder["memory"] = {n: m.run(RATES, analysis="transient", n_steps=n, show_progress=False)
                                for n in (10, 20, 40, 80)}
        m.setup = base
        by["memory + elastic springs"].append(m.run(RATES, analysis="transient", n_steps=args.steps,
                                                    show_progress=False))
        if seed == args.seeds[0]:
            ladder["memory + elastic springs"] = {n: m.run(RATES, analysis="transient", n_steps=n,
                                                           show_progress=False) for n in (10, 20, 40, 80)}
        for travel in (0.05, 0.2):  # the sensitivity to the paper's δ_s (a measurement, not a fit)
            m.setup = replace(base, spring_travel=travel)
            by[f"memory + elastic springs, δ_s = {travel:g} µm"].append(
                m.run(RATES, analysis="transient", n_steps=args.steps, show_progress=False))
        m.setup = replace(base, north_springs=False)
        by["no North springs"].append(m.run(RATES, analysis="quasi-steady", show_progress=False))
        m.close()
        walls.setdefault("maxwell_model_s", []).append(time.perf_counter() - t0)

        t0 = time.perf_counter()
        mn = RVEModel(RVESetup(seed=seed), law=Newtonian(ETA_PEEK), mesh=args.mesh, comm=comm)
        by["elastic springs"].append(mn.run(RATES, analysis="transient", n_steps=args.steps, show_progress=False))
        if seed == args.seeds[0]:
            ladder["elastic springs"] = {n: mn.run(RATES, analysis="transient", n_steps=n, show_progress=False)
                                         for n in (10, 20, 40, 80)}
        mn.close()
        walls.setdefault("newtonian_model_s", []).append(time.perf_counter() - t0)

        for name, kw in (("clearance 0.05 µm", dict(clearance=0.05)), ("φ = 0.55", dict(volume_fraction=0.55))):
            t0 = time.perf_counter()
            mp = RVEModel(RVESetup(cell=rve_cell(seed, **kw), seed=seed), mesh=args.mesh, comm=comm)
            by[name].append(mp.run(RATES, show_progress=False))
            mp.close()
            walls.setdefault(f"{name} model_s", []).append(time.perf_counter() - t0)
        say(f"seed {seed}: done ({sum(w[-1] for w in walls.values()):.1f} s)")

    commands = {name: f".venv/bin/python bench/rve_ingredients.py --mesh {args.mesh}" for name in by}
    for name, runs in by.items():
        rows[name] = summarise(runs, ETA_PEEK)
        rows[name]["analysis"] = runs[0].analysis
        rows[name]["command"] = commands[name]
    rows["counted: free fibres only"] = summarise(by["quasi-steady"], ETA_PEEK, count=count_free)
    rows["counted: free fibres only"]["analysis"] = "quasi-steady"
    rows["counted: free fibres only"]["command"] = commands["quasi-steady"]
    steps = {}
    for name, ld in ladder.items():
        ns = sorted(ld)
        ref = ld[ns[-1]]
        steps[name] = {"n_steps": ns, "seed": args.seeds[0],
                       "f_move_at": {f"{x:g}": [float(ld[n].at(x)["f_move"]) for n in ns] for x in (0.01, 0.5, 4.0)},
                       "tau_rel_diff_to_finest_at": {
                           f"{x:g}": [abs(ld[n].at(x)["tau_RVE"] / ref.at(x)["tau_RVE"] - 1.0) for n in ns]
                           for x in (0.01, 0.5, 4.0, 100.0)}}
    return rows, {"step_ladder": steps, "walls_s": {k: float(np.sum(v)) for k, v in walls.items()}}


def gaps() -> dict:
    """The viscous level (no springs, quasi-steady) on meshes refined inside the gaps, for
    the packing of ``args.seeds`` with the narrowest fibre–fibre gap."""
    narrowest = {s: float(rve_cell(s).min_gap()[0]) for s in args.seeds}
    seed = min(narrowest, key=narrowest.get)
    h_max_coarse = MESH_PRESETS["coarse"]["h_max"]
    rungs = [(h_max_coarse, 0.02, 1.0), (h_max_coarse, 0.01, 2.0), (h_max_coarse, 0.005, 4.0),
             (h_max_coarse, 0.0025, 8.0)]
    if args.mesh != "coarse":
        hp = MESH_PRESETS[args.mesh]["h_max"]
        rungs += [(hp, MESH_PRESETS[args.mesh]["h_min"], MESH_PRESETS[args.mesh]["gap_elements"]),
                  (hp, 0.0025, 8.0)]
    out = []
    for h_max, h_min, ge in rungs:
        t0 = time.perf_counter()
        m = RVEModel(RVESetup(seed=seed, springs=False), mesh=MeshSpec(h_max=h_max, h_min=h_min, gap_elements=ge),
                     comm=comm)
        r = m.run([10.0, 100.0], show_progress=False)
        row = {"h_max_um": h_max, "h_min_um": h_min, "gap_elements": ge, "triangles": m.mesh_info["triangles"],
               "dofs": m.mesh_info["dofs"], "eta_over_eta_PEEK": (r.eta_RVE / m.law.eta0).tolist(),
               "wall_s": time.perf_counter() - t0}
        m.close()
        out.append(row)
        say(f"gaps: seed {seed}, h_max {h_max:g} h_min {h_min:g} x{ge:g}: {row['triangles']} triangles, "
            f"eta/eta_PEEK {np.round(row['eta_over_eta_PEEK'], 3)} ({row['wall_s']:.1f} s)")
    return {"seed": seed, "narrowest_gap_um": narrowest[seed], "narrowest_gap_per_seed_um": narrowest,
            "rates_1_per_s": [10.0, 100.0], "rungs": out}


RVEModel(RVESetup(), mesh="coarse", comm=comm).run([1.0], show_progress=False)  # JIT warm-up
t_all = time.perf_counter()
figures = {"mesh": args.mesh, "seeds": args.seeds, "steps": args.steps, "rates": RATES.tolist(),
           "rigid_travel_um": RIGID_TRAVEL}
if args.part in ("all", "ingredients"):
    rows, extra = ingredients()
    figures["eta_PEEK_Pa_s"] = ETA_PEEK
    figures["rows"] = rows
    figures.update(extra)
    for name, r in rows.items():
        say(f"{name:>26}: rate_y_max {r['rate_y_max_1_per_s']:.3g} 1/s, tau_y_max {r['tau_y_max_Pa']:.4g} Pa, "
            f"melt share {r['melt_share_of_tau_y_max']:.3f}, f_move {r['f_move_at']}, "
            f"eta/eta_PEEK {r['eta_over_eta_PEEK_at']}")
if args.part in ("all", "gaps"):
    figures["gaps"] = gaps()
figures["wall_s_total"] = time.perf_counter() - t_all
suffix = "" if args.part == "all" and args.mesh == "paper" else f"_{args.part}_{args.mesh}"
if args.part == "gaps" and args.mesh == "paper" and comm.rank == 0:
    import json

    from _common import RESULTS

    old = RESULTS / "rve_ingredients.json"
    if old.exists():  # the rows stay those of the full run; the gap ladder is replaced
        kept = json.loads(old.read_text())
        kept["gaps"] = figures["gaps"]
        kept["gaps_wall_s"] = figures["wall_s_total"]
        figures = {k: v for k, v in kept.items() if k not in ("bench", "wall_s", "peak_rss_mb", "mpi_ranks",
                                                               "versions", "machine")}
        figures["wall_s_total"] = kept["wall_s"]
        suffix = ""
figures = comm.bcast(figures, root=0)
suffix = comm.bcast(suffix, root=0)
finish(f"rve_ingredients{suffix}", {"wall_s": figures.pop("wall_s_total"), **figures,
                                    "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM), "mpi_ranks": comm.size,
                                    "versions": versions(), "machine": machine()}, rank=comm.rank)
