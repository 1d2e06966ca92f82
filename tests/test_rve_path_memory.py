"""The RVE path with the melt's memory (micro.rve_path_memory, RVEPath(memory=True)): the
fixed-packing transient on a tiny strain, the quasi-steady path when the modes relax at
once, 1 and 2 ranks with a forced remesh and its measured transfer, bad input. Coarse
mesh, seed 0, a few steps."""


import numpy as np
import pytest

from micro.calibration import resolve_law
from micro.errors import InputError
from micro.fe import MPI
from micro.melt import MultiModeMaxwell, Newtonian
from micro.rve import RVEModel
from micro.rve_path import RVEPath
from micro.rve_setup import RVESetup

from conftest import mpi_job

COMM = MPI.COMM_WORLD
LAW = resolve_law("maxwell")
# at 10 1/s to γ = 1e-4 (t_end = 1e-5 s against λ_i = 4e-6 ... 4.8e-3 s) the melt has reached
# 0.66 η_0; to γ = 1e-3 (1e-4 s), 0.9 η_0 and a remesh can be forced
RATE, TINY, STRAIN, N = 10.0, 1e-4, 1e-3, 4


@pytest.fixture(scope="module")
def mem():
    m = RVEPath(RVESetup(seed=0), law=LAW, mesh="coarse", memory=True, min_steps=N, max_steps=N, comm=COMM)
    yield m
    m.close()


@pytest.fixture(scope="module")
def mem_path(mem):
    return mem.path(RATE, strain=TINY, show_progress=False)


def test_memory_reproduces_the_fixed_packing_transient(mem_path):
    """On a tiny strain (the mesh barely moves) the path with memory is the fixed-packing
    transient of as many steps: its τ_RVE at the end within 2e-4 (2.8e-5 measured: the
    modes as DG1 fields, projected, against the basis's columns), while the quasi-steady
    melt is 57 % above it."""
    model = RVEModel(RVESetup(seed=0, strain=TINY), law=LAW, mesh="coarse", analysis="transient", n_steps=N,
                     comm=COMM)
    try:
        tr = model.run([RATE], show_progress=False)
        qs = model.run([RATE], analysis="quasi-steady", show_progress=False)
    finally:
        model.close()
    p = mem_path
    tau, tau_tr, tau_qs = p["steps"]["tau_RVE"][-1], float(tr.tau_RVE[0]), float(qs.tau_RVE[0])
    assert p["steps"]["dt"].size == N and p["remeshes"] == 0
    assert abs(tau / tau_tr - 1) < 2e-4, (tau, tau_tr)
    assert tau_qs / tau_tr - 1 > 0.5, (tau_qs, tau_tr)
    assert abs(p["end"]["f_move"] - float(tr.f_move[0])) < 1e-12
    assert p["memory"]["transfers"] == [] and p["memory"]["advection_substeps"] > 0


def test_modes_that_relax_at_once_give_the_quasi_steady_path():
    """The paper's mode viscosities with λ_i × 1e-9: every mode at its viscous limit in
    each step, the path with memory is the quasi-steady path."""
    fast = MultiModeMaxwell.from_viscosities(LAW.eta_modes, np.asarray(LAW.lam) * 1e-9)
    out = {}
    for memory in (True, False):
        m = RVEPath(RVESetup(seed=0), law=fast, mesh="coarse", memory=memory, min_steps=3, max_steps=3, comm=COMM)
        try:
            out[memory] = m.path(RATE, strain=STRAIN, show_progress=False)["steps"]
        finally:
            m.close()
    np.testing.assert_allclose(out[True]["tau_RVE"], out[False]["tau_RVE"], rtol=1e-9)
    np.testing.assert_allclose(out[True]["positions"], out[False]["positions"], rtol=0, atol=1e-12)


def _forced_remesh(m):
    """The path of 2 steps with a remesh forced after the first (remesh ratio 0.999)."""
    m.remesh_area_ratio, m.min_steps, m.max_steps = 0.999, 2, 2
    try:
        return m.path(RATE, strain=STRAIN, show_progress=False)
    finally:
        m.remesh_area_ratio, m.min_steps, m.max_steps = 0.5, N, N


_MPI_CODE = f"""
import json
from micro.fe import MPI
from micro.rve_path import RVEPath
from micro.rve_setup import RVESetup
m = RVEPath(RVESetup(seed=0), law="maxwell", mesh="coarse", memory=True, min_steps={N}, max_steps={N},
            comm=MPI.COMM_WORLD)
p = m.path({RATE}, strain={TINY}, show_progress=False)
m.remesh_area_ratio, m.min_steps, m.max_steps = 0.999, 2, 2  # as _forced_remesh
r = m.path({RATE}, strain={STRAIN}, show_progress=False)
m.close()
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps(dict(tau=p["steps"]["tau_RVE"].tolist(), tau_r=r["steps"]["tau_RVE"].tolist(),
                          remeshed=r["steps"]["remeshed"].tolist(), transfers=r["memory"]["transfers"])))
"""


def test_a_forced_remesh_transfers_the_modes_and_measures_it(mem, mem_path):
    """A remesh after the first step: the modes are transferred onto the new mesh, the
    change of each mode's ∫ τ dx and the round trip's L2 error measured and small."""
    r = _forced_remesh(mem)
    assert r["steps"]["remeshed"].tolist() == [True, False]
    (t,) = r["memory"]["transfers"]
    assert t["moved"] and t["step"] == 0
    assert 0 < t["integral_change"] < 2e-3 and 0 < t["round_trip_L2"] < 0.1, t
    mem.min_steps = mem.max_steps = 2  # the same path without the remesh: the same τ_RVE to the transfer's error
    try:
        q = mem.path(RATE, strain=STRAIN, show_progress=False)
    finally:
        mem.min_steps = mem.max_steps = N
    assert q["remeshes"] == 0
    np.testing.assert_allclose(r["steps"]["tau_RVE"], q["steps"]["tau_RVE"], rtol=1e-3)


def test_one_and_two_ranks_agree(mpiexec, mem, mem_path):
    """The path with memory on 2 ranks is the 1-rank path (1e-8); after a forced remesh to
    1e-4: the new mesh of a packing known to round-off is not always the same mesh
    (gmsh), and the transfer's measures agree to their size."""
    if COMM.size > 1:
        pytest.skip("runs its own two ranks")
    job = mpi_job(mpiexec, 2, _MPI_CODE)  # runs while this process remeshes
    one = _forced_remesh(mem)
    two = job.json()
    np.testing.assert_allclose(two["tau"], mem_path["steps"]["tau_RVE"], rtol=1e-8)
    assert two["remeshed"] == one["steps"]["remeshed"].tolist()
    np.testing.assert_allclose(two["tau_r"], one["steps"]["tau_RVE"], rtol=1e-4)
    for key in ("integral_change", "round_trip_L2"):
        assert abs(two["transfers"][0][key] / one["memory"]["transfers"][0][key] - 1) < 0.2


def test_bad_input_is_refused(mem):
    with pytest.raises(InputError, match="Maxwell"):
        RVEPath(RVESetup(seed=0), law=Newtonian(421.0), memory=True)
    with pytest.raises(InputError, match="memory must be"):
        RVEPath(RVESetup(seed=0), law=LAW, memory="yes")
    with pytest.raises(InputError, match="from rest"):
        mem.path(RATE, strain=STRAIN, start=dict(X=mem.X0, z=np.zeros(len(mem.cols) - 1),
                                                 moved=np.zeros(len(mem.cols) - 1, dtype=bool)))
