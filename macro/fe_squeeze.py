"""Plane-strain finite-element squeeze flow of a tape cross-section: a check of the
thin-film model (:mod:`macro.thin_film`) that also shows the unyielded zones and the
edge effects. This is the public module: the three drivers, and the names a user needs.

* :func:`fe_squeeze`: the strip at one instant, h (m), half-width W (m), closing speed
  V (m/s), on the rectangle;
* :func:`fe_squeeze_under_gap`: under a prescribed gap history h(t) (a rigid roller);
* :func:`fe_squeeze_under_load`: under a load history F(t) (N/m; a compliant roller),
  the closing speed found at each stage;
* results :class:`FESqueezeState`, :class:`FESqueezeHistory` (HDF5), the memory of a
  history :func:`history_bytes`, the field files' series :data:`SERIES_NAME`, and the
  :class:`FEConvergenceError` of a solve that cannot go on.

The model: a strip of width 2W and thickness h between rigid no-slip walls closing at
V = −dh/dt, quasi-steady Stokes flow of any :class:`~macro.laws.ShearLaw` (yield laws
as ``law.regularised(m)``, m in s), the quarter by symmetry with a traction-free free
surface; the load F is that on one roller across the whole width (N/m per unit depth).

The modules under it, each one concept (docs/fe_squeeze.md has the map):

* :mod:`macro.fe_model`: the model, the facet tags, the input checks, the error;
* :mod:`macro.fe_surface`: the free surface: its geometry, the gmsh mesh of the quarter,
  Heun's method on its points;
* :mod:`macro.fe_problem`: the finite-element problem on one mesh (Taylor–Hood P2/P1,
  the forms, the material update at the quadrature points, point values);
* :mod:`macro.fe_solve`: one quasi-steady solve (Newton, Picard, continuation in m), the
  load from the power balance;
* :mod:`macro.fe_records`: the results and their HDF5 files;
* :mod:`macro.fe_fields`: the XDMF field files.

Each time step remeshes (a generalized Newtonian law carries no state but the
geometry); each output step is cut into sub-steps that thin the tape by at most
``max_thinning`` × h. Importing this module imports DOLFINx.

Units: SI at every public function (m, s, m/s, Pa, Pa·s, 1/s, N/m per unit depth).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
from scipy.optimize import brentq

from micro.fe import MPI
from micro.progress import progress as bar
from micro.resources import check_memory

from .fe_fields import SERIES_NAME, write_fields
from .fe_model import (FEConvergenceError, check_history_args, check_mesh_size, check_positive, check_refinement,
                       check_solver, check_thinning, is_newtonian, solve_law)
from .fe_problem import QuarterProblem
from .fe_records import FESqueezeHistory, FESqueezeState, history_bytes, run_provenance
from .fe_solve import Solve, solve
from .fe_surface import area, heun_corrector, heun_predictor, initial_surface
from .laws import LawError, ShearLaw
from .thin_film import FlowCurve, gap_history

__all__ = ["FEConvergenceError", "FESqueezeState", "FESqueezeHistory", "fe_squeeze", "fe_squeeze_under_gap",
           "fe_squeeze_under_load", "history_bytes", "SERIES_NAME"]

log = logging.getLogger(__name__)


# ------------------------------------------------------------------------------------
# one instant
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
    h, W, V = (check_positive("the thickness h", h), check_positive("the half-width W", W),
               check_positive("the closing speed V", V))
    ms = check_mesh_size(mesh_size)
    check_solver(rtol, max_iter, n_samples)
    law_solve, m = solve_law(law, m)
    comm = comm or MPI.COMM_WORLD
    L = h
    sr = check_refinement(surface_refinement)
    free = initial_surface(W / L, 0.5, ms / sr)
    case = f"FE squeeze of {type(law).__name__} at h = {h:g} m, W = {W:g} m, V = {V:g} m/s, m = {m}"
    prob = QuarterProblem(comm, free, 0.5, ms, ms / sr)
    try:
        sol = solve(prob, law, law_solve, m, V=V, L=L, W_ref=W, h=h, rtol=rtol, max_iter=max_iter, case=case)
        xs = np.linspace(0.0, W / L, n_samples)
        p_scale = sol.eta_ref * V / L
        pw = prob.pressure_at(np.column_stack([xs, np.full_like(xs, 0.5)])) * p_scale
        pm = prob.pressure_at(np.column_stack([xs, np.zeros_like(xs)])) * p_scale
        g, _, _ = prob.quadrature_fields(law, sol.rate_scale)
        xq, gq, iq = prob.gather_quadrature(g)
        if out_dir is not None:
            write_fields(out_dir, 0, 0.0, sol, L, law)  # a series of one
        state = FESqueezeState(
            F=sol.F, h=h, W=W, V=V, gamma_dot_max=sol.gamma_dot_max, yielded_fraction=sol.yielded_fraction, m=m,
            mesh_size=ms, num_cells=prob.num_cells, num_dofs=prob.num_dofs, iterations=sol.iterations,
            x_wall=xs * L, p_wall=pw, x_mid=xs * L, p_mid=pm, xq=xq[:, 0] * L, yq=xq[:, 1] * L, gamma_dot_q=gq,
            yielded_q=iq)
    finally:
        prob.destroy()
    state.provenance = run_provenance(comm, law, m, ms, num_cells=state.num_cells, num_dofs=state.num_dofs,
                                      newton_iterations=state.iterations, wall_s=time.perf_counter() - t0)
    log.info("%s: F = %.6g N/m (%d cells, %d dofs, %d Newton its)", case, state.F, state.num_cells, state.num_dofs,
             state.iterations)
    return state


# ------------------------------------------------------------------------------------
# histories
class _Stepper:
    """Shared machinery of the two time-stepping drivers: geometry (scaled by L = h0, m:
    the free-surface points ``free`` and the wall's height ``htop``), the solve at a
    geometry and speed (m/s), and the records (SI)."""

    def __init__(self, law, m, h0, W0, mesh_size, surface_refinement, rtol, max_iter, comm, out_dir, save_every):
        self.law = law
        self.law_solve, self.m = solve_law(law, m)
        self.L = h0
        self.ms = mesh_size
        self.sr = surface_refinement
        self.rtol, self.max_iter = rtol, max_iter
        self.comm = comm
        self.out_dir, self.save_every = out_dir, save_every
        self.series = []  # the saved steps' grids, for the time series file (rank 0)
        self.free = initial_surface(W0 / h0, 0.5, self.ls(0.5))
        self.htop = 0.5
        self.A0 = area(self.free, self.htop)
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
        return QuarterProblem(self.comm, free, htop, self.lc(htop), self.ls(htop))

    def solve(self, prob, V, case, warm=False):
        h = 2.0 * prob.htop * self.L
        W_mean = 2.0 * prob.area * self.L ** 2 / h  # 2 × quarter area / h
        sol = solve(prob, self.law, self.law_solve, self.m, V=V, L=self.L, W_ref=W_mean, h=h, rtol=self.rtol,
                    max_iter=self.max_iter, case=case, warm=warm)
        self.solves += 1
        self.cells, self.dofs = max(self.cells, prob.num_cells), max(self.dofs, prob.num_dofs)
        return sol

    def surface_velocity(self, sol: Solve, pts, htop, V):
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
        A = area(free, htop)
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
            self.series = write_fields(self.out_dir, index, t, sol, self.L, self.law, self.series)

    def advance(self, free, u0, u1, dt, htop_new):
        """Corrector: trapezoid of the two velocities, wall at htop_new, spacing kept."""
        return heun_corrector(free, u0, u1, dt, self.L, htop_new, self.ls(htop_new))

    def predict(self, free, u0, dt, htop_new):
        """Predictor: (the moved points, the polygon to mesh, clipped to the wall)."""
        return heun_predictor(free, u0, dt, self.L, htop_new)

    def finish(self, n_steps, t0, h5_path):
        """The history of a completed run, saved to ``h5_path`` (rank 0) if given."""
        hist = self.history("ok", n_steps, t0)
        if h5_path is not None and self.comm.rank == 0:
            hist.save(h5_path)
        return hist

    def history(self, status, n_steps, t0):
        r = self.rows
        prov = run_provenance(self.comm, self.law, self.m, self.ms, n_steps=n_steps, substeps=self.substeps,
                              surface_refinement=self.sr, max_cells=self.cells,
                              max_dofs=self.dofs, solves=self.solves, wall_s=time.perf_counter() - t0,
                              scheme="remesh every step; Heun (explicit trapezoid) on the free-surface points")
        a = {k: np.asarray(v, dtype=float) for k, v in r.items()}
        return FESqueezeHistory(t=a["t"], h=a["h"], W=a["W"], x_max=a["x_max"], x_contact=a["x_contact"], V=a["V"],
                                F=a["F"], gamma_dot_max=a["gd"], yielded_fraction=a["yf"], area_drift=a["drift"],
                                flowing=a["V"] > 0, free_surface=list(self.shapes), status=status, m=self.m,
                                mesh_size=self.ms, n_steps=n_steps, provenance=prov)


def _check_history_memory(n_steps, mesh_size, surface_refinement, comm):
    """Refuse (LawError, with the GB it needs) a history that cannot fit in memory."""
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
    t0 = time.perf_counter()
    W0 = check_positive("W0", W0)
    t_end, n_steps, ms = check_history_args(t_end, n_steps, mesh_size, save_every)
    check_solver(rtol, max_iter)
    max_thinning = check_thinning(max_thinning)
    comm = comm or MPI.COMM_WORLD
    _check_history_memory(n_steps, ms, check_refinement(surface_refinement), comm)
    ts, hs, Vs = gap_history(gap, t_end, n_steps, gap_rate)
    st = _Stepper(law, m, hs[0], W0, ms, check_refinement(surface_refinement), rtol, max_iter, comm, out_dir,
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
    t0 = time.perf_counter()
    h0, W0 = check_positive("h0", h0), check_positive("W0", W0)
    t_end, n_steps, ms = check_history_args(t_end, n_steps, mesh_size, save_every)
    check_solver(rtol, max_iter)
    load_rtol = check_positive("load_rtol", load_rtol)
    max_thinning = check_thinning(max_thinning)
    comm = comm or MPI.COMM_WORLD
    _check_history_memory(n_steps, ms, check_refinement(surface_refinement), comm)
    st = _Stepper(law, m, h0, W0, ms, check_refinement(surface_refinement), rtol, max_iter, comm, out_dir,
                  save_every)
    name = type(law).__name__
    ts = np.linspace(0.0, t_end, n_steps + 1)
    v_floor = 1e-9 * h0 / t_end
    curve = None if is_newtonian(st.law_solve) else FlowCurve(st.law_solve)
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
