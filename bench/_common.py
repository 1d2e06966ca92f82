"""Shared by the benchmarks: peak memory, and the result line/file of CONVENTIONS.md."""

import json
import os
import resource
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from micro.io import write_json  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def peak_rss_mb() -> float:
    """Peak resident memory of this process, MB, or of a waited-for child if that was
    larger. Not their sum: a child forked late (a compiler started for DOLFINx's forms)
    reports the parent's pages it shares as its own, and the sum counted a 11 GB run as
    21.8 GB (``bench/rve_path.py --mesh paper``; ``/usr/bin/time`` said 11.1 GB)."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(own, kids) / 1024.0


def finish(name: str, figures: dict, *, rank: int = 0) -> dict:
    """Write bench/results/NAME.json and print it as the last line (rank 0 only)."""
    out = {"bench": name, **figures}
    if rank == 0:
        write_json(RESULTS / f"{name}.json", out)
        print(json.dumps(out, default=float))
    return out


def machine() -> dict:
    return {"cpus": os.cpu_count(), "python": sys.version.split()[0]}
