"""Provenance of a result: library and FE-stack versions, ranks, time, command."""

from __future__ import annotations

import datetime as _dt
import platform
import sys

__all__ = ["provenance"]


def provenance(comm=None, **extra) -> dict:
    """Plain-data provenance: versions, MPI ranks, UTC time, command line, ``extra``."""
    from . import __version__

    out = {
        "cfpeek": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
    }
    fe = sys.modules.get("micro._dolfinx")  # report the FE stack only if this run used it
    if fe is not None:
        out.update(fe.versions())
    out["mpi_ranks"] = comm.size if comm is not None else 1
    out.update(extra)
    return out
