"""Ladders of the plane-strain FE squeeze (macro.fe_squeeze) against the thin film.

(a) mesh ladder of the instantaneous load (Newtonian and Bingham, W/h = 16): error vs
    the finest rung and vs the Richardson extrapolation, observed order, wall time;
(b) time-step ladder of a roller pass (h0 = 0.14 mm → −25 % in 10 ms, W0 = 3.175 mm,
    W/h ≈ 23, Bingham), one sub-step per output step: error of the final mean
    half-width, of x_max and of the peak load vs the finest, wall time; plus the timed
    production pass (default sub-stepping, mesh 0.1 h);
(c) F_FE/F_thin against W/h (Newtonian, Bingham with the same regularisation);
(d) the regularisation error against m (Bingham, W/h = 16).

Run: .venv/bin/python bench/fe_squeeze_ladder.py  (serial; wall times after a warm-up
solve, so JIT compilation is excluded). Writes bench/results/fe_squeeze_ladder.json and
docs/results/fe_squeeze.png.
"""

import logging
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import finish, machine, peak_rss_mb  # noqa: E402

import numpy as np  # noqa: E402

from macro import thin_film as tf  # noqa: E402
from macro.fe_squeeze import fe_squeeze, fe_squeeze_under_gap  # noqa: E402
from macro.laws import Bingham, Newtonian  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ETA = 1000.0  # Pa·s
H, V = 1e-4, 1e-3  # m, m/s for the instantaneous ladders
BN = 10.0  # thickness Bingham number τ_y h/(η_p V)
M = 1.0  # s, Papanastasiou parameter of the instantaneous Bingham runs
# the roller pass
H0, W0, T_PASS, RED = 0.14e-3, 3.175e-3, 10e-3, 0.25
TAU_Y_PASS = 2e4  # Pa
M_PASS = 0.05  # s


def timed(fn, *a, **k):
    t0 = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t0


def order(f):
    """Observed order from the three finest rungs (ratio 2 of mesh size) and the
    Richardson extrapolation."""
    e1, e2 = f[-3] - f[-2], f[-2] - f[-1]
    if e1 == 0 or e2 == 0 or e1 / e2 <= 0:
        return None, f[-1]
    p = math.log(e1 / e2) / math.log(2.0)
    return p, f[-1] + (f[-1] - f[-2]) / (2**p - 1)


def main():
    t_all = time.perf_counter()
    logging.basicConfig(level=logging.WARNING)
    newt, bing = Newtonian(ETA), Bingham(BN * ETA * V / H, ETA)
    fe_squeeze(newt, H, 2 * H, V, mesh_size=0.25)  # warm-up: JIT compilation
    fe_squeeze(bing, H, 2 * H, V, mesh_size=0.25, m=M)
    out = {"machine": machine(), "law_newtonian": newt.describe(), "law_bingham": bing.describe(),
           "bingham_number": BN, "m_s": M, "h_m": H, "V_m_per_s": V}

    # (a) mesh ladder
    W = 16 * H
    sizes = [0.4, 0.2, 0.1, 0.05, 0.025]
    mesh = {}
    for name, law, m in (("newtonian", newt, None), ("bingham", bing, M)):
        F, wall, cells = [], [], []
        for ms in sizes:
            s, w = timed(fe_squeeze, law, H, W, V, mesh_size=ms, m=m)
            F.append(s.F), wall.append(w), cells.append(s.num_cells)
            print(f"(a) {name:10s} mesh {ms:5.3f} h: F = {s.F:.8g} N/m, {s.num_cells} cells, {w:.2f} s", flush=True)
        p, Fx = order(F)
        mesh[name] = {"mesh_size_per_h": sizes, "F_N_per_m": F, "cells": cells, "wall_s": wall,
                      "error_vs_finest": [abs(f / F[-1] - 1) for f in F[:-1]],
                      "error_vs_extrapolated": [abs(f / Fx - 1) for f in F], "observed_order": p,
                      "F_extrapolated": Fx}
        print(f"(a) {name}: observed order {p}, extrapolated F = {Fx:.8g} N/m", flush=True)
    out["mesh_ladder"] = mesh

    # (c) FE / thin film against W/h
    ratios = {"W_over_h": [2, 4, 8, 16, 32, 64], "newtonian": [], "bingham": [], "bingham_vs_exact": []}
    for r in ratios["W_over_h"]:
        sN = fe_squeeze(newt, H, r * H, V, mesh_size=0.1)
        sB = fe_squeeze(bing, H, r * H, V, mesh_size=0.1, m=M)
        ratios["newtonian"].append(sN.F / tf.squeeze(newt, H, r * H, V).F)
        ratios["bingham"].append(sB.F / tf.squeeze(bing.regularised(M), H, r * H, V).F)
        ratios["bingham_vs_exact"].append(sB.F / tf.squeeze(bing, H, r * H, V).F)
        print(f"(c) W/h = {r:3d}: F_FE/F_thin Newtonian {ratios['newtonian'][-1]:.5f}, "
              f"Bingham {ratios['bingham'][-1]:.5f} (same m), {ratios['bingham_vs_exact'][-1]:.5f} (exact)", flush=True)
    ratios["mesh_size_per_h"] = 0.1
    out["ratio_vs_aspect"] = ratios

    # (d) regularisation error against m
    F_exact = tf.squeeze(bing, H, W, V).F
    gd_ref = 3 * V * W / H**2
    ms_list = [1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0]
    reg = {"m_s": ms_list, "m_times_gamma_dot_ref": [m * gd_ref for m in ms_list], "F_exact_thin_N_per_m": F_exact,
           "error_vs_exact_thin": [], "error_vs_thin_same_m": [], "yielded_fraction": [], "newton_iterations": []}
    for m in ms_list:
        s = fe_squeeze(bing, H, W, V, mesh_size=0.1, m=m)
        reg["error_vs_exact_thin"].append(abs(s.F / F_exact - 1))
        reg["error_vs_thin_same_m"].append(abs(s.F / tf.squeeze(bing.regularised(m), H, W, V).F - 1))
        reg["yielded_fraction"].append(s.yielded_fraction)
        reg["newton_iterations"].append(s.iterations)
        print(f"(d) m = {m:g} s (m γ̇_ref = {m * gd_ref:.3g}): |F/F_exact − 1| = {reg['error_vs_exact_thin'][-1]:.3e}, "
              f"vs same-m thin film {reg['error_vs_thin_same_m'][-1]:.3e}, yielded {s.yielded_fraction:.3f}, "
              f"{s.iterations} Newton its", flush=True)
    out["regularisation"] = reg

    # (b) roller pass: time-step ladder and the timed production pass
    law_p = Bingham(TAU_Y_PASS, ETA)
    rate = -RED * H0 / T_PASS

    def gap(t):
        return H0 + rate * t

    steps = [2, 4, 8, 16, 32]
    lad = {"n_steps": steps, "W_final_m": [], "x_max_final_m": [], "F_peak_N_per_m": [], "area_drift_final": [],
           "wall_s": [], "mesh_size_per_h": 0.2}
    for n in steps:
        r, w = timed(fe_squeeze_under_gap, law_p, gap, W0, T_PASS, n_steps=n, gap_rate=lambda t: rate,
                     mesh_size=0.2, m=M_PASS, max_thinning=None, progress=False)
        lad["W_final_m"].append(float(r.W[-1])), lad["x_max_final_m"].append(float(r.x_max[-1]))
        lad["F_peak_N_per_m"].append(float(r.F.max())), lad["area_drift_final"].append(float(r.area_drift[-1]))
        lad["wall_s"].append(w)
        print(f"(b) n_steps {n:3d}: W = {r.W[-1] * 1e3:.6f} mm, x_max = {r.x_max[-1] * 1e3:.6f} mm, "
              f"F_peak = {r.F.max():.6g} N/m, drift {r.area_drift[-1]:+.2e}, {w:.1f} s", flush=True)
    for k in ("W_final_m", "x_max_final_m", "F_peak_N_per_m"):
        lad[f"error_{k}_vs_finest"] = [abs(v / lad[k][-1] - 1) for v in lad[k][:-1]]
    out["time_step_ladder"] = lad

    hist, w = timed(fe_squeeze_under_gap, law_p, gap, W0, T_PASS, n_steps=10, gap_rate=lambda t: rate,
                    mesh_size=0.1, m=M_PASS, progress=False)
    th = tf.squeeze_under_gap(law_p, gap, W0, T_PASS, n_steps=10, gap_rate=lambda t: rate)
    out["roller_pass"] = {
        "h0_m": H0, "W0_m": W0, "t_end_s": T_PASS, "thickness_reduction": RED, "law": law_p.describe(), "m_s": M_PASS,
        "mesh_size_per_h": 0.1, "n_steps": 10, "substeps": hist.provenance["substeps"],
        "solves": hist.provenance["solves"], "max_cells": hist.provenance["max_cells"],
        "max_dofs": hist.provenance["max_dofs"], "wall_s": w, "F_N_per_m": hist.F.tolist(),
        "F_thin_N_per_m": th.F.tolist(), "W_m": hist.W.tolist(), "x_max_m": hist.x_max.tolist(),
        "x_contact_m": hist.x_contact.tolist(), "h_m": hist.h.tolist(), "t_s": hist.t.tolist(),
        "area_drift_max_abs": float(np.max(np.abs(hist.area_drift))),
        "yielded_fraction": hist.yielded_fraction.tolist(), "peak_F_ratio_fe_over_thin": float(hist.F.max() / th.F.max())}
    print(f"(b) roller pass (mesh 0.1 h, {hist.provenance['substeps']} sub-steps, {hist.provenance['max_cells']} cells "
          f"max): {w:.1f} s; F_end FE/thin = {hist.F[-1] / th.F[-1]:.4f}, |drift| ≤ "
          f"{out['roller_pass']['area_drift_max_abs']:.2e}", flush=True)

    plot(out, hist)
    out["wall_s"] = time.perf_counter() - t_all
    out["peak_rss_mb"] = peak_rss_mb()
    out["wall_note"] = "after a warm-up solve (JIT compiled); serial"
    finish("fe_squeeze_ladder", out)


def plot(out, hist):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micro.io import atomic_path

    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    a = ax[0, 0]
    for name, d in out["mesh_ladder"].items():
        a.loglog(d["mesh_size_per_h"], d["error_vs_extrapolated"], "o-", label=f"{name} (p = {d['observed_order'] or 0:.2f})")
    a.set(xlabel="mesh size / h", ylabel="|F/F_extrapolated − 1|", title="(a) mesh ladder, W/h = 16")
    a.legend()
    a = ax[0, 1]
    lad = out["time_step_ladder"]
    for k, lab in (("W_final_m", "mean half-width"), ("x_max_final_m", "x_max"), ("F_peak_N_per_m", "peak load")):
        a.loglog(lad["n_steps"][:-1], lad[f"error_{k}_vs_finest"], "o-", label=lab)
    a.set(xlabel="steps (one sub-step each)", ylabel="error vs finest", title="(b) time-step ladder, roller pass")
    a.legend()
    a = ax[0, 2]
    r = out["ratio_vs_aspect"]
    a.semilogx(r["W_over_h"], r["newtonian"], "o-", label="Newtonian")
    a.semilogx(r["W_over_h"], r["bingham"], "s-", label="Bingham (thin film with the same m)")
    a.semilogx(r["W_over_h"], r["bingham_vs_exact"], "^--", label="Bingham (exact thin film)")
    a.axhline(1.0, color="k", lw=0.5)
    a.set(xlabel="W/h", ylabel="F_FE / F_thin", title="(c) FE vs thin film", ylim=(0.9, 1.3))
    a.legend()
    a = ax[1, 0]
    g = out["regularisation"]
    a.loglog(g["m_times_gamma_dot_ref"], g["error_vs_exact_thin"], "o-", label="vs exact thin film")
    a.loglog(g["m_times_gamma_dot_ref"], g["error_vs_thin_same_m"], "s-", label="vs thin film, same m")
    a.set(xlabel="m γ̇_ref", ylabel="|F_FE/F_thin − 1|", title="(d) regularisation, Bingham, W/h = 16")
    a.legend()
    a = ax[1, 1]
    rp = out["roller_pass"]
    t = np.asarray(rp["t_s"]) * 1e3
    a.plot(t, rp["F_N_per_m"], "o-", label="FE")
    a.plot(t, rp["F_thin_N_per_m"], "--", label="thin film")
    a.set(xlabel="t (ms)", ylabel="F (N/m)", title="roller pass: load")
    a.legend()
    a = ax[1, 2]
    for i in (0, len(hist.free_surface) // 2, len(hist.free_surface) - 1):
        fs = hist.free_surface[i] * 1e3
        a.plot(fs[:, 0], fs[:, 1], label=f"t = {hist.t[i] * 1e3:.1f} ms")
    a.set(xlabel="x (mm)", ylabel="y (mm)", title="free surface (quarter)")
    a.legend()
    from matplotlib.ticker import NullFormatter

    for a in ax.ravel():  # no overlapping minor-tick labels on the short log axes
        a.xaxis.set_minor_formatter(NullFormatter())
    fig.tight_layout()
    path = ROOT / "docs" / "results" / "fe_squeeze.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
