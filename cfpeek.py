"""``python -m cfpeek``: the ``cfpeek`` command line (:mod:`macro.cli`) as a module.

    python -m cfpeek --version
    python -m cfpeek run default --out results/default

The same as the ``cfpeek`` script that the install puts beside the interpreter; the
library itself is the packages :mod:`micro` and :mod:`macro`. ``cfpeek.__version__`` is
the installed version (:func:`macro.cli.version`).
"""

import sys

from macro.cli import main, version

__version__ = version()
__all__ = ["main", "__version__"]

if __name__ == "__main__":
    sys.exit(main())
