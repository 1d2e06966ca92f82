"""gmsh meshing of a :class:`~micro.geometry.PeriodicCell` (µm).

The melt is the cell minus the fibres. Opposite periodic sides get identical meshes
(gmsh ``setPeriodic``), so that every boundary node has its partner. The element size
follows the local width of the melt between fibres: at a point whose two nearest fibre
surfaces are at distances d₁ and d₂ (images included), the size is
clamp((d₁ + d₂)/``gap_elements``, ``h_min``, ``h_max``). That reproduces the paper's
recipe (0.1 µm seed, 0.01-0.02 µm in the narrow gaps) as a smooth grading, without a
hand-placed refinement box per gap. Geometry is second order by default (curved
fibre surfaces): DESIGN.md measured that straight-sided fibres cost about 1 % of
accuracy and the convergence order.

Facet tags: ``WEST, EAST, SOUTH, NORTH`` for the cell sides and ``FIBRE_TAG0 + k`` for the
surface of fibre k (all its arcs and images).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from .geometry import GeometryError, PeriodicCell

__all__ = ["MeshSpec", "CellMesh", "mesh_cell", "WEST", "EAST", "SOUTH", "NORTH", "FIBRE_TAG0", "MELT_TAG"]

log = logging.getLogger(__name__)

WEST, EAST, SOUTH, NORTH = 11, 12, 13, 14
FIBRE_TAG0 = 100
MELT_TAG = 1


@dataclass(frozen=True)
class MeshSpec:
    """Mesh resolution (µm).

    Args:
        h_max: element size in the open melt (the paper's seed: 0.1 µm two-fibre,
            0.08 µm RVE).
        h_min: the smallest element size, used in the narrowest gaps (paper: 0.01 µm).
            Must not exceed twice the narrowest fibre-fibre gap.
        gap_elements: elements across the local melt width where it is narrow.
        order: geometry order, 1 (straight) or 2 (curved fibre surfaces).
    """

    h_max: float = 0.1
    h_min: float = 0.01
    gap_elements: float = 1.0
    order: int = 2

    def __post_init__(self):
        for name in ("h_max", "h_min", "gap_elements"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"mesh {name} must be positive, got {v!r}")
        if self.h_min > self.h_max:
            raise ValueError(f"mesh h_min = {self.h_min!r} µm exceeds h_max = {self.h_max!r} µm")
        if self.order not in (1, 2):
            raise ValueError(f"mesh order must be 1 or 2, got {self.order!r}")

    def scaled(self, factor: float) -> "MeshSpec":
        """The same recipe with every size multiplied by ``factor`` (mesh ladders)."""
        return MeshSpec(self.h_max * factor, self.h_min * factor, self.gap_elements, self.order)


@dataclass
class CellMesh:
    """A meshed cell: the DOLFINx mesh, its facet tags, the cell it came from."""

    mesh: object
    facet_tags: object
    cell: PeriodicCell
    spec: MeshSpec
    info: dict

    @property
    def comm(self):
        return self.mesh.comm


def _size_function(cell: PeriodicCell, spec: MeshSpec):
    """The size callback: clamp((d₁ + d₂)/gap_elements, h_min, h_max), d₁ ≤ d₂ the two
    smallest distances to fibre surfaces (periodic images included; a fibre's own
    image counts as another surface). Only surfaces within ``reach`` of a point can
    make its size smaller than h_max, so the images are sorted into buckets once and
    each call looks at a handful of them (gmsh calls this once per mesh node)."""
    reach = spec.h_max * spec.gap_elements
    imgs = []
    for k in range(len(cell.fibres)):
        f = cell.fibres[k]
        for (sx, sy) in cell.shifts():
            imgs.append((f.x + sx, f.y + sy, f.r))
    B = max(2.0 * reach, 0.5 * min((f.r for f in cell.fibres), default=reach))
    nx, ny = max(1, int(math.ceil(cell.Lx / B))), max(1, int(math.ceil(cell.Ly / B)))
    bx, by = cell.Lx / nx, cell.Ly / ny
    buckets = [[[] for _ in range(ny)] for _ in range(nx)]
    for (x, y, r) in imgs:
        lo_i = max(0, int(math.floor((x - r - reach) / bx)))
        hi_i = min(nx - 1, int(math.floor((x + r + reach) / bx)))
        lo_j = max(0, int(math.floor((y - r - reach) / by)))
        hi_j = min(ny - 1, int(math.floor((y + r + reach) / by)))
        for i in range(lo_i, hi_i + 1):
            for j in range(lo_j, hi_j + 1):
                # keep it if the disk grown by reach meets the bucket box
                cx = min(max(x, i * bx), (i + 1) * bx)
                cy = min(max(y, j * by), (j + 1) * by)
                if math.hypot(cx - x, cy - y) <= r + reach:
                    buckets[i][j].append((x, y, r))
    h_min, h_max, ge = spec.h_min, spec.h_max, spec.gap_elements
    hypot = math.hypot

    def size(dim, tag, x, y, z, lc):
        i = min(nx - 1, max(0, int(x / bx)))
        j = min(ny - 1, max(0, int(y / by)))
        d1 = d2 = math.inf
        for (cx, cy, r) in buckets[i][j]:
            d = hypot(x - cx, y - cy) - r
            if d < 0.0:
                d = 0.0
            if d < d1:
                d1, d2 = d, d1
            elif d < d2:
                d2 = d
        w = d1 + d2
        if w >= reach:
            return h_max
        return max(h_min, w / ge)

    return size


def _self_image_gap(cell: PeriodicCell):
    g = [t[0] for t in cell.pair_gaps()]
    return min(g) if g else np.inf


def mesh_cell(cell: PeriodicCell, spec: MeshSpec = MeshSpec(), comm=None) -> CellMesh:
    """Mesh the melt of ``cell`` with gmsh on rank 0 and distribute it over ``comm``.

    Raises:
        ValueError: ``spec.h_min`` larger than twice the narrowest gap.
    """
    import gmsh

    from ._dolfinx import MPI, dolfinx

    comm = comm or MPI.COMM_WORLD
    gap, i, j = cell.min_gap()
    if gap is not None and spec.h_min > 2.0 * gap * (1 + 1e-9):
        raise ValueError(
            f"mesh size h_min = {spec.h_min:g} µm is larger than twice the narrowest gap "
            f"{gap:.4g} µm (fibres {i} and {j}); lower h_min")
    t0 = time.perf_counter()
    info = {}
    if comm.rank == 0:
        init_here = not gmsh.isInitialized()
        if init_here:
            gmsh.initialize(interruptible=False)
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("cell")
        try:
            _build(gmsh, cell, spec)
            m = gmsh.model.mesh
            m.generate(2)
            if spec.order == 2:
                m.setOrder(2)
            _, elem_tags, _ = m.getElements(2)
            info["triangles"] = int(sum(len(t) for t in elem_tags))
            data = dolfinx.io.gmsh.model_to_mesh(gmsh.model, comm, 0, gdim=2)
        finally:
            gmsh.model.remove()
            if init_here:
                gmsh.finalize()
    else:
        data = dolfinx.io.gmsh.model_to_mesh(None, comm, 0, gdim=2)
    info = comm.bcast(info, root=0)
    info.update(asdict(spec))
    info["mesh_wall_s"] = time.perf_counter() - t0
    info["vertices"] = data.mesh.geometry.index_map().size_global
    log.info("meshed cell %.4g × %.4g µm, %d fibres: %d triangles in %.2f s", cell.Lx, cell.Ly, len(cell.fibres),
             info["triangles"], info["mesh_wall_s"])
    return CellMesh(data.mesh, data.facet_tags, cell, spec, info)


def _build(gmsh, cell: PeriodicCell, spec: MeshSpec) -> None:
    occ = gmsh.model.occ
    rect = occ.addRectangle(0.0, 0.0, 0.0, cell.Lx, cell.Ly)
    disks, owner = [], []
    for k in range(len(cell.fibres)):
        for (x, y, r, _s) in cell.images(k):
            disks.append((2, occ.addDisk(x, y, 0.0, r, r)))
            owner.append((k, x, y, r))
    if disks:
        out, _ = occ.cut([(2, rect)], disks, removeObject=True, removeTool=True)
    else:
        out = [(2, rect)]
    occ.synchronize()
    surfaces = [t for d, t in out if d == 2]
    if not surfaces:
        raise GeometryError("the fibres fill the cell: no melt left to mesh")
    tol = 1e-9 * max(cell.Lx, cell.Ly)
    sides = {WEST: [], EAST: [], SOUTH: [], NORTH: []}
    fibre_curves = {k: [] for k in range(len(cell.fibres))}
    for _, c in gmsh.model.getBoundary([(2, s) for s in surfaces], oriented=False, combined=False):
        c = abs(c)
        # classify by a point inside the curve (OCC bounding boxes are padded, so they
        # are no test at the 1e-7 level): a side segment's midpoint lies on the side, a
        # fibre arc's never does
        lo, hi = gmsh.model.getParametrizationBounds(1, c)
        px, py, _ = gmsh.model.getValue(1, c, [0.5 * (lo[0] + hi[0])])
        if abs(px) < tol:
            sides[WEST].append(c)
        elif abs(px - cell.Lx) < tol:
            sides[EAST].append(c)
        elif abs(py) < tol:
            sides[SOUTH].append(c)
        elif abs(py - cell.Ly) < tol:
            sides[NORTH].append(c)
        else:
            dist = [abs(math.hypot(px - x, py - y) - r) for (_, x, y, r) in owner]
            if not dist or min(dist) > 1e-6 * max(cell.Lx, cell.Ly):
                raise GeometryError(f"a boundary curve through ({px:.6g}, {py:.6g}) µm is neither a side nor a fibre")
            fibre_curves[owner[int(np.argmin(dist))][0]].append(c)
    # periodic sides: slave = master translated by the cell size
    for (slave, master, tx, ty, axis) in ((EAST, WEST, cell.Lx, 0.0, 1), (NORTH, SOUTH, 0.0, cell.Ly, 0)):
        if not cell.periodic[0 if slave == EAST else 1]:
            continue
        if len(sides[slave]) != len(sides[master]):
            raise GeometryError("periodic sides were split differently; move fibres off the cell corners")

        def key(c, axis=axis):
            b = gmsh.model.getBoundingBox(1, c)
            return (b[axis], b[axis + 3])

        ms = sorted(sides[master], key=key)
        ss = sorted(sides[slave], key=key)
        for a, b in zip(ms, ss):
            ka, kb = key(a), key(b)
            if abs(ka[0] - kb[0]) > tol or abs(ka[1] - kb[1]) > tol:
                raise GeometryError("periodic sides do not match: a fibre image is missing")
        affine = [1, 0, 0, tx, 0, 1, 0, ty, 0, 0, 1, 0, 0, 0, 0, 1]
        gmsh.model.mesh.setPeriodic(1, ss, ms, affine)
    gmsh.model.addPhysicalGroup(2, surfaces, MELT_TAG, name="melt")
    for tag, curves in sides.items():
        if curves:
            gmsh.model.addPhysicalGroup(1, curves, tag)
    for k, curves in fibre_curves.items():
        if not curves:
            raise GeometryError(f"fibre {k} has no surface in the melt")
        gmsh.model.addPhysicalGroup(1, curves, FIBRE_TAG0 + k)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.option.setNumber("Mesh.MeshSizeMax", spec.h_max)
    gmsh.option.setNumber("Mesh.MeshSizeMin", spec.h_min)
    gmsh.model.mesh.setSizeCallback(_size_function(cell, spec))
