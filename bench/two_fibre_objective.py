"""The two-fibre transient with the objective melt (issue 17, item 2): lifts and speed.

    .venv/bin/python bench/two_fibre_objective.py [--mesh default] [--rates 1 10 100 1000]
        [--steps 10 20 40] [--paths moving aligned] [--sweep-rates 15|N] [--sweep-steps 10]
        [--method auto]

Part 1 (``--rates``/``--steps``/``--paths``): for each path, step count and rate, the
melt force on fibre 2 held in contact at alignment (before any lift-off balance), with
``peek_380C_objective()`` (UCM modes) and with the linear modes on the same mesh and
steps; the objective run's quasi-Newton iterations and tangents per step. A case that
does not converge is recorded with its error (the ConvergenceError's message).

Part 2 (``--sweep-rates``): the moving-path sweep over the paper's rates (all 15, or the
N log-spaced from 0.001 to 1000 1/s when N < 15: 3 → 0.001, 1, 1000 1/s) with the linear modes
and with the objective law on the same mesh and steps, both wall times and the ratio.

Serial. Writes bench/results/two_fibre_objective.json (``--name``: another name;
``--append``: adds to the cases already there, so that a ladder can be run in pieces of a
few minutes each).
"""

import argparse
import json
import time

import numpy as np
from _common import RESULTS, finish, machine, peak_rss_mb

from micro.fe import MPI, versions
from micro.objective_melt import peek_380C_objective
from micro.rates import PAPER_RATES
from micro.two_fibre import TwoFibreModel, TwoFibreSetup


class Raw(TwoFibreModel):
    """Keeps the melt force at alignment before the contact's lift-off balance."""

    def _final_forces(self, solver, U):
        self.raw = solver.forces()["total"].copy()
        return super()._final_forces(solver, U)


def case(law, path, rate, n, mesh, method):
    t0 = time.perf_counter()
    m = Raw(TwoFibreSetup(), law=law, mesh=mesh, analysis="transient", path=path, n_steps=n, follow_lift_off=False,
            comm=MPI.COMM_SELF)
    m.objective_method = method
    try:
        m.run([rate], show_progress=False)
        raw = m.raw
        out = {"ok": True, "F_x_FM": float(-raw[1, 0]), "F_y_FM": float(raw[1, 1]),
               "lift_over_drag": float(raw[1, 1] / -raw[1, 0])}
        if rate in m.objective_info:
            info = m.objective_info[rate]
            out.update(iterations=info["iterations"], tangents=info["tangents"], halvings=info["halvings"],
                       law_step_s=info["law_step_s"])
    except Exception as e:  # noqa: BLE001  (a non-converging case is a result here: say which)
        out = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    m.close()
    out.update(path=path, rate=rate, n_steps=n, mesh=mesh, method=method, wall_s=time.perf_counter() - t0)
    return out


def sweep(law, rates, n, mesh, method):
    t0 = time.perf_counter()
    m = TwoFibreModel(TwoFibreSetup(), law=law, mesh=mesh, analysis="transient", path="moving", n_steps=n,
                      comm=MPI.COMM_SELF)
    m.objective_method = method
    err = None
    try:
        r = m.run(rates, show_progress=False)
        lifts = (r.F_y_FM / r.F_x_FM).tolist()  # the result's: after the lift-off balance (F_y,FM = F_N)
    except Exception as e:  # noqa: BLE001
        err, lifts = f"{type(e).__name__}: {e}", None
    m.close()
    return {"wall_s": time.perf_counter() - t0, "lift_over_drag_after_lift_off": lifts, "error": err}


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--mesh", default="default")
    p.add_argument("--rates", type=float, nargs="*", default=[1.0, 10.0, 100.0, 1000.0])
    p.add_argument("--steps", type=int, nargs="*", default=[10, 20, 40])
    p.add_argument("--paths", nargs="*", default=["moving", "aligned"], choices=["moving", "aligned"])
    p.add_argument("--sweep-rates", type=int, default=0)
    p.add_argument("--sweep-steps", type=int, default=10)
    p.add_argument("--method", default="auto", choices=["auto", "quasi-newton", "newton"])
    p.add_argument("--name", default="two_fibre_objective", help="the results file's name (bench/results/NAME.json)")
    p.add_argument("--append", action="store_true", help="keep the cases (and speed) already in the results file")
    args = p.parse_args()
    t_all = time.perf_counter()
    obj = peek_380C_objective()
    cases = []
    for path in args.paths:
        for n in args.steps:
            for rate in args.rates:
                lin = case("maxwell", path, rate, n, args.mesh, args.method)
                c = case(obj, path, rate, n, args.mesh, args.method)
                c["linear"] = {k: lin.get(k) for k in ("F_x_FM", "F_y_FM", "lift_over_drag", "wall_s")}
                cases.append(c)
                head = f"{args.mesh} mesh, {path}, {rate:g} 1/s, {n} steps:"
                if c["ok"]:
                    print(f"{head} objective lift/drag {c['lift_over_drag']:.4f} (F_y {c['F_y_FM']:.5g}, F_x "
                          f"{c['F_x_FM']:.5g}), linear {lin.get('lift_over_drag', float('nan')):.4f}; iterations "
                          f"{c['iterations']}, tangents {sum(c['tangents'])}, halvings {sum(c['halvings'])}; {c['wall_s']:.1f} s (linear "
                          f"{lin['wall_s']:.1f} s)", flush=True)
                else:
                    print(f"{head} {c['error']} ({c['wall_s']:.1f} s)", flush=True)
    speed = None
    if args.sweep_rates:
        rates = PAPER_RATES if args.sweep_rates >= len(PAPER_RATES) else \
            np.geomspace(PAPER_RATES[0], PAPER_RATES[-1], args.sweep_rates)
        rates = [float(g) for g in rates]
        lin = sweep("maxwell", rates, args.sweep_steps, args.mesh, args.method)
        ob = sweep(obj, rates, args.sweep_steps, args.mesh, args.method)
        speed = {"rates": rates, "n_steps": args.sweep_steps, "linear": lin, "objective": ob,
                 "ratio": ob["wall_s"] / lin["wall_s"]}
        print(f"moving-path sweep, {len(rates)} rates, {args.sweep_steps} steps: linear {lin['wall_s']:.1f} s, "
              f"objective {ob['wall_s']:.1f} s{' (' + ob['error'] + ')' if ob['error'] else ''}, ratio "
              f"{speed['ratio']:.2f}", flush=True)
    if args.append and (RESULTS / f"{args.name}.json").exists():
        old = json.loads((RESULTS / f"{args.name}.json").read_text())
        cases = old.get("cases", []) + cases
        speed = speed or old.get("speed")
    finish(args.name, {"wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(),
                                   "mpi_ranks": 1, "mesh": args.mesh, "method": args.method, "start_offset_um": 0.5,
                                   "F_N_uN": 0.2, "cases": cases, "speed": speed, "versions": versions(),
                                   "machine": machine()})
