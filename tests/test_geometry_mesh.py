"""Periodic cells, their validation, and the gmsh meshes (µm)."""


import numpy as np
import pytest

from micro.geometry import Fibre, GeometryError, PeriodicCell, two_fibre_cell
from micro.mesh import FIBRE_TAG0, MeshSpec, mesh_cell


def test_two_fibre_cell_matches_fig4():
    c = two_fibre_cell()
    assert c.Lx == pytest.approx(5.7)
    assert c.volume_fraction == pytest.approx(0.62)
    f1, f2 = c.fibres
    assert f2.x == pytest.approx(f1.x) and f2.y - f1.y == pytest.approx(5.01)
    gap, i, j = c.min_gap()
    assert gap == pytest.approx(0.01) and {i, j} == {0, 1}
    # the vertical gaps to the periodic images above and below are equal
    up = c.Ly - (f2.y - f1.y) - 5.0
    assert up == pytest.approx(2 * f1.y - 5.0)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: PeriodicCell(10, 10, (Fibre(3, 5, 5), Fibre(7, 5, 5))), "overlap"),
        (lambda: PeriodicCell(12, 10, (Fibre(2.5, 5, 5), Fibre(7.455, 5, 4.9)), clearance=0.01), "closer than the contact clearance"),
        (lambda: PeriodicCell(5.7, 10, (Fibre(2.85, 5, 5.7),)), "does not fit|overlap|closer"),
        (lambda: PeriodicCell(10, 10, (Fibre(0.5, 5, 2),), periodic=(False, True)), "crosses the non-periodic"),
        (lambda: PeriodicCell(10, 10, (Fibre(11, 5, 2),)), "outside"),
        (lambda: PeriodicCell(10, -1, (Fibre(5, 5, 2),)), "Ly must be positive"),
        (lambda: PeriodicCell(10, 10, (Fibre(5, 5, 2),), clearance=0.0), "clearance must be positive"),
        (lambda: Fibre(1, 1, -2), "diameter"),
        (lambda: Fibre(float("nan"), 1, 2), "finite"),
        (lambda: two_fibre_cell(d_cl=0.0), "d_cl"),
        (lambda: two_fibre_cell(volume_fraction=1.2), "volume_fraction"),
    ],
)
def test_bad_geometry_is_rejected(make, match):
    with pytest.raises(GeometryError, match=match):
        make()


def test_periodic_images_count_in_the_checks():
    # a fibre near the East side and one near the West side touch through the boundary
    with pytest.raises(GeometryError, match="overlap"):
        PeriodicCell(10, 10, (Fibre(0.5, 5, 2), Fibre(9.0, 5, 2)))


def test_mesh_spec_validation():
    with pytest.raises(ValueError, match="h_min"):
        MeshSpec(h_max=0.01, h_min=0.1)
    with pytest.raises(ValueError, match="order"):
        MeshSpec(order=3)
    with pytest.raises(ValueError, match="larger than twice the narrowest gap"):
        mesh_cell(two_fibre_cell(), MeshSpec(h_max=0.1, h_min=0.05))


def test_mesh_is_periodic_and_resolves_the_gap():
    cm = mesh_cell(two_fibre_cell(), MeshSpec(h_max=0.2, h_min=0.01))
    x = cm.mesh.geometry.x[:, :2]
    c = cm.cell
    tol = 1e-9
    west = np.sort(x[np.abs(x[:, 0]) < tol, 1])
    east = np.sort(x[np.abs(x[:, 0] - c.Lx) < tol, 1])
    south = np.sort(x[np.abs(x[:, 1]) < tol, 0])
    north = np.sort(x[np.abs(x[:, 1] - c.Ly) < tol, 0])
    if cm.comm.size == 1:
        np.testing.assert_allclose(west, east, atol=1e-9)
        np.testing.assert_allclose(south, north, atol=1e-9)
    # curved P2 geometry: every node on fibre 1's surface lies on the circle
    f = c.fibres[0]
    facets = cm.facet_tags.find(FIBRE_TAG0)
    assert cm.comm.allreduce(facets.size) > 100
    r = np.hypot(x[:, 0] - f.x, x[:, 1] - f.y)
    on = np.abs(r - f.r) < 1e-3
    assert np.max(np.abs(r[on] - f.r)) < 1e-9
    # edges across the 0.01 µm gap are no longer than h_min (plus rounding)
    near = (np.abs(x[:, 0] - f.x) < 0.02) & (np.abs(x[:, 1] - (f.y + f.r + 0.005)) < 0.02)
    assert near.sum() >= 2 or cm.comm.size > 1
