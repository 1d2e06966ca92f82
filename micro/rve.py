"""The RVE experiment (paper sec. 2.3, 3.2, Fig. 5, 8-12): a fibre packing sheared to a
strain amplitude of 5 %, fibres held by friction springs, and the shear-banding
diagnostics.

Loading modes (``RVESetup.loading``):

* ``"platens"`` (the paper's): East ↔ West periodic, the South and North sides free
  melt surfaces. The South fibres (within ``south_band`` of y = 0) are fixed; the North
  fibres (within ``north_band`` of y = L_y) move together in x with the control node n4
  at u̇_x(n4) = γ̇ L_y (their y held, as gripped by a platen); rotation prevented. Every
  fibre that is not South carries two rigid-plastic threshold springs (x and y): stuck
  while the melt's pull is below F_s, sliding against exactly F_s once it reaches it.
  The North fibres always slide (they are driven), so their x-springs add n_N F_s to the
  force at n4: the paper's frictional yield at vanishing rate.
  τ_RVE = F_x(n4)/(L_x t), γ̇_RVE = u̇_x(n4)/L_y, η_RVE = τ_RVE/γ̇_RVE.
* ``"periodic"`` (homogenisation): the cell periodic in x and y, driven by the
  macroscopic shear Ḡ = [[0, γ̇], [0, 0]] (u_x = γ̇ y + periodic fluctuation), every fibre
  force-free or on springs, rotation prevented or torque-free; η = Σ_xy/γ̇ from the
  control-node reactions. A spring resists a fibre's motion relative to the affine shear
  at its centre; the cell's free translation is whatever balances the spring forces
  (:func:`~micro.friction.solve_threshold_springs_floating`); the springs are
  rigid-plastic in both analyses. The macro stress is the one that does the cell's
  work, Σ_xy γ̇ L_x L_y t = P_melt + P_springs (the control-node reaction less the power
  the springs' anchors put in); τ_fric = P_springs/(γ̇ L_x L_y t), their share.

Analyses (``analysis``):

* ``"quasi-steady"``: the melt in its steady viscous limit (a Maxwell law relaxed, η_0),
  one instant. With a linear law, the whole melt response is a linear combination of a
  *basis*: the response to each unknown moving at unit velocity (one factorisation and
  one multiple-right-hand-side solve, :meth:`~micro.fibre_flow.FibreFlowSolver.linear_basis`).
  Each rate is then a small convex stick/slip problem
  (:func:`~micro.friction.solve_threshold_springs`): exact, and nearly free.
* ``"transient"``: the constant-rate ramp from rest to the strain amplitude in
  ``n_steps`` implicit steps, with the Maxwell law's memory. On the fixed (initial)
  configuration the melt's velocity at every step is the same combination of the basis
  fields (the history stresses of a linear law only add a pressure gradient), so the
  memory is carried exactly by one "velocity history" per mode; the stick/slip state is
  solved at every step, and a fibre "moved" if its x-spring slid at any step. The fibres'
  displacement is integrated but the mesh is not moved (small-displacement analysis;
  docs/rve.md states what that leaves out).

Sweeps: :func:`run_rve` on one packing; :func:`run_arrangements` on several, cached and
split over MPI (:mod:`micro.sweeps`), in these analyses or along the strain path
(``analysis="path"``: :class:`micro.rve_path.RVEPath`, imported only then). The
parameters live in :mod:`micro.rve_setup`, the record of a sweep in
:mod:`micro.rve_result`; both are importable from here.

Units: µm, µm/s, 1/s, µN per µm of fibre (the paper's; t = 1 µm nominal thickness), Pa.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from . import mesh as meshing  # its mesh_arrays looked up when a sweep runs (tests replace it)
from .calibration import resolve_law
from .checks import rates_array
from .geometry import PeriodicCell
from .melt import MultiModeMaxwell
from .rve_balance import (basis_columns, check_linear_law, free_velocities, frame_velocity, measure, p_min_and_banded,
                          pressure_stats, resistance_matrix)
from .rates import PAPER_RATES
from .rve_path_result import RVEPathResult  # the path's record (light: numpy; no path solver)
from .rve_result import PRESSURE_STATS, RVEResult, per_rate_arrays
from .rve_setup import RVESetup, rve_cell
from .sweeps import SweepEntry, entry_key, run_sweep

__all__ = ["RVESetup", "RVEResult", "RVEModel", "run_rve", "run_arrangements", "arrangement_file", "full_path_controls",
           "rve_cell", "MESH_PRESETS", "DEFAULT_RATES", "PRESSURE_STATS"]

log = logging.getLogger(__name__)

#: The paper's 15 rates (:data:`micro.rates.PAPER_RATES`), 1/s.
DEFAULT_RATES = PAPER_RATES

#: Named meshes (h_max, h_min, gap_elements; µm). "paper": the paper's 0.08 µm seed with
#: the gaps refined (≈ 235,000 quadratic triangles for the default packing; the paper
#: had ≈ 250,000).
MESH_PRESETS = {
    "coarse": dict(h_max=0.5, h_min=0.02, gap_elements=1.0),
    "medium": dict(h_max=0.25, h_min=0.02, gap_elements=1.0),
    "fine": dict(h_max=0.14, h_min=0.02, gap_elements=1.5),
    "paper": dict(h_max=0.08, h_min=0.02, gap_elements=2.0),
}


def _mesh_spec(mesh):
    """(preset name or 'custom', the MeshSpec) of a preset name, a MeshSpec or None
    ('coarse')."""
    if mesh is None:
        mesh = "coarse"
    if isinstance(mesh, str):
        if mesh not in MESH_PRESETS:
            raise ValueError(f"unknown RVE mesh preset {mesh!r}; the presets are {sorted(MESH_PRESETS)}")
        return mesh, meshing.MeshSpec(**MESH_PRESETS[mesh])
    if isinstance(mesh, meshing.MeshSpec):
        return "custom", mesh
    raise TypeError(f"mesh must be a preset name {sorted(MESH_PRESETS)} or a MeshSpec, got {mesh!r}")


class RVEModel:
    """The RVE experiment on one packing.

    Args:
        setup: the :class:`RVESetup`.
        law: a melt law or a shipped PEEK 380 °C law name ('maxwell', the paper's
            linear PRF, is the default; 'cross', 'carreau-yasuda'); the stick/slip
            solution needs a linear law (Newtonian or Maxwell).
        mesh: a preset name (:data:`MESH_PRESETS`, default 'coarse') or a MeshSpec.
        analysis: 'quasi-steady' (default) or 'transient'.
        n_steps: time steps of the transient ramp (≥ 1).
        comm: MPI communicator (default COMM_WORLD).
        mesh_arrays: the cell already meshed, :func:`~micro.mesh.mesh_arrays` of
            ``setup.cell`` at ``mesh``'s spec, given on rank 0 of ``comm`` (None on the
            others): the model then skips gmsh (:func:`run_arrangements` meshes the last
            round's packings ahead on ranks that would otherwise wait).
    """

    def __init__(self, setup: RVESetup | None = None, *, law="maxwell", mesh=None, analysis: str = "quasi-steady",
                 n_steps: int = 20, comm=None, mesh_arrays=None):
        if analysis not in ("quasi-steady", "transient"):
            raise ValueError(f"analysis must be 'quasi-steady' or 'transient', got {analysis!r}")
        from .checks import whole_number

        n_steps = whole_number("n_steps", n_steps)  # a whole number ≥ 1 (InputError, a ValueError)
        self.setup = RVESetup() if setup is None else setup
        self.law = resolve_law(law)
        check_linear_law(self.law)
        self.analysis = analysis
        self.n_steps = int(n_steps)
        self.mesh_name, self.mesh_spec = _mesh_spec(mesh)
        self.comm = comm
        self._mesh_arrays = mesh_arrays
        self._basis = None
        self._M = None
        self.mesh_info = {}
        self.wall = {}

    # ---------------------------------------------------------------------------------
    def _columns(self):
        return basis_columns(self.setup)

    def basis(self):
        """Mesh, solver and the linear basis (built once)."""
        if self._basis is not None:
            return self._basis
        from .fe import MPI
        from .fibre_flow import FibreFlowSolver
        from .mesh import mesh_cell

        self.comm = self.comm or MPI.COMM_WORLD
        t0 = time.perf_counter()
        pre = self.comm.bcast(self._mesh_arrays is not None, root=0)
        if pre:
            from .mesh import build_mesh

            cm = build_mesh(self._mesh_arrays, self.setup.cell, self.mesh_spec, comm=self.comm)
            self._mesh_arrays = None
            # gmsh ran before the model (perhaps on another rank): its time is counted
            # in mesh_s and in total_s, as the work it was
            self.wall["mesh_s"] = cm.info["mesh_wall_s"]
            self._gmsh_before_s = cm.info["gmsh_wall_s"]
        else:
            cm = mesh_cell(self.setup.cell, self.mesh_spec, comm=self.comm)
            self.wall["mesh_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        solver = FibreFlowSolver(cm, self.law)
        self.wall["setup_s"] = time.perf_counter() - t0
        driver, free_cols = self._columns()
        cols = [driver] + free_cols
        b = solver.linear_basis(cols)
        self.wall["basis_s"] = b.wall_s
        self.mesh_info = dict(cm.info, dofs=solver.num_dofs, preset=self.mesh_name, spec=asdict(self.mesh_spec))
        # M[i, j]: melt force on column i's unknown(s) when column j moves at unit rate
        M = resistance_matrix(b, cols)
        self._M = M
        self._cols = cols
        self._basis = b
        self._solver = solver
        return b

    # ---------------------------------------------------------------------------------
    def _frame(self, rate: float) -> np.ndarray:
        """The springs' anchor frame velocity per free unknown (µm/s):
        :func:`~micro.rve_balance.frame_velocity`."""
        return frame_velocity(self.setup, self._cols, rate)

    def _free_velocities(self, e, c0_eff, h_free, kappa=None, z_prev=None, frame=None):
        """The free unknowns' velocities balanced by the springs:
        :func:`~micro.rve_balance.free_velocities`."""
        return free_velocities(self.setup, self._M, e, c0_eff, h_free, kappa, z_prev, frame)

    def run(self, rates=DEFAULT_RATES, *, springs: bool | None = None, F_s: float | None = None,
            analysis: str | None = None, n_steps: int | None = None, show_progress: bool = True) -> RVEResult:
        """The sweep over ``rates`` (1/s, > 0).

        ``springs``, ``F_s``, ``analysis`` and ``n_steps`` override the model's for this
        sweep (and stay set): variants that reuse the mesh and the basis, which do not
        depend on them.
        """
        from dataclasses import replace

        from .progress import progress
        from .provenance import provenance

        if springs is not None or F_s is not None:
            self.setup = replace(self.setup, springs=self.setup.springs if springs is None else bool(springs),
                                 F_s=self.setup.F_s if F_s is None else F_s)
        if analysis is not None:
            if analysis not in ("quasi-steady", "transient"):
                raise ValueError(f"analysis must be 'quasi-steady' or 'transient', got {analysis!r}")
            self.analysis = analysis
        if n_steps is not None:
            from .checks import whole_number

            self.n_steps = whole_number("n_steps", n_steps)
        self._show_progress = show_progress  # the transient steps' bars too

        rates = np.sort(rates_array(np.atleast_1d(rates), "RVE shear rate"))  # finite and > 0
        t_all = time.perf_counter()
        self.basis()
        st = self.setup
        nf = len(st.cell.fibres)
        nr = rates.size
        out = per_rate_arrays(nr, nf)
        t0 = time.perf_counter()
        for i, rate in enumerate(progress(rates, desc="RVE rates", comm=self.comm, enable=show_progress)):
            self._one_rate(i, float(rate), out)
        self.wall["rates_s"] = time.perf_counter() - t0
        # the gmsh time of a mesh made before the model, once (the run that built the basis)
        self.wall["total_s"] = time.perf_counter() - t_all + self.__dict__.pop("_gmsh_before_s", 0.0)
        return RVEResult(setup=st.describe(), law=self.law.parameters(), analysis=self.analysis, gamma_dot=rates,
                         dP_req=st.dP_req if st.loading == "platens" else float("nan"), mesh=self.mesh_info,
                         provenance=provenance(self.comm, n_steps=self.n_steps if self.analysis == "transient" else 0),
                         wall_s=dict(self.wall), **out)

    def _steps(self, n_steps: int, rate: float):
        """range(n_steps) with a progress bar (:mod:`micro.progress`) while :meth:`run`
        shows them."""
        from .progress import progress

        return progress(range(n_steps), desc=f"RVE steps at {rate:g} 1/s", comm=self.comm,
                        enable=getattr(self, "_show_progress", True), unit="step")

    def _one_rate(self, i: int, rate: float, out: dict) -> None:
        st = self.setup
        b = self._basis
        cols = self._cols
        n = len(cols)
        eta_b = b.eta
        c0 = rate * st.cell.Ly if st.loading == "platens" else rate  # driver: v_N (µm/s) or γ̇ (1/s)
        law = self.law
        memory = self.analysis == "transient" and isinstance(law, MultiModeMaxwell)
        t_end = st.strain / rate
        n_steps = self.n_steps if self.analysis == "transient" else 1
        dt = t_end / n_steps
        if memory:
            eta_i = law.eta_modes
            a, bb = law.step_coefficients(dt)
            e = (law.eta_s + float(np.dot(eta_i, bb))) / eta_b
            C = np.zeros((eta_i.size, n))
        else:
            e = law.eta0 / eta_b
        disp = np.zeros(n)
        moved = np.zeros(n - 1, dtype=bool)
        kappa = st.F_s / st.spring_travel * dt if self.analysis == "transient" and st.F_s > 0 else None
        frame = self._frame(rate)
        if st.loading == "periodic":
            kappa = None  # rigid-plastic springs in the periodic loading (see the module docstring)
        z = np.zeros(n - 1)
        for step in self._steps(n_steps, rate):
            h = (eta_i / eta_b * a) @ C if memory else np.zeros(n)
            U_f, s_f, sliding = self._free_velocities(e, e * c0 + h[0], h[1:], kappa, z if kappa else None, frame)
            z = -s_f  # balance forces (minus the spring forces), carried to the next step
            c = np.concatenate([[c0], U_f])
            ceff = e * c + h
            if memory:
                C = a[:, None] * C + bb[:, None] * c[None, :]
            disp += c * dt
            moved |= sliding
        # everything at the measurement instant, from the effective column weights
        w = ceff  # column weights in basis units
        m = measure(st, b, cols, w, c, z, disp, moved, sliding, c0, t_end, rate, frame)
        tau, tau_fric, f_move, mv = m["tau"], m["tau_fric"], m["f_move"], m["mv"]
        force, fp, fv, U, D = m["force"], m["fp"], m["fv"], m["U"], m["D"]
        out["tau_RVE"][i] = tau
        out["eta_RVE"][i] = tau / rate
        out["tau_fric"][i] = tau_fric
        out["R_f"][i] = tau_fric / tau if tau != 0 else 0.0
        out["f_move"][i] = f_move
        out["n_sliding"][i] = int(mv.sum())
        out["U"][i], out["displacement"][i], out["sliding"][i], out["moved"][i] = U, D, m["slide"], mv
        out["spring_force"][i] = m["spring"]
        out["D_p"][i], out["D_s"][i] = fp[:, 0], fv[:, 0]
        stats = self._pressure_stats(w)
        out["pressure_stats"][i] = stats
        out["P_min"][i], out["banded"][i] = p_min_and_banded(stats, st.dP_req, st.loading)
        stats_ok = all(math.isfinite(stats[j + 1]) and math.isfinite(stats[j + 2]) for j in (0, 3) if stats[j] > 0)
        if not all(np.all(np.isfinite(v)) for v in (force, U, D)) or not stats_ok or not math.isfinite(tau):
            from .nonlinear import ConvergenceError

            raise ConvergenceError(f"RVE at {rate:g} 1/s: the solution is not finite")

    def _pressure_stats(self, w) -> np.ndarray:
        """The melt pressure statistics (:func:`~micro.rve_balance.pressure_stats`)."""
        return pressure_stats(self.comm, self._basis, w, self.setup.loading)

    def close(self) -> None:
        if self._basis is not None:
            self._solver.destroy()
            self._basis = None


def run_rve(setup: RVESetup | None = None, *, law="maxwell", rates=DEFAULT_RATES, mesh=None,
            analysis: str = "quasi-steady", n_steps: int = 20, comm=None, show_progress: bool = True) -> RVEResult:
    """Build an :class:`RVEModel`, run the sweep, free the solver."""
    model = RVEModel(setup, law=law, mesh=mesh, analysis=analysis, n_steps=n_steps, comm=comm)
    try:
        return model.run(rates, show_progress=show_progress)
    finally:
        model.close()


def arrangement_file(label, analysis: str = "quasi-steady") -> str:
    """The file name of one arrangement's sweep: a seed's, or a named packing's;
    ``rve_path_…`` for the strain path's record (``analysis="path"``)."""
    head = "rve_path" if analysis == "path" else "rve"
    return f"{head}_seed{label}.h5" if isinstance(label, int) else f"{head}_packing_{label}.h5"


#: The RVEPath arguments that are not step controls (the rest are: ``path_controls``).
_NOT_CONTROLS = ("self", "setup", "law", "mesh", "comm", "mesh_arrays")


def full_path_controls(given: dict | None = None) -> dict:
    """The strain path's step controls (:class:`micro.rve_path.RVEPath`: gap fraction,
    step bounds, remesh ratios, contact, its margin and friction), every one filled in
    with its default where ``given`` leaves it out: what a path sweep's cache key holds.

    Raises:
        ValueError: a name that is not a control of :class:`~micro.rve_path.RVEPath`.
    """
    import inspect

    from .rve_path import RVEPath  # the path's solver, only for a path sweep

    defaults = {k: p.default for k, p in inspect.signature(RVEPath.__init__).parameters.items()
                if k not in _NOT_CONTROLS}
    given = dict(given or {})
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"unknown strain-path control(s) {unknown}; the controls are {sorted(defaults)}")
    return {**defaults, **given}


class _PathArrangement:
    """One arrangement's strain paths in a sweep (:func:`run_arrangements`, the entry's
    ``compute`` and ``close``): one :class:`~micro.rve_path.RVEPath` made at the first
    chunk (from the mesh made ahead), whose initial mesh every later chunk's paths start
    from, freed when the entry is done."""

    def __init__(self, setup, law, mesh, controls: dict, show_progress: bool):
        self.setup, self.law, self.mesh, self.controls = setup, law, mesh, controls
        self.show_progress = show_progress
        self.model = None

    def __call__(self, rates, comm, arrays) -> RVEPathResult:
        from .rve_path import RVEPath  # the path's solver, only for a path sweep

        if self.model is None:
            self.model = RVEPath(self.setup, law=self.law, mesh=self.mesh, comm=comm, mesh_arrays=arrays,
                                 **self.controls)
        return self.model.run(rates, show_progress=self.show_progress)

    def close(self) -> None:
        if self.model is not None:
            self.model.close()
            self.model = None


def _run_arrangement(setup, law, mesh, analysis, n_steps, show_progress, rates, comm, arrays) -> RVEResult:
    """One arrangement's sweep over ``rates`` on ``comm`` (the sweep's ``compute``),
    from the mesh ``arrays`` if they were made ahead."""
    model = RVEModel(setup, law=law, mesh=mesh, analysis=analysis, n_steps=n_steps, comm=comm, mesh_arrays=arrays)
    try:
        return model.run(rates, show_progress=show_progress)
    finally:
        model.close()


def run_arrangements(seeds, *, law="maxwell", rates=DEFAULT_RATES, mesh=None, analysis: str = "quasi-steady",
                     n_steps: int = 20, setup_kw: dict | None = None, out_dir=None, cache_dir=None,
                     group_size: int | None = None, comm=None, show_progress: bool = True, cells: dict | None = None,
                     path_controls: dict | None = None):
    """The sweep for several packings (one per seed, :func:`rve_cell`, and one per
    entry of ``cells``), split over MPI, cached: :func:`micro.sweeps.run_sweep`.

    ``cells`` maps a name (letters, digits, '.', '_', '-') to a packing of one's own (a
    :class:`~micro.geometry.PeriodicCell`, e.g. from
    :func:`~micro.packing.read_packing_csv`); these run after the seeds, under their
    names (``rve_packing_<name>.h5``; the setup's ``seed`` is −1), and ``seeds`` may then
    be empty. An arrangement's key covers its fibres, so a changed packing under the
    same name is computed again.

    The ranks of ``comm`` form groups of ``group_size`` (default: all ranks in one
    group, which then splits each mesh); the groups take the arrangements in turn, and
    idle groups mesh a partial last round's packings ahead. With ``out_dir``, every
    arrangement is written as it completes (``rve_seed<N>.h5``, atomically) with the key
    of its inputs but the rates; a later call with the same inputs loads it and computes
    only the rates it lacks (merged into the file), so an interrupted run resumes. (A
    new rate still costs the arrangement's mesh and factorisation, most of its time.)
    ``cache_dir``, in place of ``out_dir``: a cache for any inputs, the arrangements of
    these (``setup_kw``, law, mesh, analysis, ``n_steps`` or the path's controls) in a
    folder of their own under ``cache_dir/rve``.

    ``analysis="path"``: every arrangement sheared along its strain path
    (:class:`micro.rve_path.RVEPath`, one model per arrangement), with the step controls
    ``path_controls`` (:func:`full_path_controls`: e.g. ``{"contact": True,
    "gap_fraction": 0.25}``; the rest at their defaults; ``n_steps`` is not used). A rate's path is a run of its
    own, so the rates are computed and saved one at a time (``rve_path_seed<N>.h5``, the
    whole :class:`~micro.rve_path_result.RVEPathResult`, steps included): an interrupt
    loses no finished rate. The key covers every control and the code of
    :mod:`micro.rve_path` (and of every micro module it imports).

    Returns:
        (results, info): the :class:`RVEResult` per seed, then per named packing (in the
        order given, on every rank), and {'computed': seeds (names) run at all,
        'loaded': seeds (names) taken whole from the cache, 'rates_computed': {seed
        (name): number of rates run}}, with ``cache_dir`` also 'cache': the folder. With
        ``analysis="path"`` the results are the
        :class:`~micro.rve_path_result.RVEPathResult` per arrangement; its ``.end`` is the
        :class:`RVEResult` (``analysis="path"``; :meth:`micro.table.RheologyTable.from_results`
        takes either).

    Raises:
        ValueError: an unknown analysis, ``path_controls`` given for another
            analysis, an unknown path control; micro.errors.InputError: a bad control
            value or a setup the path does not take (both before anything is computed).
    """
    from .fe import MPI  # the FE stack, when a sweep runs (importing this module stays light)

    comm = comm or MPI.COMM_WORLD
    seeds = [int(s) for s in seeds]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"a seed is given twice: {seeds}")
    cells = dict(cells or {})
    for name, cell in cells.items():
        if not (isinstance(name, str) and name and all(ch.isalnum() or ch in "._-" for ch in name)):
            raise ValueError(f"a packing's name must be letters, digits, '.', '_' or '-', got {name!r}")
        if not isinstance(cell, PeriodicCell):
            raise ValueError(f"packing {name!r} must be a micro.geometry.PeriodicCell, got {type(cell).__name__}")
    labels = seeds + list(cells)  # an arrangement's label: an int seed or a packing's name
    if not labels:
        raise ValueError("no seeds (and no packings) given")
    if out_dir is not None and cache_dir is not None:
        raise ValueError("give out_dir or cache_dir, not both")
    if analysis not in ("quasi-steady", "transient", "path"):
        raise ValueError(f"analysis must be 'quasi-steady', 'transient' or 'path', got {analysis!r}")
    if path_controls is not None and analysis != "path":
        raise ValueError(f"path controls are for analysis='path', not {analysis!r}")
    law = resolve_law(law)
    kw = dict(setup_kw or {})
    _, spec = _mesh_spec(mesh)
    # in the keys: the steps of a transient sweep, the controls of a path (a quasi-steady sweep takes no steps)
    how = {"path": full_path_controls(path_controls)} if analysis == "path" else \
        {"n_steps": int(n_steps) if analysis == "transient" else 0}
    if cache_dir is not None:
        out_dir = Path(cache_dir) / "rve" / entry_key({"setup": kw, "law": law.parameters(), "mesh": asdict(spec),
                                                       "analysis": analysis, **how})
    entries = []
    for label in labels:
        setup = (RVESetup(cell=cells[label], seed=-1, **kw) if label in cells else
                 RVESetup(cell=rve_cell(label), seed=label, **kw))
        inputs = {"setup": setup.describe(), "law": law.parameters(), "mesh": asdict(spec), "analysis": analysis,
                  **how}
        file = None if out_dir is None else Path(out_dir) / arrangement_file(label, analysis)
        arrays = functools.partial(meshing.mesh_arrays, setup.cell, spec)
        if analysis == "path":
            from .rve_path import RVEPath  # the path's solver, only for a path sweep

            RVEPath(setup, law=law, mesh=mesh, **how["path"])  # its checks of the setup and controls, before any run
            job = _PathArrangement(setup, law, mesh, how["path"], show_progress)
            entries.append(SweepEntry(
                label=label, name=f"arrangement {label} (strain path)", key=entry_key(inputs, code="micro.rve_path"),
                load=functools.partial(RVEPathResult.load, require_digest=True), compute=job, close=job.close,
                path=file, mesh=arrays, chunk=1))
            continue
        entries.append(SweepEntry(
            label=label, name=f"arrangement {label}", key=entry_key(inputs, code=__name__),
            load=functools.partial(RVEResult.load, require_digest=True),
            compute=functools.partial(_run_arrangement, setup, law, mesh, analysis, n_steps, show_progress),
            path=file, mesh=arrays))
    results, info = run_sweep(entries, rates, comm=comm, group_size=group_size)
    if cache_dir is not None:
        info["cache"] = str(out_dir)
    return results, info
