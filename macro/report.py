"""The Markdown report of a scene run: the curves beside the paper's reference values,
the known discretisation errors, what was computed and what came from the cache, and
the run times."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["write_report", "PAPER"]

# The paper's figures (Deignan, Figiel & McCarthy 2018; ../shared/reference/PAPER-TARGETS.md)
PAPER = {
    "two_fibre_F_x_ratio": {0.001: "≈ 1 (virtually friction-only)", 0.01: "≈ 1", 0.1: "≈ 2", 1000.0: "> 1000"},
    "f_move": {0.01: "≤ 0.25", 0.5: "≈ 0.63", 4.0: "≈ 0.955", 100.0: "1"},
    "R_f": {0.5: "≈ 1", 100.0: "≈ 0.025"},
    "eta_ratio": "≈ 10 (viscous regime, 4–100 1/s)",
    "tau_at_100": "≈ 5·10⁵ Pa",
    "tau_y_max": "τ_RVE at f_move ≈ 0.955 (≈ 4 1/s)",
    "sigma_y": "≈ 225 kPa seen in compression tests",
    "rates_under_roller": "up to ≈ 2500 1/s",
}


def _nearest(g, x):
    g = np.asarray(g, dtype=float)
    i = int(np.argmin(np.abs(np.log(g / x))))
    return i if abs(math.log(g[i] / x)) < 1e-6 else None


def _fmt(v, f="{:.4g}"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f.format(v)


def _known_errors(mesh: str) -> list[str]:
    """The discretisation error of an RVE mesh preset, from bench/results/rve_convergence.json
    when the repository's benchmark results are at hand."""
    p = Path(__file__).resolve().parents[1] / "bench" / "results" / "rve_convergence.json"
    if not p.is_file():
        return [f"Mesh preset `{mesh}`: see docs/results/rve.md for its measured error."]
    conv = json.loads(p.read_text())
    levels = conv.get("levels", [])
    if levels and levels[-1].get("level") == mesh:
        prev = levels[-2] if len(levels) > 1 else None
        step = (f"; the next coarser rung (`{prev['level']}`) differs from it by "
                + " / ".join(f"{100 * e:.2f} %" for e in prev["eta_rel_error"]) if prev else "")
        return [f"Mesh preset `{mesh}` is the finest rung of the mesh ladder (bench/rve_convergence.py), so its own "
                f"error is not measured{step} in η_RVE at "
                f"{' / '.join(f'{r:g}' for r in conv.get('rates', [0.01, 4, 1000]))} 1/s."]
    for lev in levels:
        if lev.get("level") == mesh:
            errs = " / ".join(f"{100 * e:.2f} %" for e in lev["eta_rel_error"])
            return [f"Mesh preset `{mesh}`: η_RVE error against the finest rung {errs} at "
                    f"{' / '.join(f'{r:g}' for r in conv.get('rates', [0.01, 4, 1000]))} 1/s "
                    "(bench/rve_convergence.py)."]
    return [f"Mesh preset `{mesh}`: the finest rung of the ladder in docs/results/rve.md."]


def _law_line(name, d) -> str:
    if d.get("law") == "Newtonian":
        return f"{name}: η = {d['eta0']:.4g} Pa·s"
    if d.get("law") == "TableLaw":
        return f"{name}: τ_y = {d.get('tau_y_Pa', float('nan')):.4g} Pa below {d.get('rate_y_1_per_s', float('nan')):.3g} 1/s"
    return f"{name}: {d.get('law', d)}"


def write_report(res) -> Path:
    """Write ``res.out/report.md`` (atomically) and return its path."""
    from micro.io import atomic_path

    sc = res.scene
    L = [f"# Scene `{sc.name}`", "", sc.data.get("description", ""), "",
         f"Source: `{sc.source}`. Run time {res.wall_s.get('total', 0):.1f} s ("
         + ", ".join(f"{k} {v:.1f} s" for k, v in res.wall_s.items() if k != "total") + ").", ""]
    prov = res.provenance
    if prov:
        keys = ("cfpeek", "python", "dolfinx", "petsc", "mpi")
        L += ["Versions: " + ", ".join(f"{k} {prov[k]}" for k in keys if prov.get(k))
              + f"; MPI ranks: {prov.get('mpi_ranks', 1)}; {prov.get('utc', '')}.", ""]
    if res.computed:
        L += ["## Computed and cached", ""]
        tf = res.computed.get("two_fibre")
        if tf:
            for var, i in tf.items():
                L.append(f"* two-fibre {var}: {i['rates_computed']} rates computed, {i['rates_cached']} from the cache")
        rv = res.computed.get("rve")
        if rv:
            L.append(f"* RVE: arrangements computed {rv['computed']}, loaded whole from the cache {rv['loaded']}; "
                     f"rates run per arrangement {rv.get('rates_computed', {})}")
        if "table" in res.computed:
            L.append(f"* table: {res.computed['table']}")
        L.append("")
    if res.melt:
        L += ["## Melt", "", f"`{res.melt['law']}`" + (f", fitted to `{res.melt['fitted_to']}`"
                                                     if res.melt.get("fitted_to") else " (PEEK 380 °C, shipped)"), ""]
    if res.two_fibre:
        L += ["## Two-fibre model", "", "| rate (1/s) | " + " | ".join(f"F_x/μF_N ({v})" for v in res.two_fibre)
              + " | η (Pa·s) | paper F_x/μF_N |", "|---|" + "---|" * (len(res.two_fibre) + 2)]
        r0 = next(iter(res.two_fibre.values()))
        polymer = r0.setup.polymer
        for i, g in enumerate(r0.gamma_dot):
            cells = [f"{r.F_x[i] / r.setup.F_s:.4g}" if r.setup.F_s > 0 else "–" for r in res.two_fibre.values()]
            paper = next((p for x, p in PAPER["two_fibre_F_x_ratio"].items() if abs(math.log(g / x)) < 1e-6), "")
            if not polymer:
                paper = "1 (friction only)"
            L.append(f"| {g:.3g} | " + " | ".join(cells) + f" | {r0.eta[i]:.4g} | {paper} |")
        L += ["", "![two-fibre](two_fibre.png)", ""]
    if res.table is not None:
        t = res.table
        s = t.summary()
        L += ["## Rheology table", "", f"Source: {res.computed.get('table', '')}; {s['arrangements']} arrangement(s), "
              f"{s['rates']} rates.", "", "| quantity | ours | paper |", "|---|---|---|"]
        g = t.gamma_dot
        for x, paper in PAPER["f_move"].items():
            i = _nearest(g, x)
            L.append(f"| f_move at {x:g} 1/s | {_fmt(None if i is None else float(t.f_move[i]), '{:.3f}')} | {paper} |")
        for x, paper in PAPER["R_f"].items():
            i = _nearest(g, x)
            L.append(f"| R_f at {x:g} 1/s | {_fmt(None if i is None else float(t.R_f[i]), '{:.3f}')} | {paper} |")
        i100 = _nearest(g, 100.0)
        L.append(f"| τ_RVE at 100 1/s | {_fmt(None if i100 is None else float(t.tau_RVE[i100]), '{:.3g} Pa')} | "
                 f"{PAPER['tau_at_100']} |")
        i4 = _nearest(g, 4.0)
        if i4 is not None and i100 is not None:
            L.append(f"| η_RVE/η_PEEK at 4 … 100 1/s | {t.eta_RVE[i4] / 421.0:.1f} … {t.eta_RVE[i100] / 421.0:.1f} "
                     f"(η_PEEK = 421 Pa·s) | {PAPER['eta_ratio']} |")
        L.append(f"| τ_y,max | {_fmt(s['tau_y_max_Pa'], '{:.4g} Pa')} at {_fmt(s['rate_y_max_1_per_s'], '{:.3g} 1/s')} "
                 f"| {PAPER['tau_y_max']} |")
        L.append(f"| spread, max σ of log10 η_RVE | {s['max_log10_eta_std']:.3f} | \"relatively insensitive\" |")
        L.append("")
        if sc.has("rve"):
            L += ["Known error: " + " ".join(_known_errors(sc["rve"]["mesh"])), ""]
    if res.process:
        p = res.process
        L += ["## The tape under the roller", "", "Compliant roller, one pass; rigid roller closing the gap by "
              f"{100 * sc['process']['rigid_gap_reduction']:g} %. Laws: " + "; ".join(_law_line(k, v) for k, v in
                                                                       p["laws"].items()) + ".", "",
              "| tape | law | σ_y (kPa) | thickness reduction | spreading | peak wall rate (1/s) | D_ic | rigid: peak "
              "mean pressure F/(2W) (MPa) | rigid: peak wall rate (1/s) |", "|---|---|---|---|---|---|---|---|---|"]
        for tname, rows in p["passes"].items():
            for lname, r in rows.items():
                L.append(f"| {tname} | {lname} | {r['sigma_y_Pa'] / 1e3:.1f} | {100 * r['thickness_reduction']:.3f} % "
                         f"| {100 * r['spreading']:.3f} % | {r['peak_wall_rate_1_per_s']:.3g} | "
                         f"{_fmt(r['D_ic'], '{:.3f}')} | {r['rigid_peak_mean_pressure_Pa'] / 1e6:.4g} | "
                         f"{r['rigid_peak_wall_rate_1_per_s']:.4g} |")
        L += ["", f"Paper: σ_y {PAPER['sigma_y']}; strain rates under the roller {PAPER['rates_under_roller']}.", ""]
        crit = p.get("critical_speed_m_per_s") or {}
        if crit:
            lo, hi = p.get("critical_speed_bracket_m_per_s", (1e-5, 10.0))

            def speed(v):
                if v is None:
                    return f"none down to {lo:g} m/s"
                return f"≥ {hi:g} m/s (the top of the search)" if v >= hi else f"{v:.4g} m/s"

            L += [f"Highest placement speed at which one pass at {sc['process']['pressure'] / 1e3:g} kPa brings D_ic "
                  "to 1: " + "; ".join(f"{k} {speed(v)}" for k, v in crit.items()) + ".", ""]
        w = p["windows"]
        if any(x["required_pressure_Pa"] is not None for x in w.values()):
            names = list(w)
            p_lo = p.get("required_pressure_bracket_Pa", (1e3, None))[0]
            top = p.get("required_pressure_bracket_Pa", (None, None))[1]
            dash = (f"not reached up to {top / 1e3:.0f} kPa, the most the roller's Hertz footprint carries (a/R = 0.5)"
                    if sc["process"]["roller"]["contact_length"] is None else f"not reached up to {top / 1e6:g} MPa")
            L += [f"Least pressure for D_ic = 1 in one pass (–: {dash}):", "",
                  "| speed (m/s) | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
            for i, U in enumerate(w[names[0]]["speeds_m_per_s"]):
                cells = []
                for n in names:
                    rp = w[n]["required_pressure_Pa"]
                    if rp is None or not np.isfinite(rp[i]):
                        cells.append("–")
                    else:
                        cells.append(f"≤ {p_lo / 1e3:g} kPa" if rp[i] <= p_lo else f"{rp[i] / 1e3:.1f} kPa")
                L.append(f"| {U:.4g} | " + " | ".join(cells) + " |")
            L.append("")
        L += ["Thin-film error at the default sub-step: about 1e-5 in h and D_ic (docs/results/macro.md).", "",
              "![window](window.png)", "", "![pass](pass.png)", ""]
    if res.fe is not None:
        L += ["## FE cross-section, one rigid-roller pass", ""]
        for k, v in res.computed.get("fe", {}).items():
            L.append(f"* {k}: {v}")
        L.append("* known errors: the FE/thin-film ladders and the regularisation error against m are on "
                 "docs/results/fe_squeeze.md")
        if sc["fe"]["fields"]:
            L.append("* fields for ParaView: `fields/`")
        L.append("")
    L += ["## Files", ""] + [f"* `{Path(f).relative_to(res.out) if Path(f).is_relative_to(res.out) else f}`"
                             for f in res.files] + [""]
    path = res.out / "report.md"
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(L))
    return path
