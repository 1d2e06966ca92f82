"""The plane-strain FE squeeze (macro.fe_squeeze) against the thin-film model, its
regularisation, free-surface area conservation, extreme cases, bad inputs and MPI."""

import json
import sys

import numpy as np
import pytest

from conftest import ROOT, run_cmd
from macro import thin_film as tf
from macro.fe_squeeze import (FEConvergenceError, FESqueezeHistory, fe_squeeze, fe_squeeze_under_gap,
                              fe_squeeze_under_load)
from macro.laws import Bingham, LawError, Newtonian, TableLaw

ETA = 1000.0  # Pa·s
H = 1e-4  # m
V = 1e-3  # m/s


def bingham(Bn):
    """Bingham law with the thickness Bingham number Bn = τ_y h/(η_p V)."""
    return Bingham(Bn * ETA * V / H, ETA)


def test_newtonian_load_tends_to_thin_film_as_strip_widens():
    """F_FE/F_thin → 1 as W/h grows; the relative error falls (it changes sign near
    W/h = 8, which is why 8 is not in this list: see docs/fe_squeeze.md) and is O(h/W)."""
    law = Newtonian(ETA)
    err = {}
    for r in (2, 4, 16, 64):
        s = fe_squeeze(law, H, r * H, V, mesh_size=0.2)
        err[r] = abs(s.F / (8 * ETA * V * r**3) - 1)
        assert np.isfinite(s.F) and s.iterations == 1
    assert err[2] > err[4] > err[16] > err[64], err
    assert err[2] > 0.1  # a square-ish block is far from lubrication
    assert err[64] < 0.003
    assert 0.3 < (err[16] * 16) / (err[64] * 64) < 3  # the edge correction is O(h/W): err·W/h about constant


def test_bingham_against_regularised_thin_film_and_table_law():
    """Same regularised law in both models: the FE load approaches the thin film at
    W/h = 16 (Bn = 10); a TableLaw with a yield branch runs through the same path."""
    law = bingham(10.0)
    W = 16 * H
    s = fe_squeeze(law, H, W, V, mesh_size=0.2, m=1.0)
    Fr = tf.squeeze(law.regularised(1.0), H, W, V).F
    assert s.F / Fr == pytest.approx(1.0, abs=5e-3)
    assert s.F > float(tf.yield_load(law, H, W))
    assert 0 < s.yielded_fraction <= 1 and s.m == 1.0 and s.iterations > 1
    g = np.logspace(0, 4, 9)
    table = TableLaw(g, 2e4 + 300.0 * g ** 0.8 * 10, tau_y=2e4 + 3000.0 * 10 ** 0.8, rate_y=10.0)
    st = fe_squeeze(table, H, W, V, mesh_size=0.25, m=1.0)
    Ft = tf.squeeze(table.regularised(1.0), H, W, V).F
    assert st.F / Ft == pytest.approx(1.0, abs=0.02)


def test_regularisation_error_falls_with_m():
    """The FE Bingham load against the exact (unregularised) thin-film load: the error
    falls as m grows, to the O(h/W) edge-effect level."""
    law = bingham(10.0)
    W = 16 * H
    F_exact = tf.squeeze(law, H, W, V).F
    errs = [abs(fe_squeeze(law, H, W, V, mesh_size=0.2, m=m).F / F_exact - 1) for m in (1e-3, 1e-2, 1e-1, 1.0)]
    assert all(a > b for a, b in zip(errs, errs[1:])), errs
    assert errs[0] > 0.05 and errs[-1] < 2e-3


def test_area_conserved_through_30_percent_squeeze():
    law = Newtonian(ETA)
    W0, T = 8 * H, 1.0
    gap = lambda t: H * (1 - 0.3 * t / T)  # noqa: E731
    r = fe_squeeze_under_gap(law, gap, W0, T, n_steps=2, gap_rate=lambda t: -0.3 * H / T, mesh_size=0.2,
                             progress=False)
    assert r.h[-1] == pytest.approx(0.7 * H, rel=1e-12)
    assert np.max(np.abs(r.area_drift)) < 2e-3
    assert r.x_max[-1] > r.W[-1] > r.x_contact[-1] > W0  # bulged edge; material rolled onto the wall
    assert np.all(np.diff(r.F) > 0)  # constant speed, thinner and wider strip: the load rises
    assert r.provenance["substeps"] >= 15 and r.status == "ok"


def test_constant_load_follows_thin_film_stefan_law():
    """Newtonian strip, W/h = 16, constant load: h(t) within 1 % of the thin-film
    (Stefan) solution squeeze_under_load, whose edge-free load is 8ηVW³/h³."""
    law = Newtonian(ETA)
    W0 = 16 * H
    F0 = 8 * ETA * V * 16**3
    T = 0.04
    r = fe_squeeze_under_load(law, H, W0, lambda t: F0, T, n_steps=2, mesh_size=0.2, max_thinning=0.02,
                              progress=False)
    th = tf.squeeze_under_load(law, H, W0, lambda t: F0, T, n_steps=2)
    assert r.h[-1] < 0.85 * H
    np.testing.assert_allclose(r.h, th.h, rtol=1e-2)
    assert np.max(np.abs(r.area_drift)) < 3e-3


def test_bingham_strip_under_constant_load_creeps_like_the_thin_film():
    """The load driver with a yield-stress law: a Bingham strip (Bn = 1, W/h = 16) under
    three times its yield load thins by about 13 % in 1 s, as the thin film with the
    same regularisation does (within 1 % of h), and stays above the gap where its
    yield load would meet the load, h₀/3^(1/3)."""
    law = bingham(1.0)
    W0 = 16 * H
    F0 = 3 * float(tf.yield_load(law, H, W0))
    r = fe_squeeze_under_load(law, H, W0, lambda t: F0, 1.0, n_steps=2, mesh_size=0.25, m=1.0, max_thinning=0.02,
                              progress=False)
    th = tf.squeeze_under_load(law.regularised(1.0), H, W0, lambda t: F0, 1.0, n_steps=2)
    assert 0.8 * H < r.h[-1] < 0.9 * H and np.all(np.diff(r.h) < 0)
    np.testing.assert_allclose(r.h, th.h, rtol=1e-2)
    assert r.h[-1] > H / 3 ** (1 / 3)
    np.testing.assert_allclose(r.F, F0, rtol=1e-6)  # the load the driver was given
    assert np.max(np.abs(r.area_drift)) < 2e-3


@pytest.mark.parametrize("factor", [30.0, 1e-3])
def test_newton_with_a_wrong_tangent_falls_back_on_picard(factor, caplog):
    """A law whose dτ/dγ̇ is wrong (30 times too stiff: Newton crawls; 1000 times too
    soft) still converges to the right load, by secant (Picard) steps."""
    import logging

    from macro.laws import PowerLaw

    class WrongTangent(PowerLaw):
        def dtau(self, gd):
            return factor * super().dtau(gd)

    with caplog.at_level(logging.DEBUG, logger="macro.fe_squeeze"):
        right = fe_squeeze(PowerLaw(5000.0, 0.4), H, 16 * H, V, mesh_size=0.25)
        s = fe_squeeze(WrongTangent(5000.0, 0.4), H, 16 * H, V, mesh_size=0.25)
    assert s.F == pytest.approx(right.F, rel=1e-8)
    picard = [r.getMessage() for r in caplog.records if "Picard steps" in r.getMessage()]
    assert picard and all("WrongTangent at" in m for m in picard)  # the right tangent needs none


def test_extreme_bingham_numbers_converge():
    W = 8 * H
    s0 = fe_squeeze(bingham(0.0), H, W, V, mesh_size=0.25, m=1.0)  # τ_y = 0: a Newtonian law in HB form
    sN = fe_squeeze(Newtonian(ETA), H, W, V, mesh_size=0.25)
    assert s0.F == pytest.approx(sN.F, rel=1e-9)
    law = bingham(1e4)
    s = fe_squeeze(law, H, W, V, mesh_size=0.25, m=10.0)
    Fy = float(tf.yield_load(law, H, W))
    assert np.isfinite(s.F) and 1.0 < s.F / Fy < 1.5  # above the thin-film yield load: the plastic edge
    assert np.all(np.isfinite(s.p_wall)) and np.all(np.isfinite(s.gamma_dot_q))


def test_half_thickness_reduction_with_yield_stress_is_finite(tmp_path):
    law = bingham(10.0)
    W0, T = 4 * H, 1.0
    r = fe_squeeze_under_gap(law, lambda t: H * (1 - 0.5 * t / T), W0, T, n_steps=2, mesh_size=0.25, m=1.0,
                             max_thinning=0.1, progress=False, h5_path=tmp_path / "h.h5",
                             out_dir=tmp_path / "fields", save_every=2)
    assert r.h[-1] == pytest.approx(0.5 * H, rel=1e-9)
    for k in ("W", "x_max", "F", "gamma_dot_max", "yielded_fraction", "area_drift"):
        assert np.all(np.isfinite(getattr(r, k))), k
    assert abs(r.area_drift[-1]) < 0.01
    back = FESqueezeHistory.load(tmp_path / "h.h5")
    np.testing.assert_array_equal(back.F, r.F)
    assert back.m == 1.0 and back.provenance["law"]["law"] == "HerschelBulkley"
    assert len(back.free_surface) == 3 and np.array_equal(back.free_surface[-1], r.free_surface[-1])
    assert sorted(p.name for p in (tmp_path / "fields").iterdir()) == [
        "fe_squeeze_0000.h5", "fe_squeeze_0000.xdmf", "fe_squeeze_0002.h5", "fe_squeeze_0002.xdmf",
        "fe_squeeze_series.xdmf"]  # no temp left
    # the field file of the last step holds what the history says, in SI units
    import h5py

    assert "fe_squeeze_0002.h5:/Mesh/mesh/geometry" in (tmp_path / "fields" / "fe_squeeze_0002.xdmf").read_text()
    with h5py.File(tmp_path / "fields" / "fe_squeeze_0002.h5") as f:
        x = f["Mesh/mesh/geometry"][:]
        u = f["Function/velocity_m_per_s/1"][:]
        p = f["Function/pressure_Pa/1"][:, 0]
        gd = f["Function/gamma_dot_1_per_s/1"][:]
        yl = f["Function/yielded/1"][:]
    assert x[:, 0].max() == pytest.approx(r.x_max[-1], rel=1e-9)  # m
    assert x[:, 1].max() == pytest.approx(0.5 * r.h[-1], rel=1e-9)  # the quarter: half the gap
    top = np.abs(x[:, 1] - x[:, 1].max()) < 1e-9 * H
    np.testing.assert_allclose(u[top, 1], -0.5 * r.V[-1], rtol=1e-9)  # each wall closes at V/2, m/s
    assert np.abs(u[top, 0]).max() < 1e-9 * r.V[-1]  # no slip
    assert np.abs(u[np.abs(x[:, 1]) < 1e-9 * H, 1]).max() < 1e-9 * r.V[-1]  # symmetry planes
    assert np.abs(u[np.abs(x[:, 0]) < 1e-9 * H, 0]).max() < 1e-9 * r.V[-1]
    o = np.argsort(x[top, 0])
    assert 2 * np.trapezoid(p[top][o], x[top, 0][o]) == pytest.approx(r.F[-1], rel=0.02)  # Pa × m = N/m
    assert np.all(np.isfinite(gd)) and gd.min() >= 0 and set(np.unique(yl)) <= {0.0, 1.0}


def test_field_files_read_back_with_meshio_and_pyvista(tmp_path):
    """Each saved step is one XDMF grid that meshio.read takes whole (the mesh, velocity
    and pressure as point data, γ̇ and the yielded indicator as cell data, in SI), and
    fe_squeeze_series.xdmf holds the steps as one time series, every step with its own
    mesh, which pyvista (VTK's XDMF reader, as ParaView's) reads; meshio's time-series
    reader, which needs one mesh for all steps, refuses it rather than mixing meshes.
    (DOLFINx's own files: meshio.read refused them, "only one grid", and its
    time-series reader found one field of the four.)"""
    import xml.etree.ElementTree as ET

    import h5py

    meshio = pytest.importorskip("meshio")
    law = bingham(10.0)
    out = tmp_path / "fields"
    r = fe_squeeze_under_gap(law, lambda t: H * (1 - 0.2 * t), 4 * H, 1.0, n_steps=2, mesh_size=0.25, m=1.0,
                             max_thinning=0.1, progress=False, out_dir=out)
    sizes = []
    for i in range(3):
        m = meshio.read(out / f"fe_squeeze_{i:04d}.xdmf")
        n, (block,) = len(m.points), m.cells
        assert block.type == "triangle" and block.data.max() == n - 1
        assert set(m.point_data) == {"velocity_m_per_s", "pressure_Pa"}
        assert set(m.cell_data) == {"gamma_dot_1_per_s", "yielded"}
        u, p = m.point_data["velocity_m_per_s"], m.point_data["pressure_Pa"]
        gd, yl = m.cell_data["gamma_dot_1_per_s"][0], m.cell_data["yielded"][0]
        assert u.shape[0] == p.shape[0] == n and gd.shape[0] == yl.shape[0] == len(block.data)
        assert m.points[:, 0].max() == pytest.approx(r.x_max[i], rel=1e-9)  # m
        assert m.points[:, 1].max() == pytest.approx(0.5 * r.h[i], rel=1e-9)
        top = np.abs(m.points[:, 1] - m.points[:, 1].max()) < 1e-9 * H
        np.testing.assert_allclose(u[top, 1], -0.5 * r.V[i], rtol=1e-9)  # the wall closes at V/2, m/s
        assert np.all(np.isfinite(p)) and gd.min() >= 0 and set(np.unique(yl)) <= {0.0, 1.0}
        with h5py.File(out / f"fe_squeeze_{i:04d}.h5") as f:
            assert f.attrs["time_s"] == pytest.approx(r.t[i]) and f.attrs["step"] == i
        sizes.append((n, len(block.data)))
    assert len(set(sizes)) == 3  # remeshed: every step its own mesh
    # the series: every step whole, with its time, pointing to its own file
    steps = ET.parse(out / "fe_squeeze_series.xdmf").getroot().find("Domain/Grid")
    assert steps.get("CollectionType") == "Temporal" and len(steps) == 3
    for i, g in enumerate(steps):
        assert float(g.find("Time").get("Value")) == pytest.approx(r.t[i])
        refs = {d.text.split(":")[0] for d in g.iter("DataItem")}
        assert refs == {f"fe_squeeze_{i:04d}.h5"} and len(g.findall("Attribute")) == 4
    with pytest.raises(meshio.ReadError):
        with meshio.xdmf.TimeSeriesReader(out / "fe_squeeze_series.xdmf") as ts:
            ts.read_points_cells()
    # one instant writes the same pair and a series of one
    fe_squeeze(law, H, 4 * H, V, mesh_size=0.25, m=1.0, out_dir=tmp_path / "one")
    one = meshio.read(tmp_path / "one" / "fe_squeeze_0000.xdmf")
    assert len(one.point_data) == 2 and len(one.cell_data) == 2
    assert len(ET.parse(tmp_path / "one" / "fe_squeeze_series.xdmf").getroot().find("Domain/Grid")) == 1
    try:
        import pyvista
    except ImportError:  # optional: meshio is the test extra's reader
        return
    reader = pyvista.get_reader(str(out / "fe_squeeze_series.xdmf"))
    np.testing.assert_allclose(reader.time_values, r.t)
    for t, (n, nc) in zip(r.t, sizes):
        reader.set_active_time_value(t)
        g = reader.read()
        assert (g.n_points, g.n_cells) == (n, nc)
        assert {"velocity_m_per_s", "pressure_Pa"} <= set(g.point_data) and "yielded" in g.cell_data


def test_bad_inputs_raise_clear_errors():
    law = Newtonian(ETA)
    for args in ((-H, 8 * H, V), (H, -1.0, V), (H, 8 * H, -V), (H, 8 * H, 0.0), (float("nan"), 8 * H, V)):
        with pytest.raises(LawError):
            fe_squeeze(law, *args)
    with pytest.raises(LawError, match="m"):
        fe_squeeze(bingham(10), H, 8 * H, V)  # a yield law needs m
    for m in (0.0, -1.0):
        with pytest.raises(LawError, match="regularisation"):
            fe_squeeze(bingham(10), H, 8 * H, V, m=m)
    with pytest.raises(LawError, match="mesh_size"):
        fe_squeeze(law, H, 8 * H, V, mesh_size=0.8)
    with pytest.raises(LawError, match="opens"):
        fe_squeeze_under_gap(law, lambda t: H * (1 + t), 8 * H, 1.0, n_steps=2, progress=False)
    with pytest.raises(LawError, match="n_steps"):
        fe_squeeze_under_gap(law, lambda t: H, 8 * H, 1.0, n_steps=0, progress=False)
    with pytest.raises(LawError, match="load"):
        fe_squeeze_under_load(law, H, 8 * H, lambda t: -1.0, 1.0, n_steps=1, progress=False)
    assert issubclass(FEConvergenceError, RuntimeError)


def test_histories_that_cannot_fit_are_refused_before_any_mesh():
    """n_steps whose history cannot fit in memory: a LawError naming n_steps and the GB,
    at once (before gmsh or a solve); a float count is refused with the integer to write."""

    from macro.fe_squeeze import history_bytes

    law = Newtonian(ETA)
    for run in (lambda n: fe_squeeze_under_gap(law, lambda t: H * (1 - 0.1 * t), 8 * H, 1.0, n_steps=n,
                                               progress=False),
                lambda n: fe_squeeze_under_load(law, H, 8 * H, lambda t: 1.0, 1.0, n_steps=n, progress=False)):
        with pytest.raises(LawError, match=r"n_steps = 1000000000000 output steps \(the FE squeeze history\) needs "
                                           r"about [\d,]+ GB of memory") as e:
            run(10**12)  # at once: no mesh is made (the refusal comes before)
        assert f"{history_bytes(10**12, 0.1, 4) / 1e9:,.0f} GB" in str(e.value)
        with pytest.raises(LawError, match="write it as the integer 10"):
            run(10.0)
    # the estimate grows with the free surface's points (finer surface, more bytes a step)
    assert history_bytes(10, 0.1, 8) > history_bytes(10, 0.1, 4) > history_bytes(10, 0.2, 4)
    assert history_bytes(10, 0.1, 4) > 11 * 10 * 8


_MPI_SCRIPT = """
import json, sys
from macro.fe_squeeze import fe_squeeze, fe_squeeze_under_gap
from macro.laws import Bingham
from micro.fe import MPI
law = Bingham(1e5, 1000.0)
s = fe_squeeze(law, 1e-4, 8e-4, 1e-3, mesh_size=0.2, m=1.0)
r = fe_squeeze_under_gap(law, lambda t: 1e-4 * (1 - 0.2 * t), 4e-4, 1.0, n_steps=1, mesh_size=0.25, m=1.0,
                         max_thinning=0.1, progress=False)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"F": s.F, "yf": s.yielded_fraction, "p0": float(s.p_wall[0]), "ranks": MPI.COMM_WORLD.size,
                      "F_end": float(r.F[-1]), "x_max": float(r.x_max[-1]), "drift": float(r.area_drift[-1])}))
"""


@pytest.mark.mpi
def test_same_numbers_on_two_ranks(tmp_path, mpiexec):
    script = tmp_path / "fe_mpi.py"
    script.write_text(_MPI_SCRIPT)
    env = {"PYTHONPATH": str(ROOT)}
    one = json.loads(run_cmd([sys.executable, str(script)], env=env).stdout.strip().splitlines()[-1])
    two = json.loads(run_cmd([mpiexec, "-n", "2", sys.executable, str(script)], env=env).stdout.strip()
                     .splitlines()[-1])
    assert one["ranks"] == 1 and two["ranks"] == 2
    for k in ("F", "yf", "p0", "F_end", "x_max"):
        assert two[k] == pytest.approx(one[k], rel=1e-8), k
    assert two["drift"] == pytest.approx(one["drift"], abs=1e-10)


def test_fe_pass_example_runs_to_the_nip(tmp_path):
    """examples/fe_pass.py --quick: a rigid-roller pass with the table law, whose gap rate
    falls to zero at the nip (rest is not solved), with XDMF fields written."""
    import sys

    from conftest import ROOT, run_cmd

    out = tmp_path / "fe"
    p = run_cmd([sys.executable, str(ROOT / "examples" / "fe_pass.py"), "--quick", "--out", str(out)])
    assert "status ok" in p.stdout and (out / "fe_pass.png").stat().st_size > 10_000
    assert len(list((out / "fields").glob("*.xdmf"))) >= 4
    from macro.fe_squeeze import FESqueezeHistory

    h = FESqueezeHistory.load(out / "fe_pass.h5")
    assert h.V[-1] == 0.0 and np.all(np.isfinite(h.F)) and h.F.max() > 0
    assert abs(h.area_drift).max() < 5e-3


def test_load_ramp_from_rest_is_sub_stepped_and_max_iter_is_honoured():
    """A load rising from zero in one output step: the predictor's end speed sets the
    sub-steps (it was one 48 % sub-step with a 13 % area loss); Newton stops at max_iter;
    a polygon gmsh cannot mesh is an error naming the polygon."""
    from macro.fe_squeeze import FEConvergenceError, fe_squeeze, fe_squeeze_under_load
    from macro.fe_surface import mesh_quarter
    from macro.laws import LawError, Newtonian, PowerLaw
    from micro.fe import MPI

    r = fe_squeeze_under_load(Newtonian(1000.0), H, 4 * H, lambda t: 51.0 * t, 1.0, n_steps=1, mesh_size=0.5,
                              progress=False)
    assert r.provenance["substeps"] > 5 and abs(r.area_drift).max() < 0.01
    with pytest.raises(FEConvergenceError, match=r"did not converge in 3 Newton"):
        fe_squeeze(PowerLaw(1e3, 0.3), H, 4 * H, 1e-3, mesh_size=0.5, max_iter=3, rtol=1e-14)
    with pytest.raises(LawError, match="max_iter"):
        fe_squeeze(PowerLaw(1e3, 0.3), H, 4 * H, 1e-3, mesh_size=0.5, max_iter=0)
    crossing = np.array([[1.0, 0.0], [-0.5, 0.2], [1.0, 0.5]])  # through the symmetry axis
    with pytest.raises(FEConvergenceError, match="free surface from"):
        mesh_quarter(MPI.COMM_WORLD, crossing, 0.5, 0.2, 0.05)


def test_a_field_file_that_cannot_be_written_is_a_write_error_naming_it(tmp_path):
    """A full disk while DOLFINx writes a step's fields (here the file-size limit,
    RLIMIT_FSIZE, which Python turns into EFBIG): a WriteError naming the file, no
    temporary folder left, the process intact (DOLFINx's HDF5 raised a bare
    RuntimeError, "Failed to close HDF5 file", and the temporary folder stayed)."""
    import resource

    from micro.io import WriteError

    law = bingham(10.0)
    run = lambda out: fe_squeeze_under_gap(law, lambda t: H * (1 - 0.2 * t), 4 * H, 1.0, n_steps=1,  # noqa: E731
                                           mesh_size=0.25, m=1.0, max_thinning=0.1, progress=False, out_dir=out)
    run(tmp_path / "warm")  # the forms compiled and cached before the limit
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, hard))
    try:
        with pytest.raises(WriteError, match="fe_squeeze_0000") as info:
            run(tmp_path / "full")
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert "could not be written" in str(info.value)
    assert list((tmp_path / "full").iterdir()) == []


_FIELDS_IN_A_FILE = """
import sys
from micro.fe import MPI
from macro.laws import Bingham
from macro.fe_squeeze import fe_squeeze
from micro.io import WriteError
H = 1e-4
said = __import__("pathlib").Path(sys.argv[2]) / f"rank{MPI.COMM_WORLD.rank}.txt"  # a file each: mpiexec may
try:                                                                               # interleave the ranks' lines
    fe_squeeze(Bingham(10.0, 1.0), H, 4 * H, 1e-3, mesh_size=0.25, m=1.0, out_dir=sys.argv[1])
    said.write_text("no error")
except WriteError as e:
    said.write_text(f"rank {MPI.COMM_WORLD.rank}: WriteError: {e}")
"""


@pytest.mark.mpi
def test_a_field_folder_that_cannot_be_made_stops_every_rank(tmp_path, mpiexec):
    """The field folder inside a regular file: rank 0's mkdir fails while the others
    waited in a barrier (a deadlock on 2 ranks, a bare NotADirectoryError on one); now a
    WriteError naming the folder on every rank, serial and on 2 ranks."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    script = tmp_path / "job.py"
    script.write_text(_FIELDS_IN_A_FILE)
    env = {"PYTHONPATH": str(ROOT)}
    for n, cmd in ((1, [sys.executable]), (2, [mpiexec, "-n", "2", sys.executable])):
        said = tmp_path / f"n{n}"
        said.mkdir()
        run_cmd([*cmd, str(script), str(blocker / "fields"), str(said)], env=env, timeout=120)
        lines = [(said / f"rank{r}.txt").read_text() for r in range(n)]
        assert all(ln.startswith(f"rank {r}: WriteError: cannot write") and "a_file/fields" in ln
                   for r, ln in enumerate(lines)), lines
