"""The rheology table: what the RVE sweeps give the process models (paper sec. 3.2.4, 3.3).

From one RVE sweep per fibre arrangement (same rates, springs on):

* ``log_eta_mean``, ``log_eta_std``: mean and standard deviation over the arrangements
  of log10 η_RVE at every rate (the paper's error bars); ``eta_RVE`` = 10^mean.
* the yield regime: the rates where R_f = τ_fric/τ_RVE ≥ ``R_f_yield`` (0.9: "R_f ≈ 1");
  there τ_y(γ̇) = τ_RVE, a rate-dependent yield stress.
* ``rate_y_max``: the rate at which the mean f_move first reaches ``f_move_all`` (0.955,
  the paper's 42 of 44), interpolated linearly in f_move against log γ̇ between the two
  bracketing rates; ``tau_y_max`` = τ_RVE there (interpolated log-log); η_y,max(γ̇) =
  τ_y,max/γ̇, the homogenised viscosity when every fibre moves.
* the law the paper recommends for process models: η_y,max below ``rate_y_max``, the
  viscous RVE branch η_RVE above (continuous there by construction).

Plain data: reading a table needs h5py and numpy only (no DOLFINx), so ``macro`` runs
where the micro solvers are not installed. Units: 1/s, Pa, Pa·s.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

__all__ = ["RheologyTable", "TableError"]

KIND = "cfpeek.rheology_table"
F_MOVE_ALL = 0.955
R_F_YIELD = 0.9


class TableError(InputError):
    """A rheology table that cannot be built or read (names the problem)."""


@dataclass
class RheologyTable:
    """Transverse shear rheology of the tape from RVE sweeps.

    Attributes (n = rates, m = arrangements):
        gamma_dot: (n,) rates, 1/s, strictly increasing.
        eta_runs, tau_runs, tau_fric_runs, R_f_runs, f_move_runs: (m, n) per
            arrangement: η_RVE (Pa·s), τ_RVE, τ_fric (Pa), R_f, f_move.
        seeds: (m,) the packing seeds (−1 for a packing without one).
        R_f_yield, f_move_all: the rules (see the module docstring).
        provenance: dict (per-run provenance, mesh, law, analysis, wall times).
    """

    gamma_dot: np.ndarray
    eta_runs: np.ndarray
    tau_runs: np.ndarray
    tau_fric_runs: np.ndarray
    R_f_runs: np.ndarray
    f_move_runs: np.ndarray
    seeds: np.ndarray
    R_f_yield: float = R_F_YIELD
    f_move_all: float = F_MOVE_ALL
    provenance: dict = field(default_factory=dict)

    ARRAYS = ("gamma_dot", "eta_runs", "tau_runs", "tau_fric_runs", "R_f_runs", "f_move_runs", "seeds")
    DERIVED = ("log_eta_mean", "log_eta_std", "eta_RVE", "tau_RVE", "R_f", "f_move", "tau_y", "eta_y_max", "eta_law")
    UNITS = {"gamma_dot": "1/s", "eta_runs": "Pa s", "tau_runs": "Pa", "tau_fric_runs": "Pa", "R_f_runs": "1",
             "f_move_runs": "1", "seeds": "1", "log_eta_mean": "log10(Pa s)", "log_eta_std": "log10(Pa s)",
             "eta_RVE": "Pa s", "tau_RVE": "Pa", "R_f": "1", "f_move": "1", "tau_y": "Pa", "eta_y_max": "Pa s",
             "eta_law": "Pa s"}

    def __post_init__(self):
        g = np.asarray(self.gamma_dot, dtype=float).ravel()
        if g.size < 2:
            raise TableError(f"a rheology table needs at least two rates, got {g.size}")
        if not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise TableError(f"rates must be finite and positive; bad value {g[~(np.isfinite(g) & (g > 0))][0]!r}")
        if np.any(np.diff(g) <= 0):
            i = int(np.nonzero(np.diff(g) <= 0)[0][0])
            raise TableError(f"rates must increase strictly; rate {i + 1} ({g[i + 1]:g} 1/s) follows {g[i]:g} 1/s")
        self.gamma_dot = g
        for k in ("eta_runs", "tau_runs", "tau_fric_runs", "R_f_runs", "f_move_runs"):
            a = np.atleast_2d(np.asarray(getattr(self, k), dtype=float))
            if a.shape[1] != g.size:
                raise TableError(f"{k} has {a.shape[1]} rates per run, the table {g.size}")
            if not np.all(np.isfinite(a)):
                bad = np.argwhere(~np.isfinite(a))[0]
                raise TableError(f"{k} is not finite in run {bad[0]} at {g[bad[1]]:g} 1/s")
            setattr(self, k, a)
        m = self.eta_runs.shape[0]
        for k in ("tau_runs", "tau_fric_runs", "R_f_runs", "f_move_runs"):
            if getattr(self, k).shape[0] != m:
                raise TableError(f"{k} has {getattr(self, k).shape[0]} runs, eta_runs {m}")
        for k in ("eta_runs", "tau_runs"):
            a = getattr(self, k)
            if np.any(a <= 0):
                bad = np.argwhere(a <= 0)[0]
                raise TableError(f"{k} must be positive: {a[tuple(bad)]!r} in run {bad[0]} at {g[bad[1]]:g} 1/s")
        self.seeds = np.asarray(self.seeds, dtype=int).ravel()
        if self.seeds.size != m:
            raise TableError(f"{self.seeds.size} seeds for {m} runs")

    # ---------------------------------------------------------------------------------
    @classmethod
    def from_results(cls, results, *, R_f_yield: float = R_F_YIELD, f_move_all: float = F_MOVE_ALL) -> "RheologyTable":
        """A table from RVE results (:class:`micro.rve.RVEResult`, one per arrangement,
        the same rates, springs on)."""
        results = list(results)
        if not results:
            raise TableError("no RVE results to tabulate")
        g = results[0].gamma_dot
        for r in results[1:]:
            if r.gamma_dot.shape != g.shape or not np.allclose(r.gamma_dot, g, rtol=1e-12):
                raise TableError("the RVE results must share the same rates")
        for r in results:
            if not r.setup.get("springs", False) or r.setup.get("loading") != "platens":
                raise TableError("a rheology table needs RVE runs with springs in the platens loading")
        prov = {"runs": [dict(seed=r.setup.get("seed"), analysis=r.analysis, mesh=r.mesh, law=r.law, wall_s=r.wall_s,
                              provenance=r.provenance, F_s=r.setup.get("F_s"), strain=r.setup.get("strain"),
                              n_fibres=r.setup["cell"]["n_fibres"], spring_fibres=len(r.setup["spring_fibres"]))
                         for r in results]}
        seeds = [r.setup.get("seed", -1) if r.setup.get("seed") is not None else -1 for r in results]
        return cls(gamma_dot=g, eta_runs=[r.eta_RVE for r in results], tau_runs=[r.tau_RVE for r in results],
                   tau_fric_runs=[r.tau_fric for r in results], R_f_runs=[r.R_f for r in results],
                   f_move_runs=[r.f_move for r in results], seeds=seeds, R_f_yield=R_f_yield, f_move_all=f_move_all,
                   provenance=prov)

    # ---------------------------------------------------------------------------------
    @property
    def n_runs(self) -> int:
        return self.eta_runs.shape[0]

    @property
    def log_eta_mean(self) -> np.ndarray:
        """Mean over the arrangements of log10 η_RVE (log10 Pa·s)."""
        return np.log10(self.eta_runs).mean(axis=0)

    @property
    def log_eta_std(self) -> np.ndarray:
        """Standard deviation over the arrangements of log10 η_RVE (0 for one run)."""
        return np.log10(self.eta_runs).std(axis=0, ddof=1) if self.n_runs > 1 else np.zeros(self.gamma_dot.size)

    @property
    def eta_RVE(self) -> np.ndarray:
        """10^(mean log10 η_RVE), Pa·s."""
        return 10.0 ** self.log_eta_mean

    @property
    def tau_RVE(self) -> np.ndarray:
        """η_RVE γ̇, Pa."""
        return self.eta_RVE * self.gamma_dot

    @property
    def R_f(self) -> np.ndarray:
        return self.R_f_runs.mean(axis=0)

    @property
    def f_move(self) -> np.ndarray:
        return self.f_move_runs.mean(axis=0)

    @property
    def yield_regime(self) -> np.ndarray:
        """True at the rates where R_f ≥ R_f_yield (friction carries the load)."""
        return self.R_f >= self.R_f_yield

    @property
    def tau_y(self) -> np.ndarray:
        """τ_y(γ̇) = τ_RVE in the yield regime, NaN elsewhere (Pa)."""
        return np.where(self.yield_regime, self.tau_RVE, np.nan)

    @property
    def rate_yield_end(self) -> float:
        """The highest rate of the low-rate yield regime (the first run of rates with
        R_f ≥ R_f_yield), 1/s; NaN if the lowest rate is not in it."""
        y = self.yield_regime
        if not y[0]:
            return float("nan")
        k = int(np.argmin(y)) - 1 if not y.all() else y.size - 1
        return float(self.gamma_dot[k])

    @property
    def rate_y_max(self) -> float:
        """Where the mean f_move first reaches f_move_all (interpolated in log γ̇), 1/s;
        NaN if it never does."""
        f, g = self.f_move, self.gamma_dot
        hit = np.nonzero(f >= self.f_move_all)[0]
        if hit.size == 0:
            return float("nan")
        j = int(hit[0])
        if j == 0:
            return float(g[0])
        lo, hi = np.log10(g[j - 1]), np.log10(g[j])
        t = (self.f_move_all - f[j - 1]) / (f[j] - f[j - 1])
        return float(10.0 ** (lo + t * (hi - lo)))

    @property
    def tau_y_max(self) -> float:
        """τ_RVE at rate_y_max (log-log interpolation), Pa; NaN if f_move never reaches
        f_move_all."""
        r = self.rate_y_max
        if not math.isfinite(r):
            return float("nan")
        return float(10.0 ** np.interp(np.log10(r), np.log10(self.gamma_dot), np.log10(self.tau_RVE)))

    @property
    def eta_y_max(self) -> np.ndarray:
        """η_y,max(γ̇) = τ_y,max/γ̇ at the table's rates, Pa·s."""
        return self.tau_y_max / self.gamma_dot

    @property
    def eta_law(self) -> np.ndarray:
        """The process law at the table's rates: η_y,max below rate_y_max, η_RVE above."""
        r = self.rate_y_max
        if not math.isfinite(r):
            return self.eta_RVE.copy()
        return np.where(self.gamma_dot < r, self.eta_y_max, self.eta_RVE)

    def summary(self) -> dict:
        """The headline numbers (plain floats)."""
        return {"rates": self.gamma_dot.size, "arrangements": self.n_runs, "rate_yield_end_1_per_s": self.rate_yield_end,
                "rate_y_max_1_per_s": self.rate_y_max, "tau_y_max_Pa": self.tau_y_max,
                "max_log10_eta_std": float(self.log_eta_std.max()), "R_f_yield": self.R_f_yield,
                "f_move_all": self.f_move_all}

    # ---------------------------------------------------------------------------------
    def save(self, path) -> None:
        """HDF5, atomically: the per-run arrays, the derived curves (for readers in other
        languages), the scalars and rules as attributes, units on every dataset."""
        import h5py

        from .io import atomic_path

        with atomic_path(path) as tmp:
            with h5py.File(tmp, "w") as h:
                h.attrs["kind"] = KIND
                h.attrs["version"] = 1
                h.attrs["R_f_yield"] = self.R_f_yield
                h.attrs["f_move_all"] = self.f_move_all
                for k, v in self.summary().items():
                    h.attrs[k] = v
                h.attrs["provenance"] = json.dumps(self.provenance, default=str)
                h.attrs["rules"] = ("tau_y: tau_RVE where mean R_f >= R_f_yield; rate_y_max: first rate where mean "
                                    "f_move reaches f_move_all, linear in f_move against log10 rate; tau_y_max: "
                                    "tau_RVE there, log-log; eta_law: tau_y_max/rate below rate_y_max, eta_RVE above")
                for k in self.ARRAYS:
                    ds = h.create_dataset(k, data=np.asarray(getattr(self, k)))
                    ds.attrs["unit"] = self.UNITS[k]
                g = h.create_group("derived")
                for k in self.DERIVED:
                    ds = g.create_dataset(k, data=np.asarray(getattr(self, k)))
                    ds.attrs["unit"] = self.UNITS[k]

    @classmethod
    def load(cls, path) -> "RheologyTable":
        """Read a table written by :meth:`save` (h5py and numpy only).

        Raises:
            FileNotFoundError: no such file.
            TableError: not a cfpeek rheology table, or its data are invalid.
        """
        import h5py

        from pathlib import Path

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"rheology table {path} does not exist")
        try:
            h = h5py.File(path, "r")
        except OSError as err:
            raise TableError(f"{path} is not a readable HDF5 file ({err})") from None
        with h:
            if h.attrs.get("kind") != KIND:
                raise TableError(f"{path} is not a cfpeek rheology table (kind={h.attrs.get('kind')!r})")
            missing = [k for k in cls.ARRAYS if k not in h]
            if missing:
                raise TableError(f"{path}: missing datasets {missing}")
            missing = [k for k in ("R_f_yield", "f_move_all") if k not in h.attrs]
            if missing:
                raise TableError(f"{path}: missing attributes {missing}")
            try:  # an invalid value is the file's fault: name it
                arrays = {k: h[k][()] for k in cls.ARRAYS}
                return cls(R_f_yield=float(h.attrs["R_f_yield"]), f_move_all=float(h.attrs["f_move_all"]),
                           provenance=json.loads(h.attrs.get("provenance", "{}")), **arrays)
            except (ValueError, TypeError, OSError) as err:  # TableError (a ValueError), bad JSON, an unreadable dataset
                raise TableError(f"{path}: {err}") from None
