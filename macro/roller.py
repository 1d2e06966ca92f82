"""The ATP roller: contact length, time under the roller, and the history it imposes.

A point of the tape travels under the roller at the placement speed U (m/s). While it
is in the contact it is squeezed, and the squeeze models (:mod:`macro.thin_film`, the
FE cross-section, the intimate-contact model) take the history as a function of the
time t since it entered the contact:

* **Compliant roller** (a silicone roller, the ATP default). It wraps round the tape
  and presses with a contact pressure p(t) (Pa) on the whole current width: the
  squeeze is pressure-driven (:func:`macro.thin_film.squeeze_under_pressure`). The
  footprint is a strip of length L_c = 2a in the direction of travel, either given
  (measured) or from the Hertz line contact of a cylinder on a flat rigid substrate,
  with the roller's plane-strain modulus E* = E/(1 − ν²):

      a = 8 R p̄ / (π E*)    (from p̄ = π E* a/(8R), the mean of the Hertz profile),

  the force per unit roller length being F′ = 2 a p̄. The pressure is uniform over the
  footprint or Hertzian, p(x) = (4p̄/π)(1 − x²/a²)^{1/2}; both have the mean p̄. The
  line contact needs a ≪ R: a footprint with a/R > 0.5 is refused, and a pass records
  a/R (``params['a_over_R']``) and whether it is at most 0.2 (``params['hertz_fair']``).
* **Rigid roller** (a metal roller set to a gap). The gap at a distance x before the nip
  is the circle h(x) = h_min + R − (R² − x²)^{1/2}; the tape is touched where
  h(x) = h₀, at x₀ = −(R² − (R − (h₀ − h_min))²)^{1/2}, and is squeezed until the nip
  (x = 0), where the gap starts to open and the walls can no longer push. The squeeze
  is gap-driven (:func:`macro.thin_film.squeeze_under_gap`), with the exact rate
  dh/dt = U x/(R² − x²)^{1/2}.

The time under the roller is t_c = L/U for the squeezed length L (2a, or |x₀|).

Units: SI throughout (m, m/s, Pa, s; forces per unit length in N/m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._util import positive as _pos
from .laws import LawError

__all__ = ["Tape", "CompliantRoller", "RigidRoller", "RollerPass", "roller_pass", "HERTZ_MAX_RATIO",
           "HERTZ_GOOD_RATIO"]

HERTZ_MAX_RATIO = 0.5  # a/R beyond which a Hertz footprint is refused
HERTZ_GOOD_RATIO = 0.2  # a/R up to which the line contact is a fair approximation


@dataclass(frozen=True)
class Tape:
    """The tape as placed: thickness h₀ (m, ≈ 0.14 mm) and width 2W₀ (m, e.g. 6.35 or
    12.7 mm). ``half_width`` is W₀."""

    thickness: float = 0.14e-3
    width: float = 6.35e-3

    def __post_init__(self):
        _pos("the tape thickness", self.thickness, "m")
        _pos("the tape width", self.width, "m")

    @property
    def half_width(self) -> float:
        return 0.5 * self.width


@dataclass(frozen=True)
class CompliantRoller:
    """A compliant (silicone) roller pressing with a mean contact pressure ``pressure``
    (Pa, ≈ 180 kPa) — or a force per unit roller length ``force`` (N/m) instead —
    over a footprint of length ``contact_length`` (m) if given, else from Hertz with
    the roller radius ``radius`` (m) and plane-strain modulus ``modulus`` (Pa,
    E/(1 − ν²); silicone rubber of E ≈ 3 MPa, ν ≈ 0.49 gives ≈ 4 MPa). ``profile`` is
    "uniform" or "hertz"."""

    pressure: float | None = 180e3
    radius: float = 0.03
    modulus: float = 4e6
    contact_length: float | None = None
    force: float | None = None
    profile: str = "uniform"

    def __post_init__(self):
        if (self.pressure is None) == (self.force is None):
            raise LawError("give the compliant roller either a mean pressure (Pa) or a force per unit length (N/m), "
                           "not both")
        if self.pressure is not None:
            _pos("the roller pressure", self.pressure, "Pa")
        if self.force is not None:
            _pos("the roller force per unit length", self.force, "N/m")
        _pos("the roller radius", self.radius, "m")
        _pos("the roller modulus", self.modulus, "Pa")
        if self.contact_length is not None:
            _pos("the contact length", self.contact_length, "m")
        if self.profile not in ("uniform", "hertz"):
            raise LawError(f"the pressure profile must be 'uniform' or 'hertz', got {self.profile!r}")

    @property
    def half_contact(self) -> float:
        """a (m): half the footprint length."""
        if self.contact_length is not None:
            return 0.5 * self.contact_length
        if self.pressure is not None:
            return 8.0 * self.radius * self.pressure / (math.pi * self.modulus)
        # F′ = π E* a²/(4R)
        return math.sqrt(4.0 * self.radius * self.force / (math.pi * self.modulus))

    @property
    def max_pressure(self) -> float:
        """The largest mean pressure (Pa) for which a Hertz footprint is accepted
        (a/R = HERTZ_MAX_RATIO: p̄ = HERTZ_MAX_RATIO·πE*/8); inf for a given footprint."""
        return math.inf if self.contact_length is not None else HERTZ_MAX_RATIO * math.pi * self.modulus / 8.0

    @property
    def mean_pressure(self) -> float:
        """p̄ (Pa)."""
        return self.pressure if self.pressure is not None else self.force / (2.0 * self.half_contact)


@dataclass(frozen=True)
class RigidRoller:
    """A rigid roller of radius ``radius`` (m) set to the minimum gap ``gap`` (m)
    above the substrate."""

    gap: float
    radius: float = 0.03

    def __post_init__(self):
        _pos("the roller gap", self.gap, "m")
        _pos("the roller radius", self.radius, "m")


@dataclass(frozen=True)
class RollerPass:
    """What a point of the tape sees under the roller, t ∈ [0, t_end] (s) from entry.

    Attributes:
        kind: "pressure" (compliant) or "gap" (rigid).
        speed: U (m/s). contact_length: the squeezed length L (m). t_end: L/U (s).
        mean_pressure: p̄ (Pa, compliant) or None; force_per_length: F′ (N/m,
        compliant) or None; gap_min: h_min (m, rigid) or None.
        params: what built it, for provenance.
    """

    kind: str
    speed: float
    contact_length: float
    t_end: float
    tape: Tape
    mean_pressure: float | None = None
    force_per_length: float | None = None
    gap_min: float | None = None
    profile: str = "uniform"
    radius: float = 0.0
    params: dict = field(default_factory=dict)

    def pressure(self, t) -> np.ndarray | float:
        """Contact pressure p(t) (Pa) on the tape, 0 outside the contact."""
        if self.kind != "pressure":
            raise LawError("a rigid roller prescribes the gap, not the pressure: use gap(t)")
        if isinstance(t, (float, int)):  # the squeeze integrators' scalar calls, without numpy
            if not 0.0 <= t <= self.t_end:
                return 0.0
            if self.profile == "uniform":
                return self.mean_pressure
            xi = min(max(2.0 * t / self.t_end - 1.0, -1.0), 1.0)
            return 4.0 * self.mean_pressure / math.pi * math.sqrt(1.0 - xi * xi)
        t = np.asarray(t, dtype=float)
        inside = (t >= 0) & (t <= self.t_end)
        if self.profile == "uniform":
            p = np.where(inside, self.mean_pressure, 0.0)
        else:
            xi = np.clip(2.0 * t / self.t_end - 1.0, -1.0, 1.0)  # x/a from −1 to 1
            p = np.where(inside, 4.0 * self.mean_pressure / math.pi * np.sqrt(1.0 - xi**2), 0.0)
        return float(p) if p.ndim == 0 else p

    def _x(self, t):
        """Distance before the nip (m, ≤ 0): exactly 0 from t_end on, not a round-off."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.t_end)
        return np.minimum(self.speed * (t - self.t_end), 0.0)

    def gap(self, t) -> np.ndarray | float:
        """The gap h(t) (m) under a rigid roller: h₀ at entry, h_min at the nip."""
        if self.kind != "gap":
            raise LawError("a compliant roller prescribes the pressure, not the gap: use pressure(t)")
        R = self.radius
        x = self._x(t)
        h = self.gap_min + R - np.sqrt(R**2 - x**2)
        return float(h) if h.ndim == 0 else h

    def gap_rate(self, t) -> np.ndarray | float:
        """dh/dt (m/s, ≤ 0) under a rigid roller: U x/(R² − x²)^{1/2}."""
        if self.kind != "gap":
            raise LawError("a compliant roller prescribes the pressure, not the gap")
        R = self.radius
        x = self._x(t)
        r = self.speed * x / np.sqrt(R**2 - x**2)
        return float(r) if r.ndim == 0 else r

    def times(self, n: int) -> np.ndarray:
        """n + 1 equally spaced instants over the pass (s)."""
        return np.linspace(0.0, self.t_end, int(n) + 1)


def roller_pass(roller: CompliantRoller | RigidRoller, tape: Tape, speed: float) -> RollerPass:
    """The squeeze history a point of ``tape`` sees under ``roller`` at the placement
    speed ``speed`` (m/s)."""
    U = _pos("the placement speed", speed, "m/s")
    if isinstance(roller, CompliantRoller):
        a = roller.half_contact
        ratio = None if roller.contact_length is not None else a / roller.radius
        if ratio is not None and ratio > HERTZ_MAX_RATIO:
            raise LawError(f"the Hertz footprint half-length {a:g} m is {ratio:.2f} of the roller radius "
                           f"{roller.radius:g} m (more than {HERTZ_MAX_RATIO}): the line contact does not hold; "
                           f"lower the pressure below {roller.max_pressure:g} Pa, give a stiffer roller, or give "
                           "contact_length")
        pbar = roller.mean_pressure
        return RollerPass(kind="pressure", speed=U, contact_length=2 * a, t_end=2 * a / U, tape=tape,
                          mean_pressure=pbar, force_per_length=2 * a * pbar, profile=roller.profile,
                          radius=roller.radius,
                          params={"roller": "compliant", "pressure_Pa": pbar, "radius_m": roller.radius,
                                  "modulus_Pa": roller.modulus, "contact_length_m": 2 * a,
                                  "profile": roller.profile, "speed_m_per_s": U, "a_over_R": ratio,
                                  "hertz_fair": ratio is None or ratio <= HERTZ_GOOD_RATIO,
                                  "tape_thickness_m": tape.thickness, "tape_width_m": tape.width})
    if isinstance(roller, RigidRoller):
        R, h0, hm = roller.radius, tape.thickness, roller.gap
        if hm >= h0:
            raise LawError(f"the roller gap {hm:g} m is not below the tape thickness {h0:g} m: the roller does "
                           "not touch the tape")
        d = h0 - hm
        L = math.sqrt(R**2 - (R - d) ** 2)
        return RollerPass(kind="gap", speed=U, contact_length=L, t_end=L / U, tape=tape, gap_min=hm, radius=R,
                          params={"roller": "rigid", "gap_m": hm, "radius_m": R, "contact_length_m": L,
                                  "speed_m_per_s": U, "tape_thickness_m": h0, "tape_width_m": tape.width})
    raise LawError(f"unknown roller {roller!r}: a CompliantRoller or a RigidRoller")
