"""The parameters of an RVE experiment (paper sec. 2.3, 3.2): the packing
(:func:`rve_cell`, the paper's 40 × 40 µm NNA packing at ≈ 60 %, or a
:class:`~micro.geometry.PeriodicCell` of one's own), the loading mode and the fibre sets
it makes (North, South, free, on springs), and the friction springs (:class:`RVESetup`).
:mod:`micro.rve` describes the loading modes and solves the experiment.

Units: µm, µN per µm of fibre (the paper's; t = 1 µm nominal thickness), Pa.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from .geometry import GeometryError, PeriodicCell
from .packing import nna_packing

__all__ = ["RVESetup", "rve_cell", "TAU_UNIT"]

#: µN per µm of fibre over µm of cell width → Pa.
TAU_UNIT = 1e6


@functools.lru_cache(maxsize=32)
def _rve_cell(seed, items):
    return nna_packing(seed=seed, **dict(items))


def rve_cell(seed: int = 0, **kw) -> PeriodicCell:
    """The default RVE packing: 40 × 40 µm, NNA, ≈ 60 %, mean diameter 5.2 µm, East/West
    periodic, with a South and a North row of fibres for the platens to grip, grown to
    fill the whole cell (:func:`~micro.packing.nna_packing` with ``edge_rows=True``,
    ``fill='full'``; other keywords are passed on). Cached: the same arguments give the
    same (immutable) cell."""
    kw.setdefault("edge_rows", True)
    kw.setdefault("fill", "full")
    return _rve_cell(int(seed), tuple(sorted(kw.items())))


@dataclass(frozen=True)
class RVESetup:
    """Parameters of the RVE experiment (µm, µN per µm).

    Args:
        cell: the packing (default: :func:`rve_cell` of ``seed``).
        seed: the packing seed when ``cell`` is not given.
        loading: 'platens' (the paper's) or 'periodic' (homogenisation).
        springs: friction springs on (True) or off.
        F_s: the spring threshold μ_f F_N, µN per µm (the paper: 0.01), ≥ 0.
        strain: the strain amplitude γ_RVE at which everything is measured (0.05), > 0.
        north_band, south_band: a fibre whose surface comes within this distance of the
            North (South) side belongs to the North (South) set, µm.
        north_springs: the North fibres carry springs too (True; :mod:`micro.rve` says why).
        rotation: 'prevented' (the paper) or 'free' (torque-free fibres).
        spring_travel: δ_s, the travel over which a spring's force rises to F_s in the
            transient analysis, µm (the paper: 0.1); the quasi-steady analysis uses the
            rigid-plastic limit.
        thickness: nominal thickness t, µm (1).
    """

    cell: PeriodicCell | None = None
    seed: int = 0
    loading: str = "platens"
    springs: bool = True
    F_s: float = 0.01
    strain: float = 0.05
    north_band: float = 1.0
    south_band: float = 1.0
    north_springs: bool = True
    rotation: str = "prevented"
    spring_travel: float = 0.1
    thickness: float = 1.0

    def __post_init__(self):
        if self.loading not in ("platens", "periodic"):
            raise ValueError(f"loading must be 'platens' or 'periodic', got {self.loading!r}")
        if self.rotation not in ("prevented", "free"):
            raise ValueError(f"rotation must be 'prevented' or 'free', got {self.rotation!r}")
        if not (isinstance(self.F_s, (int, float)) and math.isfinite(self.F_s) and self.F_s >= 0):
            raise ValueError(f"the spring threshold F_s must be a finite number ≥ 0, got {self.F_s!r}")
        for name in ("strain", "north_band", "south_band", "thickness", "spring_travel"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if self.cell is None:
            object.__setattr__(self, "cell", rve_cell(self.seed))
        cell = self.cell
        if self.loading == "platens":
            if cell.periodic != (True, False):
                raise ValueError(f"the platens loading needs a cell periodic in x only, got periodic={cell.periodic}")
            n, s = self.north, self.south
            if not n:
                raise GeometryError(f"the packing has no North fibres (none within {self.north_band:g} µm of "
                                    f"y = {cell.Ly:g} µm): the platen grips nothing")
            if not s:
                raise GeometryError(f"the packing has no South fibres (none within {self.south_band:g} µm of y = 0)")
            both = set(n) & set(s)
            if both:
                raise GeometryError(f"fibres {sorted(both)} are in both the North and the South set: the cell is "
                                    "too thin for the bands")
        else:
            if cell.periodic != (True, True):
                raise ValueError(f"the periodic loading needs a cell periodic in x and y, got periodic={cell.periodic}")

    @property
    def north(self) -> list[int]:
        """Indices of the North fibres (platens mode)."""
        c = self.cell
        return [k for k, f in enumerate(c.fibres) if f.y + f.r >= c.Ly - self.north_band]

    @property
    def south(self) -> list[int]:
        """Indices of the South fibres (platens mode)."""
        return [k for k, f in enumerate(self.cell.fibres) if f.y - f.r <= self.south_band]

    @property
    def free(self) -> list[int]:
        """Fibres whose velocity the melt and the springs decide."""
        if self.loading == "periodic":
            return list(range(len(self.cell.fibres)))
        fixed = set(self.north) | set(self.south)
        return [k for k in range(len(self.cell.fibres)) if k not in fixed]

    @property
    def spring_fibres(self) -> list[int]:
        """Fibres with springs (the paper's 44 of 54): the free ones, and the North ones
        if ``north_springs``; empty without springs."""
        if not self.springs:
            return []
        if self.loading == "periodic":
            return self.free
        return sorted(self.free + (self.north if self.north_springs else []))

    @property
    def area(self) -> float:
        """A_RVE = L_x × t, µm²."""
        return self.cell.Lx * self.thickness

    @property
    def d_avg(self) -> float:
        """Mean fibre diameter, µm."""
        return float(np.mean([f.d for f in self.cell.fibres])) if self.cell.fibres else float("nan")

    @property
    def dP_req(self) -> float:
        """ΔP_req = F_s/(d_avg t), Pa: the pressure difference across a fibre that
        overcomes its spring."""
        return self.F_s / (self.d_avg * self.thickness) * TAU_UNIT

    def describe(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "cell"}
        d["cell"] = self.cell.describe()
        d["north"], d["south"] = (self.north, self.south) if self.loading == "platens" else ([], [])
        d["spring_fibres"] = self.spring_fibres
        return d
