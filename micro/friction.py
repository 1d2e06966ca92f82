"""Fibre-fibre friction laws (forces in µN per µm of fibre, displacements in µm).

* :class:`Coulomb`: rate-independent Coulomb friction with coefficient μ_f on a contact
  that keeps the surfaces at the clearance d_cl (the paper's two-fibre contact).
* :class:`ThresholdSpring`: the paper's non-linear "SPRING1" stand-in for friction: the
  force rises linearly over a travel δ_s (0.1 µm in the paper) and then stays at F_s.
  Its rigid-plastic limit (δ_s → 0) is a stick/slip threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Coulomb", "ThresholdSpring"]


def _nonneg(name, v):
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a finite number ≥ 0, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Coulomb:
    """Coulomb friction: sliding force μ_f N opposing the slip, for normal force N ≥ 0.

    Args:
        mu_f: friction coefficient (≥ 0; the paper: 0.05).
    """

    mu_f: float = 0.05

    def __post_init__(self):
        _nonneg("mu_f", self.mu_f)

    def sliding_force(self, normal_force: float) -> float:
        """Magnitude of the friction force while sliding, µN per µm."""
        return self.mu_f * max(0.0, float(normal_force))


@dataclass(frozen=True)
class ThresholdSpring:
    """Force F(u) = F_s · clip(u/δ_s, −1, 1) against the fibre's travel u (µm).

    Args:
        F_s: the plateau (sliding) force, µN per µm (≥ 0; the paper: μ_f F_N = 0.01).
        travel: δ_s, the travel over which the force rises, µm (> 0; the paper: 0.1).
    """

    F_s: float = 0.01
    travel: float = 0.1

    def __post_init__(self):
        _nonneg("F_s", self.F_s)
        if not (math.isfinite(self.travel) and self.travel > 0):
            raise ValueError(f"spring travel must be positive, got {self.travel!r}")

    def force(self, u) -> np.ndarray:
        """Spring force for travel ``u`` (µm), µN per µm, opposing the travel."""
        return self.F_s * np.clip(np.asarray(u, dtype=float) / self.travel, -1.0, 1.0)

    def is_sliding(self, u) -> np.ndarray:
        """True where the travel has reached the plateau (|u| ≥ δ_s)."""
        return np.abs(np.asarray(u, dtype=float)) >= self.travel
