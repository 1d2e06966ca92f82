"""The lift-off of the two-fibre moving path, followed in time (issue 17, item 3).

    .venv/bin/python bench/two_fibre_lift_off.py [--mesh default] [--rates 100 1000]
        [--steps 10 20] [--F-N 0.2] [--append]

For each step count and rate: the objective modes (``peek_380C_objective()``) on the
moving path, 0.5 µm slide, with lift-off followed (``micro.two_fibre_path``). Per case it
records the opening at alignment (d − d_cl, µm and nm), the largest opening, the steps
apart, the separation speed at alignment, the melt forces, the balance's trials, and the
wall time. A case that does not converge is recorded with its error. The paper's
figure is a contact distance of ≈ 0.15 nm at 1000 1/s, rising from 100 1/s (sec. 3.1).

Serial. Writes bench/results/two_fibre_lift_off.json (``--append`` adds to the cases
already there, so a ladder can be run in pieces).
"""

import argparse
import json
import time

from _common import RESULTS, finish, machine, peak_rss_mb

from micro.fe import MPI, versions
from micro.objective_melt import peek_380C_objective
from micro.two_fibre import TwoFibreModel, TwoFibreSetup


def case(rate, n, mesh, F_N):
    t0 = time.perf_counter()
    m = TwoFibreModel(TwoFibreSetup(F_N=F_N), law=peek_380C_objective(), mesh=mesh, analysis="transient",
                      path="moving", n_steps=n, comm=MPI.COMM_SELF)
    try:
        r = m.run([rate], show_progress=False)
        lo = m.path_info[rate]["lift_off"]
        g = float(r.d[0] - r.setup.d_cl)
        out = {"ok": True, "opening_um": g, "opening_nm": 1e3 * g, "max_opening_nm": 1e3 * lo["max_opening_um"],
               "steps_apart": lo["steps_apart"], "trials": lo["trials"], "in_contact": bool(r.in_contact[0]),
               "separation_rate_um_s": float(r.separation_rate[0]), "F_x_FM": float(r.F_x_FM[0]),
               "F_y_FM": float(r.F_y_FM[0]), "F_y_FF": float(r.F_y_FF[0]), "F_x": float(r.F_x[0]),
               "opening_per_step_nm": [1e3 * x for x in lo["opening_um"]],
               "speed_per_step_um_s": lo["speed_um_per_s"]}
    except Exception as e:  # noqa: BLE001  (a non-converging case is a result here: say which)
        out = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    m.close()
    out.update(rate=rate, n_steps=n, mesh=mesh, F_N=F_N, wall_s=time.perf_counter() - t0)
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--mesh", default="default")
    p.add_argument("--rates", type=float, nargs="*", default=[100.0, 1000.0])
    p.add_argument("--steps", type=int, nargs="*", default=[10, 20])
    p.add_argument("--F-N", type=float, default=0.2, dest="F_N", help="the normal load, µN per µm")
    p.add_argument("--append", action="store_true", help="keep the cases already in the results file")
    args = p.parse_args()
    t_all = time.perf_counter()
    cases = []
    for n in args.steps:
        for rate in args.rates:
            c = case(rate, n, args.mesh, args.F_N)
            cases.append(c)
            head = f"{args.mesh} mesh, {rate:g} 1/s, {n} steps:"
            if c["ok"]:
                print(f"{head} opening at alignment {c['opening_nm']:.4g} nm ({c['steps_apart']} steps apart, "
                      f"{c['trials']} trials), separation speed {c['separation_rate_um_s']:.4g} µm/s, F_x,FM "
                      f"{c['F_x_FM']:.5g}, F_y,FM {c['F_y_FM']:.5g} µN/µm; {c['wall_s']:.1f} s", flush=True)
            else:
                print(f"{head} {c['error']} ({c['wall_s']:.1f} s)", flush=True)
    name = "two_fibre_lift_off"
    if args.append and (RESULTS / f"{name}.json").exists():
        cases = json.loads((RESULTS / f"{name}.json").read_text()).get("cases", []) + cases
    finish(name, {"wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(), "mpi_ranks": 1,
                  "start_offset_um": 0.5, "paper_contact_distance_nm_at_1000": 0.15, "cases": cases,
                  "versions": versions(), "machine": machine()})
