"""The results of the FE squeeze (:mod:`macro.fe_squeeze`): the state at one instant
(:class:`FESqueezeState`), the history of a run (:class:`FESqueezeHistory`, saved to
and loaded from HDF5 with provenance), and the memory a history needs
(:func:`history_bytes`). Plain data: this module imports no FE stack, so a scene check
can size a history without DOLFINx.

Units: SI, per unit depth (m, s, m/s, N/m, 1/s).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from micro.io import read_h5_record, write_h5_record
from micro.provenance import provenance

__all__ = ["FESqueezeState", "FESqueezeHistory", "history_bytes", "run_provenance"]


@dataclass
class FESqueezeState:
    """The FE squeeze at one instant (per unit depth, SI).

    Attributes:
        F: load on one wall across the full width 2W, N/m.
        h, W, V: thickness (m), half-width (m), closing speed (m/s).
        gamma_dot_max: the largest shear rate at a quadrature point, 1/s (mesh-dependent
            near the contact corner, where the free surface meets the no-slip wall).
        yielded_fraction: area fraction with τ_eq > τ_y (1 for a law without yield stress).
        m: Papanastasiou parameter (s) or None; mesh_size: element size / h.
        num_cells, num_dofs, iterations: the mesh and the Newton iterations.
        x_wall, p_wall: the wall pressure p(x, h/2) (m, Pa) at sample points;
        x_mid, p_mid: the mid-plane pressure p(x, 0).
        xq, yq, gamma_dot_q, yielded_q: quadrature points of the quarter (m), shear rate
            there (1/s) and the yielded indicator (0/1).
        provenance: law, parameters, versions, wall time.
    """

    F: float
    h: float
    W: float
    V: float
    gamma_dot_max: float
    yielded_fraction: float
    m: float | None
    mesh_size: float
    num_cells: int
    num_dofs: int
    iterations: int
    x_wall: np.ndarray
    p_wall: np.ndarray
    x_mid: np.ndarray
    p_mid: np.ndarray
    xq: np.ndarray
    yq: np.ndarray
    gamma_dot_q: np.ndarray
    yielded_q: np.ndarray
    provenance: dict = field(default_factory=dict)


@dataclass
class FESqueezeHistory:
    """h(t), W(t), F(t) of the FE squeeze (per unit depth, SI), ``n_steps + 1`` rows.

    Attributes:
        t (s), h (m), V = −dh/dt (m/s), F (load on one wall across the width, N/m).
        W: mean half-width A/(2h) (m; A the whole cross-section's area, 4 × the quarter's).
        x_max: the largest x of the free surface (m); x_contact: the contact point (m).
        gamma_dot_max (1/s), yielded_fraction, area_drift (A/A₀ − 1), flowing (V > 0).
        free_surface: the free-surface points (m) at each row, from the mid-plane to the
            contact point (list of (n_i, 2) arrays, the quarter).
        status: 'ok' (a run that cannot go on raises FEConvergenceError naming the case and
            time; no partial history is returned).
        m (s) or None, mesh_size (element size / h), n_steps, provenance.
    """

    t: np.ndarray
    h: np.ndarray
    W: np.ndarray
    x_max: np.ndarray
    x_contact: np.ndarray
    V: np.ndarray
    F: np.ndarray
    gamma_dot_max: np.ndarray
    yielded_fraction: np.ndarray
    area_drift: np.ndarray
    flowing: np.ndarray
    free_surface: list
    status: str
    m: float | None
    mesh_size: float
    n_steps: int
    provenance: dict = field(default_factory=dict)

    _ARRAYS = {"t": "s", "h": "m", "W": "m", "x_max": "m", "x_contact": "m", "V": "m/s", "F": "N/m",
               "gamma_dot_max": "1/s", "yielded_fraction": "1", "area_drift": "1", "flowing": "bool"}

    def save(self, path) -> Path:
        """HDF5 (atomically: temporary name in the same folder, then os.replace); the
        free surfaces as ``fs_xy`` (all points) and ``fs_offsets`` (row starts)."""
        fs = np.vstack(self.free_surface) if self.free_surface else np.zeros((0, 2))
        offs = np.cumsum([0] + [len(a) for a in self.free_surface])
        arrays = {k: np.asarray(getattr(self, k)) for k in self._ARRAYS}
        arrays["fs_xy"], arrays["fs_offsets"] = fs, offs
        units = {**self._ARRAYS, "fs_xy": "m", "fs_offsets": "1"}
        write_h5_record(path, "fe_squeeze_history", arrays=arrays, units=units,
                        meta={"provenance": self.provenance, "m_s": self.m},
                        attrs={"status": self.status, "mesh_size_per_h": self.mesh_size, "n_steps": self.n_steps})
        return Path(path)

    @classmethod
    def load(cls, path) -> "FESqueezeHistory":
        d = read_h5_record(path, "fe_squeeze_history", arrays=[*cls._ARRAYS, "fs_xy", "fs_offsets"],
                           meta=["provenance", "m_s"], attrs=["status", "mesh_size_per_h", "n_steps"])
        o = d["fs_offsets"]
        fs = [d["fs_xy"][o[i]:o[i + 1]] for i in range(len(o) - 1)]
        return cls(**{k: d[k] for k in cls._ARRAYS}, free_surface=fs, status=str(d["status"]), m=d["m_s"],
                   mesh_size=float(d["mesh_size_per_h"]), n_steps=int(d["n_steps"]), provenance=d["provenance"])


def run_provenance(comm, law, m, mesh_size, **extra) -> dict:
    """The provenance of an FE squeeze result: the law (its description), m (s), the
    mesh size (per h), ``extra`` (counts, wall time in s), versions and ranks."""
    return provenance(comm, law=law.describe(), m_s=m, mesh_size_per_h=mesh_size, **extra)


def history_bytes(n_steps: int, mesh_size: float, surface_refinement: int) -> int:
    """The bytes (a lower bound) that an FE history of ``n_steps`` output steps holds on
    each rank: per recorded step, its ten records (Python floats in lists), the free
    surface (at least its initial points, two floats each, kept in the history and
    joined again when saved), the prescribed gap's arrays (five floats) and the
    history's ten arrays."""
    n_fs = max(2, math.ceil(0.5 / (mesh_size / surface_refinement))) + 1  # fe_surface.initial_surface's points
    per_step = (10 * (8 + sys.getsizeof(1.0)) + (5 + 10) * 8 + sys.getsizeof(np.zeros((n_fs, 2)))
                + 16 * n_fs)
    return (n_steps + 1) * per_step
