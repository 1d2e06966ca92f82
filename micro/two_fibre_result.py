"""The record of a two-fibre sweep (paper sec. 3.1, Fig. 6, 7): :class:`TwoFibreResult`,
one entry per rate, its HDF5 file, and the checks a result must pass before it is used
(a cache entry, a file read back).

The quantities and their signs are those of :mod:`micro.two_fibre`, which makes them:
the rate γ̇ (1/s), fibre 2's speed v_s and separation rate (µm/s), the forces (µN per µm
of fibre), the gap d at alignment (µm) and η_TwoFibre (Pa·s). Importing this module is
light (numpy only; h5py when a file is read or written).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .errors import DataError
from .io import read_h5_record, write_h5_record
from .rates import same_rate
from .two_fibre_setup import TwoFibreSetup

__all__ = ["TwoFibreResult"]


@dataclass
class TwoFibreResult:
    """Two-fibre sweep: one entry per rate (:mod:`micro.two_fibre` gives the signs).

    Arrays: ``gamma_dot`` (1/s), ``v_s`` (µm/s), forces (µN per µm), ``d`` (µm, surface
    gap at alignment), ``separation_rate`` (µm/s, > 0 when the melt lifts fibre 2),
    ``eta`` (η_TwoFibre, Pa·s), ``in_contact`` (bool).
    """

    setup: TwoFibreSetup
    law: dict | None
    analysis: str
    gamma_dot: np.ndarray
    v_s: np.ndarray
    F_x: np.ndarray
    F_x_FM: np.ndarray
    F_x_FF: np.ndarray
    F_y_FM: np.ndarray
    F_y_FF: np.ndarray
    F_N_check: np.ndarray
    d: np.ndarray
    separation_rate: np.ndarray
    in_contact: np.ndarray
    eta: np.ndarray
    mesh: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    wall_s: float = 0.0

    ARRAYS = ("gamma_dot", "v_s", "F_x", "F_x_FM", "F_x_FF", "F_y_FM", "F_y_FF", "F_N_check", "d",
              "separation_rate", "in_contact", "eta")
    UNITS = {"gamma_dot": "1/s", "v_s": "um/s", "F_x": "uN/um", "F_x_FM": "uN/um", "F_x_FF": "uN/um",
             "F_y_FM": "uN/um", "F_y_FF": "uN/um", "F_N_check": "uN/um", "d": "um", "separation_rate": "um/s",
             "in_contact": "bool", "eta": "Pa s"}

    @property
    def friction_only_force(self) -> float:
        """F_x without polymer: μ_f F_N (or F_s), µN per µm."""
        return self.setup.F_s

    def at(self, rate: float) -> dict:
        """Every quantity at the rate closest to ``rate`` (1/s)."""
        i = int(np.argmin(np.abs(np.log(self.gamma_dot / rate))))
        return {k: getattr(self, k)[i].item() for k in self.ARRAYS}

    def save(self, path) -> None:
        """Write to HDF5 (atomically): one dataset per quantity with its unit, the
        setup, law, mesh and provenance as JSON attributes, the content digest.

        Raises:
            micro.io.WriteError: the file cannot be written (a full disk, a read-only
                folder), naming it.
        """
        write_h5_record(path, "cfpeek.two_fibre", arrays={k: getattr(self, k) for k in self.ARRAYS}, units=self.UNITS,
                        meta={"setup": asdict(self.setup), "law": self.law, "mesh": self.mesh,
                              "provenance": self.provenance},
                        attrs={"analysis": self.analysis, "wall_s": self.wall_s})

    @classmethod
    def load(cls, path, *, require_digest: bool = False) -> "TwoFibreResult":
        """Read a file written by :meth:`save` (h5py and numpy only), checked: its
        content digest (``require_digest``: there must be one, as in a cache entry)
        and :meth:`problem`.

        Raises:
            FileNotFoundError: no such file.
            micro.errors.DataError: not a two-fibre record, changed after it was
                written, or implausible values (naming the file and the quantity).
        """
        try:
            d = read_h5_record(path, "cfpeek.two_fibre", arrays=cls.ARRAYS,
                               meta=("setup", "law", "mesh", "provenance"), attrs=("analysis", "wall_s"),
                               require_digest=require_digest)
        except KeyError as e:
            raise DataError(path, f"incomplete two-fibre record ({e.args[0] if e.args else e})") from None
        try:
            d["setup"] = TwoFibreSetup(**d["setup"])
        except (TypeError, ValueError) as e:
            raise DataError(path, f"the setup is not a two-fibre setup ({e})") from None
        d["analysis"], d["wall_s"] = str(d["analysis"]), float(d["wall_s"])
        res = cls(**d)
        problem = res.problem()
        if problem is not None:
            raise DataError(path, problem)
        return res

    def problem(self) -> str | None:
        """What makes this result implausible (None if nothing): arrays of the wrong
        shape or type, non-finite values, rates not positive or repeated, and what a
        sweep satisfies by construction: v_s = γ̇ h_f, η = (F_x/A)/γ̇, d ≥ d_cl and
        d = d_cl in contact, F_y,FF ≥ 0 (0 apart), F_y,FM ≤ F_N in contact and = F_N
        apart (the separation balances the load), a separation rate ≥ 0 at d_cl, and the
        friction F_x,FF = μ_f F_y,FF (Coulomb; relative 1e-9)."""
        if self.analysis not in ("quasi-steady", "transient"):
            return f"analysis is {self.analysis!r}, not 'quasi-steady' or 'transient'"
        g = np.asarray(self.gamma_dot)
        if g.ndim != 1 or g.size == 0:
            return f"gamma_dot must be a non-empty list of rates, got shape {g.shape}"
        for k in self.ARRAYS:
            a = np.asarray(getattr(self, k))
            if a.shape != g.shape:
                return f"{k} has shape {a.shape}, expected {g.shape}"
            if k == "in_contact":
                if a.dtype.kind != "b":
                    return f"in_contact has type {a.dtype}, expected bool"
            elif a.dtype.kind != "f":
                return f"{k} has type {a.dtype}, expected float"
            elif not np.all(np.isfinite(a)):
                return f"{k} is not finite at {_where(a, ~np.isfinite(a), g)}"
        if np.any(g <= 0):
            return f"gamma_dot holds a rate ≤ 0: {float(g[g <= 0][0])!r}"
        for i in range(g.size - 1):
            if np.any(same_rate(g[i + 1:], g[i])):
                return f"gamma_dot holds the rate {g[i]:g} 1/s twice"
        st = self.setup

        def off(a, b):  # a ≠ b beyond round-off, relative to their size
            a, b = np.asarray(a, dtype=float), np.broadcast_to(np.asarray(b, dtype=float), np.shape(a))
            return np.abs(a - b) > _RTOL * np.maximum(np.abs(a), np.abs(b))

        contact, F_y = np.asarray(self.in_contact), np.asarray(self.F_y_FM)
        d = np.asarray(self.d)
        at_d_cl = ~off(d, st.d_cl)
        checks = (("v_s", off(self.v_s, g * st.h_f), "is not gamma_dot h_f"),
                  ("eta", off(self.eta * g, self.F_x / st.area * 1e6), "is not (F_x / A) / gamma_dot"),
                  ("d", (d < st.d_cl) & ~at_d_cl, "is below the clearance d_cl"),
                  ("d", contact & ~at_d_cl, "is not the clearance d_cl in contact"),
                  ("F_y_FF", np.asarray(self.F_y_FF) < 0, "is negative (a contact force pushes)"),
                  ("F_y_FF", ~contact & (np.asarray(self.F_y_FF) != 0), "is not 0 with the fibres apart"),
                  ("in_contact", contact & (F_y > st.F_N * (1 + _RTOL)), "is true with F_y_FM > F_N"),
                  # apart, the melt carries the load: the separation's balance, to its tolerance
                  ("in_contact", ~contact & (F_y < st.F_N - _BALANCE * np.maximum(st.F_N, np.abs(self.F_x_FM))),
                   "is false with F_y_FM < F_N"),
                  # (a secant or linear solve's answer: negative beyond round-off of v_s); the
                  # followed lift-off of the moving path can close again, d > d_cl
                  ("separation_rate", at_d_cl & (np.asarray(self.separation_rate) < -1e-9 * np.abs(np.asarray(self.v_s))),
                   "is negative at the clearance (fibre 2 leaves fibre 1)"))
        if st.friction == "coulomb":
            checks += (("F_x_FF", off(self.F_x_FF, st.mu_f * np.asarray(self.F_y_FF)), "is not mu_f F_y_FF"),)
        for k, bad, what in checks:
            if np.any(bad):
                return f"{k} {what} at {_where(getattr(self, k), bad, g)}"
        return None


#: Relative slack of the identities a two-fibre result is checked against (each is one
#: or two floating-point operations when the result is made).
_RTOL = 1e-9
#: Relative slack of F_y,FM = F_N with the fibres apart, relative to the larger of F_N
#: and the drag (the lift-off balances converge to 1e-10 of the larger of F_N and the
#: lift; with F_N = 0 that is the round-off of the lift, a small fraction of the drag).
_BALANCE = 1e-8


def _where(a, bad, g) -> str:
    """'<rate> 1/s (value <value>)' for the first bad entry."""
    i = int(np.argmax(np.asarray(bad)))
    v = np.asarray(a)[i]
    return f"{float(g[i]):g} 1/s (value {v.item()!r})"
