"""Plots of micro results (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .io import atomic_path

__all__ = ["plot_melt_checks", "plot_two_fibre", "plot_rve", "plot_rve_path_curves", "plot_rve_path_packing"]

_COLOURS = {"cross": "C0", "carreau-yasuda": "C2", "maxwell": "C3"}
_LABELS = {"cross": "Cross", "carreau-yasuda": "Carreau-Yasuda", "maxwell": "4-mode linear (PRF)"}


def plot_melt_checks(summary: dict, path) -> Path:
    """Draw the Fig. 3 equivalents from a :func:`micro.melt_report.run_melt_checks`
    summary: (a) η and η_E against rate at 1 % strain, (b) η against engineering shear
    strain and η_E against true strain at 10 1/s. Lines: closed form; markers: FE.
    The data points are labelled with ``summary["data"]["label"]`` (which says where
    they come from: the shipped PEEK 380 °C reconstruction, or the user's file), else
    "viscosity data"."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.4))
    d = summary["data"]
    ax.loglog(d["gamma_dot_1_per_s"], d["eta_Pa_s"], "ks", mfc="none", ms=5, label=d.get("label") or "viscosity data")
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


def _sign_note(g, F) -> str:
    """' (negative)', ' (negative from X 1/s)' or '' for a force plotted as |F|."""
    neg = np.asarray(F) < 0
    if neg.all():
        return " (negative)"
    if neg.any():
        first = int(np.argmax(neg))
        if neg[first:].all():
            return f" (negative from {g[first]:g} 1/s)"
        return " (sign varies)"
    return ""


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
                     label=f"|F_y,FM| {name}" + _sign_note(g, r.F_y_FM))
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
        if ax.get_legend_handles_labels()[0]:  # e.g. no polymer: nothing in (6c), (6d)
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


def _save(fig, path, dpi=120) -> Path:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    return Path(path)


def _drag_fibres(r) -> list[int]:
    """The two fibres whose drag Fig. 11 shows: the spring fibre that starts to slide
    nearest 0.5 1/s and the last to slide; without spring fibres (no springs: the free
    fibres are force-free), the two fibres with the largest drag."""
    order = r.last_to_move()
    if order:
        mid = min(order, key=lambda kv: abs(np.log(kv[1] / 0.5)) if np.isfinite(kv[1]) else np.inf)
        return list(dict.fromkeys([mid[0], order[-1][0]]))
    drag = np.abs(np.asarray(r.D_p, dtype=float) + np.asarray(r.D_s, dtype=float))
    if drag.ndim != 2 or drag.shape[1] == 0:
        return []
    return [int(k) for k in np.argsort(-np.nan_to_num(drag).max(axis=0), kind="stable")[:2]]


def _drag_linthresh(F_s: float, curves) -> float:
    """The linear range of the symlog drag axis (µN per µm): F_s/10 with a spring
    threshold; with none (F_s = 0, or no springs), a thousandth of the largest drag
    plotted, and 1e-6 µN per µm when every drag is zero."""
    if F_s > 0 and np.isfinite(F_s):
        return F_s / 10
    vals = np.concatenate([np.abs(np.asarray(c, dtype=float)).ravel() for c in curves]) if curves else np.zeros(0)
    vals = vals[np.isfinite(vals)]
    top = float(vals.max()) if vals.size else 0.0
    return top * 1e-3 if top > 0 else 1e-6


def plot_rve(springs, path, *, no_springs=None, table=None, eta_melt=None, melt_label: str = "melt",
             drag_fibres=None, inset_rates=(0.01, 0.5, 1000.0)) -> list[Path]:
    """The RVE figures (Fig. 8a, b, 9, 11 and 12 equivalents) from
    :class:`~micro.rve.RVEResult` objects; writes ``path`` (curves) and
    ``<stem>_deformed.png`` (the deformed RVE at ``inset_rates``, moving fibres hatched).

    Args:
        springs: the sweep with springs; ``no_springs``: without (optional).
        table: a :class:`~micro.table.RheologyTable` for the spread over arrangements
            and η_y,max / τ_y,max (optional).
        eta_melt: callable γ̇ → melt viscosity (Pa·s), drawn for comparison (optional);
            ``melt_label`` names it in the legend (the melt the RVE ran, e.g. "PEEK
            380 °C, maxwell").
        drag_fibres: the fibres whose drag Fig. 11 shows (default: the last to move and
            one that moves near 0.5 1/s).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    path = Path(path)
    r = springs
    g = r.gamma_dot
    fig, axs = plt.subplots(2, 3, figsize=(16, 9))
    a, b, c, d, e, f = axs.ravel()
    with_springs = bool(r.setup.get("springs", True))
    a.loglog(g, r.eta_RVE, "C3o-", ms=4, label="RVE with springs" if with_springs else "RVE without springs")
    if no_springs is not None:
        a.loglog(no_springs.gamma_dot, no_springs.eta_RVE, "C0s--", ms=4, label="RVE without springs")
    if eta_melt is not None:
        a.loglog(g, eta_melt(g), "k-", lw=0.8, label=melt_label)
    if table is not None:
        sel = [int(np.argmin(abs(np.log(table.gamma_dot / x)))) for x in (0.01, 1000.0)]
        a.errorbar(table.gamma_dot[sel], table.eta_RVE[sel],
                   yerr=[table.eta_RVE[sel] * (1 - 10 ** -table.log_eta_std[sel]),
                         table.eta_RVE[sel] * (10 ** table.log_eta_std[sel] - 1)],
                   fmt="none", ecolor="k", capsize=4, label=f"±1σ of log η over {table.n_runs} arrangements")
        if np.isfinite(table.tau_y_max):
            a.loglog(g, table.tau_y_max / g, "g:", label="η_y,max = τ_y,max/γ̇")
            b.axhline(table.tau_y_max, color="g", ls=":", label=f"τ_y,max = {table.tau_y_max:.3g} Pa")
    a.set_title("(8a) η_RVE at 5 % strain")
    a.set_ylabel("viscosity (Pa·s)")
    b.loglog(g, r.tau_RVE, "C3o-", ms=4, label="τ_RVE")
    if np.any(np.asarray(r.tau_fric) > 0):  # no springs, or F_s = 0: no friction stress to draw
        b.loglog(g, np.maximum(r.tau_fric, 1e-30), "C7o--", ms=4, mfc="none", label="τ_fric")
    if no_springs is not None:
        b.loglog(no_springs.gamma_dot, no_springs.tau_RVE, "C0s--", ms=4, label="τ_RVE without springs")
    b.set_title("(8b) stresses at 5 % strain")
    b.set_ylabel("stress (Pa)")
    c.semilogx(g, r.f_move, "m^-", label="f_move")
    c.semilogx(g, r.R_f, "bs-", label="R_f = τ_fric/τ_RVE")
    c.set_ylim(-0.02, 1.05)
    c.set_title("(9) fibres that move, friction share")
    # Fig. 11: drag on two fibres
    if drag_fibres is None:
        drag_fibres = _drag_fibres(r)
    Fs = float(r.setup["F_s"]) if r.setup.get("springs", True) else 0.0
    for k, col in zip(drag_fibres, ("C1", "C2")):
        d.semilogx(g, r.D_p[:, k], "-", color=col, label=f"fibre {k}: D_p (pressure)")
        d.semilogx(g, r.D_s[:, k], "--", color=col, label=f"fibre {k}: D_s (skin friction)")
        d.semilogx(g, r.D_p[:, k] + r.D_s[:, k], ":", color=col, lw=2, label=f"fibre {k}: D")
    if Fs > 0:
        d.axhline(Fs, color="k", lw=0.8, label="F_s")
        d.axhline(-Fs, color="k", lw=0.8)
    d.set_yscale("symlog", linthresh=_drag_linthresh(Fs, [r.D_p[:, k] for k in drag_fibres]
                                                     + [r.D_s[:, k] for k in drag_fibres]))
    d.set_title("(11) x drag on two fibres")
    d.set_ylabel("force (µN per µm)")
    # Fig. 12: pressure statistics
    ps = r.pressure_stats
    for j, col, lab in ((1, "r", "positive"), (4, "b", "negative")):
        m, s = ps[:, j], ps[:, j + 1]
        e.errorbar(g, 10 ** m, yerr=[10 ** m - 10 ** (m - 3 * s), 10 ** (m + 3 * s) - 10 ** m], fmt="o-", color=col,
                   ms=4, capsize=3, label=f"{lab} P: 10^mean(log|P|), ±3σ")
    if np.isfinite(r.dP_req) and r.dP_req > 0:  # F_s = 0 (or no springs): nothing to overcome
        e.axhline(r.dP_req, color="g", label=f"ΔP_req = {r.dP_req / 1e3:.2f} kPa")
    e.set_xscale("log")
    e.set_yscale("log")
    e.set_title("(12) melt pressure at 5 % strain")
    e.set_ylabel("|P| (Pa)")
    f.semilogx(g, ps[:, 0], "r.-", label="area fraction, P > 0")
    f.semilogx(g, r.banded.astype(float), "k^:", label="banded (|P|_min ≤ ΔP_req)")
    f.set_title("pressure sign, banding criterion")
    for ax in axs.ravel():
        ax.set_xlabel("strain rate γ̇_RVE (1/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"RVE, {r.analysis}, {r.setup['cell']['n_fibres']} fibres, {r.mesh.get('triangles', '?')} triangles")
    fig.tight_layout()
    out = [_save(fig, path)]

    # the deformed RVE (Fig. 9 insets)
    fibres = np.asarray(r.setup["cell"]["fibres_um"])
    Lx, Ly = r.setup["cell"]["Lx_um"], r.setup["cell"]["Ly_um"]
    north, south = set(r.setup["north"]), set(r.setup["south"])
    fig, axs = plt.subplots(1, len(inset_rates), figsize=(5 * len(inset_rates), 5.2))
    for ax, rate in zip(np.atleast_1d(axs), inset_rates):
        i = int(np.argmin(abs(np.log(g / rate))))
        for k, (x, y, dk) in enumerate(fibres):
            ux, uy = r.displacement[i, k]
            for sx in (-Lx, 0.0, Lx):
                cx = (x + ux) % Lx + sx
                if cx + dk / 2 < 0 or cx - dk / 2 > Lx:
                    continue
                col = "0.55" if k in south else ("C0" if k in north else "w")
                ax.add_patch(Circle((cx, y + uy), dk / 2, fc=col, ec="k", lw=0.6,
                                    hatch="////" if r.moved[i, k] and k not in north else None))
                if sx == 0.0 and k in drag_fibres:
                    ax.text(cx, y + uy, str(k), ha="center", va="center", fontsize=8, color="C3")
        ax.set_xlim(0, Lx)
        ax.set_ylim(0, Ly)
        ax.set_aspect("equal")
        ax.set_title(f"γ̇ = {g[i]:g} 1/s: f_move = {r.f_move[i]:.2f}")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("deformed RVE at 5 % strain (hatched: moved; blue: North, grey: South)")
    fig.tight_layout()
    out.append(_save(fig, path.with_name(path.stem + "_deformed.png")))
    return out


def plot_rve_path_curves(result, path) -> Path:
    """The RVE along its strain path (:class:`~micro.rve_path_result.RVEPathResult`):
    τ_RVE (Pa) against the strain γ (%) for every rate, coloured on a log scale over the
    rate γ̇ (1/s); f_move against γ; and the per-step |P|_min (Pa, the −3σ value of the
    lower pressure sign, Fig. 12's form) against γ with ΔP_req, below which the step's
    packing counts as banded. Writes ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    r = result
    g = np.asarray(r.end.gamma_dot, dtype=float)
    norm = LogNorm(vmin=g.min(), vmax=g.max() if g.max() > g.min() else g.min() * 10)
    cmap = plt.get_cmap("viridis")
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(16, 4.8), layout="constrained")
    tau_pos = True
    for i, rate in enumerate(g):
        s = r.of_rate(i)
        gam = 100 * np.abs(np.concatenate([[0.0], s["gamma"]]))
        col = cmap(norm(rate))
        tau = np.asarray(s["tau_RVE"], dtype=float)
        tau_pos &= bool(np.all(tau > 0))
        a.plot(gam[1:], tau, "-", color=col, lw=1.2)
        b.plot(gam, np.concatenate([[0.0], s["f_move"]]), "-", color=col, lw=1.2)
        c.plot(gam[1:], np.asarray(s["P_min"], dtype=float), "-", color=col, lw=1.2)
    a.set_yscale("log" if tau_pos else "symlog")
    a.set_title("τ_RVE along the path")
    a.set_ylabel("τ_RVE (Pa)")
    b.set_title("f_move along the path")
    b.set_ylabel("f_move")
    b.set_ylim(-0.02, 1.05)
    dP = float(r.end.dP_req)
    if np.isfinite(dP) and dP > 0:
        c.axhline(dP, color="g", ls="--", label=f"ΔP_req = {dP / 1e3:.2f} kPa (below: banded)")
        c.legend(fontsize=7)
    pm = np.asarray(r.steps["P_min"], dtype=float)
    c.set_yscale("log" if np.all(pm > 0) else "symlog")
    c.set_title("melt pressure: |P|_min per step (Fig. 12 form)")
    c.set_ylabel("|P|_min = 10^(mean − 3σ) of log10|P| (Pa)")
    for ax in (a, b, c):
        ax.set_xlabel("shear strain γ (%)")
        ax.grid(True, which="both", alpha=0.3)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=(a, b, c), label="shear rate γ̇ (1/s)", pad=0.01)
    fig.suptitle(f"RVE along the strain path, {r.end.setup['cell']['n_fibres']} fibres, "
                 f"{r.end.mesh.get('triangles', '?')} triangles")
    return _save(fig, path)


def _path_end(r, i):
    """(end positions (n_f, 2) µm unwrapped, the contacts of the path's last step (m, 4):
    step row, i, j, λ) of rate ``i`` of a path record."""
    rows = np.nonzero(np.asarray(r.rate_index) == i)[0]
    last = int(rows[-1])
    c = np.asarray(r.contacts, dtype=float).reshape(-1, 4)
    return np.asarray(r.steps["positions"][last], dtype=float), c[c[:, 0] == last]


def plot_rve_path_packing(result, rate_index, path) -> Path:
    """The deformed packing at the end of the path (5 %; Fig. 9 insets) for the rate(s)
    ``rate_index`` (an index into ``result.end.gamma_dot`` or a sequence of them, one
    panel each): the fibres at their end positions (blue: North, grey: South; hatched: the
    free fibres whose x-spring slid at some step), their initial positions faint, the
    pairs touching at the last step as segments between the centres (to the side for a
    fibre on the South or North side) coloured by the contact force λ (µN per µm).
    Writes ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.patches import Circle

    r = result
    idx = [int(rate_index)] if np.ndim(rate_index) == 0 else [int(i) for i in rate_index]
    nr = np.asarray(r.end.gamma_dot).size
    if not idx or any(not 0 <= i < nr for i in idx):
        raise IndexError(f"rate index {rate_index!r} is outside the {nr} rates of the path record")
    cell = r.end.setup["cell"]
    fib0 = np.asarray(cell["fibres_um"], dtype=float)
    Lx, Ly = float(cell["Lx_um"]), float(cell["Ly_um"])
    north, south = set(r.end.setup["north"]), set(r.end.setup["south"])
    ends = [_path_end(r, i) for i in idx]
    lam_max = max([float(c[:, 3].max()) for _, c in ends if c.size] + [1e-300])
    norm = Normalize(0.0, lam_max)
    cmap = plt.get_cmap("autumn_r")
    fig, axs = plt.subplots(1, len(idx), figsize=(5.2 * len(idx) + 1.0, 5.6), squeeze=False, layout="constrained")
    for ax, i, (X, con) in zip(axs[0], idx, ends):
        for k, (x0, y0, dk) in enumerate(fib0):
            for sx in (-Lx, 0.0, Lx):
                cx = x0 + sx
                if -dk / 2 <= cx <= Lx + dk / 2:
                    ax.add_patch(Circle((cx, y0), dk / 2, fill=False, ec="0.6", lw=0.6, ls=":", zorder=4))
                cx = X[k, 0] % Lx + sx
                if cx + dk / 2 < 0 or cx - dk / 2 > Lx:
                    continue
                col = "0.55" if k in south else ("C0" if k in north else "w")
                ax.add_patch(Circle((cx, X[k, 1]), dk / 2, fc=col, ec="k", lw=0.6, alpha=0.9,
                                    hatch="////" if r.end.moved[i, k] and k not in north else None))
        segs, forces = [], []
        for _, p, q, lam in con:
            p, q = int(p), int(q)
            a = np.array([X[p, 0] % Lx, X[p, 1]])
            if q >= 0:
                d = X[q] - X[p]
                d[0] -= Lx * np.round(d[0] / Lx)
                e = a + d
            else:
                e = np.array([a[0], 0.0 if q == -1 else Ly])
            for sx in (-Lx, 0.0, Lx):
                segs.append([a + [sx, 0.0], e + [sx, 0.0]])
                forces.append(lam)
        if segs:
            ax.add_collection(LineCollection(segs, colors=cmap(norm(np.asarray(forces))), linewidths=2.0, zorder=5))
        ax.set_xlim(0, Lx)
        ax.set_ylim(0, Ly)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        gam = float(np.abs(r.steps["gamma"][np.nonzero(np.asarray(r.rate_index) == i)[0][-1]]))
        ax.set_title(f"γ̇ = {r.end.gamma_dot[i]:g} 1/s, γ = {100 * gam:.3g} %: f_move = {r.end.f_move[i]:.2f}, "
                     f"{len(con)} contacts", fontsize=9)
    if any(c.size for _, c in ends):
        sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        fig.colorbar(sm, ax=axs[0].tolist(), label="contact force λ (µN per µm)", fraction=0.03, pad=0.01)
    fig.suptitle("deformed RVE at the path's end (hatched: moved; blue: North, grey: South; dotted: initial "
                 "positions; segments: pairs in contact)", fontsize=10)
    return _save(fig, path)
