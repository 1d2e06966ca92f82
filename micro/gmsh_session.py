"""A gmsh model for the duration of a ``with`` block (the FE modules' one way in).

gmsh is initialised here if nobody has done it (and finalised again after), made
quiet, and the model is removed whatever happens inside, so an error in the middle of
meshing leaves no half-built model behind for the next call.
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["gmsh_model"]


@contextmanager
def gmsh_model(name: str):
    """Yield the ``gmsh`` module with a fresh current model called ``name``."""
    import gmsh

    init_here = not gmsh.isInitialized()
    if init_here:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(name)
    try:
        yield gmsh
    finally:
        gmsh.model.remove()
        if init_here:
            gmsh.finalize()
