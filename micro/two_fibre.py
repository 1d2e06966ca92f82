"""The two-fibre model (paper sec. 2.2, 3.1, Fig. 4, 6, 7).

Two rigid fibres of diameter d_f in a cell periodic in x and y (width d_f + d_l, height
from the volume fraction). Fibre 1 is held; fibre 2 is pressed onto it by F_N (−y) into
contact at the clearance d_cl (step 1), then driven in +x at v_s with its y free, so that
it slides round fibre 1 (step 2). Everything is measured at the instant of vertical
alignment: the global rate γ̇ = v_s/h_f (h_f = d_f + d_cl, the centre distance), the
force F_x that drives fibre 2 (the paper's reaction), and η_TwoFibre = (F_x/A)/γ̇ with
A = (d_f + d_l) × 1 µm.

Analysis (this module: ``"quasi-steady"``): the melt is solved at that one instant, on
the aligned configuration, viscous (a Maxwell law in its relaxed, steady limit η_0; a
generalized Newtonian law as it is). The contact then holds fibre 2 at d_cl, so its
velocity is (v_s, 0); the normal contact force is F_y,FF = F_N − F_y,FM and, if the melt
lifts fibre 2 (F_y,FM > F_N), fibre 2 leaves the contact with the separation rate that
balances F_N (``separation_rate``; on the moving path the separation is followed in
time and ``d`` is d_cl + the opening at alignment, :mod:`micro.two_fibre_path`). Friction: Coulomb, F_x,FF = μ_f F_y,FF; or the
paper's threshold spring on fibre 2 with friction off, whose force has reached its
plateau F_s = μ_f F_N by alignment when fibre 2 started at least one spring travel away
(``start_offset``). For a linear law the melt force is R·U from one factorisation and
two back-solves, so every rate costs nothing more.

Signs of the reported forces (µN per µm of fibre):
    F_x_FM   melt resistance to fibre 2's motion (positive opposes +x)
    F_x_FF   resistance from fibre 1: friction (or the spring)
    F_x      the driving force = the reaction at fibre 1, computed from fibre 1's side
    F_y_FM   melt force on fibre 2 in +y (lift)
    F_y_FF   contact force of fibre 1 on fibre 2 in +y (≥ 0)
    F_N_check  the normal load recovered from fibre 1's side: F_y_FM + F_y_FF
F_x and F_N_check are computed from the forces on fibre 1 (its melt force and the
contact), so ``F_x = F_x_FM + F_x_FF`` and ``F_N_check = F_N`` are real checks: they hold
only if the FE forces on the two fibres balance, as they must in a periodic cell.

Sweeps: :func:`run_two_fibre` runs one model; :func:`run_variants` runs the friction,
spring, transient and moving-path variants (:data:`VARIANTS`), cached (:mod:`micro.sweeps`).
The parameters live in :mod:`micro.two_fibre_setup`, the record of a sweep in
:mod:`micro.two_fibre_result`; both are importable from here.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from .calibration import resolve_law
from .checks import rates_array
from .friction import Coulomb, ThresholdSpring
from .mesh import MeshSpec
from .objective_melt import ObjectiveMaxwell
from .rates import PAPER_RATES
from .sweeps import SweepEntry, entry_key, run_sweep
from .two_fibre_result import TwoFibreResult
from .two_fibre_setup import TwoFibreSetup

__all__ = ["TwoFibreSetup", "TwoFibreResult", "TwoFibreModel", "DEFAULT_RATES", "DEFAULT_MESH", "MESH_PRESETS",
           "VARIANTS", "run_two_fibre", "run_variants", "no_polymer_path"]

log = logging.getLogger(__name__)

#: micro.advection.CFL_MAX, repeated here so that making a model imports no FE (a test
#: checks that they agree).
_CFL_MAX = 0.25

#: The paper's 15 rates (:data:`micro.rates.PAPER_RATES`), 1/s.
DEFAULT_RATES = PAPER_RATES

#: Named meshes (h_max, h_min, gap_elements, order; µm). "default": the paper's 0.1 µm
#: seed with 0.01 µm in the gap (docs/two_fibre.md has the convergence study); "coarse":
#: twice as coarse, for quick runs.
MESH_PRESETS = {
    "coarse": {"h_max": 0.2, "h_min": 0.02, "gap_elements": 1.0, "order": 2},
    "default": {"h_max": 0.1, "h_min": 0.01, "gap_elements": 1.0, "order": 2},
}

#: The default two-fibre mesh (the "default" preset).
DEFAULT_MESH = MeshSpec(**MESH_PRESETS["default"])

#: The variants of the two-fibre sweep (:func:`run_variants`, the scene's ``[two_fibre]
#: variants``): name → (friction, analysis, fibre path).
VARIANTS = {
    "friction": ("coulomb", "quasi-steady", "aligned"),
    "spring": ("spring", "quasi-steady", "aligned"),
    "transient": ("coulomb", "transient", "aligned"),
    "moving-path": ("coulomb", "transient", "moving"),
}

#: Rates a cached two-fibre sweep computes and saves at a time (an interrupted sweep
#: resumes from the last ones saved).
_CHUNK = 4


def _mesh_spec(mesh) -> MeshSpec:
    """The MeshSpec of a preset name, a MeshSpec or None (:data:`DEFAULT_MESH`)."""
    if mesh is None:
        return DEFAULT_MESH
    if isinstance(mesh, str):
        if mesh not in MESH_PRESETS:
            raise ValueError(f"unknown two-fibre mesh preset {mesh!r}; the presets are {sorted(MESH_PRESETS)}")
        return MeshSpec(**MESH_PRESETS[mesh])
    if isinstance(mesh, MeshSpec):
        return mesh
    raise TypeError(f"mesh must be a preset name {sorted(MESH_PRESETS)} or a MeshSpec, got {mesh!r}")


def _contact_and_friction(setup: TwoFibreSetup, Fy_FM: float, apart: bool = False):
    """Normal contact force and x-resistance from fibre 1 for a melt lift Fy_FM;
    ``apart``: fibre 2 has left the contact (its separation balances F_N: the melt
    carries the load, up to the balance's tolerance)."""
    N = setup.F_N - Fy_FM
    in_contact = N >= 0.0 and not apart
    N = max(N, 0.0) if in_contact else 0.0
    if setup.friction == "coulomb":
        Fx_FF = Coulomb(setup.mu_f).sliding_force(N)
    else:  # the spring is on fibre 2 itself: it resists whether or not the fibres touch
        travel = setup.start_offset
        Fx_FF = float(ThresholdSpring(setup.F_s, setup.spring_travel).force(travel))
    return N, Fx_FF, in_contact


class TwoFibreModel:
    """The two-fibre model for one geometry, load and melt law; its melt response is
    computed once (lazily, only with polymer) and reused by every friction variant.

    Args:
        setup: the model's parameters.
        law: a :class:`~micro.melt.MeltLaw` or the name of a shipped PEEK law
            ('maxwell', the paper's linear PRF, by default; 'cross'; 'carreau-yasuda').
            Not used without polymer.
        mesh: a :class:`~micro.mesh.MeshSpec` or a preset name (:data:`MESH_PRESETS`; default
            :data:`DEFAULT_MESH`).
        analysis: 'quasi-steady' (one instant at vertical alignment, viscous) or
            'transient' (step 2 followed in time from rest: fibre 2 driven at v_s for
            the sliding time t_s = start_offset/v_s on the aligned configuration, the
            melt's memory integrated in ``n_steps`` implicit steps; see
            docs/two_fibre.md for what this leaves out). A generalized Newtonian melt has
            no memory, so for it the two analyses coincide and the transient one is
            not recomputed.
        n_steps: time steps of the transient analysis.
        path: for the transient analysis, 'aligned' (default: the configuration of
            vertical alignment throughout) or 'moving' (fibre 2 slides along its contact
            circle to alignment on an ALE mesh, :mod:`micro.ale`, and the mode stresses
            are advected with the melt relative to the mesh, :mod:`micro.advection`:
            the memory of the path then gives a lift, which the aligned path cannot).
            Needs a curved mesh (order 2).
        cfl: the Courant number of the advection's sub-steps (moving path only).
        follow_lift_off: on the moving path, follow fibre 2 off the contact in time when
            the melt's lift exceeds F_N (default; :mod:`micro.two_fibre_path`); False
            holds it on the contact circle along the whole path and takes at alignment
            the separation rate of the last step's linear response, as the aligned
            analyses do (what the moving path did before lift-off was followed: it
            keeps the lift the melt gives with the contact held).
        comm: MPI communicator (default COMM_WORLD; unused without polymer).
        solver_options: keyword arguments for :class:`~micro.fibre_flow.FibreFlowSolver`.
    """

    def __init__(self, setup: TwoFibreSetup = TwoFibreSetup(), *, law="maxwell", mesh=None,
                 analysis: str = "quasi-steady", n_steps: int = 5, path: str = "aligned", cfl: float = 0.2,
                 follow_lift_off: bool = True, comm=None, solver_options=None):
        if analysis not in ("quasi-steady", "transient"):
            raise ValueError(f"analysis must be 'quasi-steady' or 'transient', got {analysis!r}")
        if path not in ("aligned", "moving"):
            raise ValueError(f"path must be 'aligned' or 'moving', got {path!r}")
        if not (0.0 < cfl <= _CFL_MAX):
            raise ValueError(f"cfl must lie in (0, {_CFL_MAX}], got {cfl!r}")
        if path == "moving" and analysis != "transient":
            raise ValueError("path='moving' is a transient analysis: give analysis='transient'")
        from .checks import whole_number

        n_steps = whole_number("n_steps", n_steps)  # a whole number ≥ 1 (InputError, a ValueError)
        if path == "moving" and n_steps < 2:
            raise ValueError(f"path='moving' needs n_steps ≥ 2 (one step would not leave the aligned "
                             f"configuration), got {n_steps!r}")
        self.path = path
        if not isinstance(follow_lift_off, (bool, np.bool_)):
            raise ValueError(f"follow_lift_off must be True or False, got {follow_lift_off!r}")
        self.follow_lift_off = bool(follow_lift_off)
        self.n_steps = n_steps
        self.setup = setup
        self.analysis = analysis
        self.law = resolve_law(law) if setup.polymer else None
        self.mesh_spec = _mesh_spec(mesh)
        self.comm = comm
        self.solver_options = solver_options or {}
        self._solver = None
        self._R = None
        self._melt = {}  # rate → (melt force on both fibres (2 × 2), separation rate)
        self.cfl = float(cfl)
        self._memory = False
        if path == "moving" and self.mesh_spec.order != 2:
            raise ValueError("path='moving' needs a curved mesh (MeshSpec order 2)")
        self.path_info = {}  # rate → the moving mesh's extreme area ratios and advection sub-steps
        self.objective_info = {}  # rate → an objective law's quasi-Newton iterations and times
        self._motion = None
        self.mesh_info = {}
        self.setup_wall_s = 0.0

    def _ensure_solver(self):
        if self._solver is not None:
            return self._solver
        from .fe import MPI
        from .fibre_flow import FibreFlowSolver
        from .geometry import two_fibre_cell
        from .mesh import mesh_cell

        t0 = time.perf_counter()
        self.comm = self.comm or MPI.COMM_WORLD
        st = self.setup
        cell = two_fibre_cell(d_f=st.d_f, d_l=st.d_l, volume_fraction=st.volume_fraction, d_cl=st.d_cl)
        moving = self.path == "moving"
        cm = mesh_cell(cell, self.mesh_spec, comm=self.comm, ghost_facets=moving)
        self._cm = cm
        self._solver = FibreFlowSolver(cm, self.law, **self.solver_options)
        self.mesh_info = dict(cm.info, dofs=self._solver.num_dofs, cell=cell.describe())
        self._memory = bool(self._solver.forms.modes) and self.analysis == "transient"
        if self._solver.forms.linear and not self._memory:
            self._R = self._solver.resistance([(1, 0), (1, 1)])
        self.setup_wall_s = time.perf_counter() - t0
        return self._solver

    def melt_forces(self, rate: float):
        """Melt force on both fibres (2 × 2, µN per µm) at vertical alignment for the
        global rate ``rate`` (1/s), and fibre 2's separation rate (µm/s, 0 in contact)."""
        if rate in self._melt:
            return self._melt[rate]
        st = self.setup
        v = rate * st.h_f
        solver = self._ensure_solver()
        if self._memory and isinstance(self.law, ObjectiveMaxwell):
            from . import objective_forms  # FE: imported with the solver, not with the model

            fn = objective_forms.objective_moving_forces if self.path == "moving" else \
                objective_forms.objective_transient_forces
            M, uy = fn(self, solver, rate, v)
        elif self._memory and self.path == "moving":
            M, uy = self._moving_path_forces(solver, rate, v)
        elif self._memory:
            M, uy = self._transient_forces(solver, rate, v)
        elif self._R is not None:
            R, g0 = self._R
            M = -(R @ np.array([v, 0.0]) + g0)
            uy = 0.0
            if M[1, 1] > st.F_N:  # lift-off: the y velocity that balances F_N
                uy = (-st.F_N - g0[1, 1] - R[1, 1, 0] * v) / R[1, 1, 1]
                M = -(R @ np.array([v, uy]) + g0)
        else:
            case = f"two-fibre at {rate:g} 1/s"
            solver.solve([[0.0, 0.0], [v, 0.0]], case=case)
            M = solver.forces()["total"]
            uy = 0.0
            if M[1, 1] > st.F_N:
                M, uy = _lift_off(solver, st, v, M, case)
        self._melt[rate] = (np.array(M)[:, :2], float(uy))  # forces only: fibre rotation is prevented
        return self._melt[rate]

    def _transient_forces(self, solver, rate, v):
        """Step 2 in time on the aligned configuration: fibre 2 at (v, 0) from rest for
        t_s = start_offset / v, ``n_steps`` implicit steps; melt forces at the end."""
        st = self.setup
        t_s = st.start_offset / v
        dt = t_s / self.n_steps
        solver.reset()
        solver.forms.set_time_step(dt)
        U = np.array([[0.0, 0.0], [v, 0.0]])
        for j in self._steps(rate):
            solver.solve(U, case=f"two-fibre transient at {rate:g} 1/s, step {j + 1}/{self.n_steps}")
            if j < self.n_steps - 1:
                solver.forms.update_history()
        return self._final_forces(solver, U)

    def _steps(self, rate):
        """range(n_steps) with a progress bar (:mod:`micro.progress`) while :meth:`run`
        shows them."""
        from .progress import progress

        return progress(range(self.n_steps), desc=f"two-fibre steps at {rate:g} 1/s", comm=self.comm,
                        enable=getattr(self, "_show_progress", True), unit="step")

    def _final_forces(self, solver, U):
        """Melt forces at the last step, and the lift-off there: if the melt lifts fibre 2
        by more than F_N, the affine response in fibre 2's y velocity gives the
        separation rate that balances F_N."""
        st = self.setup
        M = solver.forces()["total"]
        uy = 0.0
        if M[1, 1] > st.F_N:
            R, g0 = solver.resistance([(1, 1)], U_base=U)
            uy = (-st.F_N - g0[1, 1]) / R[1, 1, 0]
            M = -(R[:, :, 0] * uy + g0)
        return M, uy

    def _path_tools(self):
        """The moving mesh and the mode-stress advection (made once, on first use)."""
        if getattr(self, "_motion", None) is None:
            from .advection import PeriodicDGAdvection
            from .ale import ContactPathMotion
            from .fe import MPI, collapse_map, dolfinx

            fm = self._solver.forms
            motion = ContactPathMotion(self._cm, fixed=0, moving=1)
            try:
                V, vmap = collapse_map(fm.W.sub(0))
                self._w_of_v = vmap.reshape(-1, V.dofmap.index_map_bs)
                same = (self._w_of_v.shape == motion._w_of_v.shape and np.array_equal(
                    V.tabulate_dof_coordinates(), motion.V.tabulate_dof_coordinates()))
                if not self.comm.allreduce(same, op=MPI.LAND):  # pragma: no cover - same mesh, same spaces
                    raise RuntimeError("the moving mesh's velocity nodes differ from the solver's")
                self._beta = dolfinx.fem.Function(fm.V, name="relative_velocity")
                self._advection = PeriodicDGAdvection(self._cm, fm.modes[0]["tau"].function_space, self._beta,
                                                      cfl=self.cfl)
            except Exception:
                motion.destroy()
                raise
            self._motion = motion
        return self._motion, self._advection

    def _moving_path_forces(self, solver, rate, v):
        """Step 2 in time on the moving path with the linear modes, lift-off followed
        (:mod:`micro.two_fibre_path`). Melt forces at alignment and fibre 2's
        separation rate there."""
        from .two_fibre_path import LinearModesStep, moving_path_forces

        return moving_path_forces(self, solver, rate, v, LinearModesStep(self, solver, self.setup.start_offset / v /
                                                                         self.n_steps))

    def _carried(self, fm) -> list:
        """The DG fields the moving path carries along the melt's paths: the modes'
        histories (a scheme with more per-mode state adds its fields)."""
        return [m["tau"] for m in fm.modes]

    @staticmethod
    def _mode_history(fm, a, b0, b) -> None:
        """After a step of the moving path: the mode stresses τ^{n+1} with the step's own
        coefficients, then the history h^{n+1} = a τ^{n+1} + b0 2η D^{n+1} that the next
        step carries along the paths (``b`` = b0 + b1 is for a variant with more terms)."""
        fm.update_history()
        fm.set_step(a, b0)
        fm.update_history()

    def run(self, rates=DEFAULT_RATES, *, friction: str | None = None, show_progress: bool = True) -> TwoFibreResult:
        """The sweep over ``rates`` (1/s); ``friction`` overrides the setup's
        ('coulomb' or 'spring')."""
        from .progress import progress
        from .provenance import provenance

        st = self.setup if friction is None else TwoFibreSetup(**{**asdict(self.setup), "friction": friction})
        rates = rates_array(rates, "rate").ravel()
        self._show_progress = show_progress  # the time steps' bars too
        t0 = time.perf_counter()
        n = rates.size
        M = np.zeros((n, 2, 2))
        sep = np.zeros(n)
        if st.polymer:
            self._ensure_solver()
            for i, g in enumerate(progress(rates, desc="two-fibre rates", comm=self.comm, enable=show_progress)):
                M[i], sep[i] = self.melt_forces(float(g))
        F_x_FM, F_y_FM = -M[:, 1, 0], M[:, 1, 1]
        # the opening at alignment: followed on the moving path (:mod:`micro.two_fibre_path`), else 0
        gap = np.array([self.path_info[float(g)]["lift_off"]["opening_at_alignment_um"]
                        if self._memory and self.path == "moving" else 0.0 for g in rates]) if st.polymer else np.zeros(n)
        F_y_FF, F_x_FF, contact = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
        for i in range(n):
            F_y_FF[i], F_x_FF[i], contact[i] = _contact_and_friction(st, F_y_FM[i], apart=sep[i] > 0 or gap[i] > 0)
        # from fibre 1's side: its support S1 = C − M1, C the contact force on fibre 2
        # (−F_x_FF, +F_y_FF for Coulomb; a spring acts on fibre 2 from the frame)
        coulomb = st.friction == "coulomb"
        S1_x = (-F_x_FF if coulomb else 0.0) - M[:, 0, 0]
        S1_y = F_y_FF - M[:, 0, 1]
        F_x = -S1_x + (0.0 if coulomb else F_x_FF)
        eta = (F_x / st.area) * 1e6 / rates
        wall = time.perf_counter() - t0
        res = TwoFibreResult(
            setup=st, law=self.law.parameters() if self.law else None, analysis=self.analysis, gamma_dot=rates,
            v_s=rates * st.h_f, F_x=F_x, F_x_FM=F_x_FM, F_x_FF=F_x_FF, F_y_FM=F_y_FM, F_y_FF=F_y_FF, F_N_check=S1_y,
            d=st.d_cl + gap, separation_rate=sep, in_contact=contact, eta=eta, mesh=self.mesh_info,
            wall_s=wall,
        )
        res.provenance = provenance(self.comm, wall_s=wall, setup_wall_s=self.setup_wall_s,
                                    n_steps=self.n_steps if self.analysis == "transient" else None,
                                    path=self.path if self._memory else None)
        if self._memory and self.path == "moving":
            res.provenance["moving_path"] = {f"{g:g}": self.path_info[float(g)] for g in rates}
        if self.objective_info:
            res.provenance["objective"] = {f"{g:g}": self.objective_info[float(g)] for g in rates
                                           if float(g) in self.objective_info}
        values = np.column_stack([np.asarray(getattr(res, k), dtype=float) for k in TwoFibreResult.ARRAYS])
        if not np.all(np.isfinite(values)):
            raise FloatingPointError(f"two-fibre: a non-finite result at rates {rates[~np.isfinite(values).all(1)]}")
        return res

    def step1_approach(self, *, start_gap: float | None = None, n_points: int = 7) -> dict:
        """Step 1 in time, viscous: fibre 2, held in x at ``start_offset`` left of
        alignment, is pushed down by F_N from a surface gap ``start_gap`` (default
        2 d_cl, "just out of contact") to d_cl. At ``n_points`` gaps (log-spaced) a mesh of
        that configuration gives the approach velocity that balances F_N (a force-driven
        fibre, η_0 for a Maxwell melt); the approach time is t₁ = ∫ dy/|V|.

        Returns gaps (µm), velocities (µm/s), t1 (s) and t1 over the melt's longest
        relaxation time (the transient analysis assumes step 1 has relaxed: t1 ≫ λ_max).
        """
        from .fe import MPI
        from .calibration import peek_380C
        from .fibre_flow import FibreFlowSolver
        from .geometry import two_fibre_cell
        from .melt import MultiModeMaxwell, Newtonian
        from .mesh import mesh_cell

        st = self.setup
        if not st.polymer or st.F_N <= 0:
            raise ValueError("step 1 needs the polymer and a positive F_N")
        start_gap = 2.0 * st.d_cl if start_gap is None else float(start_gap)
        if not start_gap > st.d_cl:
            raise ValueError(f"start_gap must exceed d_cl = {st.d_cl:g} µm, got {start_gap!r}")
        comm = self.comm or MPI.COMM_WORLD
        law = self.law or peek_380C("maxwell")
        law = Newtonian(law.eta0) if isinstance(law, MultiModeMaxwell) else law
        gaps = np.geomspace(st.d_cl, start_gap, int(n_points))
        x0 = -st.start_offset
        y, V = np.empty_like(gaps), np.empty_like(gaps)
        for i, g in enumerate(gaps):
            cell = two_fibre_cell(d_f=st.d_f, d_l=st.d_l, volume_fraction=st.volume_fraction, d_cl=st.d_cl,
                                  gap=float(g), offset_x=x0)
            s = FibreFlowSolver(mesh_cell(cell, self.mesh_spec, comm=comm), law, **self.solver_options)
            U, _ = s.solve_loads(np.zeros((2, 2)), free=[(1, 1)], F_ext=[[0.0, 0.0], [0.0, -st.F_N]],
                                 case=f"two-fibre step 1 at gap {g:.4g} µm")
            s.destroy()
            y[i] = math.sqrt((st.d_f + g) ** 2 - x0 ** 2)
            V[i] = U[1, 1]
        if np.any(V >= 0):
            raise RuntimeError("step 1: fibre 2 does not approach fibre 1 under F_N")
        # t1 = ∫ dy / |V| along the approach, trapezoid in y (1/|V| is smooth in y)
        t1 = float(np.trapezoid(1.0 / np.abs(V), y))
        lam_max = max(self.law.lam) if isinstance(self.law, MultiModeMaxwell) else 0.0
        return {"gaps_um": gaps, "centre_height_um": y, "velocity_um_per_s": V, "t1_s": t1,
                "t1_over_lambda_max": t1 / lam_max if lam_max else float("inf")}

    def close(self) -> None:
        if getattr(self, "_objective_modes", None) is not None:
            self._objective_modes.destroy()
            self._objective_modes = None
        if self._motion is not None:
            self._motion.destroy()
            self._advection.destroy()
            self._motion = None
        if self._solver is not None:
            self._solver.destroy()
            self._solver = None


def run_two_fibre(setup: TwoFibreSetup = TwoFibreSetup(), *, law="maxwell", rates=DEFAULT_RATES, mesh=None,
                  analysis: str = "quasi-steady", n_steps: int = 5, path: str = "aligned", cfl: float = 0.2,
                  comm=None, solver_options=None, show_progress: bool = True) -> TwoFibreResult:
    """Run the two-fibre model once (see :class:`TwoFibreModel` for the arguments)."""
    model = TwoFibreModel(setup, law=law, mesh=mesh, analysis=analysis, n_steps=n_steps, path=path, cfl=cfl,
                          comm=comm, solver_options=solver_options)
    try:
        return model.run(rates, show_progress=show_progress)
    finally:
        model.close()


def run_variants(variants, setup: TwoFibreSetup = TwoFibreSetup(), *, law="maxwell", rates=DEFAULT_RATES, mesh=None,
                 n_steps: int = 5, cache_dir=None, comm=None, show_progress: bool = True) -> tuple[dict, dict]:
    """The two-fibre sweep of several variants (names of :data:`VARIANTS`; each sets the
    friction, the analysis and the fibre path of ``setup``), cached:
    :func:`micro.sweeps.run_sweep`, the mesh split over the ranks of ``comm``.

    With ``cache_dir``, each variant is kept in a file of its own under
    ``cache_dir/two_fibre`` (named by the variant and a digest of its inputs, keyed on
    them and on the code), saved every few rates as they come: a later call computes only
    the rates it lacks, and an interrupted sweep resumes. The variants of one analysis
    and path share one model (its mesh and factorisation). Without polymer the transient
    variants are left out: without melt there is nothing in time to follow.

    Returns:
        ({variant: TwoFibreResult over exactly ``rates``}, {variant: {'rates_computed',
        'rates_cached', 'cache': its file or None}}), on every rank.
    """
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise ValueError(f"unknown two-fibre variants {unknown}; the variants are {list(VARIANTS)}")
    rates = np.atleast_1d(np.asarray(rates, dtype=float))
    law = resolve_law(law) if setup.polymer else None
    spec = _mesh_spec(mesh) if setup.polymer else None  # without melt there is no mesh to make
    models = {}  # (analysis, path) -> the model its variants share

    def compute(friction, analysis, path, part, group, _mesh):  # (the model meshes)
        if (analysis, path) not in models:
            models[analysis, path] = TwoFibreModel(setup, law=law, mesh=spec, analysis=analysis, n_steps=n_steps,
                                                   path=path, comm=group)
        return models[analysis, path].run(part, friction=friction, show_progress=show_progress)

    entries = []
    for v in variants:
        friction, analysis, path = VARIANTS[v]
        if not setup.polymer and analysis == "transient":
            continue
        inputs = {"two_fibre": asdict(replace(setup, friction=friction)), "law": law.parameters() if law else None,
                  "mesh": asdict(spec) if spec else None, "analysis": analysis, "path": path,
                  "n_steps": int(n_steps) if analysis == "transient" else 0}
        entries.append(SweepEntry(
            label=v, name=f"two-fibre variant {v!r}", key=entry_key(inputs, code=__name__),
            load=functools.partial(TwoFibreResult.load, require_digest=True),
            compute=functools.partial(compute, friction, analysis, path), chunk=_CHUNK,
            path=None if cache_dir is None else Path(cache_dir) / "two_fibre" / f"{v}_{entry_key(inputs)}.h5"))
    try:
        results, info = run_sweep(entries, rates, comm=comm)
    finally:
        for m in models.values():
            m.close()
    done = info["rates_computed"]
    return (dict(zip([e.label for e in entries], results)),
            {e.label: {"rates_computed": done[e.label], "rates_cached": int(rates.size - done[e.label]),
                       "cache": None if e.path is None else str(e.path)} for e in entries})


def _lift_off(solver, setup, v, M, case):
    """Secant iteration on fibre 2's y velocity until the melt lift equals F_N."""
    def lift(uy):
        solver.solve([[0.0, 0.0], [v, uy]], case=case + f", separation rate {uy:.3g} µm/s")
        F = solver.forces()["total"]
        return F, F[1, 1] - setup.F_N

    a, fa = 0.0, M[1, 1] - setup.F_N
    b = 1e-6 * max(v, 1e-12)
    Mb, fb = lift(b)
    for _ in range(60):
        if abs(fb) <= 1e-10 * max(setup.F_N, abs(M[1, 1]), 1e-30):
            return Mb, b
        if fb == fa:
            break
        a, fa, b = b, fb, b - fb * (b - a) / (fb - fa)
        Mb, fb = lift(b)
    from .nonlinear import ConvergenceError

    raise ConvergenceError(f"{case}: lift-off balance did not converge (residual {fb:.3e} µN)")


def no_polymer_path(setup: TwoFibreSetup, x) -> dict:
    """Without melt, the driving force along the path of fibre 2 round fibre 1 (rigid
    contact at d_cl, Fig. 7a): fibre 2's centre at horizontal position ``x`` (µm,
    0 = vertical alignment) on the contact circle.

    Coulomb: D = F_N (μ cos θ − sin θ)/(cos θ + μ sin θ); spring with friction off:
    D = F_spring(u) − F_N tan θ, with u the travel from ``x[0]``. θ = asin(x/h_f) is the
    angle of the contact normal from vertical. Returns ``x``, ``theta`` and both forces
    (µN per µm)."""
    x = np.asarray(x, dtype=float)
    if np.any(np.abs(x) >= setup.h_f):
        raise ValueError(f"x must stay on the contact circle |x| < h_f = {setup.h_f:g} µm")
    th = np.arcsin(x / setup.h_f)
    mu, FN = setup.mu_f, setup.F_N
    coul = FN * (mu * np.cos(th) - np.sin(th)) / (np.cos(th) + mu * np.sin(th))
    u = x - x[0]
    spring = ThresholdSpring(setup.F_s, setup.spring_travel).force(u) - FN * np.tan(th)
    return {"x": x, "theta": th, "F_x_coulomb": coul, "F_x_spring": spring}
