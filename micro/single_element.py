"""The paper's single-element tests of the melt law (sec. 2.1.1, Fig. 3), run through
the finite-element solver.

A square cell of side ``L`` (any length unit: the flows are homogeneous) with the
velocity of a homogeneous flow prescribed on its whole boundary:

* simple shear at engineering rate γ̇:   u = (γ̇ y, 0);
* planar extension at true rate ε̇:     u = (ε̇ x, −ε̇ y) about the cell centre.

From rest, the flow is held at constant rate up to the requested strain and the cell
average stress is measured: η = σ_xy/γ̇ (engineering shear strain γ = γ̇ t) and
η_E = (σ_xx − σ_yy)/ε̇ (true strain ε = ε̇ t). The paper ran one plane-strain element;
the default cell here is ``n × n`` squares split into triangles (n = 2: eight
Taylor–Hood triangles), so that the same test runs unchanged on two MPI ranks. P2
velocity represents these linear fields exactly, so any error seen is the solver's.

A generalized Newtonian law has no memory: its answer does not depend on the strain,
and it is solved once per rate. A viscoelastic law is time-stepped from rest; its
exponential integrator is exact for a constant rate, so ``n_steps`` only sets how many
intermediate states are computed (and checked).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from .fe import MPI, dolfinx
from .checks import positive_array, rates_array
from .melt import MeltLaw
from .progress import progress
from .stokes import MeltFlowSolver

__all__ = ["HomogeneousCell", "SweepResult", "shear_rate_sweep", "strain_sweep", "extension_rate_sweep"]

log = logging.getLogger(__name__)


@dataclass
class SweepResult:
    """FE and closed-form values of one single-element protocol.

    Attributes:
        mode: 'shear' or 'planar-extension'.
        rate: rates (1/s), one per point.
        strain: strain at which each point was measured (engineering shear strain, or
            true strain in extension).
        eta_fe: viscosity from the FE solve, Pa·s (shear η or extensional η_E).
        eta_exact: the law's closed form at the same rate and strain, Pa·s.
        wall_s: wall time of the FE work, s (solver set-up included, JIT excluded once warm).
        provenance: law parameters, mesh size, dofs, ranks, steps.
    """

    mode: str
    rate: np.ndarray
    strain: np.ndarray
    eta_fe: np.ndarray
    eta_exact: np.ndarray
    wall_s: float
    provenance: dict = field(default_factory=dict)

    @property
    def rel_error(self) -> np.ndarray:
        """|η_FE − η_exact| / η_exact at every point."""
        return np.abs(self.eta_fe - self.eta_exact) / self.eta_exact

    def as_dict(self) -> dict:
        return {
            "mode": self.mode,
            "rate_1_per_s": self.rate.tolist(),
            "strain": self.strain.tolist(),
            "eta_fe_Pa_s": self.eta_fe.tolist(),
            "eta_exact_Pa_s": self.eta_exact.tolist(),
            "max_rel_error": float(self.rel_error.max()),
            "wall_s": self.wall_s,
            "provenance": self.provenance,
        }


class HomogeneousCell:
    """A square melt cell under a homogeneous velocity prescribed on its boundary.

    Args:
        law: the melt law.
        n: cells per side (the mesh has 2 n² triangles).
        L: side length (any unit; the results do not depend on it).
        comm: MPI communicator.
    """

    def __init__(self, law: MeltLaw, *, n: int = 2, L: float = 1.0, comm=MPI.COMM_WORLD):
        if int(n) < 1:
            raise ValueError(f"n (cells per side) must be ≥ 1, got {n!r}")
        L = float(positive_array("L", L))
        self.L, self.n, self.law = L, int(n), law
        self.mesh = dolfinx.mesh.create_rectangle(
            comm, [np.array([0.0, 0.0]), np.array([L, L])], [self.n, self.n], dolfinx.mesh.CellType.triangle
        )
        self.solver = MeltFlowSolver(self.mesh, law)
        self.comm = comm

    def provenance(self) -> dict:
        return {
            "law": self.law.parameters(),
            "cells_per_side": self.n,
            "triangles": 2 * self.n * self.n,
            "dofs": self.solver.num_dofs,
            "mpi_ranks": self.comm.size,
            "element": "Taylor-Hood P2/P1",
        }

    def _set_flow(self, mode: str, rate: float) -> None:
        c = 0.5 * self.L
        if mode == "shear":
            self.solver.set_boundary_velocity(lambda x: np.vstack([rate * x[1], 0.0 * x[0]]))
        elif mode == "planar-extension":
            self.solver.set_boundary_velocity(lambda x: np.vstack([rate * (x[0] - c), -rate * (x[1] - c)]))
        else:
            raise ValueError(f"unknown mode {mode!r}; allowed: shear, planar-extension")

    def _measure(self, mode: str, rate: float) -> float:
        s = self.solver.average_stress()
        if mode == "shear":
            return float(s[0, 1] / rate)
        return float((s[0, 0] - s[1, 1]) / rate)

    def run(self, mode: str, rate: float, strains) -> np.ndarray:
        """Start from rest, hold ``rate`` (1/s), return the viscosity (Pa·s) at each
        strain in increasing ``strains``."""
        rate = float(rates_array(rate, "rate"))
        strains = positive_array("strain", strains).ravel()
        if np.any(np.diff(strains) <= 0):
            raise ValueError("strains must be strictly increasing")
        self.solver.reset()
        self._set_flow(mode, rate)
        case = f"{mode} at {rate:g} 1/s"
        if not self.solver.modes:  # no memory: one quasi-static solve answers every strain
            self.solver.solve_steady(case)
            return np.full(strains.shape, self._measure(mode, rate))
        out = np.empty(strains.shape)
        t_prev = 0.0
        for k, s in enumerate(strains):
            t = s / rate
            self.solver.step(t - t_prev, case=f"{case}, strain {s:g}")
            t_prev = t
            out[k] = self._measure(mode, rate)
        return out


def _exact(law: MeltLaw, mode: str, rate, strain):
    if mode == "shear":
        return law.shear_viscosity(rate, strain)
    return law.planar_extensional_viscosity(rate, strain)


def _rate_sweep(law, mode, rates, strain, n_steps, n, comm, show_progress) -> SweepResult:
    rates = rates_array(rates, "rate").ravel()
    strain = float(positive_array("strain", strain))
    if int(n_steps) < 1:
        raise ValueError(f"n_steps must be ≥ 1, got {n_steps!r}")
    cell = HomogeneousCell(law, n=n, comm=comm)
    t0 = time.perf_counter()
    eta = np.empty(rates.shape)
    ladder = strain * np.arange(1, int(n_steps) + 1) / int(n_steps)
    for k, g in enumerate(progress(rates, desc=f"{mode} rates", comm=comm, enable=show_progress)):
        eta[k] = cell.run(mode, g, ladder)[-1]
    wall = time.perf_counter() - t0
    prov = cell.provenance() | {"n_steps": int(n_steps)}
    return SweepResult(mode, rates, np.full(rates.shape, strain), eta, _exact(law, mode, rates, strain), wall, prov)


def shear_rate_sweep(
    law: MeltLaw, rates, *, strain: float = 0.01, n_steps: int = 10, n: int = 2, comm=MPI.COMM_WORLD, show_progress=True
) -> SweepResult:
    """Shear viscosity against engineering shear rate at strain amplitude ``strain``
    (Fig. 3a; the paper used 1 %). ``n_steps`` time steps per ramp (viscoelastic law)."""
    return _rate_sweep(law, "shear", rates, strain, n_steps, n, comm, show_progress)


def extension_rate_sweep(
    law: MeltLaw, rates, *, strain: float = 0.01, n_steps: int = 10, n: int = 2, comm=MPI.COMM_WORLD, show_progress=True
) -> SweepResult:
    """Planar extensional viscosity against true strain rate at true strain ``strain``
    (Fig. 3a, the Trouton-ratio check)."""
    return _rate_sweep(law, "planar-extension", rates, strain, n_steps, n, comm, show_progress)


def strain_sweep(
    law: MeltLaw, strains, *, rate: float = 10.0, mode: str = "shear", n: int = 2, comm=MPI.COMM_WORLD
) -> SweepResult:
    """Viscosity against strain at constant ``rate`` (Fig. 3b: shear to 300 % at 10 1/s,
    engineering strain; extension against true strain)."""
    strains = positive_array("strain", strains).ravel()
    cell = HomogeneousCell(law, n=n, comm=comm)
    t0 = time.perf_counter()
    eta = cell.run(mode, rate, strains)
    wall = time.perf_counter() - t0
    rates = np.full(strains.shape, float(rate))
    return SweepResult(mode, rates, strains, eta, _exact(law, mode, rates, strains), wall, cell.provenance())
