"""The process window of a compliant-roller ATP pass: what a speed and a pressure achieve.

For a tape, a shear law (the table law of :mod:`micro`, or a Newtonian one to compare)
and a compliant roller, every (pressure, speed) point is one roller pass
(:mod:`macro.roller`): the tape cross-section squeezed by the contact pressure
(:func:`macro.thin_film.squeeze_under_pressure`) and, when a surface is given, the
intimate contact of its asperities (:mod:`macro.intimate_contact`). The window holds:

* σ_y = τ_y W₀/h₀, the least pressure at which the whole tape yields at entry (the
  global compressive yield stress of the paper's sec. 3.3; 0 for a law without a yield
  stress). The tape spreads only where the contact pressure exceeds it: under a
  uniform footprint when p̄ > σ_y, under a Hertzian one when its peak 4p̄/π does, i.e.
  p̄ > πσ_y/4 (``flow_threshold``, in mean pressure).
* Points whose pressure the roller's Hertz footprint cannot carry (a/R > 0.5, see
  :mod:`macro.roller`) are NaN, and ``valid`` is False there.
* the thickness reduction 1 − h/h₀ and the spreading W/W₀ − 1 at the end of the pass,
  the peak wall shear rate, the degree of intimate contact reached, and whether D_ic
  reached 1;
* per speed, the least pressure that brings D_ic to 1 (:func:`required_pressure`).

Units: SI (m, m/s, Pa, s, 1/s).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from micro.checks import positive_array, whole_number
from micro.io import read_h5_record, write_h5_record
from micro.progress import progress as bar_over
from micro.resources import check_memory

from ._util import log_bisect
from .intimate_contact import CONTACT_STEP_BYTES, CantorSurface, RectangularSurface, _search_passes, intimate_contact
from .laws import LawError, ShearLaw
from .roller import CompliantRoller, Tape, roller_pass
from .thin_film import STEP_BYTES, FlowCurve, _bar, flow_curve, squeeze_under_pressure

__all__ = ["ProcessWindow", "process_window", "required_pressure", "pass_at", "window_bytes", "POINT_BYTES"]

log = logging.getLogger(__name__)

_FIELDS = ("valid", "thickness_reduction", "spreading", "D_ic", "full_contact", "peak_rate", "flows",
           "time_under_roller", "contact_length")
_UNITS = {"valid": "bool", "speeds": "m/s", "pressures": "Pa", "thickness_reduction": "1", "spreading": "1", "D_ic": "1",
          "full_contact": "bool", "peak_rate": "1/s", "flows": "bool", "time_under_roller": "s",
          "contact_length": "m", "required_pressure": "Pa"}


@dataclass
class ProcessWindow:
    """A grid of roller passes: ``pressures`` (n_p,) × ``speeds`` (n_U,).

    Attributes (arrays of shape (n_p, n_U) unless said):
        speeds (m/s), pressures (mean contact pressure, Pa);
        sigma_y: τ_y W₀/h₀ (Pa), the least pressure at which the tape yields at entry;
        flow_threshold: the least mean pressure p̄ (Pa) at which it yields somewhere in
            the footprint (σ_y uniform, πσ_y/4 Hertzian);
        valid: the roller can carry the point's pressure (NaN elsewhere);
        thickness_reduction: 1 − h_end/h₀; spreading: W_end/W₀ − 1;
        D_ic: degree of intimate contact at the end of the pass (NaN-free; 0 when no
            surface was given), full_contact: D_ic reached 1;
        peak_rate: the largest wall shear rate during the pass (1/s); flows: the tape
            spread at all; time_under_roller (s), contact_length (m);
        required_pressure (n_U,): the least pressure for D_ic = 1 at each speed (Pa;
            inf where none up to the bracket's top), or None when not asked for;
        params: tape, roller, law, surface, grid; wall_s: run time (s).
    """

    speeds: np.ndarray
    pressures: np.ndarray
    sigma_y: float
    flow_threshold: float
    valid: np.ndarray
    thickness_reduction: np.ndarray
    spreading: np.ndarray
    D_ic: np.ndarray
    full_contact: np.ndarray
    peak_rate: np.ndarray
    flows: np.ndarray
    time_under_roller: np.ndarray
    contact_length: np.ndarray
    required_pressure: np.ndarray | None = None
    params: dict = field(default_factory=dict)
    wall_s: float = 0.0

    def save(self, path) -> Path:
        """HDF5 (atomic), readable with h5py alone."""
        arrays = {k: np.asarray(getattr(self, k), dtype=float) for k in ("speeds", "pressures") + _FIELDS}
        if self.required_pressure is not None:
            arrays["required_pressure"] = np.asarray(self.required_pressure, dtype=float)
        write_h5_record(path, "process_window", arrays=arrays, units={k: _UNITS[k] for k in arrays},
                        meta={"params": self.params}, attrs={"sigma_y_Pa": self.sigma_y, "wall_s": self.wall_s,
                                                             "flow_threshold_Pa": self.flow_threshold})
        return Path(path)

    @classmethod
    def load(cls, path) -> "ProcessWindow":
        """A window written by :meth:`save`."""
        names = ("speeds", "pressures") + _FIELDS
        attrs = ("sigma_y_Pa", "wall_s", "flow_threshold_Pa")
        try:
            rec = read_h5_record(path, "process_window", arrays=names + ("required_pressure",), meta=("params",),
                                 attrs=attrs)
        except KeyError:
            rec = read_h5_record(path, "process_window", arrays=names, meta=("params",), attrs=attrs)
        kw = {k: rec[k] for k in names}
        for k in ("full_contact", "flows", "valid"):
            kw[k] = kw[k].astype(bool)
        return cls(**kw, sigma_y=float(rec["sigma_y_Pa"]), flow_threshold=float(rec["flow_threshold_Pa"]),
                   required_pressure=rec.get("required_pressure"), params=rec["params"], wall_s=float(rec["wall_s"]))


def _roller(p, roller_kw):
    return CompliantRoller(pressure=float(p), **roller_kw)


# bytes a point of the window holds: its fields (8 bytes each) and, while the boolean
# fields are made, one float copy and the bool
POINT_BYTES = 8 * len(_FIELDS) + 8 + 1


def window_bytes(n_points: int, n_steps: int, surface: bool) -> int:
    """The bytes (lower bound) of a window of ``n_points`` points: the grid's fields and
    one pass's histories (:data:`~macro.thin_film.STEP_BYTES`, and
    :data:`~macro.intimate_contact.CONTACT_STEP_BYTES` with a surface, a step)."""
    return n_points * POINT_BYTES + (n_steps + 1) * (STEP_BYTES + (CONTACT_STEP_BYTES if surface else 0))


def pass_at(law: ShearLaw, tape: Tape, pressure: float, speed: float, *, surface=None, roller_kw: dict | None = None,
            n_steps: int = 40, curve: FlowCurve | None = None, progress: bool = True) -> dict:
    """One compliant-roller pass at mean pressure ``pressure`` (Pa) and speed ``speed``
    (m/s): the squeeze history and, with a ``surface``, the contact history (a bar each
    when they are slow, with ``progress``)."""
    curve = flow_curve(law, curve)
    rp = roller_pass(_roller(pressure, roller_kw or {}), tape, speed)
    sq = squeeze_under_pressure(law, tape.thickness, tape.half_width, rp.pressure, rp.t_end, n_steps=n_steps,
                                curve=curve, progress=progress)
    ic = (intimate_contact(law, surface, rp.pressure, rp.t_end, n_steps=n_steps, curve=curve, progress=progress)
          if surface else None)
    return {"pass": rp, "squeeze": sq, "contact": ic}


def process_window(law: ShearLaw, tape: Tape, speeds, pressures, *,
                   surface: RectangularSurface | CantorSurface | None = None, roller_kw: dict | None = None,
                   n_steps: int = 40, find_required: bool = False, p_max: float | None = None,
                   curve: FlowCurve | None = None, progress: bool = True) -> ProcessWindow:
    """The window over ``pressures`` (Pa) × ``speeds`` (m/s) for ``tape`` under a
    compliant roller (``roller_kw``: radius, modulus, contact_length, profile of
    :class:`~macro.roller.CompliantRoller`), each pass on ``n_steps`` output steps.
    With ``find_required`` (and a surface), also the least pressure for D_ic = 1 at
    each speed, searched up to ``p_max`` (Pa; see :func:`required_pressure`).
    ``curve``: the law's :class:`~macro.thin_film.FlowCurve` if the caller built it
    already (it depends on the law alone), else built here; every pass shares it.

    A window whose arrays cannot fit in memory (:func:`window_bytes`) is refused
    (LawError, with the GB it needs) before anything is computed. ``progress``: a bar
    over the points, and one over the speeds of the pressure search
    (:mod:`micro.progress`)."""
    t0 = time.perf_counter()
    speeds = positive_array("the speeds", speeds, "m/s", error=LawError)
    pressures = positive_array("the pressures", pressures, "Pa", error=LawError)
    for name, a in (("speeds", speeds), ("pressures", pressures)):
        if a.ndim != 1:
            raise LawError(f"the {name} must be a 1-D array, got one of shape {a.shape}")
    if find_required and surface is None:
        raise LawError("the pressure needed for full intimate contact needs a surface (RectangularSurface or "
                       "CantorSurface)")
    n_steps = whole_number("n_steps", n_steps, error=LawError)
    shape = (pressures.size, speeds.size)
    n_points = shape[0] * shape[1]
    check_memory(f"a process window of {shape[0]} pressures × {shape[1]} speeds = {n_points} points with "
                 f"n_steps = {n_steps}", window_bytes(n_points, n_steps, surface is not None), error=LawError)
    roller_kw = dict(roller_kw or {})
    curve = flow_curve(law, curve)
    out = {k: np.zeros(shape) for k in _FIELDS}
    h0, W0 = tape.thickness, tape.half_width
    p_ok = CompliantRoller(pressure=1.0, **roller_kw).max_pressure
    with _bar(n_points, "process window", progress, "point") as bar:
        for i, p in enumerate(pressures):
            if p > p_ok:  # beyond the roller's Hertz footprint
                for k in _FIELDS:
                    out[k][i, :] = np.nan
                out["valid"][i, :] = 0.0
                bar.update(shape[1])
                continue
            for j, U in enumerate(speeds):
                out["valid"][i, j] = 1.0
                r = pass_at(law, tape, p, U, surface=surface, roller_kw=roller_kw, n_steps=n_steps, curve=curve,
                            progress=progress)
                sq, ic, rp = r["squeeze"], r["contact"], r["pass"]
                out["thickness_reduction"][i, j] = 1.0 - sq.h[-1] / h0
                out["spreading"][i, j] = sq.W[-1] / W0 - 1.0
                out["peak_rate"][i, j] = float(np.max(sq.gamma_dot_max))
                out["flows"][i, j] = bool(np.any(sq.flowing))
                out["time_under_roller"][i, j] = rp.t_end
                out["contact_length"][i, j] = rp.contact_length
                if ic is not None:
                    out["D_ic"][i, j] = ic.final
                    out["full_contact"][i, j] = ic.t_full is not None
                bar.update()
    req = None
    if find_required:
        req = np.array([required_pressure(law, tape, surface, U, roller_kw=roller_kw, n_steps=n_steps, p_max=p_max,
                                          curve=curve, progress=progress)
                        for U in bar_over(speeds, desc="pressure for full contact", enable=progress, unit="speed")])
    for k in ("full_contact", "flows", "valid"):
        out[k] = np.nan_to_num(out[k], nan=0.0).astype(bool)
    params = {"tape": {"thickness_m": h0, "width_m": tape.width}, "roller": {"kind": "compliant", **roller_kw},
              "law": law.describe(), "surface": surface.describe() if surface else None, "n_steps": int(n_steps),
              "max_pressure_Pa": p_ok}
    sigma_y = law.tau_y * W0 / h0
    hertz = roller_kw.get("profile", "uniform") == "hertz"
    win = ProcessWindow(speeds=speeds, pressures=pressures, sigma_y=sigma_y,
                        flow_threshold=sigma_y * (math.pi / 4 if hertz else 1.0), required_pressure=req,
                        params=params, wall_s=time.perf_counter() - t0, **out)
    log.info("process window %d x %d in %.2f s", *shape, win.wall_s)
    return win


def required_pressure(law: ShearLaw, tape: Tape, surface, speed: float, *, roller_kw: dict | None = None,
                      n_steps: int = 40, p_min: float = 1e3, p_max: float | None = None, rtol: float = 1e-3,
                      curve: FlowCurve | None = None, progress: bool = True) -> float:
    """The least mean roller pressure (Pa) at which D_ic reaches 1 within one pass at
    ``speed`` (m/s): bisection in log p between ``p_min`` and ``p_max`` to ``rtol``
    (D_ic at the end of a pass grows with the pressure). ``p_max`` defaults to 100 MPa
    for a given footprint, and for a Hertz footprint to the largest pressure the roller
    accepts (:attr:`~macro.roller.CompliantRoller.max_pressure`, a/R = 0.5). inf if even
    ``p_max`` does not reach full contact; ``p_min`` if that already does (an upper
    bound, then: the least pressure is at most ``p_min``). ``progress``: a bar over the
    passes of the search (:mod:`micro.progress`)."""
    curve = flow_curve(law, curve)
    roller_kw = dict(roller_kw or {})
    if p_max is None:
        probe = CompliantRoller(pressure=1.0, **roller_kw)
        p_max = 1e8 if probe.contact_length is not None else probe.max_pressure
    if not (math.isfinite(p_min) and math.isfinite(p_max) and 0 < p_min < p_max):
        raise LawError(f"the pressure bracket needs 0 < p_min < p_max, got p_min = {p_min!r}, p_max = {p_max!r} Pa")

    with _bar(_search_passes(p_min, p_max, rtol), f"pressure for full contact at {speed:g} m/s", progress,
              "pass") as bar:
        def full(p):
            rp = roller_pass(_roller(p, roller_kw), tape, speed)
            ic = intimate_contact(law, surface, rp.pressure, rp.t_end, n_steps=n_steps, curve=curve,
                                  progress=progress)
            bar.update()
            return ic.t_full is not None

        if not full(p_max):
            return math.inf
        if full(p_min):
            return p_min
        return log_bisect(full, p_min, p_max, rtol)[1]
