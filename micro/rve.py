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

Units: µm, µm/s, 1/s, µN per µm of fibre (the paper's; t = 1 µm nominal thickness), Pa.
"""

from __future__ import annotations

import functools
import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from .calibration import resolve_law
from .friction import solve_threshold_springs, solve_threshold_springs_floating
from .geometry import GeometryError, PeriodicCell
from .checks import rates_array
from .melt import GeneralizedNewtonian, MeltLaw, MultiModeMaxwell

__all__ = ["RVESetup", "RVEResult", "RVEModel", "run_rve", "run_arrangements", "rve_cell", "MESH_PRESETS", "DEFAULT_RATES",
           "PRESSURE_STATS"]

log = logging.getLogger(__name__)

#: 13 rates log-spaced over 10⁻³ … 10³ 1/s, plus the paper's reference rates 0.5 and 4.
DEFAULT_RATES = np.unique(np.concatenate([np.logspace(-3, 3, 13), [0.5, 4.0]]))

#: Named meshes (h_max, h_min, gap_elements; µm). "paper": the paper's 0.08 µm seed with
#: the gaps refined (≈ 235,000 quadratic triangles for the default packing; the paper
#: had ≈ 250,000).
MESH_PRESETS = {
    "coarse": dict(h_max=0.5, h_min=0.02, gap_elements=1.0),
    "medium": dict(h_max=0.25, h_min=0.02, gap_elements=1.0),
    "fine": dict(h_max=0.14, h_min=0.02, gap_elements=1.5),
    "paper": dict(h_max=0.08, h_min=0.02, gap_elements=2.0),
}

#: The pressure statistics per rate (columns of ``RVEResult.pressure_stats``): for the
#: positive (+) and negative (−) melt pressure, the area fraction, and the area-weighted
#: mean and standard deviation of log10 |P| (P in Pa).
#: NaN where there is no pressure of that sign.
PRESSURE_STATS = ("frac_pos", "mean_log_pos", "std_log_pos", "frac_neg", "mean_log_neg", "std_log_neg")

_TAU_UNIT = 1e6  # µN per µm / µm → Pa


@functools.lru_cache(maxsize=32)
def _rve_cell(seed, items):
    from .packing import nna_packing

    return nna_packing(seed=seed, **dict(items))


def rve_cell(seed: int = 0, **kw) -> PeriodicCell:
    """The default RVE packing: 40 × 40 µm, NNA, ≈ 60 %, mean diameter 5.2 µm, East/West
    periodic, with a South and a North row of fibres for the platens to grip, grown to
    fill the whole cell (:func:`~micro.packing.nna_packing` with ``edge_rows=True``,
    ``fill='full'``; other keywords are passed on). Cached: the same arguments give the
    same (immutable) cell."""
    kw.setdefault("edge_rows", True)
    kw.setdefault("fill", "full")
    return _rve_cell(int(seed), tuple(sorted(kw.items())))


@dataclass(frozen=True)
class RVESetup:
    """Parameters of the RVE experiment (µm, µN per µm).

    Args:
        cell: the packing (default: :func:`rve_cell` of ``seed``).
        seed: the packing seed when ``cell`` is not given.
        loading: 'platens' (the paper's) or 'periodic' (homogenisation).
        springs: friction springs on (True) or off.
        F_s: the spring threshold μ_f F_N, µN per µm (the paper: 0.01), ≥ 0.
        strain: the strain amplitude γ_RVE at which everything is measured (0.05), > 0.
        north_band, south_band: a fibre whose surface comes within this distance of the
            North (South) side belongs to the North (South) set, µm.
        north_springs: the North fibres carry springs too (True, see the module docstring).
        rotation: 'prevented' (the paper) or 'free' (torque-free fibres).
        spring_travel: δ_s, the travel over which a spring's force rises to F_s in the
            transient analysis, µm (the paper: 0.1); the quasi-steady analysis uses the
            rigid-plastic limit.
        thickness: nominal thickness t, µm (1).
    """

    cell: PeriodicCell | None = None
    seed: int = 0
    loading: str = "platens"
    springs: bool = True
    F_s: float = 0.01
    strain: float = 0.05
    north_band: float = 1.0
    south_band: float = 1.0
    north_springs: bool = True
    rotation: str = "prevented"
    spring_travel: float = 0.1
    thickness: float = 1.0

    def __post_init__(self):
        if self.loading not in ("platens", "periodic"):
            raise ValueError(f"loading must be 'platens' or 'periodic', got {self.loading!r}")
        if self.rotation not in ("prevented", "free"):
            raise ValueError(f"rotation must be 'prevented' or 'free', got {self.rotation!r}")
        if not (isinstance(self.F_s, (int, float)) and math.isfinite(self.F_s) and self.F_s >= 0):
            raise ValueError(f"the spring threshold F_s must be a finite number ≥ 0, got {self.F_s!r}")
        for name in ("strain", "north_band", "south_band", "thickness", "spring_travel"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if self.cell is None:
            object.__setattr__(self, "cell", rve_cell(self.seed))
        cell = self.cell
        if self.loading == "platens":
            if cell.periodic != (True, False):
                raise ValueError(f"the platens loading needs a cell periodic in x only, got periodic={cell.periodic}")
            n, s = self.north, self.south
            if not n:
                raise GeometryError(f"the packing has no North fibres (none within {self.north_band:g} µm of "
                                    f"y = {cell.Ly:g} µm): the platen grips nothing")
            if not s:
                raise GeometryError(f"the packing has no South fibres (none within {self.south_band:g} µm of y = 0)")
            both = set(n) & set(s)
            if both:
                raise GeometryError(f"fibres {sorted(both)} are in both the North and the South set: the cell is "
                                    "too thin for the bands")
        else:
            if cell.periodic != (True, True):
                raise ValueError(f"the periodic loading needs a cell periodic in x and y, got periodic={cell.periodic}")

    @property
    def north(self) -> list[int]:
        """Indices of the North fibres (platens mode)."""
        c = self.cell
        return [k for k, f in enumerate(c.fibres) if f.y + f.r >= c.Ly - self.north_band]

    @property
    def south(self) -> list[int]:
        """Indices of the South fibres (platens mode)."""
        return [k for k, f in enumerate(self.cell.fibres) if f.y - f.r <= self.south_band]

    @property
    def free(self) -> list[int]:
        """Fibres whose velocity the melt and the springs decide."""
        if self.loading == "periodic":
            return list(range(len(self.cell.fibres)))
        fixed = set(self.north) | set(self.south)
        return [k for k in range(len(self.cell.fibres)) if k not in fixed]

    @property
    def spring_fibres(self) -> list[int]:
        """Fibres with springs (the paper's 44 of 54): the free ones, and the North ones
        if ``north_springs``; empty without springs."""
        if not self.springs:
            return []
        if self.loading == "periodic":
            return self.free
        return sorted(self.free + (self.north if self.north_springs else []))

    @property
    def area(self) -> float:
        """A_RVE = L_x × t, µm²."""
        return self.cell.Lx * self.thickness

    @property
    def d_avg(self) -> float:
        """Mean fibre diameter, µm."""
        return float(np.mean([f.d for f in self.cell.fibres])) if self.cell.fibres else float("nan")

    @property
    def dP_req(self) -> float:
        """ΔP_req = F_s/(d_avg t), Pa: the pressure difference across a fibre that
        overcomes its spring."""
        return self.F_s / (self.d_avg * self.thickness) * _TAU_UNIT

    def describe(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "cell"}
        d["cell"] = self.cell.describe()
        d["north"], d["south"] = (self.north, self.south) if self.loading == "platens" else ([], [])
        d["spring_fibres"] = self.spring_fibres
        return d


@dataclass
class RVEResult:
    """An RVE sweep: one entry per rate (first axis), per fibre (second axis).

    Per rate: ``gamma_dot`` (1/s), ``tau_RVE``, ``tau_fric`` (Pa), ``eta_RVE`` (Pa·s),
    ``R_f``, ``f_move``, ``pressure_stats`` (see :data:`PRESSURE_STATS`), ``P_min``
    (|P|_min, the −3σ value of the lower of the two signs, Pa), ``banded`` (|P|_min ≤
    ΔP_req, the paper's criterion for shear banding), ``n_sliding``.
    Per rate and fibre: ``U`` (velocity at the measurement, µm/s, (…, 2)),
    ``displacement`` (µm, (…, 2)), ``sliding`` (x- and y-spring at F_s, (…, 2)),
    ``moved`` (the x-spring reached F_s at some step), ``spring_force`` (force of the
    springs on the fibre, µN per µm, (…, 2)), ``D_p``, ``D_s`` (x pressure and
    skin-friction drag of the melt on the fibre, µN per µm).
    """

    setup: dict
    law: dict
    analysis: str
    gamma_dot: np.ndarray
    tau_RVE: np.ndarray
    tau_fric: np.ndarray
    eta_RVE: np.ndarray
    R_f: np.ndarray
    f_move: np.ndarray
    n_sliding: np.ndarray
    pressure_stats: np.ndarray
    P_min: np.ndarray
    banded: np.ndarray
    U: np.ndarray
    displacement: np.ndarray
    sliding: np.ndarray
    moved: np.ndarray
    spring_force: np.ndarray
    D_p: np.ndarray
    D_s: np.ndarray
    dP_req: float = float("nan")
    mesh: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    wall_s: dict = field(default_factory=dict)

    ARRAYS = ("gamma_dot", "tau_RVE", "tau_fric", "eta_RVE", "R_f", "f_move", "n_sliding", "pressure_stats", "P_min",
              "banded", "U", "displacement", "sliding", "moved", "spring_force", "D_p", "D_s")
    UNITS = {"gamma_dot": "1/s", "tau_RVE": "Pa", "tau_fric": "Pa", "eta_RVE": "Pa s", "R_f": "1", "f_move": "1",
             "n_sliding": "1", "pressure_stats": "1, log10(Pa), log10(Pa) per sign", "P_min": "Pa", "banded": "bool",
             "U": "um/s", "displacement": "um", "sliding": "bool", "moved": "bool", "spring_force": "uN/um",
             "D_p": "uN/um", "D_s": "uN/um"}

    def at(self, rate: float) -> dict:
        """The per-rate scalars at the rate closest to ``rate`` (1/s)."""
        i = int(np.argmin(np.abs(np.log(self.gamma_dot / rate))))
        return {k: getattr(self, k)[i].item() for k in ("gamma_dot", "tau_RVE", "tau_fric", "eta_RVE", "R_f",
                                                         "f_move", "n_sliding", "P_min", "banded")}

    def last_to_move(self) -> list[tuple[int, float]]:
        """Spring fibres in the order they first slide in x with rising rate: (fibre,
        the first rate at which it slides), latest last; fibres that never slide get
        rate inf."""
        out = []
        for k in self.setup["spring_fibres"]:
            idx = np.nonzero(self.moved[:, k])[0]
            out.append((k, float(self.gamma_dot[idx[0]]) if idx.size else math.inf))
        return sorted(out, key=lambda kv: kv[1])

    META = ("setup", "law", "mesh", "provenance", "wall_s")

    def save(self, path) -> None:
        """Write to HDF5 atomically (one dataset per quantity with its unit; setup, law,
        mesh, provenance and wall times as JSON attributes; the content digest).

        Raises:
            micro.io.WriteError: the file cannot be written (a full disk, a read-only
                folder), naming it.
        """
        from .io import write_h5_record

        write_h5_record(path, "cfpeek.rve", arrays={k: getattr(self, k) for k in self.ARRAYS}, units=self.UNITS,
                        meta={k: getattr(self, k) for k in self.META},
                        attrs={"analysis": self.analysis, "dP_req": self.dP_req})

    @classmethod
    def load(cls, path, *, require_digest: bool = False) -> "RVEResult":
        """Read a file written by :meth:`save` (h5py and numpy only), checked: its
        content digest (``require_digest``: there must be one, as in a cache entry)
        and :meth:`problem`.

        Raises:
            FileNotFoundError: no such file.
            micro.errors.DataError: not an RVE record, changed after it was written,
                or implausible values (naming the file and the quantity).
        """
        from .errors import DataError
        from .io import read_h5_record

        try:
            d = read_h5_record(path, "cfpeek.rve", arrays=cls.ARRAYS, meta=cls.META, attrs=("analysis", "dP_req"),
                               require_digest=require_digest)
        except KeyError as e:
            raise DataError(path, f"incomplete RVE record ({e.args[0] if e.args else e})") from None
        d["analysis"], d["dP_req"] = str(d["analysis"]), float(d["dP_req"])
        res = cls(**d)
        problem = res.problem()
        if problem is not None:
            raise DataError(path, problem)
        return res

    def problem(self) -> str | None:
        """What makes this result implausible (None if nothing): arrays of the wrong
        shape or type, non-finite values, rates not positive or repeated, and the
        identities a sweep satisfies: η_RVE γ̇ = τ_RVE, R_f τ_RVE = τ_fric, f_move = the
        fraction of spring fibres that moved, n_sliding = the number that moved,
        f_move and the pressure area fractions in [0, 1], P_min ≥ 0, ``banded`` = (P_min
        ≤ ΔP_req) for the platens (identities to a relative 1e-9)."""
        try:
            return self._problem()
        except (KeyError, TypeError, ValueError, IndexError) as e:
            return f"malformed RVE result ({type(e).__name__}: {e})"

    def _problem(self) -> str | None:
        from .rates import same_rate

        if self.analysis not in ("quasi-steady", "transient"):
            return f"analysis is {self.analysis!r}, not 'quasi-steady' or 'transient'"
        nf = int(self.setup["cell"]["n_fibres"])
        sf = [int(k) for k in self.setup["spring_fibres"]]
        if any(not 0 <= k < nf for k in sf):
            return f"spring fibres {sf} are not all among the {nf} fibres"
        g = np.asarray(self.gamma_dot)
        if g.ndim != 1 or g.size == 0:
            return f"gamma_dot must be a non-empty list of rates, got shape {g.shape}"
        n = g.size
        shapes = {"pressure_stats": (n, len(PRESSURE_STATS)), "U": (n, nf, 2), "displacement": (n, nf, 2),
                  "sliding": (n, nf, 2), "spring_force": (n, nf, 2), "moved": (n, nf), "D_p": (n, nf),
                  "D_s": (n, nf)}
        for k in self.ARRAYS:
            a = np.asarray(getattr(self, k))
            want = shapes.get(k, (n,))
            if a.shape != want:
                return f"{k} has shape {a.shape}, expected {want}"
            kind = "b" if k in ("banded", "sliding", "moved") else "iu" if k == "n_sliding" else "f"
            if a.dtype.kind not in kind:
                return f"{k} has type {a.dtype}, expected {'bool' if kind == 'b' else 'int' if kind == 'iu' else 'float'}"
            if kind == "f" and k != "pressure_stats" and not np.all(np.isfinite(a)):
                return f"{k} is not finite at {_where(a, ~np.isfinite(a), g)}"
        if np.any(g <= 0):
            return f"gamma_dot holds a rate ≤ 0: {float(g[g <= 0][0])!r}"
        for i in range(n - 1):
            if np.any(same_rate(g[i + 1:], g[i])):
                return f"gamma_dot holds the rate {g[i]:g} 1/s twice"
        tau, eta, tf, Rf = (np.asarray(getattr(self, k)) for k in ("tau_RVE", "eta_RVE", "tau_fric", "R_f"))
        scale = np.maximum(np.abs(tau), np.abs(eta * g))
        bad = np.abs(eta * g - tau) > _RTOL * scale
        if bad.any():
            return f"eta_RVE is not tau_RVE / gamma_dot at {_where(eta, bad, g)}"
        bad = np.where(tau != 0, np.abs(Rf * tau - tf) > _RTOL * np.maximum(np.abs(tau), np.abs(tf)), Rf != 0)
        if bad.any():
            return f"R_f is not tau_fric / tau_RVE at {_where(Rf, bad, g)}"
        moved = np.asarray(self.moved)
        fm = np.asarray(self.f_move)
        want = moved[:, sf].mean(axis=1) if sf else np.zeros(n)
        bad = np.abs(fm - want) > 1e-12
        if bad.any():
            return f"f_move is not the fraction of spring fibres that moved at {_where(fm, bad, g)}"
        bad = np.asarray(self.n_sliding) != moved.sum(axis=1)
        if bad.any():
            return f"n_sliding is not the number of fibres that moved at {_where(self.n_sliding, bad, g)}"
        ps = np.asarray(self.pressure_stats, dtype=float)
        for c in (0, 3):
            frac = ps[:, c]
            bad = ~np.isfinite(frac) | (frac < 0) | (frac > 1 + _RTOL)
            if bad.any():
                return f"pressure_stats {PRESSURE_STATS[c]} is outside [0, 1] at {_where(frac, bad, g)}"
            some = frac > 0
            bad = some & ~(np.isfinite(ps[:, c + 1]) & np.isfinite(ps[:, c + 2]) & (ps[:, c + 2] >= 0))
            if bad.any():
                return f"pressure_stats {PRESSURE_STATS[c + 1]}/{PRESSURE_STATS[c + 2]} are not finite at " \
                       f"{_where(ps[:, c + 1], bad, g)}"
        pm = np.asarray(self.P_min)
        if np.any(pm < 0):
            return f"P_min is negative at {_where(pm, pm < 0, g)}"
        if self.setup.get("loading") == "platens":
            if not (math.isfinite(self.dP_req) and self.dP_req >= 0):  # 0 with F_s = 0
                return f"dP_req is {self.dP_req!r}, not a pressure ≥ 0"
            bad = np.asarray(self.banded) != (pm <= self.dP_req)
            if bad.any():
                return f"banded is not P_min <= dP_req at {_where(self.banded, bad, g)}"
        return None


#: Relative slack of the identities an RVE result is checked against (they hold to
#: round-off: each is one floating-point operation when the result is made).
_RTOL = 1e-9


def _where(a, bad, g) -> str:
    """'<value> at <rate> 1/s' for the first bad entry (over the first axis: the rate)."""
    idx = np.argwhere(np.asarray(bad))[0]
    v = np.asarray(a)[tuple(idx)]
    v = v.item() if hasattr(v, "item") else v
    return f"{float(g[idx[0]]):g} 1/s (value {v!r})"


def _mesh_spec(mesh):
    from .mesh import MeshSpec

    if mesh is None:
        mesh = "coarse"
    if isinstance(mesh, str):
        if mesh not in MESH_PRESETS:
            raise ValueError(f"unknown RVE mesh preset {mesh!r}; the presets are {sorted(MESH_PRESETS)}")
        return mesh, MeshSpec(**MESH_PRESETS[mesh])
    if isinstance(mesh, MeshSpec):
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
        if isinstance(self.law, GeneralizedNewtonian) and not self.law.is_newtonian:
            raise TypeError(f"the RVE needs a linear melt law (Newtonian or Maxwell) for its exact stick/slip "
                            f"solution; {type(self.law).__name__} is shear-thinning. Use law='maxwell' (the paper's "
                            "linear PRF) or a Newtonian law")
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
        st = self.setup
        rot = st.rotation == "free"
        free_cols = []
        for k in st.free:
            free_cols += [(k, 0), (k, 1)] + ([(k, 2)] if rot else [])
        if st.loading == "platens":
            driver = [(k, 0) for k in st.north]
        else:
            driver = ("G", 0, 1)
        return driver, free_cols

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
        n = len(cols)
        M = np.zeros((n, n))
        for i, c in enumerate(cols):
            members = [c] if isinstance(c, tuple) and len(c) == 2 else ([] if isinstance(c, tuple) else c)
            for (k, d) in members:
                M[i] += b.force[:, k, d]
        self._M = M
        self._cols = cols
        self._basis = b
        self._solver = solver
        return b

    # ---------------------------------------------------------------------------------
    def _frame(self, rate: float) -> np.ndarray:
        """Velocity of the frame the springs are anchored in, per free unknown: zero for
        the platens; the affine shear γ̇ y_k at each fibre's centre for the periodic
        loading (µm/s)."""
        st = self.setup
        a = np.zeros(len(self._cols) - 1)
        if st.loading == "periodic":
            for j, (k, d) in enumerate(self._cols[1:]):
                if d == 0:
                    a[j] = rate * st.cell.fibres[k].y
        return a

    def _free_velocities(self, e, c0_eff, h_free, kappa=None, z_prev=None, frame=None):
        """Velocities of the free unknowns: melt force e·M_ff U + M_ff h + M_f0 c0_eff
        balanced by the springs (rigid-plastic, or elastic-plastic with step stiffness
        ``kappa`` and previous balance forces ``z_prev``), which resist the motion
        relative to ``frame``."""
        st = self.setup
        M = self._M
        R = -e * M[1:, 1:]
        b = -(M[1:, 1:] @ h_free) - M[1:, 0] * c0_eff
        n = R.shape[0]
        if n == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)
        Fs = np.zeros(n)
        dpf = 3 if st.rotation == "free" else 2
        if st.springs:
            Fs.reshape(-1, dpf)[:, :2] = st.F_s
        if st.loading == "periodic":
            S = np.zeros((2, n))  # the free motions: every fibre translating with the melt
            S[0, 0::dpf] = S[1, 1::dpf] = 1.0
            if not np.any(Fs > 0):  # force-free fibres; the uniform translation removed
                U = np.linalg.lstsq(R, -b, rcond=1e-12)[0]
                U -= S.T @ (S @ U) / len(st.free)
                return U, np.zeros(n), np.zeros(n, dtype=bool)
            a = np.zeros(n) if frame is None else frame
            sol = solve_threshold_springs_floating(R, b + R @ a, Fs, S)  # springs resist U − a (rigid-plastic)
            return sol.U + a, sol.spring_force, sol.sliding
        if not np.any(Fs > 0):  # no spring resists: the melt force alone vanishes, no friction solve
            U = np.linalg.solve(R, -b)
            sliding = np.zeros(n, dtype=bool)
            if st.springs:  # springs with no threshold: every fibre is free to move
                sliding.reshape(-1, dpf)[:, :2] = True
            return U, np.zeros(n), sliding
        sol = solve_threshold_springs(R, b, Fs, stiffness=kappa, previous=z_prev)
        sliding = sol.sliding.copy()
        if st.springs and st.F_s == 0:  # springs with no threshold: every fibre is free to move
            sliding.reshape(-1, dpf)[:, :2] = True
        return sol.U, sol.spring_force, sliding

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
        out = {k: np.zeros(nr) for k in ("tau_RVE", "tau_fric", "eta_RVE", "R_f", "f_move", "P_min")}
        out["n_sliding"] = np.zeros(nr, dtype=int)
        out["banded"] = np.zeros(nr, dtype=bool)
        out["pressure_stats"] = np.zeros((nr, len(PRESSURE_STATS)))
        for k in ("U", "displacement", "spring_force"):
            out[k] = np.zeros((nr, nf, 2))
        out["sliding"] = np.zeros((nr, nf, 2), dtype=bool)
        out["moved"] = np.zeros((nr, nf), dtype=bool)
        out["D_p"] = np.zeros((nr, nf))
        out["D_s"] = np.zeros((nr, nf))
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
        force = np.tensordot(w, b.force, axes=1)  # melt force on every fibre (n_f, 3)
        fp = np.tensordot(w, b.force_pressure, axes=1)
        fv = np.tensordot(w, b.force_viscous, axes=1)
        nf = len(st.cell.fibres)
        U = np.zeros((nf, 2))
        D = np.zeros((nf, 2))
        slide = np.zeros((nf, 2), dtype=bool)
        mv = np.zeros(nf, dtype=bool)
        spring = np.zeros((nf, 2))
        for j, (k, d) in enumerate(cols[1:]):
            if d < 2:
                U[k, d] = c[1 + j]
                D[k, d] = disp[1 + j]
                slide[k, d] = sliding[j]
                spring[k, d] = -z[j]
                if d == 0:
                    mv[k] = moved[j]
        if st.loading == "platens":
            for k in st.north:
                U[k, 0], D[k, 0] = c0, c0 * t_end
            F_n4 = -sum(force[k, 0] for k in st.north)
            if st.springs and st.north_springs:
                F_n4 += len(st.north) * st.F_s
                for k in st.north:
                    slide[k, 0] = mv[k] = True
                    spring[k, 0] = -st.F_s
            tau = F_n4 / st.area * _TAU_UNIT
            sf = st.spring_fibres
            tau_fric = (-spring[sf, 0].sum() / st.area * _TAU_UNIT) if sf else 0.0
            f_move = float(mv[sf].mean()) if sf else 0.0
        else:
            # the macro stress that does the cell's work, Σ_xy γ̇ A = P_melt + P_springs: the
            # control nodes' reaction, less the power the springs' anchors (moving with
            # the affine shear) put in; the springs' share is their own dissipation
            vol = rate * st.cell.Lx * st.cell.Ly * st.thickness
            tau = float(np.dot(w, b.macro[:, 0, 1])) - float(np.dot(z, frame)) / vol * _TAU_UNIT
            p_springs = float(np.dot(z, c[1:] - frame))
            tau_fric = p_springs / vol * _TAU_UNIT
            sf = st.spring_fibres
            f_move = float(mv[sf].mean()) if sf else 0.0
        out["tau_RVE"][i] = tau
        out["eta_RVE"][i] = tau / rate
        out["tau_fric"][i] = tau_fric
        out["R_f"][i] = tau_fric / tau if tau != 0 else 0.0
        out["f_move"][i] = f_move
        out["n_sliding"][i] = int(mv.sum())
        out["U"][i], out["displacement"][i], out["sliding"][i], out["moved"][i] = U, D, slide, mv
        out["spring_force"][i] = spring
        out["D_p"][i], out["D_s"][i] = fp[:, 0], fv[:, 0]
        stats = self._pressure_stats(w)
        out["pressure_stats"][i] = stats
        p_min = []
        for frac, m, s in (stats[0:3], stats[3:6]):
            if frac > 0:
                p_min.append(10.0 ** (m - 3 * s))
        out["P_min"][i] = min(p_min) if p_min else 0.0
        out["banded"][i] = bool(out["P_min"][i] <= st.dP_req) if st.loading == "platens" else False
        stats_ok = all(math.isfinite(stats[j + 1]) and math.isfinite(stats[j + 2]) for j in (0, 3) if stats[j] > 0)
        if not all(np.all(np.isfinite(v)) for v in (force, U, D)) or not stats_ok or not math.isfinite(tau):
            from .nonlinear import ConvergenceError

            raise ConvergenceError(f"RVE at {rate:g} 1/s: the solution is not finite")

    def _pressure_stats(self, w) -> np.ndarray:
        """Area-weighted statistics of log10 |P| over the positive and the negative melt
        pressure (P in Pa), summed over the ranks. In the periodic loading the pressure
        is fixed only up to a constant (no side carries a traction): it is measured from
        its area-weighted mean there, so that the statistics do not depend on where the
        solver pinned it."""
        from .fe import MPI

        b = self._basis
        p = w @ b.pressure
        wt = b.weights
        out = []
        tot = self.comm.allreduce(float(wt.sum()), op=MPI.SUM)
        if self.setup.loading == "periodic":
            p = p - self.comm.allreduce(float(np.dot(wt, p)), op=MPI.SUM) / tot
        for sel in (p > 0, p < 0):
            lw = wt[sel]
            lp = np.log10(np.abs(p[sel]))
            s0, s1, s2 = (self.comm.allreduce(float(v), op=MPI.SUM) for v in
                          (lw.sum(), (lw * lp).sum(), (lw * lp * lp).sum()))
            if s0 > 0:
                mean = s1 / s0
                std = math.sqrt(max(s2 / s0 - mean * mean, 0.0))
            else:
                mean = std = float("nan")
            out += [s0 / tot, mean, std]
        return np.array(out)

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


def _inputs_key(setup: RVESetup, law: MeltLaw, mesh, analysis: str, n_steps: int) -> str:
    """A digest of every input of one arrangement's sweep but the rates (each rate is a
    run of its own, cached by :mod:`micro.rates`), and of the code that computes it
    (:func:`~micro.provenance.code_digest` of this module: its source, the source of
    every micro module it imports, the FE stack's versions)."""
    import hashlib

    from .provenance import code_digest

    name, spec = _mesh_spec(mesh)
    blob = json.dumps({"setup": setup.describe(), "law": law.parameters(), "mesh": asdict(spec),
                       "analysis": analysis, "n_steps": int(n_steps) if analysis == "transient" else 0,
                       "code": code_digest(__name__)}, sort_keys=True, default=float)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


_MESH_TAG = 7301


def arrangement_file(label) -> str:
    """The file name of one arrangement's sweep: a seed's, or a named packing's."""
    return f"rve_seed{label}.h5" if isinstance(label, int) else f"rve_packing_{label}.h5"


def run_arrangements(seeds, *, law="maxwell", rates=DEFAULT_RATES, mesh=None, analysis: str = "quasi-steady",
                     n_steps: int = 20, setup_kw: dict | None = None, out_dir=None, group_size: int | None = None,
                     comm=None, show_progress: bool = True, cells: dict | None = None):
    """The sweep for several packings (one per seed, :func:`rve_cell`, and one per
    entry of ``cells``), split over MPI.

    ``cells`` maps a name (letters, digits, '.', '_', '-') to a packing of one's own (a
    :class:`~micro.geometry.PeriodicCell`, e.g. from
    :func:`~micro.packing.read_packing_csv`); these run after the seeds, under their
    names (``rve_packing_<name>.h5``; the setup's ``seed`` is −1), and ``seeds`` may then
    be empty. A packing's cache entry is keyed on its fibres, so a changed packing under
    the same name is computed again.

    The ranks of ``comm`` form groups of ``group_size`` (default: all ranks in one
    group, which then splits each mesh); the groups take the seeds in turn. With
    ``out_dir``, every arrangement is written as it completes (``rve_seed<N>.h5``,
    atomically) with a digest of its inputs but the rates. A later call with the same
    inputs loads it and computes only the rates it does not hold (merged into the file):
    a rate is never computed twice, and an interrupted run resumes from the
    arrangements it finished. (A new rate still costs the arrangement's mesh and
    factorisation, which is most of an arrangement's time.)

    Returns:
        (results, info): the :class:`RVEResult` per seed, then per named packing (in the
        order given, on every rank), and {'computed': seeds (names) run at all,
        'loaded': seeds (names) taken whole from ``out_dir``, 'rates_computed': {seed
        (name): number of rates run}}.
    """
    from pathlib import Path

    from .collective import on_rank0, sendable
    from .mesh import mesh_arrays
    from .rates import merge_rates, missing_rates, select_rates

    from .fe import MPI

    comm = comm or MPI.COMM_WORLD
    seeds = [int(s) for s in seeds]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"a seed is given twice: {seeds}")
    # packings of one's own: from here on a "seed" is an arrangement's label, an int seed or a packing's name
    cells = dict(cells or {})
    for name, cell in cells.items():
        if not (isinstance(name, str) and name and all(ch.isalnum() or ch in "._-" for ch in name)):
            raise ValueError(f"a packing's name must be letters, digits, '.', '_' or '-', got {name!r}")
        if not isinstance(cell, PeriodicCell):
            raise ValueError(f"packing {name!r} must be a micro.geometry.PeriodicCell, got {type(cell).__name__}")
    seeds = seeds + list(cells)
    if not seeds:
        raise ValueError("no seeds (and no packings) given")
    gs = comm.size if group_size is None else int(group_size)
    if gs < 1 or comm.size % gs:
        raise ValueError(f"group_size must divide the {comm.size} ranks, got {group_size!r}")
    n_groups = comm.size // gs
    colour = comm.rank // gs
    law_obj = resolve_law(law)
    out_dir = Path(out_dir) if out_dir is not None else None
    rates = np.atleast_1d(np.asarray(rates, dtype=float))
    name, spec = _mesh_spec(mesh)
    setups = {seed: RVESetup(cell=cells[seed], seed=-1, **(setup_kw or {})) if seed in cells else
              RVESetup(cell=rve_cell(seed), seed=seed, **(setup_kw or {})) for seed in seeds}
    keys = {seed: _inputs_key(setups[seed], law_obj, mesh, analysis, n_steps) for seed in seeds}
    # what the cache holds, read once (by rank 0) for every seed; an entry that fails its
    # checks (digest, identities, finite values) or was made by other inputs or other
    # code is computed again, never used
    def read_cache():  # on rank 0; a failure of its own (an unreadable folder) is raised on every rank
        old = {}
        for seed in seeds if out_dir is not None else ():
            path = out_dir / arrangement_file(seed)
            if path.is_file():
                try:
                    r = RVEResult.load(path, require_digest=True)
                except Exception as e:  # noqa: BLE001 - an unusable cache file is recomputed, on every rank
                    log.warning("arrangement %s: cache file %s is not usable (%s); computing it again", seed, path,
                                e)
                    continue
                if r.provenance.get("inputs_key") == keys[seed]:
                    old[seed] = r
                else:
                    log.info("arrangement %s: cache file %s was made by other inputs or another version of the "
                             "code; computing it again", seed, path)
        return old

    old = on_rank0(comm, read_cache, share=True)
    todo = {seed: missing_rates(old.get(seed), rates) for seed in seeds}
    compute = [seed for seed in seeds if todo[seed].size]
    # the groups take the packings to compute in turn; when the last round is partial,
    # the groups it leaves idle mesh its packings at the start (gmsh is serial and a
    # fifth of an arrangement's time), and hand the arrays over when the solving group
    # has meshed its own first packing
    solver_of = {seed: i % n_groups for i, seed in enumerate(compute)}
    q, r = divmod(len(compute), n_groups)
    ahead = {}  # seed -> the group that meshes it ahead
    if q >= 1 and r:
        for j, seed in enumerate(compute[q * n_groups:][: n_groups - r]):
            ahead[seed] = r + j
    sub = comm.Split(colour, comm.rank)
    root_of = lambda g: g * gs  # noqa: E731  the world rank of group g's root
    mine = {seed: select_rates(old[seed], rates) for seed in seeds if seed not in compute and comm.rank == 0}
    computed, n_rates = [], {seed: 0 for seed in seeds if seed not in compute}
    error = None
    try:
        # 1. meshes made ahead for other groups' last round (sent at once: the receiver
        # takes them after meshing its own first packing)
        stop = None
        for seed, g in ahead.items():
            if g == colour and sub.rank == 0:
                if stop is None:
                    try:
                        arr = mesh_arrays(setups[seed].cell, spec)
                    except BaseException as e:  # delivered, and raised where the packing is solved
                        arr = e
                    if not isinstance(arr, Exception) and isinstance(arr, BaseException):
                        stop = arr  # interrupted: the group stops too, below
                else:
                    arr = stop  # after an interrupt: every solver waiting for a mesh is told
                comm.send(sendable(arr) if isinstance(arr, BaseException) else arr, dest=root_of(solver_of[seed]),
                          tag=_MESH_TAG)
        # every rank of the group, whose other ranks wait for their root in the jobs below
        stop = sub.bcast(None if stop is None else sendable(stop), root=0)
        if stop is not None:
            raise stop
        received = {}
        jobs = [seed for seed in compute if solver_of[seed] == colour]
        for n, seed in enumerate(jobs):
            arrays = None
            if sub.rank == 0:
                arrays = received.pop(seed, None)
                if arrays is None:
                    try:
                        arrays = mesh_arrays(setups[seed].cell, spec)
                    except BaseException as e:  # after the hand-over below: a sender never waits in vain;
                        arrays = e  # an interrupt too is the group's, raised on every rank of it
                if n == 0:
                    for s2, g in ahead.items():
                        if solver_of[s2] == colour:
                            received[s2] = comm.recv(source=root_of(g), tag=_MESH_TAG)
            failed = sub.bcast(arrays if isinstance(arrays, BaseException) else None, root=0)
            if failed is not None:
                raise failed
            model = RVEModel(setups[seed], law=law_obj, mesh=mesh, analysis=analysis, n_steps=n_steps, comm=sub,
                             mesh_arrays=arrays)
            try:
                res = model.run(todo[seed], show_progress=show_progress)
            finally:
                model.close()
            res.provenance["inputs_key"] = keys[seed]
            res.provenance["group"] = {"groups": n_groups, "ranks_per_group": gs,
                                       "meshed_ahead_by_group": ahead.get(seed)}
            res = merge_rates(old.get(seed), res)
            res.provenance["inputs_key"] = keys[seed]
            problem = None
            if sub.rank == 0:  # the group's root writes and keeps it; its failure is the group's
                try:
                    if out_dir is not None:
                        res.save(out_dir / arrangement_file(seed))
                    mine[seed] = select_rates(res, rates)
                    computed.append(seed)
                    n_rates[seed] = int(todo[seed].size)
                except Exception as e:  # noqa: BLE001
                    problem = sendable(e)
            problem = sub.bcast(problem, root=0)
            if problem is not None:
                raise problem
    except BaseException as e:  # decided on every rank below, not left to hang the others (an interrupt too)
        error = e
    finally:
        sub.Free()
    parts = comm.allgather((mine, computed, n_rates, None if error is None else (comm.rank, sendable(error))))
    errs = [p[3] for p in parts if p[3] is not None]
    if any(isinstance(e, KeyboardInterrupt) for _, e in errs):
        raise error if isinstance(error, KeyboardInterrupt) else KeyboardInterrupt()
    if errs:
        if error is not None:
            raise error
        rank, e = errs[0]
        log.error("arrangement sweep failed on rank %d: %s: %s", rank, type(e).__name__, e)
        raise e
    allres, info = {}, {"computed": [], "loaded": [s for s in seeds if s not in compute], "rates_computed": {}}
    for m, c, nr, _ in parts:
        allres.update(m)
        info["computed"] += c
        info["rates_computed"].update(nr)
    for seed in info["loaded"]:
        log.info("arrangement %s: loaded from %s", seed, out_dir)
    return [allres[s] for s in seeds], info
