"""The FE squeeze model (:mod:`macro.fe_squeeze`): what it solves, the inputs it takes
and how it fails. Every module of the FE squeeze builds on these definitions.

The model
---------
A strip of width 2W and thickness h between two rigid no-slip walls that close at
V = −dh/dt (m/s), quasi-steady incompressible Stokes flow (no inertia) of any
:class:`~macro.laws.ShearLaw` (generalized Newtonian: τ = η(γ̇) 2D, γ̇ = sqrt(2 D:D)).
By symmetry only the quarter x ∈ [0, x_c], y ∈ [0, h/2] is solved; its boundaries
carry the facet tags below:

* x = 0 (:data:`AXIS`) is a symmetry line: u_x = 0, zero shear traction;
* y = 0 (:data:`MID`), the mid-plane, is a symmetry line: u_y = 0, zero shear traction;
* y = h/2 (:data:`WALL`) is the wall, x ∈ [0, x_c]: no slip. The walls move at ±V/2
  about the mid-plane; in the frame of the mid-plane (a Galilean shift, which changes
  nothing for quasi-steady Stokes flow) the upper wall moves at u = (0, −V/2);
* the lateral side (:data:`FREE`), from the mid-plane point (x_m, 0) to the contact
  point (x_c, h/2) on the wall, is a traction-free free surface that moves with the
  flow (:mod:`macro.fe_surface`).

Yield-stress laws are solved in the Papanastasiou form ``law.regularised(m)``:
τ = τ_visc(γ̇) + τ_y(1 − e^{−mγ̇}), m in s, reported with every result
(:func:`solve_law`). The yielded region is where τ_eq = η γ̇ of the computed
(regularised) flow exceeds the τ_y of the unregularised law.

Inputs are checked here (:mod:`micro.checks`, raising :class:`~macro.laws.LawError`);
a solve that cannot go on raises :class:`FEConvergenceError`, naming the case.
Units: SI (m, s, m/s, Pa, Pa·s, 1/s); the mesh sizes are in units of h.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from micro.checks import positive, whole_number
from micro.nonlinear import ConvergenceError

from .laws import LawError, Newtonian, ShearLaw

__all__ = ["FEConvergenceError", "AXIS", "MID", "FREE", "WALL", "QDEG", "check_positive", "check_refinement",
           "check_solver", "check_mesh_size", "check_thinning", "check_history_args", "solve_law", "is_newtonian"]

AXIS, MID, FREE, WALL = 1, 2, 3, 4  # facet tags of the quarter domain
QDEG = 4  # quadrature degree of the non-linear viscous terms


class FEConvergenceError(ConvergenceError):
    """A finite-element solve that did not converge; the message names the case (the
    library's one :class:`~micro.nonlinear.ConvergenceError`, from the FE squeeze)."""


check_positive = partial(positive, error=LawError)  # a number, finite and > 0 (or ≥ 0)


def check_refinement(r) -> int:
    """The free-surface refinement (points per element size at the surface), 1 to 16."""
    if not (isinstance(r, (int, np.integer)) and 1 <= r <= 16):
        raise LawError(f"surface_refinement must be an integer in [1, 16], got {r!r}")
    return int(r)


def check_solver(rtol, max_iter, n_samples=2):
    """The Newton tolerance (relative), its iterations and the profile samples."""
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise LawError(f"max_iter must be an integer ≥ 1, got {max_iter!r}")
    check_positive("rtol", rtol)
    if not (isinstance(n_samples, (int, np.integer)) and n_samples >= 2):
        raise LawError(f"n_samples must be an integer ≥ 2, got {n_samples!r}")


def check_mesh_size(mesh_size) -> float:
    """The element size in units of the thickness h, at most 0.5."""
    ms = check_positive("mesh_size (element size in units of the thickness h)", mesh_size)
    if ms > 0.5:
        raise LawError(f"mesh_size must be ≤ 0.5 (at least one element across the half-thickness), got {ms!r}")
    return ms


def check_thinning(mt):
    """The largest thinning of a sub-step, a fraction of h below 0.5 (None: no limit)."""
    if mt is None:
        return None
    mt = check_positive("max_thinning", mt)
    if mt >= 0.5:
        raise LawError(f"max_thinning must be below 0.5 (a fraction of h per sub-step), got {mt!r}")
    return mt


def check_history_args(t_end, n_steps, mesh_size, save_every):
    """A history's end time (s), output steps, mesh size (per h) and saving interval."""
    t_end = check_positive("t_end", t_end)
    n_steps = whole_number("n_steps", n_steps, error=LawError)
    whole_number("save_every", save_every, error=LawError)
    return t_end, n_steps, check_mesh_size(mesh_size)


def solve_law(law: ShearLaw, m):
    """The law the FE solves (regularised for a yield stress) and the m (s) reported."""
    if not isinstance(law, ShearLaw):
        raise LawError(f"law must be a macro.laws.ShearLaw, got {type(law).__name__}")
    if law.tau_y > 0:
        if m is None:
            raise LawError(f"{type(law).__name__} has a yield stress τ_y = {law.tau_y:g} Pa: give the "
                           "Papanastasiou parameter m (s)")
        m = check_positive("the regularisation parameter m", m)
        return law.regularised(m), m
    if m is not None:
        check_positive("the regularisation parameter m", m)
    return law, None


def is_newtonian(law) -> bool:
    """A Newtonian law: one linear solve, the load proportional to V."""
    return isinstance(law, Newtonian)
