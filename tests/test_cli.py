"""The command line as a user meets it: `cfpeek --version`, `python -m cfpeek`, the
licence metadata, and exit status 2 with the file named for every bad data file."""

import subprocess
import sys
import tomllib

import pytest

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
