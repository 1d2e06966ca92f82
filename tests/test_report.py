"""The run report and its figures: a plot that fails (or F_s = 0, or no springs) loses
neither the results nor the report; the report normalises by the scene's own melt,
judges its numbers against the paper's bands with links to the docs, states its
assumptions and the tape width of each window, records the overrides and writes the
effective scene (which round-trips through load_scene), links the melt check, and
reads the RVE mesh errors from package data (not from bench/)."""

import json
import re
import shutil
import subprocess
import sys
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from macro.scene import builtin_scenes, load_scene, override, parse_scene

SMALL_PROCESS = """
[process]
widths = [6.35e-3]
speeds = {from = 0.01, to = 0.1, n = 2}
pressures = {from = 1e5, to = 3e5, n = 2}
n_steps = 10
"""

MACRO_ONLY = 'name = "small-macro"\n[table]\nsource = "shipped"\n' + SMALL_PROCESS

FS0_RVE = """
name = "fs0"
[melt]
law = "maxwell"
[rve]
mesh = "coarse"
seeds = [0]
rates = [0.01, 100.0]
[table]
source = "rve"
"""


# --- the RVE figure with no spring threshold, or no springs -----------------------------------

def _fake_rve(F_s=0.01, springs=True, n_rates=2, seed=0):
    """A small RVEResult made by hand (four fibres: one North, one South, two free), no FE."""
    from micro.rve import RVEResult

    rng = np.random.default_rng(seed)
    g = np.logspace(-2, 2, n_rates)
    nf = 4
    spring_fibres = [1, 2] if springs else []
    setup = {"seed": seed, "loading": "platens", "springs": springs, "F_s": F_s, "strain": 0.05,
             "cell": {"Lx_um": 20.0, "Ly_um": 20.0, "periodic": True, "n_fibres": nf, "volume_fraction": 0.2,
                      "fibres_um": [[5.0, 15.0, 5.0], [15.0, 12.0, 5.0], [5.0, 7.0, 5.0], [15.0, 3.0, 5.0]]},
             "north": [0], "south": [3], "spring_fibres": spring_fibres}
    moved = np.zeros((n_rates, nf), dtype=bool)
    if springs:
        moved[:, spring_fibres] = True if F_s == 0 else (g[:, None] > 1.0)
    tau = 1e4 * g
    tau_fric = np.zeros_like(tau) if (not springs or F_s == 0) else np.full_like(tau, 50.0)
    D = rng.normal(size=(n_rates, nf)) * g[:, None] * 1e-3
    return RVEResult(setup=setup, law={"kind": "maxwell"}, analysis="quasi-steady", gamma_dot=g, tau_RVE=tau,
                     tau_fric=tau_fric, eta_RVE=tau / g, R_f=tau_fric / tau, f_move=moved[:, spring_fibres].mean(1)
                     if springs else np.zeros(n_rates), n_sliding=moved.sum(1), pressure_stats=np.tile(
                         [0.5, 3.0, 0.5, 0.5, 3.0, 0.5], (n_rates, 1)), P_min=np.full(n_rates, 10.0),
                     banded=np.zeros(n_rates, dtype=bool), U=np.zeros((n_rates, nf, 2)),
                     displacement=np.zeros((n_rates, nf, 2)), sliding=np.zeros((n_rates, nf, 2), dtype=bool),
                     moved=moved, spring_force=np.zeros((n_rates, nf, 2)), D_p=D, D_s=-0.5 * D,
                     dP_req=F_s / 5.0 * 1e6 if springs else float("nan"), mesh={"triangles": 1})


@pytest.mark.parametrize("F_s, springs", [(0.0, True), (0.01, False)])
def test_rve_figure_draws_with_no_threshold_and_without_springs(tmp_path, F_s, springs):
    """F_s = 0 made the drag axis's symlog threshold 0 (ValueError: linthresh must be
    positive) and a run without spring fibres had no fibre to show (min() of nothing)."""
    from micro.plots import plot_rve

    out = plot_rve(_fake_rve(F_s=F_s, springs=springs), tmp_path / "rve.png", eta_melt=lambda g: 0 * g + 421.0,
                   melt_label="melt: test")
    assert [p.name for p in out] == ["rve.png", "rve_deformed.png"]
    assert all(p.stat().st_size > 10_000 for p in out)


# --- a plot that fails ------------------------------------------------------------------------------

def test_a_failing_plot_loses_neither_the_results_nor_the_report(tmp_path, monkeypatch):
    import macro.plots
    from macro.pipeline import run_scene

    def broken(*a, **k):
        raise ValueError("'linthresh' must be positive")

    monkeypatch.setattr(macro.plots, "plot_process_window", broken)
    res = run_scene(parse_scene(MACRO_ONLY), tmp_path / "out", cache_dir=tmp_path / "cache", progress=False)
    out = tmp_path / "out"
    assert res.figures_missing == {"window.png": "ValueError: 'linthresh' must be positive"}
    for f in ("window_table.h5", "window_newtonian.h5", "pass.png", "report.md", "effective_scene.toml"):
        assert (out / f).stat().st_size > 0, f
    assert not (out / "window.png").exists()
    report = (out / "report.md").read_text()
    assert "Figure `window.png` is missing: it could not be drawn (ValueError: 'linthresh' must be positive)" in report
    assert "![window](window.png)" not in report and "![pass](pass.png)" in report


def test_a_report_section_that_fails_leaves_the_rest(tmp_path, monkeypatch):
    import macro.report
    from macro.pipeline import run_scene

    def broken(res, missing):
        raise KeyError("no such number")

    monkeypatch.setattr(macro.report, "_process", broken)
    run_scene(parse_scene(MACRO_ONLY), tmp_path / "out", cache_dir=tmp_path / "cache", progress=False)
    report = (tmp_path / "out" / "report.md").read_text()
    assert "This section could not be written (KeyError: 'no such number')" in report
    assert "## Rheology table" in report and "## Files" in report


# --- the cheapest F_s = 0 run, end to end --------------------------------------------------------------

@pytest.fixture(scope="module")
def fs0_run(tmp_path_factory):
    """One coarse arrangement at two rates with F_s = 0 (valid in the schema), through
    the pipeline as `cfpeek run --set rve.F_s=0` runs it."""
    from macro.pipeline import run_scene

    base = tmp_path_factory.mktemp("fs0")
    scene = override(parse_scene(FS0_RVE), ["rve.F_s=0"])
    res = run_scene(scene, base / "out", cache_dir=base / "cache", progress=False)
    return res


def test_f_s_zero_runs_to_a_report_with_every_figure(fs0_run):
    out = fs0_run.out
    assert fs0_run.figures_missing == {}
    for f in ("rve_seed0.h5", "table.h5", "rve.png", "rve_deformed.png", "report.md", "effective_scene.toml"):
        assert (out / f).stat().st_size > 0, f
    report = (out / "report.md").read_text()
    assert "Overrides (`--set`): `rve.F_s=0`." in report
    assert "departs from the paper's set-up (F_s = 0.0" in report
    assert "![RVE](rve.png)" in report


def test_f_s_zero_results_are_valid_and_cached(fs0_run, tmp_path):
    """ΔP_req = F_s/(d_avg t) is 0 with F_s = 0: the run's own results load, and a
    second run takes the sweep from the cache (it was refused and recomputed)."""
    from macro.pipeline import run_scene
    from micro.rve import RVEResult

    assert RVEResult.load(fs0_run.out / "rve_seed0.h5").dP_req == 0.0
    again = run_scene(fs0_run.scene, tmp_path / "again", cache_dir=fs0_run.out.parent / "cache", progress=False,
                      report=False)
    assert again.computed["rve"]["loaded"] == [0] and again.computed["rve"]["computed"] == []


def test_effective_scene_of_a_run_reproduces_it(fs0_run):
    again = load_scene(fs0_run.out / "effective_scene.toml")
    assert again.data == fs0_run.scene.data
    assert again.data["rve"]["F_s"] == 0.0


# --- the effective scene and the overrides -----------------------------------------------------------------

def test_overrides_are_recorded_on_the_scene_in_order():
    sc = override(load_scene("default"), ["rve.seeds=[0]", " rve.mesh=coarse "])
    assert sc.overrides == ("rve.seeds=[0]", "rve.mesh=coarse")
    assert override(sc, [("rve.F_s", 0.0)]).overrides == ("rve.seeds=[0]", "rve.mesh=coarse", "rve.F_s=0.0")
    assert load_scene("default").overrides == ()


@pytest.mark.parametrize("name", sorted(builtin_scenes()))
def test_effective_scene_round_trips_through_load_scene(tmp_path, name):
    from macro.report import write_effective_scene

    sc = override(load_scene(name), ["process.speed=0.2"]) if load_scene(name).has("process") else load_scene(name)
    p = write_effective_scene(sc, tmp_path / "elsewhere")
    back = load_scene(p)
    assert back.data == sc.data and back.name == sc.name
    assert "process.speed=0.2" in p.read_text().splitlines()[0] or not sc.overrides


def test_effective_scene_makes_relative_paths_absolute(tmp_path, monkeypatch):
    """A scene whose melt data and table are given relative to it runs the same from
    the output folder's copy."""
    from macro.data import shipped_table
    from macro.report import write_effective_scene

    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "melt.csv").write_text("shear_rate_1_per_s,viscosity_Pa_s\n0.01,500\n1,490\n100,300\n")
    shutil.copy(shipped_table(), proj / "t.h5")
    (proj / "s.toml").write_text('name = "rel"\n[melt]\nlaw = "maxwell"\ndata = "melt.csv"\n'
                                 '[two_fibre]\npolymer = true\n[table]\nsource = "t.h5"\n')
    monkeypatch.chdir(tmp_path)
    sc = load_scene("proj/s.toml")
    p = write_effective_scene(sc, tmp_path / "out" / "deep")
    monkeypatch.chdir(tmp_path / "out")
    back = load_scene(p)
    assert back.data["melt"]["data"] == str((proj / "melt.csv").resolve())
    assert back.data["table"]["source"] == str((proj / "t.h5").resolve())
    assert Path(back.data["melt"]["data"]).is_file() and Path(back.data["table"]["source"]).is_file()


# --- the report: the melt it normalises by, the paper's bands, the assumptions, the widths --------------------

def _table_with_melt(law_params):
    from micro.table import RheologyTable

    g = np.array([0.01, 0.5, 4.0, 100.0])
    tau = np.array([2e3, 9e3, 4e4, 8e5])
    t = RheologyTable(gamma_dot=g, eta_runs=[tau / g], tau_runs=[tau], tau_fric_runs=[tau * [1, 0.96, 0.3, 0.013]],
                      R_f_runs=[[1, 0.96, 0.3, 0.013]], f_move_runs=[[0.3, 0.97, 1.0, 1.0]], seeds=[0])
    t.provenance = {"runs": [{"seed": 0, "law": law_params}]}
    return t


def test_report_normalises_by_the_scenes_own_melt(tmp_path):
    """It divided η_RVE by a hard-coded 421 Pa·s whatever the melt was."""
    from macro.pipeline import RunResult
    from macro.report import write_report
    from micro.melt import Newtonian

    sc = parse_scene('name = "newt"\n[melt]\nlaw = "newtonian"\neta = 1000.0\n[rve]\nmesh = "coarse"\n'
                     'seeds = [0]\n[table]\nsource = "rve"\n')
    t = _table_with_melt(Newtonian(1000.0).parameters())
    res = RunResult(scene=sc, out=tmp_path, melt={"law": "newtonian", "eta_Pa_s": 1000.0}, table=t,
                    computed={"table": "computed from [rve]"})
    report = write_report(res).read_text()
    assert "normalised by η₀ = 1000 Pa·s, the zero-shear viscosity of the scene's melt (Newtonian, η = 1000 Pa·s)" \
        in report
    assert f"| η_RVE/η₀ at 4 1/s | {t.eta_RVE[2] / 1000.0:.1f} |" in report
    assert "421 Pa·s" not in report


def test_report_normalises_a_table_from_a_file_by_the_melt_it_records(tmp_path):
    from macro.pipeline import RunResult
    from macro.report import write_report
    from micro.calibration import peek_380C

    sc = parse_scene('name = "file"\n[table]\nsource = "/nonexistent/t.h5"\n')
    law = peek_380C("maxwell")
    res = RunResult(scene=sc, out=tmp_path, table=_table_with_melt(law.parameters()), computed={"table": "t.h5"})
    report = write_report(res).read_text()
    assert f"η₀ = {law.eta0:.4g} Pa·s, the zero-shear viscosity of the table's melt, from its provenance (maxwell)" \
        in report


def _links(report: str):
    return re.findall(r"\]\(([^)\s]+\.md)(?:#([^)\s]*))?\)", report)


def _anchors(md: Path) -> set:
    """GitHub's heading anchors of a Markdown page."""
    out = set()
    for line in md.read_text().splitlines():
        m = re.match(r"#+\s+(.*)", line)
        if m:
            s = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            out.add(s)
    return out


@pytest.fixture(scope="module")
def macro_run(tmp_path_factory):
    """The shipped table through one small process window, with the melt check of
    `make run` placed beside the report."""
    from macro.pipeline import run_scene

    base = tmp_path_factory.mktemp("macro")
    out = base / "out"
    out.mkdir()
    summary = {"stage": "melt", "data": {"gamma_dot_1_per_s": [0.01, 1.0], "eta_Pa_s": [421.0, 419.0], "source": "x",
                                         "shipped": True, "label": "PEEK 380 °C data (reconstructed)"},
               "laws": {"maxwell": {"figures": {"plateau_Pa_s": 420.76, "newtonian_limit_1_per_s": 11.7,
                                                "extensional_plateau_Pa_s": 1683.0,
                                                "trouton_newtonian": [3.9999, 4.0]}}},
               "provenance": {"mpi_ranks": 1}}
    (out / "melt_summary.json").write_text(json.dumps(summary))
    (out / "peek_melt.png").write_bytes(b"\x89PNG")
    sc = override(parse_scene(MACRO_ONLY), ["process.pressure=150e3"])
    return run_scene(sc, out, cache_dir=base / "cache", progress=False)


def test_report_judges_against_the_paper_with_links_that_resolve(macro_run):
    report = (macro_run.out / "report.md").read_text()
    assert "| quantity | ours | paper | band | deviation | judged |" in report
    row = next(line for line in report.splitlines() if line.startswith("| τ_RVE at 100 1/s"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    tau = float(cells[1])
    assert cells[2] == "≈ 5·10⁵ Pa" and cells[3] == "4e+05 … 6.25e+05"
    assert cells[4] == f"{100 * (tau / 5e5 - 1):+.0f} %"
    assert cells[5].startswith("**outside** ([why: docs/rve.md](") and "#where-we-differ-from-the-paper-and-why" in row
    assert "| σ_y, 6.35 mm tape (kPa) |" in report and "Bands: the paper's wording made a number." in report
    links = _links(report)
    assert links
    for page, anchor in links:
        target = (macro_run.out / page).resolve()
        assert target.is_file(), page
        assert not anchor or anchor in _anchors(target), f"{page}#{anchor}"


def test_report_states_assumptions_widths_overrides_and_the_melt_check(macro_run):
    report = (macro_run.out / "report.md").read_text()
    assert "**Isothermal 380 °C**" in report
    assert "**The asperity surface is illustrative** (rectangular: a0 = 5 µm, b0 = 20 µm, w0 = 20 µm" in report
    assert "**The rigid roller is a stiff limit, not a machine**" in report and "(up to " in report
    assert "Least pressure for D_ic = 1 in one pass, window of the 6.35 mm tape" in report
    assert "Process window of the 6.35 mm tape:" in report
    assert "Overrides (`--set`): `process.pressure=150e3`." in report
    assert "[`effective_scene.toml`](effective_scene.toml)" in report
    assert "[`melt_summary.json`](melt_summary.json)" in report and "![melt check](peek_melt.png)" in report
    assert "| maxwell: η at 10⁻³ 1/s (Pa·s) | 420.8 | ≈ 421 Pa·s |" in report


# --- the melt plot's label ------------------------------------------------------------------------------------

def test_melt_plot_labels_the_data_by_where_they_come_from(tmp_path):
    """A user's data were labelled "PEEK 380 °C data (reconstructed)"."""
    import matplotlib

    from micro.calibration import peek_380C_data, read_viscosity_csv
    from micro.melt_report import data_label
    from micro.plots import plot_melt_checks

    csv = tmp_path / "my_melt.csv"
    csv.write_text("# my PEEK at 400 C\nshear_rate_1_per_s,viscosity_Pa_s\n0.01,300\n1,290\n100,200\n")
    assert data_label(peek_380C_data()) == "PEEK 380 °C data (reconstructed)"
    assert data_label(read_viscosity_csv(csv), csv) == "data: my_melt.csv"
    assert data_label(read_viscosity_csv(csv)) == "data: my PEEK at 400 C"
    cur = {"rate_1_per_s": [0.01, 1.0], "strain": [0.01, 1.0], "eta_exact_Pa_s": [300.0, 290.0],
           "eta_fe_Pa_s": [300.0, 290.0]}
    summary = {"data": {"gamma_dot_1_per_s": [0.01, 1.0, 100.0], "eta_Pa_s": [300.0, 290.0, 200.0],
                        "label": data_label(read_viscosity_csv(csv), csv)},
               "laws": {"cross": {"curves": {k: cur for k in ("shear_rate", "extension_rate", "shear_strain",
                                                              "extension_strain")}}}}
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        svg = plot_melt_checks(summary, tmp_path / "melt.svg").read_text()
    assert "data: my_melt.csv" in svg and "reconstructed" not in svg


def test_melt_check_on_a_users_file_records_and_draws_its_label(tmp_path):
    from micro.melt_report import run_melt_checks

    csv = tmp_path / "my_melt.csv"
    csv.write_text("shear_rate_1_per_s,viscosity_Pa_s\n0.001,300\n0.01,300\n0.1,299\n1,290\n10,250\n100,150\n")
    s = run_melt_checks(tmp_path / "out", laws=("cross",), data=csv, rates=[0.01, 1.0], strains=[0.01, 1.0],
                        show_progress=False)
    assert s["data"]["label"] == "data: my_melt.csv" and s["data"]["shipped"] is False
    assert s["data"]["file"] == str(csv)
    assert json.loads((tmp_path / "out" / "melt_summary.json").read_text())["data"]["label"] == "data: my_melt.csv"
    assert (tmp_path / "out" / "peek_melt.png").stat().st_size > 10_000


# --- the mesh errors come from package data ---------------------------------------------------------------------

def test_mesh_errors_are_package_data_declared_in_pyproject():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["macro.data"]
    assert any(fnmatch("rve_mesh_errors.json", p) for p in patterns)
    assert (ROOT / "macro" / "data" / "rve_mesh_errors.json").is_file()


def test_shipped_mesh_errors_are_what_the_benchmark_writes(tmp_path):
    """bench/rve_convergence.py writes the package-data file; converting the kept
    benchmark result gives the shipped file exactly."""
    out = tmp_path / "errors.json"
    p = subprocess.run([sys.executable, "bench/rve_convergence.py", "--package-data-only", "--package-data", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    shipped = json.loads((ROOT / "macro" / "data" / "rve_mesh_errors.json").read_text())
    assert json.loads(out.read_text()) == shipped
    bench = json.loads((ROOT / "bench" / "results" / "rve_convergence.json").read_text())
    coarse = next(lev for lev in shipped["levels"] if lev["level"] == "coarse")
    assert coarse["eta_rel_error"] == next(lev for lev in bench["levels"] if lev["level"] == "coarse")["eta_rel_error"]


def test_report_reads_the_mesh_errors_without_bench(tmp_path):
    """The packages alone, away from the repository (as a non-editable install has
    them): the known error still comes out, from the package data."""
    for pkg in ("micro", "macro"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    code = ("import macro.report as r, pathlib, sys; "
            "assert pathlib.Path(r.__file__).resolve().is_relative_to(pathlib.Path.cwd().resolve()), r.__file__; "
            "print(r._known_errors('coarse')[0]); print(r._known_errors('paper')[0])")
    p = subprocess.run([sys.executable, "-P", "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr
    coarse, paper = p.stdout.splitlines()
    shipped = json.loads((ROOT / "macro" / "data" / "rve_mesh_errors.json").read_text())
    err = next(lev for lev in shipped["levels"] if lev["level"] == "coarse")["eta_rel_error"]
    assert coarse.startswith("Mesh preset `coarse`: η_RVE error against the finest rung (`paper`) "
                             + " / ".join(f"{100 * e:.2f} %" for e in err))
    assert paper.startswith("Mesh preset `paper` is the finest rung") and "bench/results" not in coarse + paper
    assert not (tmp_path / "bench").exists()


def test_a_bound_of_the_paper_is_judged_as_a_bound(tmp_path):
    """f_move ≤ 0.25 below 0.01 1/s: any value up to 0.25 is inside (0 included), above
    it is outside with the deviation from the bound."""
    from macro.paper_targets import PAPER
    from macro.paper_targets import judge as _judge

    t = PAPER["f_move"][0.001]
    assert _judge(t, 0.0, tmp_path)[-1] == "in band" and _judge(t, 0.25, tmp_path)[-1] == "in band"
    cells = _judge(t, 0.3, tmp_path)
    assert cells[-1].startswith("**outside**") and cells[2] == "+20 %"
