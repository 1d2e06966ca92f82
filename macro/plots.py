"""Plots of macro results (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from micro.io import atomic_path

__all__ = ["plot_process_window", "plot_roller_pass"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_process_window(win, path, *, reference=None, labels=("table law", "Newtonian")) -> Path:
    """Thickness reduction and D_ic over pressure × speed (contours), σ_y and the
    pressure needed for full contact; a second window (``reference``, e.g. Newtonian)
    drawn dashed over the first."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    U, P = win.speeds, win.pressures / 1e3
    for ax, key, title, levels in ((axes[0], "thickness_reduction", "thickness reduction 1 − h/h₀ (%)",
                                    [0.1, 0.3, 1, 3, 10, 30]),
                                   (axes[1], "D_ic", "degree of intimate contact D_ic", [0.6, 0.7, 0.8, 0.9, 0.99])):
        z = getattr(win, key) * (100.0 if key == "thickness_reduction" else 1.0)
        cf = ax.contourf(U, P, z, levels=20, cmap="viridis")
        fig.colorbar(cf, ax=ax)
        cs = ax.contour(U, P, z, levels=levels, colors="w", linewidths=0.8)
        ax.clabel(cs, fontsize=7, fmt="%g")
        if reference is not None:
            zr = getattr(reference, key) * (100.0 if key == "thickness_reduction" else 1.0)
            cr = ax.contour(reference.speeds, reference.pressures / 1e3, zr, levels=levels, colors="orange",
                            linestyles="--", linewidths=0.9)
            ax.clabel(cr, fontsize=7, fmt="%g")
        if win.sigma_y > 0:
            lab = (f"σ_y = τ_yW₀/h₀ = {win.sigma_y / 1e3:.0f} kPa" if win.flow_threshold == win.sigma_y else
                   f"p̄ = πσ_y/4 = {win.flow_threshold / 1e3:.0f} kPa (Hertz peak at σ_y)")
            ax.axhline(win.flow_threshold / 1e3, color="r", lw=1.2, label=lab)
        if not win.valid.all():
            ax.axhline(win.params.get("max_pressure_Pa", np.nan) / 1e3, color="k", ls=":", lw=1,
                       label="the roller's Hertz limit (a/R = 0.5)")
        if key == "D_ic" and win.required_pressure is not None:
            ok = np.isfinite(win.required_pressure)
            ax.plot(U[ok], win.required_pressure[ok] / 1e3, "k.-", label=f"D_ic = 1 ({labels[0]})")
            if reference is not None and reference.required_pressure is not None:
                okr = np.isfinite(reference.required_pressure)
                ax.plot(reference.speeds[okr], reference.required_pressure[okr] / 1e3, ".--", color="orange",
                        label=f"D_ic = 1 ({labels[1]})")
        ax.set(xscale="log", yscale="log", xlabel="placement speed U (m/s)", ylabel="roller pressure p̄ (kPa)",
               title=title, ylim=(P.min(), P.max()))
        ax.legend(fontsize=7, loc="lower right")
    tape = win.params.get("tape", {})
    fig.suptitle(f"compliant-roller window, tape {tape.get('thickness_m', 0) * 1e3:.2f} mm × "
                 f"{tape.get('width_m', 0) * 1e3:.2f} mm" + (f" — dashed: {labels[1]}" if reference is not None else ""))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
    return Path(path)


def plot_roller_pass(passes: dict, path) -> Path:
    """h(t)/h₀, W(t)/W₀, the wall shear rate and D_ic(t) of one roller pass for several
    laws: ``passes`` maps a label to the dict of :func:`macro.process_window.pass_at`."""
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6), constrained_layout=True)
    for label, r in passes.items():
        sq, ic = r["squeeze"], r["contact"]
        t = sq.t * 1e3
        axes[0].plot(t, sq.h / sq.h[0], label=label)
        axes[1].plot(t, sq.W / sq.W[0], label=label)
        axes[2].plot(t, np.maximum(sq.gamma_dot_max, 1e-12), label=label)
        if ic is not None:
            axes[3].plot(ic.t * 1e3, ic.D_ic, label=label)
    axes[0].set(ylabel="h/h₀")
    axes[1].set(ylabel="W/W₀")
    axes[2].set(ylabel="edge wall shear rate (1/s)", yscale="log")
    axes[3].set(ylabel="D_ic", ylim=(0, 1.02))
    for ax in axes:
        ax.set(xlabel="time under the roller (ms)")
        ax.legend(fontsize=7)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
    return Path(path)
