"""Mesh convergence of the two-fibre model (issue 3): η_TwoFibre at 0.01, 4 and 1000 1/s
on a ladder of meshes, error against the finest mesh and against a Richardson
extrapolation, observed order, wall time per rung; for the default (linear PRF) melt
and the Cross melt.

    .venv/bin/python bench/two_fibre_convergence.py [--finest 0.125]

Mesh rung s: h_max = 0.1 s µm, h_min = 0.01 s µm (at most 0.02), gap_elements = 1/s.
Wall time: meshing + FE set-up + solves, after a warm-up (JIT compiled).
Writes bench/results/two_fibre_convergence.json.
"""

import argparse
import time

import numpy as np
from _common import finish, machine, peak_rss_mb

from micro.fe import MPI, versions
from micro.mesh import MeshSpec
from micro.two_fibre import TwoFibreModel, TwoFibreSetup

p = argparse.ArgumentParser()
p.add_argument("--finest", type=float, default=0.125, help="finest rung s (default 0.125)")
args = p.parse_args()
comm = MPI.COMM_WORLD
say = print if comm.rank == 0 else (lambda *a, **k: None)

RATES = np.array([0.01, 4.0, 1000.0])
ladder = [s for s in (2.0, 1.0, 0.5, 0.25, 0.125, 0.0625) if s >= args.finest - 1e-12]


def spec(s):
    return MeshSpec(h_max=0.1 * s, h_min=min(0.01 * s, 0.02), gap_elements=1.0 / s)


# warm-up
for law in ("maxwell", "cross"):
    m = TwoFibreModel(TwoFibreSetup(), law=law, mesh=spec(2.0))
    m.run(RATES, show_progress=False)
    m.close()

out = {}
for law in ("maxwell", "cross"):
    rows = []
    say(f"\n{law} melt: eta_TwoFibre (Pa.s)")
    say(f"{'s':>6} {'triangles':>9} {'dofs':>8} " + " ".join(f"{'eta@' + format(g, 'g'):>12}" for g in RATES) + f" {'wall s':>7}")
    for s in ladder:
        t0 = time.perf_counter()
        m = TwoFibreModel(TwoFibreSetup(), law=law, mesh=spec(s))
        r = m.run(RATES, show_progress=False)
        wall = time.perf_counter() - t0
        m.close()
        rows.append({"s": s, "h_max": 0.1 * s, "h_min": min(0.01 * s, 0.02), "gap_elements": 1 / s,
                     "triangles": r.mesh["triangles"], "dofs": r.mesh["dofs"], "eta": r.eta.tolist(),
                     "F_x_FM": r.F_x_FM.tolist(), "wall_s": wall})
        say(f"{s:6.4g} {r.mesh['triangles']:9d} {r.mesh['dofs']:8d} " + " ".join(f"{e:12.6g}" for e in r.eta)
            + f" {wall:7.2f}")
    eta = np.array([row["eta"] for row in rows])
    fine = eta[-1]
    # Richardson from the three finest rungs (refinement ratio 2), per rate
    e1, e2, e3 = eta[-3], eta[-2], eta[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.log(np.abs((e2 - e1) / (e3 - e2))) / np.log(2.0)
        extrap = e3 + (e3 - e2) / (2.0 ** q - 1.0)
    for i, row in enumerate(rows):
        row["rel_err_vs_finest"] = (np.abs(eta[i] - fine) / np.abs(fine)).tolist()
        row["rel_err_vs_extrapolated"] = (np.abs(eta[i] - extrap) / np.abs(extrap)).tolist()
        if i > 0:
            with np.errstate(divide="ignore", invalid="ignore"):
                row["order"] = (np.log(np.abs(eta[i - 1] - extrap) / np.abs(eta[i] - extrap)) / np.log(2.0)).tolist()
    say("error against the extrapolated value (per rate) and observed order:")
    for row in rows:
        say(f"  s={row['s']:<6g} " + " ".join(f"{e:9.2e}" for e in row["rel_err_vs_extrapolated"])
            + ("   order " + " ".join(f"{o:5.2f}" for o in row["order"]) if "order" in row else "")
            + f"   {row['wall_s']:.2f} s")
    out[law] = {"rates": RATES.tolist(), "ladder": rows, "extrapolated_eta": extrap.tolist(),
                "richardson_order": q.tolist()}

finish("two_fibre_convergence", {
    "wall_s": sum(r["wall_s"] for law in out.values() for r in law["ladder"]),
    "peak_rss_mb": comm.allreduce(peak_rss_mb(), op=MPI.SUM),
    "mpi_ranks": comm.size,
    "laws": out,
    "versions": versions(),
    "machine": machine(),
    "note": "mesh rung s: h_max = 0.1 s, h_min = min(0.01 s, 0.02), gap_elements = 1/s (um)",
}, rank=comm.rank)
