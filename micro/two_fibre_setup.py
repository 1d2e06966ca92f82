"""The parameters of the two-fibre model (paper sec. 2.2, 3.1, Fig. 4): the two fibres
and their periodic cell, the normal load F_N, the friction (Coulomb, or the threshold
spring with friction off) and whether there is melt (:class:`TwoFibreSetup`).
:mod:`micro.two_fibre` solves the model.

Units: µm, µN per µm of fibre (the paper's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["TwoFibreSetup"]


@dataclass(frozen=True)
class TwoFibreSetup:
    """Parameters of the two-fibre model (µm, µN per µm).

    Args:
        d_f: fibre diameter (5 µm).
        d_l: lateral spacing to the periodic neighbour (0.7 µm).
        volume_fraction: sets the cell height (0.62).
        d_cl: contact clearance, the surface gap in contact (0.01 µm).
        F_N: normal force on fibre 2 (0.2 µN per µm), ≥ 0.
        mu_f: Coulomb friction coefficient (0.05), ≥ 0.
        friction: 'coulomb' (friction on) or 'spring' (friction off, threshold spring
            on fibre 2 with F_s = μ_f F_N).
        spring_travel: the travel over which the spring force rises (0.1 µm).
        start_offset: how far left of alignment fibre 2 starts sliding, µm (0.5).
        polymer: with melt (True) or friction only (False).
    """

    d_f: float = 5.0
    d_l: float = 0.7
    volume_fraction: float = 0.62
    d_cl: float = 0.01
    F_N: float = 0.2
    mu_f: float = 0.05
    friction: str = "coulomb"
    spring_travel: float = 0.1
    start_offset: float = 0.5
    polymer: bool = True

    def __post_init__(self):
        for name in ("d_f", "d_l", "volume_fraction", "d_cl", "spring_travel", "start_offset"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")
        for name in ("F_N", "mu_f"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be ≥ 0, got {v!r}")
        if self.friction not in ("coulomb", "spring"):
            raise ValueError(f"friction must be 'coulomb' or 'spring', got {self.friction!r}")
        if self.start_offset >= self.d_f + self.d_cl:
            raise ValueError(f"start_offset = {self.start_offset!r} µm is beyond the contact circle")

    @property
    def h_f(self) -> float:
        """Centre distance at vertical alignment in contact, µm."""
        return self.d_f + self.d_cl

    @property
    def area(self) -> float:
        """A_TwoFibre = cell width × 1 µm, µm²."""
        return self.d_f + self.d_l

    @property
    def F_s(self) -> float:
        """Spring plateau μ_f F_N, µN per µm."""
        return self.mu_f * self.F_N
