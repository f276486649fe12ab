import numpy as np
import pytest

from core.ransac_circle import (
    circle_distances,
    circle_through,
    circle_votes,
    fit_circle_lsq,
    ransac_circles,
)


def arc_points(rng, center, normal, radius, n, span=np.pi, noise=0.0):
    normal = normal / np.linalg.norm(normal)
    e1 = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    t = rng.uniform(0, span, n)
    P = center + radius * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)
    return P + rng.normal(scale=noise, size=P.shape)


def test_circle_through_three_points():
    c, r, n = circle_through(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([-1.0, 0, 0]))
    assert np.allclose(c, 0) and r == pytest.approx(1) and np.allclose(np.abs(n), [0, 0, 1])
    _, _, n = circle_through(np.zeros(3), np.ones(3), 2 * np.ones(3))
    assert np.allclose(n, 0)  # collinear: no circle


def test_distance_to_circle():
    P = np.array([[[2.0, 0, 0], [0, 0, 3], [0, 0, 0]]])
    d = circle_distances(P, np.zeros((1, 1, 3)), np.ones((1, 1)), np.array([[[0, 0, 1.0]]]))
    assert np.allclose(d[0, 0], [1, np.sqrt(1 + 9), 1])


def test_votes_count_the_points_within_the_threshold_without_square_roots():
    rng = np.random.default_rng(2)
    P = rng.normal(size=(4, 60, 3))
    centres = rng.normal(size=(4, 30, 3))
    normals = rng.normal(size=(4, 30, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    radii = rng.uniform(0.01, 2.0, size=(4, 30))
    for threshold in (0.05, 0.3, 1.5):  # 1.5 exceeds some radii: the negative branch
        expected = (circle_distances(P, centres, radii, normals) < threshold).sum(axis=2)
        assert np.array_equal(circle_votes(P, centres, radii, normals, threshold), expected)


def _arcs_among_outliers(seed, count=40):
    rng = np.random.default_rng(seed)
    sets, truth = [], []
    for _ in range(count):
        normal = rng.normal(size=3)
        center = rng.normal(size=3)
        P = arc_points(rng, center, normal, rng.uniform(0.3, 1), 200, span=np.pi / 2, noise=0.002)
        outliers = rng.random(200) < 0.4
        P[outliers] = center + rng.normal(size=(outliers.sum(), 3))
        sets.append(P)
        truth.append((center, normal / np.linalg.norm(normal)))
    return np.concatenate(sets), np.arange(200 * count).reshape(count, 200), truth


def test_preselection_finds_circles_with_as_many_votes():
    X, Q, truth = _arcs_among_outliers(5)
    full = ransac_circles(X, Q, 0.01, rng=1)
    quick = ransac_circles(X, Q, 0.01, preselect=48, rng=1)
    assert quick.valid.all()
    # The preselected winner is one of 8 finalists, not the best of all 500:
    # nearly as many votes, and on the true circle.
    assert np.median(quick.inliers / full.inliers) > 0.97
    errors = [np.degrees(np.arccos(min(1, abs(n @ t[1])))) for n, t in zip(quick.normals, truth,
                                                                          strict=True)]
    assert np.median(errors) < 2.0
    assert all(np.linalg.norm(c - t[0]) < 0.05 for c, t in zip(quick.centers, truth, strict=True))


def test_ransac_recovers_arcs_among_outliers():
    X, Q, truth = _arcs_among_outliers(0)
    plain = ransac_circles(X, Q, 0.01, rng=1)
    refined = ransac_circles(X, Q, 0.01, refine=True, rng=1)
    for circles in (plain, refined):
        assert circles.valid.all()
        pairs = list(zip(circles.normals, circles.centers, truth, strict=True))
        errors = [np.degrees(np.arccos(min(1, abs(n @ t[1])))) for n, _, t in pairs]
        assert np.median(errors) < (2.0 if circles is plain else 0.5)
        assert all(np.linalg.norm(c - t[0]) < 0.05 for _, c, t in pairs)
    # Refinement keeps at least the votes RANSAC had.
    assert np.all(refined.inliers >= plain.inliers)


def test_lsq_circle_and_degenerate_sets():
    rng = np.random.default_rng(3)
    P = arc_points(rng, np.array([1.0, 2, 3]), np.array([0, 1.0, 1]), 2.0, 100, span=np.pi / 3)
    c, r, _, ok = fit_circle_lsq(P)
    assert ok and np.allclose(c, [1, 2, 3], atol=1e-8) and r == pytest.approx(2)
    assert not fit_circle_lsq(np.outer(np.arange(10.0), [1, 1, 0]))[3]
    with pytest.raises(ValueError):
        ransac_circles(np.zeros((5, 3)), np.zeros((2, 2), int), 0.1)


def test_seeded():
    rng = np.random.default_rng(4)
    X = arc_points(rng, np.zeros(3), np.array([0, 0, 1.0]), 1, 600, span=2 * np.pi, noise=0.01)
    Q = np.arange(600).reshape(3, 200)
    a, b = ransac_circles(X, Q, 0.02, rng=9), ransac_circles(X, Q, 0.02, rng=9)
    assert np.array_equal(a.normals, b.normals) and np.array_equal(a.inliers, b.inliers)
