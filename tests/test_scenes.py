"""Scenes, the pipeline and the cfpeek command line: validation, the leave-out rules, the
cache, the report, the exit codes, and the same table on 2 MPI ranks."""

import json
import sys

import numpy as np
import pytest

from conftest import ROOT, run_cmd, run_cmds
from macro.scene import SceneError, builtin_scenes, load_scene, override, parse_scene

CFPEEK = [sys.executable, "-m", "macro.cli"]

SMALL_RVE = """
name = "small-rve"
[melt]
law = "maxwell"
[rve]
mesh = "coarse"
seeds = [0, 1]
rates = [0.01, 1.0, 100.0]
[table]
source = "rve"
"""


def _run(args, **kw):
    import subprocess

    return subprocess.run(CFPEEK + args, cwd=ROOT, capture_output=True, text=True, timeout=kw.get("timeout", 600),
                          env={**__import__("os").environ, "MPLBACKEND": "Agg", **kw.get("env", {})})


# --- validation -------------------------------------------------------------------------

def test_every_builtin_scene_is_valid():
    names = builtin_scenes()
    assert {"default", "paper", "macro-only", "no-polymer"} <= set(names)
    for n in names:
        sc = load_scene(n)
        assert sc.name == n and sc.source == f"builtin:{n}"


@pytest.mark.parametrize("text, message", [
    ('name = 1', "name: must be a name of letters"),
    ('description = "x"', "name: missing"),
    ('name = "x"\n[rve]\nsedes = [1]', "[rve] unknown key 'sedes' (allowed: mesh, seeds"),
    ('name = "x"\n[rve]\nmesh = "corse"', "[rve] mesh: 'corse' is not one of coarse, medium, fine, paper"),
    ('name = "x"\n[rve]\nrates = {from = 1, to = 0.1, n = 3}', "[rve] rates: a range needs 0 < from < to"),
    ('name = "x"\n[rve]\nseeds = []', "[rve] seeds: must be a non-empty list"),
    ('name = "x"\n[melt]\nlaw = "cross"\n[rve]', "[rve] needs a linear melt law"),
    ('name = "x"\n[process]', "[process] needs a [table] section"),
    ('name = "x"\n[table]\nsource = "rve"', "needs an [rve] section"),
    ('name = "x"\n[table]\nsource = "shipped"\n[process.roller]\nradius = -1', "[process.roller] radius: must be a "
     "positive number"),
    ('name = "x"\n[turbo]\nx = 1', "unknown key 'turbo'"),
    ('name = "../up"', "name: must be a name of letters"),
    ('name = "x"\n[table]\nsource = "shipped"\n[process]\npressure = 1e6', "[process] pressure: 1e+06 Pa needs a "
     "Hertz footprint"),
    ('name = "x"\n[table]\nsource = "shipped"\n[process.surface]\nkind = "cantor"\nf = 0.5',
     "[process.surface] f: the scaling ratio must be > 1"),
    ('name = "x"\n[table]\nsource = "shipped"\n[process.surface]\nkind = "cantor"\nn_gen = 100',
     "[process.surface] n_gen: must be from 1 to 60"),
    ('name = "x"\n[two_fibre]\nn_steps = 0', "[two_fibre] n_steps: must be a whole number ≥ 1"),
    ('name = "x"\n[table]\nsource = "shipped"\n[fe]\nmesh_size = 0.8', "[fe] mesh_size: the element size"),
    ('name = = "x"', "not valid TOML"),
    ('name = "x"\n[rve]\npackings = "a.csv"', "[rve] packings: must be a list of file paths"),
    ('name = "x"\n[rve]\npackings = []\nseeds = []', "[rve] seeds: must be a non-empty list of whole numbers ≥ 0 "
     "(or give [rve] packings)"),
    ('name = "x"\n[melt]\nlaw = "newtonian"\ndata = "m.csv"', "[melt] data: the newtonian law takes its viscosity "
     "from [melt] eta"),
])
def test_bad_scenes_are_refused_with_the_key_named(text, message):
    with pytest.raises(SceneError) as e:
        parse_scene(text, "bad.toml")
    assert str(e.value).startswith("bad.toml: ") and message in str(e.value)


def test_overrides_are_validated_and_applied():
    sc = override(load_scene("paper"), ["rve.mesh=coarse", "rve.seeds=[0]", "rve.rates={from = 0.01, to = 100, n = 3}"])
    assert sc["rve"]["mesh"] == "coarse" and sc["rve"]["seeds"] == [0] and sc["rve"]["rates"]["n"] == 3
    assert sc["two_fibre"]["mesh"] == "default"  # untouched
    with pytest.raises(SceneError, match="mesh: 'corse'"):
        override(load_scene("paper"), ["rve.mesh=corse"])
    odd = parse_scene('name = "x"\ndescription = """two\nlines, a \\\\ and a "quote" """\n[rve]\n', "odd.toml")
    assert odd.data["description"] == 'two\nlines, a \\ and a "quote" '
    again = override(odd, ["rve.seeds=[1]"])  # written out and parsed again: the newline survives
    assert again["rve"]["seeds"] == [1] and again.data["description"] == odd.data["description"]
    import os

    rel = override(parse_scene('name = "x"\n[table]\nsource = "shipped"', "/some/dir/x.toml"),
                   ["table.source=t.h5"])
    assert rel["table"]["source"] == os.path.abspath("t.h5")  # relative to where the command runs


def test_packings_key_paths_and_seeds(tmp_path):
    """[rve] packings: paths relative to the scene file (or, with --set, to where it
    runs); without seeds only the packings run, with seeds both do."""
    import os

    sc = parse_scene('name = "x"\n[rve]\npackings = ["p.csv", "/abs/q.csv", "p.csv"]\n', "/some/dir/x.toml")
    assert sc["rve"]["packings"] == ["/some/dir/p.csv", "/abs/q.csv"] and sc["rve"]["seeds"] == []
    both = parse_scene('name = "x"\n[rve]\nseeds = [3]\npackings = ["p.csv"]\n', "/some/dir/x.toml")
    assert both["rve"]["seeds"] == [3] and both["rve"]["packings"] == ["/some/dir/p.csv"]
    assert parse_scene('name = "x"\n[rve]\n', "x.toml")["rve"]["seeds"] == [0, 1, 2, 3, 4]
    over = override(parse_scene('name = "x"\n[rve]\n', "/some/dir/x.toml"), ['rve.packings=["mine.csv"]'])
    assert over["rve"]["packings"] == [os.path.abspath("mine.csv")] and over["rve"]["seeds"] == []


def test_scene_file_encoding(tmp_path):
    """A byte-order mark (some Windows editors write one) is dropped; a file that is not
    UTF-8 is a SceneError naming the file and the line (both exited 1 before)."""
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b'\xef\xbb\xbfname = "bom"\n[table]\nsource = "shipped"\n')
    assert load_scene(bom).name == "bom"
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'name = "x"\ndescription = "380 \xb0C"\n')
    with pytest.raises(SceneError, match=r"latin\.toml: the scene file is not UTF-8 text \(byte 0xb0 on line 2\)"):
        load_scene(latin)


# --- the command line: exit codes and one-line errors ------------------------------------------

def test_cli_errors_are_one_line_and_leave_nothing_behind(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[rve]\nsedes = [1]\n')
    out = tmp_path / "out"
    for args, needle in (([ "run", str(bad), "--out", str(out)], "unknown key 'sedes'"),
                         (["run", str(tmp_path / "missing.toml"), "--out", str(out)], "no such scene file"),
                         (["run", "nonesuch", "--out", str(out)], "neither a scene file nor a built-in"),
                         (["show", str(tmp_path / "no.h5")], "does not exist")):
        p = _run(args)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("cfpeek: error: ") and needle in lines[0], p.stderr
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5")
    table_scene = tmp_path / "t.toml"
    table_scene.write_text(f'name = "t"\n[table]\nsource = "{junk}"\n[process]\nwidths = [6.35e-3]\n')
    p = _run(["run", str(table_scene), "--out", str(out)])
    assert p.returncode == 2 and "is not a readable rheology table" in p.stderr and len(p.stderr.splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())  # nothing half-written
    assert _run(["check", "default"]).returncode == 0 and "ok" in _run(["check", "default"]).stdout
    assert "default" in _run(["scenes"]).stdout and "[rve]" in _run(["scene", "default"]).stdout
    for cmd in (["--help"], ["run", "--help"], ["show", "--help"], ["scenes", "--help"], ["law", "--help"]):
        assert _run(cmd).returncode == 0


# --- leave out what a scene does not need ---------------------------------------------------

_PROBE = ("import sys, json; from macro.pipeline import run_scene; r = run_scene(sys.argv[1], sys.argv[2], "
          "cache_dir=sys.argv[3], progress=False); "
          "print(json.dumps({'mods': sorted(m for m in ('dolfinx', 'gmsh', 'petsc4py', 'micro.fe', "
          "'micro.mesh', 'micro.fibre_flow', 'micro.rve', 'micro.two_fibre') if m in sys.modules), "
          "'computed': r.computed}, default=str))")


def _probe(scene, out, cache):
    p = run_cmd([sys.executable, "-c", _PROBE, str(scene), str(out), str(cache)])
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_macro_only_scene_imports_no_fe_and_builds_no_mesh(tmp_path):
    r = _probe("macro-only", tmp_path / "out", tmp_path / "cache")
    assert r["mods"] == []
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Rheology table" in report and "The tape under the roller" in report
    assert (tmp_path / "out" / "window.png").stat().st_size > 20_000 and not (tmp_path / "cache").exists()


def test_no_polymer_scene_builds_no_mesh_and_gives_friction_only(tmp_path):
    r = _probe("no-polymer", tmp_path / "out", tmp_path / "cache")
    assert not {"gmsh", "dolfinx", "micro.fe", "micro.fibre_flow"} & set(r["mods"])  # gmsh meshes; none imported
    from micro.two_fibre import TwoFibreResult

    res = TwoFibreResult.load(tmp_path / "out" / "two_fibre_friction.h5")
    np.testing.assert_allclose(res.eta * res.gamma_dot, 1754.386, rtol=1e-5)  # μ_f F_N / A


def test_linear_melt_needs_no_newton_and_no_springs_no_friction_solve(tmp_path, monkeypatch):
    """A Newtonian (or linear Maxwell) melt is one factorisation, never Newton; an RVE
    without springs never calls the friction solvers."""
    import micro.fibre_flow
    import micro.rve_balance
    from macro.pipeline import run_scene

    def refuse(*a, **k):
        raise AssertionError("called although the scene does not need it")

    monkeypatch.setattr(micro.fibre_flow.FibreFlowSolver, "_newton", refuse)
    monkeypatch.setattr(micro.rve_balance, "solve_threshold_springs", refuse)  # the RVE's stick/slip lives there
    monkeypatch.setattr(micro.rve_balance, "solve_threshold_springs_floating", refuse)
    sc = parse_scene('name = "lin"\n[melt]\nlaw = "newtonian"\neta = 421.0\n[two_fibre]\nmesh = "coarse"\n'
                     'rates = [0.01, 100.0]\nvariants = ["friction"]\n[rve]\nmesh = "coarse"\nseeds = [0]\n'
                     'rates = [0.01, 100.0]\nsprings = false\n')
    res = run_scene(sc, tmp_path / "out", cache_dir=tmp_path / "cache", progress=False, report=False)
    r = res.rve[0]
    np.testing.assert_allclose(r.tau_fric, 0.0)
    np.testing.assert_allclose(r.eta_RVE[1] / r.eta_RVE[0], 1, rtol=1e-6)  # a Newtonian melt: η_RVE ∝ rate⁰
    assert res.two_fibre["friction"].eta[0] > 0


def test_rates_already_computed_are_not_computed_again(tmp_path):
    from macro.pipeline import run_scene

    sc = parse_scene(SMALL_RVE + '[two_fibre]\nmesh = "coarse"\nrates = [0.01, 100.0]\nvariants = ["friction"]\n')
    cache = tmp_path / "cache"
    first = run_scene(sc, tmp_path / "a", cache_dir=cache, progress=False)
    assert first.computed["rve"]["rates_computed"] == {0: 3, 1: 3}
    assert first.computed["two_fibre"]["friction"]["rates_computed"] == 2
    again = run_scene(sc, tmp_path / "b", cache_dir=cache, progress=False)
    assert again.computed["rve"]["loaded"] == [0, 1] and again.computed["rve"]["rates_computed"] == {0: 0, 1: 0}
    assert again.computed["two_fibre"]["friction"]["rates_computed"] == 0
    np.testing.assert_array_equal(again.table.eta_RVE, first.table.eta_RVE)
    more = run_scene(override(sc, ["rve.rates=[0.01, 1.0, 4.0, 100.0]", "two_fibre.rates=[0.01, 1.0, 100.0]"]),
                     tmp_path / "c", cache_dir=cache, progress=False)
    assert more.computed["rve"]["rates_computed"] == {0: 1, 1: 1}
    assert more.computed["two_fibre"]["friction"]["rates_computed"] == 1
    report = (tmp_path / "b" / "report.md").read_text()
    assert "from the cache" in report and "loaded whole from the cache [0, 1]" in report


# --- every built-in scene runs (coarse) ----------------------------------------------------------

def test_paper_scene_runs_at_coarse_size(tmp_path):
    out = tmp_path / "paper"
    p = _run(["run", "paper", "--out", str(out), "--cache", str(tmp_path / "cache"), "--no-progress", "--quiet",
              "--set", "rve.mesh=coarse", "--set", "rve.seeds=[0]", "--set", "rve.rates=[1.0, 10.0, 100.0]",
              "--set", "two_fibre.mesh=coarse", "--set", "two_fibre.rates=[0.01, 100.0]",
              "--set", "process.speeds={from = 0.01, to = 1.0, n = 3}",
              "--set", "process.pressures={from = 1e5, to = 1e6, n = 3}"])
    assert p.returncode == 0, p.stderr
    for f in ("report.md", "table.h5", "rve_seed0.h5", "two_fibre_transient.h5", "window.png", "rve.png"):
        assert (out / f).is_file(), f
    from micro.table import RheologyTable

    assert RheologyTable.load(out / "table.h5").gamma_dot.size == 3


@pytest.mark.mpi
def test_mpi_run_splits_the_sweep_and_writes_the_serial_table(tmp_path, mpiexec):
    scene = tmp_path / "s.toml"
    scene.write_text(SMALL_RVE)
    run_cmds(CFPEEK + ["--quiet", "run", str(scene), "--out", str(tmp_path / "serial"), "--cache",
                       str(tmp_path / "c1"), "--no-progress"],
             [mpiexec, "-n", "2"] + CFPEEK + ["--quiet", "run", str(scene), "--out", str(tmp_path / "mpi"), "--cache",
                                              str(tmp_path / "c2"), "--no-progress"])
    from micro.table import RheologyTable

    a, b = RheologyTable.load(tmp_path / "serial" / "table.h5"), RheologyTable.load(tmp_path / "mpi" / "table.h5")
    for k in a.ARRAYS:
        np.testing.assert_allclose(getattr(b, k), getattr(a, k), rtol=1e-9, err_msg=k)
    assert "MPI ranks: 2" in (tmp_path / "mpi" / "report.md").read_text()



def test_default_scene_runs_and_a_second_run_computes_nothing(tmp_path):
    """What `make run` runs: the report, the table, the plots and the ParaView fields; run
    again with the same cache, no micro rate is computed twice."""
    out, cache = tmp_path / "default", tmp_path / "cache"
    p = _run(["run", "default", "--out", str(out), "--cache", str(cache), "--no-progress"])
    assert p.returncode == 0, p.stderr
    report = (out / "report.md").read_text()
    for section in ("## Two-fibre model", "## Rheology table", "## The tape under the roller",
                    "## FE cross-section", "Known error: Mesh preset `coarse`"):
        assert section in report, section
    for f in ("table.h5", "rve.png", "two_fibre.png", "window.png", "pass.png", "fe_pass.h5"):
        assert (out / f).stat().st_size > 0, f
    assert len(list((out / "fields").glob("*.xdmf"))) >= 8
    again = _run(["run", "default", "--out", str(tmp_path / "again"), "--cache", str(cache), "--no-progress"])
    assert again.returncode == 0, again.stderr
    rep = (tmp_path / "again" / "report.md").read_text()
    assert "loaded whole from the cache [0, 1, 2, 3, 4]" in rep and "7 rates computed" not in rep


def test_two_fibre_stage_runs_the_moving_path_variant_with_its_own_cache(tmp_path):
    from macro.pipeline import _melt_law, _two_fibre

    sc = parse_scene('name = "mp"\n[two_fibre]\nmesh = "coarse"\nrates = [100.0]\n'
                     'variants = ["transient", "moving-path"]\nn_steps = 3\n')
    out, info = _two_fibre(sc, _melt_law(sc)[0], tmp_path, None, False)
    assert info["moving-path"]["cache"] != info["transient"]["cache"]
    assert out["moving-path"].provenance["path"] == "moving" and out["transient"].provenance["path"] == "aligned"
    assert out["moving-path"].F_y_FM[0] < -0.1 * out["moving-path"].F_x_FM[0]  # the moving path's suction
    assert abs(out["transient"].F_y_FM[0]) < 1e-4 * out["transient"].F_x_FM[0]  # none on the aligned path
    again, info2 = _two_fibre(sc, _melt_law(sc)[0], tmp_path, None, False)
    assert info2["moving-path"]["rates_cached"] == 1 and info2["moving-path"]["rates_computed"] == 0
    np.testing.assert_array_equal(again["moving-path"].F_y_FM, out["moving-path"].F_y_FM)


def test_log_spaced_ranges_end_exactly_at_their_limits():
    """A {from, to, n} range ends at ``to`` bit for bit (10**log10(x) is not x): a force
    range meant to stop at max_force must not pass it."""
    from macro.scene import expand_rates

    for lo, hi, n in ((1000.0, 20000.0, 7), (1e-3, 1e3, 13), (0.3, 0.7, 2)):
        r = expand_rates({"from": lo, "to": hi, "n": n})
        assert r[0] == lo and r[-1] == hi and r.size == n
        assert np.all(np.diff(r) > 0.0)
        assert np.allclose(r, np.logspace(np.log10(lo), np.log10(hi), n), rtol=1e-14, atol=0.0)


@pytest.mark.mpi
def test_macro_only_scene_under_mpiexec_runs_once_on_rank0(tmp_path, mpiexec):
    """A plain-numpy scene launched by mpiexec knows it is one of several ranks: rank 0
    computes and writes (the report says 2 ranks), the others wait, and the window is
    the serial one."""
    import h5py

    base = CFPEEK + ["--quiet", "run", "macro-only", "--no-progress"]
    run_cmds(base + ["--out", str(tmp_path / "serial"), "--cache", str(tmp_path / "c1")],
             [mpiexec, "-n", "2"] + base + ["--out", str(tmp_path / "mpi"), "--cache", str(tmp_path / "c2")])
    assert "MPI ranks: 2" in (tmp_path / "mpi" / "report.md").read_text()
    assert sorted(p.name for p in (tmp_path / "mpi").iterdir()) == sorted(p.name for p in (tmp_path / "serial").iterdir())
    with h5py.File(tmp_path / "serial" / "window_table.h5") as a, h5py.File(tmp_path / "mpi" / "window_table.h5") as b:
        for k in ("thickness_reduction", "D_ic", "required_pressure"):
            np.testing.assert_array_equal(b[k][()], a[k][()], err_msg=k)


def test_the_objective_melt_is_a_scene_law_for_the_two_fibre_model_only(tmp_path):
    """[melt] law = "objective": the shipped modes upper-convected, or the linear modes
    fitted to a CSV made upper-convected; refused with an [rve] section (the RVE does not
    carry the networks), by name."""
    from macro.pipeline import _melt_law
    from micro.calibration import peek_380C
    from micro.objective_melt import ObjectiveMaxwell

    sc = parse_scene('name = "o"\n[melt]\nlaw = "objective"\n[two_fibre]\nvariants = ["moving-path"]\n', "o.toml")
    law, info = _melt_law(sc)
    assert isinstance(law, ObjectiveMaxwell) and law.G == peek_380C("maxwell").G and info["law"] == "objective"
    csv = tmp_path / "m.csv"
    csv.write_text("shear_rate_1_per_s,viscosity_Pa_s\n" + "".join(
        f"{g},{420.0 / (1.0 + (g / 300.0) ** 0.6)}\n" for g in (0.1, 1.0, 10.0, 100.0, 1000.0, 3000.0)))
    sc = parse_scene(f'name = "o"\n[melt]\nlaw = "objective"\ndata = "{csv}"\n[two_fibre]\n', "o.toml")
    law, info = _melt_law(sc)
    assert isinstance(law, ObjectiveMaxwell) and info["fitted_to"] == str(csv) and "made upper-convected" in info["fit"]
    with pytest.raises(SceneError, match=r"\[rve\] does not carry the objective melt"):
        parse_scene('name = "o"\n[melt]\nlaw = "objective"\n[rve]\nseeds = [0]\n', "o.toml")
