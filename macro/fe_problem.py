"""The finite-element problem of the FE squeeze (:mod:`macro.fe_squeeze`) on one mesh of
the quarter domain: the spaces, the forms, the boundary conditions and the linear
solver, the material update at the quadrature points, and the fields evaluated at
points, gathered over the ranks.

Discretisation
--------------
Taylor–Hood P2/P1 triangles (DOLFINx), MUMPS LU (:func:`micro.fe.direct_solver`, options
prefix ``fesqueeze_``). Inside, lengths are divided by a reference length L (h for one
instant, h(0) for a history), velocities by the closing speed V and stresses by
η_ref V/L with η_ref = τ(γ̇_ref)/γ̇_ref at the thin-film wall rate scale
γ̇_ref = 3 V W/h², so that the matrices are O(1); the hatted quantities below are in
these units.

The viscosity η(γ̇) and the tangent coefficient (dτ/dγ̇ − η)/γ̇² are evaluated from the
law's own numpy functions at the quadrature points (a quadrature-element space of
degree :data:`~macro.fe_model.QDEG`, γ̇ interpolated there with a
:class:`dolfinx.fem.Expression`), so any ShearLaw works, tables included
(:meth:`QuarterProblem.set_material`).

The load F (N/m) comes from the discrete power balance: the wall is the only boundary
doing work, so R(u, p; u) = ∫ 2η D:D − 2∫ p div u = (V/2) F_quarter exactly for the
Galerkin solution (R the residual), which is the wall reaction of the discrete problem
(:meth:`QuarterProblem.dissipation_hat`).
"""

from __future__ import annotations

import numpy as np

from micro.fe import MPI, PETSc, direct_solver, dolfinx

from .fe_model import AXIS, MID, QDEG, WALL, FEConvergenceError
from .fe_surface import mesh_quarter
from .laws import LawError

import basix.ufl  # noqa: E402  (after the guarded dolfinx import)
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as fem_petsc  # noqa: E402

__all__ = ["QuarterProblem"]

class QuarterProblem:
    """Taylor–Hood Stokes flow on one mesh of the quarter domain (scaled units): the
    mesh of the polygon bounded by the free-surface points ``free`` and the wall at
    ``htop`` (:func:`~macro.fe_surface.mesh_quarter`, element size ``lc`` graded to
    ``ls`` at the surface). ``eta_ref`` (Pa·s) is set by the solve that uses it
    (:func:`macro.fe_solve.solve`): the stress scale of the fields. ``destroy`` frees
    its PETSc objects."""

    def __init__(self, comm, free: np.ndarray, htop: float, lc: float, ls: float):
        self.comm = comm
        self.htop = htop
        self.eta_ref = None
        self.mesh, ft, self.n_triangles = mesh_quarter(comm, free, htop, lc, ls)
        msh = self.mesh
        cell = msh.basix_cell()
        P2 = basix.ufl.element("Lagrange", cell, 2, shape=(2,))
        P1 = basix.ufl.element("Lagrange", cell, 1)
        self.W = fem.functionspace(msh, basix.ufl.mixed_element([P2, P1]))
        Qe = basix.ufl.quadrature_element(cell, value_shape=(), scheme="default", degree=QDEG)
        self.Qs = fem.functionspace(msh, Qe)
        self.eta = fem.Function(self.Qs, name="eta_hat")
        self.c = fem.Function(self.Qs, name="tangent_hat")
        self.gd = fem.Function(self.Qs, name="gamma_dot_hat")
        self.w = fem.Function(self.W, name="state")
        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(self.W)
        du, dp = ufl.TrialFunctions(self.W)
        D, Dv, Ddu = ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v)), ufl.sym(ufl.grad(du))
        dxq = ufl.dx(domain=msh, metadata={"quadrature_degree": QDEG, "quadrature_rule": "default"})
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
        dofs_axis = fem.locate_dofs_topological((self.W.sub(0).sub(0), Vx), 1, ft.find(AXIS))
        dofs_mid = fem.locate_dofs_topological((self.W.sub(0).sub(1), Vy), 1, ft.find(MID))
        dofs_wall = fem.locate_dofs_topological((self.W.sub(0), V0), 1, ft.find(WALL))
        uw = fem.Function(V0)
        uw.interpolate(lambda x: np.vstack([np.zeros_like(x[0]), np.full_like(x[0], -0.5)]))
        self.bcs = [fem.dirichletbc(fem.Function(Vx), dofs_axis, self.W.sub(0).sub(0)),
                    fem.dirichletbc(fem.Function(Vy), dofs_mid, self.W.sub(0).sub(1)),
                    fem.dirichletbc(uw, dofs_wall, self.W.sub(0))]
        self.A = fem_petsc.create_matrix(self.J)
        self.b = fem_petsc.create_vector(self.W)
        self.dx = self.b.duplicate()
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

    # --- the Newton operations (micro.nonlinear.NewtonOps), scaled units -------------
    def residual(self) -> float:
        """Assemble the residual R at the current state (Dirichlet rows: state − data);
        returns its norm."""
        with self.b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(self.b, self.R)
        self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(self.b, self.bcs, x0=self.w.x.petsc_vec, alpha=-1.0)
        return self.b.norm()

    def factorise(self):
        """Assemble the tangent J at the current state and factorise it (MUMPS)."""
        self.A.zeroEntries()
        fem_petsc.assemble_matrix(self.A, self.J, bcs=self.bcs)
        self.A.assemble()
        self.ksp.setOperators(self.A)

    def direction(self, case):
        """The Newton update J⁻¹R into ``dx``; a failed factorisation names ``case``."""
        self.ksp.solve(self.b, self.dx)
        if self.ksp.getConvergedReason() < 0:
            raise FEConvergenceError(f"{case}: linear solve failed (PETSc reason {self.ksp.getConvergedReason()})")

    def update(self, alpha):
        """state −= alpha × update."""
        self.w.x.petsc_vec.axpy(-alpha, self.dx)
        self.w.x.scatter_forward()

    def apply_bcs(self):
        """Impose the symmetry and wall velocities on the state."""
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
        """∫ 2η̂ D:D − 2∫ p̂ div u over the quarter (scaled): the dissipation over η_ref V²."""
        return self.comm.allreduce(fem.assemble_scalar(self.diss))

    # --- point evaluation, gathered over the ranks ---------------------------------
    def _at_points(self, pts: np.ndarray, sub: int, ncomp: int) -> tuple[np.ndarray, np.ndarray]:
        """Sub-function ``sub`` of the state (its first ``ncomp`` components) at the scaled
        points ``pts`` (n, 2), and the distance of each point from the mesh (0 inside).
        Each rank evaluates at its closest owned cell; the nearest rank's value is kept
        (ties: the lowest rank)."""
        geo = dolfinx.geometry
        msh = self.mesh
        n = len(pts)
        X = np.zeros((n, 3))
        X[:, :2] = pts
        vals = np.zeros((n, ncomp))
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
                f = self.w.sub(sub).collapse()
                vals[ok] = f.eval(X[ok], cells[ok])[:, :ncomp]
        allv = np.array(self.comm.allgather(vals))
        alld = np.array(self.comm.allgather(dist))
        best = np.argmin(alld, axis=0)
        return allv[best, np.arange(n)], alld[best, np.arange(n)]

    def velocity_at(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled velocity (n, 2) at the scaled points ``pts`` (n, 2), and each point's
        distance from the mesh (0 inside), gathered over the ranks."""
        return self._at_points(pts, 0, 2)

    def pressure_at(self, pts: np.ndarray) -> np.ndarray:
        """Scaled pressure at the scaled points ``pts`` (n, 2), gathered over the ranks."""
        return self._at_points(pts, 1, 1)[0][:, 0]

    def gather_quadrature(self, g: np.ndarray):
        """(points (N, 2) scaled, γ̇ (1/s), yielded) at the owned quadrature points, all ranks."""
        nc = self.n_cells_local
        cells = np.arange(nc, dtype=np.int32)
        xq = self.x_expr.eval(self.mesh, cells).reshape(-1, 2) if nc else np.zeros((0, 2))
        dofs = self.Qs.dofmap.list[:nc].ravel() if nc else np.zeros(0, dtype=np.int32)
        gq, iq = g[dofs], self.ind.x.array[dofs]
        parts = self.comm.allgather((xq, gq, iq))
        return (np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]))

    def quadrature_fields(self, law_exact, rate_scale):
        """γ̇ (1/s) and the yielded indicator at the owned quadrature points, and the
        yielded area fraction (τ_eq = η γ̇ > τ_y of the unregularised law)."""
        self.gd.interpolate(self.gd_expr)
        g = self.gd.x.array * rate_scale
        ty = law_exact.tau_y
        if ty > 0:
            tau_eq = self.eta.x.array * self.eta_ref * g
            self.ind.x.array[:] = (tau_eq > ty).astype(float)
        else:
            self.ind.x.array[:] = 1.0
        frac = self.comm.allreduce(fem.assemble_scalar(self.yield_form)) / self.area
        gmax = self.comm.allreduce(float(g[: self.n_q_owned].max()) if self.n_q_owned else 0.0, op=MPI.MAX)
        return g, frac, gmax

    def destroy(self):
        """Free the PETSc objects (the solver, the matrix, the vectors)."""
        for o in (self.ksp, self.A, self.b, self.dx):
            o.destroy()
