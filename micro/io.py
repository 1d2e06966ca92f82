"""Writing results safely: every file goes to a temporary name in its folder first and
is renamed into place, so an interrupted run never leaves a half-written file."""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

__all__ = ["atomic_path", "write_json", "read_commented_csv", "decode_utf8", "write_h5_record", "read_h5_record"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; on success rename it to ``path``.

    The temporary name keeps the file's extension (``suffix``, default the path's own)
    so that writers that infer the format from it (matplotlib) still work. On an
    exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; a result file is as readable as any other
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically; return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, default=_default) + "\n")
    return Path(path)


def read_commented_csv(path, what: str = "data") -> tuple[list[str], list[list[str]]]:
    """Read a CSV whose ``#`` lines are comments: returns (comment texts, rows), blank
    lines skipped. The text is UTF-8 (a byte-order mark is allowed, as spreadsheets
    write it).

    Raises:
        FileNotFoundError: no such file (the message names ``what`` and the path).
        DataError: the file is not UTF-8 text, cannot be read, or is not CSV.
    """
    import csv

    from .errors import DataError

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} file not found: {path}")
    try:
        text = decode_utf8(path, path.read_bytes(), what)
    except OSError as e:
        raise DataError(path, f"cannot read the {what} file: {e.strerror or e}") from None
    comments: list[str] = []
    rows: list[list[str]] = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            comments.append(s.lstrip("#").strip())
        else:
            try:
                rows.append(next(csv.reader([s])))
            except csv.Error as e:
                raise DataError(path, f"line {n}: not CSV ({e})") from None
    return comments, rows


def decode_utf8(path, data: bytes, what: str = "data") -> str:
    """``data`` (the bytes of the file ``path``) as UTF-8 text, a leading byte-order mark
    dropped; a :class:`~micro.errors.DataError` naming the file, the line and the byte
    if it is not UTF-8."""
    from .errors import DataError

    if data.startswith(b"\xef\xbb\xbf"):  # the UTF-8 byte-order mark
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise DataError(path, f"the {what} file is not UTF-8 text (byte 0x{data[e.start]:02x} on line {line}); "
                              "save it as UTF-8") from None


def write_h5_record(path, kind: str, *, arrays: dict, units: dict, meta: dict, attrs: dict | None = None) -> None:
    """One result as HDF5, atomically: a dataset per array with its unit, ``meta`` as
    JSON attributes, ``attrs`` as plain attributes, and ``kind`` naming the record."""
    import h5py

    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h:
            h.attrs["kind"] = kind
            for k, v in (attrs or {}).items():
                h.attrs[k] = v
            for k, v in meta.items():
                h.attrs[k] = json.dumps(v, default=float)
            for k, v in arrays.items():
                ds = h.create_dataset(k, data=np.asarray(v))
                ds.attrs["unit"] = units[k]


def read_h5_record(path, kind: str, *, arrays, meta, attrs=()) -> dict:
    """Read what :func:`write_h5_record` wrote: {name: value} for the ``arrays``, the
    JSON ``meta`` and the plain ``attrs``. Raises ValueError if the file holds another
    kind of record, FileNotFoundError if there is no file."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist")
    with h5py.File(path, "r") as h:
        if h.attrs.get("kind") != kind:
            raise ValueError(f"{path} is not a {kind} record (kind={h.attrs.get('kind')!r})")
        out = {k: h[k][()] for k in arrays}
        out.update({k: json.loads(h.attrs[k]) for k in meta})
        out.update({k: h.attrs[k] for k in attrs})
    return out
