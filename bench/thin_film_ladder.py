"""Error against run time of the thin-film squeeze and intimate contact (issue 5), and the
speed of a roller pass and of a 100-point process window.

    .venv/bin/python bench/thin_film_ladder.py

(a) Flow-curve resolution: the tabulated load inversion (closing speed from the load)
    against the exact quadrature of thin_film.squeeze, over closing speeds 1e-8..1e-2 m/s,
    for the table law (shipped table) and a Bingham law; wall time to build the curve.
(b) Time-step ladder of one compliant-roller pass (180 kPa, Hertz profile, 0.01 m/s, a
    6.35 mm tape, table law; for the thickness 1.2 MPa over a given 20 mm footprint, so
    that the tape flows): error of the
    final thickness and of D_ic against the finest rung, observed order, wall time per
    rung. The Newtonian D_ic rung errors are against Lee & Springer's closed form.
(c) One pass (squeeze + contact, default step) and a 10 × 10 process window with the
    pressure for full contact at every speed; targets: pass ≤ 0.1 s, window ≤ 10 s.

Writes bench/results/thin_film_ladder.json and docs/results/thin_film_ladder.png.
Times are after a warm-up pass (imports and the first flow curve excluded).
"""


import time
from pathlib import Path

import numpy as np
from _common import finish, machine, peak_rss_mb
from scipy.integrate import quad

from macro.data import shipped_table
from macro.intimate_contact import RectangularSurface, intimate_contact, lee_springer_newtonian
from macro.laws import Bingham, Newtonian, TableLaw
from macro.process_window import pass_at, process_window
from macro.roller import CompliantRoller, Tape, roller_pass
from macro.thin_film import FlowCurve, squeeze, squeeze_under_pressure

ROOT = Path(__file__).resolve().parents[1]
t_all = time.perf_counter()
table = TableLaw.from_table(shipped_table())
tape = Tape()
H, W = tape.thickness, tape.half_width
surf = RectangularSurface(a0=5e-6, b0=20e-6, w0=20e-6)
out = {}

# (a) flow-curve resolution
Vs = np.logspace(-8, -2, 13)
curve_rows = {}
for name, law in (("table", table), ("bingham", Bingham(2e3, 500.0))):
    exact = [squeeze(law, H, W, V, n=800).F for V in Vs]
    rows = []
    for n in (50, 100, 200, 400, 800):
        t0 = time.perf_counter()
        c = FlowCurve(law, n=n)
        dt = time.perf_counter() - t0
        err = max(abs(c.closing_speed(H, W, F) / V - 1) for F, V in zip(exact, Vs))
        rows.append({"n": n, "max_rel_error_V": err, "build_s": dt})
        print(f"(a) {name:8s} curve n = {n:4d}: max rel error of V {err:.2e}, built in {dt * 1e3:.1f} ms")
    curve_rows[name] = rows
out["curve_resolution"] = curve_rows

# (b) time-step ladder of one pass
rp = roller_pass(CompliantRoller(pressure=1.2e6, profile="hertz", contact_length=0.02), tape, 0.01)
rp_ic = roller_pass(CompliantRoller(profile="hertz"), tape, 0.01)
curve = FlowCurve(table)
ladder = []
steps = (0.05, 0.02, 0.01, 0.005, 0.002, 0.001, 0.0005)
ref_sq = squeeze_under_pressure(table, H, W, rp.pressure, rp.t_end, n_steps=40, curve=curve, max_change=2.5e-4)
ref_ic = intimate_contact(table, surf, rp_ic.pressure, rp_ic.t_end, n_steps=40, curve=curve, max_change=2.5e-4)
eta = 7566.0
I_end = quad(rp_ic.pressure, 0, rp_ic.t_end, limit=200)[0]
ls_exact = float(lee_springer_newtonian(surf, eta, I_end))
curve_n = FlowCurve(Newtonian(eta))
for mc in steps:
    t0 = time.perf_counter()
    sq = squeeze_under_pressure(table, H, W, rp.pressure, rp.t_end, n_steps=40, curve=curve, max_change=mc)
    t_sq = time.perf_counter() - t0
    t0 = time.perf_counter()
    ic = intimate_contact(table, surf, rp_ic.pressure, rp_ic.t_end, n_steps=40, curve=curve, max_change=mc)
    t_ic = time.perf_counter() - t0
    icn = intimate_contact(Newtonian(eta), surf, rp_ic.pressure, rp_ic.t_end, n_steps=40, curve=curve_n,
                           max_change=mc)
    row = {"max_change": mc, "h_end_error": abs(sq.h[-1] / ref_sq.h[-1] - 1), "D_ic_error": abs(ic.final - ref_ic.final),
           "D_ic_newtonian_error_vs_closed_form": abs(icn.final - ls_exact), "squeeze_s": t_sq, "contact_s": t_ic}
    ladder.append(row)
    print(f"(b) max_change {mc:7.4f}: h_end err {row['h_end_error']:.2e} ({t_sq * 1e3:.1f} ms), D_ic err "
          f"{row['D_ic_error']:.2e} ({t_ic * 1e3:.1f} ms), Newtonian D_ic vs Lee-Springer "
          f"{row['D_ic_newtonian_error_vs_closed_form']:.2e}")
for k in ("h_end_error", "D_ic_newtonian_error_vs_closed_form"):
    e = np.array([r[k] for r in ladder])
    m = np.array([r["max_change"] for r in ladder])
    ok = e > 1e-13
    out[f"observed_order_{k}"] = float(np.polyfit(np.log(m[ok]), np.log(e[ok]), 1)[0]) if ok.sum() >= 2 else None
out["step_ladder"] = ladder
out["reference"] = {"h_end_over_h0": float(ref_sq.h[-1] / H), "D_ic": ref_ic.final, "lee_springer_D_ic": ls_exact,
                    "pressure_thickness_Pa": 1.2e6, "footprint_thickness_m": 0.02, "pressure_contact_Pa": 180e3,
                    "speed_m_per_s": 0.01}

# (c) speed of a pass and of the window
pass_at(table, tape, 180e3, 0.1, surface=surf, curve=curve)  # warm
t0 = time.perf_counter()
reps = 20
for _ in range(reps):
    pass_at(table, tape, 180e3, 0.1, surface=surf, curve=curve)
t_pass = (time.perf_counter() - t0) / reps
t0 = time.perf_counter()
win = process_window(table, tape, np.logspace(-2, 0, 10), np.logspace(5, np.log10(7.5e5), 10), surface=surf, find_required=True)
t_win = time.perf_counter() - t0
t0 = time.perf_counter()
process_window(table, tape, np.logspace(-2, 0, 10), np.logspace(5, np.log10(7.5e5), 10), surface=surf)
t_win_plain = time.perf_counter() - t0
print(f"(c) one pass (squeeze + contact, 40 steps): {t_pass * 1e3:.1f} ms; 10 x 10 window {t_win_plain:.2f} s, "
      f"with the pressure for full contact at 10 speeds {t_win:.2f} s")
out.update({"pass_s": t_pass, "window_100_s": t_win_plain, "window_100_with_required_s": t_win,
            "targets": {"pass_s": 0.1, "window_100_s": 10.0}})

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micro.io import atomic_path

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for name, rows in curve_rows.items():
        ax[0].loglog([r["build_s"] * 1e3 for r in rows], [r["max_rel_error_V"] for r in rows], "o-", label=name)
        for r in rows:
            ax[0].annotate(str(r["n"]), (r["build_s"] * 1e3, r["max_rel_error_V"]), fontsize=7)
    ax[0].set(xlabel="flow-curve build time (ms)", ylabel="max relative error of V", title="(a) flow-curve points n")
    ax[1].loglog([r["squeeze_s"] * 1e3 for r in ladder], [max(r["h_end_error"], 1e-16) for r in ladder], "o-",
                 label="h_end, table law (vs finest)")
    ax[1].loglog([r["contact_s"] * 1e3 for r in ladder], [max(r["D_ic_error"], 1e-16) for r in ladder], "s-",
                 label="D_ic, table law (vs finest)")
    ax[1].loglog([r["contact_s"] * 1e3 for r in ladder],
                 [max(r["D_ic_newtonian_error_vs_closed_form"], 1e-16) for r in ladder], "^--",
                 label="D_ic, Newtonian (vs Lee & Springer)")
    ax[1].set(xlabel="wall time of one pass (ms)", ylabel="error", title="(b) sub-step ladder (max_change)")
    for a in ax:
        a.legend(fontsize=7)
    with atomic_path(ROOT / "docs" / "results" / "thin_film_ladder.png") as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
except ImportError:  # matplotlib is optional for the numbers
    pass

finish("thin_film_ladder", {"wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(), **out,
                            "machine": machine()})

