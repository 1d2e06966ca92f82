"""The paper's targets and the judging of a value against them (Deignan, Figiel &
McCarthy 2018).

* :data:`PAPER`: the paper's figures, each a :class:`Target`: its wording, its value and
  its band, and the page of our docs that explains where we differ. The bands are the
  paper's wording made numbers (:data:`BAND_RULES`): "≈ x" is x/1.25 … 1.25 x, a bound
  is the bound.
* :func:`judge`: the cells paper | band | deviation | judged of one of our values (the
  deviation ours/paper − 1, "in band" or "**outside**" with the link to the page).
* :data:`PAPER_SETUP` and :func:`departures`: the paper's set-up (sec. 2.2, 2.3) and
  where a scene departs from it (its bands then for orientation only).

Units: each target's own (SI: Pa, Pa·s, 1/s; fractions and the two-fibre force ratio
F_x/(μ_f F_N) dimensionless). :mod:`macro.report` sets the judged rows into the report.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["APPROX", "BAND_RULES", "JUDGED_HEAD", "PAPER", "PAPER_SETUP", "Target", "band_text", "departures",
           "deviation", "finite", "judge", "link"]

#: How the paper's wording becomes a band (stated at the foot of every report).
BAND_RULES = ("Bands: the paper's wording made a number. \"≈ x\" (a value read off a figure or stated "
              "approximately) is x/1.25 … 1.25 x, cut to [0, 1] for fractions; a bound (\"≤ x\", \"> x\") is the "
              "bound; \"1 (every fibre)\" is exactly 1. Deviation: ours/paper − 1. Outside the band is not wrong by "
              "itself: the linked page says why we differ.")

APPROX = 1.25  # "≈ x": x/1.25 … 1.25 x


@dataclass(frozen=True)
class Target:
    """One of the paper's figures: ``wording`` (the paper's words), ``ref`` (its value,
    the deviation is measured against it), the band ``lo`` … ``hi`` (same unit) and
    ``doc`` (the page, from the repository root, that explains a deviation). A
    ``bound`` (e.g. "> 1000") has no central value: the deviation is shown only
    outside it, against the bound it crosses."""

    wording: str
    ref: float
    lo: float
    hi: float
    doc: str
    bound: bool = False

    def inside(self, v: float) -> bool:
        """True if ``v`` (the target's unit) is in the band, to a relative 1e-12."""
        return bool(self.lo * (1 - 1e-12) <= v <= self.hi * (1 + 1e-12))


def _approx(x: float, doc: str, wording: str | None = None, fraction: bool = False) -> Target:
    """The target "≈ x": the band x/APPROX … x·APPROX, cut to [0, 1] for a fraction."""
    lo, hi = x / APPROX, x * APPROX
    if fraction:
        lo, hi = max(lo, 0.0), min(hi, 1.0)
    return Target(wording or f"≈ {x:g}", x, lo, hi, doc)


# The docs that explain where we differ (headings in the repository's docs/).
DOC_RVE = "docs/rve.md#where-we-differ-from-the-paper-and-why"
DOC_RVE_RESULTS = "docs/results/rve.md#against-the-paper-seed-0-unless-stated-quasi-steady-springs"
DOC_TWO_FIBRE = "docs/two_fibre.md#where-we-differ-from-the-paper-and-why"
DOC_TWO_FIBRE_RESULTS = "docs/results/two_fibre.md#against-the-paper-sec-31-fig-6-7"
DOC_MELT_RESULTS = "docs/results/melt.md#fig-3-figures-fe-single-element-tests-against-the-paper"
DOC_MELT_DATA = "docs/melt.md#the-shipped-peek-380-c-data-are-a-reconstruction"
DOC_SIGMA_Y = "docs/macro.md#a-first-number-for-the-process"
DOC_WINDOW = "docs/macro.md#the-process-window-macroprocess_windowpy"
DOC_SURFACE = "docs/macro.md#intimate-contact-macrointimate_contactpy"
DOC_FE = "docs/results/fe_squeeze.md"

# The paper's figures (Deignan, Figiel & McCarthy 2018; PAPER-TARGETS.md of the reference folder).
PAPER = {
    "two_fibre_F_x_ratio": {
        0.001: _approx(1.0, DOC_TWO_FIBRE_RESULTS, "≈ 1 (virtually friction-only)"),
        0.01: _approx(1.0, DOC_TWO_FIBRE_RESULTS, "≈ 1 (virtually friction-only)"),
        0.1: _approx(2.0, DOC_TWO_FIBRE_RESULTS, "≈ 2 (about double)"),
        1000.0: Target("> 1000 (over three orders of magnitude)", 1000.0, 1000.0, math.inf, DOC_TWO_FIBRE,
                       bound=True),
    },
    "two_fibre_no_polymer": Target("1 (friction only: F_x = μ_f F_N)", 1.0, 0.99, 1.01, DOC_TWO_FIBRE_RESULTS),
    "f_move": {
        0.001: Target("≤ 0.25 (below 0.01 1/s)", 0.25, 0.0, 0.25, DOC_RVE, bound=True),
        0.01: _approx(0.25, DOC_RVE, "≈ 0.25 (≤ 0.25 below)", fraction=True),
        0.5: _approx(0.63, DOC_RVE, "≈ 0.63", fraction=True),
        4.0: _approx(0.955, DOC_RVE, "≈ 0.955 (42 of 44, by 2-4 1/s)", fraction=True),
        100.0: Target("1 (every fibre)", 1.0, 1.0, 1.0, DOC_RVE),
    },
    "R_f": {
        0.5: _approx(1.0, DOC_RVE, "≈ 1"),
        100.0: _approx(0.025, DOC_RVE, "≈ 0.025"),
    },
    "tau_at_100": _approx(5e5, DOC_RVE, "≈ 5·10⁵ Pa"),
    "eta_ratio": _approx(10.0, DOC_RVE, "≈ 10 (an order of magnitude above the melt, 4-100 1/s)"),
    "rate_y_max": _approx(4.0, DOC_RVE, "≈ 4 1/s (f_move reaches 0.955 at γ̇₃)"),
    "sigma_y": _approx(225e3, DOC_SIGMA_Y, "≈ 225 kPa seen in compression tests (width not stated)"),
    "rates_under_roller": _approx(2500.0, DOC_WINDOW, "up to ≈ 2500 1/s (the paper's ref. [27])"),
    "melt_plateau": _approx(421.0, DOC_MELT_RESULTS, "≈ 421 Pa·s"),
    "melt_newtonian_limit": _approx(10.0, DOC_MELT_RESULTS, "≈ 10 1/s"),
    "melt_extensional": _approx(1672.0, DOC_MELT_RESULTS, "≈ 1672 Pa·s"),
    "melt_trouton": Target("3.97 (theory 4)", 4.0, 3.97, 4.03, DOC_MELT_RESULTS),
}

# The paper's set-up (sec. 2.2, 2.3): where a scene departs from it, its bands are for orientation only.
PAPER_SETUP = {"two_fibre": {"F_N": 0.2, "mu_f": 0.05, "d_cl": 0.01, "polymer": True},
               "rve": {"springs": True, "F_s": 0.01, "loading": "platens"}}


def departures(sc, section: str) -> list[str]:
    """The scene's values that differ from the paper's set-up, as "key = value"."""
    if not sc.has(section):
        return []
    c = sc[section]
    out = []
    for k, v in PAPER_SETUP[section].items():
        if k == "polymer":
            continue
        ours = c.get(k)
        if ours is None or (ours != v if isinstance(v, (bool, str)) else not math.isclose(float(ours), v)):
            out.append(f"{k} = {ours!r}")
    return out


# --- judging ------------------------------------------------------------------------------------

def finite(v) -> bool:
    """True if ``v`` is a number (not None, not a string) and finite."""
    return v is not None and isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(float(v))


def _docs_root() -> Path | None:
    """The repository's docs/ folder when the package runs from a checkout (editable
    install), else None: the links are then given as paths in the cfpeek source."""
    d = Path(__file__).resolve().parents[1] / "docs"
    return d if d.is_dir() else None


def link(doc: str, out: Path, text: str = "why") -> str:
    """A Markdown link to ``doc`` (repository path with an optional #anchor), relative to
    the report's folder when the docs are at hand, else the repository path as text."""
    page, _, anchor = doc.partition("#")
    root = _docs_root()
    if root is not None and (root.parent / page).is_file():
        rel = os.path.relpath(root.parent / page, Path(out).resolve())
        return f"[{text}: {page}]({rel}{'#' + anchor if anchor else ''})"
    return f"{text}: `{page}`" + (f" (section `#{anchor}`)" if anchor else "") + " in the cfpeek source"


JUDGED_HEAD = ["| quantity | ours | paper | band | deviation | judged |", "|---|---|---|---|---|---|"]


def judge(target: Target, v, out: Path, paper_text: str | None = None, scale: float = 1.0) -> list[str]:
    """The cells paper | band | deviation | judged for our value ``v`` (in the target's
    unit; the band is shown divided by ``scale``, e.g. 1e3 for kPa)."""
    t = target
    band = band_text(t, scale)
    if not finite(v):
        return [paper_text or t.wording, band, "–", "not computed"]
    v = float(v)
    ref = (t.lo if v < t.lo else t.hi) if t.bound else t.ref
    dev = deviation(v, ref)
    if t.inside(v):
        return [paper_text or t.wording, band, "–" if t.bound else dev, "in band"]
    return [paper_text or t.wording, band, dev, f"**outside** ({link(t.doc, out)})"]


def deviation(v: float, ref: float) -> str:
    """ours/paper − 1 as a signed percentage (to 0.1 % below 10 %), "0 %" within
    0.05 %, "–" without a finite reference; ``v`` and ``ref`` in the same unit."""
    if not ref or not math.isfinite(ref):
        return "–"
    d = 100 * (v / ref - 1)
    if abs(d) < 0.05:
        return "0 %"
    return f"{d:+.1f} %" if abs(d) < 10 else f"{d:+.0f} %"


def _num(x: float) -> str:
    """x to 3 significant figures, without an exponent between 10⁻³ and 10⁵."""
    s = f"{x:.3g}"
    if "e" in s and 1e-3 <= abs(x) < 1e5:
        s = f"{float(s):.0f}" if abs(x) >= 1 else f"{float(s):.6f}".rstrip("0")
    return s


def band_text(t: Target, scale: float = 1.0) -> str:
    """The band of ``t`` as text ("lo … hi", "> lo", or the one value), in the target's
    unit divided by ``scale``."""

    def g(x):
        return _num(x / scale)

    if t.hi == math.inf:
        return f"> {g(t.lo)}"
    if t.lo == t.hi:
        return g(t.lo)
    return f"{g(t.lo)} … {g(t.hi)}"
