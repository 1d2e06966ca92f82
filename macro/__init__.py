"""macro: process models of CF/PEEK tape consolidating under the ATP roller.

It reads the rheology table that :mod:`micro` produces (plain data) and never imports
the micro finite-element solvers itself.
"""

__version__ = "0.1.0"
