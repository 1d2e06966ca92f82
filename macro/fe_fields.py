"""The field files of the FE squeeze (:mod:`macro.fe_squeeze`), for ParaView, pyvista
and meshio.

The mesh changes every step, so each saved step is a file of its own,
``fe_squeeze_NNNN.xdmf`` + ``fe_squeeze_NNNN.h5`` (:func:`write_fields`): one uniform
grid with the velocity (m/s) and the pressure (Pa) as P1 point data, γ̇ (1/s) and the
yielded indicator as DG0 cell data, on coordinates in m; the ``.h5`` root carries the
step's ``time_s`` and ``step``. :data:`SERIES_NAME` is the saved steps as one temporal
collection, each step a grid with its own mesh and time, rewritten after every saved
step. DOLFINx's own layout (one grid for the mesh, a time series per field joined by
XPointers) is what ``meshio.read`` refused; the writer keeps DOLFINx's HDF5 data and
rewrites the XML (:func:`single_grid_xdmf`, :func:`series_xdmf`). Every file is written
atomically; a failure on any rank (a folder that cannot be made, a full disk) is a
:class:`~micro.errors.WriteError` naming the file, on every rank.
"""

from __future__ import annotations

import io
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

from micro.collective import on_rank0
from micro.errors import RunError
from micro.fe import MPI, dolfinx
from micro.io import WriteError, atomic_path, write_bytes

from .fe_solve import Solve

import ufl  # noqa: E402  (after the guarded dolfinx import)
from dolfinx import fem  # noqa: E402

__all__ = ["SERIES_NAME", "write_fields", "single_grid_xdmf", "series_xdmf"]

SERIES_NAME = "fe_squeeze_series.xdmf"  # the time series of the saved steps, for ParaView and pyvista


def single_grid_xdmf(dolfinx_xml: str, name: str) -> tuple[str, list]:
    """The XDMF that DOLFINx wrote for one mesh and its functions (the mesh as one grid,
    each function as a temporal collection of its own that includes the mesh by an
    XPointer) rewritten as ONE uniform grid: the topology, the geometry and every field
    as an attribute, pointing to the same HDF5 datasets. That is the form meshio.read
    accepts (one grid, no XInclude, no Time) and ParaView reads. Returns the XML and the
    grid's children (Topology, Geometry, Attributes) for the time series."""
    root = ET.fromstring(dolfinx_xml)
    domain = root.find("Domain")
    mesh_grid = next(g for g in domain.findall("Grid") if g.get("GridType") == "Uniform")
    parts = [mesh_grid.find("Topology"), mesh_grid.find("Geometry")]
    for coll in domain.findall("Grid"):
        if coll.get("GridType") == "Collection":
            parts.extend(coll.iter("Attribute"))
    if any(p is None for p in parts[:2]) or len(parts) < 3:
        raise RunError(f"the field file {name}: DOLFINx wrote no mesh or no field (unexpected XDMF layout)")
    xdmf = ET.Element("Xdmf", Version="3.0")
    grid = ET.SubElement(ET.SubElement(xdmf, "Domain"), "Grid", Name=name, GridType="Uniform")
    grid.extend(parts)
    ET.indent(xdmf)
    return '<?xml version="1.0"?>\n' + ET.tostring(xdmf, encoding="unicode") + "\n", parts


def series_xdmf(steps: list) -> str:
    """The temporal collection of the saved steps (index, t (s), grid parts), each step
    a whole grid with its own mesh (the mesh changes every step) and its Time: what
    ParaView and pyvista read as one time series. The steps' grids carry no GridType
    (XDMF's default, Uniform): meshio's TimeSeriesReader, which supports one mesh for
    all steps only, then refuses the file instead of pairing the first step's mesh with
    later steps' fields; meshio reads each step's own file (``fe_squeeze_NNNN.xdmf``)."""
    xdmf = ET.Element("Xdmf", Version="3.0")
    coll = ET.SubElement(ET.SubElement(xdmf, "Domain"), "Grid", Name="fe_squeeze", GridType="Collection",
                         CollectionType="Temporal")
    for index, t, parts in steps:
        g = ET.SubElement(coll, "Grid", Name=f"fe_squeeze_{index:04d}")
        ET.SubElement(g, "Time", Value=repr(float(t)))
        g.extend(parts)
    ET.indent(xdmf)
    return '<?xml version="1.0"?>\n' + ET.tostring(xdmf, encoding="unicode") + "\n"


def write_fields(out_dir, index, t, sol: Solve, L, law_exact, series: list | None = None) -> list:
    """The fields of the solve ``sol`` as step ``index`` at time ``t`` (s) in ``out_dir``.

    One field file per saved step (the mesh changes every step): velocity (m/s) and
    pressure (Pa) as P1 point data, γ̇ (1/s) and the yielded indicator as cell data
    (DG0), on coordinates in m, in ``fe_squeeze_NNNN.xdmf`` + ``.h5`` (one grid; the
    HDF5 root has the step's ``time_s`` and ``step``), then the time series of the
    steps saved so far, ``series`` with this one (:data:`SERIES_NAME`). Returns the
    series (its entries are rank 0's; the other ranks get an empty list). ``L`` is the
    reference length (m), ``law_exact`` the unregularised law (its τ_y, Pa)."""
    prob = sol.problem
    msh = prob.mesh
    comm = prob.comm
    out_dir = Path(out_dir)
    U = sol.rate_scale * L
    V1 = fem.functionspace(msh, ("Lagrange", 1, (2,)))
    Q1 = fem.functionspace(msh, ("Lagrange", 1))
    D0 = fem.functionspace(msh, ("DG", 0))
    uf = fem.Function(V1, name="velocity_m_per_s")
    uf.interpolate(prob.w.sub(0).collapse())
    uf.x.array[:] *= U
    pf = fem.Function(Q1, name="pressure_Pa")
    pf.interpolate(prob.w.sub(1).collapse())
    pf.x.array[:] *= prob.eta_ref * U / L
    u = prob.w.sub(0)
    gd = fem.Function(D0, name="gamma_dot_1_per_s")
    gd.interpolate(fem.Expression(ufl.sqrt(2 * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(u)))),
                                  D0.element.interpolation_points))
    gd.x.array[:] *= sol.rate_scale
    yl = fem.Function(D0, name="yielded")
    if law_exact.tau_y > 0:
        law_solve = law_exact.regularised(sol.m) if sol.m else law_exact
        g = np.maximum(gd.x.array, 1e-300)
        yl.x.array[:] = (law_solve.tau(g) > law_exact.tau_y).astype(float)
    else:
        yl.x.array[:] = 1.0
    # written whole in a temporary directory, then renamed: the heavy data first, the
    # .xdmf (the file a reader opens, which names the .h5) last, so a crash leaves no
    # half-written pair under the final names
    name = f"fe_squeeze_{index:04d}"
    tmp_dir = out_dir / f".{name}.tmp"

    def folders():  # rank 0; a failure (a file in the way, a full disk) is raised on every rank
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(tmp_dir, ignore_errors=True)  # what a crashed earlier write left
            tmp_dir.mkdir()
        except OSError as e:
            raise WriteError(tmp_dir, f"the field folder cannot be made ({e.strerror or e})") from None

    on_rank0(comm, folders)
    msh.geometry.x[:] *= L
    failed = None
    try:
        with dolfinx.io.XDMFFile(prob.comm, str(tmp_dir / f"{name}.xdmf"), "w") as xf:
            xf.write_mesh(msh)
            for f in (uf, pf, gd, yl):
                xf.write_function(f, t)
    except (RuntimeError, OSError) as e:  # DOLFINx's HDF5 writer on a full disk: "Failed to close HDF5 file"
        failed = f"{type(e).__name__}: {e}"
    finally:
        msh.geometry.x[:] /= L
    failed = comm.allreduce([failed] if failed else [], op=MPI.SUM)  # decided on every rank
    series = list(series or [])

    def finish():  # rank 0: the one-grid .xdmf, the step's time, the final names, the series
        try:
            if failed:
                raise WriteError(out_dir / f"{name}.h5", f"the field file could not be written ({failed[0]}; a full "
                                 "disk, a quota or a file-size limit)")
            text, parts = single_grid_xdmf((tmp_dir / f"{name}.xdmf").read_text(), name)
            # the step's time on the HDF5 root, added in memory: HDF5 itself never writes
            # to the disk again (it does not survive a failed write: micro.io)
            buf = io.BytesIO((tmp_dir / f"{name}.h5").read_bytes())
            with h5py.File(buf, "r+") as h:
                h.attrs["time_s"], h.attrs["step"] = float(t), int(index)
            (out_dir / f"{name}.xdmf").unlink(missing_ok=True)  # no old .xdmf beside a new .h5
            write_bytes(out_dir / f"{name}.h5", buf.getvalue())
            write_bytes(out_dir / f"{name}.xdmf", text.encode())
            series.append((index, t, parts))
            with atomic_path(out_dir / SERIES_NAME) as tmp:
                tmp.write_text(series_xdmf(series))
        except OSError as e:
            raise WriteError(out_dir / f"{name}.xdmf", f"the field file or {SERIES_NAME} could not be written: "
                             f"{e}") from None
        finally:
            shutil.rmtree(tmp_dir, ignore_errors=True)

    on_rank0(comm, finish)  # any failure of rank 0's (an unreadable file, an interrupt) on every rank
    return series
