"""Data shipped with :mod:`macro`.

``rve_paper_table.h5`` is the rheology table of the paper's RVE at full resolution
(five arrangements, 15 rates, springs, quasi-steady), a copy of
``bench/results/rve_paper/table.h5`` as written by ``bench/rve_sweep.py --preset paper``;
a test checks that the two are the same file.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["shipped_table"]


def shipped_table() -> Path:
    """The path of the shipped CF/PEEK rheology table (HDF5, :class:`micro.table.RheologyTable`)."""
    return Path(__file__).with_name("rve_paper_table.h5")
