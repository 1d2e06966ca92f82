"""The two-fibre transient on the moving path: convergence of the lift, and the cost (issue 3).

    .venv/bin/python bench/two_fibre_moving_path.py [--quick]

``TwoFibreModel(analysis="transient", path="moving")`` follows step 2 with fibre 2 sliding
along its contact circle from ``start_offset`` left of alignment to alignment, on an ALE
mesh (micro.ale), the Maxwell mode stresses advected relative to it (micro.advection).
This bench measures, for the PRF melt:

1. the steps: 5, 10, 20, 40, 80 steps on the default mesh at 100 and 1000 1/s, for
   start_offset 0.1 and 0.5 µm; the scheme is second order in the step, so the
   extrapolated value is the Richardson one (4 F(N) − F(N/2))/3 from the two finest,
   and the error of each N is against it, with the observed orders;
2. the mesh: four mesh levels (scale 2, 1.4, 1, 0.7 of the default sizes) at 20 steps,
   1000 1/s, both offsets: error against the finest;
3. the drag F_x,FM at alignment against the aligned transient (same mesh and steps);
4. the cost: the 15 default rates at 10 steps on the default mesh.

Writes bench/results/two_fibre_moving_path.json, which docs/results/two_fibre.md shows.
"""

import argparse
import time

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro.fe import MPI, versions
from micro.mesh import MeshSpec
from micro.two_fibre import DEFAULT_RATES, TwoFibreModel, TwoFibreSetup


def run(rates, offset, n_steps, scale, path="moving"):
    # the ladder of bench/two_fibre_convergence.py (scale 1 is the default mesh)
    mesh = MeshSpec(h_max=0.1 * scale, h_min=min(0.01 * scale, 0.02), gap_elements=1.0 / scale)
    t0 = time.perf_counter()
    m = TwoFibreModel(TwoFibreSetup(start_offset=offset), law="maxwell", mesh=mesh, analysis="transient",
                      n_steps=n_steps, path=path, comm=MPI.COMM_WORLD)
    r = m.run(rates, show_progress=False)
    info = dict(m.path_info)
    cells = m.mesh_info["triangles"]
    m.close()
    return r, info, cells, time.perf_counter() - t0


def case(rate, offset, n_steps, scale):
    r, info, cells, wall = run([rate], offset, n_steps, scale)
    a, _, _, wall_a = run([rate], offset, n_steps, scale, path="aligned")
    c = {"rate": rate, "start_offset_um": offset, "n_steps": n_steps, "scale": scale, "cells": cells,
         "F_x_FM": float(r.F_x_FM[0]), "F_y_FM": float(r.F_y_FM[0]), "lift_over_drag": float(r.F_y_FM[0] / r.F_x_FM[0]),
         "F_x": float(r.F_x[0]), "aligned_F_x_FM": float(a.F_x_FM[0]), "aligned_F_x": float(a.F_x[0]),
         "F_x_over_aligned": float(r.F_x_FM[0] / a.F_x_FM[0]), "area_ratio": info[rate]["area_ratio"],
         "advection_substeps": info[rate]["advection_substeps"], "wall_s": wall, "aligned_wall_s": wall_a}
    print(f"{rate:g} 1/s, offset {offset:g} um, scale {scale:g} ({cells} cells), {n_steps} steps: F_x,FM "
          f"{c['F_x_FM']:.6g} uN (aligned {c['aligned_F_x_FM']:.6g}, ratio {c['F_x_over_aligned']:.5f}), lift "
          f"{c['F_y_FM']:.5g} uN = {c['lift_over_drag']:.4f} x drag; area x {c['area_ratio'][0]:.3f}.."
          f"{c['area_ratio'][1]:.3f}; {wall:.1f} s", flush=True)
    return c


def order_and_error(values):
    """Second-order (Richardson) extrapolation from the two finest of a step ladder that
    doubles, errors against it, observed orders."""
    v = np.asarray(values, dtype=float)
    ext = (4.0 * v[-1] - v[-2]) / 3.0
    err = np.abs(v - ext) / abs(ext)
    d = np.abs(np.diff(v))
    p = [float(np.log2(d[i] / d[i + 1])) if d[i + 1] > 0 else float("nan") for i in range(d.size - 1)]
    return float(ext), err.tolist(), p


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="coarse: fewer steps, levels and rates")
    args = ap.parse_args()
    t_all = time.perf_counter()
    steps = [5, 10, 20] if args.quick else [5, 10, 20, 40, 80]
    scales = [2.0, 1.0] if args.quick else [2.0, 1.4, 1.0, 0.7]
    out = {"steps_study": [], "mesh_study": [], "F_N_uN": 0.2}
    for rate in (100.0, 1000.0):
        for off in (0.1, 0.5):
            cs = [case(rate, off, n, 1.0) for n in steps]
            ext, err, p = order_and_error([c["F_y_FM"] for c in cs])
            ext_x, err_x, _ = order_and_error([c["F_x_FM"] for c in cs])
            out["steps_study"].append({"rate": rate, "start_offset_um": off, "steps": steps, "cases": cs,
                                       "lift_extrapolated": ext, "lift_error": err, "lift_orders": p,
                                       "lift_over_drag_extrapolated": ext / ext_x, "drag_extrapolated": ext_x,
                                       "drag_error": err_x})
            print(f"  steps: lift -> {ext:.5g} uN ({ext / ext_x:.4f} x drag), errors "
                  + ", ".join(f"{e:.2%}" for e in err) + "; orders " + ", ".join(f"{q:.2f}" for q in p), flush=True)
    n_mesh = 10 if args.quick else 20
    for off in (0.1, 0.5):
        cs = [case(1000.0, off, n_mesh, s) for s in scales]
        fine = cs[-1]
        out["mesh_study"].append({"rate": 1000.0, "start_offset_um": off, "n_steps": n_mesh, "scales": scales,
                                  "cases": cs, "lift_error_vs_finest": [abs(c["F_y_FM"] / fine["F_y_FM"] - 1.0)
                                                                        for c in cs],
                                  "drag_error_vs_finest": [abs(c["F_x_FM"] / fine["F_x_FM"] - 1.0) for c in cs]})
        print("  mesh: lift error vs finest " + ", ".join(f"{c['cells']} cells {abs(c['F_y_FM'] / fine['F_y_FM'] - 1):.2%}"
                                                          for c in cs), flush=True)
    n_sweep = 5 if args.quick else 10
    rates = DEFAULT_RATES[::3] if args.quick else DEFAULT_RATES
    r, _, cells, wall = run(rates, 0.5, n_sweep, 1.0)
    out["sweep"] = {"rates": [float(g) for g in rates], "n_steps": n_sweep, "start_offset_um": 0.5, "cells": cells,
                    "wall_s": wall, "F_x": r.F_x.tolist(), "F_x_FM": r.F_x_FM.tolist(), "F_y_FM": r.F_y_FM.tolist(),
                    "eta": r.eta.tolist()}
    print(f"sweep: {len(rates)} rates x {n_sweep} steps on the default mesh: {wall:.1f} s", flush=True)
    finish("two_fibre_moving_path" + ("_quick" if args.quick else ""),
           {**out, "wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(),
            "mpi_ranks": MPI.COMM_WORLD.size, "versions": versions(), "machine": machine()},
           rank=MPI.COMM_WORLD.rank)
