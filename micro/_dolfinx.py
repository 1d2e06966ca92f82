"""The one place the finite-element stack is imported.

The ``dolfinx-solver-real`` wheel must be imported before ``dolfinx`` (it loads the
bundled MPICH and PETSc ahead of the compiled bindings; without it ``import dolfinx``
fails with ``libmpi.so.12``). A conda-forge DOLFINx has no such module, and then the
plain import is right. Every FE module of the library imports DOLFINx from here.
"""

from __future__ import annotations

try:  # the PyPI wheel
    import dolfinx_solver  # noqa: F401
except ImportError:  # conda-forge or a source build
    dolfinx_solver = None

import dolfinx  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402,F401
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

__all__ = ["dolfinx", "MPI", "PETSc", "versions"]


def versions() -> dict:
    """Versions of the FE stack, for provenance."""
    import basix
    import ufl

    return {
        "dolfinx": dolfinx.__version__,
        "dolfinx_solver": getattr(dolfinx_solver, "__version__", None),
        "basix": basix.__version__,
        "ufl": ufl.__version__,
        "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
        "mpi": MPI.Get_library_version().splitlines()[0].strip(),
    }
