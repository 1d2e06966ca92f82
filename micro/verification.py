"""Closed-form flows that verify the FE melt solver on non-homogeneous fields.

Plane Poiseuille flow of a generalized Newtonian melt between walls at y = ±H driven by
a pressure gradient −G (Pa per length unit): the shear stress is τ_xy = −G y, so the
local rate solves η(γ̇) γ̇ = G |y| and u(y) = ∫_|y|^H γ̇(G s) ds. The FE solution is
computed on the channel with this profile prescribed on its whole boundary (so
the inlet and outlet are exact), which makes the interior a real test of the Newton
solve: the Newtonian predictor gives a parabola, not the shear-thinned profile.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import brentq

from .checks import positive_array
from .melt import GeneralizedNewtonian

__all__ = ["poiseuille_profile", "poiseuille_fe"]


def poiseuille_profile(law: GeneralizedNewtonian, G: float, H: float = 1.0, n: int = 4001):
    """Tabulated exact profile: returns (y, u) on 0 ≤ y ≤ H (u in length-unit/s)."""
    G = float(positive_array("G", G))
    H = float(positive_array("H", H))
    y = np.linspace(0.0, H, n)
    tau = G * y
    hi = 1.0
    while law.viscosity(hi) * hi < tau[-1]:
        hi *= 10.0
        if hi > 1e30:
            raise ValueError(f"the law's shear stress never reaches G·H = {tau[-1]:g} Pa: no steady Poiseuille flow")
    gd = np.array([0.0] + [brentq(lambda g, t=t: law.viscosity(g) * g - t, 0.0, hi, xtol=1e-14, rtol=1e-14)
                           for t in tau[1:]])
    u = cumulative_trapezoid(gd[::-1], y, initial=0.0)[::-1]
    return y, u


def poiseuille_fe(law: GeneralizedNewtonian, G: float, *, H: float = 1.0, Lx: float = 2.0, ny: int = 16, comm=None,
                  quadrature_degree: int = 4):
    """Solve the channel on an (ny/2) × ny triangle mesh; return a dict with the
    relative max velocity error at the P2 dofs, the fitted pressure gradient (Pa per
    length unit), Newton iterations, dofs and wall time (s)."""
    from .fe import MPI, dolfinx
    from .stokes import MeltFlowSolver

    comm = comm or MPI.COMM_WORLD
    y_t, u_t = poiseuille_profile(law, G, H)
    prof = lambda yy: np.interp(np.abs(yy), y_t, u_t)  # noqa: E731
    t0 = time.perf_counter()
    nx = max(1, ny // 2)
    mesh = dolfinx.mesh.create_rectangle(comm, [np.array([0.0, -H]), np.array([Lx, H])], [nx, ny])
    s = MeltFlowSolver(mesh, law, quadrature_degree=quadrature_degree)
    s.set_boundary_velocity(lambda x: np.vstack([prof(x[1]), 0.0 * x[0]]))
    info = s.solve_steady(case=f"Poiseuille G={G:g}, ny={ny}")
    wall = time.perf_counter() - t0
    u = s.w.sub(0).collapse()
    nloc_u = s.V.dofmap.index_map.size_local
    X = s.V.tabulate_dof_coordinates()[:nloc_u]
    ux = u.x.array.reshape(-1, 2)[:nloc_u, 0]
    err = comm.allreduce(float(np.max(np.abs(ux - prof(X[:, 1])), initial=0.0)), op=MPI.MAX) / float(prof(0.0))
    p = s.w.sub(1).collapse()
    nloc = s.Q.dofmap.index_map.size_local
    Xp = s.Q.tabulate_dof_coordinates()[:nloc]
    A = np.c_[Xp[:, 0], np.ones(nloc)]
    AtA = comm.allreduce(A.T @ A, op=MPI.SUM)
    Atb = comm.allreduce(A.T @ p.x.array[:nloc], op=MPI.SUM)
    dpdx = float(np.linalg.solve(AtA, Atb)[0] * s.eta_ref)
    out = {"ny": ny, "quadrature_degree": quadrature_degree, "dofs": s.num_dofs, "newton_iterations": info.iterations, "residual": info.residual,
           "u_max_rel_error": err, "dpdx": dpdx, "dpdx_rel_error": abs(dpdx + G) / G, "wall_s": wall}
    s.destroy()
    return out
