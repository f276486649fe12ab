import igl
import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components
from vessels import remove_ball, vase_mesh

from core.meshutil import is_watertight, occupancy, signed_volume
from core.piece import missing_piece, piece_voxel


@pytest.fixture(scope="module")
def broken_vase():
    V, F, _, _ = vase_mesh(rng=6, segments=90)
    centre, radius = np.array([0.42, 0.55, 0.0]), 0.15
    BV, BF = remove_ball(V, F, centre, radius)
    return V, F, BV, BF, centre, radius


def removed_volume(V, F, centre, radius, rng=0):
    rng = np.random.default_rng(rng)
    pts = centre + rng.uniform(-radius, radius, (200_000, 3))
    pts = pts[np.linalg.norm(pts - centre, axis=1) < radius]
    return occupancy(V, F, pts).mean() * 4 / 3 * np.pi * radius**3


def test_piece_is_watertight_and_fills_the_hole(broken_vase):
    V, F, BV, BF, centre, radius = broken_vase
    PV, PF = missing_piece(V, F, BV, BF)
    assert is_watertight(PF)
    assert igl.is_edge_manifold(PF)[0]
    assert signed_volume(PV, PF) > 0
    # One piece, no slivers along the intact wall.
    adjacency = igl.adjacency_matrix(PF)
    assert connected_components(adjacency, directed=False)[0] == 1
    # It lies where the missing part was and has about its volume (less a
    # clearance of one voxel along the break).
    diag = np.linalg.norm(V.max(0) - V.min(0))
    assert np.linalg.norm(PV - centre, axis=1).max() < radius + 0.01 * diag
    truth = removed_volume(V, F, centre, radius)
    assert 0.7 * truth < signed_volume(PV, PF) < 1.05 * truth


def test_the_piece_follows_the_solid_where_it_meets_air(broken_vase):
    """Away from the break (where the clearance is) the piece's surface is the vase's own,
    not a blurred voxel surface inside it (that one stood a tenth of a voxel off at the
    median and a quarter at the 90th percentile)."""
    V, F, BV, BF = broken_vase[:4]
    PV, PF = missing_piece(V, F, BV, BF)
    assert is_watertight(PF)
    voxel = piece_voxel(V, F)
    away = np.sqrt(igl.point_mesh_squared_distance(PV, BV, BF)[0]) > 2 * voxel
    assert away.sum() > 0.3 * len(PV)
    off = np.sqrt(igl.point_mesh_squared_distance(PV[away], V, F)[0])
    assert np.median(off) < 0.01 * voxel and np.percentile(off, 90) < 0.05 * voxel


def test_nothing_missing_gives_an_empty_piece(broken_vase):
    V, F = broken_vase[:2]
    PV, PF = missing_piece(V, F, V, F)
    assert PV.shape == (0, 3) and PF.shape == (0, 3)


def test_piece_rejects_bad_input(broken_vase):
    V, F, BV, BF = broken_vase[:4]
    with pytest.raises(ValueError):
        missing_piece(V, F, BV[:, :2], BF)
    with pytest.raises(ValueError):
        missing_piece(V, F, BV, BF, voxel=-1.0)
