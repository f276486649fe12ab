"""Exact solids of revolution with closed-form measurements: a cylinder cup, a cone frustum,
a hemisphere bowl. Each is a wall section (r, h) from the axis at the base, out along the
base, up the outer wall, over a flat rim and back down the inside to the axis, revolved
about +Y through the origin on a regular grid (`devtools.synthetic.revolved_grid`).
"""

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from core.axis import Axis
from devtools.synthetic import revolved_grid


@dataclass
class Solid:
    V: np.ndarray
    F: np.ndarray
    axis: Axis
    truth: dict


def _polyline(points, step):
    """Points along the straight segments between `points`, about `step` apart."""
    out = []
    for a, b in pairwise(points):
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    out.append(np.asarray(points[-1], float)[None])
    return np.concatenate(out)


def _revolve(section, n_theta):
    V, F, _ = revolved_grid(section, n_theta)
    return V, F


def cylinder_cup(radius=0.5, height=1.0, wall=0.05, n_theta=256, step=0.01):
    """An open cylinder with a flat floor as thick as its wall."""
    R, H, t = radius, height, wall
    section = _polyline([(0, 0), (R, 0), (R, H), (R - t, H), (R - t, t), (0, t)], step)
    V, F = _revolve(section, n_theta)
    truth = {
        "height": H, "rim_diameter_outer": 2 * R, "rim_diameter_inner": 2 * (R - t),
        "base_diameter": 2 * R, "max_diameter": 2 * R, "wall_thickness": t,
        "capacity": np.pi * (R - t) ** 2 * (H - t),
        "material_volume": np.pi * R**2 * H - np.pi * (R - t) ** 2 * (H - t),
    }
    return Solid(V, F, Axis([0, 1, 0], [0, 0, 0]), truth)


def cone_frustum(r_base=0.35, r_rim=0.6, height=0.8, wall=0.05, n_theta=256, step=0.01):
    """A flaring cone frustum (a flower pot): outer wall from `r_base` to `r_rim`.

    The inner wall is the outer one moved inward by `wall` horizontally, so
    the section is `wall` wide at every height; the floor is `wall` thick.
    """
    R0, R1, H, t = r_base, r_rim, height, wall
    slope = (R1 - R0) / H

    def inner(h):
        return R0 + slope * h - t

    section = _polyline([(0, 0), (R0, 0), (R1, H), (inner(H), H), (inner(t), t), (0, t)], step)
    V, F = _revolve(section, n_theta)
    a, b = inner(t), inner(H)
    truth = {
        "height": H, "rim_diameter_outer": 2 * R1,
        # The narrowest inner radius over the top wall thickness.
        "rim_diameter_inner": 2 * inner(H - t),
        "base_diameter": 2 * (R0 + slope * t), "max_diameter": 2 * R1,
        "capacity": np.pi * (H - t) / 3 * (a * a + a * b + b * b),
        "material_volume": np.pi * H / 3 * (R0 * R0 + R0 * R1 + R1 * R1)
        - np.pi * (H - t) / 3 * (a * a + a * b + b * b),
    }
    return Solid(V, F, Axis([0, 1, 0], [0, 0, 0]), truth)


def hemisphere_bowl(radius=0.5, wall=0.05, n_theta=256, n_arc=160):
    """A hemispherical bowl standing on its pole, rim flat at height `radius`."""
    R, t = radius, wall
    phi = np.linspace(0, np.pi / 2, n_arc)
    outer = np.stack([R * np.sin(phi), R - R * np.cos(phi)], 1)  # pole up to the rim
    inner = np.stack([(R - t) * np.sin(phi), R - (R - t) * np.cos(phi)], 1)[::-1]
    rim = _polyline([(R, R), (R - t, R)], 0.01)[1:-1]
    section = np.concatenate([outer, rim, inner])
    V, F = _revolve(section, n_theta)
    truth = {
        "height": R, "rim_diameter_outer": 2 * R,
        "rim_diameter_inner": 2 * np.sqrt((R - t) ** 2 - t**2),
        "base_diameter": 2 * np.sqrt(2 * R * t - t * t), "max_diameter": 2 * R,
        "wall_thickness": t,
        "capacity": 2 / 3 * np.pi * (R - t) ** 3,
        "material_volume": 2 / 3 * np.pi * (R**3 - (R - t) ** 3),
    }
    return Solid(V, F, Axis([0, 1, 0], [0, 0, 0]), truth)


def rigid(V, axis, rng):
    """A random rotation and translation of vertices and axis; returns (V, axis, A)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(rng)
    A = np.eye(4)
    A[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    A[:3, 3] = rng.normal(0, 2, 3)
    return V @ A[:3, :3].T + A[:3, 3], axis.transformed(A), A


def keep_faces(V, F, keep):
    """The sub-mesh on faces `keep` (m,) bool, without unused vertices."""
    F = F[keep]
    used, inverse = np.unique(F.ravel(), return_inverse=True)
    return V[used], inverse.reshape(F.shape)
