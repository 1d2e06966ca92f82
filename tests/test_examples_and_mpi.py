"""Examples run as written (coarse), and the melt job gives the same numbers on 2 ranks."""

import json
import sys

import numpy as np
import pytest

from conftest import ROOT, run_cmd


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
    run_cmd([sys.executable, *args, "--out", str(tmp_path / "n1")])
    run_cmd([mpiexec, "-n", "2", sys.executable, *args, "--out", str(tmp_path / "n2")])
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
