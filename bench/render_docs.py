"""Render the measured figures of bench/results/*.json into docs/results/*.md.

    .venv/bin/python bench/render_docs.py

The docs quote numbers only through this script, so every number in them is one a
benchmark measured; each page names the command that measured it.
"""

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RES = ROOT / "bench" / "results"
DOCS = ROOT / "docs" / "results"


def load(name):
    p = RES / f"{name}.json"
    return json.loads(p.read_text()) if p.exists() else None


def melt() -> str:
    r1, r2 = load("melt_single_element"), load("melt_single_element_np2")
    if r1 is None:
        return ""
    L = ["# Melt stage: calibration and single-element checks (measured)", "",
         "Measured by `.venv/bin/python bench/melt_single_element.py` (and under "
         "`.venv/bin/mpiexec -n 2`), written to `bench/results/melt_single_element.json` "
         "(`_np2.json`); this page is rendered from those files by `bench/render_docs.py`.", "",
         "## Fig. 3 figures, FE single-element tests against the paper", "",
         "| figure | paper | Cross | Carreau-Yasuda | 4-mode linear (PRF) |", "|---|---|---|---|---|"]
    laws = r1["laws"]
    k = ("cross", "carreau-yasuda", "maxwell")

    def row(label, paper, fn):
        L.append(f"| {label} | {paper} | " + " | ".join(fn(laws[x]) for x in k) + " |")

    row("shear viscosity at 10⁻³ 1/s, 1 % strain (Pa·s)", "≈ 421", lambda f: f"{f['plateau_Pa_s']:.2f}")
    row("Newtonian (within 2 %) up to (1/s)", "≈ 10", lambda f: f"{f['newtonian_limit_1_per_s']:.3g}")
    row("planar extensional viscosity, plateau (Pa·s)", "≈ 1672", lambda f: f"{f['extensional_plateau_Pa_s']:.0f}")
    row("Trouton ratio, 10⁻³ … 1 1/s", "3.97 (theory 4)",
        lambda f: f"{f['trouton_newtonian'][0]:.4f} … {f['trouton_newtonian'][1]:.4f}")
    row("η at 10 1/s: 1 % → 300 % strain (Pa·s)", "constant",
        lambda f: f"{f['eta_at_10_per_s_strain_1pct_Pa_s']:.1f} → {f['eta_at_10_per_s_strain_300pct_Pa_s']:.1f}")
    row("max deviation over 1 … 300 % strain", "constant", lambda f: f"{100 * f['strain_constancy']:.2f} %")
    row("max FE vs closed form, all points", "–", lambda f: f"{f['max_rel_error_fe']:.1e}")
    row("calibration residual, rms log10 η", "–", lambda f: f"{f['fit_rms_log10']:.1e}")
    row("wall time of the 84 FE points (s)", "–", lambda f: f"{f['wall_s']:.2f}")
    L += ["", f"Whole melt stage, three laws: {r1['wall_s']:.2f} s on 1 rank"
          + (f", {r2['wall_s']:.2f} s on 2 ranks" if r2 else "") + f"; peak memory {r1['peak_rss_mb']:.0f} MB "
          "(1 rank, whole process including the Poiseuille ladder below). JIT compilation warm.", ""]
    L += ["## Poiseuille flow of the Cross melt: error against run time", "",
          "Plane channel, wall shear rate 10⁴ 1/s (strong thinning), exact profile on the boundary, "
          "Newton from the Newtonian predictor. Error: max over the P2 velocity dofs relative to the "
          "centre-line velocity; pressure gradient fitted over the P1 dofs.", "",
          "| ny | dofs | Newton its | velocity error | order | dp/dx error | wall (s), 1 rank |"
          + (" wall (s), 2 ranks |" if r2 else ""), "|---|---|---|---|---|---|---|" + ("---|" if r2 else "")]
    for i, a in enumerate(r1["poiseuille_ladder"]):
        order = f"{a['order']:.2f}" if "order" in a else "–"
        extra = f" {r2['poiseuille_ladder'][i]['wall_s']:.3f} |" if r2 else ""
        L.append(f"| {a['ny']} | {a['dofs']} | {a['newton_iterations']} | {a['u_max_rel_error']:.2e} | {order} | "
                 f"{a['dpdx_rel_error']:.1e} | {a['wall_s']:.3f} |{extra}")
    L += ["", "Quadrature degree of the non-linear viscous term (ny = 64):", "",
          "| degree | velocity error | dp/dx error | wall (s) |", "|---|---|---|---|"]
    for a in r1["poiseuille_quadrature"]:
        L.append(f"| {a['quadrature_degree']} | {a['u_max_rel_error']:.3e} | {a['dpdx_rel_error']:.2e} | {a['wall_s']:.3f} |")
    v = r1["versions"]
    L += ["", f"Versions: DOLFINx {v['dolfinx']}, PETSc {v['petsc']}, {v['mpi']}; "
          f"{r1['machine']['cpus']} cores, Python {r1['machine']['python']}.", ""]
    return "\n".join(L)


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(ROOT))
    from micro.io import atomic_path

    DOCS.mkdir(parents=True, exist_ok=True)
    text = melt()
    if text:
        with atomic_path(DOCS / "melt.md") as tmp:
            tmp.write_text(text)
        print("wrote", DOCS / "melt.md")
