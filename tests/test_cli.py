"""The command line as a user meets it: `cfpeek --version`, `python -m cfpeek`, the
licence metadata, and exit status 2 with the file named for every bad data file."""

import subprocess
import sys
import tomllib


from conftest import ROOT


def _cli(args, cwd=ROOT, **kw):
    return subprocess.run([sys.executable, "-m", "cfpeek", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=kw.get("timeout", 300), env={**__import__("os").environ, "MPLBACKEND": "Agg"})


def _pyproject():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_python_m_cfpeek_version_is_the_project_version(tmp_path):
    """`python -m cfpeek --version` works from any folder (the top-level module cfpeek.py
    is installed) and prints the version in pyproject.toml, which micro and macro carry too."""
    import macro
    import micro

    p = _cli(["--version"], cwd=tmp_path)
    want = _pyproject()["project"]["version"]
    assert p.returncode == 0 and p.stdout.strip() == f"cfpeek {want}", (p.stdout, p.stderr)
    assert micro.__version__ == macro.__version__ == want
    help_ = _cli(["--help"], cwd=tmp_path)
    assert help_.returncode == 0 and "usage: cfpeek" in help_.stdout


def test_licence_is_an_spdx_string_with_its_file():
    proj = _pyproject()["project"]
    assert proj["license"] == "MIT" and proj["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    from importlib.metadata import metadata

    md = metadata("cfpeek")
    assert md["License-Expression"] == "MIT", "reinstall (make test does) after editing pyproject.toml"


def _bad_table(tmp_path, name, edit):
    import shutil

    import h5py

    from macro.data import shipped_table

    p = tmp_path / name
    shutil.copy(shipped_table(), p)
    with h5py.File(p, "a") as h:
        edit(h)
    return p


def test_every_bad_data_file_exits_2_naming_the_file(tmp_path):
    """A CSV with wrong columns, a non-UTF-8 scene, a table missing a dataset or an
    attribute, a bad packing header: exit 2 and one line naming the file (a CSV with
    wrong columns, a non-UTF-8 scene and a table missing an attribute exited 1, a
    BOM-prefixed scene was 'not valid TOML'). `cfpeek check` reads the files a scene refers
    to, so it finds them before a run."""
    d = tmp_path
    (d / "cols.csv").write_text("rate,eta\n1,2\n3,4\n")
    (d / "pack.csv").write_text("# Lx_um=12 Ly_um=16.8 periodic=1\nx_um,y_um,d_um\n3,2.8,5.2\n")
    (d / "latin.toml").write_bytes(b'name = "x"\ndescription = "380 \xb0C"\n')
    (d / "bom.toml").write_bytes(b'\xef\xbb\xbfname = "bom"\n[table]\nsource = "shipped"\n')
    no_ds = _bad_table(d, "no_ds.h5", lambda h: h.__delitem__("eta_runs"))
    no_attr = _bad_table(d, "no_attr.h5", lambda h: h.attrs.__delitem__("R_f_yield"))
    (d / "melt.toml").write_text('name = "m"\n[melt]\nlaw = "cross"\ndata = "cols.csv"\n[two_fibre]\nrates = [1.0]\n')
    (d / "rve.toml").write_text('name = "r"\n[rve]\npackings = ["pack.csv"]\n')
    (d / "table.toml").write_text('name = "t"\n[table]\nsource = "no_attr.h5"\n[process]\n')
    cases = [
        (["check", d / "melt.toml"], "cols.csv: missing column(s) shear_rate_1_per_s, viscosity_Pa_s; found rate,eta"),
        (["run", d / "melt.toml", "--out", d / "o"], "cols.csv: missing column(s)"),
        (["check", d / "rve.toml"], "pack.csv: header: periodic='1' is not one of 10, 11, 01, 00"),
        (["check", d / "latin.toml"], "latin.toml: the scene file is not UTF-8 text (byte 0xb0 on line 2)"),
        (["check", d / "table.toml"], "no_attr.h5: missing attributes ['R_f_yield']"),
        (["show", no_ds], "no_ds.h5: missing datasets ['eta_runs']"),
        (["show", no_attr], "no_attr.h5: missing attributes ['R_f_yield']"),
        (["law", no_attr], "no_attr.h5: missing attributes ['R_f_yield']"),
    ]
    for args, needle in cases:
        p = _cli(args, cwd=d)
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("cfpeek: error: "), (args, p.stderr)
        assert needle in lines[0], (args, lines[0])
    ok = _cli(["check", d / "bom.toml"], cwd=d)
    assert ok.returncode == 0 and "[table] source shipped" in ok.stdout, ok.stderr
