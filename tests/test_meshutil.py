import igl
import numpy as np
import pytest
from helpers import box_mesh, sphere_mesh
from solids import cylinder_cup

from core.meshutil import (
    boundary_edge_faces,
    boundary_or_crease_edge_faces,
    bounding_box_diagonal,
    distance_within,
    foot_on_line,
    frame_from_direction,
    is_watertight,
    occupancy,
    ragged_ranges,
    signed_volume,
    smooth_parts,
    split_long_triangles,
    submesh,
    values_on_clean,
    weighted_median,
    weighted_percentile,
    winding_number,
)


def test_bounding_box_diagonal_of_a_box():
    V, _ = box_mesh(size=(1.0, 2.0, 2.0), subdivisions=1)
    assert bounding_box_diagonal(V) == pytest.approx(3.0)
    assert bounding_box_diagonal(V[:1]) == 0.0


def test_signed_volume_of_a_box_and_its_flip():
    V, F = box_mesh(size=(1.0, 2.0, 3.0), subdivisions=2)
    volume = signed_volume(V, F)
    assert abs(volume) == pytest.approx(6.0)
    assert signed_volume(V, F[:, ::-1]) == pytest.approx(-volume)
    # Closed: moving the mesh does not change it.
    assert signed_volume(V + np.array([5.0, -3.0, 7.0]), F) == pytest.approx(volume)


def test_signed_volume_of_a_sphere_is_outward_and_near_4_3_pi():
    V, F = sphere_mesh(4, radius=2.0)
    assert signed_volume(V, F) == pytest.approx(4 / 3 * np.pi * 8, rel=5e-3)


def test_submesh_keeps_faces_and_maps_vertices_back():
    V, F = sphere_mesh(2)
    upper = (V[F][:, :, 2] > 0).all(axis=1)
    sub_V, sub_F, index = submesh(V, F, upper)
    assert len(sub_F) == upper.sum()
    assert np.array_equal(sub_V[sub_F], V[F[upper]])
    assert np.array_equal(sub_V, V[index]) and np.all(np.diff(index) > 0)
    assert (sub_V[:, 2] > 0).all() and len(sub_V) == len(np.unique(F[upper]))
    # Indices select the same faces as the mask; no selection drops unused vertices.
    assert np.array_equal(submesh(V, F, np.flatnonzero(upper))[1], sub_F)
    extra_V = np.vstack([V, [[9.0, 9.0, 9.0]]])
    all_V, all_F, all_index = submesh(extra_V, F)
    assert len(all_V) == len(V) and np.array_equal(all_F, F) and all_index[-1] == len(V) - 1


def test_submesh_of_no_faces_is_empty():
    V, F = sphere_mesh(1)
    sub_V, sub_F, index = submesh(V, F, np.zeros(len(F), dtype=bool))
    assert sub_V.shape == (0, 3) and sub_F.shape == (0, 3) and len(index) == 0


def test_weighted_percentile_matches_repeated_values():
    rng = np.random.default_rng(0)
    x = rng.normal(size=200)
    counts = rng.integers(1, 5, size=200)
    repeated = np.sort(np.repeat(x, counts))
    for q in (0, 10, 50, 90, 100):
        # Integer weights act like repeating each value that many times.
        expected = repeated[max(int(np.ceil(q / 100 * len(repeated))) - 1, 0)]
        assert weighted_percentile(x, counts, q) == expected
    assert weighted_median(x, counts) == weighted_percentile(x, counts, 50)


def test_weighted_median_follows_the_weight():
    x = np.array([3.0, 1.0, 2.0])
    assert weighted_median(x, [1.0, 1.0, 1.0]) == 2.0
    assert weighted_median(x, [10.0, 1.0, 1.0]) == 3.0
    assert weighted_median(x, [0.0, 10.0, 0.0]) == 1.0
    with pytest.raises(ValueError, match="as many weights as values"):
        weighted_median(x, [1.0, 1.0])


@pytest.mark.parametrize("direction", [[0, 1, 0], [1, 0, 0], [0.3, -2.0, 0.5], [1, 1e-9, 0]])
def test_frame_from_direction_is_a_rotation_onto_y(direction):
    R = frame_from_direction(direction)
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    assert np.allclose(R @ unit, [0.0, 1.0, 0.0])


def test_foot_on_line():
    point, direction = np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 1.0])
    assert np.allclose(foot_on_line(point, direction, [5.0, -1.0, 7.0]), [1.0, 2.0, 7.0])
    X = np.random.default_rng(1).normal(size=(10, 3))
    feet = foot_on_line(point, direction, X)
    assert feet.shape == (10, 3)
    assert np.allclose(feet[:, :2], point[:2]) and np.allclose(feet[:, 2], X[:, 2])


def test_occupancy_of_a_sphere_and_of_an_empty_mesh():
    V, F = sphere_mesh(3)
    points = np.array([[0.0, 0.0, 0.0], [0.5, 0.2, -0.3], [1.5, 0.0, 0.0], [0.0, -2.0, 0.0]])
    assert occupancy(V, F, points).tolist() == [True, True, False, False]
    assert not occupancy(V, F[:0], points).any()


def _box_with_a_fanned_top():
    """A closed unit box of small triangles whose top is a fan of long ones from its centre."""
    V, F = box_mesh(subdivisions=3)
    top = (V[F][:, :, 2] > 0.49).all(axis=1)
    F = F[~top]
    loop = igl.boundary_loop(F)
    centre = len(V)
    V = np.vstack([V, [0.0, 0.0, 0.5]])
    fan = np.stack([np.full(len(loop), centre), loop, np.roll(loop, -1)], axis=1)
    # Outward, as the rest of the box: the other way round it would cancel the top's volume.
    if signed_volume(V, np.vstack([F, fan[:, ::-1]])) > signed_volume(V, np.vstack([F, fan])):
        fan = fan[:, ::-1]
    return V, np.vstack([F, fan])


def test_split_long_triangles_keeps_the_surface_and_shortens_every_edge():
    V, F = _box_with_a_fanned_top()
    SV, SF = split_long_triangles(V, F, 0.1)
    edges = np.linalg.norm(SV[SF] - SV[SF][:, [1, 2, 0]], axis=2)
    assert edges.max() <= 0.1 and len(SF) > len(F)
    assert np.allclose(SV[: len(V)], V)
    assert igl.doublearea(SV, SF).sum() == pytest.approx(igl.doublearea(V, F).sum())
    assert signed_volume(SV, SF) == pytest.approx(1.0)
    points = np.random.default_rng(0).uniform(-0.7, 0.7, size=(300, 3))
    exact = igl.winding_number(V, F, points)
    assert np.allclose(igl.winding_number(SV, SF, points), exact, atol=1e-9)
    with pytest.raises(ValueError, match="positive"):
        split_long_triangles(V, F, 0.0)


def test_occupancy_of_a_box_with_long_triangles():
    V, F = _box_with_a_fanned_top()
    points = np.random.default_rng(1).uniform(-0.7, 0.7, size=(2000, 3))
    inside = (np.abs(points) < 0.5).all(axis=1)
    # Points within a hair of the surface are left out: either answer is right there.
    clear = (np.abs(np.abs(points) - 0.5) > 1e-3).all(axis=1)
    assert np.array_equal(occupancy(V, F, points)[clear], inside[clear])


def test_boundary_edge_faces_of_a_closed_and_an_open_mesh():
    V, F = sphere_mesh(2)
    assert not boundary_edge_faces(F, len(V)).any()
    _, sub_F, _ = submesh(V, F, (V[F][:, :, 2] > 0).all(axis=1))
    on_boundary = boundary_edge_faces(sub_F, sub_F.max() + 1)
    # Each boundary edge belongs to one face, and every rim vertex joins two of them.
    rim = np.vstack([sub_F[on_boundary[:, k]][:, [(k + 1) % 3, (k + 2) % 3]] for k in range(3)])
    assert len(rim) == on_boundary.sum() > 0
    degree = np.bincount(rim.ravel())
    assert set(degree[degree > 0].tolist()) == {2}


def test_boundary_or_crease_edge_faces_of_a_box_a_sphere_and_a_cap():
    V, F = box_mesh(subdivisions=2)
    ends = boundary_or_crease_edge_faces(V, F, 60.0)
    # The box's 12 edges, each split in 4, seen from the faces on both sides.
    assert ends.sum() == 12 * 4 * 2
    corners = V[F]
    for k in range(3):
        middle = (corners[:, (k + 1) % 3] + corners[:, (k + 2) % 3]) / 2
        # The middle of an edge along the box's edge lies on two sides of the box at once.
        assert np.array_equal(ends[:, k], (np.abs(middle) > 0.49).sum(axis=1) >= 2)
    assert not boundary_or_crease_edge_faces(V, F, 95.0).any()
    SV, SF = sphere_mesh(2)
    assert not boundary_or_crease_edge_faces(SV, SF, 60.0).any()
    sub_V, sub_F, _ = submesh(SV, SF, (SV[SF][:, :, 2] > 0).all(axis=1))
    assert np.array_equal(boundary_or_crease_edge_faces(sub_V, sub_F, 60.0),
                          boundary_edge_faces(sub_F, len(sub_V)))


def test_smooth_parts_of_a_box_and_of_a_cup_come_apart_at_their_creases():
    V, F = box_mesh(subdivisions=2)
    parts = smooth_parts(V, F, 60.0)
    assert parts.max() + 1 == 6
    normals = igl.per_face_normals(V, F, np.array([0.0, 0.0, 1.0]))
    for c in range(6):  # each part is one side of the box: one normal
        assert np.allclose(normals[parts == c], normals[parts == c][0])
    assert not smooth_parts(V, F, 95.0).any()
    # The cup's section turns at right angles: bottom, outer wall, rim, inner wall, floor.
    cup = cylinder_cup(n_theta=64, step=0.05)
    parts = smooth_parts(cup.V, cup.F, 60.0)
    assert parts.max() + 1 == 5
    c = cup.V[cup.F].mean(axis=1)
    radius = np.hypot(c[:, 0], c[:, 2])
    inner_wall = (np.abs(radius - 0.45) < 0.01) & (c[:, 1] > 0.1) & (c[:, 1] < 0.9)
    outer_wall = (radius > 0.49) & (c[:, 1] > 0.1) & (c[:, 1] < 0.9)
    assert len(np.unique(parts[inner_wall])) == 1 and len(np.unique(parts[outer_wall])) == 1
    assert parts[inner_wall][0] != parts[outer_wall][0]
    assert len(smooth_parts(V, F[:0], 60.0)) == 0


def test_is_watertight_for_a_closed_box_but_not_an_open_or_flipped_one():
    _, F = box_mesh(subdivisions=2)
    assert is_watertight(F)
    assert not is_watertight(F[1:])  # a hole
    assert not is_watertight(np.vstack([F[:1, ::-1], F[1:]]))  # one face against its neighbours
    assert not is_watertight(np.zeros((0, 3), dtype=np.int64))


def test_values_on_clean_take_the_largest_of_the_merged_vertices():
    # Input vertices 0 and 2 merged into cleaned vertex 0; input vertex 3 dropped.
    vertex_map = np.array([0, 1, 0, -1, 2])
    mask = np.array([False, True, True, True, False])
    np.testing.assert_array_equal(values_on_clean(mask, vertex_map, 3), [True, True, False])
    np.testing.assert_array_equal(values_on_clean(mask[[2, 1, 0, 3, 4]], vertex_map, 3),
                                  [True, True, False])  # any, whatever the order
    weights = np.array([0.2, 0.5, 0.7, 9.0, 0.1])
    np.testing.assert_allclose(values_on_clean(weights, vertex_map, 3), [0.7, 0.5, 0.1])
    with pytest.raises(ValueError, match="one value per input vertex"):
        values_on_clean(mask[:4], vertex_map, 3)


def test_ragged_ranges_number_each_run_from_zero_and_skip_empty_runs():
    run, local = ragged_ranges([2, 0, 3])
    assert run.tolist() == [0, 0, 2, 2, 2]
    assert local.tolist() == [0, 1, 0, 1, 2]


def test_winding_number_is_one_inside_a_closed_mesh_zero_outside_and_zero_without_faces():
    V, F = box_mesh()
    centre = V.mean(axis=0)
    points = np.array([centre, centre + 2.0 * (V.max(axis=0) - V.min(axis=0))])
    assert np.allclose(winding_number(V, F, points), [1.0, 0.0], atol=1e-2)
    assert np.array_equal(winding_number(V, F[:0], points), np.zeros(2))


def test_distance_within_is_the_distance_to_the_mesh_up_to_the_reach():
    V, F = sphere_mesh(3)
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(500, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    radii = rng.uniform(0.5, 1.5, 500)
    points = directions * radii[:, None]
    exact = np.sqrt(igl.point_mesh_squared_distance(points, V, F)[0])
    np.testing.assert_allclose(distance_within(V, F, points, 0.2), np.minimum(exact, 0.2))
    # Points far from every triangle, and no points at all.
    far = distance_within(V, F, np.array([[5.0, 0.0, 0.0]]), 0.3)
    assert far.tolist() == [0.3]
    assert distance_within(V, F, np.zeros((0, 3)), 0.3).shape == (0,)
