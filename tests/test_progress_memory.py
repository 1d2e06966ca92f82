"""Progress bars (micro.progress) and the refusal of sizes that cannot fit in memory
(micro.resources), in the library's slow stages."""

import io
import logging
import sys
import tracemalloc
from contextlib import contextmanager

import numpy as np
import pytest

from macro.intimate_contact import CONTACT_STEP_BYTES, RectangularSurface, critical_speed, intimate_contact
from macro.laws import LawError, Newtonian
from macro.process_window import POINT_BYTES, process_window, required_pressure, window_bytes
from macro.roller import CompliantRoller, Tape, roller_pass
from macro.thin_film import STEP_BYTES, FlowCurve, squeeze_under_gap, squeeze_under_load, squeeze_under_pressure
from micro import checks
from micro import progress as progress_mod
from micro import resources
from micro.errors import InputError
from micro.progress import progress, progress_bar

H, W = 0.14e-3, 6.35e-3 / 2
LAW = Newtonian(400.0)
SURF = RectangularSurface(a0=5e-6, b0=20e-6, w0=20e-6)


class _TTY(io.StringIO):
    """A stream that says it is a terminal (what tqdm draws on)."""

    def isatty(self):
        return True


class _Rank:
    def __init__(self, rank):
        self.rank = rank


@contextmanager
def _terminal(monkeypatch):
    """stderr replaced by a fake terminal with a logging handler on it, bars drawn at
    once (no delay); yields the terminal. Entered inside the test itself: pytest puts
    its own capture back on sys.stderr between a fixture's setup and the test."""
    tty = _TTY()
    monkeypatch.setattr(sys, "stderr", tty)
    monkeypatch.setattr(progress_mod, "DELAY", 0.0)
    root = logging.getLogger()
    handler = logging.StreamHandler(tty)
    handler.setFormatter(logging.Formatter("LOG %(message)s"))
    old_level = root.level
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    try:
        yield tty
    finally:
        root.removeHandler(handler)
        root.setLevel(old_level)
        monkeypatch.undo()


# --- the progress helper ----------------------------------------------------------------------

def test_bar_on_a_terminal_redirects_the_log_while_it_runs(monkeypatch):
    """On a terminal the bar is drawn, and a log line written during the loop goes
    through tqdm (above the bar) rather than through the bar; the console handler is
    back once the loop ends, or is left early."""
    with _terminal(monkeypatch) as console:
        root = logging.getLogger()
        mine = [h for h in root.handlers if type(h) is logging.StreamHandler and h.stream is console]
        assert len(mine) == 1

        def redirected():  # the console handler swapped for tqdm's, on the same stream
            kinds = [(type(h).__name__, h.stream is console) for h in root.handlers if hasattr(h, "stream")]
            return mine[0] not in root.handlers and ("_TqdmLoggingHandler", True) in kinds

        during = []
        for i in progress(range(3), desc="demo stage"):
            during.append(redirected())
            logging.getLogger("cfpeek.test").info("step %d", i)
        assert during == [True] * 3
        assert not redirected() and mine[0] in root.handlers
        out = console.getvalue()
        assert "demo stage:" in out  # drawn
        # each log line is whole, on its own line (not spliced into a bar)
        lines = [seg for seg in out.replace("\r", "\n").split("\n") if "LOG" in seg]
        assert lines == ["LOG step 0", "LOG step 1", "LOG step 2"]
        for i in progress(range(10), desc="left early"):
            if i == 2:
                assert redirected()
                break
        assert not redirected() and mine[0] in root.handlers
        with progress_bar(4, desc="manual") as bar:
            bar.update(2)
            assert redirected()
        assert not redirected() and "manual:" in console.getvalue()


def test_no_bar_off_a_terminal_on_other_ranks_or_when_disabled(monkeypatch):
    with _terminal(monkeypatch) as console:
        root = logging.getLogger()
        before = list(root.handlers)
        pipe = io.StringIO()  # not a terminal
        assert list(progress(range(3), desc="to a file", file=pipe)) == [0, 1, 2]
        assert pipe.getvalue() == ""
        for kwargs in ({"comm": _Rank(1)}, {"enable": False}):
            seen = []
            for i in progress(range(3), desc="hidden", **kwargs):
                seen.append(list(root.handlers))
            assert seen == [before] * 3  # the logging handlers are left alone
            with progress_bar(3, desc="hidden", **kwargs) as bar:
                bar.update(3)
                assert list(root.handlers) == before
        assert "hidden" not in console.getvalue() and list(root.handlers) == before


def test_short_loops_draw_nothing(monkeypatch):
    """With the default delay a loop that ends within it draws no bar."""
    tty = _TTY()
    monkeypatch.setattr(sys, "stderr", tty)
    assert progress_mod.DELAY >= 0.5
    for _ in progress(range(100), desc="quick"):
        pass
    assert "quick" not in tty.getvalue()


@pytest.mark.parametrize("stage,run", [
    ("thin-film squeeze", lambda: squeeze_under_load(LAW, H, W, lambda t: 1e3, 1e-3, n_steps=3)),
    ("thin-film squeeze", lambda: squeeze_under_pressure(LAW, H, W, lambda t: 2e5, 1e-3, n_steps=3)),
    ("thin-film squeeze (gap)", lambda: squeeze_under_gap(LAW, lambda t: H * (1 - 0.1 * t), W, 1.0, n_steps=3)),
    ("intimate contact", lambda: intimate_contact(LAW, SURF, lambda t: 2e5, 1e-4, n_steps=3)),
    ("critical speed", lambda: critical_speed(LAW, SURF, lambda U: roller_pass(CompliantRoller(), Tape(), U),
                                              n_steps=3, rtol=0.5)),
    ("pressure for full contact at 0.1 m/s", lambda: required_pressure(LAW, Tape(), SURF, 0.1, n_steps=3, rtol=0.5)),
    ("process window", lambda: process_window(LAW, Tape(), [0.1, 1.0], [1e5, 2e5], surface=SURF, n_steps=3,
                                              find_required=True)),
])
def test_slow_stages_have_a_bar(monkeypatch, stage, run):
    """Every macro stage that can take seconds draws its bar on a terminal (drawn at
    once here: the delay is 0)."""
    with _terminal(monkeypatch) as console:
        run()
        assert f"{stage}:" in console.getvalue()


def test_micro_time_steps_have_a_bar_and_whole_counts(monkeypatch):
    """The transient loops of the two-fibre model and the RVE step through a bar (drawn
    here without solving anything); a float n_steps is refused, not truncated."""
    from micro.rve import RVEModel
    from micro.two_fibre import TwoFibreModel

    rve = RVEModel(analysis="transient", n_steps=3)
    tf = TwoFibreModel(analysis="transient", n_steps=3)
    with _terminal(monkeypatch) as console:
        assert list(rve._steps(3, 4.0)) == [0, 1, 2] and list(tf._steps(4.0)) == [0, 1, 2]
        assert "RVE steps at 4 1/s:" in console.getvalue() and "two-fibre steps at 4 1/s:" in console.getvalue()
    for make in (lambda n: RVEModel(analysis="transient", n_steps=n), lambda n: rve.run([1.0], n_steps=n),
                 lambda n: TwoFibreModel(analysis="transient", n_steps=n)):
        with pytest.raises(InputError, match="write it as the integer 1000000000"):
            make(1e9)
        with pytest.raises(ValueError, match="n_steps"):  # InputError is a ValueError, as before
            make(2.5)


def test_stages_take_progress_false(monkeypatch):
    with _terminal(monkeypatch) as console:
        squeeze_under_load(LAW, H, W, lambda t: 1e3, 1e-3, n_steps=3, progress=False)
        process_window(LAW, Tape(), [0.1], [1e5], surface=SURF, n_steps=3, find_required=True, progress=False)
        assert "%|" not in console.getvalue()  # no bar; the log line is there
        assert "LOG process window 1 x 1" in console.getvalue()


# --- sizes that cannot fit --------------------------------------------------------------------

def _refused_at_once(fn, *must):
    """fn() raises an InputError whose message holds ``must`` and "GB", in well under a
    second, having allocated next to nothing (the check comes before the arrays)."""
    tracemalloc.start()
    try:
        with pytest.raises(InputError) as err:
            fn()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20e6, peak  # refused before anything large is allocated
    msg = str(err.value)
    for m in (*must, "GB"):
        assert m in msg, msg
    return err.value


def test_huge_sizes_are_refused_at_once_with_the_memory_they_need():
    n = 10**12
    e = _refused_at_once(lambda: squeeze_under_load(LAW, H, W, lambda t: 1e3, 1.0, n_steps=n), f"n_steps = {n}")
    assert isinstance(e, LawError)  # the macro modules' own error, an InputError
    assert f"{(n + 1) * STEP_BYTES / 1e9:,.0f} GB" in str(e)
    _refused_at_once(lambda: squeeze_under_pressure(LAW, H, W, lambda t: 1e5, 1.0, n_steps=n), "n_steps")
    _refused_at_once(lambda: squeeze_under_gap(LAW, lambda t: H, W, 1.0, n_steps=n), "n_steps")
    _refused_at_once(lambda: intimate_contact(LAW, SURF, lambda t: 1e5, 1.0, n_steps=n), "n_steps", "contact")
    _refused_at_once(lambda: critical_speed(LAW, SURF, lambda U: roller_pass(CompliantRoller(), Tape(), U),
                                            n_steps=n), "n_steps")
    # a window of 10^12 points: 10^6 speeds × 10^6 pressures (the two axes are 16 MB)
    speeds, pressures = np.geomspace(0.01, 1.0, 10**6), np.geomspace(1e5, 7e5, 10**6)
    e = _refused_at_once(lambda: process_window(LAW, Tape(), speeds, pressures), "1000000000000 points")
    assert f"{window_bytes(10**12, 40, False) / 1e9:,.0f} GB" in str(e)


def test_a_float_count_is_refused_cleanly():
    with pytest.raises(LawError, match=r"n_steps must be a whole number.*write it as the integer 1000000000"):
        squeeze_under_load(LAW, H, W, lambda t: 1e3, 1.0, n_steps=1e9)
    with pytest.raises(LawError, match="n_steps"):
        process_window(LAW, Tape(), [0.1], [1e5], n_steps=2.5)
    for bad in (True, 0, -3, "10", None):
        with pytest.raises(InputError, match="n_steps"):
            checks.whole_number("n_steps", bad)
    assert checks.whole_number("n_steps", np.int64(7)) == 7


def test_check_memory_compares_with_what_is_available(monkeypatch):
    monkeypatch.setattr(resources, "available_memory", lambda: int(2e9))
    resources.check_memory("n = 1", 1.9e9)  # fits
    with pytest.raises(InputError, match=r"n = 2 needs about 2\.1 GB of memory, more than the 2 GB available"):
        resources.check_memory("n = 2", 2.1e9)

    class _Comm:  # two ranks on one machine: each holds the arrays; rank 0 decides for all
        size, rank = 2, 0

        def bcast(self, obj, root=0):
            return obj

    with pytest.raises(InputError, match=r"2\.4 GB .*2 MPI ranks"):
        resources.check_memory("n = 3", 1.2e9, comm=_Comm())
    monkeypatch.setattr(resources, "available_memory", lambda: None)
    resources.check_memory("n = 4", 1e30)  # unknown: nothing is refused


def test_available_memory_sources(monkeypatch, tmp_path):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:       24683536 kB\nMemFree:  100 kB\nMemAvailable:   2000000 kB\n")
    monkeypatch.setattr(resources, "_MEMINFO", str(meminfo))
    none = (str(tmp_path / "absent1"), str(tmp_path / "absent2"))
    monkeypatch.setattr(resources, "_CGROUP_V2", none)
    monkeypatch.setattr(resources, "_CGROUP_V1", none)
    monkeypatch.setattr(resources, "_address_space_available", lambda: None)
    assert resources.available_memory() == 2000000 * 1024
    # a control group that allows less: v2, then "max" (no limit), then v1 "unlimited"
    (tmp_path / "memory.max").write_text("1000000000\n")
    (tmp_path / "memory.current").write_text("400000000\n")
    monkeypatch.setattr(resources, "_CGROUP_V2", (str(tmp_path / "memory.max"), str(tmp_path / "memory.current")))
    assert resources.available_memory() == 600000000
    (tmp_path / "memory.max").write_text("max\n")
    assert resources.available_memory() == 2000000 * 1024
    (tmp_path / "limit").write_text(f"{2**63 - 4096}\n")
    (tmp_path / "usage").write_text("5\n")
    monkeypatch.setattr(resources, "_CGROUP_V2", none)
    monkeypatch.setattr(resources, "_CGROUP_V1", (str(tmp_path / "limit"), str(tmp_path / "usage")))
    assert resources.available_memory() == 2000000 * 1024
    # no /proc/meminfo: the sysconf pages; the real machine has some memory
    monkeypatch.setattr(resources, "_MEMINFO", str(tmp_path / "absent"))
    v = resources._system_available()
    assert v is None or v > 0


def _growth_per_step(run, n=1000):
    """Peak traced bytes per output step: the slope between n and 2n steps (warm)."""
    run(50)
    peaks = []
    for k in (n, 2 * n):
        tracemalloc.start()
        run(k)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    return (peaks[1] - peaks[0]) / n


def test_the_estimates_are_what_the_histories_hold():
    """The bytes a step that the checks count are what the histories take (the traced
    peak grows by that much per output step; the squeeze history as a list of Python
    tuples took several times more)."""
    curve = FlowCurve(LAW)
    quiet = {"curve": curve, "progress": False}
    for run in (lambda k: squeeze_under_pressure(LAW, H, W, lambda t: 2e5, 1e-3, n_steps=k, **quiet),
                lambda k: squeeze_under_gap(LAW, lambda t: H * (1 - 0.1 * t), W, 1.0, n_steps=k, **quiet)):
        assert _growth_per_step(run) == pytest.approx(STEP_BYTES, rel=0.05)
    # a contact that stays partial: its squeeze spans every output step
    partial = _growth_per_step(lambda k: intimate_contact(LAW, SURF, lambda t: 2e5, 1e-7, n_steps=k, **quiet))
    assert partial == pytest.approx(CONTACT_STEP_BYTES, rel=0.05)
    assert POINT_BYTES == 8 * 9 + 8 + 1


def test_a_window_that_cannot_fit_is_refused_before_the_micro_stages(tmp_path):
    """The default scene (micro sweeps first) with a window of 10¹² points: refused at
    once, naming the section and the GB, by `cfpeek check` and by the run, which
    computes nothing and leaves no output folder."""
    from macro import cli

    args = ["--set", "process.speeds={from = 0.01, to = 1.0, n = 1000000}",
            "--set", "process.pressures={from = 1e5, to = 7.5e5, n = 1000000}"]
    assert cli.main(["check", "default", *args]) == 2
    out = tmp_path / "out"
    assert cli.main(["run", "default", "--out", str(out), "--cache", str(tmp_path / "cache"), *args]) == 2
    assert not out.exists() and not (tmp_path / "cache" / "rve").exists()  # nothing computed
