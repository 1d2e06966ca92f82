"""The Courant number the DG advection can take (micro.advection.CFL_MAX).

    .venv/bin/python bench/dg_advection_cfl.py

A smooth periodic wave is carried ten times round a pure-melt periodic cell (2 µm, mesh
h = 0.1, 100 steps) by a uniform velocity along y and along (1, 0.5), at Courant numbers
around the cap. Prints the relative L2 error against the exact translate, or that the
run diverged (the advection's growth guard). Writes bench/results/dg_advection_cfl.json.
"""

import math
import time

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro.fe import MPI, versions

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402

from micro.advection import CFL_MAX, PeriodicDGAdvection  # noqa: E402
from micro.geometry import PeriodicCell  # noqa: E402
from micro.mesh import MeshSpec, mesh_cell  # noqa: E402

L, T, N, H = 2.0, 20.0, 100, 0.1


def wave_error(b, cfl, cm):
    def exact(x, t):
        return np.sin(2 * np.pi * (x[0] - b[0] * t) / L) * np.cos(2 * np.pi * (x[1] - b[1] * t) / L)

    S = fem.functionspace(cm.mesh, ("DG", 1))
    V = fem.functionspace(cm.mesh, ("Lagrange", 2, (2,)))
    beta = fem.Function(V)
    beta.interpolate(lambda x: np.vstack([np.full(x.shape[1], b[0]), np.full(x.shape[1], b[1])]))
    f, g = fem.Function(S), fem.Function(S)
    f.interpolate(lambda x: exact(x, 0.0))
    adv = PeriodicDGAdvection(cm, S, beta)
    adv.cfl = cfl  # past the constructor's cap on purpose, to find the limit
    try:
        for _ in range(N):
            adv.advect([f], T / N)
    except FloatingPointError:
        return None
    finally:
        adv.destroy()
    g.interpolate(lambda x: exact(x, T))
    num = cm.mesh.comm.allreduce(fem.assemble_scalar(fem.form((f - g) ** 2 * ufl.dx)), op=MPI.SUM)
    den = cm.mesh.comm.allreduce(fem.assemble_scalar(fem.form(g ** 2 * ufl.dx)), op=MPI.SUM)
    return math.sqrt(num / den)


if __name__ == "__main__":
    t0 = time.perf_counter()
    cm = mesh_cell(PeriodicCell(L, L, ()), MeshSpec(H, H, 1.0, 2), ghost_facets=True)
    rows = []
    for b in ((0.0, 1.0), (1.0, 0.5)):
        for cfl in (0.2, CFL_MAX, 0.28, 0.32):
            e = wave_error(np.array(b), cfl, cm)
            rows.append({"beta": list(b), "cfl": cfl, "relative_L2_error": e})
            print(f"beta {b}, cfl {cfl:g}: " + ("diverged" if e is None else f"relative L2 error {e:.4f}"), flush=True)
    finish("dg_advection_cfl", {"cases": rows, "cfl_max": CFL_MAX, "crossings": T / L, "steps": N, "h": H,
                                "wall_s": time.perf_counter() - t0, "peak_rss_mb": peak_rss_mb(),
                                "versions": versions(), "machine": machine()}, rank=MPI.COMM_WORLD.rank)
