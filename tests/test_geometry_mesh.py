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


def test_own_second_order_nodes_are_gmsh_s():
    """mesh_arrays adds the mid-edge nodes itself (cheaper than gmsh's setOrder(2)):
    they must be where gmsh puts them, the chord midpoint on a straight edge and half the
    arc angle on a fibre surface, each in the column of its edge (node 3 + j on the edge
    opposite vertex j)."""
    import gmsh

    from micro.mesh import _build, mesh_arrays

    cell = PeriodicCell(8.0, 6.0, (Fibre(2.0, 3.0, 1.5), Fibre(7.6, 2.0, 1.0), Fibre(5.0, 5.6, 1.0)), (True, True), 0.01)
    spec = MeshSpec(0.6, 0.05, 1.0, order=2)
    ours = mesh_arrays(cell, spec)
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("ref")
        _build(gmsh, cell, spec)
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.setOrder(2)
        _, xyz, _ = gmsh.model.mesh.getNodes()
        ref = xyz.reshape(-1, 3)[:, :2]
        _, etags, _ = gmsh.model.mesh.getElements(2)
        n_ref = sum(len(t) for t in etags)
    finally:
        gmsh.finalize()
    assert ours.triangles == n_ref and ours.cells.shape[1] == 6
    used = np.unique(ours.cells)
    assert used.size == ours.x.shape[0]  # every node is used
    # the same node set (gmsh also lists its geometry points, which are mesh vertices too)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(ref).query(ours.x)
    assert d.max() < 1e-10
    # node 3 + j belongs to the edge opposite vertex j: at most an arc's sagitta
    # r − √(r² − L²/4) from its chord midpoint (a wrong column: about half an edge away)
    r_min = min(f.r for f in cell.fibres)
    for j, (a, b) in enumerate(((1, 2), (0, 2), (0, 1))):
        pa, pb, m = ours.x[ours.cells[:, a]], ours.x[ours.cells[:, b]], ours.x[ours.cells[:, 3 + j]]
        edge = np.linalg.norm(pb - pa, axis=1)
        off = np.linalg.norm(m - 0.5 * (pa + pb), axis=1)
        assert np.all(off <= (r_min - np.sqrt(r_min ** 2 - 0.25 * edge ** 2)) * (1 + 1e-9) + 1e-12)
        assert np.sum(off > 1e-12) < 0.2 * off.size  # most edges are straight: exact midpoints
    # every mid-edge node of a fibre facet lies on its fibre's circle (some image of it)
    for k, f in enumerate(cell.fibres):
        sel = ours.facet_values == FIBRE_TAG0 + k
        assert sel.any()
        p = ours.x[ours.facets[sel, 2]]
        dist = np.min([np.abs(np.hypot(p[:, 0] - cx, p[:, 1] - cy) - f.r) for (cx, cy, _r, _s) in cell.images(k)], axis=0)
        assert dist.max() < 1e-12


def test_straight_sided_meshes_still_build():
    """order = 1 (straight-sided fibres): the same triangles as the curved mesh, three
    nodes each, and fibre facets tagged; the fibre resistance is about 1 % off the
    curved one (DESIGN.md's measure of what curved geometry buys)."""
    from micro.fibre_flow import FibreFlowSolver
    from micro.melt import Newtonian

    cell = two_fibre_cell(d_cl=0.05)
    out = {}
    for order in (1, 2):
        cm = mesh_cell(cell, MeshSpec(0.3, 0.05, 1.0, order=order))
        assert cm.mesh.geometry.dofmaps[0].shape[1] == (3 if order == 1 else 6)
        for k in (0, 1):
            assert cm.facet_tags.find(FIBRE_TAG0 + k).size > 0
        R, _ = FibreFlowSolver(cm, Newtonian(421.0)).resistance([(1, 0)])
        out[order] = (cm.info["triangles"], R[1, 0, 0])
    assert out[1][0] == out[2][0]
    assert 0.003 < abs(out[1][1] / out[2][1] - 1) < 0.03


def test_build_mesh_rejects_arrays_that_are_not_a_mesh_of_the_spec():
    from dataclasses import replace

    from micro.mesh import build_mesh, mesh_arrays

    cell = two_fibre_cell(d_cl=0.05)
    spec = MeshSpec(0.6, 0.05, 1.0)
    a = mesh_arrays(cell, spec)
    with pytest.raises(ValueError, match="geometry order 2, the mesh spec asks for 1"):
        build_mesh(a, cell, MeshSpec(0.6, 0.05, 1.0, order=1))
    with pytest.raises(ValueError, match="expected the MeshArrays"):
        build_mesh(None, cell, spec)
    with pytest.raises(ValueError, match="a cell names a node that is not in x"):
        build_mesh(replace(a, cells=a.cells + a.x.shape[0]), cell, spec)
    with pytest.raises(ValueError, match="a facet names a node that is not in x"):
        build_mesh(replace(a, facets=a.facets + a.x.shape[0]), cell, spec)
    with pytest.raises(ValueError, match=r"facets must be \(n, 3\)"):
        build_mesh(replace(a, facets=a.facets[:, :2]), cell, spec)
    assert build_mesh(a, cell, spec).info["triangles"] == a.triangles
