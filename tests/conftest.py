import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def run_cmd(args, *, timeout=600, cwd=ROOT, env=None):
    """Run a command, return CompletedProcess; fail the test with its output on error."""
    e = dict(os.environ)
    e.setdefault("MPLBACKEND", "Agg")
    if env:
        e.update(env)
    p = subprocess.run(args, cwd=cwd, env=e, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        pytest.fail(f"{' '.join(map(str, args))} exited {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}")
    return p


def run_cmds(*commands, timeout=600, cwd=ROOT, env=None):
    """Run the commands side by side (a serial reference and its ``mpiexec -n 2`` twin:
    the three processes share the two cores instead of waiting for each other); their
    CompletedProcess, in order. A failure fails the test with that command's output."""
    jobs = [Job(c, timeout=timeout, cwd=cwd, env=env) for c in commands]
    try:
        return [j.result() for j in jobs]
    finally:
        for j in jobs:
            if j.proc.poll() is None:
                j.proc.kill()
                j.proc.communicate()


class Job:
    """A command started now and collected later (:meth:`result`), so a test can compute
    its serial reference in its own process meanwhile."""

    def __init__(self, command, *, timeout=600, cwd=ROOT, env=None):
        e = dict(os.environ)
        e.setdefault("MPLBACKEND", "Agg")
        if env:
            e.update(env)
        self.command, self.timeout = list(map(str, command)), timeout
        self.proc = subprocess.Popen(self.command, cwd=cwd, env=e, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)

    def result(self) -> subprocess.CompletedProcess:
        try:
            so, se = self.proc.communicate(timeout=self.timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.communicate()
        if self.proc.returncode != 0:
            pytest.fail(f"{' '.join(self.command)} exited {self.proc.returncode}\nstdout:\n{so}\nstderr:\n{se}")
        return subprocess.CompletedProcess(self.command, self.proc.returncode, so, se)

    def json(self):
        import json

        return json.loads(self.result().stdout.strip().splitlines()[-1])


def mpi_job(mpiexec: str, n: int, code: str, *args, timeout=300) -> Job:
    """:func:`mpi_json` started now; ``.json()`` collects it."""
    return Job([mpiexec, "-n", str(n), sys.executable, "-c", code, *map(str, args)], timeout=timeout)


def mpi_jsons(mpiexec: str, code: str, *args, ranks=(1, 2), timeout=300) -> dict:
    """:func:`mpi_json` on each number of ``ranks``, side by side (:func:`run_cmds)`:
    rank count → the JSON of its last line."""
    import json

    ps = run_cmds(*([mpiexec, "-n", str(n), sys.executable, "-c", code, *map(str, args)] for n in ranks), timeout=timeout)
    return {n: json.loads(p.stdout.strip().splitlines()[-1]) for n, p in zip(ranks, ps)}


def mpi_json(mpiexec: str, n: int, code: str, *args, timeout=300):
    """Run the Python ``code`` (with ``args`` in sys.argv) on ``n`` MPI ranks; the JSON of
    its last line of output."""
    import json

    p = run_cmd([mpiexec, "-n", str(n), sys.executable, "-c", code, *map(str, args)], cwd=ROOT, timeout=timeout)
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def mpiexec():
    exe = BIN / "mpiexec"
    if not exe.exists():
        import shutil

        found = shutil.which("mpiexec")
        if found is None:
            pytest.fail("mpiexec not found next to the interpreter nor on PATH")
        exe = Path(found)
    return str(exe)


def pytest_collection_modifyitems(config, items):
    """Every test that launches ``mpiexec`` (it asks for the fixture, directly or through
    another fixture) carries the ``mpi`` mark, so ``make test`` can run the others on
    parallel workers and these alone, with the cores to themselves: two ranks that share
    a core with a third process wait on each other."""
    for item in items:
        if "mpiexec" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.mpi)
