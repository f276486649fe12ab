import igl
import numpy as np
import pytest

from core.completion import CompletionReference, completion_score, occupancy


def box(lo, hi, subdivisions=3):
    """A closed, outward-oriented box mesh, subdivided so that it passes the validator."""
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    V, F = igl.upsample(V, F, subdivisions)
    return np.asarray(lo) + V * (np.asarray(hi) - np.asarray(lo)), F


def sphere(centre, radius, subdivisions=3):
    V, F = box([-1, -1, -1], [1, 1, 1], subdivisions)
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    return np.asarray(centre) + radius * V, F


def test_identical_objects_score_one():
    V, F = sphere([0, 0, 0], 1.0)
    assert completion_score(V, F, V, F, n_points=50_000, rng=0) == 1.0


def test_offset_boxes_score_their_known_overlap_and_symmetrically():
    A = box([0, 0, 0], [1, 1, 1])
    B = box([0.5, 0, 0], [1.5, 1, 1])
    # Intersection 0.5, union 1.5.
    ab = completion_score(*A, *B, n_points=200_000, rng=1)
    ba = completion_score(*B, *A, n_points=200_000, rng=1)
    assert ab == pytest.approx(1 / 3, abs=0.01)
    assert ba == pytest.approx(ab, abs=0.01)


def test_offset_spheres_and_repair_outside_the_reference_box():
    A = sphere([0, 0, 0], 1.0, subdivisions=4)
    B = sphere([1.0, 0, 0], 1.0, subdivisions=4)
    # Two unit spheres one radius apart: the lens has volume 5 pi / 12.
    lens = 5 * np.pi / 12
    ball = 4 * np.pi / 3
    expected = lens / (2 * ball - lens)
    assert completion_score(*A, *B, n_points=300_000, rng=2) == pytest.approx(expected, abs=0.01)
    far = sphere([5.0, 0, 0], 1.0)
    assert completion_score(*A, *far, n_points=100_000, rng=2) == 0.0


def test_overlapping_closed_parts_and_open_surfaces_are_handled():
    V, F = sphere([0, 0, 0], 1.0, subdivisions=4)
    reference = CompletionReference(V, F, n_points=100_000, rng=3)
    # The same solid twice (winding number 2 inside) still scores one.
    double = np.concatenate([V, V]), np.concatenate([F, F + len(V)])
    assert reference.score(*double) == pytest.approx(1.0)
    # A small hole barely changes the occupancy by winding number.
    keep = V[F].mean(axis=1)[:, 2] < 0.97
    assert reference.score(V, F[keep]) > 0.98
    # Occupancy is by winding number: inside points of a box are found.
    points = np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]])
    np.testing.assert_array_equal(occupancy(*box([0, 0, 0], [1, 1, 1]), points), [True, False])


def test_an_open_end_is_decided_by_the_exact_winding_number():
    """A box without its bottom encloses the box: just across the open end, where the fast
    winding number is within a thousandth of one half (and some points come out on the wrong
    side), the exact one decides."""
    V, F = box([0, 0, 0], [1, 1, 1], subdivisions=4)
    open_F = F[V[F].mean(axis=1)[:, 2] > 1e-9]
    rng = np.random.default_rng(5)
    across = np.column_stack([rng.uniform(0.05, 0.95, (4000, 2)), rng.uniform(-1e-3, 1e-3, 4000)])
    inside = occupancy(V, open_F, across, exact=True)
    np.testing.assert_array_equal(inside, across[:, 2] > 0)
    reference = CompletionReference(V, F, n_points=200_000, rng=4)
    assert reference.score(V, open_F) == pytest.approx(1.0, abs=1e-4)


def test_same_seed_same_score():
    A = sphere([0, 0, 0], 1.0)
    B = sphere([0.3, 0, 0], 1.0)
    assert completion_score(*A, *B, n_points=20_000, rng=5) == completion_score(
        *A, *B, n_points=20_000, rng=5
    )
    assert completion_score(*A, *B, n_points=20_000, rng=5) != completion_score(
        *A, *B, n_points=20_000, rng=6
    )


def test_bad_repairs_are_rejected():
    V, F = sphere([0, 0, 0], 1.0)
    reference = CompletionReference(V, F, n_points=10_000, rng=0)
    with pytest.raises(ValueError):
        reference.score(V[:, :2], F)
    with pytest.raises(ValueError):
        reference.score(V, F + len(V))
    assert reference.score(V, np.zeros((0, 3), dtype=int)) == 0.0
