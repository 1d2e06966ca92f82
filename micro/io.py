"""Writing results safely: every file goes to a temporary name in its folder first and
is renamed into place, so an interrupted run never leaves a half-written file.

* A write that fails for want of room or permission (a full disk, a quota, a file-size
  limit, a read-only folder) raises :class:`WriteError`, a
  :class:`~micro.errors.RunError` that names the file and the reason.
* HDF5 records are made in memory and written to disk with plain file I/O
  (:func:`h5_writer`): HDF5 (2.0, through h5py 3.16) does not survive a failed write of
  its own: the file's close fails, and freeing the file later crashes the process
  (a segmentation fault in ``H5D__flush_all_cb``, seen on a full disk and under
  ``ulimit -f``). In memory HDF5 never meets the disk, and a failed write is an ordinary
  ``OSError``.
* An HDF5 record carries a SHA-256 digest of its content (:data:`DIGEST_ATTR`), checked
  when it is read: a file changed after it was written is refused.
* Temporary names hold the writer's host and process id,
  ``.<stem>.tmp-<host>-<pid>-<random><suffix>``. A write clears the temporary files
  that earlier writers of the same file left behind (a killed run): those of a process
  of this host that no longer exists, and any untouched for :data:`STALE_AGE_S`. A
  live writer's file is never touched, so this is safe for MPI ranks (no two write the
  same file) and for concurrent runs.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import logging
import os
import re
import socket
import stat
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import DataError, MissingFileError, WriteError

__all__ = ["WriteError", "atomic_path", "clear_stale_temporaries", "write_bytes", "write_json", "read_commented_csv",
           "decode_utf8", "h5_writer",
           "write_h5_record", "read_h5_record", "content_digest", "check_digest", "prepare_folder", "remove_empty_folders",
           "DIGEST_ATTR", "STALE_AGE_S"]

log = logging.getLogger(__name__)

#: The attribute that holds an HDF5 record's content digest (hex SHA-256).
DIGEST_ATTR = "content_sha256"

#: What the digest hashes first: the scheme's name and version. A change to how the
#: content is turned into bytes (``_value_bytes``) must change it, so that files signed
#: the old way are told apart from changed files.
_DIGEST_SCHEME = b"cfpeek content digest, scheme 1\0"

#: A temporary file left untouched this long (s) is stale whoever made it.
STALE_AGE_S = 3600.0

#: errno values that mean "this file cannot be written here" (not a bug of the caller).
_WRITE_ERRNOS = {getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EFBIG", "EROFS", "EACCES", "EPERM", "EIO",
                                             "ENOTDIR", "EISDIR", "ENAMETOOLONG") if hasattr(errno, n)}


def _reason(err: OSError) -> str:
    name = errno.errorcode.get(err.errno, "") if err.errno is not None else ""
    text = err.strerror or str(err)
    if err.errno == errno.EFBIG:
        text += " (the file-size limit, ulimit -f)"
    return f"{text} ({name})" if name else text


def _write_error(path, err: OSError) -> WriteError:
    return WriteError(path, _reason(err))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _host_token() -> str:
    """This host (and PID namespace, where there is one): process ids are compared
    only between writers with the same token."""
    host = re.sub(r"[^A-Za-z0-9]", "_", socket.gethostname() or "host")[:40] or "host"
    try:
        host += f"_{os.stat('/proc/self/ns/pid').st_ino:x}"
    except OSError:
        pass
    return host


_HOST = _host_token()


def _temp_patterns(stem: str, suffix: str):
    s, x = re.escape(stem), re.escape(suffix)
    ours = re.compile(rf"^\.{s}\.tmp-(?P<host>[A-Za-z0-9_]+)-(?P<pid>\d+)-[A-Za-z0-9_]+{x}$")
    legacy = re.compile(rf"^\.{s}\.[a-z0-9_]{{8}}{x}$")  # mkstemp's names before the pid was in them
    return ours, legacy


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, but another user's
        return True
    return True


def clear_stale_temporaries(path, suffix: str | None = None) -> list[Path]:
    """Remove the temporary files that earlier writers of ``path`` left behind: those of
    a process of this host that no longer exists, and any untouched for
    :data:`STALE_AGE_S` seconds. A name of the older form ``.<stem>.XXXXXXXX<suffix>``
    (mkstemp's, before the pid was in it) could be a user's own file: it is removed only
    if it is empty and that old. Returns what was removed."""
    path = Path(path)
    suffix = path.suffix if suffix is None else suffix
    ours, legacy = _temp_patterns(path.stem, suffix)
    removed = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    now = time.time()
    for e in entries:
        m = ours.match(e.name)
        if m is None and legacy.match(e.name) is None:
            continue
        try:
            st = e.stat(follow_symlinks=False)
        except OSError:
            continue
        if not stat.S_ISREG(st.st_mode):
            continue
        stale = now - st.st_mtime > STALE_AGE_S
        if m is None:  # an older cfpeek's mkstemp name: only its empty files (a name like
            stale = stale and st.st_size == 0  # .report.previous.md may be a user's own)
        elif not stale and m["host"] == _HOST:
            stale = not _alive(int(m["pid"]))
        if stale:
            try:
                os.unlink(e.path)
            except OSError:
                continue
            removed.append(Path(e.path))
            log.info("removed %s, a temporary file a stopped run left behind", e.path)
    return removed


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; on success rename it to ``path``.

    The temporary name keeps the file's extension (``suffix``, default the path's own)
    so that writers that infer the format from it (matplotlib) still work. On an
    exception the temporary file is removed and ``path`` is left untouched. Stale
    temporary files of ``path`` are cleared first (:func:`clear_stale_temporaries`).

    Raises:
        WriteError: the folder or the file cannot be written (no room, no permission,
            read-only), naming ``path``.
    """
    path = Path(path)
    suffix = path.suffix if suffix is None else suffix
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        clear_stale_temporaries(path, suffix)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.tmp-{_HOST}-{os.getpid()}-", suffix=suffix, dir=path.parent)
        os.close(fd)
    except OSError as e:
        raise _write_error(path, e) from e
    try:
        try:
            yield Path(tmp)
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; a result file is as readable as any other
            os.replace(tmp, path)
        except OSError as e:
            if e.errno in _WRITE_ERRNOS or isinstance(e, FileNotFoundError) and not Path(tmp).exists():
                raise _write_error(path, e) from e
            raise
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (flushed to disk before the rename)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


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
    return write_bytes(path, (json.dumps(obj, indent=2, default=_default) + "\n").encode())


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
        raise MissingFileError(path, f"{what} file not found")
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


# --- HDF5 --------------------------------------------------------------------------------

def _value_bytes(v) -> bytes:
    """A stored value as bytes, the same however h5py hands it back (str or bytes,
    numpy scalar or array)."""
    if isinstance(v, str):
        return b"s" + v.encode()
    if isinstance(v, bytes):
        return b"s" + v
    a = np.asarray(v)
    if a.dtype.kind in "OSU":
        return b"S" + json.dumps([x.decode() if isinstance(x, bytes) else str(x) for x in a.ravel().tolist()]).encode()
    a = np.ascontiguousarray(a)
    return f"{a.dtype.str}{a.shape}".encode() + a.tobytes()


def content_digest(h) -> str:
    """SHA-256 (hex) of everything in the open HDF5 file ``h``: every dataset's name,
    type, shape and values, every attribute (but :data:`DIGEST_ATTR` itself)."""
    import h5py

    sha = hashlib.sha256(_DIGEST_SCHEME)

    def attrs(obj, name):
        for k in sorted(obj.attrs):
            if name == "/" and k == DIGEST_ATTR:
                continue
            sha.update(f"\0attr {name} {k}\0".encode())
            sha.update(_value_bytes(obj.attrs[k]))

    attrs(h, "/")
    names = []
    h.visit(names.append)
    for n in sorted(names):
        obj = h[n]
        if isinstance(obj, h5py.Dataset):
            sha.update(f"\0dataset {n}\0".encode())
            sha.update(_value_bytes(obj[()]))
        else:
            sha.update(f"\0group {n}\0".encode())
        attrs(obj, n)
    return sha.hexdigest()


@contextmanager
def h5_writer(path, *, digest: bool = True):
    """Yield a new HDF5 file (an ``h5py.File``) made in memory; when the block ends
    without an exception, its content digest is stored (``digest``) and the file is
    written to ``path`` atomically with plain file I/O (see the module docstring for
    why HDF5 itself never writes to the disk).

    Raises:
        WriteError: ``path`` cannot be written (no room, no permission, read-only).
    """
    import h5py

    buf = io.BytesIO()
    with h5py.File(buf, "w") as h:
        yield h
        if digest:
            h.attrs[DIGEST_ATTR] = content_digest(h)
    write_bytes(path, buf.getvalue())


def write_h5_record(path, kind: str, *, arrays: dict, units: dict, meta: dict, attrs: dict | None = None) -> None:
    """One result as HDF5, atomically: a dataset per array with its unit, ``meta`` as
    JSON attributes, ``attrs`` as plain attributes, ``kind`` naming the record, and
    the content digest (:data:`DIGEST_ATTR`)."""
    with h5_writer(path) as h:
        h.attrs["kind"] = kind
        for k, v in (attrs or {}).items():
            h.attrs[k] = v
        for k, v in meta.items():
            h.attrs[k] = json.dumps(v, default=float)
        for k, v in arrays.items():
            ds = h.create_dataset(k, data=np.asarray(v))
            ds.attrs["unit"] = units[k]


def check_digest(h, path, *, required: bool = False) -> bool:
    """Compare the open file ``h``'s content with the digest stored in it. Returns
    True if it matched, False if there is none (and it is not ``required``).

    Raises:
        DataError: the content does not match (changed after it was written), or no
            digest while ``required``.
    """
    stored = h.attrs.get(DIGEST_ATTR)
    if stored is None:
        if required:
            raise DataError(path, "no content digest (written by an older cfpeek, or not by cfpeek)")
        return False
    if isinstance(stored, bytes):
        stored = stored.decode()
    if str(stored) != content_digest(h):
        raise DataError(path, "the content does not match the digest written with it: the file was changed after "
                              "it was written")
    return True


def read_h5_record(path, kind: str, *, arrays, meta, attrs=(), require_digest: bool = False) -> dict:
    """Read what :func:`write_h5_record` wrote: {name: value} for the ``arrays``, the
    JSON ``meta`` and the plain ``attrs``, after checking the content digest (if the
    file has one; ``require_digest``: it must).

    Raises:
        FileNotFoundError: there is no file.
        DataError: not a readable HDF5 file, another kind of record, a content digest
            that does not match, or unreadable metadata.
        KeyError: a dataset or attribute asked for is not in the file (naming it).
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(path, "does not exist")
    try:
        h = h5py.File(path, "r")
    except OSError as e:
        raise DataError(path, f"not a readable HDF5 file ({e})") from None
    with h:
        if h.attrs.get("kind") != kind:
            raise DataError(path, f"not a {kind} record (kind={h.attrs.get('kind')!r})")
        check_digest(h, path, required=require_digest)
        out = {}
        for k in arrays:
            if k not in h:
                raise KeyError(f"{path}: no dataset {k!r}")
            out[k] = h[k][()]
        for k in (*meta, *attrs):
            if k not in h.attrs:
                raise KeyError(f"{path}: no attribute {k!r}")
        try:
            out.update({k: json.loads(h.attrs[k]) for k in meta})
        except (TypeError, ValueError) as e:
            raise DataError(path, f"unreadable metadata ({e})") from None
        out.update({k: h.attrs[k] for k in attrs})
    return out


# --- folders and errors under MPI ----------------------------------------------------------

def prepare_folder(path, what: str = "output") -> list[Path]:
    """Make folder ``path`` (and its parents) if need be and check that a file can be
    made in it. Returns the folders it made, deepest first (for
    :func:`remove_empty_folders` when the run that wanted them fails).

    Raises:
        WriteError: the folder cannot be made or written (read-only, no permission,
            a file in the way), naming it and saying which folder it is (``what``).
    """
    path = Path(path)
    made = []
    p = path
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".cfpeek-probe-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        remove_empty_folders(made)
        raise WriteError(path, f"the {what} folder cannot be written: {_reason(e)}") from e
    return made


def remove_empty_folders(folders) -> None:
    """Remove each of ``folders`` (deepest first) that is empty; leave the others."""
    for f in folders:
        try:
            Path(f).rmdir()
        except OSError:
            break  # not empty (or gone): nor are the folders above it
