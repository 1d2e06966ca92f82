"""The RVE's strain path in the cached sweep (micro.rve.run_arrangements with
analysis="path"), its record cut and joined by rate, the scenes and the pipeline: cache
hit, resume after an interrupt, the key over the path's controls and code, the table's
analysis, a quasi-steady scene that imports nothing of the path, 1 and 2 ranks.

A 16 µm packing of 8 fibres (the one tests/test_faults.py uses) on the coarse mesh, two
rates, contact on and 4-8 steps a path: about a second a rate."""

import json
import sys

import numpy as np
import pytest

import micro.provenance
import micro.rve
from micro.errors import InputError
from micro.fe import MPI
from micro.packing import nna_packing
from micro.rates import merge_rates, missing_rates, select_rates
from micro.rve_path import RVEPath
from micro.rve_path_result import STEP_ARRAYS, RVEPathResult
from micro.rve_result import RVEResult
from micro.rve_setup import RVESetup
from micro.table import RheologyTable

from conftest import ROOT, mpi_job, run_cmd

COMM = MPI.COMM_WORLD
RATES = [0.01, 10.0]
#: contact on (the packing's pair 4-7 touches at 0.01 1/s), few steps
CTL = dict(contact=True, min_steps=4, max_steps=8)
#: step arrays that are wall times (differ from run to run)
TIMES = ("wall_s", "factorise_s")

SMALL_CELL = ("import micro.rve as _rv\nfrom micro.packing import nna_packing as _nna\n"
              "_rv.rve_cell = lambda seed, **kw: _nna(Lx=16.0, Ly=16.0, seed=seed, edge_rows=True, fill='full')\n")


def _small(seed, **kw):
    return nna_packing(Lx=16.0, Ly=16.0, seed=seed, edge_rows=True, fill="full")


@pytest.fixture
def small_cells(monkeypatch):
    monkeypatch.setattr(micro.rve, "rve_cell", _small)


@pytest.fixture(scope="module")
def one_go():
    """Both rates' paths of seed 0 in one run of one model."""
    m = RVEPath(RVESetup(cell=_small(0), seed=0), law="maxwell", mesh="coarse", comm=COMM, **CTL)
    try:
        return m.run(RATES, show_progress=False)
    finally:
        m.close()


def _same(a: RVEPathResult, b: RVEPathResult):
    """The same paths: every step array but the wall times, the contacts, the end values."""
    np.testing.assert_array_equal(a.gamma_dot, b.gamma_dot)
    np.testing.assert_array_equal(a.rate_index, b.rate_index)
    for k in STEP_ARRAYS:
        if k not in TIMES:
            np.testing.assert_allclose(a.steps[k], b.steps[k], rtol=1e-10, atol=1e-14, err_msg=k)
    np.testing.assert_allclose(a.contacts, b.contacts, rtol=1e-10, atol=1e-14)
    for k in RVEResult.ARRAYS:
        np.testing.assert_allclose(np.asarray(getattr(a.end, k), dtype=float),
                                   np.asarray(getattr(b.end, k), dtype=float), rtol=1e-10, atol=1e-12, err_msg=k)
    assert [i["steps"] for i in a.info] == [i["steps"] for i in b.info]
    assert [i["contacts"] for i in a.info] == [i["contacts"] for i in b.info]


def test_a_path_record_is_cut_and_joined_by_rate(one_go, tmp_path):
    """select keeps a rate's step rows, its contacts (step rows renumbered) and info;
    merge of the pieces is the record made in one go, also through micro.rates and a
    save/load."""
    r = one_go
    assert r.contacts.shape[0] > 0 and set(r.contacts[:, 0].astype(int)) <= set(np.nonzero(r.rate_index == 0)[0])
    lo, hi = r.select([0.01]), r.select([10.0])
    assert lo.problem() is None and hi.problem() is None
    assert lo.info == [r.info[0]] and hi.contacts.shape == (0, 4)
    _same(lo.merge(hi), r)
    _same(hi.merge(lo), r)
    rev = r.select([10.0, 0.01])  # rates in the order asked, the contacts' rows moved behind rate 10's steps
    assert rev.problem() is None and list(rev.gamma_dot) == [10.0, 0.01]
    n_hi = int(np.count_nonzero(r.rate_index == 1))
    np.testing.assert_array_equal(rev.contacts[:, 0], r.contacts[:, 0] + n_hi)
    np.testing.assert_array_equal(rev.of_rate(1)["positions"], r.of_rate(0)["positions"])
    merged = merge_rates(select_rates(r, [0.01]), select_rates(r, [10.0]))
    assert merged.provenance["merged_from"] == {"kept_rates": [0.01], "new_rates": [10.0]}
    assert merged.end.wall_s["paths_s"] == pytest.approx(sum(i["wall_s"] for i in r.info), rel=1e-12)
    assert list(missing_rates(lo, RATES)) == [10.0]
    merged.save(tmp_path / "p.h5")
    _same(RVEPathResult.load(tmp_path / "p.h5", require_digest=True), r)
    with pytest.raises(KeyError, match="rate 1 1/s"):
        r.select([1.0])
    other = RVEPathResult(hi.end, hi.rate_index, hi.steps, hi.info, {**hi.controls, "gap_fraction": 0.5}, hi.contacts)
    with pytest.raises(ValueError, match="different controls"):
        lo.merge(other)


def test_an_interrupted_path_sweep_resumes_with_the_missing_rate_only(small_cells, tmp_path, monkeypatch, one_go):
    """Ctrl-C in the second rate: the first is saved; the next call computes only the
    second, and the joined record is the one computed in one go; a third call computes
    nothing; a changed control or changed code is a new key."""
    real = RVEPath.path
    done, closed, stop = [], [], [True]

    def path(self, rate, **kw):
        if rate == 10.0 and stop[0]:
            stop[0] = False
            raise KeyboardInterrupt
        done.append(rate)
        return real(self, rate, **kw)

    real_close = RVEPath.close
    monkeypatch.setattr(RVEPath, "path", path)
    monkeypatch.setattr(RVEPath, "close", lambda self: (closed.append(1), real_close(self)))
    run = dict(rates=RATES, analysis="path", path_controls=CTL, out_dir=tmp_path, show_progress=False)
    with pytest.raises(KeyboardInterrupt):
        micro.rve.run_arrangements([0], **run)
    f = tmp_path / "rve_path_seed0.h5"
    assert list(RVEPathResult.load(f, require_digest=True).gamma_dot) == [0.01]
    assert len(closed) == 1  # the arrangement's model, freed after the interrupt
    assert done == [0.01]
    res, info = micro.rve.run_arrangements([0], **run)
    assert done == [0.01, 10.0] and info["rates_computed"] == {0: 1}
    _same(res[0], one_go)
    _same(RVEPathResult.load(f, require_digest=True), one_go)
    monkeypatch.setattr(RVEPath, "path", lambda *a, **k: pytest.fail("computed a cached rate"))
    again, info = micro.rve.run_arrangements([0], **run)
    assert info["computed"] == [] and info["loaded"] == [0]
    _same(again[0], one_go)
    monkeypatch.setattr(RVEPath, "path", real)
    one = {**run, "rates": [10.0]}  # a cached rate, asked again under another key
    _, info = micro.rve.run_arrangements([0], **{**one, "path_controls": {**CTL, "gap_fraction": 0.3}})
    assert info["rates_computed"] == {0: 1}  # another control: another key, computed again
    _, info = micro.rve.run_arrangements([0], **one)
    assert info["rates_computed"] == {0: 1}  # (the file now holds the other key's paths)
    digest = micro.provenance.code_digest
    monkeypatch.setattr(micro.provenance, "code_digest", lambda e: digest(e) + ("x" if e == "micro.rve_path" else ""))
    _, info = micro.rve.run_arrangements([0], **one)
    assert info["rates_computed"] == {0: 1}  # other code of micro.rve_path: computed again


def test_path_controls_and_analyses_are_checked_before_any_run(small_cells, tmp_path):
    full = micro.rve.full_path_controls({})
    assert full["contact"] is False and full["gap_fraction"] == 0.25 and "comm" not in full
    assert micro.rve.full_path_controls({"contact": False}) == full  # a default given is the same key
    kw = dict(rates=[1.0], out_dir=tmp_path, show_progress=False)
    with pytest.raises(ValueError, match="unknown strain-path control.*gap_fractoin"):
        micro.rve.run_arrangements([0], analysis="path", path_controls={"gap_fractoin": 0.3}, **kw)
    with pytest.raises(InputError, match="gap_fraction"):
        micro.rve.run_arrangements([0], analysis="path", path_controls={"gap_fraction": 1.5}, **kw)
    with pytest.raises(ValueError, match="path controls are for analysis='path'"):
        micro.rve.run_arrangements([0], path_controls={"contact": True}, **kw)
    with pytest.raises(ValueError, match="analysis must be"):
        micro.rve.run_arrangements([0], analysis="paths", **kw)
    with pytest.raises(InputError, match="rotation='prevented'"):
        micro.rve.run_arrangements([0], analysis="path", setup_kw={"rotation": "free"}, **kw)
    assert not any(tmp_path.iterdir())


# --- scenes --------------------------------------------------------------------------------

PATH_SCENE = """
name = "path"
[melt]
law = "maxwell"
[rve]
mesh = "coarse"
seeds = [0]
rates = [0.01, 10.0]
analysis = "path"
contact = true
min_steps = 4
max_steps = 8
[table]
source = "rve"
"""


def _with(text: str, line: str) -> str:
    """``text`` with the [rve] key of ``line`` set by it (``key = value``)."""
    key = line.split("=")[0].strip()
    lines = [ln for ln in text.splitlines() if ln.split("=")[0].strip() != key]
    lines.insert(lines.index("[table]"), line)
    return "\n".join(lines)


@pytest.mark.parametrize("extra, message", [
    ("gap_fraction = 1.5", "[rve] gap_fraction: the largest change of a gap per step must be below 1"),
    ("gap_fraction = 0", "[rve] gap_fraction: must be a positive number"),
    ('contact = "yes"', "[rve] contact: must be true or false"),
    ("contact_friction = -0.1", "[rve] contact_friction: must be a number ≥ 0"),
    ("max_steps = 2", "[rve] max_steps: must be ≥ min_steps = 4"),
    ('loading = "periodic"', '[rve] analysis = "path": the strain path is built for loading = "platens" only'),
])
def test_scene_path_keys_are_validated(extra, message):
    from macro.scene import SceneError, parse_scene

    sc = parse_scene(PATH_SCENE, "p.toml")
    assert sc["rve"]["analysis"] == "path" and sc["rve"]["contact"] is True and sc["rve"]["gap_fraction"] == 0.25
    with pytest.raises(SceneError) as e:
        parse_scene(_with(PATH_SCENE, extra), "p.toml")
    assert str(e.value).startswith("p.toml: ") and message in str(e.value)


def test_scene_path_memory_is_a_control_and_needs_the_maxwell_law():
    from macro.scene import SceneError, parse_scene

    assert parse_scene(_with(PATH_SCENE, "memory = true"), "p.toml")["rve"]["memory"] is True
    newt = _with(PATH_SCENE, "memory = true").replace('law = "maxwell"', 'law = "newtonian"\neta = 421.0')
    with pytest.raises(SceneError, match=r"p.toml: \[rve\] memory: the path's memory carries the Maxwell modes"):
        parse_scene(newt, "p.toml")
    assert "memory" in micro.rve.full_path_controls({})  # in the path sweep's key


def test_builtin_scenes_paper_on_the_path_default_fixed_packing():
    from macro.scene import load_scene

    paper, default = load_scene("paper"), load_scene("default")
    assert paper["rve"]["analysis"] == "path" and paper["rve"]["contact"] is True
    assert "201 s" in paper.data["description"] and "6.4 h" in paper.data["description"]
    assert default["rve"]["analysis"] == "quasi-steady"
    from macro.scene import RVE_PATH_KEYS, SCHEMA

    full = micro.rve.full_path_controls({})  # the scene's defaults are the path's own
    assert {k: SCHEMA["rve"][k][1] for k in RVE_PATH_KEYS} == {k: full[k] for k in RVE_PATH_KEYS}


def test_the_pipeline_tabulates_a_path_sweep_as_the_path_analysis(small_cells, tmp_path, one_go):
    from macro.pipeline import run_scene
    from macro.scene import parse_scene

    res = run_scene(parse_scene(PATH_SCENE), tmp_path / "out", cache_dir=tmp_path / "cache", progress=False)
    assert isinstance(res.rve[0], RVEPathResult)
    _same(res.rve[0], one_go)
    t = RheologyTable.load(tmp_path / "out" / "table.h5")
    assert [r["analysis"] for r in t.provenance["runs"]] == ["path"]
    assert t.provenance["runs"][0]["provenance"]["path"]["contact"] is True
    assert RVEResult.load(tmp_path / "out" / "rve_seed0.h5").analysis == "path"
    _same(RVEPathResult.load(tmp_path / "out" / "rve_path_seed0.h5"), one_go)
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Analysis that made the table: strain path" in report and "contact at the clearance on" in report
    assert "### Along the strain path" in report and "| 0.01 |" in report


_QUASI = SMALL_CELL + """
import json, sys
from macro.pipeline import run_scene
from macro.scene import parse_scene
sc = parse_scene('name = "q"\\n[rve]\\nmesh = "coarse"\\nseeds = [0]\\nrates = [0.01, 1.0]\\n'
                 '[table]\\nsource = "rve"\\n')
r = run_scene(sc, sys.argv[1], cache_dir=sys.argv[2], progress=False, report=False)
print(json.dumps({"analysis": r.table.provenance["runs"][0]["analysis"],
                  "path_modules": sorted(m for m in ("micro.rve_path", "micro.ale", "micro.contact",
                                                     "micro.rve_contact") if m in sys.modules)}))
"""


def test_a_quasi_steady_scene_imports_nothing_of_the_path(tmp_path):
    p = run_cmd([sys.executable, "-c", _QUASI, str(tmp_path / "out"), str(tmp_path / "cache")], cwd=ROOT)
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out == {"analysis": "quasi-steady", "path_modules": []}


# --- MPI -----------------------------------------------------------------------------------

_MPI = SMALL_CELL + """
import json, sys
from micro.fe import MPI
from micro.rve import run_arrangements
res, info = run_arrangements([0, 1], rates=[0.01, 10.0], analysis="path", out_dir=sys.argv[2],
                             path_controls=dict(contact=True, min_steps=4, max_steps=8), group_size=int(sys.argv[1]),
                             show_progress=False)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"tau": [r.steps["tau_RVE"].tolist() for r in res],
                      "X": [r.steps["positions"].tolist() for r in res],
                      "f_move": [r.end.f_move.tolist() for r in res], "contacts": [r.contacts.tolist() for r in res],
                      "groups": [r.provenance["group"]["groups"] for r in res]}))
"""


@pytest.mark.mpi
def test_one_and_two_ranks_in_groups_of_one_and_two_give_the_same_paths(small_cells, tmp_path, mpiexec):
    """Groups of one rank: each arrangement serial, the serial numbers exactly. One group
    of two ranks (the mesh split): the same to round-off where no pair touches and no
    remesh has happened; where one does (seed 0 at 0.01 1/s) the contact step takes the
    mesh split's round-off (1e-15 at the first step) to ≈ 1e-6 µm in the positions and
    ≈ 1e-6 of τ_RVE (measured), and after a remesh gmsh meshes the round-off-different
    packing slightly differently (≈ 1e-7 µm), so there the tolerances are 1e-5."""
    if COMM.size > 1:
        pytest.skip("runs its own ranks")
    job = mpi_job(mpiexec, 2, _MPI, 1, tmp_path / "g1")  # runs while this process computes the serial paths
    res, _ = micro.rve.run_arrangements([0, 1], rates=RATES, analysis="path", path_controls=CTL,
                                        out_dir=tmp_path / "serial", show_progress=False)
    for g in (1, 2):
        b = job.json()
        if g == 1:
            job = mpi_job(mpiexec, 2, _MPI, 2, tmp_path / "g2")
        assert b["groups"] == [3 - g] * 2
        for k, a in enumerate(res):
            touched = a.contacts.shape[0] > 0 and g == 2
            tol = dict(pos=1e-5, tau=1e-5) if touched else dict(pos=1e-12, tau=1e-10) if g == 1 else \
                dict(pos=1e-9, tau=1e-8)
            assert b["f_move"][k] == a.end.f_move.tolist()
            # after a remesh of the split mesh, gmsh meshes a packing that differs at round-off
            # into a slightly different mesh: ≈ 1e-7 µm in the positions (measured), so from
            # the step after the first remesh the tolerances are those of a touching pair
            split = np.r_[False, np.cumsum(a.steps["remeshed"][:-1]) > 0] & (g == 2)
            for name, got, want, tt in (("positions", b["X"][k], a.steps["positions"], "pos"),
                                        ("tau_RVE", b["tau"][k], a.steps["tau_RVE"], "tau")):
                got, want = np.asarray(got), np.asarray(want)
                for sel, t in ((~split, tol[tt]), (split, max(tol[tt], 1e-5))):
                    if np.any(sel):
                        if tt == "pos":
                            np.testing.assert_allclose(got[sel], want[sel], rtol=0, atol=t,
                                                       err_msg=f"group_size {g}, arrangement {k}, {name}")
                        else:
                            np.testing.assert_allclose(got[sel], want[sel], rtol=t,
                                                       err_msg=f"group_size {g}, arrangement {k}, {name}")
            np.testing.assert_allclose(np.reshape(b["contacts"][k], (-1, 4)), a.contacts, rtol=tol["tau"],
                                       atol=1e-12)
