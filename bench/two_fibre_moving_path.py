"""Experiment: the two-fibre transient on the moving path, against the aligned one (issue 3).

    .venv/bin/python bench/two_fibre_moving_path.py [--rates 100 1000] [--offsets 0.1 0.5]
                                                    [--steps 10 20 40] [--scales 2 1]

The library's transient analysis (``TwoFibreModel(analysis="transient")``) follows step 2
in time on the aligned configuration. This experiment follows it on the moving one:
fibre 2 slides along its contact circle round fibre 1 from ``start_offset`` left of
alignment to alignment, driven at v_s in x, with

* an ALE mesh: the surfaces of both fibres move exactly (near the contact both rotate
  rigidly about fibre 1's centre, so the narrow gap keeps its mesh; away from it fibre 2
  translates and fibre 1 stays), the interior follows by a Stokes extension of that
  boundary motion with the cell's periodicity, solved with the step's own factorisation;
* the Maxwell mode stresses (DG1) carried by the mesh and advected by the velocity
  relative to it, u − w: explicit upwind DG, SSP-RK2 sub-steps at a Courant number of
  0.15 on h_min, inflow on the periodic sides from the partner side;
* the melt step as in the library (implicit exponential integrator, first-order splitting
  of advection and relaxation).

Serial only, and not part of the library: it measures how much the aligned transient
leaves out. Each case prints the melt force on fibre 2 at alignment, F_x,FM and the lift
F_y,FM, and the aligned transient's F_x,FM on the same mesh and steps. Writes
bench/results/two_fibre_moving_path.json, which docs/results/two_fibre.md shows.
"""

import argparse
import math
import time

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro._dolfinx import MPI, PETSc, versions

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as fem_petsc  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from micro.calibration import peek_380C  # noqa: E402
from micro.constraints import _collapse_map  # noqa: E402
from micro.fibre_flow import FibreFlowSolver  # noqa: E402
from micro.geometry import two_fibre_cell  # noqa: E402
from micro.mesh import MeshSpec, mesh_cell  # noqa: E402
from micro.two_fibre import TwoFibreModel, TwoFibreSetup  # noqa: E402

D_F, D_CL = 5.0, 0.01
RC = D_F + D_CL  # centre distance in contact, µm


def spec_of(scale):
    return MeshSpec(0.1 * scale, min(0.01 * scale, 0.02), 1.0 / scale)


def _smooth(c, c_in=math.cos(math.radians(20.0)), c_out=math.cos(math.radians(60.0))):
    t = np.clip((c - c_out) / (c_in - c_out), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def moving_path(rate, offset, n_steps, scale, advect=True, law=None):
    """Step 2 on the moving path; melt force on fibre 2 at alignment (µN per µm)."""
    comm = MPI.COMM_SELF
    law = law or peek_380C("maxwell")
    cell0 = two_fibre_cell(d_cl=D_CL, offset_x=-offset)
    spec = spec_of(scale)
    cm = mesh_cell(cell0, spec, comm=comm)
    s = FibreFlowSolver(cm, law)
    fm, msh = s.forms, cm.mesh
    Lx, Ly = cell0.Lx, cell0.Ly
    c1 = np.array([cell0.fibres[0].x, cell0.fibres[0].y])
    radii = (cell0.fibres[0].r, cell0.fibres[1].r)

    def c2_of(th):
        return c1 + RC * np.array([math.sin(th), math.cos(th)])

    V, vmap = _collapse_map(fm.W.sub(0))
    w_of_v = vmap.reshape(-1, V.dofmap.index_map_bs)  # velocity node j: mixed-space indices of (x, y)
    gdm = msh.geometry.dofmaps[0]
    node_of_v = np.empty(w_of_v.shape[0], dtype=np.int64)
    node_of_v[V.dofmap.list.ravel()] = np.asarray(gdm).ravel()  # P2 velocity nodes are the P2 geometry nodes
    inv = {int(wi): j for j, wi in enumerate(w_of_v[:, 0])}
    fib = {k: np.array([inv[int(i)] for i in s.cmap.lifts[(k, 0)][0]]) for k in (0, 1)}
    geo = msh.geometry.x
    shifts = np.array([(sx, sy) for sx in (-Lx, 0.0, Lx) for sy in (-Ly, 0.0, Ly)])

    def boundary_motion(th, dth):
        c2, c2n = c2_of(th), c2_of(th + dth)
        out = {}
        for k, (c, cn, other) in enumerate(((c1, c1, c2), (c2, c2n, c1))):
            p = geo[node_of_v[fib[k]], :2]
            err = np.abs(np.linalg.norm(p[:, None, :] - (c + shifts)[None], axis=2) - radii[k])
            sh = shifts[np.argmin(err, axis=1)]  # the image each surface point belongs to
            rel = p - (c + sh)
            n = (other - c) / np.linalg.norm(other - c)
            dist = np.linalg.norm(rel, axis=1)
            a = dth * _smooth(rel @ n / dist)  # slide along the own circle, clockwise
            ca, sa = np.cos(a), np.sin(a)
            new = np.column_stack([ca * rel[:, 0] + sa * rel[:, 1], -sa * rel[:, 0] + ca * rel[:, 1]])
            out[k] = cn + sh + new * (radii[k] / dist)[:, None] - p
        return out

    def move_mesh(th, dth):
        L = s._full.duplicate()
        L.set(0.0)
        bd = boundary_motion(th, dth)
        for k in (0, 1):
            for c in (0, 1):
                L.array[w_of_v[fib[k], c]] = bd[k][:, c]
        y, rhs = L.duplicate(), s._r.duplicate()
        s._A.mult(L, y)
        s.cmap.P.multTranspose(y, rhs)
        rhs.scale(-1.0)
        xm = rhs.duplicate()
        s._ksp.solve(rhs, xm)
        full = L.duplicate()
        s.cmap.P.mult(xm, full)
        full.axpy(1.0, L)
        d = np.zeros((geo.shape[0], 2))
        d[node_of_v] = full.array[w_of_v]
        for k in (0, 1):
            d[node_of_v[fib[k]]] = bd[k]  # the fibre surfaces exactly on their circles
        for o in (L, y, rhs, xm, full):
            o.destroy()
        return d

    # the mode stresses' advection: explicit upwind DG
    S = fm.modes[0]["tau"].function_space
    bsS = S.dofmap.index_map_bs
    beta = fem.Function(fm.V)
    tau_c, tau_in = fem.Function(S), fem.Function(S)
    sig = ufl.TestFunction(S)
    nrm = ufl.FacetNormal(msh)
    bn = ufl.dot(beta, nrm)
    bnp, bnm = 0.5 * (abs(bn) + bn), 0.5 * (abs(bn) - bn)
    adv = fem.form(ufl.inner(ufl.dot(ufl.grad(tau_c), beta), sig) * ufl.dx
                   + bnm("+") * ufl.inner(tau_c("+") - tau_c("-"), sig("+")) * ufl.dS
                   + bnp("-") * ufl.inner(tau_c("-") - tau_c("+"), sig("-")) * ufl.dS
                   + bnm * ufl.inner(tau_c - tau_in, sig) * ufl.ds)
    mform = fem.form(ufl.inner(ufl.TrialFunction(S), sig) * ufl.dx)
    M = fem_petsc.create_matrix(mform)
    kv, rv = fem_petsc.create_vector(S), fem_petsc.create_vector(S)
    mksp = PETSc.KSP().create(comm)
    mksp.setType("preonly")
    mksp.getPC().setType("lu")

    def advect_modes(dt):
        M.zeroEntries()
        fem_petsc.assemble_matrix(M, mform)
        M.assemble()
        mksp.setOperators(M)
        bmax = float(np.abs(beta.x.array).max())
        if bmax == 0.0:
            return 0
        nsub = max(1, math.ceil(bmax * dt / (0.15 * spec.h_min)))
        h = dt / nsub
        X = S.tabulate_dof_coordinates()[:, :2]
        tree = cKDTree(X)
        pairs = []  # DG dofs on a periodic side and the dofs at their partner point
        for ax, Lc in ((0, Lx), (1, Ly)):
            for side, shift in ((0.0, Lc), (Lc, -Lc)):
                on = np.nonzero(np.abs(X[:, ax] - side) < 1e-7)[0]
                q = X[on].copy()
                q[:, ax] += shift
                dd, jj = tree.query(q, k=6)
                pairs.append((on, jj, dd < 1e-7))

        def rhs(t):
            tau_c.x.array[:] = t
            tau_in.x.array[:] = t
            a, b = t.reshape(-1, bsS), tau_in.x.array.reshape(-1, bsS)
            for on, jj, ok in pairs:
                for row in range(on.size):
                    if ok[row].any():
                        b[on[row]] = a[jj[row][ok[row]]].mean(axis=0)
            rv.set(0.0)
            fem_petsc.assemble_vector(rv, adv)
            rv.scale(-1.0)
            mksp.solve(rv, kv)
            return kv.array.copy()

        for m in fm.modes:
            t0 = m["tau"].x.array.copy()
            for _ in range(nsub):
                t1 = t0 + h * rhs(t0)
                t0 = 0.5 * t0 + 0.5 * (t1 + h * rhs(t1))
            m["tau"].x.array[:] = t0
        return nsub

    def refactorise():
        s._factorise(fm.J)
        s._key = ("linear", s._dt_key())

    tri = np.asarray(gdm)[:, :3]

    def signed_areas():
        x = geo[:, :2]
        return ((x[tri[:, 1], 0] - x[tri[:, 0], 0]) * (x[tri[:, 2], 1] - x[tri[:, 0], 1])
                - (x[tri[:, 2], 0] - x[tri[:, 0], 0]) * (x[tri[:, 1], 1] - x[tri[:, 0], 1]))

    a0 = signed_areas()
    v_s = rate * RC
    t_s = offset / v_s
    dt = t_s / n_steps
    s.reset()
    fm.set_time_step(dt)
    th = math.asin(-offset / RC)
    u_prev, nsub = None, 0
    q_min, q_max = 1.0, 1.0
    t0 = time.perf_counter()
    for j in range(n_steps):
        th_new = math.asin((-offset + v_s * (j + 1) * dt) / RC)
        refactorise()
        d = move_mesh(th, th_new - th)
        geo[:, :2] += d
        th = th_new
        q = signed_areas() / a0
        q_min, q_max = min(q_min, float(q.min())), max(q_max, float(q.max()))
        if q_min <= 0:
            raise RuntimeError(f"the moving mesh inverted a cell at step {j + 1} (rate {rate}, offset {offset})")
        if advect and u_prev is not None:
            beta.x.array[:] = (u_prev - d[node_of_v] / dt).ravel()
            nsub += advect_modes(dt)
        refactorise()
        s.solve([[0.0, 0.0], [v_s, -v_s * math.tan(th)]], case=f"moving path, {rate:g} 1/s, step {j + 1}")
        u_prev = s.x.array[w_of_v].copy()
        if j < n_steps - 1:
            fm.update_history()
    F = s.forces()["total"]
    out = {"rate": rate, "start_offset_um": offset, "n_steps": n_steps, "scale": scale, "advect": advect,
           "cells": int(msh.topology.index_map(2).size_local), "F_x_FM": float(-F[1, 0]), "F_y_FM": float(F[1, 1]),
           "lift_over_drag": float(F[1, 1] / -F[1, 0]), "advection_substeps": nsub, "cell_area_change": [q_min, q_max],
           "wall_s": time.perf_counter() - t0}
    s.destroy()
    mksp.destroy()
    return out


def aligned(rate, offset, n_steps, scale):
    m = TwoFibreModel(TwoFibreSetup(start_offset=offset), law="maxwell", mesh=spec_of(scale), analysis="transient",
                      n_steps=n_steps, comm=MPI.COMM_SELF)
    r = m.run([rate], show_progress=False)
    m.close()
    return float(r.F_x_FM[0]), float(r.F_y_FM[0])


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0])
    p.add_argument("--offsets", type=float, nargs="+", default=[0.1, 0.5])
    p.add_argument("--steps", type=int, nargs="+", default=[10, 20, 40])
    p.add_argument("--scales", type=float, nargs="+", default=[2.0, 1.0])
    args = p.parse_args()
    t_all = time.perf_counter()
    cases = []
    for rate in args.rates:
        for off in args.offsets:
            for sc in args.scales:
                for n in args.steps:
                    c = moving_path(rate, off, n, sc)
                    c["aligned_F_x_FM"], c["aligned_F_y_FM"] = aligned(rate, off, n, sc)
                    c["F_x_over_aligned"] = c["F_x_FM"] / c["aligned_F_x_FM"]
                    cases.append(c)
                    print(f"{rate:g} 1/s, offset {off:g} um, scale {sc:g} ({c['cells']} cells), {n} steps: "
                          f"F_x,FM {c['F_x_FM']:.5g} uN (aligned {c['aligned_F_x_FM']:.5g}, ratio "
                          f"{c['F_x_over_aligned']:.4f}), lift F_y,FM {c['F_y_FM']:.4g} uN = {c['lift_over_drag']:.4f} "
                          f"x drag; cells' area x {c['cell_area_change'][0]:.3f}..{c['cell_area_change'][1]:.3f}; "
                          f"{c['wall_s']:.1f} s", flush=True)
    # the frame dependence without the relative advection (stress riding on the mesh)
    ride = moving_path(args.rates[-1], args.offsets[0], args.steps[-1], args.scales[0], advect=False)
    print(f"without advection (stress carried by the mesh): lift {ride['lift_over_drag']:.4f} x drag", flush=True)
    finish("two_fibre_moving_path", {"wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(),
                                     "mpi_ranks": 1, "cases": cases, "without_advection": ride,
                                     "F_N_uN": 0.2, "versions": versions(), "machine": machine()})
