"""The record of the RVE along its strain path (:mod:`micro.rve_path`):
:class:`RVEPathResult`, the values at the end of every rate's path as an
:class:`~micro.rve_result.RVEResult` (``analysis="path"``, which
:meth:`~micro.table.RheologyTable.from_results` takes), and every step of every path;
its HDF5 file (:func:`micro.io.write_h5_record`: atomic, with a content digest), checked
on load.

Per step (:data:`STEP_ARRAYS`): γ (the strain at the step's end; negative on a reversed
path), Δt (s), τ_RVE, τ_fric (Pa), R_f, f_move, the fibre positions (µm, at the step's
end), the springs' forces (µN per µm), the smallest surface gap (µm, at the step's end,
periodic images and the sides included), the mesh's extreme cell-area ratios to its
reference, whether the step ended on a new mesh, its wall time and that of its
assembly + factorisation (s), and the force balance of the free fibres (the largest
|melt + spring + contact force| over the largest melt force, contact force or F_s), the
number of pairs in contact and the contact forces' share of τ_RVE (Pa; their x-force on
the North row), and the melt pressure statistics of the step's solve as Fig. 12 plots them
(``pressure_stats``, the columns of :data:`~micro.rve_result.PRESSURE_STATS`: per sign the
area fraction and the area-weighted mean and standard deviation of log10 |P|, P in Pa, NaN
for a sign with no area), |P|_min = 10^(mean − 3σ) of the lower sign (Pa) and the banding
criterion |P|_min ≤ ΔP_req (:func:`~micro.rve_balance.p_min_and_banded`), and per fibre
the x pressure drag D_p and skin-friction drag D_s of the melt (µN per µm). Every contact
of every step is a row of :attr:`RVEPathResult.contacts`: (step row, i, j, λ), λ the contact force in µN per µm, j = −1 / −2 the South / North side.

The record is indexed by rate as the sweeps' records are (:mod:`micro.rates`): its
``gamma_dot`` and ``provenance`` are those of :attr:`RVEPathResult.end`, and
:meth:`RVEPathResult.select` and :meth:`RVEPathResult.merge` cut and join it by rate
with the step rows, the contacts table (its step rows renumbered) and ``info`` of the
rates kept, so that :func:`micro.sweeps.run_sweep` caches it rate by rate.
Importing this module is light (numpy; h5py when a file is read or written).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import DataError
from .io import read_h5_record, write_h5_record
from .rates import find_rate
from .rve_result import PRESSURE_STATS, RVEResult

__all__ = ["RVEPathResult", "STEP_ARRAYS"]

#: The per-step quantities and their units.
STEP_ARRAYS = {"gamma": "1", "dt": "s", "tau_RVE": "Pa", "tau_fric": "Pa", "R_f": "1", "f_move": "1",
               "positions": "um", "spring_force": "uN/um", "min_gap": "um", "area_ratio": "1", "remeshed": "bool",
               "wall_s": "s", "factorise_s": "s", "balance": "1", "n_contacts": "1", "tau_contact": "Pa",
               "pressure_stats": "1, log10(Pa), log10(Pa) per sign", "P_min": "Pa", "banded": "bool",
               "D_p": "uN/um", "D_s": "uN/um"}


@dataclass
class RVEPathResult:
    """The paths of one packing over several rates.

    Attributes:
        end: the values at the end of each path (γ = the setup's strain), per rate.
        rate_index: (n_rows,) the rate (index into ``end.gamma_dot``) of each step row.
        steps: {name: (n_rows, ...) array} for the names of :data:`STEP_ARRAYS`.
        info: per rate {'rate', 'steps', 'remeshes', 'floor_steps', 'wall_s', 'contacts'}:
            'contacts' the pairs that touched, each {'pair': [i, j], 'from_gamma',
            'last_gamma', 'force_end' (µN per µm at the path's end, 0 if apart)};
            'tau_contact_end' the contact forces' share of τ_RVE at the end (Pa).
        controls: the step controls (gap fraction, step bounds, remesh ratio, stepper,
            contact, contact margin).
        contacts: (n_c, 4) every contact of every step: (step row, i, j, λ in µN per µm).
    """

    end: RVEResult
    rate_index: np.ndarray
    steps: dict
    info: list = field(default_factory=list)
    controls: dict = field(default_factory=dict)
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    @classmethod
    def from_steps(cls, end: RVEResult, steps: list, info: list, controls: dict, contacts=None) -> "RVEPathResult":
        """Join the paths' ``steps`` (and their ``contacts`` tables, step rows counted
        within each path) into one record."""
        idx = np.concatenate([np.full(s["dt"].size, i, dtype=int) for i, s in enumerate(steps)])
        cat = {k: np.concatenate([s[k] for s in steps]) for k in STEP_ARRAYS}
        offset = np.cumsum([0] + [s["dt"].size for s in steps])
        tab = [np.asarray(c, dtype=float).reshape(-1, 4) + [offset[i], 0, 0, 0]
               for i, c in enumerate(contacts or [])]
        return cls(end, idx, cat, info, controls, np.concatenate(tab) if tab else np.zeros((0, 4)))

    @property
    def gamma_dot(self) -> np.ndarray:
        """The rates of the paths (1/s, ``end.gamma_dot``)."""
        return self.end.gamma_dot

    @property
    def provenance(self) -> dict:
        """The record's provenance (``end.provenance``, the same dict)."""
        return self.end.provenance

    def _take(self, parts: list, end_from: "RVEPathResult", provenance: dict) -> "RVEPathResult":
        """A record of the paths ``parts`` ((record, rate index) each, in the new order):
        their end values, step rows, contacts (step rows renumbered) and info; the
        non-array fields of the end values and the controls from ``end_from``, and in
        ``end.wall_s['paths_s']`` the paths' wall times summed (s)."""
        if not parts:
            raise ValueError("an RVE path record holds at least one rate")
        end = {k: np.concatenate([np.asarray(getattr(r.end, k))[i:i + 1] for r, i in parts])
               for k in RVEResult.ARRAYS}
        steps = {k: [] for k in STEP_ARRAYS}
        idx, tabs, info, n = [], [], [], 0
        for new, (r, i) in enumerate(parts):
            rows = np.nonzero(np.asarray(r.rate_index) == i)[0]
            for k in STEP_ARRAYS:
                steps[k].append(np.asarray(r.steps[k])[rows])
            idx.append(np.full(rows.size, new, dtype=int))
            c = np.asarray(r.contacts, dtype=float).reshape(-1, 4)
            c = c[np.isin(c[:, 0].astype(int), rows)].copy()
            c[:, 0] = n + np.searchsorted(rows, c[:, 0].astype(int))
            tabs.append(c)
            info.append(dict(r.info[i]))
            n += rows.size
        # the wall times of the newest run, and the paths' own summed over the rates held
        wall = dict(end_from.end.wall_s, paths_s=float(sum(float(d.get("wall_s", 0.0)) for d in info)))
        out_end = dataclasses.replace(end_from.end, provenance=provenance, wall_s=wall, **end)
        return RVEPathResult(out_end, np.concatenate(idx), {k: np.concatenate(v) for k, v in steps.items()},
                             info, dict(end_from.controls), np.concatenate(tabs))

    def select(self, rates) -> "RVEPathResult":
        """A copy holding exactly the paths at ``rates`` (1/s), in that order; KeyError
        if one is missing."""
        parts = []
        for rate in np.atleast_1d(np.asarray(rates, dtype=float)):
            i = find_rate(self.gamma_dot, rate)
            if i is None:
                raise KeyError(f"rate {rate:g} 1/s is not in the RVE path record")
            parts.append((self, i))
        return self._take(parts, self, dict(self.provenance))

    def merge(self, newer: "RVEPathResult") -> "RVEPathResult":
        """The union of this record's paths and ``newer``'s, sorted by rate; ``newer``
        wins where both hold a rate, and gives the non-array fields (setup, law, mesh,
        provenance with the rates kept from each in ``merged_from``).

        Raises:
            ValueError: the two were stepped with different controls."""
        if self.controls != newer.controls:
            raise ValueError(f"cannot merge RVE paths stepped with different controls: {self.controls} and "
                             f"{newer.controls}")
        keep = [(self, i) for i, r in enumerate(self.gamma_dot) if find_rate(newer.gamma_dot, r) is None]
        parts = keep + [(newer, j) for j in range(np.asarray(newer.gamma_dot).size)]
        order = np.argsort([float(r.gamma_dot[i]) for r, i in parts], kind="stable")
        prov = dict(newer.provenance)
        prov["merged_from"] = {"kept_rates": [float(self.gamma_dot[i]) for _, i in keep],
                               "new_rates": [float(r) for r in newer.gamma_dot]}
        return self._take([parts[k] for k in order], newer, prov)

    def of_rate(self, i: int) -> dict:
        """The steps of rate ``i`` (index into ``end.gamma_dot``)."""
        sel = self.rate_index == i
        return {k: v[sel] for k, v in self.steps.items()}

    def save(self, path) -> None:
        """Write to HDF5 atomically (the end values under ``end/``, the steps under
        ``steps/``, the rate of each step row, metadata as JSON, the content digest)."""
        e = self.end
        arrays = {f"end/{k}": getattr(e, k) for k in e.ARRAYS}
        arrays.update({f"steps/{k}": v for k, v in self.steps.items()})
        arrays["rate_index"] = self.rate_index
        arrays["contacts"] = np.asarray(self.contacts, dtype=float).reshape(-1, 4)
        units = {f"end/{k}": u for k, u in e.UNITS.items()}
        units["contacts"] = "1, 1, 1, uN/um"
        units.update({f"steps/{k}": u for k, u in STEP_ARRAYS.items()})
        units["rate_index"] = "1"
        meta = {k: getattr(e, k) for k in e.META}
        meta.update(info=self.info, controls=self.controls)
        write_h5_record(path, "cfpeek.rve_path", arrays=arrays, units=units, meta=meta,
                        attrs={"analysis": e.analysis, "dP_req": e.dP_req})

    @classmethod
    def load(cls, path, *, require_digest: bool = False) -> "RVEPathResult":
        """Read a file written by :meth:`save`, checked (digest, :meth:`problem`).

        Raises:
            FileNotFoundError: no such file.
            micro.errors.DataError: not a path record, changed after it was written, or
                implausible values.
        """
        names = [f"end/{k}" for k in RVEResult.ARRAYS] + [f"steps/{k}" for k in STEP_ARRAYS] + ["rate_index",
                                                                                                "contacts"]
        try:
            d = read_h5_record(path, "cfpeek.rve_path", arrays=names, meta=RVEResult.META + ("info", "controls"),
                               attrs=("analysis", "dP_req"), require_digest=require_digest)
        except KeyError as e:
            raise DataError(path, f"incomplete RVE path record ({e.args[0] if e.args else e})") from None
        end = RVEResult(**{k: d[f"end/{k}"] for k in RVEResult.ARRAYS}, **{k: d[k] for k in RVEResult.META},
                        analysis=str(d["analysis"]), dP_req=float(d["dP_req"]))
        res = cls(end, np.asarray(d["rate_index"]), {k: d[f"steps/{k}"] for k in STEP_ARRAYS}, d["info"],
                  d["controls"], np.asarray(d["contacts"], dtype=float).reshape(-1, 4))
        problem = res.problem()
        if problem is not None:
            raise DataError(path, problem)
        return res

    def problem(self) -> str | None:
        """What makes this record implausible (None if nothing): the end values'
        :meth:`~micro.rve_result.RVEResult.problem`, an analysis other than 'path', step
        arrays of the wrong shape or not finite, step rows not grouped by rate, strains
        not growing along a path, R_f τ_RVE ≠ τ_fric, f_move outside [0, 1], a gap below
        the clearance, per-step pressure statistics out of range, a banding flag that is
        not |P|_min ≤ ΔP_req, a path's last step whose statistics are not its end's."""
        try:
            return self._problem()
        except (KeyError, TypeError, ValueError, IndexError) as e:
            return f"malformed RVE path record ({type(e).__name__}: {e})"

    def _problem(self) -> str | None:
        p = self.end.problem()
        if p is not None:
            return p
        if self.end.analysis != "path":
            return f"the end values' analysis is {self.end.analysis!r}, not 'path'"
        idx = np.asarray(self.rate_index)
        nr = np.asarray(self.end.gamma_dot).size
        nf = int(self.end.setup["cell"]["n_fibres"])
        n = idx.size
        if idx.ndim != 1 or idx.dtype.kind not in "iu" or np.any(np.diff(idx) < 0) or \
                (n and (idx.min() < 0 or idx.max() >= nr)) or np.unique(idx).size != nr:
            return "rate_index must list every rate's steps in turn"
        shapes = {"positions": (n, nf, 2), "spring_force": (n, nf, 2), "area_ratio": (n, 2),
                  "pressure_stats": (n, len(PRESSURE_STATS)), "D_p": (n, nf), "D_s": (n, nf)}
        for k in STEP_ARRAYS:
            a = np.asarray(self.steps[k])
            if a.shape != shapes.get(k, (n,)):
                return f"steps/{k} has shape {a.shape}, expected {shapes.get(k, (n,))}"
            if k not in ("remeshed", "banded", "pressure_stats") and not np.all(np.isfinite(a.astype(float))):
                return f"steps/{k} is not finite"
        p = self._pressure_problem()
        if p is not None:
            return p
        s = self.steps
        for i in range(nr):
            g = np.abs(s["gamma"][idx == i])
            if np.any(np.diff(g) <= 0):
                return f"the strain does not grow along the path of rate {i}"
        tau, tf, Rf = s["tau_RVE"], s["tau_fric"], s["R_f"]
        bad = np.where(tau != 0, np.abs(Rf * tau - tf) > 1e-9 * np.maximum(np.abs(tau), np.abs(tf)), Rf != 0)
        if bad.any():
            return f"steps/R_f is not tau_fric / tau_RVE at step row {int(np.argmax(bad))}"
        fm = s["f_move"]
        if np.any((fm < 0) | (fm > 1)):
            return "steps/f_move is outside [0, 1]"
        c = np.asarray(self.contacts, dtype=float)
        if c.ndim != 2 or c.shape[1] != 4 or not np.all(np.isfinite(c)):
            return f"contacts has shape {c.shape} or is not finite; expected (n, 4)"
        if c.size and (c[:, 0].min() < 0 or c[:, 0].max() >= n or c[:, 3].min() < 0):
            return "contacts names a step row that does not exist or a negative contact force"
        clearance = float(self.end.setup["cell"]["clearance_um"])
        if np.any(s["min_gap"] < clearance * (1 - 1e-6)) or not math.isfinite(clearance):
            return "steps/min_gap falls below the clearance"
        return None

    def _pressure_problem(self) -> str | None:
        """The per-step pressure statistics: area fractions in [0, 1], a mean and a σ ≥ 0
        wherever a sign has area, |P|_min ≥ 0 and (platens) banded = (|P|_min ≤ ΔP_req)."""
        s = self.steps
        ps = np.asarray(s["pressure_stats"], dtype=float)
        if np.asarray(s["banded"]).dtype.kind != "b":
            return "steps/banded is not boolean"
        for c in (0, 3):
            frac = ps[:, c]
            if not np.all(np.isfinite(frac) & (frac >= 0) & (frac <= 1 + 1e-9)):
                return f"steps/pressure_stats {PRESSURE_STATS[c]} is outside [0, 1]"
            some = frac > 0
            if np.any(some & ~(np.isfinite(ps[:, c + 1]) & np.isfinite(ps[:, c + 2]) & (ps[:, c + 2] >= 0))):
                return f"steps/pressure_stats {PRESSURE_STATS[c + 1]}/{PRESSURE_STATS[c + 2]} are not finite"
        pm = np.asarray(s["P_min"], dtype=float)
        if not np.all(np.isfinite(pm) & (pm >= 0)):
            return "steps/P_min is negative or not finite"
        if self.end.setup.get("loading") == "platens" and np.any(np.asarray(s["banded"]) != (pm <= self.end.dP_req)):
            return "steps/banded is not P_min <= dP_req"
        idx = np.asarray(self.rate_index)
        last = np.array([np.nonzero(idx == i)[0][-1] for i in range(np.asarray(self.end.gamma_dot).size)], dtype=int)
        if not np.array_equal(ps[last], np.asarray(self.end.pressure_stats, dtype=float), equal_nan=True):
            return "the last step's steps/pressure_stats are not the end values' pressure_stats"
        return None
