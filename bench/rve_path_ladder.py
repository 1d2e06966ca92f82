"""Step and mesh ladders of the RVE along its strain path (issue 15 Checks): one rate
(0.1 1/s), seed 0, quasi-steady melt (Maxwell relaxed: η₀), the paper's elastic-plastic
springs, contact on, 0 → 5 %.

    .venv/bin/python bench/rve_path_ladder.py [--rate 0.1] [--seed 0]

* Step ladder on the coarse mesh: the step halved at every rung, both of its bounds,
  ``gap_fraction`` 0.4, 0.2, 0.1, 0.05 with ``min_steps`` 10, 20, 40, 80 (at this rate the
  step is at its largest, t_end/min_steps, wherever the gaps allow: halving the gap
  fraction alone would leave it there). Errors against the finest rung: τ_RVE at 5 % and
  the fibre positions at 5 % (the largest distance over the fibres, µm); the observed
  order p = log(e_k/e_{k+1}) / log(n_{k+1}/n_k) between successive rungs, n the steps.
* Mesh ladder at the path's default step controls (gap_fraction 0.25, min_steps 10):
  h_max 0.5 (the coarse preset), 0.35 and 0.25 µm (the medium preset), h_min 0.02 µm;
  the change of τ_RVE and of the positions from rung to rung and against the finest.
* Every rung's wall time (1 rank, the work after imports; the first rung also compiles
  DOLFINx's forms), so that each table reads as error against run time.
* The cost of the per-step melt pressure statistics (``micro.rve_balance.pressure_stats``
  and the banding criterion, which every step now records) against a step's wall time.

Last line: the JSON of CONVENTIONS.md, also in bench/results/rve_path_ladder.json.
"""

import argparse
import math
import time

from _common import finish, machine, peak_rss_mb  # first: one BLAS thread per MPI rank before numpy loads
import numpy as np

from micro.fe import MPI, versions
from micro.mesh import MeshSpec
from micro.rve_balance import p_min_and_banded, pressure_stats
from micro.rve_path import RVEPath
from micro.rve_setup import RVESetup

p = argparse.ArgumentParser()
p.add_argument("--rate", type=float, default=0.1)
p.add_argument("--seed", type=int, default=0)
args = p.parse_args()
comm = MPI.COMM_SELF
setup = RVESetup(seed=args.seed)
t_all = time.perf_counter()


def stats_cost(model) -> float:
    """Seconds for one call of the per-step statistics on the model's first mesh (median
    of 20, the basis of its initial packing)."""
    m0 = model._first_mesh()
    m0.solver.geometry_changed()  # the mesh is back at the initial packing
    b = m0.solver.linear_basis(model.cols)
    w = np.ones(len(model.cols))
    ts = []
    for _ in range(20):
        t = time.perf_counter()
        st = pressure_stats(comm, b, w, setup.loading)
        p_min_and_banded(st, setup.dP_req, setup.loading)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def rung(mesh, gap_fraction, min_steps) -> dict:
    model = RVEPath(setup, law="maxwell", mesh=mesh, contact=True, gap_fraction=gap_fraction, min_steps=min_steps,
                    max_steps=max(400, 8 * min_steps), comm=comm)
    t0 = time.perf_counter()
    try:
        res = model.run([args.rate], show_progress=False)
        wall = time.perf_counter() - t0
        cost = stats_cost(model)
    finally:
        model.close()
    s = res.steps
    out = {"gap_fraction": gap_fraction, "min_steps": min_steps, "steps": int(s["dt"].size),
           "remeshes": int(res.info[0]["remeshes"]), "floor_steps": int(res.info[0]["floor_steps"]),
           "dofs": res.end.mesh.get("dofs"), "triangles": res.end.mesh.get("triangles"),
           "tau_RVE_Pa": float(res.end.tau_RVE[0]), "f_move": float(res.end.f_move[0]),
           "P_min_Pa": float(res.end.P_min[0]), "n_contacts_end": int(s["n_contacts"][-1]), "wall_s": wall,
           "step_wall_median_s": float(np.median(s["wall_s"][~s["remeshed"]])) if np.any(~s["remeshed"])
           else float(np.median(s["wall_s"])),
           "stats_s_per_step": cost}
    out["stats_share_of_step"] = cost / out["step_wall_median_s"]
    print(f"  {out['steps']:4d} steps, {out['remeshes']} remeshes, {out['dofs']} dofs: τ_RVE {out['tau_RVE_Pa']:.6g} Pa, "
          f"f_move {out['f_move']:.3f}, {wall:.1f} s; pressure statistics {1e3 * cost:.2f} ms a step "
          f"({100 * out['stats_share_of_step']:.2f} % of a step)", flush=True)
    return out, s["positions"][-1]


def errors(rows, X, ref_index) -> None:
    """Each row's errors against the row ``ref_index``, and the observed order between
    successive rows (in their step counts) where the errors fall."""
    ref, Xr = rows[ref_index], X[ref_index]
    for r, x in zip(rows, X):
        r["tau_rel_error"] = abs(r["tau_RVE_Pa"] - ref["tau_RVE_Pa"]) / abs(ref["tau_RVE_Pa"])
        r["position_error_um"] = float(np.abs(x - Xr).max())
    for a, b in zip(rows[:-2], rows[1:-1]):
        for k in ("tau_rel_error", "position_error_um"):
            ok = a[k] > 0 and b[k] > 0 and b["steps"] != a["steps"]
            b[f"order_{k}"] = math.log(a[k] / b[k]) / math.log(b["steps"] / a["steps"]) if ok else None


print(f"step ladder at {args.rate:g} 1/s, coarse mesh:", flush=True)
steps_rows, steps_X = [], []
for k, (gf, ns) in enumerate(((0.4, 10), (0.2, 20), (0.1, 40), (0.05, 80))):
    r, x = rung("coarse", gf, ns)
    steps_rows.append(r)
    steps_X.append(x)
errors(steps_rows, steps_X, -1)
for r in steps_rows[:-1]:
    print(f"  gap fraction {r['gap_fraction']:g}, {r['steps']} steps: τ error {r['tau_rel_error']:.3e}, positions "
          f"{r['position_error_um']:.3e} µm, order {r.get('order_tau_rel_error')} / {r.get('order_position_error_um')}")

print(f"mesh ladder at {args.rate:g} 1/s, gap fraction 0.25, min_steps 10:", flush=True)
mesh_rows, mesh_X = [], []
for h in (0.5, 0.35, 0.25):
    r, x = rung(MeshSpec(h_max=h, h_min=0.02, gap_elements=1.0), 0.25, 10)
    r["h_max_um"] = h
    mesh_rows.append(r)
    mesh_X.append(x)
errors(mesh_rows, mesh_X, -1)
for a, b, xa, xb in zip(mesh_rows[:-1], mesh_rows[1:], mesh_X[:-1], mesh_X[1:]):
    b["tau_change_from_previous"] = abs(b["tau_RVE_Pa"] - a["tau_RVE_Pa"]) / abs(b["tau_RVE_Pa"])
    b["position_change_from_previous_um"] = float(np.abs(xb - xa).max())
for r in mesh_rows:
    print(f"  h_max {r['h_max_um']:g} µm ({r['dofs']} dofs, {r['steps']} steps): τ against the finest "
          f"{r['tau_rel_error']:.3e}, positions {r['position_error_um']:.3e} µm, {r['wall_s']:.1f} s")

share = max(r["stats_share_of_step"] for r in steps_rows + mesh_rows)
finish("rve_path_ladder", {
    "wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(), "ranks": 1, "rate_1_per_s": args.rate,
    "seed": args.seed, "law": "maxwell (quasi-steady, η₀)", "springs": "elastic-plastic (δ_s = 0.1 µm)",
    "contact": True, "step_ladder": steps_rows, "mesh_ladder": mesh_rows,
    "pressure_stats_share_of_step_max": share,
    "notes": "errors against the finest rung of each ladder; the first rung's wall time includes DOLFINx's form "
             "compilation",
    "machine": machine(), "versions": versions()})
