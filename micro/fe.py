"""The finite-element stack, and the pieces of it every FE module of both packages
uses: the one guarded import, the direct linear solver, the sub-space maps.

* The import. The ``dolfinx-solver-real`` wheel must be imported before ``dolfinx`` (it
  loads the bundled MPICH and PETSc ahead of the compiled bindings; without it
  ``import dolfinx`` fails with ``libmpi.so.12``). A conda-forge DOLFINx has no such
  module, and then the plain import is right. Every FE module of the library imports
  ``dolfinx``, ``MPI`` and ``PETSc`` from here.
* :func:`direct_solver`: a KSP that factorises with MUMPS (LU, or LDLᵀ for a symmetric
  operator), under an options prefix so that a user's ``-<prefix>...`` PETSc options
  reach it; :func:`mumps_amf_ordering` the ordering the symmetric fibre-flow problems
  use.
* :func:`collapse_map`: a sub-space collapsed, with the map from its dofs to the
  parent space's.

Importing this module imports DOLFINx, PETSc and MPI (it is the one that does).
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

__all__ = ["dolfinx", "MPI", "PETSc", "versions", "direct_solver", "mumps_amf_ordering", "collapse_map"]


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


def direct_solver(comm, prefix: str, *, symmetric: bool = False):
    """A direct solver: KSP ``preonly`` with MUMPS, LU, or LDLᵀ (``symmetric``: PETSc's
    "cholesky", which MUMPS does with 2×2 pivots, right for symmetric indefinite
    saddle-point matrices). Its options prefix is ``prefix`` and it reads the PETSc
    options under it last, so a user's ``-<prefix>pc_type`` and the like win."""
    ksp = PETSc.KSP().create(comm)
    ksp.setOptionsPrefix(prefix)
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("cholesky" if symmetric else "lu")
    pc.setFactorSolverType("mumps")
    ksp.setFromOptions()
    return ksp


def mumps_amf_ordering(ksp) -> None:
    """MUMPS ordering AMF, without the compressed-graph pre-processing (ICNTL 7 = 2,
    12 = 1), for a KSP whose operator is set, unless the user's PETSc options under the
    KSP's prefix say otherwise. At the RVE's paper resolution the LDLᵀ analysis took
    8.3 s of a 14.7 s factorisation with METIS (MUMPS' default) and 1.7 s of 9.3 s with
    AMF, for the same residual (``bench/rve_factorisation.py`` measures both)."""
    opts = PETSc.Options()
    prefix = ksp.getOptionsPrefix() or ""
    pc = ksp.getPC()
    pc.setFactorSetUpSolverType()
    F = pc.getFactorMatrix()
    F.setOptionsPrefix(prefix)  # the user's -<prefix>mat_mumps_* options still reach MUMPS
    for k, v in ((7, 2), (12, 1)):
        if not opts.hasName(f"{prefix}mat_mumps_icntl_{k}"):
            F.setMumpsIcntl(k, v)


def collapse_map(sub):
    """The sub-space ``sub`` (e.g. ``W.sub(0).sub(1)``) collapsed: (the collapsed space,
    the int64 array mapping its local dofs to the parent space's)."""
    import numpy as np

    V, m = sub.collapse()
    m = np.asarray(m[0] if isinstance(m, (list, tuple)) and len(m) == 1 and np.ndim(m[0]) == 1 else m).ravel()
    return V, m.astype(np.int64)
