"""The record of an RVE sweep (paper sec. 3.2, Fig. 8-12): :class:`RVEResult`, one entry
per rate and per fibre, its HDF5 file, and the checks a result must pass before it is
used (a cache entry, a file read back).

The quantities are those of :mod:`micro.rve`, which makes them: τ_RVE, τ_fric (Pa),
η_RVE (Pa·s), R_f, f_move, the melt pressure statistics (:data:`PRESSURE_STATS`), |P|_min
and the banding criterion (Pa); the fibres' velocities (µm/s), displacements (µm),
spring and drag forces (µN per µm of fibre). Importing this module is light (numpy
only; h5py when a file is read or written).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import DataError
from .io import read_h5_record, write_h5_record
from .rates import same_rate

__all__ = ["RVEResult", "PRESSURE_STATS", "ANALYSES", "per_rate_arrays"]

#: The analyses an RVE result may come from: the fixed packing's (:mod:`micro.rve`) and
#: the end of the strain path (:mod:`micro.rve_path`).
ANALYSES = ("quasi-steady", "transient", "path")

#: The pressure statistics per rate (columns of ``RVEResult.pressure_stats``): for the
#: positive (+) and negative (−) melt pressure, the area fraction, and the area-weighted
#: mean and standard deviation of log10 |P| (P in Pa).
#: NaN where there is no pressure of that sign.
PRESSURE_STATS = ("frac_pos", "mean_log_pos", "std_log_pos", "frac_neg", "mean_log_neg", "std_log_neg")


def per_rate_arrays(n_rates: int, n_fibres: int) -> dict:
    """Zeroed per-rate arrays of an :class:`RVEResult` sweep, filled rate by rate by the
    analyses (:mod:`micro.rve`, :mod:`micro.rve_path`): the scalars per rate, the fibre
    vectors (µm/s, µm, µN per µm) and flags per rate and fibre."""
    nr, nf = n_rates, n_fibres
    out = {k: np.zeros(nr) for k in ("tau_RVE", "tau_fric", "eta_RVE", "R_f", "f_move", "P_min")}
    out["n_sliding"] = np.zeros(nr, dtype=int)
    out["banded"] = np.zeros(nr, dtype=bool)
    out["pressure_stats"] = np.zeros((nr, len(PRESSURE_STATS)))
    for k in ("U", "displacement", "spring_force"):
        out[k] = np.zeros((nr, nf, 2))
    out["sliding"] = np.zeros((nr, nf, 2), dtype=bool)
    out["moved"] = np.zeros((nr, nf), dtype=bool)
    out["D_p"] = np.zeros((nr, nf))
    out["D_s"] = np.zeros((nr, nf))
    return out


@dataclass
class RVEResult:
    """An RVE sweep: one entry per rate (first axis), per fibre (second axis).

    Per rate: ``gamma_dot`` (1/s), ``tau_RVE``, ``tau_fric`` (Pa), ``eta_RVE`` (Pa·s),
    ``R_f``, ``f_move``, ``pressure_stats`` (see :data:`PRESSURE_STATS`), ``P_min``
    (|P|_min, the −3σ value of the lower of the two signs, Pa), ``banded`` (|P|_min ≤
    ΔP_req, the paper's criterion for shear banding), ``n_sliding``.
    Per rate and fibre: ``U`` (velocity at the measurement, µm/s, (…, 2)),
    ``displacement`` (µm, (…, 2)), ``sliding`` (x- and y-spring at F_s, (…, 2)),
    ``moved`` (the x-spring reached F_s at some step), ``spring_force`` (force of the
    springs on the fibre, µN per µm, (…, 2)), ``D_p``, ``D_s`` (x pressure and
    skin-friction drag of the melt on the fibre, µN per µm).
    """

    setup: dict
    law: dict
    analysis: str
    gamma_dot: np.ndarray
    tau_RVE: np.ndarray
    tau_fric: np.ndarray
    eta_RVE: np.ndarray
    R_f: np.ndarray
    f_move: np.ndarray
    n_sliding: np.ndarray
    pressure_stats: np.ndarray
    P_min: np.ndarray
    banded: np.ndarray
    U: np.ndarray
    displacement: np.ndarray
    sliding: np.ndarray
    moved: np.ndarray
    spring_force: np.ndarray
    D_p: np.ndarray
    D_s: np.ndarray
    dP_req: float = float("nan")
    mesh: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    wall_s: dict = field(default_factory=dict)

    ARRAYS = ("gamma_dot", "tau_RVE", "tau_fric", "eta_RVE", "R_f", "f_move", "n_sliding", "pressure_stats", "P_min",
              "banded", "U", "displacement", "sliding", "moved", "spring_force", "D_p", "D_s")
    UNITS = {"gamma_dot": "1/s", "tau_RVE": "Pa", "tau_fric": "Pa", "eta_RVE": "Pa s", "R_f": "1", "f_move": "1",
             "n_sliding": "1", "pressure_stats": "1, log10(Pa), log10(Pa) per sign", "P_min": "Pa", "banded": "bool",
             "U": "um/s", "displacement": "um", "sliding": "bool", "moved": "bool", "spring_force": "uN/um",
             "D_p": "uN/um", "D_s": "uN/um"}

    def at(self, rate: float) -> dict:
        """The per-rate scalars at the rate closest to ``rate`` (1/s)."""
        i = int(np.argmin(np.abs(np.log(self.gamma_dot / rate))))
        return {k: getattr(self, k)[i].item() for k in ("gamma_dot", "tau_RVE", "tau_fric", "eta_RVE", "R_f",
                                                         "f_move", "n_sliding", "P_min", "banded")}

    def last_to_move(self) -> list[tuple[int, float]]:
        """Spring fibres in the order they first slide in x with rising rate: (fibre,
        the first rate at which it slides), latest last; fibres that never slide get
        rate inf."""
        out = []
        for k in self.setup["spring_fibres"]:
            idx = np.nonzero(self.moved[:, k])[0]
            out.append((k, float(self.gamma_dot[idx[0]]) if idx.size else math.inf))
        return sorted(out, key=lambda kv: kv[1])

    META = ("setup", "law", "mesh", "provenance", "wall_s")

    def save(self, path) -> None:
        """Write to HDF5 atomically (one dataset per quantity with its unit; setup, law,
        mesh, provenance and wall times as JSON attributes; the content digest).

        Raises:
            micro.io.WriteError: the file cannot be written (a full disk, a read-only
                folder), naming it.
        """
        write_h5_record(path, "cfpeek.rve", arrays={k: getattr(self, k) for k in self.ARRAYS}, units=self.UNITS,
                        meta={k: getattr(self, k) for k in self.META},
                        attrs={"analysis": self.analysis, "dP_req": self.dP_req})

    @classmethod
    def load(cls, path, *, require_digest: bool = False) -> "RVEResult":
        """Read a file written by :meth:`save` (h5py and numpy only), checked: its
        content digest (``require_digest``: there must be one, as in a cache entry)
        and :meth:`problem`.

        Raises:
            FileNotFoundError: no such file.
            micro.errors.DataError: not an RVE record, changed after it was written,
                or implausible values (naming the file and the quantity).
        """
        try:
            d = read_h5_record(path, "cfpeek.rve", arrays=cls.ARRAYS, meta=cls.META, attrs=("analysis", "dP_req"),
                               require_digest=require_digest)
        except KeyError as e:
            raise DataError(path, f"incomplete RVE record ({e.args[0] if e.args else e})") from None
        d["analysis"], d["dP_req"] = str(d["analysis"]), float(d["dP_req"])
        res = cls(**d)
        problem = res.problem()
        if problem is not None:
            raise DataError(path, problem)
        return res

    def problem(self) -> str | None:
        """What makes this result implausible (None if nothing): arrays of the wrong
        shape or type, non-finite values, rates not positive or repeated, and the
        identities a sweep satisfies: η_RVE γ̇ = τ_RVE, R_f τ_RVE = τ_fric, f_move = the
        fraction of spring fibres that moved, n_sliding = the number that moved,
        f_move and the pressure area fractions in [0, 1], P_min ≥ 0, ``banded`` = (P_min
        ≤ ΔP_req) for the platens (identities to a relative 1e-9)."""
        try:
            return self._problem()
        except (KeyError, TypeError, ValueError, IndexError) as e:
            return f"malformed RVE result ({type(e).__name__}: {e})"

    def _problem(self) -> str | None:
        if self.analysis not in ANALYSES:
            return f"analysis is {self.analysis!r}, not one of {', '.join(map(repr, ANALYSES))}"
        nf = int(self.setup["cell"]["n_fibres"])
        sf = [int(k) for k in self.setup["spring_fibres"]]
        if any(not 0 <= k < nf for k in sf):
            return f"spring fibres {sf} are not all among the {nf} fibres"
        g = np.asarray(self.gamma_dot)
        if g.ndim != 1 or g.size == 0:
            return f"gamma_dot must be a non-empty list of rates, got shape {g.shape}"
        n = g.size
        shapes = {"pressure_stats": (n, len(PRESSURE_STATS)), "U": (n, nf, 2), "displacement": (n, nf, 2),
                  "sliding": (n, nf, 2), "spring_force": (n, nf, 2), "moved": (n, nf), "D_p": (n, nf),
                  "D_s": (n, nf)}
        for k in self.ARRAYS:
            a = np.asarray(getattr(self, k))
            want = shapes.get(k, (n,))
            if a.shape != want:
                return f"{k} has shape {a.shape}, expected {want}"
            kind = "b" if k in ("banded", "sliding", "moved") else "iu" if k == "n_sliding" else "f"
            if a.dtype.kind not in kind:
                return f"{k} has type {a.dtype}, expected {'bool' if kind == 'b' else 'int' if kind == 'iu' else 'float'}"
            if kind == "f" and k != "pressure_stats" and not np.all(np.isfinite(a)):
                return f"{k} is not finite at {_where(a, ~np.isfinite(a), g)}"
        if np.any(g <= 0):
            return f"gamma_dot holds a rate ≤ 0: {float(g[g <= 0][0])!r}"
        for i in range(n - 1):
            if np.any(same_rate(g[i + 1:], g[i])):
                return f"gamma_dot holds the rate {g[i]:g} 1/s twice"
        tau, eta, tf, Rf = (np.asarray(getattr(self, k)) for k in ("tau_RVE", "eta_RVE", "tau_fric", "R_f"))
        scale = np.maximum(np.abs(tau), np.abs(eta * g))
        bad = np.abs(eta * g - tau) > _RTOL * scale
        if bad.any():
            return f"eta_RVE is not tau_RVE / gamma_dot at {_where(eta, bad, g)}"
        bad = np.where(tau != 0, np.abs(Rf * tau - tf) > _RTOL * np.maximum(np.abs(tau), np.abs(tf)), Rf != 0)
        if bad.any():
            return f"R_f is not tau_fric / tau_RVE at {_where(Rf, bad, g)}"
        moved = np.asarray(self.moved)
        fm = np.asarray(self.f_move)
        want = moved[:, sf].mean(axis=1) if sf else np.zeros(n)
        bad = np.abs(fm - want) > 1e-12
        if bad.any():
            return f"f_move is not the fraction of spring fibres that moved at {_where(fm, bad, g)}"
        bad = np.asarray(self.n_sliding) != moved.sum(axis=1)
        if bad.any():
            return f"n_sliding is not the number of fibres that moved at {_where(self.n_sliding, bad, g)}"
        ps = np.asarray(self.pressure_stats, dtype=float)
        for c in (0, 3):
            frac = ps[:, c]
            bad = ~np.isfinite(frac) | (frac < 0) | (frac > 1 + _RTOL)
            if bad.any():
                return f"pressure_stats {PRESSURE_STATS[c]} is outside [0, 1] at {_where(frac, bad, g)}"
            some = frac > 0
            bad = some & ~(np.isfinite(ps[:, c + 1]) & np.isfinite(ps[:, c + 2]) & (ps[:, c + 2] >= 0))
            if bad.any():
                return f"pressure_stats {PRESSURE_STATS[c + 1]}/{PRESSURE_STATS[c + 2]} are not finite at " \
                       f"{_where(ps[:, c + 1], bad, g)}"
        pm = np.asarray(self.P_min)
        if np.any(pm < 0):
            return f"P_min is negative at {_where(pm, pm < 0, g)}"
        if self.setup.get("loading") == "platens":
            if not (math.isfinite(self.dP_req) and self.dP_req >= 0):  # 0 with F_s = 0
                return f"dP_req is {self.dP_req!r}, not a pressure ≥ 0"
            bad = np.asarray(self.banded) != (pm <= self.dP_req)
            if bad.any():
                return f"banded is not P_min <= dP_req at {_where(self.banded, bad, g)}"
        return None


#: Relative slack of the identities an RVE result is checked against (they hold to
#: round-off: each is one floating-point operation when the result is made).
_RTOL = 1e-9


def _where(a, bad, g) -> str:
    """'<value> at <rate> 1/s' for the first bad entry (over the first axis: the rate)."""
    idx = np.argwhere(np.asarray(bad))[0]
    v = np.asarray(a)[tuple(idx)]
    v = v.item() if hasattr(v, "item") else v
    return f"{float(g[idx[0]]):g} 1/s (value {v!r})"

