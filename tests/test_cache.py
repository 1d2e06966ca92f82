"""The micro caches trust nothing: a damaged, changed or implausible entry is computed
again with a warning, and a change of the code that computes an entry is a new key
(issue 13, items 3 and 4)."""

import logging

import h5py
import numpy as np
import pytest

from micro.errors import DataError
from micro.io import DIGEST_ATTR, content_digest


def _small_cells(monkeypatch):
    import micro.rve
    from micro.packing import nna_packing

    monkeypatch.setattr(micro.rve, "rve_cell",
                        lambda seed, **kw: nna_packing(Lx=16.0, Ly=16.0, seed=seed, edge_rows=True, fill="full"))


def _edit(path, fn, resign: bool):
    """Change the file in place; ``resign``: stamp a new content digest after (as a
    writer that computed a wrong value would have), so that the content checks alone
    must catch it."""
    with h5py.File(path, "r+") as h:
        fn(h)
        if resign:
            h.attrs[DIGEST_ATTR] = content_digest(h)


def _scale(name, factor=10.0):
    def fn(h):
        h[name][...] = h[name][()] * factor
    return fn


def _set(name, index, value):
    def fn(h):
        a = h[name][()]
        a[index] = value
        h[name][...] = a
    return fn


def _drop_digest(h):
    del h.attrs[DIGEST_ATTR]


# --- 3. RVE cache entries ------------------------------------------------------------------------

RVE_DAMAGE = {
    "eta scaled by 10": (_scale("eta_RVE"), False),  # the digest no longer matches
    "tau, eta, tau_fric scaled": (lambda h: [_scale(k)(h) for k in ("tau_RVE", "eta_RVE", "tau_fric")], False),
    "eta scaled, re-signed": (_scale("eta_RVE"), True),  # the identity eta = tau / rate
    "NaN velocity, re-signed": (_set("U", (0, 3, 1), np.nan), True),
    "f_move above 1, re-signed": (_set("f_move", 0, 1.5), True),
    "no digest": (_drop_digest, False),  # not written by this cfpeek: not trusted as a cache entry
}


@pytest.mark.parametrize("damage", list(RVE_DAMAGE))
def test_a_damaged_rve_cache_entry_is_computed_again_with_a_warning(tmp_path, monkeypatch, caplog, damage):
    from micro.rve import run_arrangements

    _small_cells(monkeypatch)
    first, info = run_arrangements([0], mesh="coarse", rates=[0.01, 1.0], out_dir=tmp_path, show_progress=False)
    assert info["computed"] == [0]
    path = tmp_path / "rve_seed0.h5"
    fn, resign = RVE_DAMAGE[damage]
    _edit(path, fn, resign)
    with caplog.at_level(logging.WARNING, logger="micro.rve"):
        again, info = run_arrangements([0], mesh="coarse", rates=[0.01, 1.0], out_dir=tmp_path, show_progress=False)
    assert info["computed"] == [0] and info["loaded"] == []  # was: loaded, damage and all
    assert any("is not usable" in r.getMessage() and str(path) in r.getMessage() for r in caplog.records)
    for k in ("tau_RVE", "eta_RVE", "tau_fric", "f_move", "U"):
        np.testing.assert_allclose(getattr(again[0], k), getattr(first[0], k), rtol=1e-12, err_msg=k)
    _, info = run_arrangements([0], mesh="coarse", rates=[0.01, 1.0], out_dir=tmp_path, show_progress=False)
    assert info["loaded"] == [0]  # the entry written again is good


def test_an_unreadable_rve_cache_entry_is_computed_again(tmp_path, monkeypatch, caplog):
    from micro.rve import run_arrangements

    _small_cells(monkeypatch)
    (tmp_path / "rve_seed0.h5").write_bytes(b"\0" * 100)
    with caplog.at_level(logging.WARNING, logger="micro.rve"):
        _, info = run_arrangements([0], mesh="coarse", rates=[1.0], out_dir=tmp_path, show_progress=False)
    assert info["computed"] == [0] and "not a readable HDF5 file" in caplog.text


def test_a_changed_result_file_is_refused_naming_the_file(tmp_path, monkeypatch):
    """Outside the cache too: RVEResult.load (and TwoFibreResult.load) refuse a file
    changed after it was written, or one with implausible values, naming it."""
    from micro.rve import RVEResult, run_arrangements

    _small_cells(monkeypatch)
    run_arrangements([0], mesh="coarse", rates=[1.0], out_dir=tmp_path, show_progress=False)
    path = tmp_path / "rve_seed0.h5"
    assert RVEResult.load(path, require_digest=True).problem() is None
    _edit(path, _scale("D_p"), False)
    with pytest.raises(DataError, match="changed after it was written") as e:
        RVEResult.load(path)
    assert e.value.path == path
    _edit(path, _set("tau_RVE", 0, np.nan), True)
    with pytest.raises(DataError, match=r"tau_RVE is not finite at 1 1/s \(value nan\)"):
        RVEResult.load(path)


# --- 3. two-fibre cache entries (the pipeline's) --------------------------------------------------

def _no_polymer(rates="[0.01, 1.0, 100.0]"):
    from macro.scene import parse_scene

    return parse_scene(f'name = "np"\n[two_fibre]\npolymer = false\nrates = {rates}\nvariants = ["friction"]\n')


TWO_FIBRE_DAMAGE = {
    "F_x scaled by 10": (_scale("F_x"), False),
    "F_x scaled, re-signed": (_scale("F_x"), True),  # eta = (F_x / A) / rate
    "NaN lift, re-signed": (_set("F_y_FM", 1, np.nan), True),
    "negative contact force, re-signed": (_set("F_y_FF", 2, -1.0), True),
    "no digest": (_drop_digest, False),
}


@pytest.mark.parametrize("damage", list(TWO_FIBRE_DAMAGE))
def test_a_damaged_two_fibre_cache_entry_is_computed_again_with_a_warning(tmp_path, caplog, damage):
    from macro.pipeline import _two_fibre

    sc = _no_polymer()
    first, info = _two_fibre(sc, None, tmp_path, None, False)
    assert info["friction"]["rates_computed"] == 3
    (path,) = (tmp_path / "two_fibre").iterdir()
    fn, resign = TWO_FIBRE_DAMAGE[damage]
    _edit(path, fn, resign)
    with caplog.at_level(logging.WARNING, logger="macro.pipeline"):
        again, info = _two_fibre(sc, None, tmp_path, None, False)
    assert info["friction"]["rates_computed"] == 3  # was: 0, the damage taken as the result
    assert "is not usable" in caplog.text and str(path) in caplog.text
    for k in first["friction"].ARRAYS:
        np.testing.assert_array_equal(getattr(again["friction"], k), getattr(first["friction"], k), err_msg=k)
    _, info = _two_fibre(sc, None, tmp_path, None, False)
    assert info["friction"]["rates_computed"] == 0


# --- 4. the key follows the code ------------------------------------------------------------------

def test_the_source_digest_follows_the_imports_of_the_entry_module(tmp_path):
    """The digest covers the entry module and every module of its package it imports
    (also inside functions, relative or absolute, through __init__); a change there is
    a new digest, a change elsewhere is not."""
    from micro.provenance import source_digest

    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    files = {"__init__.py": "from .base import A\n", "base.py": "A = 1\n",
             "entry.py": "import numpy\n\ndef f():\n    from .helper import g\n    from pkg.sub import deep\n    return g\n",
             "helper.py": "from . import base\n", "sub/__init__.py": "", "sub/deep.py": "X = 2\n",
             "unrelated.py": "Y = 3\n"}
    for name, text in files.items():
        (pkg / name).write_text(text)
    d0, modules = source_digest("pkg.entry", pkg)
    assert modules == ["pkg", "pkg.base", "pkg.entry", "pkg.helper", "pkg.sub", "pkg.sub.deep"]
    (pkg / "unrelated.py").write_text("Y = 4\n")
    assert source_digest("pkg.entry", pkg)[0] == d0
    for name in ("sub/deep.py", "base.py", "helper.py", "entry.py"):
        (pkg / name).write_text((pkg / name).read_text() + "# changed\n")
        d1 = source_digest("pkg.entry", pkg)[0]
        assert d1 != d0, name
        d0 = d1


def test_the_micro_code_digest_covers_the_solver_modules():
    from pathlib import Path

    import micro
    from micro.provenance import code_digest, source_digest

    root = Path(micro.__file__).parent
    rve = source_digest("micro.rve", root)[1]
    two = source_digest("micro.two_fibre", root)[1]
    assert {"micro.fibre_flow", "micro.stokes", "micro.constraints", "micro.mesh", "micro.friction",
            "micro.melt"} <= set(rve) & set(two)
    assert {"micro.ale", "micro.advection"} <= set(two) and "micro.plots" not in rve
    assert code_digest("micro.rve") == code_digest("micro.rve") != code_digest("micro.two_fibre")


def test_a_code_change_is_a_new_rve_key_and_the_old_entry_is_not_used(tmp_path, monkeypatch):
    import micro.provenance
    from micro.rve import RVEResult, run_arrangements

    _small_cells(monkeypatch)
    _, info = run_arrangements([0], mesh="coarse", rates=[1.0], out_dir=tmp_path, show_progress=False)
    _, info = run_arrangements([0], mesh="coarse", rates=[1.0], out_dir=tmp_path, show_progress=False)
    assert info["loaded"] == [0]
    key = RVEResult.load(tmp_path / "rve_seed0.h5").provenance["inputs_key"]
    monkeypatch.setattr(micro.provenance, "code_digest", lambda entry: "another version of the code")
    _, info = run_arrangements([0], mesh="coarse", rates=[1.0], out_dir=tmp_path, show_progress=False)
    assert info["computed"] == [0] and info["loaded"] == []  # was: loaded (the key held a fixed version string)
    assert RVEResult.load(tmp_path / "rve_seed0.h5").provenance["inputs_key"] != key
    assert [p.name for p in tmp_path.iterdir()] == ["rve_seed0.h5"]  # replaced, not beside the old one


def test_a_code_change_is_a_new_two_fibre_key_and_the_old_entry_is_not_used(tmp_path, monkeypatch):
    import micro.provenance
    from macro.pipeline import _two_fibre

    sc = _no_polymer()
    _two_fibre(sc, None, tmp_path, None, False)
    _, info = _two_fibre(sc, None, tmp_path, None, False)
    assert info["friction"]["rates_computed"] == 0
    monkeypatch.setattr(micro.provenance, "code_digest", lambda entry: "another version of the code")
    _, info = _two_fibre(sc, None, tmp_path, None, False)
    assert info["friction"]["rates_computed"] == 3
    assert len(list((tmp_path / "two_fibre").iterdir())) == 1
