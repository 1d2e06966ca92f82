"""The melt's memory along the RVE's strain path (issue 15 item 4): the Maxwell modes'
stresses carried as fields on the path's moving mesh (:mod:`micro.rve_path`,
``RVEPath(memory=True)``).

The quasi-steady path relaxes the linear PRF (every mode at its viscous limit, η_0). With
memory, each step of Δt is one implicit step of every mode (the exponential integrator of
:meth:`~micro.melt.MultiModeMaxwell.step_coefficients`, D held over the step),

    τ_i^{n+1} = a_i τ_i^n + b_i · 2 η_i D(u^{n+1}),  a_i = exp(−Δt/λ_i), b_i = 1 − a_i,

so the step's melt is a Stokes flow of the effective viscosity η_e = η_s + Σ b_i η_i with
the history Σ a_i τ_i^n on the right-hand side. The linear basis of the step's mesh
(:meth:`~micro.fibre_flow.FibreFlowSolver.linear_basis`, viscosity η_0) stays the unit of
work: with η_e the columns' forces scale by e = η_e/η_0, and the history is one more
right-hand side on the same factorisation
(:meth:`~micro.fibre_flow.FibreFlowSolver.history_response`), the *history column*: the
melt's velocity and its forces on the fibres with every fibre at rest. A Stokes flow of
viscosity e η_0 with history S is e times the η_0 flow with history S/e, so the history
column is solved once per mode and step and, for any trial Δt of the adaptive step,
F = e M c + Σ_i a_i F_i (M the basis's resistance matrix, F_i mode i's history column):
the stick/slip problem gets it through the driver's column (the driver's velocity is
prescribed and non-zero, so adding F_h/(e c_0) to that column is exact), the measurement
through a basis with the history column appended (weight 1).

Transport. The fields live in the modes' discontinuous P1 space of the mesh; the mesh
moves with the fibres (:class:`~micro.ale.RigidFibreMotion`), and a DG dof rides with its
node. After the step's solve (on the mesh at the step's start) and the mode update, the
fields are advected over Δt, on that mesh, by the melt's velocity relative to the mesh's
coming motion, β = u^{n+1} − w, w = (the nodes' displacement over the step)/Δt, with
:class:`~micro.advection.PeriodicDGAdvection` (upwind DG, SSP-RK2, CFL sub-steps, growth
guard); then the mesh moves to the step's end and the dofs ride with it. First order in
Δt with the step, as the spring update is.

Remesh. When the path meshes the packing anew, the fields are advected as above, the old
mesh is moved to the step's end as a mesh without remeshing would be (it may pass the
remesh threshold, not the motion's own limit), and the fields interpolated from it onto
the new mesh
(``Function.interpolate_nonmatching``; both meshes cover the same melt). Every transfer
is measured (:attr:`PathMemory.transfers`): the change of each mode's cell integral
∫ τ dx, relative to |Ω|^½ ‖τ‖_L2, and the relative L2 error of the round trip old → new →
old. Measured (``mpiexec -n 2 .venv/bin/python bench/rve_path.py --memory``: coarse mesh,
seed 0, the paper's 15 rates, elastic springs, contact; bench/results/rve_path_memory.json):
32 transfers, the integral change at most 8.6e-3 (median 7.0e-4), the round trip's L2
error at most 0.25 (median 0.16). The round trip is large because the modes are close to
2 η_i D of the last step, a DG1 field with jumps between the coarse mesh's cells, which no
other mesh holds; at the rates with remeshes (≤ 1 1/s) the modes relax within a step
(a_i ≤ 0.4 for the slowest, 2 % of η_0), and τ_RVE with memory is within 1.2e-4 of the
path without.

Another melt law (e.g. an objective one, issue 17) drops in by subclassing
:class:`PathMemory`: :meth:`PathMemory.coefficients` (the step's a_i, b_i and η_e) and
:meth:`PathMemory.produce` (the update from the carried history and D) are the law's; the
fields, the history columns, transport and transfer are not.

Units: µm, µm/s, s, Pa·s; forces µN per µm; the fields are stored as the solver's forms
scale a stress, τ/η_0 (1/s).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from types import SimpleNamespace

import numpy as np

from .advection import PeriodicDGAdvection
from .ale import MeshMotionError
from .errors import InputError
from .fe import MPI, collapse_map
from .melt import MultiModeMaxwell
from .rve_balance import resistance_matrix

import basix  # noqa: E402  (after the guarded dolfinx import of micro.fe)
import basix.ufl  # noqa: E402
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402

__all__ = ["PathMemory"]

log = logging.getLogger(__name__)


class _Fields:
    """The mode fields of one mesh of the path and the tools that act on them: the modes'
    DG space S, one field per mode, D(u) and the melt velocity u, the relative velocity
    β, the advection."""

    def __init__(self, m, n_modes: int, cfl: float):
        fm = m.solver.forms
        self.mesh = m
        self.S = fm.modes[0]["tau"].function_space
        self.tau = [fem.Function(self.S, name=f"memory_tau_{i}") for i in range(n_modes)]
        self.zero = fem.Function(self.S)
        self.u = fem.Function(fm.V, name="memory_velocity")
        self.beta = fem.Function(fm.V, name="memory_relative_velocity")
        self.D = fem.Function(self.S)
        V, self.vmap = collapse_map(fm.W.sub(0))
        mo = m.motion
        same = (mo.D.size == self.u.x.array.size
                and np.array_equal(V.tabulate_dof_coordinates(), mo.V.tabulate_dof_coordinates()))
        if not m.solver.comm.allreduce(same, op=MPI.LAND):  # pragma: no cover - same mesh, same P2 spaces
            raise RuntimeError("the mesh motion's nodes differ from the melt velocity's")
        self.adv = PeriodicDGAdvection(m.cm, self.S, self.beta, cfl=cfl)
        dx = ufl.dx(domain=m.cm.mesh)
        self._f = fem.Function(self.S)
        self._int = [[fem.form(self._f[i, j] * dx) for j in range(2)] for i in range(2)]
        self._sq = fem.form(ufl.inner(self._f, self._f) * dx)
        self.area = m.solver.forms.area
        # the same DG1 polynomials with interior interpolation points (integral moments on
        # Legendre polynomials, a cell-wise L2 projection): D(u) of a P2 velocity is not P1
        # on the curved cells at the fibres, and vertex values of it put the history
        # column's fibre forces 3e-3 off the basis's, the moments 1.4e-4 (coarse mesh,
        # seed 0, one mode); a field from another mesh is sampled inside the cells, not at
        # the vertices, where a discontinuous field has one value per cell
        msh = m.cm.mesh
        self.L = fem.functionspace(msh, basix.ufl.element("Lagrange", msh.basix_cell(), 1,
                                                          lagrange_variant=basix.LagrangeVariant.legendre,
                                                          discontinuous=True, shape=(2, 2)))
        self.tmp = fem.Function(self.L)
        self._D_expr = fem.Expression(ufl.sym(ufl.grad(self.u)), self.L.element.interpolation_points)

    def integral(self, f) -> np.ndarray:
        """∫ f dx over the melt (2 × 2; the field's units × µm²)."""
        comm = self.S.mesh.comm
        self._f.x.array[:] = f.x.array
        return np.array([[comm.allreduce(fem.assemble_scalar(self._int[i][j]), op=MPI.SUM) for j in range(2)]
                         for i in range(2)])

    def norm(self, f) -> float:
        """‖f‖_L2 over the melt."""
        self._f.x.array[:] = f.x.array
        return math.sqrt(max(self.S.mesh.comm.allreduce(fem.assemble_scalar(self._sq), op=MPI.SUM), 0.0))

    def destroy(self) -> None:
        self.adv.destroy()


class PathMemory:
    """The Maxwell modes' stresses along the RVE path (see the module docstring).

    Args:
        law: the :class:`~micro.melt.MultiModeMaxwell` law of the path's melt.
        cfl: the advection's Courant number per sub-step (:class:`~micro.advection.
            PeriodicDGAdvection`).

    The path drives it: :meth:`start` on the first mesh, per step :meth:`history`
    (after the basis), :meth:`coefficients` and :meth:`driver_matrix` per trial Δt,
    :meth:`basis_with_history` for the measurement, :meth:`update` once the step's
    velocities are known, :meth:`advect` before the mesh moves and :meth:`remesh` when a
    new mesh replaces it; :meth:`end` after the path, :meth:`close` with the model.

    Raises:
        InputError: a law without Maxwell modes.
    """

    def __init__(self, law, *, cfl: float = 0.2):
        if not isinstance(law, MultiModeMaxwell):
            raise InputError(f"the path's memory carries Maxwell modes; the law is {type(law).__name__} "
                             "(use law='maxwell' or a MultiModeMaxwell)")
        self.law = law
        self.cfl = float(cfl)
        self.eta_i = np.asarray(law.eta_modes, dtype=float)
        self.n_modes = self.eta_i.size
        self._first = None  # the first mesh's fields, kept over the rates
        self.f = None
        self.transfers = []
        self.substeps = 0
        self._resp = None

    # ---------------------------------------------------------------------------------
    def start(self, m) -> None:
        """A path from rest on the mesh ``m`` (the path's first mesh)."""
        if self._first is None or self._first.mesh is not m:
            if self._first is not None:
                self._first.destroy()
            self._first = _Fields(m, self.n_modes, self.cfl)
        self.f = self._first
        for t in self.f.tau:
            t.x.array[:] = 0.0
        self.transfers, self.substeps, self._resp = [], 0, None

    def history(self, m, basis) -> None:
        """The history columns of this step on the mesh ``m``, whose
        :meth:`~micro.fibre_flow.FibreFlowSolver.linear_basis` ``basis`` was just built:
        one extra right-hand side per mode with a non-zero field."""
        f = self.f
        self._eta_b = float(basis.eta)
        self._eta_ref = float(m.solver.forms.eta_ref)
        live = [i for i, t in enumerate(f.tau) if m.solver.comm.allreduce(bool(np.any(t.x.array)), op=MPI.LOR)]
        entries = [[t if j == i else f.zero for j, t in enumerate(f.tau)] for i in live]
        resp = m.solver.history_response(entries) if entries else []
        nf = m.solver.n_fibres
        n_p = basis.pressure.shape[1]
        zero = dict(force=np.zeros((nf, 3)), force_pressure=np.zeros((nf, 3)), force_viscous=np.zeros((nf, 3)),
                    pressure=np.zeros(n_p), macro=np.zeros((2, 2)), velocity=np.zeros(f.u.x.array.size))
        self._resp = [zero] * self.n_modes
        for i, r in zip(live, resp):
            self._resp[i] = r

    def coefficients(self, dt: float):
        """(a, b, e) of a step of ``dt`` (s): the modes' a_i, b_i and e = η_e/η_basis,
        η_e = η_s + Σ b_i η_i (Pa·s) the step's effective viscosity."""
        a, b = self.law.step_coefficients(dt)
        e = (self.law.eta_s + float(np.dot(self.eta_i, b))) / self._eta_b
        return a, b, e

    def _history_sum(self, a, key: str) -> np.ndarray:
        return sum(ai * r[key] for ai, r in zip(a, self._resp))

    def driver_matrix(self, M, cols, dt: float, c0: float):
        """(e, M'): the step's viscosity ratio e and the resistance matrix ``M`` (the
        basis's) with the history's force on every column's unknown(s), over e c_0 (µm/s,
        the driver's velocity, non-zero), added to the driver's column: the small
        stick/slip problem's melt force e M' c on the free unknowns is then
        e M c + F_h."""
        a, _, e = self.coefficients(dt)
        F_h = self._history_sum(a, "force")
        col = resistance_matrix(SimpleNamespace(force=np.asarray(F_h)[None]), cols)[:, 0]
        Mp = np.array(M, dtype=float, copy=True)
        Mp[:, 0] += col / (e * c0)
        return e, Mp

    def basis_with_history(self, basis, dt: float, w):
        """The basis with the step's history column appended, and the column weights
        ``w`` (basis units, e·c) with its weight 1 appended: for
        :func:`~micro.rve_balance.measure` and :func:`~micro.rve_balance.pressure_stats`."""
        a, _, _ = self.coefficients(dt)
        cat = {k: np.concatenate([getattr(basis, k), np.asarray(self._history_sum(a, k))[None]])
               for k in ("force", "force_pressure", "force_viscous", "pressure", "macro")}
        return dataclasses.replace(basis, **cat), np.concatenate([np.asarray(w, dtype=float), [1.0]])

    # ---------------------------------------------------------------------------------
    def produce(self, a, b, D) -> None:
        """The modes' update from the carried fields and D(u^{n+1}) (1/s, the field
        ``D``): τ_i ← a_i τ_i + b_i 2 (η_i/η_0) D (the exponential integrator)."""
        for t, ai, bi, eta in zip(self.f.tau, a, b, self.eta_i):
            t.x.array[:] = ai * t.x.array + bi * 2.0 * (eta / self._eta_ref) * D.x.array

    def update(self, m, V, dt: float) -> None:
        """After the step's velocities: the melt velocity u^{n+1} = u(V) + Σ a_i u_i/e (the
        fibre velocities ``V``, µm/s (n_f, 2), on the factorisation of the basis, and the
        history columns' velocities) and the modes updated (:meth:`produce`)."""
        a, b, e = self.coefficients(dt)
        f = self.f
        info = m.solver.solve(np.asarray(V, dtype=float), case="RVE path with memory: the step's melt velocity")
        if info.refactorised:  # pragma: no cover - the basis's factorisation is current
            log.warning("RVE path with memory: the step's velocity solve refactorised the matrix")
        fm = m.solver.forms
        f.u.x.array[:] = fm.w.x.array[f.vmap] + self._history_sum(a, "velocity") / e
        f.u.x.scatter_forward()
        f.tmp.interpolate(f._D_expr)  # D(u^{n+1}) projected cell by cell, then as DG1 (the same polynomials)
        f.D.interpolate(f.tmp)
        self.produce(a, b, f.D)

    def advect(self, m, D_new, dt: float) -> None:
        """The fields carried over ``dt`` (s) by β = u − w on the mesh ``m`` at the step's
        start, before it moves: w = (``D_new`` − the mesh's displacement now)/Δt, ``D_new``
        (µm, the motion's node layout) its displacement at the step's end; the DG dofs then
        ride with the nodes to the step's end."""
        f = self.f
        w = (np.asarray(D_new) - m.motion.D) / dt
        f.beta.x.array[:] = f.u.x.array - w.ravel()
        self.substeps += f.adv.advect(f.tau, dt)

    def remesh(self, m_old, shift, D, m_new, step: int, gamma: float) -> None:
        """The path meshes anew (the fields already advected over the step, :meth:`advect`):
        the old mesh moved to the step's end (``shift`` µm from its reference, ``D`` its
        :meth:`~micro.ale.RigidFibreMotion.displacement`), the fields interpolated from it
        onto ``m_new`` (the same melt); the transfer measured (:attr:`transfers`: step, γ,
        integral change, round-trip L2, moved, wall_s)."""
        moved = True
        try:
            m_old.motion.move_to(shift, D)
        except MeshMotionError as ex:  # beyond the motion's own limit: interpolated from the unmoved mesh
            log.warning("RVE path with memory: the old mesh cannot move to the remeshed packing (%s); the modes "
                        "are interpolated from it unmoved", ex)
            moved = False
        old = self.f
        t0 = time.perf_counter()
        new = _Fields(m_new, self.n_modes, self.cfl)
        d_int, rt = 0.0, 0.0
        to_new = _interpolation(new.L, old.S)
        to_old = _interpolation(old.L, new.S)
        back = fem.Function(old.S)
        for t_old, t_new in zip(old.tau, new.tau):
            _carry(t_old, t_new, new.tmp, to_new)
            _carry(t_new, back, old.tmp, to_old)
            nrm = old.norm(t_old)
            if nrm > 0:
                d_int = max(d_int, float(np.linalg.norm(new.integral(t_new) - old.integral(t_old)))
                            / (math.sqrt(old.area) * nrm))
                back.x.array[:] -= t_old.x.array
                rt = max(rt, old.norm(back) / nrm)
        rec = dict(step=int(step), gamma=float(gamma), integral_change=d_int, round_trip_L2=rt, moved=moved,
                   wall_s=time.perf_counter() - t0)
        self.transfers.append(rec)
        log.info("RVE path with memory: modes transferred at γ = %.4g: integral change %.3g, round trip %.3g",
                 gamma, d_int, rt)
        if old is not self._first:
            old.destroy()
        self.f = new

    def end(self) -> dict:
        """After a path: the fields of a mesh made on the way freed; returns the record
        {'transfers': [...], 'advection_substeps': n}."""
        if self.f is not None and self.f is not self._first:
            self.f.destroy()
        self.f = self._first
        return dict(transfers=list(self.transfers), advection_substeps=int(self.substeps))

    def close(self) -> None:
        self.end()
        if self._first is not None:
            self._first.destroy()
            self._first = self.f = None


def _carry(f_from, f_to, tmp, data) -> None:
    """``f_to`` (a DG1 field) ← ``f_from`` (a field on another mesh), sampled at the
    interior points of ``tmp``'s space on ``f_to``'s mesh, then interpolated cell by cell
    (the same polynomials: exact)."""
    tmp.x.array[:] = 0.0
    tmp.interpolate_nonmatching(f_from, *data)
    tmp.x.scatter_forward()
    f_to.interpolate(tmp)
    f_to.x.scatter_forward()


def _interpolation(V_to, V_from):
    """(cells, interpolation data) for ``Function.interpolate_nonmatching`` onto every
    local cell of ``V_to``'s mesh from ``V_from`` (DOLFINx 0.11)."""
    msh = V_to.mesh
    im = msh.topology.index_map(msh.topology.dim)
    cells = np.arange(im.size_local, dtype=np.int32)
    return cells, fem.create_interpolation_data(V_to, V_from, cells, padding=1e-3)
