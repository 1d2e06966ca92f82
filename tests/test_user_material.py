"""The user's own material end to end: the README's section "Your own material" (a
viscosity CSV and a packing CSV to a table and a process window) run as it is written,
the [rve] packings key, and the README's pointers to the file formats."""

import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

SECTION = "## Your own material, end to end"


def _readme_files() -> dict:
    """{file name: text} of the files the README's section gives: a line naming the file
    in bold and backticks (**The melt**, `melt.csv`: ...), then the next fenced block."""
    text = (ROOT / "README.md").read_text()
    sec = text[text.index(SECTION):]
    sec = sec[: sec.index("\n## ", len(SECTION))]
    files = {}
    for m in re.finditer(r"\*\*[^*]+\*\*, `([\w.-]+)`.*?```\w*\n(.*?)```", sec, re.S):
        files[m.group(1)] = m.group(2)
    cmds = re.search(r"```bash\n(.*?)```", sec, re.S).group(1)
    return files, [ln.split("#")[0].split() for ln in cmds.splitlines() if ln.strip()]


def test_readme_material_section_runs_as_written(tmp_path):
    """The README's melt.csv, packing.csv and my.toml, and its two commands: check reads
    and fits the files, run writes the table and the process window (coarse mesh, three
    rates, a 3 × 3 window: about ten seconds)."""
    files, cmds = _readme_files()
    assert set(files) == {"melt.csv", "packing.csv", "my.toml"}, files.keys()
    for name, body in files.items():
        (tmp_path / name).write_text(body)
    env = {**__import__("os").environ, "MPLBACKEND": "Agg", "CFPEEK_CACHE": str(tmp_path / "cache")}
    assert [c[:2] for c in cmds] == [[".venv/bin/cfpeek", "check"], [".venv/bin/cfpeek", "run"]]
    out = []
    for c in cmds:
        p = subprocess.run([sys.executable, "-m", "cfpeek", *c[1:], "--no-progress"] if c[1] == "run"
                           else [sys.executable, "-m", "cfpeek", *c[1:]], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr
        out.append(p.stdout)
    assert "[melt] data" in out[0] and "maxwell law" in out[0] and "6 fibres in 12 × 16.8 µm" in out[0]
    res = tmp_path / "results" / "my-tape"
    from micro.table import RheologyTable

    t = RheologyTable.load(res / "table.h5")
    assert t.n_runs == 1 and t.gamma_dot.tolist() == [0.01, 1.0, 100.0] and t.seeds.tolist() == [-1]
    assert t.provenance["runs"][0]["provenance"]["packing"]["name"] == "packing"
    assert t.provenance["runs"][0]["n_fibres"] == 6
    for f in ("rve_packing_packing.h5", "window_table.h5", "window_newtonian.h5", "window.png", "report.md"):
        assert (res / f).stat().st_size > 0, f
    report = (res / "report.md").read_text()
    assert "arrangements computed ['packing']" in report and "fitted to `" in report


TINY = """# Lx_um=12 Ly_um=16.8 periodic=10
x_um,y_um,d_um
3,2.8,5.2
9,2.8,5.2
0,8.4,5.2
6,8.4,5.2
3,14,5.2
9,14,5.2
"""


def test_packings_run_beside_seeds_and_are_cached_on_their_content(tmp_path):
    """Two packings run under their file names; run again, both come from the cache;
    one edited in place (same path, one fibre smaller) is computed again, the other not."""
    from macro.pipeline import run_scene
    from macro.scene import load_scene

    d = tmp_path / "in"
    (d / "b").mkdir(parents=True)
    (d / "pack.csv").write_text(TINY)
    (d / "b" / "pack.csv").write_text(TINY.replace("6,8.4,5.2", "6.2,8.4,5.0"))
    scene = d / "s.toml"
    scene.write_text('name = "mine"\n[melt]\nlaw = "newtonian"\n[rve]\nmesh = "coarse"\n'
                     'packings = ["pack.csv", "b/pack.csv"]\nrates = [0.01, 100.0]\n')
    sc = load_scene(scene)
    assert sc["rve"]["seeds"] == [] and sc["rve"]["packings"] == [str(d / "pack.csv"), str(d / "b" / "pack.csv")]
    kw = dict(cache_dir=tmp_path / "cache", progress=False, report=False)
    first = run_scene(sc, tmp_path / "o1", **kw)
    assert first.computed["rve"]["arrangements"] == ["pack", "pack_2"]
    assert sorted(first.computed["rve"]["computed"]) == ["pack", "pack_2"]
    assert (tmp_path / "o1" / "rve_packing_pack_2.h5").is_file()
    assert [r.setup["cell"]["n_fibres"] for r in first.rve] == [6, 6]
    assert first.rve[0].eta_RVE[0] != first.rve[1].eta_RVE[0]
    again = run_scene(load_scene(scene), tmp_path / "o2", **kw)
    assert sorted(again.computed["rve"]["loaded"]) == ["pack", "pack_2"] and again.computed["rve"]["computed"] == []
    (d / "pack.csv").write_text(TINY.replace("9,14,5.2", "9,14,5.1"))  # same path, new content
    edited = run_scene(load_scene(scene), tmp_path / "o3", **kw)
    assert edited.computed["rve"]["computed"] == ["pack"] and edited.computed["rve"]["loaded"] == ["pack_2"]
    np.testing.assert_array_equal(edited.rve[1].eta_RVE, first.rve[1].eta_RVE)


def test_a_packing_that_cannot_be_the_rve_names_the_file(tmp_path):
    from macro.cli import main

    (tmp_path / "flat.csv").write_text("# Lx_um=12 Ly_um=16.8\nx_um,y_um,d_um\n3,8.4,5.2\n")  # no South/North rows
    sc = tmp_path / "s.toml"
    sc.write_text('name = "x"\n[rve]\npackings = ["flat.csv"]\n')
    from micro.errors import DataError

    with pytest.raises(DataError, match=r"flat\.csv: cannot be the RVE of \[rve\] loading = 'platens': the packing "
                                        r"has no North fibres"):
        from macro.cli import check_files
        from macro.scene import load_scene

        check_files(load_scene(sc))
    assert main(["check", str(sc)]) == 2


# --- the README's pointers to the file formats -------------------------------------------------

def test_readme_gives_the_viscosity_columns_beside_the_snippet_and_the_packing_module():
    from micro.calibration import RATE_COLUMN, VISCOSITY_COLUMN

    text = (ROOT / "README.md").read_text()
    i = text.index('read_viscosity_csv("my_melt.csv")')
    before = text[text.rindex("\n## ", 0, i): i]
    assert f"`{RATE_COLUMN}`" in before and f"`{VISCOSITY_COLUMN}`" in before
    assert "micro.packing.read_packing_csv" in text and "from micro.packing import read_packing_csv" in text


def test_atp_example_reads_the_table_where_make_run_writes_it():
    """examples/atp_squeeze.py's docstring points at the table `make run` writes: the
    Makefile's OUT, and table.h5 at the top of a run's output folder."""
    out = re.search(r"^OUT \?= (\S+)$", (ROOT / "Makefile").read_text(), re.M).group(1)
    doc = (ROOT / "examples" / "atp_squeeze.py").read_text().split('"""')[1]
    tables = re.findall(r"--table (\S+)", doc)
    assert tables == [f"{out}/table.h5"], tables
    assert 'out / "table.h5"' in (ROOT / "macro" / "pipeline.py").read_text()
