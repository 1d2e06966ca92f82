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
