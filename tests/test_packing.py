"""RVE packings: the nearest-neighbour generator and packings a user brings."""

import re

import numpy as np
import pytest

from micro.geometry import GeometryError
from micro.packing import nna_packing, read_packing_csv, write_packing_csv


@pytest.mark.parametrize("seed", range(5))
def test_nna_reaches_sixty_percent_with_east_west_pairs(seed):
    c = nna_packing(seed=seed)
    assert 0.60 <= c.volume_fraction < 0.62
    assert c.periodic == (True, False)
    gap, _, _ = c.min_gap()
    assert gap >= c.clearance * (1 - 1e-9)  # no two fibres closer than d_cl, images included
    d = np.array([f.d for f in c.fibres])
    assert abs(d.mean() - 5.2) < 0.15 and np.all(np.abs(d - 5.2) <= 3 * 0.25 + 1e-12)
    pairs = sum(1 for k in range(len(c.fibres)) if len(c.images(k)) > 1)
    assert pairs >= 1  # fibres cut by East/West appear on both sides
    for f in c.fibres:  # nothing crosses the non-periodic North/South sides
        assert f.r <= f.y <= c.Ly - f.r


def test_reproducible_and_seed_dependent():
    a, b, c = nna_packing(seed=3), nna_packing(seed=3), nna_packing(seed=4)
    assert a.fibres == b.fibres
    assert a.fibres != c.fibres


@pytest.mark.parametrize("vf", [0.3, 0.45, 0.6])
def test_volume_fraction_range(vf):
    c = nna_packing(volume_fraction=vf, seed=1)
    assert vf <= c.volume_fraction < vf + 0.02


def test_unreachable_fraction_says_what_was_reached():
    with pytest.raises(GeometryError, match=r"reached a volume fraction of 0\.\d+"):
        nna_packing(volume_fraction=0.75, seed=1)


def test_csv_round_trip(tmp_path):
    c = nna_packing(seed=2)
    p = write_packing_csv(c, tmp_path / "packing.csv")
    back = read_packing_csv(p)
    assert back.fibres == c.fibres and back.Lx == c.Lx and back.periodic == c.periodic


@pytest.mark.parametrize("text, kw, err, match", [
    ("x,y,d\n1,1,1\n", {}, ValueError, "header"),
    ("x_um,y_um,d_um\n5,5,5\n", {}, ValueError, "cell size"),
    ("# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,5,5\n8,5,5\n", {}, GeometryError, "overlap"),
    ("# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,1,5\n", {}, GeometryError, "non-periodic"),
    ("# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,5,abc\n", {}, ValueError, "not a number"),
    ("x_um,y_um,d_um\n1,5,2\n19.5,5,2\n", {"Lx": 20.0, "Ly": 20.0}, GeometryError, "overlap"),  # through the periodic side
])
def test_bad_packing_files(tmp_path, text, kw, err, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(err, match=match):
        read_packing_csv(p, **kw)


@pytest.mark.parametrize("header, match", [
    ("Lx_um=20 Ly_um=20 periodic=1", "header: periodic='1' is not one of 10, 11, 01, 00"),  # was an IndexError
    ("Lx_um=20 Ly_um=20 periodic=yes", "header: periodic='yes' is not one of 10, 11, 01, 00"),  # was non-periodic
    ("Lx_um=nan Ly_um=20", "header: Lx_um='nan' must be a positive number"),  # blamed a fibre
    ("Lx_um=20 Ly_um=0", "header: Ly_um='0' must be a positive number"),
    ("Lx_um=20 Ly_um=20 clearance_um=abc", "header: clearance_um='abc' must be a positive number"),
    ("Lx=20 Ly_um=20", "header: 'Lx=20' is not key=value with a key of Lx_um, Ly_um, periodic, clearance_um"),
    ("Lx_um=20 Ly_um=20 Lx_um=30", "header: Lx_um is given twice"),
])
def test_packing_header_keys_are_parsed_strictly(tmp_path, header, match):
    """A bad header value is blamed on its key, with the values it may take; the error
    names the file (a DataError: the command line exits 2)."""
    from micro.errors import DataError

    p = tmp_path / "pack.csv"
    p.write_text(f"# a packing made by hand, 2 fibres\n# {header}\nx_um,y_um,d_um\n5,10,5\n15,10,5\n")
    with pytest.raises(DataError, match=re.escape(match)) as e:
        read_packing_csv(p)
    assert str(e.value).startswith(f"{p}: ") and e.value.path == p


def test_packing_header_values_and_free_comments(tmp_path):
    p = tmp_path / "pack.csv"
    p.write_text("# made from micrograph 3, a=b is free text here\n# Lx_um=20 Ly_um=20 periodic=11 clearance_um=0.02\n"
                 "x_um,y_um,d_um\n5,10,5\n15,10,5\n")
    c = read_packing_csv(p)
    assert (c.Lx, c.Ly, c.periodic, c.clearance) == (20.0, 20.0, (True, True), 0.02)
    p.write_text("# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,10,5\n")
    assert read_packing_csv(p).periodic == (True, False)  # the default: East/West
    assert read_packing_csv(p, periodic=(False, False)).periodic == (False, False)  # arguments win


@pytest.mark.parametrize("data, match", [
    (b"\xef\xbb\xbf# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,10,5\n", None),  # a spreadsheet's byte-order mark
    (b"# Lx_um=20 Ly_um=20 \xb5m\nx_um,y_um,d_um\n5,10,5\n", "not UTF-8 text (byte 0xb5 on line 1)"),
    (b"# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,10,-5\n", "data row 2: fibre diameter d must be positive"),
    (b"# Lx_um=20 Ly_um=20\nx_um,y_um,d_um\n5,10,inf\n", "data row 2: fibre d must be finite"),
])
def test_packing_file_encoding_and_values_name_the_file(tmp_path, data, match):
    from micro.errors import DataError

    p = tmp_path / "pack.csv"
    p.write_bytes(data)
    if match is None:
        assert len(read_packing_csv(p).fibres) == 1
        return
    with pytest.raises(DataError, match=re.escape(match)) as e:
        read_packing_csv(p)
    assert str(e.value).startswith(f"{p}: ")


def test_missing_packing_file():
    with pytest.raises(FileNotFoundError):
        read_packing_csv("/nonexistent/packing.csv")


def test_bad_generator_parameters():
    with pytest.raises(ValueError, match="volume_fraction"):
        nna_packing(volume_fraction=1.2)
    with pytest.raises(ValueError, match="clearance"):
        nna_packing(clearance=0.0)


def test_packing_meshes_and_its_fibre_forces_balance():
    """An NNA packing meshes with its East/West pairs matched; with free North/South
    sides and one fibre moved, the melt forces on all fibres sum to zero."""
    from micro.fibre_flow import FibreFlowSolver
    from micro.melt import Newtonian
    from micro.mesh import MeshSpec, mesh_cell

    c = nna_packing(seed=0)
    cm = mesh_cell(c, MeshSpec(h_max=0.6, h_min=0.02))
    s = FibreFlowSolver(cm, Newtonian(421.0))
    assert s.cmap.pinned_pressure_dof == -1  # traction-free sides fix the pressure
    k = next(k for k in range(len(c.fibres)) if len(c.images(k)) > 1)  # a fibre cut by East/West
    U = np.zeros((len(c.fibres), 2))
    U[k, 0] = 1.0
    s.solve(U)
    F = s.forces()["total"][:, :2]
    assert np.all(np.isfinite(F)) and F[k, 0] < 0
    np.testing.assert_allclose(F.sum(axis=0), 0.0, atol=1e-9 * np.abs(F).max())
    s.destroy()
