"""macro: process models of CF/PEEK tape consolidating under the ATP roller.

It reads the rheology table that :mod:`micro` produces (plain data) and never imports
the micro finite-element solvers itself.
"""

import micro as _micro  # noqa: F401  (first: one BLAS thread per MPI rank, micro._one_blas_thread_per_rank)

__version__ = "0.1.0"
