"""The library's errors: one base class, two branches.

* :class:`InputError` (also a ``ValueError``): the input cannot be used as given: a
  scene, a data file, a table, a packing, an argument. The message names the file (or
  the section and key) and the problem; the command line exits with 2.
* :class:`RunError` (also a ``RuntimeError``): the input was valid but the run failed:
  a solve that did not converge, a mesh that would invert, a result that cannot be
  written. The command line exits with 1.

Every error class of ``micro`` and ``macro`` derives from one of the two, so a caller
can catch :class:`CfpeekError` for all of them, and the command line decides its exit
status from the branch alone. Importing this module is light (standard library only).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["CfpeekError", "InputError", "DataError", "MissingFileError", "RunError", "WriteError"]


class CfpeekError(Exception):
    """Every error the library raises on purpose."""


class InputError(CfpeekError, ValueError):
    """Input that cannot be used as given (the message names what and where)."""


class _FileProblem:
    """A problem with one file: ``path`` and ``problem`` kept, the message made from them
    (:attr:`_format`), picklable so that MPI can broadcast it between ranks."""

    _format = "{path}: {problem}"

    def __init__(self, path, problem: str):
        self.path = Path(path)
        self.problem = str(problem)
        super().__init__(self._format.format(path=self.path, problem=self.problem))

    def __reduce__(self):
        return (type(self), (self.path, self.problem))


class DataError(_FileProblem, InputError):
    """A data file that cannot be read or holds implausible values.

    Args:
        path: the file.
        problem: what is wrong with it (one line).

    Attributes:
        path: the file, as a :class:`~pathlib.Path`.
    """


class MissingFileError(DataError, FileNotFoundError):
    """A file the input names that does not exist (also a ``FileNotFoundError``, so
    ``except FileNotFoundError`` keeps working)."""


class RunError(CfpeekError, RuntimeError):
    """A run that failed on valid input (a solve, a mesh, a write)."""


class WriteError(_FileProblem, RunError):
    """A file that could not be written (a full disk, a read-only folder, ...).

    Args:
        path: the file (or folder) that could not be written.
        problem: why (one line, e.g. the system's "No space left on device").

    Attributes:
        path: the file, as a :class:`~pathlib.Path`.
    """

    _format = "cannot write {path}: {problem}"
