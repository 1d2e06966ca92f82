"""Transient analysis of the two-fibre model: step 2 followed in time.

Fibre 2 starts at rest ``start_offset`` µm left of vertical alignment, in contact with
fibre 1 (step 1 is taken as finished and relaxed: the squeeze onto the contact takes far
longer than the melt's longest relaxation time, see docs/two_fibre.md), and is driven
in +x at v_s. In contact it moves along the contact circle, with velocity
v_s (1, −x/y) relative to fibre 1's centre; the contact normal force N and the driving
force D follow from fibre 2's equilibrium with the melt force, the load F_N and the
friction (or the spring). The path is cut into ``n_steps`` equal steps in x; each step
has its own mesh of the configuration at its end (the melt geometry changes as fibre 2
moves), built once and reused for every rate.

Melt memory (Maxwell law): each step is one implicit step of the mode equations
(exponential integrator). The mode stresses are carried from one step's mesh to the next
along the material paths (semi-Lagrangian: the stress at x comes from the previous
step's field at the foot x − u Δt of the characteristic, first order, wrapped by
periodicity), so that stress travels with the melt as in the paper's Lagrangian model.
A generalized Newtonian melt has no memory: its transient answer at alignment is the
quasi-steady one, computed along the same path.

If the melt ever pushes fibre 2 off the contact (N < 0) the analysis stops with an
error that names the rate: the path of a lifted fibre is not followed.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict

import numpy as np

from .friction import ThresholdSpring
from .melt import check_rates
from .two_fibre import DEFAULT_MESH, TwoFibreResult, TwoFibreSetup, _resolve_law

__all__ = ["TwoFibreTransient"]

log = logging.getLogger(__name__)


def _eval_global(func, pts: np.ndarray, comm) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate ``func`` at points (N × 2, this rank's) on a distributed mesh.

    Every rank looks up every rank's points in its own cells; the lowest rank whose
    cell contains a point supplies its value. A point in no cell (a foot that lands a
    rounding error outside the melt, e.g. on a curved fibre surface) takes the value of
    the closest cell, extended from it. Returns (values (N × value_size), inside (N,)):
    ``inside`` is False where the closest-cell extension was used."""
    import dolfinx.geometry as geo

    from ._dolfinx import MPI

    mesh = func.function_space.mesh
    tdim = mesh.topology.dim
    all_pts = np.concatenate(comm.allgather(pts)) if comm.size > 1 else pts
    counts = comm.allgather(len(pts)) if comm.size > 1 else [len(pts)]
    P = np.zeros((len(all_pts), 3))
    P[:, :2] = all_pts
    trees = getattr(mesh, "_cfpeek_trees", None)
    if trees is None:
        n_cells = mesh.topology.index_map(tdim).size_local + mesh.topology.index_map(tdim).num_ghosts
        cells_all = np.arange(n_cells, dtype=np.int32)
        trees = (geo.bb_tree(mesh, tdim), geo.create_midpoint_tree(mesh, tdim, cells_all))
        mesh._cfpeek_trees = trees
    tree, mid = trees
    coll = geo.compute_colliding_cells(mesh, geo.compute_collisions_points(tree, P), P)
    n = len(all_pts)
    vs = int(np.prod(func.ufl_shape)) if func.ufl_shape else 1
    cell_of = np.full(n, -1, dtype=np.int32)
    for i in range(n):
        c = coll.links(i)
        if len(c):
            cell_of[i] = c[0]
    inside = cell_of >= 0
    # closest cell for the rest, with its distance (to pick the nearest rank's cell)
    dist = np.where(inside, 0.0, np.inf)
    out_idx = np.nonzero(~inside)[0]
    if out_idx.size and mesh.topology.index_map(tdim).size_local > 0:
        cc = geo.compute_closest_entity(tree, mid, mesh, P[out_idx])
        ok = cc >= 0
        if ok.any():
            d2 = geo.squared_distance(mesh, tdim, cc[ok], P[out_idx[ok]])
            cell_of[out_idx[ok]] = cc[ok]
            dist[out_idx[ok]] = np.sqrt(np.maximum(d2, 0.0))
    if comm.size > 1:
        best = np.empty_like(dist)
        comm.Allreduce(dist, best, op=MPI.MIN)
        mine = (dist == best) & np.isfinite(dist)
        first = np.where(mine, comm.rank, comm.size)
        owner = np.empty_like(first)
        comm.Allreduce(first, owner, op=MPI.MIN)
        use = owner == comm.rank
        any_inside = np.empty_like(inside)
        comm.Allreduce(inside.astype(np.int8), any_inside.view(np.int8) if False else (tmp := np.empty(n, np.int8)), op=MPI.MAX)
        inside = tmp.astype(bool)
    else:
        use = cell_of >= 0
    vals = np.zeros((n, vs))
    sel = np.nonzero(use)[0]
    if sel.size:
        vals[sel] = func.eval(P[sel], cell_of[sel]).reshape(sel.size, -1)
    if comm.size > 1:
        tot = np.empty_like(vals)
        comm.Allreduce(vals, tot, op=MPI.SUM)
        vals = tot
    start = sum(counts[: comm.rank])
    return vals[start: start + len(pts)], inside[start: start + len(pts)]


class TwoFibreTransient:
    """The two-fibre model followed in time along step 2 (see the module docstring).

    Args:
        setup: the model's parameters (``start_offset`` is the path length, µm).
        law: a :class:`~micro.melt.MeltLaw` or a shipped law's name ('maxwell').
        mesh: a :class:`~micro.mesh.MeshSpec` (default the quasi-steady default).
        n_steps: steps along the path (equal steps in x).
        comm: MPI communicator.
    """

    def __init__(self, setup: TwoFibreSetup = TwoFibreSetup(), *, law="maxwell", mesh=None, n_steps: int = 10,
                 comm=None, solver_options=None):
        if not setup.polymer:
            raise ValueError("the transient analysis needs the polymer (without it the answer is the contact law)")
        if int(n_steps) < 1:
            raise ValueError(f"n_steps must be ≥ 1, got {n_steps!r}")
        from ._dolfinx import MPI

        self.setup = setup
        self.law = _resolve_law(law)
        self.mesh_spec = DEFAULT_MESH if mesh is None else mesh
        self.n_steps = int(n_steps)
        self.comm = comm or MPI.COMM_WORLD
        self.solver_options = solver_options or {}
        self.x = np.linspace(-setup.start_offset, 0.0, self.n_steps + 1)  # fibre 2 centre, relative to fibre 1
        self.y = np.sqrt(setup.h_f ** 2 - self.x ** 2)
        self._path = None
        self.setup_wall_s = 0.0
        self.mesh_info = {}

    def _build_path(self):
        if self._path is not None:
            return self._path
        from .fibre_flow import FibreFlowSolver
        from .geometry import two_fibre_cell
        from .mesh import mesh_cell

        t0 = time.perf_counter()
        st = self.setup
        self._path = []
        for j in range(self.n_steps + 1):
            cell = two_fibre_cell(d_f=st.d_f, d_l=st.d_l, volume_fraction=st.volume_fraction, d_cl=st.d_cl,
                                  offset_x=float(self.x[j]))
            cm = mesh_cell(cell, self.mesh_spec, comm=self.comm)
            s = FibreFlowSolver(cm, self.law, **self.solver_options)
            self._path.append(s)
        last = self._path[-1]
        self.mesh_info = dict(last.cm.info, dofs=last.num_dofs, cell=last.cm.cell.describe(), path_meshes=len(self._path))
        self.setup_wall_s = time.perf_counter() - t0
        return self._path

    # ---------------------------------------------------------------------------------
    def _transfer(self, old, new, dt: float) -> int:
        """Carry the mode stresses of ``old`` to ``new`` along the characteristics
        (foot x − u Δt, wrapped by periodicity); returns how many foot points lay
        outside the old melt and took the closest cell's extended value."""
        cell = new.cm.cell
        comm = self.comm
        u_old = old.forms.w.sub(0).collapse()
        state = {}

        def feet(x):
            if "f" not in state:
                pts = np.ascontiguousarray(x[:2].T)
                u, _ = _eval_global(u_old, pts, comm)
                f = pts - dt * u[:, :2]
                f[:, 0] %= cell.Lx
                f[:, 1] %= cell.Ly
                state["f"] = f
            return state["f"]

        misses = 0
        for i, m in enumerate(new.forms.modes):
            def fn(x, i=i):
                nonlocal misses
                v, inside = _eval_global(old.forms.modes[i]["tau"], feet(x), comm)
                if i == 0:
                    misses += int((~inside).sum())
                return np.ascontiguousarray(v.T)
            m["tau"].interpolate(fn)
        return comm.allreduce(misses)

    def _reset(self):
        for s in self._path:
            s.reset()

    def run(self, rates, *, friction: str | None = None, show_progress: bool = True) -> TwoFibreResult:
        """The transient sweep over ``rates`` (1/s); ``friction`` overrides the setup's."""
        from .progress import progress
        from .provenance import provenance
        from .stokes import ConvergenceError

        st = self.setup if friction is None else TwoFibreSetup(**{**asdict(self.setup), "friction": friction})
        rates = check_rates(rates, "rate").ravel()
        path = self._build_path()
        t0 = time.perf_counter()
        n = rates.size
        M_end = np.zeros((n, 2, 2))
        N_end = np.zeros(n)
        D_end = np.zeros(n)
        misses = np.zeros(n, dtype=int)
        memory = bool(path[0].forms.modes)
        spring = ThresholdSpring(st.F_s, st.spring_travel)
        for r, g in enumerate(progress(rates, desc="two-fibre transient", comm=self.comm, enable=show_progress)):
            v = float(g) * st.h_f
            self._reset()
            prev = path[0]
            for j in range(1, self.n_steps + 1):
                s = path[j]
                dt = (self.x[j] - self.x[j - 1]) / v
                case = f"two-fibre transient at {g:g} 1/s, step {j}/{self.n_steps}"
                if memory:
                    s.forms.set_time_step(dt)
                    if j > 1:
                        misses[r] += self._transfer(prev, s, dt)
                U = np.array([[0.0, 0.0], [v, -v * self.x[j] / self.y[j]]])
                s.solve(U, case=case)
                M = s.forces()["total"]
                nx, ny = self.x[j] / st.h_f, self.y[j] / st.h_f
                tx, ty = ny, -nx
                if st.friction == "coulomb":
                    N = (st.F_N - M[1, 1]) / (ny - st.mu_f * ty)
                    D = -M[1, 0] - N * (nx - st.mu_f * tx)
                else:
                    N = (st.F_N - M[1, 1]) / ny
                    D = -M[1, 0] - N * nx + float(spring.force(self.x[j] - self.x[0]))
                if N < 0:
                    raise ConvergenceError(f"{case}: the melt lifts fibre 2 off the contact (normal force {N:.3e} µN); "
                                           "the transient analysis does not follow a lifted fibre")
                if memory:
                    s.forms.update_history()
                prev = s
            M_end[r], N_end[r], D_end[r] = M, N, D
        # at alignment (n = (0, 1)): the same bookkeeping as the quasi-steady analysis
        F_x_FM, F_y_FM = -M_end[:, 1, 0], M_end[:, 1, 1]
        coulomb = st.friction == "coulomb"
        F_y_FF = N_end
        F_x_FF = st.mu_f * N_end if coulomb else np.full(n, float(spring.force(self.x[-1] - self.x[0])))
        S1_x = (-F_x_FF if coulomb else 0.0) - M_end[:, 0, 0]
        S1_y = F_y_FF - M_end[:, 0, 1]
        F_x = -S1_x + (0.0 if coulomb else F_x_FF)
        eta = (F_x / st.area) * 1e6 / rates
        wall = time.perf_counter() - t0
        res = TwoFibreResult(
            setup=st, law=self.law.parameters(), analysis="transient", gamma_dot=rates, v_s=rates * st.h_f, F_x=F_x,
            F_x_FM=F_x_FM, F_x_FF=F_x_FF, F_y_FM=F_y_FM, F_y_FF=F_y_FF, F_N_check=S1_y, d=np.full(n, st.d_cl),
            separation_rate=np.zeros(n), in_contact=np.ones(n, dtype=bool), eta=eta,
            mesh=dict(self.mesh_info, n_steps=self.n_steps, driving_force_from_fibre2=D_end.tolist(),
                      semi_lagrangian_misses=misses.tolist()),
            wall_s=wall,
        )
        res.provenance = provenance(self.comm, wall_s=wall, setup_wall_s=self.setup_wall_s)
        return res

    def close(self) -> None:
        if self._path:
            for s in self._path:
                s.destroy()
        self._path = None
