import numpy as np
import pytest

from core.medoid_clustering import medoid_clustering


def blobs(rng, centers, sizes, spread):
    X = np.concatenate(
        [c + rng.normal(scale=spread, size=(n, 2)) for c, n in zip(centers, sizes, strict=True)]
    )
    truth = np.repeat(np.arange(len(sizes)), sizes)
    return X, truth


def test_finds_the_number_of_clusters_and_drops_small_ones():
    rng = np.random.default_rng(0)
    X, truth = blobs(rng, [(0, 0), (5, 0), (0, 5), (9, 9)], [60, 40, 25, 4], 0.2)
    D = np.linalg.norm(X[:, None] - X[None], axis=2)
    labels, medoids = medoid_clustering(D, alpha=1.0, beta=2.0, min_size=5)
    assert len(medoids) == 3
    # Clusters come out by decreasing size and match the blobs.
    for c, t in enumerate([0, 1, 2]):
        assert np.mean(labels[truth == t] == c) > 0.95
    assert np.all(labels[truth == 3] == -1)
    # Each medoid is a member of its own cluster.
    assert np.array_equal(labels[medoids], np.arange(3))


def test_elements_between_alpha_and_beta_stay_unassigned():
    # Points on a line at 0, 0.1, ..., 0.5 and one at 1.5: with alpha = 0.6 the
    # first six cluster; the last is 1 away from the medoid (< beta = 2), so it
    # neither joins nor starts a cluster.
    x = np.array([0, 0.1, 0.2, 0.3, 0.4, 0.5, 1.5])
    D = np.abs(x[:, None] - x[None])
    labels, medoids = medoid_clustering(D, alpha=0.6, beta=2.0, min_size=2)
    assert list(labels) == [0, 0, 0, 0, 0, 0, -1]
    assert x[medoids[0]] in (0.2, 0.3)


def test_no_cluster_when_everything_is_scattered():
    rng = np.random.default_rng(1)
    X = rng.uniform(0, 100, size=(50, 2))
    D = np.linalg.norm(X[:, None] - X[None], axis=2)
    labels, medoids = medoid_clustering(D, alpha=0.1, beta=0.2, min_size=3)
    assert len(medoids) == 0 and np.all(labels == -1)


def test_bad_arguments():
    with pytest.raises(ValueError):
        medoid_clustering(np.zeros((3, 4)), 0.1, 0.2, 1)
    with pytest.raises(ValueError):
        medoid_clustering(np.zeros((3, 3)), 0.3, 0.2, 1)
