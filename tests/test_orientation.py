import numpy as np
import pytest
from solids import cone_frustum, cylinder_cup, keep_faces, rigid

from core.orientation import (
    angular_coverage,
    face_angle_intervals,
    orient,
    rotation_onto_z,
)
from devtools.synthetic import cut_pot, make_pot, random_pose


def true_up(posed, intact):
    """Unit vector from the base to the rim of a posed pot (its intact mesh has +Y up)."""
    y = intact.V[posed.source, 1]
    d = posed.axis.direction
    return d if np.corrcoef(y, posed.V @ d)[0, 1] > 0 else -d


def check_upright(o, V, rim_points):
    A = o.upright
    R = A[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ o.up, [0, 0, 1], atol=1e-12)
    U = V @ R.T + A[:3, 3]
    assert U[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    # The rim is on top.
    assert (rim_points @ R.T + A[:3, 3])[:, 2].min() > 0.9 * U[:, 2].max()
    return U


@pytest.mark.parametrize("kind,keep,seed", [("vase", None, 0), ("bowl", None, 1),
                                            ("jar", 0.5, 2), ("bottle", 0.5, 3),
                                            ("vase", 0.5, 4), ("bowl", 0.25, 5)])
def test_generated_vessels_in_random_poses_stand_upright(kind, keep, seed):
    intact = make_pot(kind, rng=seed, n_vertices=6000)
    piece = intact if keep is None else cut_pot(intact, keep, rng=seed)
    posed = random_pose(piece, rng=seed + 100, noise=0.1)
    o = orient(posed.V, posed.F, posed.axis)
    assert o.up @ true_up(posed, intact) == pytest.approx(1.0)
    rim = posed.V[intact.V[posed.source, 1] > 0.99]
    U = check_upright(o, posed.V, rim)
    # The axis is the Z axis: the revolved surface is centred on it.
    radius = np.hypot(U[:, 0], U[:, 1])
    height = U[:, 2]
    assert posed.axis.distance_to_points(posed.V) == pytest.approx(radius, abs=1e-9)
    assert np.ptp(height) == pytest.approx(np.ptp(posed.V @ posed.axis.direction))


def test_an_upside_down_cup_is_turned_over_by_its_floor():
    cup = cylinder_cup()
    V, axis, A = rigid(cup.V * [1, -1, 1], cup.axis, rng=7)  # mirrored: floor on top
    o = orient(V, cup.F[:, ::-1], axis)
    assert o.decided_by == "base"
    np.testing.assert_allclose(o.up, -(A[:3, :3] @ [0, 1, 0]), atol=1e-12)
    check_upright(o, V, V[cup.V[:, 1] > 1 - 1e-9])


def test_a_rim_sherd_without_base_points_up_at_its_rim():
    cone = cone_frustum()
    # A sherd: a quarter of the circumference, cut obliquely below the rim.
    C = cone.V[cone.F].mean(axis=1)
    theta = np.arctan2(C[:, 2], C[:, 0])
    keep = (np.abs(theta) < np.pi / 4) & (C[:, 1] > 0.45 + 0.3 * np.sin(theta))
    V, F = keep_faces(cone.V, cone.F, keep)
    posed, axis, A = rigid(V, cone.axis, rng=3)
    o = orient(posed, F, axis)
    assert o.decided_by == "rim"
    np.testing.assert_allclose(o.up, A[:3, :3] @ [0, 1, 0], atol=1e-12)
    check_upright(o, posed, posed[V[:, 1] > 0.8 - 1e-9])


def test_the_smallest_rotation_onto_z():
    for u in ([0, 0, 1.0], [0, 0, -1.0], [1.0, 2.0, -0.5]):
        u = np.asarray(u) / np.linalg.norm(u)
        R = rotation_onto_z(u)
        np.testing.assert_allclose(R @ u, [0, 0, 1], atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    # A vector perpendicular to both u and Z does not move.
    u = np.array([1.0, 0, 0])
    np.testing.assert_allclose(rotation_onto_z(u) @ [0, 1.0, 0], [0, 1, 0], atol=1e-12)


def test_angular_coverage_is_the_union_of_intervals_around_the_circle():
    tau = 2 * np.pi
    # Overlapping [0, 0.2] and [0.1, 0.3] of the turn, and [0.9, 1.05] across zero.
    start = np.array([0.0, 0.1, 0.9]) * tau
    span = np.array([0.2, 0.2, 0.15]) * tau
    assert angular_coverage(start, span) == pytest.approx(0.3 + 0.1)
    assert angular_coverage(np.array([]), np.array([])) == 0.0
    cup = cylinder_cup()
    start, span = face_angle_intervals(cup.V, cup.F, cup.axis)
    assert angular_coverage(start, span) == pytest.approx(1.0)
    C = cup.V[cup.F].mean(axis=1)
    third = np.arctan2(C[:, 2], C[:, 0]) % tau < tau / 3
    start, span = face_angle_intervals(cup.V, cup.F[third], cup.axis)
    assert angular_coverage(start, span) == pytest.approx(1 / 3, abs=1 / 256)


def test_a_support_mask_of_the_wrong_length_is_refused():
    cup = cylinder_cup(n_theta=64)
    with pytest.raises(ValueError, match="support_mask"):
        orient(cup.V, cup.F, cup.axis, np.ones(3, dtype=bool))
