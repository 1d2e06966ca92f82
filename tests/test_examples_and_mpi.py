"""Examples run as written (coarse), and the melt job gives the same numbers on 2 ranks."""

import json
import sys

import numpy as np
import pytest

from conftest import ROOT, run_cmd, run_cmds


def test_peek_melt_example(tmp_path):
    out = tmp_path / "ex"
    p = run_cmd([sys.executable, str(ROOT / "examples" / "peek_melt.py"), "--quick", "--out", str(out)])
    assert (out / "peek_melt.png").stat().st_size > 10_000
    s = json.loads((out / "melt_summary.json").read_text())
    assert set(s["laws"]) == {"cross", "carreau-yasuda", "maxwell"}
    assert "plateau" in p.stdout


def test_peek_melt_example_with_user_csv(tmp_path):
    csv = tmp_path / "melt.csv"
    g = np.logspace(-2, 3, 12)
    csv.write_text("shear_rate_1_per_s,viscosity_Pa_s\n" + "\n".join(f"{a},{800 / (1 + (1e-3 * a) ** 0.6)}" for a in g))
    out = tmp_path / "ex"
    run_cmd([sys.executable, str(ROOT / "examples" / "peek_melt.py"), "--quick", "--data", str(csv), "--out", str(out)])
    s = json.loads((out / "melt_summary.json").read_text())
    assert s["laws"]["cross"]["figures"]["plateau_Pa_s"] == pytest.approx(800.0, rel=1e-3)


def test_atp_thermal_example(tmp_path):
    """examples/atp_thermal.py --quick (3 × 3 × 3, the shipped table): the window's
    maps, and per speed the least settings with the band or that none reaches D_b."""
    out = tmp_path / "ex"
    # the heater into the nip: D_b ≥ 0.4 is reached at 5 mm/s from 430 °C (4.3-5.3 kN/m over the band) and not
    # at 0.5 m/s, whose best allowed D_b is 0.329 (430 °C, 20 kN/m; 480 °C is above the degradation limit)
    p = run_cmd([sys.executable, str(ROOT / "examples" / "atp_thermal.py"), "--quick", "--target", "0.4",
                 "--out", str(out)])
    assert (out / "thermal_window.png").stat().st_size > 20_000
    s = json.loads((out / "summary.json").read_text())
    assert s["grid"] == [3, 3, 3] and len(s["rows"]) == 3 and s["sigmas"] == [-1.0, 0.0, 1.0]
    assert s["rows"][0]["least_heater_C"][1] == pytest.approx(430.0)  # 5 mm/s reaches D_b ≥ 0.4 at 430 °C
    assert "U = 0.005 m/s: heater 430" in p.stdout and "U = 0.5 m/s: none reaches it" in p.stdout


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        elif isinstance(v, list) and v and isinstance(v[0], (int, float)):
            out[prefix + k] = np.asarray(v, dtype=float)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[prefix + k] = np.asarray(v, dtype=float)
    return out


@pytest.mark.mpi
def test_melt_job_same_numbers_on_two_ranks(tmp_path, mpiexec):
    args = ["-m", "micro.melt_report", "--laws", "cross,maxwell", "--quiet"]
    run_cmds([sys.executable, *args, "--out", str(tmp_path / "n1")],
             [mpiexec, "-n", "2", sys.executable, *args, "--out", str(tmp_path / "n2")])
    s1 = json.loads((tmp_path / "n1" / "melt_summary.json").read_text())
    s2 = json.loads((tmp_path / "n2" / "melt_summary.json").read_text())
    assert s2["provenance"]["mpi_ranks"] == 2
    f1, f2 = _flatten(s1["laws"]), _flatten(s2["laws"])
    assert f1.keys() == f2.keys()
    for k in f1:
        if "wall_s" in k or "mpi_ranks" in k:
            continue
        atol = 1e-13 if "error" in k else 0.0  # the FE-vs-closed-form errors are round-off on both
        np.testing.assert_allclose(f2[k], f1[k], rtol=1e-10, atol=atol, err_msg=k)


def _load_two_fibre(folder):
    from micro.two_fibre import TwoFibreResult

    return {p.stem: TwoFibreResult.load(p) for p in sorted(folder.glob("two_fibre_*.h5"))}


@pytest.mark.mpi
def test_two_fibre_example_same_numbers_on_two_ranks(tmp_path, mpiexec):
    ex = str(ROOT / "examples" / "two_fibre.py")
    p, _ = run_cmds([sys.executable, ex, "--quick", "--out", str(tmp_path / "n1")],
                    [mpiexec, "-n", "2", sys.executable, ex, "--quick", "--out", str(tmp_path / "n2")])
    assert (tmp_path / "n1" / "two_fibre.png").stat().st_size > 20_000
    assert "Cross" in p.stdout
    r1, r2 = _load_two_fibre(tmp_path / "n1"), _load_two_fibre(tmp_path / "n2")
    assert set(r1) == set(r2) == {"two_fibre_friction", "two_fibre_spring", "two_fibre_transient", "two_fibre_no_polymer",
                                  "two_fibre_Cross_melt", "two_fibre_moving_path"}
    for name in r1:
        if name != "two_fibre_no_polymer":  # no FE without polymer
            assert r2[name].provenance["mpi_ranks"] == 2
        for k in ("F_x", "F_x_FM", "F_x_FF", "F_y_FF", "F_N_check", "eta"):
            np.testing.assert_allclose(getattr(r2[name], k), getattr(r1[name], k), rtol=1e-9, err_msg=f"{name}.{k}")
        # the lift on the aligned configuration is the mesh-asymmetry residual (1e-6 of the
        # drag): equal to that level; on the moving path it is real, and equal as the rest
        np.testing.assert_allclose(r2[name].F_y_FM, r1[name].F_y_FM, atol=1e-6 * np.abs(r1[name].F_x_FM).max() + 1e-300,
                                   rtol=1e-9 if name == "two_fibre_moving_path" else 0.0)
    mp = r1["two_fibre_moving_path"]
    assert np.all(mp.F_y_FM[mp.gamma_dot >= 100] < 0)  # the suction of the moving path


@pytest.mark.mpi
@pytest.mark.long
def test_constraint_machinery_on_two_ranks(mpiexec):
    """The homogenisation, force-driven-fibre, packing, RVE and moving-path tests, whose assertions are
    tight closed-form or balance checks, pass unchanged with the mesh split over two
    ranks."""
    files = [str(ROOT / "tests" / f) for f in ("test_periodic_homogenisation.py", "test_fibre_flow.py", "test_packing.py", "test_rve.py",
                                                "test_moving_path.py")]
    # (not the packing-limit test of test_rve.py: it checks that two packings solve, no balance)
    p = run_cmd([mpiexec, "-n", "2", sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *files,
                 "--deselect", "tests/test_rve.py::test_packings_from_dilute_to_the_generators_maximum"])
    assert p.stdout.count(" passed") == 2  # one summary line per rank


@pytest.mark.mpi
def test_rve_example_same_table_on_two_ranks(tmp_path, mpiexec):
    """examples/rve.py --quick (two arrangements, coarse): the same RVE results and the
    same rheology table with the mesh split over two ranks."""
    from micro.rve import RVEResult
    from micro.table import RheologyTable

    ex = str(ROOT / "examples" / "rve.py")
    p, _ = run_cmds([sys.executable, ex, "--quick", "--out", str(tmp_path / "n1")],
                    [mpiexec, "-n", "2", sys.executable, ex, "--quick", "--out", str(tmp_path / "n2")])
    assert "tau_y,max" in p.stdout
    for png in ("rve.png", "rve_deformed.png"):
        assert (tmp_path / "n1" / png).stat().st_size > 20_000
    names = sorted(q.name for q in (tmp_path / "n1").glob("*.h5"))
    assert names == sorted(q.name for q in (tmp_path / "n2").glob("*.h5")) and "table.h5" in names
    for name in names:
        if name == "table.h5":
            continue
        a, b = RVEResult.load(tmp_path / "n1" / name), RVEResult.load(tmp_path / "n2" / name)
        assert b.provenance["mpi_ranks"] == 2
        for k in ("tau_RVE", "tau_fric", "eta_RVE", "D_p", "D_s", "pressure_stats"):
            ref = np.asarray(getattr(a, k))  # near-zero entries: round-off of the array's size
            np.testing.assert_allclose(getattr(b, k), ref, rtol=1e-7, atol=1e-10 * np.abs(ref[np.isfinite(ref)]).max(),
                                       err_msg=f"{name}.{k}")
        for k in ("f_move", "sliding", "moved", "banded"):
            np.testing.assert_array_equal(getattr(b, k), getattr(a, k), err_msg=f"{name}.{k}")
    t1, t2 = RheologyTable.load(tmp_path / "n1" / "table.h5"), RheologyTable.load(tmp_path / "n2" / "table.h5")
    np.testing.assert_allclose(t2.eta_law, t1.eta_law, rtol=1e-7)
    assert t2.tau_y_max == pytest.approx(t1.tau_y_max, rel=1e-7)


@pytest.mark.mpi
def test_arrangements_split_over_rank_groups_give_the_serial_table(tmp_path, mpiexec):
    """Two groups of one rank each take different arrangements; the table is the
    serial one. The third packing, solved by the first group in a round the second
    group sits out, is meshed ahead by the second group and handed over."""
    code = ("import sys, numpy as np; from micro.rve import run_arrangements; from micro.table import RheologyTable; "
            "res, info = run_arrangements([0, 1, 2], mesh='coarse', rates=np.logspace(-3, 3, 5), group_size=int(sys.argv[1]), "
            "show_progress=False); t = RheologyTable.from_results(res); "
            "from micro.fe import MPI; MPI.COMM_WORLD.rank == 0 and t.save(sys.argv[2]); "
            "MPI.COMM_WORLD.rank == 0 and print(sorted(info['computed']), "
            "[r.provenance['group']['meshed_ahead_by_group'] for r in res])")
    serial, split = run_cmds([sys.executable, "-c", code, "1", str(tmp_path / "t1.h5")],
                             [mpiexec, "-n", "2", sys.executable, "-c", code, "1", str(tmp_path / "t2.h5")])
    assert "[0, 1, 2] [None, None, None]" in serial.stdout, serial.stdout
    assert "[0, 1, 2] [None, None, 1]" in split.stdout, split.stdout
    from micro.table import RheologyTable

    a, b = RheologyTable.load(tmp_path / "t1.h5"), RheologyTable.load(tmp_path / "t2.h5")
    for k in a.ARRAYS:
        np.testing.assert_allclose(getattr(b, k), getattr(a, k), rtol=1e-9, err_msg=k)


@pytest.mark.parametrize("local, preset, expected", [("2", None, "1"), ("2", "3", "3"), ("1", None, None),
                                                     (None, None, None)])
def test_one_blas_thread_per_rank_under_mpiexec(local, preset, expected):
    """Several ranks on a node: one BLAS/OpenMP thread each (their threads fought for the
    cores, 4 × slower on 2 ranks), unless the user chose; serial runs are left alone.
    Importing macro sets it too (it imports micro first)."""
    import os
    import subprocess

    env = {k: v for k, v in os.environ.items()
           if k not in ("MPI_LOCALNRANKS", "OMPI_COMM_WORLD_LOCAL_SIZE", "MV2_COMM_WORLD_LOCAL_SIZE",
                        "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    if local is not None:
        env["MPI_LOCALNRANKS"] = local
    if preset is not None:
        env["OPENBLAS_NUM_THREADS"] = preset
    for mod in ("micro", "macro"):
        out = subprocess.run([sys.executable, "-c", f"import {mod}, os; print(os.environ.get('OPENBLAS_NUM_THREADS'))"],
                             env=env, capture_output=True, text=True, cwd=ROOT, check=True).stdout.strip()
        assert out == str(expected), (mod, out)
