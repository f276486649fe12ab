"""Small meshes with known geometry shared by the descriptor tests."""

import igl
import numpy as np
import pytest


def icosphere(subdivisions=4, radius=1.0):
    """Unit icosahedron subdivided `subdivisions` times, projected to a sphere."""
    g = (1 + 5**0.5) / 2
    V = np.array(
        [[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
         [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]],
        dtype=float,
    )  # fmt: skip
    F = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
        dtype=np.int64,
    )  # fmt: skip
    for _ in range(subdivisions):
        V, F = igl.upsample(V, F)
    V = radius * V / np.linalg.norm(V, axis=1, keepdims=True)
    return V, np.asarray(F, dtype=np.int64)


def revolved(profile, n_theta):
    """Profile (m, 2) of (radius, height) revolved about +Y on a regular grid.

    Returns V (m * n_theta, 3), F, ring (m * n_theta,) profile index per vertex.
    """
    m = len(profile)
    theta = np.arange(n_theta) * 2 * np.pi / n_theta
    r, y = profile[:, 0], profile[:, 1]
    V = np.stack(
        [np.outer(r, np.cos(theta)), np.repeat(y[:, None], n_theta, 1), np.outer(r, np.sin(theta))],
        axis=-1,
    ).reshape(-1, 3)
    i, j = np.arange(m - 1)[:, None], np.arange(n_theta)[None, :]
    a, b = i * n_theta + j, i * n_theta + (j + 1) % n_theta
    c, d = a + n_theta, b + n_theta
    F = np.concatenate(
        [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)]
    )
    return V, F, np.repeat(np.arange(m), n_theta)


def vase_profile(m):
    y = np.linspace(0.0, 1.0, m)
    return np.column_stack([0.25 + 0.12 * np.sin(2.5 * np.pi * y + 0.6) + 0.08 * y, y])


def keep_faces(V, F, keep):
    """Sub-mesh of the faces where `keep` (m,) is True: V', F', index of each kept vertex."""
    F = F[keep]
    used = np.unique(F)
    new_index = np.full(len(V), -1)
    new_index[used] = np.arange(len(used))
    return V[used], new_index[F], used


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@pytest.fixture(scope="session")
def vase():
    """A revolved vase grid of 3600 vertices (40 rings of 90), near-square cells."""
    return revolved(vase_profile(40), 90)


@pytest.fixture(scope="session")
def sphere():
    """Icosphere of radius 2 with 2562 vertices."""
    return icosphere(4, radius=2.0)
