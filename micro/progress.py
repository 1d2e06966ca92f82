"""Progress bars for sweeps and time stepping (tqdm), shown on rank 0 of a terminal only."""

from __future__ import annotations

from tqdm.auto import tqdm

__all__ = ["progress"]


def progress(iterable, *, desc: str = "", comm=None, enable: bool = True, total: int | None = None):
    """Wrap ``iterable`` in a progress bar on MPI rank 0 when stderr is a terminal."""
    rank = comm.rank if comm is not None else 0
    disable = (not enable) or rank != 0 or None  # None: tqdm disables itself off a TTY
    return tqdm(iterable, desc=desc, disable=disable, total=total, leave=False, dynamic_ncols=True)
