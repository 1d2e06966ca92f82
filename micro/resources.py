"""Sizes that cannot fit: counts checked before anything is allocated.

A function whose arrays grow with a count that the user sets (output steps, the points
of a process window) estimates the bytes those arrays need before it allocates them and
calls :func:`check_memory`. A request that needs more than the memory available is
refused at once with an :class:`~micro.errors.InputError` that names the parameter, its
value and the GB needed, instead of running until the system kills the process. The
estimate counts the arrays that grow with the count (8 bytes a float), so it is a lower
bound of what the run needs: a refusal is certain, an acceptance is not a guarantee.

The memory available is the least of: the system's available memory (``MemAvailable``
of ``/proc/meminfo``, else ``os.sysconf('SC_AVPHYS_PAGES')`` pages), what the process's
control group still allows (cgroup v2 ``memory.max`` − ``memory.current``, or v1
``memory.limit_in_bytes`` − ``memory.usage_in_bytes``), and what its address-space
limit still allows (``RLIMIT_AS``, e.g. ``ulimit -v``, less the current size). When
none of them can be read, nothing is refused. :func:`check_memory` reuses a reading for
a second (``_FRESH_S``), so that loops that check every pass do not read it every pass.

Importing this module is light (standard library only).
"""

from __future__ import annotations

import math
import os
import time

from .errors import InputError

__all__ = ["available_memory", "check_memory", "GB"]

GB = 1e9  # bytes in the GB the messages quote

_MEMINFO = "/proc/meminfo"
_CGROUP_V2 = ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current")
_CGROUP_V1 = ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes")
_STATM = "/proc/self/statm"
_UNLIMITED = 2**60  # a cgroup limit at or above this is "no limit" (v1 writes 2^63 − page)


def _read(path) -> str | None:
    try:
        with open(path) as fh:
            return fh.read()
    except OSError:
        return None


def _system_available() -> int | None:
    text = _read(_MEMINFO)
    if text:
        for line in text.splitlines():
            if line.startswith("MemAvailable:"):
                parts = line.split()
                try:
                    return int(parts[1]) * (1024 if len(parts) < 3 or parts[2].lower() == "kb" else 1)
                except (IndexError, ValueError):
                    break
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def _cgroup_available() -> int | None:
    for limit_path, usage_path in (_CGROUP_V2, _CGROUP_V1):
        limit, usage = _read(limit_path), _read(usage_path)
        if limit is None or usage is None:
            continue
        limit = limit.strip()
        if limit == "max":
            return None
        try:
            lim, use = int(limit), int(usage.strip())
        except ValueError:
            continue
        return None if lim >= _UNLIMITED else max(lim - use, 0)
    return None


def _address_space_available() -> int | None:
    try:
        import resource
    except ImportError:  # not on this platform
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    statm = _read(_STATM)
    try:
        size = int(statm.split()[0]) * int(os.sysconf("SC_PAGE_SIZE")) if statm else 0
    except (ValueError, OSError, AttributeError):
        size = 0
    return max(soft - size, 0)


def available_memory() -> int | None:
    """The bytes this process can still allocate, or None if that cannot be told (see
    the module docstring for the sources and the order)."""
    found = [v for v in (_system_available(), _cgroup_available(), _address_space_available()) if v is not None]
    return min(found) if found else None


_FRESH_S = 1.0  # s: check_memory reuses a reading this recent (a window's passes each check)
_reading = [None, None, -math.inf]  # the function read, its value, when (time.monotonic)


def _available_recent() -> int | None:
    """:func:`available_memory`, read again when the last reading is older than
    ``_FRESH_S`` (a reading opens several files under /proc and /sys, and a process
    window checks twice a pass)."""
    now = time.monotonic()
    if _reading[0] is not available_memory or now - _reading[2] > _FRESH_S:
        _reading[:] = [available_memory, available_memory(), now]
    return _reading[1]


def _gb(n: float) -> str:
    g = n / GB
    return f"{g:.3g}" if g < 1000 else f"{g:,.0f}"


def check_memory(what: str, n_bytes: float, *, comm=None, error: type[InputError] = InputError) -> None:
    """Refuse a request that needs ``n_bytes`` (the arrays that grow with its size)
    when more than the memory available: an :class:`~micro.errors.InputError`
    ``"{what} needs about N GB of memory, more than the M GB available"``. ``what``
    names the parameter and its value (e.g. ``"n_steps = 1000000000 output steps (the
    thin-film squeeze history)"``).

    With an MPI ``comm`` every rank of it is taken to hold the arrays on one machine
    (``n_bytes`` × its size is compared with rank 0's memory) and the verdict is rank
    0's, told to every rank, so that all of them raise or none does. ``error``: the
    InputError subclass to raise (a module's own, e.g. ``LawError``)."""
    n_bytes = float(n_bytes)
    size = comm.size if comm is not None else 1
    need = n_bytes * size
    message = None
    if comm is None or comm.rank == 0:
        avail = _available_recent()
        if not math.isfinite(need) or (avail is not None and need > avail):
            where = f" ({size} MPI ranks, each holding them)" if size > 1 else ""
            have = f"the {_gb(avail)} GB available" if avail is not None else "any machine has"
            message = f"{what} needs about {_gb(need)} GB of memory{where}, more than {have}: ask for fewer"
    if comm is not None and size > 1:
        message = comm.bcast(message, root=0)
    if message is not None:
        raise error(message)
