"""Provenance of a result: library and FE-stack versions, ranks, time, command; and the
digest of the code that computes a cached result (:func:`code_digest`)."""

from __future__ import annotations

import ast
import datetime as _dt
import functools
import hashlib
import json
import platform
import sys
from pathlib import Path

__all__ = ["provenance", "code_digest", "source_digest", "stack_versions"]

#: The distributions whose versions change what the micro computations give (the FE
#: stack and the mesher); read from the installed metadata, so nothing is imported.
STACK = ("dolfinx-solver-real", "fenics-dolfinx", "petsc4py", "petsc", "fenics-basix", "fenics-ffcx", "fenics-ufl",
         "gmsh")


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
    fe = sys.modules.get("micro.fe")  # report the FE stack only if this run used it
    if fe is not None:
        out.update(fe.versions())
    out["mpi_ranks"] = comm.size if comm is not None else 1
    out.update(extra)
    return out


@functools.lru_cache(maxsize=None)
def stack_versions() -> dict:
    """{distribution: version or None} for :data:`STACK` (installed metadata only)."""
    from importlib import metadata

    out = {}
    for name in STACK:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _module_file(root: Path, package: str, name: str) -> Path | None:
    """The source file of module ``name`` (dotted, inside ``package`` at ``root``)."""
    parts = name.split(".")
    if parts[0] != package:
        return None
    base = root.joinpath(*parts[1:]) if len(parts) > 1 else root
    for f in (base.with_suffix(".py") if len(parts) > 1 else None, base / "__init__.py"):
        if f is not None and f.is_file():
            return f
    return None


def _imports(tree: ast.AST, name: str, is_package: bool) -> set[str]:
    """Every module ``name``'s source imports, anywhere in it (lazy imports in functions
    too), as dotted names; ``from X import y`` also names X.y (a submodule, perhaps)."""
    out = set()
    here = name if is_package else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def source_digest(entry: str, root) -> tuple[str, list[str]]:
    """SHA-256 (hex) of the source of module ``entry`` and of every module of its
    package it imports, directly or not (the package at folder ``root``; the
    package's ``__init__`` always, as Python runs it first). Returns (digest, the
    modules, sorted)."""
    root = Path(root)
    package = entry.split(".")[0]
    seen: dict[str, Path] = {}
    todo = [package, entry]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        f = _module_file(root, package, name)
        if f is None:
            continue
        seen[name] = f
        todo.extend(_imports(ast.parse(f.read_bytes(), filename=str(f)), name, f.name == "__init__.py"))
        parent = name.rpartition(".")[0]
        if parent:
            todo.append(parent)
    sha = hashlib.sha256()
    for name in sorted(seen):
        sha.update(f"\0{name}\0".encode())
        sha.update(seen[name].read_bytes())
    return sha.hexdigest(), sorted(seen)


@functools.lru_cache(maxsize=None)
def code_digest(entry: str) -> str:
    """The digest of the code a computation runs through: the source of ``entry`` (a
    :mod:`micro` module, e.g. ``"micro.rve"``) and of every :mod:`micro` module it
    imports (:func:`source_digest`), with the FE stack's and gmsh's versions
    (:func:`stack_versions`). Cache keys hold it, so that a change of that code (or of
    the stack) is a new key. Computed once per process and entry (hex, 20 digits)."""
    src, modules = source_digest(entry, Path(__file__).resolve().parent)
    blob = json.dumps({"source": src, "stack": stack_versions()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]
