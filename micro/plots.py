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
