"""Plane-strain finite-element squeeze flow of a tape cross-section: a check of the
thin-film model (:mod:`macro.thin_film`) that also shows the unyielded zones and the
edge effects.

The model
---------
A strip of width 2W and thickness h between two rigid no-slip walls that close at
V = −dh/dt (m/s), quasi-steady incompressible Stokes flow (no inertia) of any
:class:`~macro.laws.ShearLaw` (generalized Newtonian: τ = η(γ̇) 2D, γ̇ = sqrt(2 D:D)).
By symmetry only the quarter x ∈ [0, x_c], y ∈ [0, h/2] is solved:

* x = 0 is a symmetry line: u_x = 0, zero shear traction;
* y = 0, the mid-plane, is a symmetry line: u_y = 0, zero shear traction;
* y = h/2 is the wall, x ∈ [0, x_c]: no slip. The walls move at ±V/2 about the
  mid-plane; in the frame of the mid-plane (a Galilean shift, which changes nothing
  for quasi-steady Stokes flow) the upper wall moves at u = (0, −V/2);
* the lateral side, from the mid-plane point (x_m, 0) to the contact point (x_c, h/2)
  on the wall, is a traction-free free surface that moves with the flow.

The load F (N/m) is the force per unit depth that one roller (wall) carries across the
whole width 2W: twice the quarter's wall reaction. It is computed from the discrete
power balance: the wall is the only boundary doing work, so
R(u, p; u) = ∫ 2η D:D − 2∫ p div u = (V/2) F_quarter exactly for the Galerkin
solution (R the residual), which is the wall reaction of the discrete problem.

Discretisation
--------------
Taylor–Hood P2/P1 triangles (DOLFINx), MUMPS LU. Inside, lengths are divided by a
reference length L (h for one instant, h(0) for a history), velocities by the closing
speed V and stresses by η_ref V/L with η_ref = τ(γ̇_ref)/γ̇_ref at the thin-film wall
rate scale γ̇_ref = 3 V W/h², so that the matrices are O(1).

The viscosity η(γ̇) and the tangent coefficient (dτ/dγ̇ − η)/γ̇² are evaluated from the
law's own numpy functions at the quadrature points (a quadrature-element space, γ̇
interpolated there with a :class:`dolfinx.fem.Expression`), so any ShearLaw works,
tables included. A rate floor δ (γ̇_e = sqrt(γ̇² + δ²), δ = 1e-9 γ̇_ref by default)
keeps η finite at rest. A Newtonian law is one linear solve; otherwise Newton's method
with a backtracking line search from the Newtonian (η_ref) predictor, and, if that
fails, continuation in the regularisation parameter (for yield-stress laws) before a
:class:`FEConvergenceError` naming the case is raised.

Yield-stress laws are solved in the Papanastasiou form ``law.regularised(m)``:
τ = τ_visc(γ̇) + τ_y(1 − e^{−mγ̇}), m in s, reported with every result. The yielded
region is where τ_eq = η γ̇ of the computed (regularised) flow exceeds the τ_y of the
unregularised law.

Free surface
------------
A generalized Newtonian law carries no state but the geometry, so the domain is
REMESHED every step (gmsh on rank 0, distributed): its boundary is the polygon
(0, 0) → (x_m, 0) → free-surface polyline → (x_c, h/2) → (0, h/2) → (0, 0). A step
is Heun's method (explicit trapezoid) on the free-surface points: velocity at the
points on the current domain, predicted points and wall, remesh, velocity there,
corrected points. The wall is then put at the new h/2; a point that has crossed it is
put on it, the contact point moves out to where the surface meets the wall (the
material rolls onto the wall) and the points beyond it are dropped. The points are
redistributed (monotone PCHIP in arc length) when their spacing leaves
[0.4, 1.6] × the target. The area drift A(t)/A(0) − 1 is reported.

Units: SI at every public function (m, s, m/s, Pa, Pa·s, 1/s, N/m per unit depth).
"""

from __future__ import annotations

import logging
import math
import shutil
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from micro.checks import positive
from micro.errors import RunError
from micro.nonlinear import ConvergenceError, NewtonOps, newton

from .laws import LawError, ShearLaw

__all__ = ["FEConvergenceError", "FESqueezeState", "FESqueezeHistory", "fe_squeeze", "fe_squeeze_under_gap",
           "fe_squeeze_under_load", "history_bytes"]

log = logging.getLogger(__name__)

_AXIS, _MID, _FREE, _WALL = 1, 2, 3, 4  # facet tags of the quarter domain
_QDEG = 4  # quadrature degree of the non-linear viscous terms


class FEConvergenceError(ConvergenceError):
    """A finite-element solve that did not converge; the message names the case (the
    library's one :class:`~micro.nonlinear.ConvergenceError`, from the FE squeeze)."""


# ------------------------------------------------------------------------------------
# input checks
_pos = partial(positive, error=LawError)  # a number, finite and > 0 (or ≥ 0)


def _check_refinement(r) -> int:
    if not (isinstance(r, (int, np.integer)) and 1 <= r <= 16):
        raise LawError(f"surface_refinement must be an integer in [1, 16], got {r!r}")
    return int(r)


def _check_solver(rtol, max_iter, n_samples=2):
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise LawError(f"max_iter must be an integer ≥ 1, got {max_iter!r}")
    _pos("rtol", rtol)
    if not (isinstance(n_samples, (int, np.integer)) and n_samples >= 2):
        raise LawError(f"n_samples must be an integer ≥ 2, got {n_samples!r}")


def _check_mesh_size(mesh_size) -> float:
    ms = _pos("mesh_size (element size in units of the thickness h)", mesh_size)
    if ms > 0.5:
        raise LawError(f"mesh_size must be ≤ 0.5 (at least one element across the half-thickness), got {ms!r}")
    return ms


def _solve_law(law: ShearLaw, m):
    """The law the FE solves (regularised for a yield stress) and the m reported."""
    if not isinstance(law, ShearLaw):
        raise LawError(f"law must be a macro.laws.ShearLaw, got {type(law).__name__}")
    if law.tau_y > 0:
        if m is None:
            raise LawError(f"{type(law).__name__} has a yield stress τ_y = {law.tau_y:g} Pa: give the "
                           "Papanastasiou parameter m (s)")
        m = _pos("the regularisation parameter m", m)
        return law.regularised(m), m
    if m is not None:
        _pos("the regularisation parameter m", m)
    return law, None


def _is_newtonian(law) -> bool:
    from .laws import Newtonian

    return isinstance(law, Newtonian)


# ------------------------------------------------------------------------------------
# geometry helpers (scaled coordinates)
def _polygon(free: np.ndarray, htop: float) -> np.ndarray:
    """The quarter's boundary polygon: (0,0), the free surface, (0, htop)."""
    return np.vstack([[0.0, 0.0], free, [0.0, htop]])


def _area(free: np.ndarray, htop: float) -> float:
    P = _polygon(free, htop)
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _clip_to_wall(free: np.ndarray, htop: float) -> np.ndarray:
    """Put the wall at y = htop: the first point from the mid-plane at or above it
    becomes the contact point (where the segment before it meets the wall), the
    points beyond are dropped; the mid-plane point is kept at y = 0."""
    P = free.copy()
    P[0, 1] = 0.0
    eps = 1e-12 * max(htop, 1.0)
    above = np.nonzero(P[:, 1] >= htop - eps)[0]
    k = int(above[0]) if above.size else len(P) - 1
    if k == 0:
        raise FEConvergenceError("the free surface reached the wall at the mid-plane point: the tape is fully "
                                 "rolled onto the wall (thickness reduction too large for the step)")
    a, b = P[k - 1], P[k]
    if b[1] > htop and b[1] > a[1]:
        s = (htop - a[1]) / (b[1] - a[1])
        b = a + s * (b - a)
    out = np.vstack([P[:k], [[b[0], htop]]])
    if out[-1, 0] <= 0:
        raise FEConvergenceError("the contact point left the quarter domain (x_c ≤ 0)")
    return out


def _spacing_ok(free: np.ndarray, target: float) -> bool:
    seg = np.hypot(*np.diff(free, axis=0).T)
    return bool(seg.max() <= 1.6 * target and seg.min() >= 0.4 * target)


def _resample(free: np.ndarray, target: float) -> np.ndarray:
    """Points spaced ≈ ``target`` in arc length along the surface (monotone PCHIP in
    arc length for each coordinate: no overshoot across the wall), ends kept."""
    from scipy.interpolate import PchipInterpolator

    seg = np.hypot(*np.diff(free, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-14 * max(target, 1e-300)])
    P = free[keep]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    n = max(3, int(math.ceil(s[-1] / target)))
    snew = np.linspace(0.0, s[-1], n + 1)
    if len(P) < 3:
        out = np.column_stack([np.interp(snew, s, P[:, 0]), np.interp(snew, s, P[:, 1])])
    else:
        out = np.column_stack([PchipInterpolator(s, P[:, 0])(snew), PchipInterpolator(s, P[:, 1])(snew)])
    out[0], out[-1] = P[0], P[-1]
    return out


def _initial_surface(W: float, htop: float, target: float) -> np.ndarray:
    n = max(2, int(math.ceil(htop / target)))
    y = np.linspace(0.0, htop, n + 1)
    return np.column_stack([np.full_like(y, W), y])


# ------------------------------------------------------------------------------------
# the finite-element problem on one mesh
class _QuarterProblem:
    """Taylor–Hood Stokes flow on one mesh of the quarter domain (scaled units)."""

    def __init__(self, comm, free: np.ndarray, htop: float, lc: float, ls: float):
        from micro.fe import dolfinx  # noqa: F401  (the guarded import, before basix and dolfinx)

        import basix.ufl
        import ufl
        from dolfinx import fem
        from dolfinx.fem import petsc as fem_petsc

        self.comm = comm
        self.htop = htop
        self.mesh, ft, self.n_triangles = _mesh_quarter(comm, free, htop, lc, ls)
        msh = self.mesh
        cell = msh.basix_cell()
        P2 = basix.ufl.element("Lagrange", cell, 2, shape=(2,))
        P1 = basix.ufl.element("Lagrange", cell, 1)
        self.W = fem.functionspace(msh, basix.ufl.mixed_element([P2, P1]))
        Qe = basix.ufl.quadrature_element(cell, value_shape=(), scheme="default", degree=_QDEG)
        self.Qs = fem.functionspace(msh, Qe)
        self.eta = fem.Function(self.Qs, name="eta_hat")
        self.c = fem.Function(self.Qs, name="tangent_hat")
        self.gd = fem.Function(self.Qs, name="gamma_dot_hat")
        self.w = fem.Function(self.W, name="state")
        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(self.W)
        du, dp = ufl.TrialFunctions(self.W)
        D, Dv, Ddu = ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v)), ufl.sym(ufl.grad(du))
        dxq = ufl.dx(domain=msh, metadata={"quadrature_degree": _QDEG, "quadrature_rule": "default"})
        dx = ufl.dx(domain=msh)
        eta, c = self.eta, self.c
        self.R = fem.form(ufl.inner(2 * eta * D, Dv) * dxq - p * ufl.div(v) * dx - q * ufl.div(u) * dx)
        self.J = fem.form((ufl.inner(2 * eta * Ddu, Dv) + 4 * c * ufl.inner(D, Ddu) * ufl.inner(D, Dv)) * dxq
                          - dp * ufl.div(v) * dx - q * ufl.div(du) * dx)
        self.diss = fem.form(ufl.inner(2 * eta * D, D) * dxq - 2 * p * ufl.div(u) * dx)
        self.one_q = fem.Function(self.Qs)
        self.one_q.x.array[:] = 1.0
        self.ind = fem.Function(self.Qs, name="yielded")
        self.area_form = fem.form(self.one_q * dxq)
        self.yield_form = fem.form(self.ind * dxq)
        self.gd_expr = fem.Expression(ufl.sqrt(2 * ufl.inner(D, D)), self.Qs.element.interpolation_points)
        self.x_expr = fem.Expression(ufl.SpatialCoordinate(msh), self.Qs.element.interpolation_points)

        msh.topology.create_connectivity(1, 2)
        V0, _ = self.W.sub(0).collapse()
        Vx, _ = self.W.sub(0).sub(0).collapse()
        Vy, _ = self.W.sub(0).sub(1).collapse()
        self.V0 = V0
        dofs_axis = fem.locate_dofs_topological((self.W.sub(0).sub(0), Vx), 1, ft.find(_AXIS))
        dofs_mid = fem.locate_dofs_topological((self.W.sub(0).sub(1), Vy), 1, ft.find(_MID))
        dofs_wall = fem.locate_dofs_topological((self.W.sub(0), V0), 1, ft.find(_WALL))
        uw = fem.Function(V0)
        uw.interpolate(lambda x: np.vstack([np.zeros_like(x[0]), np.full_like(x[0], -0.5)]))
        self.bcs = [fem.dirichletbc(fem.Function(Vx), dofs_axis, self.W.sub(0).sub(0)),
                    fem.dirichletbc(fem.Function(Vy), dofs_mid, self.W.sub(0).sub(1)),
                    fem.dirichletbc(uw, dofs_wall, self.W.sub(0))]
        self._fem, self._fem_petsc = fem, fem_petsc
        self.A = fem_petsc.create_matrix(self.J)
        self.b = fem_petsc.create_vector(self.W)
        self.dx = self.b.duplicate()
        from micro.fe import PETSc, direct_solver

        self.PETSc = PETSc
        self.ksp = direct_solver(comm, "fesqueeze_")  # MUMPS LU; a user's -fesqueeze_* options win
        self.n_cells_local = msh.topology.index_map(2).size_local
        self.n_q_owned = self.Qs.dofmap.index_map.size_local * self.Qs.dofmap.index_map_bs
        self.num_cells = msh.topology.index_map(2).size_global
        self.num_dofs = self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs
        self.area = comm.allreduce(fem.assemble_scalar(self.area_form))
        self._tree = None
        self._ref_residual = None

    # --- material update at the quadrature points --------------------------------
    def set_material(self, law, rate_scale, eta_ref, floor_hat, newtonian=False):
        """η̂ and the tangent coefficient ĉ at the quadrature points from the current
        state (scaled rates × ``rate_scale`` = 1/s)."""
        if newtonian:
            self.eta.x.array[:] = float(law.eta(np.array([1.0]))[0]) / eta_ref
            self.c.x.array[:] = 0.0
            return
        self.gd.interpolate(self.gd_expr)
        g = np.sqrt(self.gd.x.array ** 2 + floor_hat ** 2) * rate_scale
        problem = None
        try:
            tau = law.tau(g)
            eta = tau / g
            dtau = np.maximum(law.dtau(g), 1e-8 * eta)  # a flat stretch of τ(γ̇) keeps a tangent
            if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(dtau))):
                problem = "the law gave a non-finite viscosity at the quadrature points"
        except LawError as e:  # e.g. a table law asked beyond its rates
            problem = f"the law refused the local shear rates ({e})"
        # decided together: a rank that raised alone would leave the others in a collective
        problems = self.comm.allgather(problem)
        if any(problems):
            raise FEConvergenceError(next(p for p in problems if p))
        self.eta.x.array[:] = eta / eta_ref
        self.c.x.array[:] = (dtau - eta) / g ** 2 * rate_scale ** 2 / eta_ref

    def residual(self) -> float:
        fem_petsc, PETSc = self._fem_petsc, self.PETSc
        with self.b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(self.b, self.R)
        self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(self.b, self.bcs, x0=self.w.x.petsc_vec, alpha=-1.0)
        return self.b.norm()

    def factorise(self):
        self.A.zeroEntries()
        self._fem_petsc.assemble_matrix(self.A, self.J, bcs=self.bcs)
        self.A.assemble()
        self.ksp.setOperators(self.A)

    def direction(self, case):
        self.ksp.solve(self.b, self.dx)
        if self.ksp.getConvergedReason() < 0:
            raise FEConvergenceError(f"{case}: linear solve failed (PETSc reason {self.ksp.getConvergedReason()})")

    def update(self, alpha):
        self.w.x.petsc_vec.axpy(-alpha, self.dx)
        self.w.x.scatter_forward()

    def apply_bcs(self):
        for bc in self.bcs:
            bc.set(self.w.x.array)
        self.w.x.scatter_forward()

    def reference_residual(self) -> float:
        """The residual norm of the lifted boundary data (zero state, wall velocity
        imposed) with η̂ = 1: the load scale of the Newton tolerance. It is the same
        for every speed in scaled units, so it is computed once per mesh."""
        if self._ref_residual is None:
            keep = self.w.x.array.copy()
            eta, c = self.eta.x.array.copy(), self.c.x.array.copy()
            self.w.x.array[:] = 0.0
            self.eta.x.array[:] = 1.0
            self.c.x.array[:] = 0.0
            self.apply_bcs()
            r = self.residual()  # the interior residual of the lifted boundary data
            self.w.x.array[:] = keep
            self.w.x.scatter_forward()
            self.eta.x.array[:], self.c.x.array[:] = eta, c
            self._ref_residual = max(r, 1e-300)
        return self._ref_residual

    def dissipation_hat(self) -> float:
        return self.comm.allreduce(self._fem.assemble_scalar(self.diss))

    # --- point evaluation, gathered over the ranks ---------------------------------
    def velocity_at(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled velocity at the scaled points ``pts`` (n, 2), and the distance of each
        point from the mesh (0 inside). Each rank evaluates at its closest owned cell;
        the nearest rank's value is kept (ties: the lowest rank)."""
        from micro.fe import dolfinx

        geo = dolfinx.geometry
        msh = self.mesh
        n = len(pts)
        X = np.zeros((n, 3))
        X[:, :2] = pts
        vals = np.zeros((n, 2))
        dist = np.full(n, np.inf)
        if self.n_cells_local > 0:
            if self._tree is None:
                owned = np.arange(self.n_cells_local, dtype=np.int32)
                self._tree = (geo.bb_tree(msh, 2, entities=owned), geo.create_midpoint_tree(msh, 2, owned))
            cells = geo.compute_closest_entity(self._tree[0], self._tree[1], msh, X).astype(np.int32)
            ok = cells >= 0
            if np.any(ok):
                d2 = geo.squared_distance(msh, 2, cells[ok], X[ok])
                dist[ok] = np.sqrt(np.maximum(d2, 0.0))
                u = self.w.sub(0).collapse()
                vals[ok] = u.eval(X[ok], cells[ok])[:, :2]
        allv = self.comm.allgather(vals)
        alld = np.array(self.comm.allgather(dist))
        best = np.argmin(alld, axis=0)
        out = np.array([allv[r][i] for i, r in enumerate(best)])
        return out, alld[best, np.arange(n)]

    def quadrature_fields(self, law_exact, rate_scale):
        """γ̇ (1/s) and the yielded indicator at the owned quadrature points, and the
        yielded area fraction (τ_eq = η γ̇ > τ_y of the unregularised law)."""
        self.gd.interpolate(self.gd_expr)
        g = self.gd.x.array * rate_scale
        ty = law_exact.tau_y
        if ty > 0:
            tau_eq = self.eta.x.array * self._eta_ref * g
            self.ind.x.array[:] = (tau_eq > ty).astype(float)
        else:
            self.ind.x.array[:] = 1.0
        frac = self.comm.allreduce(self._fem.assemble_scalar(self.yield_form)) / self.area
        gmax = self.comm.allreduce(float(g[: self.n_q_owned].max()) if self.n_q_owned else 0.0, op=_mpi_max())
        return g, frac, gmax

    def destroy(self):
        for o in (self.ksp, self.A, self.b, self.dx):
            o.destroy()


def _mpi_max():
    from micro.fe import MPI

    return MPI.MAX


def _mpi_min():
    from micro.fe import MPI

    return MPI.MIN


def _mesh_quarter(comm, free: np.ndarray, htop: float, lc: float, ls: float):
    """gmsh (rank 0) triangulation of the quarter polygon, element size ``lc``
    (scaled) graded to ``ls`` at the free-surface points (a mesh node at each),
    distributed over ``comm``; returns (mesh, facet tags, triangles)."""
    from micro.fe import dolfinx
    from micro.gmsh_session import gmsh_model

    n_tri, err = 0, None
    if comm.rank == 0:
        with gmsh_model("fe_squeeze_quarter") as gmsh:
            geo = gmsh.model.geo
            p0 = geo.addPoint(0.0, 0.0, 0.0, lc)
            pf = [geo.addPoint(float(x), float(y), 0.0, ls) for x, y in free]
            pt = geo.addPoint(0.0, htop, 0.0, lc)
            mid = geo.addLine(p0, pf[0])
            fs = [geo.addLine(pf[i], pf[i + 1]) for i in range(len(pf) - 1)]
            wall = geo.addLine(pf[-1], pt)
            axis = geo.addLine(pt, p0)
            loop = geo.addCurveLoop([mid, *fs, wall, axis])
            surf = geo.addPlaneSurface([loop])
            geo.synchronize()
            gmsh.model.addPhysicalGroup(1, [axis], _AXIS, name="axis")
            gmsh.model.addPhysicalGroup(1, [mid], _MID, name="mid-plane")
            gmsh.model.addPhysicalGroup(1, fs, _FREE, name="free surface")
            gmsh.model.addPhysicalGroup(1, [wall], _WALL, name="wall")
            gmsh.model.addPhysicalGroup(2, [surf], 1, name="tape")
            # size ls on and near the free surface, growing to lc over half the thickness
            fld = gmsh.model.mesh.field
            dist = fld.add("Distance")
            fld.setNumbers(dist, "CurvesList", fs)
            fld.setNumber(dist, "Sampling", 20)
            thr = fld.add("Threshold")
            fld.setNumber(thr, "InField", dist)
            fld.setNumber(thr, "SizeMin", ls)
            fld.setNumber(thr, "SizeMax", lc)
            fld.setNumber(thr, "DistMin", 0.5 * ls)
            fld.setNumber(thr, "DistMax", htop)
            fld.setAsBackgroundMesh(thr)
            gmsh.option.setNumber("Mesh.MeshSizeMin", ls)
            gmsh.option.setNumber("Mesh.MeshSizeMax", lc)
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.Algorithm", 6)
            try:
                gmsh.model.mesh.generate(2)
                _, tags, _ = gmsh.model.mesh.getElements(2)
                n_tri = int(sum(len(t) for t in tags))
                if n_tri == 0:
                    err = "gmsh produced no triangles for the free-surface polygon"
            except Exception as e:  # noqa: BLE001 - told to every rank below
                err = f"gmsh failed on the free-surface polygon: {e}"
            # every rank learns whether rank 0 has a mesh, so none waits in the distribution
            if comm.bcast(err, root=0) is None:
                data = dolfinx.io.gmsh.model_to_mesh(gmsh.model, comm, 0, gdim=2)
    else:
        err = comm.bcast(None, root=0)
        if err is None:
            data = dolfinx.io.gmsh.model_to_mesh(None, comm, 0, gdim=2)
    if err is not None:
        raise FEConvergenceError(f"{err} (free surface from ({free[0][0]:.4g}, {free[0][1]:.4g}) to "
                                 f"({free[-1][0]:.4g}, {free[-1][1]:.4g}), wall at {htop:.4g}, scaled units)")
    return data.mesh, data.facet_tags, comm.bcast(n_tri, root=0)


# ------------------------------------------------------------------------------------
# one quasi-steady solve
@dataclass
class _Solve:
    F: float  # N/m, full width, one wall
    gamma_dot_max: float
    yielded_fraction: float
    iterations: int
    u_free: np.ndarray  # physical velocity at the free-surface points, m/s
    problem: _QuarterProblem
    rate_scale: float
    eta_ref: float


def _newton(prob: _QuarterProblem, law, rate_scale, eta_ref, floor_hat, *, rtol, max_iter, case, start_newtonian):
    """Newton with a backtracking line search and secant (Picard) steps where it stalls
    (:func:`micro.nonlinear.newton`), from the Newtonian predictor or from the current
    state; returns the iterations. Raises FEConvergenceError."""
    if start_newtonian:  # predictor: η = η_ref everywhere
        prob.w.x.array[:] = 0.0
        prob.apply_bcs()
        prob.eta.x.array[:] = 1.0
        prob.c.x.array[:] = 0.0
        prob.residual()
        prob.factorise()
        prob.direction(case)
        prob.update(1.0)
    else:
        prob.apply_bcs()
    scale = prob.reference_residual()
    prob.set_material(law, rate_scale, eta_ref, floor_hat)
    r = prob.residual()
    if not math.isfinite(r):
        raise FEConvergenceError(f"{case}: non-finite residual at the start of Newton")

    def material_and_residual():
        prob.set_material(law, rate_scale, eta_ref, floor_hat)
        return prob.residual()

    def secant():  # the secant viscosity alone: a descent direction for any monotone law
        prob.c.x.array[:] = 0.0
        prob.residual()

    ops = NewtonOps(prob.factorise, lambda: prob.direction(case), prob.update, material_and_residual,
                    prob.w.x.petsc_vec, prob.w.x.scatter_forward, secant=secant)
    k, _ = newton(ops, r, scale, rtol=rtol, max_iter=max_iter, case=case, halvings=16, picard=True,
                  error=FEConvergenceError, logger=log)
    return k


def _solve(prob: _QuarterProblem, law_exact, law_solve, m, *, V, L, W_ref, h, rtol, max_iter, case,
           warm=False, rate_floor=1e-9) -> _Solve:
    """Solve on ``prob`` for the closing speed V (m/s), reference length L (m)."""
    gd_ref = 3.0 * V * W_ref / h ** 2
    eta_ref = float(law_solve.tau(np.array([gd_ref]))[0]) / gd_ref
    if not (math.isfinite(eta_ref) and eta_ref > 0):
        raise FEConvergenceError(f"{case}: the law has no positive viscosity at the reference rate {gd_ref:g} 1/s")
    rate_scale = V / L
    floor_hat = rate_floor * gd_ref / rate_scale
    prob._eta_ref = eta_ref
    if _is_newtonian(law_solve):
        prob.w.x.array[:] = 0.0
        prob.apply_bcs()
        prob.set_material(law_solve, rate_scale, eta_ref, floor_hat, newtonian=True)
        prob.residual()
        prob.factorise()
        prob.direction(case)
        prob.update(1.0)
        its = 1
    else:
        try:
            its = _newton(prob, law_solve, rate_scale, eta_ref, floor_hat, rtol=rtol, max_iter=max_iter,
                          case=case, start_newtonian=not warm)
        except FEConvergenceError as first:
            if m is None:
                raise
            # continuation in m from a weak regularisation (m γ̇_ref = 1) up to m
            log.info("%s: Newton failed (%s); continuation in m", case, first)
            m0 = 1.0 / gd_ref
            if m0 >= m:  # m is already weak (m γ̇_ref ≤ 1): there is nothing to continue from
                raise
            ms = np.geomspace(m0, m, max(2, int(math.ceil(math.log10(max(m / m0, 10.0)) * 2)) + 1))
            its = 0
            for j, mj in enumerate(ms):
                lj = law_exact.regularised(float(mj))
                try:
                    its += _newton(prob, lj, rate_scale, eta_ref, floor_hat, rtol=rtol, max_iter=max_iter,
                                   case=f"{case} (continuation m = {mj:.3g} s)", start_newtonian=(j == 0))
                except FEConvergenceError as e:
                    raise FEConvergenceError(f"{case}: did not converge, even with continuation in m: {e}") from e
    if not prob.comm.allreduce(bool(np.all(np.isfinite(prob.w.x.array))), op=_mpi_min()):
        raise FEConvergenceError(f"{case}: non-finite solution")
    if _is_newtonian(law_solve):
        prob.gd.interpolate(prob.gd_expr)
    else:
        prob.set_material(law_solve, rate_scale, eta_ref, floor_hat)
    diss = prob.dissipation_hat()
    F = 4.0 * eta_ref * V * diss  # 2 × (quarter wall reaction) = 2 × Diss/(V/2), Diss = η_ref V² diss
    if not math.isfinite(F):
        raise FEConvergenceError(f"{case}: non-finite load")
    _, frac, gmax = prob.quadrature_fields(law_exact, rate_scale)
    return _Solve(F=F, gamma_dot_max=gmax, yielded_fraction=frac, iterations=its, u_free=np.zeros((0, 2)),
                  problem=prob, rate_scale=rate_scale, eta_ref=eta_ref)


# ------------------------------------------------------------------------------------
# results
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
        from micro.io import write_h5_record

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
        from micro.io import read_h5_record

        d = read_h5_record(path, "fe_squeeze_history", arrays=[*cls._ARRAYS, "fs_xy", "fs_offsets"],
                           meta=["provenance", "m_s"], attrs=["status", "mesh_size_per_h", "n_steps"])
        o = d["fs_offsets"]
        fs = [d["fs_xy"][o[i]:o[i + 1]] for i in range(len(o) - 1)]
        return cls(**{k: d[k] for k in cls._ARRAYS}, free_surface=fs, status=str(d["status"]), m=d["m_s"],
                   mesh_size=float(d["mesh_size_per_h"]), n_steps=int(d["n_steps"]), provenance=d["provenance"])


def _provenance(comm, law, m, mesh_size, **extra):
    from micro.provenance import provenance

    return provenance(comm, law=law.describe(), m_s=m, mesh_size_per_h=mesh_size, **extra)


SERIES_NAME = "fe_squeeze_series.xdmf"  # the time series of the saved steps, for ParaView and pyvista


def _single_grid_xdmf(dolfinx_xml: str, name: str) -> tuple[str, list]:
    """The XDMF that DOLFINx wrote for one mesh and its functions (the mesh as one grid,
    each function as a temporal collection of its own that includes the mesh by an
    XPointer) rewritten as ONE uniform grid: the topology, the geometry and every field
    as an attribute, pointing to the same HDF5 datasets. That is the form meshio.read
    accepts (one grid, no XInclude, no Time) and ParaView reads. Returns the XML and the
    grid's children (Topology, Geometry, Attributes) for the time series."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(dolfinx_xml)
    domain = root.find("Domain")
    mesh_grid = next(g for g in domain.findall("Grid") if g.get("GridType") == "Uniform")
    parts = [mesh_grid.find("Topology"), mesh_grid.find("Geometry")]
    for coll in domain.findall("Grid"):
        if coll.get("GridType") == "Collection":
            parts.extend(coll.iter("Attribute"))
    if any(p is None for p in parts[:2]) or len(parts) < 3:
        raise RunError(f"the field file {name}: DOLFINx wrote no mesh or no field (unexpected XDMF layout)")
    xdmf = ET.Element("Xdmf", Version="3.0")
    grid = ET.SubElement(ET.SubElement(xdmf, "Domain"), "Grid", Name=name, GridType="Uniform")
    grid.extend(parts)
    ET.indent(xdmf)
    return '<?xml version="1.0"?>\n' + ET.tostring(xdmf, encoding="unicode") + "\n", parts


def _series_xdmf(steps: list) -> str:
    """The temporal collection of the saved steps (index, t (s), grid parts), each step
    a whole grid with its own mesh (the mesh changes every step) and its Time: what
    ParaView and pyvista read as one time series. The steps' grids carry no GridType
    (XDMF's default, Uniform): meshio's TimeSeriesReader, which supports one mesh for
    all steps only, then refuses the file instead of pairing the first step's mesh with
    later steps' fields; meshio reads each step's own file (``fe_squeeze_NNNN.xdmf``)."""
    import xml.etree.ElementTree as ET

    xdmf = ET.Element("Xdmf", Version="3.0")
    coll = ET.SubElement(ET.SubElement(xdmf, "Domain"), "Grid", Name="fe_squeeze", GridType="Collection",
                         CollectionType="Temporal")
    for index, t, parts in steps:
        g = ET.SubElement(coll, "Grid", Name=f"fe_squeeze_{index:04d}")
        ET.SubElement(g, "Time", Value=repr(float(t)))
        g.extend(parts)
    ET.indent(xdmf)
    return '<?xml version="1.0"?>\n' + ET.tostring(xdmf, encoding="unicode") + "\n"


def _write_fields(out_dir, index, t, sol: _Solve, L, law_exact, series: list | None = None) -> list:
    """One field file per saved step (the mesh changes every step): velocity (m/s) and
    pressure (Pa) as P1 point data, γ̇ (1/s) and the yielded indicator as cell data
    (DG0), on coordinates in m, in ``fe_squeeze_NNNN.xdmf`` + ``.h5`` (one grid; the
    HDF5 root has the step's ``time_s`` and ``step``), then the time series of the
    steps saved so far, ``series`` with this one (:data:`SERIES_NAME`). Returns the
    series (its entries are rank 0's; the other ranks get an empty list)."""
    from micro.fe import MPI, dolfinx

    import ufl
    from dolfinx import fem

    from micro.collective import on_rank0
    from micro.io import WriteError, atomic_path

    prob = sol.problem
    msh = prob.mesh
    comm = prob.comm
    out_dir = Path(out_dir)
    U = sol.rate_scale * L
    V1 = fem.functionspace(msh, ("Lagrange", 1, (2,)))
    Q1 = fem.functionspace(msh, ("Lagrange", 1))
    D0 = fem.functionspace(msh, ("DG", 0))
    uf = fem.Function(V1, name="velocity_m_per_s")
    uf.interpolate(prob.w.sub(0).collapse())
    uf.x.array[:] *= U
    pf = fem.Function(Q1, name="pressure_Pa")
    pf.interpolate(prob.w.sub(1).collapse())
    pf.x.array[:] *= prob._eta_ref * U / L
    u = prob.w.sub(0)
    gd = fem.Function(D0, name="gamma_dot_1_per_s")
    gd.interpolate(fem.Expression(ufl.sqrt(2 * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(u)))),
                                  D0.element.interpolation_points))
    gd.x.array[:] *= sol.rate_scale
    yl = fem.Function(D0, name="yielded")
    if law_exact.tau_y > 0:
        law_solve = law_exact.regularised(sol._m) if getattr(sol, "_m", None) else law_exact
        g = np.maximum(gd.x.array, 1e-300)
        yl.x.array[:] = (law_solve.tau(g) > law_exact.tau_y).astype(float)
    else:
        yl.x.array[:] = 1.0
    # written whole in a temporary directory, then renamed: the heavy data first, the
    # .xdmf (the file a reader opens, which names the .h5) last, so a crash leaves no
    # half-written pair under the final names
    name = f"fe_squeeze_{index:04d}"
    tmp_dir = out_dir / f".{name}.tmp"

    def folders():  # rank 0; a failure (a file in the way, a full disk) is raised on every rank
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(tmp_dir, ignore_errors=True)  # what a crashed earlier write left
            tmp_dir.mkdir()
        except OSError as e:
            raise WriteError(tmp_dir, f"the field folder cannot be made ({e.strerror or e})") from None

    on_rank0(comm, folders)
    msh.geometry.x[:] *= L
    failed = None
    try:
        with dolfinx.io.XDMFFile(prob.comm, str(tmp_dir / f"{name}.xdmf"), "w") as xf:
            xf.write_mesh(msh)
            for f in (uf, pf, gd, yl):
                xf.write_function(f, t)
    except (RuntimeError, OSError) as e:  # DOLFINx's HDF5 writer on a full disk: "Failed to close HDF5 file"
        failed = f"{type(e).__name__}: {e}"
    finally:
        msh.geometry.x[:] /= L
    failed = comm.allreduce([failed] if failed else [], op=MPI.SUM)  # decided on every rank
    series = list(series or [])

    def finish():  # rank 0: the one-grid .xdmf, the step's time, the final names, the series
        try:
            if failed:
                raise WriteError(out_dir / f"{name}.h5", f"the field file could not be written ({failed[0]}; a full "
                                 "disk, a quota or a file-size limit)")
            import io

            import h5py

            from micro.io import write_bytes

            text, parts = _single_grid_xdmf((tmp_dir / f"{name}.xdmf").read_text(), name)
            # the step's time on the HDF5 root, added in memory: HDF5 itself never writes
            # to the disk again (it does not survive a failed write: micro.io)
            buf = io.BytesIO((tmp_dir / f"{name}.h5").read_bytes())
            with h5py.File(buf, "r+") as h:
                h.attrs["time_s"], h.attrs["step"] = float(t), int(index)
            (out_dir / f"{name}.xdmf").unlink(missing_ok=True)  # no old .xdmf beside a new .h5
            write_bytes(out_dir / f"{name}.h5", buf.getvalue())
            write_bytes(out_dir / f"{name}.xdmf", text.encode())
            series.append((index, t, parts))
            with atomic_path(out_dir / SERIES_NAME) as tmp:
                tmp.write_text(_series_xdmf(series))
        except OSError as e:
            raise WriteError(out_dir / f"{name}.xdmf", f"the field file or {SERIES_NAME} could not be written: "
                             f"{e}") from None
        finally:
            shutil.rmtree(tmp_dir, ignore_errors=True)

    on_rank0(comm, finish)  # any failure of rank 0's (an unreadable file, an interrupt) on every rank
    return series


# ------------------------------------------------------------------------------------
# public drivers
def _comm(comm):
    from micro.fe import MPI

    return comm or MPI.COMM_WORLD


def fe_squeeze(law: ShearLaw, h: float, W: float, V: float, *, mesh_size: float = 0.1, m: float | None = None,
               surface_refinement: int = 4,
               rtol: float = 1e-10, max_iter: int = 60, n_samples: int = 101, out_dir=None,
               comm=None) -> FESqueezeState:
    """The FE squeeze at one instant, on the rectangle x ∈ [0, W], y ∈ [0, h/2]
    (quarter of the strip, free surface straight at x = W).

    Args:
        law: any ShearLaw; a yield-stress law is solved as ``law.regularised(m)``.
        h: thickness (m); W: half-width (m); V: closing speed −dh/dt > 0 (m/s).
        mesh_size: element size in units of h (≤ 0.5).
        surface_refinement: the free-surface points (mesh nodes) are spaced
            mesh_size × h / surface_refinement, the mesh graded to that size there.
        m: Papanastasiou parameter (s), required for a law with a yield stress.
        rtol: Newton tolerance on the residual norm, relative to the residual of the lifted
            wall data with the reference viscosity (the load scale); max_iter: Newton
            iterations (Picard steps taken where Newton stalls have their own budget).
        n_samples: points of the wall and mid-plane pressure profiles.
        out_dir: if given, the fields as ``fe_squeeze_0000.xdmf`` (+ ``.h5``) there, and
            ``fe_squeeze_series.xdmf`` (a series of one), see :func:`fe_squeeze_under_gap`.

    Returns:
        :class:`FESqueezeState`; F is the load on one wall across the width 2W (N/m),
        comparable with :func:`macro.thin_film.squeeze`.

    Raises:
        LawError: bad inputs (non-positive h, W, V or m, a yield law without m, ...).
        FEConvergenceError: the solve did not converge (names the case).
    """
    t0 = time.perf_counter()
    h, W, V = _pos("the thickness h", h), _pos("the half-width W", W), _pos("the closing speed V", V)
    ms = _check_mesh_size(mesh_size)
    _check_solver(rtol, max_iter, n_samples)
    law_solve, m = _solve_law(law, m)
    comm = _comm(comm)
    L = h
    sr = _check_refinement(surface_refinement)
    free = _initial_surface(W / L, 0.5, ms / sr)
    case = f"FE squeeze of {type(law).__name__} at h = {h:g} m, W = {W:g} m, V = {V:g} m/s, m = {m}"
    prob = _QuarterProblem(comm, free, 0.5, ms, ms / sr)
    try:
        sol = _solve(prob, law, law_solve, m, V=V, L=L, W_ref=W, h=h, rtol=rtol, max_iter=max_iter, case=case)
        sol._m = m
        xs = np.linspace(0.0, W / L, n_samples)
        p_scale = sol.eta_ref * V / L
        pw = _pressure_at(prob, np.column_stack([xs, np.full_like(xs, 0.5)])) * p_scale
        pm = _pressure_at(prob, np.column_stack([xs, np.zeros_like(xs)])) * p_scale
        g, _, _ = prob.quadrature_fields(law, sol.rate_scale)
        xq, gq, iq = _gather_quadrature(prob, g)
        if out_dir is not None:
            _write_fields(out_dir, 0, 0.0, sol, L, law)  # a series of one
        state = FESqueezeState(
            F=sol.F, h=h, W=W, V=V, gamma_dot_max=sol.gamma_dot_max, yielded_fraction=sol.yielded_fraction, m=m,
            mesh_size=ms, num_cells=prob.num_cells, num_dofs=prob.num_dofs, iterations=sol.iterations,
            x_wall=xs * L, p_wall=pw, x_mid=xs * L, p_mid=pm, xq=xq[:, 0] * L, yq=xq[:, 1] * L, gamma_dot_q=gq,
            yielded_q=iq)
    finally:
        prob.destroy()
    state.provenance = _provenance(comm, law, m, ms, num_cells=state.num_cells, num_dofs=state.num_dofs,
                                   newton_iterations=state.iterations, wall_s=time.perf_counter() - t0)
    log.info("%s: F = %.6g N/m (%d cells, %d dofs, %d Newton its)", case, state.F, state.num_cells, state.num_dofs,
             state.iterations)
    return state


def _pressure_at(prob: _QuarterProblem, pts: np.ndarray) -> np.ndarray:
    """Scaled pressure at scaled points, gathered (nearest owned cell, lowest rank)."""
    from micro.fe import dolfinx

    geo = dolfinx.geometry
    msh = prob.mesh
    n = len(pts)
    X = np.zeros((n, 3))
    X[:, :2] = pts
    vals = np.zeros(n)
    dist = np.full(n, np.inf)
    if prob.n_cells_local > 0:
        owned = np.arange(prob.n_cells_local, dtype=np.int32)
        tree, mid = geo.bb_tree(msh, 2, entities=owned), geo.create_midpoint_tree(msh, 2, owned)
        cells = geo.compute_closest_entity(tree, mid, msh, X).astype(np.int32)
        ok = cells >= 0
        if np.any(ok):
            dist[ok] = np.sqrt(np.maximum(geo.squared_distance(msh, 2, cells[ok], X[ok]), 0.0))
            vals[ok] = prob.w.sub(1).collapse().eval(X[ok], cells[ok])[:, 0]
    allv = np.array(prob.comm.allgather(vals))
    alld = np.array(prob.comm.allgather(dist))
    best = np.argmin(alld, axis=0)
    return allv[best, np.arange(n)]


def _gather_quadrature(prob: _QuarterProblem, g: np.ndarray):
    """(points (N, 2) scaled, γ̇ (1/s), yielded) at the owned quadrature points, all ranks."""
    nc = prob.n_cells_local
    cells = np.arange(nc, dtype=np.int32)
    xq = prob.x_expr.eval(prob.mesh, cells).reshape(-1, 2) if nc else np.zeros((0, 2))
    dofs = prob.Qs.dofmap.list[:nc].ravel() if nc else np.zeros(0, dtype=np.int32)
    gq, iq = g[dofs], prob.ind.x.array[dofs]
    parts = prob.comm.allgather((xq, gq, iq))
    return (np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]))


class _Stepper:
    """Shared machinery of the two time-stepping drivers: geometry (scaled by L = h0),
    the solve at a geometry and speed, and the records."""

    def __init__(self, law, m, h0, W0, mesh_size, surface_refinement, rtol, max_iter, comm, out_dir, save_every):
        self.law = law
        self.law_solve, self.m = _solve_law(law, m)
        self.L = h0
        self.ms = mesh_size
        self.sr = surface_refinement
        self.rtol, self.max_iter = rtol, max_iter
        self.comm = comm
        self.out_dir, self.save_every = out_dir, save_every
        self.series = []  # the saved steps' grids, for the time series file (rank 0)
        self.free = _initial_surface(W0 / h0, 0.5, self.ls(0.5))
        self.htop = 0.5
        self.A0 = _area(self.free, self.htop)
        self.cells = self.dofs = 0
        self.solves = 0
        self.substeps = 0
        self.rows = {k: [] for k in ("t", "h", "W", "x_max", "x_contact", "V", "F", "gd", "yf", "drift")}
        self.shapes = []

    def lc(self, htop):
        return self.ms * 2.0 * htop  # element size = mesh_size × h (scaled)

    def ls(self, htop):
        return self.lc(htop) / self.sr  # free-surface point spacing (scaled)

    def build(self, free, htop):
        return _QuarterProblem(self.comm, free, htop, self.lc(htop), self.ls(htop))

    def solve(self, prob, V, case, warm=False):
        h = 2.0 * prob.htop * self.L
        W_mean = 2.0 * prob.area * self.L ** 2 / h  # 2 × quarter area / h
        sol = _solve(prob, self.law, self.law_solve, self.m, V=V, L=self.L, W_ref=W_mean, h=h, rtol=self.rtol,
                     max_iter=self.max_iter, case=case, warm=warm)
        sol._m = self.m
        self.solves += 1
        self.cells, self.dofs = max(self.cells, prob.num_cells), max(self.dofs, prob.num_dofs)
        return sol

    def surface_velocity(self, sol: _Solve, pts, htop, V):
        """Physical velocity (m/s) at the scaled points; points above the wall or off the
        mesh take the wall velocity (0, −V/2)."""
        prob = sol.problem
        vals, dist = prob.velocity_at(np.column_stack([pts[:, 0], np.minimum(pts[:, 1], htop)]))
        u = vals * sol.rate_scale * self.L
        off = dist > 1e-6 * self.ls(htop)
        u[off] = (0.0, -0.5 * V)
        return u

    def record(self, t, htop, V, F, gd, yf, sol=None, index=None):
        r = self.rows
        free = self.free
        h = 2 * htop * self.L
        A = _area(free, htop)
        r["t"].append(t)
        r["h"].append(h)
        r["W"].append(2.0 * A * self.L ** 2 / h)
        r["x_max"].append(float(free[:, 0].max()) * self.L)
        r["x_contact"].append(float(free[-1, 0]) * self.L)
        r["V"].append(V)
        r["F"].append(F)
        r["gd"].append(gd)
        r["yf"].append(yf)
        r["drift"].append(A / self.A0 - 1.0)
        self.shapes.append(free * self.L)
        if self.out_dir is not None and sol is not None and index is not None and index % self.save_every == 0:
            self.series = _write_fields(self.out_dir, index, t, sol, self.L, self.law, self.series)

    def advance(self, free, u0, u1, dt, htop_new):
        """Corrector: trapezoid of the two velocities, wall at htop_new, spacing kept."""
        P = free + 0.5 * dt * (u0 + u1) / self.L
        target = self.ls(htop_new)
        P = _clip_to_wall(P, htop_new)
        if not _spacing_ok(P, target):
            P = _resample(P, target)
        return P

    def predict(self, free, u0, dt, htop_new):
        P = free + dt * u0 / self.L
        return P, _clip_to_wall(P, htop_new)

    def finish(self, n_steps, t0, h5_path):
        """The history of a completed run, saved to ``h5_path`` (rank 0) if given."""
        hist = self.history("ok", n_steps, t0)
        if h5_path is not None and self.comm.rank == 0:
            hist.save(h5_path)
        return hist

    def history(self, status, n_steps, t0):
        r = self.rows
        prov = _provenance(self.comm, self.law, self.m, self.ms, n_steps=n_steps, substeps=self.substeps,
                           surface_refinement=self.sr, max_cells=self.cells,
                           max_dofs=self.dofs, solves=self.solves, wall_s=time.perf_counter() - t0,
                           scheme="remesh every step; Heun (explicit trapezoid) on the free-surface points")
        a = {k: np.asarray(v, dtype=float) for k, v in r.items()}
        return FESqueezeHistory(t=a["t"], h=a["h"], W=a["W"], x_max=a["x_max"], x_contact=a["x_contact"], V=a["V"],
                                F=a["F"], gamma_dot_max=a["gd"], yielded_fraction=a["yf"], area_drift=a["drift"],
                                flowing=a["V"] > 0, free_surface=list(self.shapes), status=status, m=self.m,
                                mesh_size=self.ms, n_steps=n_steps, provenance=prov)


def _check_thinning(mt):
    if mt is None:
        return None
    mt = _pos("max_thinning", mt)
    if mt >= 0.5:
        raise LawError(f"max_thinning must be below 0.5 (a fraction of h per sub-step), got {mt!r}")
    return mt


def _check_history_args(t_end, n_steps, mesh_size, save_every):
    from micro.checks import whole_number

    t_end = _pos("t_end", t_end)
    n_steps = whole_number("n_steps", n_steps, error=LawError)
    whole_number("save_every", save_every, error=LawError)
    return t_end, n_steps, _check_mesh_size(mesh_size)


def history_bytes(n_steps: int, mesh_size: float, surface_refinement: int) -> int:
    """The bytes (a lower bound) that an FE history of ``n_steps`` output steps holds on
    each rank: per recorded step, its ten records (Python floats in lists), the free
    surface (at least its initial points, two floats each, kept in the history and
    joined again when saved), the prescribed gap's arrays (five floats) and the
    history's ten arrays."""
    import sys

    n_fs = max(2, math.ceil(0.5 / (mesh_size / surface_refinement))) + 1  # _initial_surface's points
    per_step = (10 * (8 + sys.getsizeof(1.0)) + (5 + 10) * 8 + sys.getsizeof(np.zeros((n_fs, 2)))
                + 16 * n_fs)
    return (n_steps + 1) * per_step


def _check_history_memory(n_steps, mesh_size, surface_refinement, comm):
    from micro.resources import check_memory

    check_memory(f"n_steps = {n_steps} output steps (the FE squeeze history)",
                 history_bytes(n_steps, mesh_size, surface_refinement), comm=comm, error=LawError)


def fe_squeeze_under_gap(law: ShearLaw, gap, W0: float, t_end: float, *, n_steps: int = 20, gap_rate=None,
                         mesh_size: float = 0.1, m: float | None = None, surface_refinement: int = 4,
                         max_thinning: float | None = 0.02, rtol: float = 1e-10, max_iter: int = 60,
                         out_dir=None, save_every: int = 1, h5_path=None, progress: bool = True,
                         comm=None) -> FESqueezeHistory:
    """The FE strip under a prescribed gap history (a rigid roller).

    Args:
        law: any ShearLaw (yield laws as ``law.regularised(m)``).
        gap: h(t) (m), positive, non-increasing, for t in [0, t_end] (s).
        W0: the initial half-width (m); the initial section is the rectangle 2W0 × gap(0).
        n_steps: output steps; each is cut into sub-steps that thin the tape by at most
            ``max_thinning`` × h (None: one sub-step per output step). A sub-step is two
            remeshed solves (Heun), the end solve being the next one's start. Refused
            (LawError, with the GB it needs) if the history cannot fit in memory
            (:func:`history_bytes`, every rank holding one).
        gap_rate: dh/dt (m/s) if known; else a central difference of ``gap``.
        mesh_size: element size in units of the current thickness h(t).
        m: Papanastasiou parameter (s), required for a yield-stress law.
        out_dir, save_every: XDMF fields, one file per saved step (every ``save_every``),
            ``fe_squeeze_NNNN.xdmf`` + ``.h5``: one grid each, which ParaView, pyvista and
            ``meshio.read`` read; and ``fe_squeeze_series.xdmf``, the saved steps as one
            time series (each with its own mesh) for ParaView and pyvista.
        h5_path: if given, the history is saved there (HDF5, atomically; rank 0).
        progress: a bar over the output steps (:mod:`micro.progress`: rank 0 of a
            terminal, once a run takes more than a second).

    Returns:
        :class:`FESqueezeHistory` (F: the load per unit depth on the roller, N/m). A step
        with V = 0 does no solve: nothing flows and F = 0 is recorded.

    Raises:
        LawError: bad inputs, an opening gap (dh/dt > 0); FEConvergenceError.
    """
    from micro.progress import progress as bar

    t0 = time.perf_counter()
    W0 = _pos("W0", W0)
    t_end, n_steps, ms = _check_history_args(t_end, n_steps, mesh_size, save_every)
    _check_solver(rtol, max_iter)
    max_thinning = _check_thinning(max_thinning)
    comm = _comm(comm)
    _check_history_memory(n_steps, ms, _check_refinement(surface_refinement), comm)
    from .thin_film import gap_history

    ts, hs, Vs = gap_history(gap, t_end, n_steps, gap_rate)
    st = _Stepper(law, m, hs[0], W0, ms, _check_refinement(surface_refinement), rtol, max_iter, comm, out_dir,
                  save_every)
    st.htop = 0.5 * hs[0] / st.L
    name = type(law).__name__
    # a closing speed below v_floor (as at a roller's nip, where dh/dt → 0) moves the
    # walls by less than 1e-9 of the gap over the whole history: it is rest, not solved
    v_floor = 1e-9 * hs[0] / t_end
    Vs = np.where(Vs > v_floor, Vs, 0.0)
    if gap_rate is not None:
        def speed(t):
            v = -float(gap_rate(t))
            return v if v > v_floor else 0.0
    else:
        def speed(t):
            e = 1e-6 * t_end
            a, b = max(t - e, 0.0), min(t + e, t_end)
            v = -(float(gap(b)) - float(gap(a))) / (b - a)
            return v if v > v_floor else 0.0

    def start(free, htop, V, t, what):
        """(solve or None, velocity at the free-surface points, m/s)."""
        if V <= 0:
            return None, np.zeros((len(free), 2))
        prob = st.build(free, htop)
        try:
            sol = st.solve(prob, V, f"FE squeeze under gap ({name}), {what} at t = {t:g} s, h = {2 * htop * st.L:g} m")
            return sol, st.surface_velocity(sol, free, htop, V)
        except BaseException:
            prob.destroy()
            raise

    sol, u0 = start(st.free, st.htop, Vs[0], 0.0, "step start")
    for i in bar(range(n_steps + 1), desc="FE squeeze (gap)", comm=comm, enable=progress):
        t = ts[i]
        if sol is not None:
            st.record(t, st.htop, Vs[i], sol.F, sol.gamma_dot_max, sol.yielded_fraction, sol, i)
            sol.problem.destroy()
        else:
            st.record(t, st.htop, 0.0, 0.0, 0.0, 0.0 if law.tau_y > 0 else 1.0)
        if i == n_steps:
            break
        ta, V0 = t, Vs[i]
        while True:  # sub-steps: each changes h by at most max_thinning × h (at the start speed)
            tb = ts[i + 1]
            if V0 > 0 and max_thinning is not None:
                tb = min(tb, ta + max_thinning * 2 * st.htop * st.L / V0)
                if ts[i + 1] - tb < 1e-9 * (ts[i + 1] - ts[i]):
                    tb = ts[i + 1]
            dt = tb - ta
            final = tb == ts[i + 1]
            htop1 = 0.5 * (hs[i + 1] if final else float(gap(tb))) / st.L
            V1 = Vs[i + 1] if final else speed(tb)
            Ppred, Pmesh = st.predict(st.free, u0, dt, htop1)
            sol1, u1 = start(Pmesh, htop1, V1, tb, "predictor")
            if sol1 is not None:
                u1 = st.surface_velocity(sol1, Ppred, htop1, V1)
                sol1.problem.destroy()
            else:  # at rest at the end of the sub-step: the points' end velocity is zero
                u1 = np.zeros_like(Ppred)
            st.free = st.advance(st.free, u0, u1, dt, htop1)
            st.htop = htop1
            st.substeps += 1
            sol, u0 = start(st.free, st.htop, V1, tb, "step start")
            ta, V0 = tb, V1
            if final:
                break
            if sol is not None:
                sol.problem.destroy()
    return st.finish(n_steps, t0, h5_path)


def fe_squeeze_under_load(law: ShearLaw, h0: float, W0: float, load, t_end: float, *, n_steps: int = 20,
                          mesh_size: float = 0.1, m: float | None = None, surface_refinement: int = 4,
                          max_thinning: float | None = 0.02, rtol: float = 1e-10, max_iter: int = 60,
                          load_rtol: float = 1e-8, out_dir=None, save_every: int = 1, h5_path=None,
                          progress: bool = True, comm=None) -> FESqueezeHistory:
    """The FE strip under a load history (a compliant roller): at each stage the closing
    speed V solves F_FE(V) = load(t) on the current geometry.

    F_FE is increasing in V: for a Newtonian law F ∝ V (one solve); otherwise V is
    bracketed from a thin-film estimate and found by Brent's method on log V, to a
    relative load error ``load_rtol``. If even V = 1e-9 h0/t_end needs more than the
    load, V = 0 (the tape does not flow; F records the applied load).

    Args:
        law: any ShearLaw; h0, W0: initial thickness and half-width (m).
        load: F(t) (N/m, ≥ 0), the load on the roller per unit depth across the width.
        t_end (s), n_steps, mesh_size (element size / h), m (s), max_thinning,
            surface_refinement, out_dir, save_every, h5_path, progress: as in
            :func:`fe_squeeze_under_gap`.
        load_rtol: relative tolerance of F_FE(V) = load(t).

    Returns:
        :class:`FESqueezeHistory`.
    """
    from micro.progress import progress as bar
    from scipy.optimize import brentq

    from .thin_film import FlowCurve

    t0 = time.perf_counter()
    h0, W0 = _pos("h0", h0), _pos("W0", W0)
    t_end, n_steps, ms = _check_history_args(t_end, n_steps, mesh_size, save_every)
    _check_solver(rtol, max_iter)
    load_rtol = _pos("load_rtol", load_rtol)
    max_thinning = _check_thinning(max_thinning)
    comm = _comm(comm)
    _check_history_memory(n_steps, ms, _check_refinement(surface_refinement), comm)
    st = _Stepper(law, m, h0, W0, ms, _check_refinement(surface_refinement), rtol, max_iter, comm, out_dir,
                  save_every)
    name = type(law).__name__
    ts = np.linspace(0.0, t_end, n_steps + 1)
    v_floor = 1e-9 * h0 / t_end
    curve = None if _is_newtonian(st.law_solve) else FlowCurve(st.law_solve)
    last_V = [None]

    def load_at(t):
        F = float(load(t))
        if not (math.isfinite(F) and F >= 0):
            raise LawError(f"the load at t = {t:g} s must be finite and ≥ 0, got {F!r}")
        return F

    def speed(free, htop, t, what):
        """(V, solve) with F_FE(V) = load(t) on this geometry; (0, None) below flow."""
        F_target = load_at(t)
        if F_target == 0:
            return 0.0, None
        prob = st.build(free, htop)
        case = f"FE squeeze under load ({name}), {what} at t = {t:g} s, h = {2 * htop * st.L:g} m"
        try:
            if curve is None:  # Newtonian: the scaled solution is independent of V, F ∝ V
                v_ref = h0 / t_end
                sol = st.solve(prob, v_ref, case)
                V = v_ref * F_target / sol.F
                sol.F, sol.gamma_dot_max, sol.rate_scale = F_target, sol.gamma_dot_max * V / v_ref, V / st.L
                return V, sol
            h = 2 * htop * st.L
            Wm = 2.0 * prob.area * st.L ** 2 / h
            cache = {}

            def F_of(lv):
                V = math.exp(lv)
                sol = st.solve(prob, V, f"{case}, trial V = {V:.4g} m/s", warm=bool(cache))
                cache[lv] = sol.F
                return math.log(sol.F) - math.log(F_target)

            if last_V[0]:
                lv0 = math.log(last_V[0])
            else:
                def thin(lv):
                    return math.log(curve.load(h, Wm, math.exp(lv))) - math.log(F_target)
                lo, hi = math.log(v_floor), math.log(h0 / t_end * 1e3)
                lv0 = brentq(thin, lo, hi) if thin(lo) < 0 < thin(hi) else math.log(h0 / t_end)
            f0 = F_of(lv0)
            step = math.log(2.0)
            lo, hi, flo, fhi = lv0, lv0, f0, f0
            while fhi < 0:
                lo, flo = hi, fhi
                hi += step
                step *= 2
                if hi > math.log(1e6):
                    raise FEConvergenceError(f"{case}: no closing speed below 1e6 m/s carries {F_target:g} N/m")
                fhi = F_of(hi)
            step = math.log(2.0)
            while flo > 0:
                hi, fhi = lo, flo
                lo -= step
                step *= 2
                if lo < math.log(v_floor):
                    flo = F_of(math.log(v_floor))
                    lo = math.log(v_floor)
                    if flo > 0:
                        prob.destroy()  # below flow: no solve is returned, so its problem goes now
                        return 0.0, None
                    break
                flo = F_of(lo)
            if flo == 0:
                lv = lo
            elif fhi == 0:
                lv = hi
            else:
                # stop when the log-load has its tolerance: |Δ ln V| ≤ ln(1 + load_rtol) bounds the
                # load error for loads no steeper than F ∝ V (shear-thinning and yield laws are flatter)
                lv = brentq(F_of, lo, hi, xtol=math.log1p(load_rtol), rtol=4 * np.finfo(float).eps, maxiter=100)
            V = math.exp(lv)
            sol = st.solve(prob, V, case, warm=True)
            if abs(sol.F / F_target - 1.0) > 10 * load_rtol + 1e-9:
                raise FEConvergenceError(f"{case}: the speed search ended with F = {sol.F:g} N/m for a load "
                                         f"{F_target:g} N/m")
            last_V[0] = V
            return V, sol
        except BaseException:
            prob.destroy()
            raise

    def start(free, htop, t, what):
        V, sol = speed(free, htop, t, what)
        if sol is None:
            return V, None, np.zeros((len(free), 2))
        try:
            return V, sol, st.surface_velocity(sol, free, htop, V)
        except BaseException:
            sol.problem.destroy()
            raise

    V0, sol, u0 = start(st.free, st.htop, 0.0, "step start")
    for i in bar(range(n_steps + 1), desc="FE squeeze (load)", comm=comm, enable=progress):
        t = ts[i]
        if sol is not None:
            st.record(t, st.htop, V0, sol.F, sol.gamma_dot_max, sol.yielded_fraction, sol, i)
            sol.problem.destroy()
        else:
            st.record(t, st.htop, 0.0, load_at(t), 0.0, 0.0 if law.tau_y > 0 else 1.0)
        if i == n_steps:
            break
        ta = t
        while True:  # sub-steps: each thins the tape by at most max_thinning × h (at the start speed)
            tb = ts[i + 1]
            if V0 > 0 and max_thinning is not None:
                tb = min(tb, ta + max_thinning * 2 * st.htop * st.L / V0)
                if ts[i + 1] - tb < 1e-9 * (ts[i + 1] - ts[i]):
                    tb = ts[i + 1]
            floor = 1e-6 * (ts[i + 1] - ts[i])
            while True:  # the predictor's end speed decides: shorten the sub-step until it thins enough
                dt = tb - ta
                final = tb == ts[i + 1]
                htop_p = st.htop - 0.5 * dt * V0 / st.L
                if htop_p <= 0.05 * st.htop:
                    raise FEConvergenceError(f"FE squeeze under load ({name}): the gap nearly closes within the "
                                             f"step from t = {ta:g} s; use more steps or a smaller max_thinning")
                Ppred, Pmesh = st.predict(st.free, u0, dt, htop_p)
                V1, sol1, u1 = start(Pmesh, htop_p, tb, "predictor")
                thinning = 0.25 * dt * (V0 + V1) / st.L  # of the half-gap
                if max_thinning is None or thinning <= max_thinning * st.htop or dt <= floor:
                    break
                if sol1 is not None:
                    sol1.problem.destroy()
                tb = ta + 0.5 * dt
            if sol1 is not None:
                u1 = st.surface_velocity(sol1, Ppred, htop_p, V1)
                sol1.problem.destroy()
            else:  # at rest at the end of the sub-step: the points' end velocity is zero
                u1 = np.zeros_like(Ppred)
            htop_new = st.htop - 0.25 * dt * (V0 + V1) / st.L
            if htop_new <= 0:
                raise FEConvergenceError(f"FE squeeze under load ({name}): the gap closes within the step from "
                                         f"t = {ta:g} s (the load squeezes the tape out); use more steps")
            st.free = st.advance(st.free, u0, u1, dt, htop_new)
            st.htop = htop_new
            st.substeps += 1
            V0, sol, u0 = start(st.free, st.htop, tb, "step start")
            ta = tb
            if final:
                break
            if sol is not None:
                sol.problem.destroy()
    return st.finish(n_steps, t0, h5_path)
