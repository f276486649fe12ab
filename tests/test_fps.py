import numpy as np
import pytest

from core.fps import farthest_point_sampling


def test_samples_are_spread_better_than_random():
    rng = np.random.default_rng(0)
    X = rng.random((5000, 3))
    idx = farthest_point_sampling(X, 100, rng=1)
    assert len(np.unique(idx)) == 100

    def min_gap(P):
        d = np.linalg.norm(P[:, None] - P[None], axis=2)
        return d[np.triu_indices(len(P), 1)].min()

    assert min_gap(X[idx]) > 3 * min_gap(X[rng.choice(5000, 100, replace=False)])


def test_each_pick_is_the_farthest_from_the_previous_ones():
    X = np.random.default_rng(2).normal(size=(300, 3))
    idx = farthest_point_sampling(X, 20, first=0)
    for s in range(1, 20):
        d = np.linalg.norm(X[:, None] - X[idx[:s]][None], axis=2).min(axis=1)
        assert d[idx[s]] == pytest.approx(d.max(), rel=1e-5)


def test_seeded_and_capped():
    X = np.random.default_rng(3).random((50, 3))
    first = farthest_point_sampling(X, 10, rng=7)
    assert np.array_equal(first, farthest_point_sampling(X, 10, rng=7))
    assert len(farthest_point_sampling(X, 500)) == 50
    with pytest.raises(ValueError):
        farthest_point_sampling(np.zeros((0, 3)), 5)
