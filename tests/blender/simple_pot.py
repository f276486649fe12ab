"""A small broken pot with a handle and a known axis, for the Blender tests.

Used only while the shared generator (`core.synthetic`) is not available.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from core.axis import Axis


def _grid(profile, theta, n_rows):
    """Triangulate a revolved surface on a (row, angle) grid; profile(t) -> (radius, height)."""
    t = np.linspace(0.0, 1.0, n_rows)
    radius, height = profile(t)
    T, R = np.meshgrid(theta, radius)
    _, H = np.meshgrid(theta, height)
    V = np.c_[(R * np.cos(T)).ravel(), H.ravel(), (R * np.sin(T)).ravel()]
    n = len(theta)
    i, j = np.meshgrid(np.arange(n_rows - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    F = np.r_[np.c_[a, a + n, a + 1], np.c_[a + 1, a + n, a + n + 1]]
    return V, F


def broken_pot_with_handle(rng=None, n_theta=90, n_rows=50, kept=1.4 * np.pi):
    """A vase wall (axis +Y through the origin) missing a sector, with a handle.

    Returns V (n, 3), F (m, 3), handle (n,) bool, axis Axis.
    """
    rng = np.random.default_rng(rng)
    theta = np.sort(rng.uniform(0.0, kept, n_theta))
    V, F = _grid(lambda t: (0.5 + 0.15 * np.sin(3.0 * t) + 0.1 * t, 1.5 * t), theta, n_rows)
    # The handle: a tube along a half loop standing out of the wall at angle 0.7 pi.
    phi = 0.7 * np.pi
    u = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 40)
    centre = np.c_[0.62 + 0.3 * np.cos(u), 0.75 + 0.35 * np.sin(u)]
    tube_t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = []
    for k in range(len(u)):
        tangent = np.array([-np.sin(u[k]), np.cos(u[k])])
        normal = np.array([tangent[1], -tangent[0]])
        for a in tube_t:
            rr, hh = centre[k] + 0.05 * np.cos(a) * normal
            off = 0.05 * np.sin(a)
            c, s = np.cos(phi), np.sin(phi)
            ring.append([rr * c - off * s, hh, rr * s + off * c])
    H = np.array(ring)
    m = len(tube_t)
    i, j = np.meshgrid(np.arange(len(u) - 1), np.arange(m), indexing="ij")
    a, b = (i * m + j).ravel(), (i * m + (j + 1) % m).ravel()
    HF = np.r_[np.c_[a, a + m, b], np.c_[b, a + m, b + m]] + len(V)
    handle = np.r_[np.zeros(len(V), bool), np.ones(len(H), bool)]
    return np.r_[V, H], np.r_[F, HF], handle, Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])


def random_world_matrix(rng=None):
    """A 4x4 rotation * uniform scale + translation (a pot keeps its symmetry under it)."""
    rng = np.random.default_rng(rng)
    A = np.eye(4)
    A[:3, :3] = Rotation.random(random_state=rng).as_matrix() * rng.uniform(0.5, 3.0)
    A[:3, 3] = rng.uniform(-5.0, 5.0, 3)
    return A
