"""Small surfaces of revolution with known profiles, shared by the repair tests."""

import numpy as np
from scipy.spatial import cKDTree

from core.axis import Axis
from core.repair_revolve import revolve_profile

WALL = 0.04


def vase_section(n=80):
    """A vase wall section (r, h), counter-clockwise: base, outer wall, rim, inner wall."""
    h = np.linspace(0.0, 1.0, n)
    r_out = 0.3 + 0.12 * np.sin(1.3 * np.pi * h)
    outer = np.stack([r_out, h], axis=1)
    inner = np.stack([r_out - WALL, h], axis=1)[::-1]
    inner = inner[inner[:, 1] >= WALL]
    bottom = np.stack([np.linspace(0.0, r_out[0], 20, endpoint=False), np.zeros(20)], axis=1)
    top = np.stack([np.linspace(inner[-1, 0], 0.0, 20)[1:], np.full(19, WALL)], axis=1)
    return np.concatenate([bottom, outer, inner, top])


def jitter_angles(V, axis, rng, amount=0.3):
    """Move vertices around the axis by random small angles: irregular, still on the surface."""
    p = V - axis.point
    h = p @ axis.direction
    radial = p - np.outer(h, axis.direction)
    u = np.cross(axis.direction, radial)
    angle = amount * rng.uniform(-1, 1, len(V)) * 2 * np.pi / 100
    return axis.point + np.outer(h, axis.direction) + radial * np.cos(angle)[:, None] + u * np.sin(
        angle
    )[:, None]


def vase_mesh(rng=0, segments=100):
    axis = Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])
    section = vase_section()
    V, F = revolve_profile(section, axis, segments=segments)
    return jitter_angles(V, axis, np.random.default_rng(rng)), F, axis, section


def dense(polygon, n=4000):
    """Points evenly spaced along a closed polygon."""
    P = np.asarray(polygon)
    Q = np.roll(P, -1, axis=0)
    seg = np.linalg.norm(Q - P, axis=1)
    s = np.linspace(0, seg.sum(), n, endpoint=False)
    i = np.searchsorted(np.cumsum(seg), s, side="right")
    t = (s - np.concatenate([[0], np.cumsum(seg)])[i]) / seg[i]
    return P[i] + t[:, None] * (Q[i] - P[i])


def hausdorff(A, B):
    a, b = dense(A), dense(B)
    return max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max())


def section_volume(section):
    """Volume of the solid of revolution of a closed (r, h) polygon (Pappus)."""
    r, h = section[:, 0], section[:, 1]
    r1, h1 = np.roll(r, -1), np.roll(h, -1)
    return float(np.pi * np.sum((r + r1) * (r * h1 - r1 * h)) / 3.0)


def remove_ball(V, F, centre, radius):
    """The mesh without the faces whose centroid lies in a ball (a hole through the wall)."""
    gone = np.linalg.norm(V[F].mean(axis=1) - centre, axis=1) < radius
    kept = F[~gone]
    used, inverse = np.unique(kept.ravel(), return_inverse=True)
    return V[used], inverse.reshape(kept.shape)
