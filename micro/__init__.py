"""micro: fibre-scale finite-element models of CF/PEEK melt flow.

Importing :mod:`micro` is light (numpy and scipy only): the melt laws and their
calibration live here. The finite-element parts (:mod:`micro.stokes`,
:mod:`micro.single_element`) import DOLFINx when they are imported themselves.
"""

from .calibration import FitError, FitResult, fit, peek_380C, peek_380C_data, read_viscosity_csv
from .melt import CarreauYasuda, Cross, MeltLaw, MultiModeMaxwell, Newtonian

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
