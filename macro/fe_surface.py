"""The free surface of the FE squeeze (:mod:`macro.fe_squeeze`): its geometry, the mesh
of the quarter domain it bounds, and how it moves from one mesh to the next.

A generalized Newtonian law carries no state but the geometry, so the domain is
REMESHED every step (gmsh on rank 0, distributed, :func:`mesh_quarter`): its boundary
is the polygon (0, 0) → (x_m, 0) → free-surface polyline → (x_c, h/2) → (0, h/2) →
(0, 0) (:func:`polygon`). A step is Heun's method (explicit trapezoid) on the
free-surface points: velocity at the points on the current domain, predicted points
and wall (:func:`heun_predictor`), remesh, velocity there, corrected points
(:func:`heun_corrector`). The wall is then put at the new h/2; a point that has
crossed it is put on it, the contact point moves out to where the surface meets the
wall (the material rolls onto the wall) and the points beyond it are dropped
(:func:`clip_to_wall`). The points are redistributed (monotone PCHIP in arc length,
:func:`resample`) when their spacing leaves [0.4, 1.6] × the target. The area drift
A(t)/A(0) − 1 (:func:`area`) is reported.

Units: scaled coordinates (lengths over the reference length L, m), velocities in m/s
with L in m where they enter.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import PchipInterpolator

from micro.fe import dolfinx
from micro.gmsh_session import gmsh_model

from .fe_model import AXIS, FREE, MID, WALL, FEConvergenceError

__all__ = ["polygon", "area", "initial_surface", "clip_to_wall", "spacing_ok", "resample", "heun_predictor",
           "heun_corrector", "mesh_quarter"]


# ------------------------------------------------------------------------------------
# geometry (scaled coordinates)
def polygon(free: np.ndarray, htop: float) -> np.ndarray:
    """The quarter's boundary polygon: (0,0), the free surface, (0, htop)."""
    return np.vstack([[0.0, 0.0], free, [0.0, htop]])


def area(free: np.ndarray, htop: float) -> float:
    """The quarter's area (shoelace formula on :func:`polygon`), scaled."""
    P = polygon(free, htop)
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def initial_surface(W: float, htop: float, target: float) -> np.ndarray:
    """The straight edge x = W from the mid-plane to the wall, points ≈ ``target`` apart."""
    n = max(2, int(math.ceil(htop / target)))
    y = np.linspace(0.0, htop, n + 1)
    return np.column_stack([np.full_like(y, W), y])


def clip_to_wall(free: np.ndarray, htop: float) -> np.ndarray:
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


def spacing_ok(free: np.ndarray, target: float) -> bool:
    """Every segment of the surface within [0.4, 1.6] × ``target``."""
    seg = np.hypot(*np.diff(free, axis=0).T)
    return bool(seg.max() <= 1.6 * target and seg.min() >= 0.4 * target)


def resample(free: np.ndarray, target: float) -> np.ndarray:
    """Points spaced ≈ ``target`` in arc length along the surface (monotone PCHIP in
    arc length for each coordinate: no overshoot across the wall), ends kept."""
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


# ------------------------------------------------------------------------------------
# motion: Heun's method on the points
def heun_predictor(free: np.ndarray, u0: np.ndarray, dt: float, L: float, htop_new: float):
    """Predictor: the points moved by their start velocity ``u0`` (m/s) over ``dt`` (s);
    returns them as moved and clipped to the wall at ``htop_new`` (the polygon to mesh)."""
    P = free + dt * u0 / L
    return P, clip_to_wall(P, htop_new)


def heun_corrector(free: np.ndarray, u0: np.ndarray, u1: np.ndarray, dt: float, L: float, htop_new: float,
                   target: float) -> np.ndarray:
    """Corrector: the trapezoid of the start and end velocities (m/s), the wall at
    ``htop_new``, the points redistributed if their spacing left [0.4, 1.6] × ``target``."""
    P = free + 0.5 * dt * (u0 + u1) / L
    P = clip_to_wall(P, htop_new)
    if not spacing_ok(P, target):
        P = resample(P, target)
    return P


# ------------------------------------------------------------------------------------
# the mesh
def mesh_quarter(comm, free: np.ndarray, htop: float, lc: float, ls: float):
    """gmsh (rank 0) triangulation of the quarter polygon, element size ``lc``
    (scaled) graded to ``ls`` at the free-surface points (a mesh node at each),
    distributed over ``comm``; returns (mesh, facet tags, triangles). A polygon gmsh
    cannot mesh is an FEConvergenceError (on every rank) naming the polygon."""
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
            gmsh.model.addPhysicalGroup(1, [axis], AXIS, name="axis")
            gmsh.model.addPhysicalGroup(1, [mid], MID, name="mid-plane")
            gmsh.model.addPhysicalGroup(1, fs, FREE, name="free surface")
            gmsh.model.addPhysicalGroup(1, [wall], WALL, name="wall")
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
