"""Plots of micro results (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .io import atomic_path

__all__ = ["plot_melt_checks"]

_COLOURS = {"cross": "C0", "carreau-yasuda": "C2", "maxwell": "C3"}
_LABELS = {"cross": "Cross", "carreau-yasuda": "Carreau-Yasuda", "maxwell": "4-mode linear (PRF)"}


def plot_melt_checks(summary: dict, path) -> Path:
    """Draw the Fig. 3 equivalents from a :func:`micro.melt_report.run_melt_checks`
    summary: (a) η and η_E against rate at 1 % strain, (b) η against engineering shear
    strain and η_E against true strain at 10 1/s. Lines: closed form; markers: FE."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.4))
    d = summary["data"]
    ax.loglog(d["gamma_dot_1_per_s"], d["eta_Pa_s"], "ks", mfc="none", ms=5, label="PEEK 380 °C data (reconstructed)")
    for kind, r in summary["laws"].items():
        c = _COLOURS.get(kind, None)
        for key, ls, mk, what in (("shear_rate", "-", "o", "η"), ("extension_rate", "--", "^", "η_E")):
            cur = r["curves"][key]
            ax.loglog(cur["rate_1_per_s"], cur["eta_exact_Pa_s"], ls, color=c, lw=1.2)
            ax.loglog(cur["rate_1_per_s"][::2], cur["eta_fe_Pa_s"][::2], mk, color=c, ms=4, mfc="none",
                      label=f"{_LABELS.get(kind, kind)} {what} (FE)")
        for key, ls, mk, what in (("shear_strain", "-", "o", "η vs engineering γ"),
                                  ("extension_strain", "--", "^", "η_E vs true ε")):
            cur = r["curves"][key]
            bx.semilogx(cur["strain"], cur["eta_exact_Pa_s"], ls, color=c, lw=1.2)
            bx.semilogx(cur["strain"], cur["eta_fe_Pa_s"], mk, color=c, ms=4, mfc="none",
                        label=f"{_LABELS.get(kind, kind)}: {what}")
    ax.set_xlabel("strain rate (1/s)")
    ax.set_ylabel("viscosity (Pa·s)")
    ax.set_title("(a) single element, 1 % strain amplitude")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(True, which="both", alpha=0.3)
    bx.set_xlabel("strain")
    bx.set_ylabel("viscosity (Pa·s)")
    bx.set_title("(b) at 10 1/s")
    bx.set_ylim(0, 2000)
    bx.legend(fontsize=7, loc="center right")
    bx.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    return Path(path)


def plot_two_fibre(results: dict, path, path_curves: dict | None = None) -> Path:
    """Fig. 6 (a-d) and 7 (a, b) equivalents from two-fibre results.

    Args:
        results: name → :class:`~micro.two_fibre.TwoFibreResult`; the names used are
            'friction' (with polymer, Coulomb), 'spring' (with polymer, spring),
            'no polymer', and any others (e.g. 'cross'), drawn as extra lines.
        path_curves: the output of :func:`~micro.two_fibre.no_polymer_path` for Fig. 7a.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(2, 3, figsize=(15, 8.5))
    a, b, c, d, e, f = axs.ravel()
    styles = {"friction": ("C0", "o-"), "spring": ("C1", "s--"), "no polymer": ("k", "^:")}
    for name, r in results.items():
        col, st = styles.get(name, (None, "d-."))
        g = r.gamma_dot
        a.loglog(g, r.F_x, st, color=col, ms=4, label=name)
        if name != "spring":
            b.loglog(g, r.eta, st, color=col, ms=4, label=name)
        if name in ("friction",) or name not in styles:
            c.loglog(g, np.maximum(np.abs(r.F_y_FM), 1e-30), st, color=col, ms=4, mfc="none",
                     label=f"|F_y,FM| {name}" + (" (negative)" if np.all(r.F_y_FM < 0) else ""))
            c.loglog(g, r.F_y_FF, st, color=col, ms=4, label=f"F_y,FF {name}")
            d.loglog(g, r.F_x_FM, st, color=col, ms=4, mfc="none", label=f"F_x,FM {name}")
            d.loglog(g, r.F_x_FF, st, color=col, ms=4, label=f"F_x,FF {name}")
        if name in ("friction", "spring"):
            f.loglog(g, r.eta, st, color=col, ms=4, label=f"with {name}" if name == "spring" else "with friction")
    r0 = next(iter(results.values()))
    g = np.logspace(np.log10(r0.gamma_dot.min()), np.log10(r0.gamma_dot.max()), 50)
    b.loglog(g, (r0.setup.F_s / r0.setup.area) * 1e6 / g, "k-", lw=0.6, label="friction only: 1754/γ̇")
    ax2 = c.twinx()
    ax2.semilogx(r0.gamma_dot, r0.d * 1e3, "g-", lw=0.8)
    ax2.set_ylabel("contact distance d (nm)", color="g")
    a.set_title("(6a) resisting force F_x")
    a.set_ylabel("F_x (µN per µm)")
    b.set_title("(6b) η_TwoFibre")
    b.set_ylabel("viscosity (Pa·s)")
    c.set_title("(6c) vertical forces on fibre 2")
    c.set_ylabel("force (µN per µm)")
    d.set_title("(6d) horizontal forces on fibre 2")
    d.set_ylabel("force (µN per µm)")
    f.set_title("(7b) η: friction vs spring, with polymer")
    f.set_ylabel("viscosity (Pa·s)")
    for ax in (a, b, c, d, f):
        ax.set_xlabel("strain rate γ̇ (1/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    if path_curves is not None:
        e.plot(path_curves["x"] - path_curves["x"][0], path_curves["F_x_coulomb"], "C0-", label="F_x with friction")
        e.plot(path_curves["x"] - path_curves["x"][0], path_curves["F_x_spring"], "C3--", label="F_x with spring (no friction)")
        e.axhline(r0.setup.F_s, color="g", ls=":", label="F_s = μ_f F_N")
        e.set_xlabel("displacement of fibre 2 round fibre 1 (µm)")
        e.set_ylabel("F_x (µN per µm)")
        e.set_title("(7a) no polymer, rigid contact")
        e.grid(True, alpha=0.3)
        e.legend(fontsize=7)
    else:
        e.axis("off")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    return Path(path)
