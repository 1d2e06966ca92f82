"""micro: fibre-scale finite-element models of CF/PEEK melt flow.

Importing :mod:`micro` is light (numpy and scipy only): the melt laws and their
calibration live here. The finite-element parts (:mod:`micro.stokes`,
:mod:`micro.single_element`) import DOLFINx when they are imported themselves.
"""

import os as _os


def _one_blas_thread_per_rank() -> None:
    """Under ``mpiexec`` with several ranks on this node, one BLAS/OpenMP thread per rank
    unless the environment says otherwise. Each rank's OpenBLAS otherwise starts a
    thread per core, and the ranks' threads fight for the same cores: the RVE path's dense
    stick/slip and contact algebra ran 4 × slower on 2 ranks
    (``mpiexec -n 2 bench/rve_path.py --rates 3.16 4 100 1000``: 29 s, against 10 s with
    one thread per rank). It must run before numpy is imported to take effect: importing
    :mod:`micro` (or :mod:`macro`) first does that; a script that imports numpy before it
    sets ``OPENBLAS_NUM_THREADS=1`` itself."""
    for key in ("MPI_LOCALNRANKS", "OMPI_COMM_WORLD_LOCAL_SIZE", "MV2_COMM_WORLD_LOCAL_SIZE"):
        try:
            local = int(_os.environ.get(key, ""))
        except ValueError:
            continue
        if local > 1:
            for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
                _os.environ.setdefault(var, "1")
        return


_one_blas_thread_per_rank()

from .calibration import FitError  # noqa: E402  (after the thread count is set), FitResult, fit, peek_380C, peek_380C_data, read_viscosity_csv
from .melt import CarreauYasuda, Cross, MeltLaw, MultiModeMaxwell, Newtonian  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "CarreauYasuda",
    "Cross",
    "FitError",
    "FitResult",
    "MeltLaw",
    "MultiModeMaxwell",
    "Newtonian",
    "fit",
    "peek_380C",
    "peek_380C_data",
    "read_viscosity_csv",
]
