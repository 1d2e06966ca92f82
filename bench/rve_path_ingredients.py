"""Which ingredient of the paper's RVE does what along the strain path (issue 15, item 6,
the path rows): the RVE stepped from 0 to 5 % (micro.rve_path) with each path ingredient
switched on, beside the fixed-packing analyses of the same packings and mesh.

    .venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_path_ingredients.py [--seeds 0] [--mesh coarse]

Rows (the same packings, the paper's 15 rates; nothing fitted, nothing tuned):

* ``fixed: quasi-steady``: the shipped table's analysis (melt relaxed, rigid-plastic springs).
* ``fixed: memory + elastic springs``: the fixed-packing transient (20 steps).
* ``path, rigid-plastic springs``: the path with the springs' elastic travel made
  10⁻⁴ µm (1/1000 of the paper's δ_s), contact at d_cl (frictionless).
* ``path + elastic springs``: the paper's springs (δ_s = 0.1 µm), contact at d_cl
  (frictionless): ``bench/rve_path.py``'s default.
* ``path + elastic springs, Coulomb μ_f = 0.05``: Coulomb friction at the fibre–fibre
  contacts with the paper's μ_f (its RVE's friction is the springs; this is the option).
* ``path + elastic springs, close pairs start in contact``: every fibre pair closer than
  ``--touch`` (0.1 µm, the springs' travel) brought to the clearance d_cl before the
  path (a free member moved along the line of centres, closest pairs first; a fibre of
  a contact made is not moved again; a move that would bring another pair below d_cl is
  skipped), contact frictionless.
* ``path + memory + elastic springs``: the melt's memory carried along the path, when
  :class:`~micro.rve_path.RVEPath` has it (``memory=True``), contact frictionless.

For each row: γ̇3, τ_y,max and the melt's share of it, f_move at 0.01, 0.5 and 4 1/s, the
last movers, η_RVE/η_PEEK at 10 and 100 1/s (``bench/_rve_rows.py``), the pairs in
contact, and the wall time. The rates are split over the ranks (each rank a whole mesh
of its own, as ``bench/rve_path.py``). A rate a path cannot take to 5 % is recorded and
left out of its row. Writes bench/results/rve_path_ingredients.json (rendered into
docs/results/rve.md).
"""

import argparse
import inspect
import json
import math
import time
from dataclasses import replace

from _common import RESULTS, finish, machine, peak_rss_mb  # first: micro sets one BLAS thread per MPI rank before numpy loads
from _rve_rows import summarise
import numpy as np

from micro.fe import MPI, versions
from micro.geometry import Fibre, PeriodicCell
from micro.rates import PAPER_RATES, merge_rates, select_rates
from micro.rve import RVEModel
from micro.rve_path import ClearanceError, RVEPath
from micro.rve_setup import RVESetup

p = argparse.ArgumentParser()
p.add_argument("--seeds", type=int, nargs="+", default=[0])
p.add_argument("--mesh", default="coarse")
p.add_argument("--touch", type=float, default=0.1, help="µm: pairs closer than this start in contact")
p.add_argument("--rows", nargs="+", default=None,
               help="only these path rows (their names); they replace their rows in the result file, the others kept")
args = p.parse_args()
world = MPI.COMM_WORLD
say = print if world.rank == 0 else (lambda *a, **k: None)
RATES = np.asarray(PAPER_RATES, dtype=float)
RIGID_TRAVEL = 1e-4  # µm
MU_F = 0.05  # the paper's boundary-lubricated friction coefficient (sec. 2.3)
HAS_MEMORY = "memory" in inspect.signature(RVEPath).parameters


def touching_cell(cell: PeriodicCell, setup: RVESetup, touch: float):
    """``cell`` with every fibre pair closer than ``touch`` (µm) brought to the clearance
    (1 + 1e-3) d_cl by moving a free member along the line of centres, closest pairs
    first; a fibre of a contact made is not moved again, and a move that would bring any
    pair below d_cl is skipped. Returns
    (the new cell, the pairs brought into contact [(i, j, old gap)])."""
    free = set(setup.free)
    fibres = list(cell.fibres)
    moved, done = set(), []
    target = cell.clearance * (1 + 1e-3)
    for gap, i, j, s in cell.pair_gaps():
        if gap >= touch:
            break
        if gap <= target or i == j:
            continue
        mover = j if (j in free and j not in moved) else i if (i in free and i not in moved) else None
        if mover is None:
            continue
        fi, fj = fibres[i], fibres[j]
        dx, dy = fj.x + s[0] - fi.x, fj.y + s[1] - fi.y
        dist = math.hypot(dx, dy)
        ux, uy = dx / dist, dy / dist
        shift = dist - 0.5 * (fi.d + fj.d) - target  # the mover's travel towards the other (gap as it is now)
        if shift <= 0:
            continue
        f = fibres[mover]
        sx = -ux * shift if mover == j else ux * shift
        sy = -uy * shift if mover == j else uy * shift
        trial = list(fibres)
        trial[mover] = Fibre(float((f.x + sx) % cell.Lx), float(f.y + sy), f.d)
        try:
            c2 = PeriodicCell(cell.Lx, cell.Ly, tuple(trial), cell.periodic, cell.clearance)
        except ValueError:
            continue
        if c2.min_gap()[0] < cell.clearance:
            continue
        fibres = trial
        moved |= {i, j}  # a member of a contact made stays where it is
        done.append((int(i), int(j), float(gap)))  # the gap of the packing as generated
    return PeriodicCell(cell.Lx, cell.Ly, tuple(fibres), cell.periodic, cell.clearance), done


def path_row(setup, **kw):
    """The path at this rank's share of the rates; gathered: (the RVEResult at 5 % of the
    rates that reached it, the rates that did not, the pairs in contact, wall s)."""
    t0 = time.perf_counter()
    mine = RATES[world.rank::world.size]
    model = RVEPath(setup, law="maxwell", mesh=args.mesh, comm=MPI.COMM_SELF, contact=True, **kw)
    ends, failed, pairs = [], [], []
    for rate in mine:
        try:
            r = model.run([rate], show_progress=False)
        except ClearanceError as e:
            failed.append({"rate_1_per_s": float(rate), "error": str(e)})
            continue
        ends.append(r.end)
        pairs += [dict(rate_1_per_s=float(rate), **c) for c in r.info[0]["contacts"]]
    model.close()
    parts = world.allgather((ends, failed, pairs))
    end = None
    for e in (x for prt in parts for x in prt[0]):
        end = e if end is None else merge_rates(end, e)
    wall = world.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    return (end, sum((prt[1] for prt in parts), []),
            sorted(sum((prt[2] for prt in parts), []), key=lambda d: d["rate_1_per_s"]), wall)


def main():
    rows, detail = {}, {}
    by = {}
    eta_peek = None
    for seed in args.seeds:
        base = RVESetup(seed=seed)
        cell_t, touched = touching_cell(base.cell, base, args.touch)
        work = {
            "path, rigid-plastic springs": (replace(base, spring_travel=RIGID_TRAVEL), {}),
            "path + elastic springs": (base, {}),
            f"path + elastic springs, Coulomb μ_f = {MU_F:g}": (base, dict(contact_friction=MU_F)),
            "path + elastic springs, close pairs start in contact": (RVESetup(cell=cell_t, seed=seed), {}),
        }
        if HAS_MEMORY:
            work["path + memory + elastic springs"] = (base, dict(memory=True))
        detail.setdefault("touched_pairs", {})[seed] = touched
        say(f"seed {seed}: {len(touched)} pairs closer than {args.touch:g} µm brought to d_cl: {touched}")
        t0 = time.perf_counter()
        fixed = RVEModel(base, law="maxwell", mesh=args.mesh, comm=MPI.COMM_SELF)
        eta_peek = fixed.law.eta0
        # every rank runs the fixed packing (milliseconds a rate after its factorisation); rank 0's is kept
        by.setdefault("fixed: quasi-steady", []).append(fixed.run(RATES, show_progress=False))
        by.setdefault("fixed: memory + elastic springs", []).append(
            fixed.run(RATES, analysis="transient", n_steps=20, show_progress=False))
        fixed.close()
        detail.setdefault("wall_s", {}).setdefault("fixed", []).append(time.perf_counter() - t0)
        for name, (setup, kw) in work.items():
            if args.rows and name not in args.rows:
                continue
            end, failed, pairs, wall = path_row(setup, **kw)
            say(f"seed {seed}, {name}: {wall:.1f} s, {len(failed)} rates not at 5 %, {len(pairs)} pair-rates in contact")
            if end is not None:
                by.setdefault(name, []).append(end)
            detail.setdefault("failed", {}).setdefault(name, []).extend(failed)
            detail.setdefault("pairs_in_contact", {}).setdefault(name, []).extend(
                dict(seed=seed, **c) for c in pairs)
            detail["wall_s"].setdefault(name, []).append(wall)
    for name, runs in by.items():
        if len(runs) != len(args.seeds) or any(r.gamma_dot.size < 2 for r in runs):
            continue
        common = np.asarray(runs[0].gamma_dot)
        for r in runs[1:]:
            common = common[np.isin(common, r.gamma_dot)]
        runs = [select_rates(r, common) for r in runs]
        rows[name] = summarise(runs, eta_peek)
        rows[name]["rates_1_per_s"] = common.tolist()
        rows[name]["analysis"] = runs[0].analysis
        rows[name]["command"] = (f".venv/bin/mpiexec -n 2 .venv/bin/python bench/rve_path_ingredients.py --seeds "
                                 f"{' '.join(map(str, args.seeds))} --mesh {args.mesh}")
    for name, r in rows.items():
        say(f"{name:>56}: γ̇3 {r['rate_y_max_1_per_s']:.3g} 1/s, τ_y,max {r['tau_y_max_Pa']:.4g} Pa, melt share "
            f"{r['melt_share_of_tau_y_max']:.3f}, f_move {r['f_move_at']}, η/η_PEEK {r['eta_over_eta_PEEK_at']}, "
            f"last {[(d['rate_1_per_s'], d['fibres']) for d in r['last_movers']]}")
    figures = {"rows": rows, **detail, "seeds": args.seeds, "mesh": args.mesh, "touch_um": args.touch,
               "mu_f": MU_F, "rigid_travel_um": RIGID_TRAVEL, "memory_row": HAS_MEMORY, "ranks": world.size,
               "peak_rss_mb": peak_rss_mb(), "machine": machine(), "versions": versions(),
               "paper": {"rate_y_max_1_per_s": 4.0, "f_move_at": {"0.01": 0.25, "0.5": 0.63, "4": 0.955},
                         "eta_over_eta_PEEK": 10.0}}
    old = RESULTS / "rve_path_ingredients.json"
    if args.rows and old.exists() and world.rank == 0:  # a partial run replaces its own rows only
        prev = json.loads(old.read_text())
        if prev.get("seeds") == args.seeds and prev.get("mesh") == args.mesh:
            for key in ("rows", "failed", "pairs_in_contact", "wall_s"):
                merged = dict(prev.get(key, {}))
                merged.update(figures.get(key, {}))
                figures[key] = merged
            figures["memory_row"] = prev.get("memory_row") or HAS_MEMORY
    finish("rve_path_ingredients", figures, rank=world.rank)


main()
