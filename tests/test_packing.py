"""RVE packings: the nearest-neighbour generator and packings a user brings."""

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
