"""Advection of discontinuous (DG) fields on a periodic cell, by explicit upwind DG.

For the mode stresses of a viscoelastic melt on a moving (ALE) mesh: over a step of
``dt`` they are carried by the velocity relative to the mesh, β = u − w,

    ∂τ/∂t|_mesh + β·∇τ = 0,

discretised per cell with the upwind flux: the cell K gets ∫_K (β·∇τ):σ dx plus, on the
part of its boundary where the flow comes in (β·n_K < 0), |β·n_K| (τ_K − τ_ext):σ. τ_ext
is the neighbour's trace across an interior facet, and across a periodic side the trace
of the cell on the partner side (the mesh is not periodic in its topology: the partner is
found once, from the reference coordinates, and kept as a sparse map Π). Fibre surfaces
have no flux (β·n = 0 on a surface that moves with its fibre). Time: SSP-RK2 (Heun), with
sub-steps so that the Courant number max_K |β| h / ℓ_K stays under ``cfl``.

The operators are assembled once per step (the mesh and β change between steps):
dτ/dt = M⁻¹ (−K τ + Σ_sides K_side Π_side τ), M⁻¹ exactly, block by block. MPI: the mesh needs the cells across
shared facets (``mesh_cell(..., ghost_facets=True)``).

Units: those of the mesh (µm), the velocity (µm/s) and the step (s).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .checks import positive
from .fe import MPI, PETSc
from .mesh import EAST, NORTH, SOUTH, WEST

import ufl  # noqa: E402  (after the guarded dolfinx import)
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as fem_petsc  # noqa: E402
from scipy import sparse  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

__all__ = ["PeriodicDGAdvection", "CFL_MAX"]

log = logging.getLogger(__name__)

_count = 0

#: The largest Courant number accepted. ``bench/dg_advection_cfl.py`` carries a wave ten
#: times round a periodic cell (h = 0.1, 100 steps) along y and along (1, 0.5): relative
#: L2 error 0.048 and 0.067 at 0.25, 0.057 and 0.075 at 0.28, and at 0.32 it diverges
#: (1e25 in the first; the growth guard stops the second).
CFL_MAX = 0.25
#: The largest growth of max |field| in one advected step before it counts as unstable.
GROWTH_MAX = 4.0


class PeriodicDGAdvection:
    """Upwind DG advection of fields of one DG space ``S`` on the periodic cell ``cm``.

    Args:
        cm: the meshed cell (its facet tags name the sides).
        S: the DG space of the fields (degree ≥ 0, any value shape).
        beta: a velocity Function (vector Lagrange, µm/s) whose values the caller sets
            before each :meth:`advect`.
        cfl: the largest Courant number of a sub-step (|β| × sub-step / shortest edge
            of the cell, per cell).
        max_substeps: a step that would need more sub-steps raises FloatingPointError
            instead of running on (a velocity that has run away).
    """

    def __init__(self, cm, S, beta, *, cfl: float = 0.2, max_substeps: int = 10_000):
        global _count
        _count += 1
        if not (0.0 < cfl <= CFL_MAX):
            raise ValueError(f"cfl must lie in (0, {CFL_MAX}], got {cfl!r} (SSP-RK2 on DG1 diverges between 0.28 "
                             "and 0.32 on a regular mesh)")
        self.cm, self.S, self.beta, self.cfl = cm, S, beta, float(cfl)
        self.max_substeps = int(max_substeps)
        msh = cm.mesh
        self.comm = msh.comm
        cell = cm.cell
        n_own_cells = msh.topology.index_map(2).size_local
        dg1 = (S.dofmap.dof_layout.num_dofs == 3 and msh.topology.cell_name() == "triangle"
               and S.dofmap.index_map.size_local == 3 * n_own_cells)  # discontinuous: 3 own dofs a cell
        if not self.comm.allreduce(dg1, op=MPI.LAND):
            raise ValueError("PeriodicDGAdvection needs a DG1 space on triangles (its dofs at the vertices)")
        sig, tr = ufl.TestFunction(S), ufl.TrialFunction(S)
        n = ufl.FacetNormal(msh)
        bn = ufl.dot(beta, n)
        inflow = 0.5 * (abs(bn) - bn)  # |β·n| where the flow comes in through the cell's own facet
        ds = ufl.Measure("ds", domain=msh, subdomain_data=cm.facet_tags)
        sides = []
        for ax, tags in ((0, (WEST, EAST)), (1, (SOUTH, NORTH))):
            if cell.periodic[ax]:
                sides.append((ax, tags))
        a_K = (ufl.inner(ufl.dot(ufl.grad(tr), beta), sig) * ufl.dx
               + inflow("+") * ufl.inner(tr("+") - tr("-"), sig("+")) * ufl.dS
               + inflow("-") * ufl.inner(tr("-") - tr("+"), sig("-")) * ufl.dS)
        self._side_forms = []
        for ax, tags in sides:
            a_side = inflow * ufl.inner(tr, sig) * (ds(tags[0]) + ds(tags[1]))
            a_K = a_K + a_side
            self._side_forms.append(fem.form(a_side))
        self._K_form = fem.form(a_K)
        self._M_form = fem.form(ufl.inner(tr, sig) * ufl.dx)
        self._K = fem_petsc.create_matrix(self._K_form)
        self._M = fem_petsc.create_matrix(self._M_form)
        self._Ks = [fem_petsc.create_matrix(f) for f in self._side_forms]
        self._Pi = [self._partner_matrix(ax) for ax, _ in sides]
        self._dm = np.asarray(S.dofmap.list)[: msh.topology.index_map(2).size_local]
        self._bs = S.dofmap.index_map_bs
        # per-cell shortest edge and the nodes of each cell, for the Courant number
        self._gdm = np.asarray(msh.geometry.dofmaps[0])
        self._vdm = np.asarray(beta.function_space.dofmap.list)
        self.substeps = 0

    # ---------------------------------------------------------------------------------
    def _partner_matrix(self, ax: int) -> PETSc.Mat:
        """Π for the sides normal to axis ``ax``: row (dof on a side facet of its cell)
        → the dof of the cell across the periodic side at the same point."""
        S, cell, comm = self.S, self.cm.cell, self.comm
        im, bs = S.dofmap.index_map, S.dofmap.index_map_bs
        L = (cell.Lx, cell.Ly)[ax]
        tol = 1e-8 * max(cell.Lx, cell.Ly)
        X = S.tabulate_dof_coordinates()[:, :2]
        n_own_cells = self.cm.mesh.topology.index_map(2).size_local
        dm = np.asarray(S.dofmap.list)[:n_own_cells]
        recs = []  # (side, facet mid, point along the side, global block index)
        for side, at in ((0, 0.0), (1, L)):
            on = np.abs(X[dm, ax] - at) < tol  # (cells, dofs per cell)
            for c in np.nonzero(on.sum(axis=1) >= 2)[0]:
                dofs = dm[c][on[c]]
                t = X[dofs, 1 - ax]
                mid = 0.5 * (t.min() + t.max())
                for d_, tt in zip(dofs, t):
                    recs.append((side, mid, tt, d_))
        recs = np.array(recs, dtype=float).reshape(-1, 4)
        own = recs[:, 3].astype(np.int64)
        if own.size and own.max() >= im.size_local:  # pragma: no cover - DG dofs of owned cells are owned
            raise RuntimeError("a DG dof of an owned cell is a ghost")
        glob = own + im.local_range[0]
        table = np.column_stack([recs[:, :3], glob.astype(float)])
        allrec = np.concatenate(comm.allgather(table)) if comm.size > 1 else table
        N = im.size_global * bs
        Pi = PETSc.Mat().createAIJ(size=((im.size_local * bs, N), (im.size_local * bs, N)), nnz=1, comm=comm)
        Pi.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
        problem = ""
        if not np.any(allrec[:, 0] == 0) or not np.any(allrec[:, 0] == 1):
            problem = (f"no DG dofs found on the periodic sides across axis {ax} (a mesh moved away from its "
                       "reference configuration? the partner map is built on the straight sides)")
        pairs = []
        for side in (0, 1):
            mine = table[table[:, 0] == side]
            other = allrec[allrec[:, 0] == 1 - side]
            if problem or mine.size == 0:
                continue
            dist, j = cKDTree(other[:, 1:3]).query(mine[:, 1:3])
            if np.any(dist > 1e3 * tol):
                problem = (f"no periodic DG partner for a dof on side {side} of axis {ax} (nearest "
                           f"{dist.max():.2e} µm): the opposite sides are not meshed alike")
                continue
            pairs.append((mine[:, 3].astype(np.int64), other[j, 3].astype(np.int64)))
        problems = [q for q in comm.allgather(problem) if q]  # decided together: no rank left in a collective
        if problems:
            Pi.destroy()
            raise RuntimeError(problems[0])
        for rows, cols in pairs:
            for c in range(bs):
                for r, q in zip(rows * bs + c, cols * bs + c):
                    Pi.setValue(int(r), int(q), 1.0)
        Pi.assemble()
        return Pi

    def _mass_inverse(self) -> PETSc.Mat:
        """M⁻¹ of the assembled DG mass matrix, exactly: M is block-diagonal (one block
        per cell and value component, the cell's dofs), and those blocks are owned by
        the rank that owns the cell."""
        M, dm, bs = self._M, self._dm, self._bs
        r0 = M.getOwnershipRange()[0]
        ai, aj, av = M.getValuesCSR()
        n_loc = M.getLocalSize()[0]
        csr = sparse.csr_matrix((av, aj, ai), shape=(n_loc, M.getSize()[1]))
        nd = dm.shape[1]
        rows = (dm * bs)[:, :, None] + np.arange(bs)  # (cells, dofs, components): local rows
        idx = np.transpose(rows, (0, 2, 1)).reshape(-1, nd)  # one block per cell and component
        R = np.broadcast_to(idx[:, :, None], (idx.shape[0], nd, nd)).ravel()
        Cg = np.broadcast_to(idx[:, None, :] + r0, (idx.shape[0], nd, nd)).ravel()
        blocks = np.asarray(csr[R, Cg]).reshape(-1, nd, nd)
        inv = np.linalg.inv(blocks)
        order = np.argsort(idx.ravel())  # every owned row is in exactly one block
        if order.size != n_loc:  # pragma: no cover - the DG dofs of the owned cells are the owned dofs
            raise RuntimeError("the DG mass blocks do not cover the owned dofs")
        vals = inv.reshape(-1, nd)
        cols = np.broadcast_to((idx + r0)[:, None, :], (idx.shape[0], nd, nd)).reshape(-1, nd)
        indptr = np.arange(0, nd * n_loc + 1, nd, dtype=PETSc.IntType)
        Minv = PETSc.Mat().createAIJ(size=M.getSizes(), csr=(indptr, cols[order].ravel().astype(PETSc.IntType),
                                                               vals[order].ravel()), comm=self.comm)
        Minv.assemble()
        return Minv

    def _courant(self, dt: float) -> float:
        """max over cells of |β| dt / (shortest edge), from the nodal values."""
        x = self.cm.mesh.geometry.x[:, :2]
        g = self._gdm
        b = self.beta.x.array.reshape(-1, 2)
        speed = np.hypot(b[:, 0], b[:, 1])[self._vdm].max(axis=1)
        t = g[:, :3]
        e = np.minimum.reduce([np.hypot(*(x[t[:, i]] - x[t[:, (i + 1) % 3]]).T) for i in range(3)])
        c = float((speed * dt / e).max()) if e.size else 0.0
        return self.comm.allreduce(c, op=MPI.MAX)

    def advect(self, fields, dt: float) -> int:
        """Carry every Function in ``fields`` (of the space S) over a step ``dt`` (s) by
        the velocity in ``beta``, on the mesh as it is now. Returns the sub-steps."""
        positive("the advection step", dt, "s")
        c = self._courant(dt)
        if c == 0.0:
            return 0
        if not math.isfinite(c):
            raise FloatingPointError("advection: the relative velocity is not finite")
        nsub = max(1, math.ceil(c / self.cfl))
        if nsub > self.max_substeps:
            raise FloatingPointError(f"advection: a Courant number of {c:.3g} over the step {dt:.3g} s would need "
                                     f"{nsub} sub-steps (more than {self.max_substeps}): the relative velocity has "
                                     "run away")
        h = dt / nsub
        for A, form in [(self._M, self._M_form), (self._K, self._K_form)] + list(zip(self._Ks, self._side_forms)):
            A.zeroEntries()
            fem_petsc.assemble_matrix(A, form)
            A.assemble()
        Minv = self._mass_inverse()
        T, Z, Y, Pm, Qm = self._dense(len(fields))
        t, zr, yr, qr = (m.getDenseArray(readonly=False) for m in (T, Z, Y, Qm))

        def rate():  # Z = M⁻¹ (−K T + Σ K_side Π_side T), all fields at once
            self._K.matMult(T, result=Y)
            np.negative(yr, out=yr)
            for Ks, Pi in zip(self._Ks, self._Pi):
                Pi.matMult(T, result=Pm)
                Ks.matMult(Pm, result=Qm)
                np.add(yr, qr, out=yr)
            Minv.matMult(Y, result=Z)

        n_own = t.shape[0]
        for j, f in enumerate(fields):
            t[:, j] = f.x.array[:n_own]
        size0 = self.comm.allreduce(float(np.abs(t).max()) if t.size else 0.0, op=MPI.MAX)
        for _ in range(nsub):  # SSP-RK2: t ← (t + (t1 + h r(t1)))/2, t1 = t + h r(t)
            t0 = t.copy()
            rate()
            t += h * zr
            rate()
            t += h * zr
            t += t0
            t *= 0.5
        Minv.destroy()
        size1 = self.comm.allreduce(float(np.abs(t).max()) if t.size else 0.0, op=MPI.MAX)
        if not (size1 <= GROWTH_MAX * size0):  # upwind DG1 moves a field, it does not amplify it
            raise FloatingPointError(f"advection: the fields grew from {size0:.3g} to {size1:.3g} in one step "
                                     f"(Courant number {c:.3g}, {nsub} sub-steps): unstable")
        for j, f in enumerate(fields):
            f.x.array[:n_own] = t[:, j]
            f.x.scatter_forward()
        self.substeps += nsub
        return nsub

    def _dense(self, n: int):
        """Dense (dofs × n) work matrices, made once per n."""
        if getattr(self, "_dense_n", None) != n:
            for m in getattr(self, "_dense_mats", ()):
                m.destroy()
            rows = self._M.getSizes()[0]
            mats = []
            for _ in range(5):
                m = PETSc.Mat().createDense((rows, (PETSc.DECIDE, n)), comm=self.comm)
                m.setUp()
                m.assemble()
                mats.append(m)
            self._dense_mats, self._dense_n = mats, n
        return self._dense_mats

    def destroy(self) -> None:
        for o in [self._K, self._M] + self._Ks + self._Pi + list(getattr(self, "_dense_mats", ())):
            o.destroy()
