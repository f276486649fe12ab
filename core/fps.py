"""Farthest point sampling: well-spread samples over a point set (paper, section 3.1)."""

from __future__ import annotations

import numpy as np


def farthest_point_sampling(X, n_samples, *, rng=None, first=None):
    """Pick `n_samples` rows of `X` greedily, each the farthest from those already picked.

    Parameters
    ----------
    X : (n, 3) float
        Points (mesh vertices).
    n_samples : int
        How many to pick; capped at `n`.
    rng : None, int or numpy.random.Generator
        Chooses the first sample when `first` is None.
    first : int, optional
        Index of the first sample.

    Returns
    -------
    idx : (n_samples,) int
        Indices into `X`, in the order picked.
    """
    X = np.asarray(X, dtype=float)
    n = len(X)
    if n == 0:
        raise ValueError("farthest point sampling needs at least one point")
    n_samples = int(min(max(n_samples, 1), n))
    rng = np.random.default_rng(rng)
    if first is None:
        first = int(rng.integers(n))
    # float32 per-coordinate arrays: the inner loop is memory-bound, and this
    # layout is several times faster than (n, 3) float64 at 100k+ points.
    x, y, z = (np.ascontiguousarray(X[:, j] - X[:, j].mean(), dtype=np.float32) for j in range(3))
    idx = np.empty(n_samples, dtype=np.int64)
    idx[0] = first
    dist = np.full(n, np.inf, dtype=np.float32)
    d = np.empty(n, dtype=np.float32)
    tmp = np.empty(n, dtype=np.float32)
    for s in range(1, n_samples):
        i = idx[s - 1]
        np.subtract(x, x[i], out=d)
        np.square(d, out=d)
        np.subtract(y, y[i], out=tmp)
        np.square(tmp, out=tmp)
        d += tmp
        np.subtract(z, z[i], out=tmp)
        np.square(tmp, out=tmp)
        d += tmp
        np.minimum(dist, d, out=dist)
        idx[s] = int(np.argmax(dist))
    return idx
