"""The cached sweep over rates that every micro experiment runs through (the RVE's
arrangements, :func:`micro.rve.run_arrangements`; the two-fibre variants,
:func:`micro.two_fibre.run_variants`).

An experiment's results are indexed by the rate γ̇ (1/s, :mod:`micro.rates`), and each
rate is a run of its own, so a sweep is cached per *entry* (one arrangement, one variant)
in one file that holds the rates computed so far. For every entry :func:`run_sweep`

1. takes its key (:func:`entry_key`): a digest of every input but the rates and of the
   code that computes it (:func:`micro.provenance.code_digest`), so that a change of
   either is a new key;
2. reads its cache file (on rank 0, shared with every rank): a file that fails its
   checks (content digest, the result's own plausibility checks) is computed again with
   a warning, one made by other inputs or other code is computed again, never used;
3. computes the rates it lacks (:func:`~micro.rates.missing_rates`), in chunks, each
   merged into what it holds (:func:`~micro.rates.merge_rates`) and saved atomically as
   it comes, so that an interrupted sweep resumes and no rate is computed twice;
4. returns the rates asked for (:func:`~micro.rates.select_rates`), on every rank.

MPI. The ranks form groups of ``group_size`` (default: one group of every rank, whose
ranks split each entry's mesh); the groups take the entries to compute in turn, and a
group's root saves what its group computed. When the last round is partial, the groups
it leaves idle run the serial meshing (gmsh) of its entries at the start and hand the
arrays over. A failure or an interrupt anywhere (reading the cache, meshing, computing,
saving) is raised on every rank, so that no rank is left waiting in a collective call.
A serial run (``comm`` None) needs no MPI.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import provenance  # its code_digest looked up at call time (tests replace it)
from .collective import on_rank0, sendable
from .rates import merge_rates, missing_rates, select_rates

__all__ = ["SweepEntry", "entry_key", "run_sweep"]

log = logging.getLogger(__name__)

_MESH_TAG = 7301


def entry_key(inputs, code: str | None = None) -> str:
    """A digest (hex, 20 digits) of ``inputs`` (plain data: JSON with sorted keys, other
    numbers as floats) and, with ``code`` (a micro module, e.g. ``"micro.rve"``), of the
    code that computes the entry (:func:`micro.provenance.code_digest`: its source, the
    micro modules it imports, the FE stack's versions). Without ``code`` it names the
    inputs alone (a cache file's name, so that new code replaces the file in place)."""
    blob = {"inputs": inputs}
    if code is not None:
        blob["code"] = provenance.code_digest(code)
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=float).encode()).hexdigest()[:20]


@dataclass(frozen=True)
class SweepEntry:
    """One cached run of an experiment over rates.

    Attributes:
        label: what ``info`` calls it (an arrangement's seed or name, a variant's name).
        name: what messages call it ("arrangement 0", "two-fibre variant 'spring'").
        key: :func:`entry_key` of its inputs and code, stored in the result's
            ``provenance['inputs_key']``.
        load: ``load(path)``: the result in a cache file, checked (e.g.
            ``RVEResult.load(path, require_digest=True)``); raises if it is not usable.
        compute: ``compute(rates, comm, mesh)``: the result over ``rates`` (1/s) on
            ``comm`` (the group's communicator; None in a serial run); ``mesh``: what
            :attr:`mesh` made (on the group's root, for the first chunk; None otherwise).
            The result is a rate-indexed dataclass with ``provenance`` and ``save(path)``.
        path: its cache file (None: not cached).
        mesh: its serial meshing, run on one rank (its result must pickle: another group
            may make it ahead), or None (``compute`` meshes).
        chunk: rates computed and saved at a time (None: all at once, as when the rates
            share one factorisation).
        close: called (no arguments) on every rank of the group after the entry's last
            chunk, or its failure: frees what ``compute`` keeps from chunk to chunk (the
            strain path's model, whose mesh every rate's path starts from), or None.
    """

    label: Any
    name: str
    key: str
    load: Callable
    compute: Callable
    path: Path | None = None
    mesh: Callable | None = None
    chunk: int | None = None
    close: Callable | None = None


class _Serial:
    """The one-rank stand-in for an mpi4py communicator: a serial sweep needs no MPI."""

    size, rank = 1, 0

    @staticmethod
    def bcast(obj, root=0):
        return obj

    @staticmethod
    def allgather(obj):
        return [obj]


def _read_cache(entries) -> dict:
    """{label: result} for the entries whose cache file is usable and has their key."""
    old = {}
    for e in entries:
        if e.path is None or not Path(e.path).is_file():
            continue
        try:
            r = e.load(e.path)
        except Exception as err:  # noqa: BLE001 - an unusable cache file is computed again, on every rank
            log.warning("%s: cache file %s is not usable (%s); computing it again", e.name, e.path, err)
            continue
        if r.provenance.get("inputs_key") == e.key:
            old[e.label] = r
        else:
            log.info("%s: cache file %s was made by other inputs or another version of the code; computing it "
                     "again", e.name, e.path)
    return old


def _chunks(rates: np.ndarray, chunk: int | None) -> list:
    """``rates`` in pieces of at most ``chunk`` (as even as they come), or whole."""
    return [rates] if chunk is None else np.array_split(rates, max(1, int(np.ceil(rates.size / chunk))))


def run_sweep(entries, rates, *, comm=None, group_size: int | None = None):
    """Run ``entries`` (:class:`SweepEntry`) over ``rates`` (1/s), cached (see the module
    docstring), on the ranks of ``comm`` in groups of ``group_size`` (default all ranks
    in one group).

    Returns:
        (results, info): the result per entry over exactly ``rates`` (in the order given,
        on every rank), and {'computed': labels of the entries run at all, 'loaded':
        labels taken whole from the cache, 'rates_computed': {label: number of rates
        run}}.

    Raises:
        ValueError: two entries with one label, no rates, or a ``group_size`` that does
            not divide the ranks.
        the first failure of any rank (an interrupt first), on every rank.
    """
    entries = list(entries)
    labels = [e.label for e in entries]
    if len(set(labels)) != len(labels):
        raise ValueError(f"an entry is given twice: {labels}")
    rates = np.atleast_1d(np.asarray(rates, dtype=float))
    if rates.size == 0:
        raise ValueError("no rates given")
    world = _Serial() if comm is None else comm
    gs = world.size if group_size is None else int(group_size)
    if gs < 1 or world.size % gs:
        raise ValueError(f"group_size must divide the {world.size} ranks, got {group_size!r}")
    n_groups = world.size // gs
    colour = world.rank // gs
    old = on_rank0(comm, lambda: _read_cache(entries), share=True)
    todo = {e.label: missing_rates(old.get(e.label), rates) for e in entries}
    pending = [e for e in entries if todo[e.label].size]
    # the groups take the entries to compute in turn; when the last round is partial,
    # the groups it leaves idle mesh its entries at the start (gmsh is serial and a
    # fifth of an RVE arrangement's time), and hand the arrays over when the solving
    # group has meshed its own first entry
    solver_of = {e.label: i % n_groups for i, e in enumerate(pending)}
    q, r = divmod(len(pending), n_groups)
    ahead = {}  # label -> the group that meshes it ahead (group g's root: world rank g * gs)
    if q >= 1 and r:
        for j, e in enumerate(pending[q * n_groups:][: n_groups - r]):
            if e.mesh is not None:
                ahead[e.label] = r + j
    group = world if n_groups == 1 else world.Split(colour, world.rank)
    group_comm = comm if n_groups == 1 else group  # what compute runs on (None: serial)
    by_label = {e.label: e for e in entries}
    mine = {e.label: select_rates(old[e.label], rates) for e in entries
            if not todo[e.label].size and world.rank == 0}
    computed, n_rates = [], {e.label: 0 for e in entries if not todo[e.label].size}
    error = None
    try:
        # 1. meshes made ahead for other groups' last round (sent at once: the receiver
        # takes them after meshing its own first entry)
        stop = None
        for label, g in ahead.items():
            if g == colour and group.rank == 0:
                if stop is None:
                    try:
                        arr = by_label[label].mesh()
                    except BaseException as err:  # delivered, and raised where the entry is computed
                        arr = err
                    if not isinstance(arr, Exception) and isinstance(arr, BaseException):
                        stop = arr  # interrupted: the group stops too, below
                else:
                    arr = stop  # after an interrupt: every group waiting for a mesh is told
                world.send(sendable(arr) if isinstance(arr, BaseException) else arr,
                           dest=solver_of[label] * gs, tag=_MESH_TAG)
        # every rank of the group, whose other ranks wait for their root in the jobs below
        if ahead:
            stop = group.bcast(None if stop is None else sendable(stop), root=0)
        if stop is not None:
            raise stop
        # 2. this group's entries: mesh, compute chunk by chunk, merge, save
        received = {}
        jobs = [e for e in pending if solver_of[e.label] == colour]
        for n, e in enumerate(jobs):
            arrays = None
            if group.rank == 0:
                if e.mesh is not None:
                    arrays = received.pop(e.label, None)
                    if arrays is None:
                        try:
                            arrays = e.mesh()
                        except BaseException as err:  # after the hand-over below: a sender never waits in
                            arrays = err  # vain; an interrupt too is the group's, raised on every rank of it
                if n == 0:
                    for l2, g in ahead.items():
                        if solver_of[l2] == colour:
                            received[l2] = world.recv(source=g * gs, tag=_MESH_TAG)
            if e.mesh is not None:
                failed = group.bcast(sendable(arrays) if isinstance(arrays, BaseException) else None, root=0)
                if failed is not None:
                    raise failed
            held = old.get(e.label)
            try:
                for k, part in enumerate(_chunks(todo[e.label], e.chunk)):
                    res = e.compute(part, group_comm, arrays if k == 0 else None)
                    res.provenance["inputs_key"] = e.key
                    res.provenance["group"] = {"groups": n_groups, "ranks_per_group": gs,
                                               "meshed_ahead_by_group": ahead.get(e.label)}
                    held = merge_rates(held, res)
                    held.provenance["inputs_key"] = e.key
                    problem = None
                    if group.rank == 0:  # the group's root writes; its failure is the group's
                        try:
                            if e.path is not None:
                                held.save(e.path)
                        except Exception as err:  # noqa: BLE001
                            problem = sendable(err)
                    problem = group.bcast(problem, root=0)
                    if problem is not None:
                        raise problem
            finally:
                if e.close is not None:
                    e.close()
            if group.rank == 0:  # the group's root keeps it
                mine[e.label] = select_rates(held, rates)
                computed.append(e.label)
                n_rates[e.label] = int(todo[e.label].size)
    except BaseException as err:  # decided on every rank below, not left to hang the others (an interrupt too)
        error = err
    finally:
        if group is not world:
            group.Free()
    parts = world.allgather((mine, computed, n_rates, None if error is None else (world.rank, sendable(error))))
    errs = [p[3] for p in parts if p[3] is not None]
    if any(isinstance(e, KeyboardInterrupt) for _, e in errs):
        raise error if isinstance(error, KeyboardInterrupt) else KeyboardInterrupt()
    if errs:
        if error is not None:
            raise error
        rank, e = errs[0]
        log.error("sweep failed on rank %d: %s: %s", rank, type(e).__name__, e)
        raise e
    results, info = {}, {"computed": [], "loaded": [e.label for e in entries if not todo[e.label].size],
                         "rates_computed": {}}
    for m, c, nr, _ in parts:
        results.update(m)
        info["computed"] += c
        info["rates_computed"].update(nr)
    for e in entries:
        if not todo[e.label].size:
            log.info("%s: loaded from %s", e.name, e.path)
    return [results[label] for label in labels], info
