"""Progress bars for sweeps and time stepping (tqdm), shown on rank 0 of a terminal only.

Every loop of the library that can take seconds goes through :func:`progress` (an
iterable) or :func:`progress_bar` (a bar updated by hand, for searches whose steps are
not a sequence). A bar:

* is drawn only on MPI rank 0 of ``comm``, only when its stream (stderr) is a
  terminal, and only once the loop has run for ``delay`` seconds (``DELAY``, 1 s): a
  loop that ends sooner draws nothing, so nested loops show a bar only where a stage is
  slow;
* while it is drawn, log records that go to the console (a ``StreamHandler`` on stdout
  or stderr) are written above it (``tqdm.contrib.logging.logging_redirect_tqdm``)
  instead of through it; the handlers are put back when the loop ends or is left;
* when it is not drawn (a file or a pipe, another rank, ``enable=False``), nothing is
  written and the logging handlers are not touched.

Importing this module is light: tqdm only.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager

from tqdm.auto import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

__all__ = ["progress", "progress_bar", "DELAY"]

DELAY = 1.0  # s: a bar appears once its loop has run this long


def _bar(iterable, *, desc, comm, enable, total, file, delay, unit):
    rank = comm.rank if comm is not None else 0
    disable = (not enable) or rank != 0 or None  # None: tqdm disables itself off a TTY
    return tqdm(iterable, desc=desc, disable=disable, total=total, leave=False, dynamic_ncols=True,
                file=sys.stderr if file is None else file, delay=DELAY if delay is None else delay, unit=unit)


def progress(iterable, *, desc: str = "", comm=None, enable: bool = True, total: int | None = None, file=None,
             delay: float | None = None, unit: str = "it"):
    """``iterable`` with a progress bar on MPI rank 0 of ``comm`` when ``file``
    (default stderr) is a terminal, drawn after ``delay`` seconds (default
    :data:`DELAY`); console log records are written above the bar while it runs.
    ``total``: the number of items, if ``iterable`` has no length."""
    bar = _bar(iterable, desc=desc, comm=comm, enable=enable, total=total, file=file, delay=delay, unit=unit)
    if bar.disable:
        return bar  # iterates the iterable as it is; the logging handlers are left alone
    return _redirected(bar)


def _redirected(bar):
    with logging_redirect_tqdm(tqdm_class=tqdm), bar:
        yield from bar


@contextmanager
def progress_bar(total: float | None, *, desc: str = "", comm=None, enable: bool = True, file=None,
                 delay: float | None = None, unit: str = "it"):
    """A bar to ``update(n)`` by hand for the duration of a ``with`` block (e.g. the
    evaluations of a bisection), under the same rules as :func:`progress`."""
    bar = _bar(None, desc=desc, comm=comm, enable=enable, total=total, file=file, delay=delay, unit=unit)
    if bar.disable:
        with bar:
            yield bar
        return
    with logging_redirect_tqdm(tqdm_class=tqdm), bar:
        yield bar
