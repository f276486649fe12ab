"""Which way is up: the axis sign from the geometry, and the transform that stands a piece upright.

An axis of revolution has no sign of its own (`core.axis.Axis` keeps a
canonical one). Pottery is drawn and measured standing on its base with the
opening, at the rim, on top. Two cues vote, each by how
strongly its two ends differ, and a third breaks a tie:

1. **base**: one end holds a floor, surface flat across the axis inside
   the wall in two layers facing opposite ways (outer bottom and inner
   floor; a rim's lip is one layer), confirmed by the section closing over
   the axis when the profile is given: that end is down;
2. **rim**: the finished rim is a horizontal circle, so the surface at the
   rim end reaches its extreme height over a broad range of angles, while a
   break or a cut reaches it at a few angles only: the broader end is up;
3. **opening**: when the first two do not decide, the wider end is up
   (vessels open upward).

`decided_by` names the cue that weighed most.

The upright transform is the archaeological drawing position: the axis on
+Z through the origin, pointing from base to rim, the lowest point of the
piece at z = 0, reached by the smallest rotation (so the piece does not spin
about its axis more than it must).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .axis import Axis, frame_from_axis
from .meshutil import bounding_box_diagonal, face_areas

# A floor face is flat across the axis (|cos| of its normal to the axis above FLAT) and
# nearer the axis than FLOOR_RADIUS of the largest radius (a bowl's wide lip and a
# jar's shoulder are not).
FLAT = 0.8
FLOOR_RADIUS = 0.5
# Share of the present height at each end within which the surface must meet the axis.
END_SHARE = 0.25
# The cues vote with log ratios of floor area (area share) and end coverage (share of
# the circle) between the two ends, each ratio softened by these amounts; a total
# below DECISIVE (a ratio of 1.5) leaves the sign to the opening.
MIN_FLOOR_AREA = 0.0025
MIN_COVERAGE = 0.02
DECISIVE = float(np.log(1.5))


@dataclass(frozen=True)
class Orientation:
    """The vertical of a piece of pottery.

    Attributes
    ----------
    up : (3,) float
        Unit axis direction from base to rim.
    upright : (4, 4) float
        Rigid transform (rotation and translation) that stands the piece
        upright: `up` onto +Z, the axis through the origin, the lowest point
        at z = 0. Apply as `V @ upright[:3, :3].T + upright[:3, 3]`.
    decided_by : str
        The cue that decided the sign: "base", "rim" or "opening".
    """

    up: np.ndarray
    upright: np.ndarray
    decided_by: str

    @property
    def axis(self) -> Axis:
        """The axis in the upright frame: +Z through the origin."""
        return Axis([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])

    def to_json(self):
        return {"up": [float(x) for x in self.up],
                "upright": [[float(x) for x in row] for row in self.upright],
                "decided_by": self.decided_by}


def heights_and_radii(X, axis: Axis, up=None):
    """Height along `up` (default `axis.direction`) from `axis.point`, and radius, of points.

    Parameters
    ----------
    X : (n, 3) float
    axis : Axis
    up : (3,) float, optional
        A unit vector along the axis (either sign).

    Returns
    -------
    h, r : (n,) float
    """
    direction = axis.direction if up is None else np.asarray(up, dtype=float)
    X = np.asarray(X, dtype=float)
    return (X - axis.point) @ direction, axis.distance_to_points(X)


def face_angle_intervals(V, F, axis: Axis):
    """Angular extent of each triangle about the axis.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    axis : Axis

    Returns
    -------
    start : (m,) float
        Start angle in [0, 2 pi).
    span : (m,) float
        Angle covered, in [0, pi]; faces touching the axis get 0 (their
        angle is undefined).
    """
    R = frame_from_axis(axis)
    Q = (np.asarray(V, dtype=float) - axis.point) @ R.T
    theta = np.arctan2(Q[:, 2], Q[:, 0])
    radius = np.hypot(Q[:, 0], Q[:, 2])
    T = theta[F]
    rel = np.angle(np.exp(1j * (T - T[:, :1])))  # wrapped to (-pi, pi]
    lo, hi = rel.min(axis=1), rel.max(axis=1)
    span = hi - lo
    scale = max(float(radius.max()), 1e-300)
    span[(radius[F] < 1e-6 * scale).any(axis=1) | (span > np.pi / 2)] = 0.0
    return np.mod(T[:, 0] + lo, 2 * np.pi), span


def angular_coverage(start, span):
    """Share of the full circle covered by the union of angular intervals.

    Parameters
    ----------
    start : (m,) float
        Interval starts, radians in [0, 2 pi).
    span : (m,) float
        Interval lengths, radians in [0, 2 pi].

    Returns
    -------
    float
        In [0, 1].
    """
    start, span = np.asarray(start, dtype=float), np.asarray(span, dtype=float)
    keep = span > 0
    lo, hi = start[keep], start[keep] + span[keep]
    over = hi > 2 * np.pi  # an interval across angle 0 becomes two
    lo = np.concatenate([lo, np.zeros(int(over.sum()))])
    hi = np.concatenate([np.minimum(hi, 2 * np.pi), hi[over] - 2 * np.pi])
    if len(lo) == 0:
        return 0.0
    order = np.argsort(lo)
    lo, hi = lo[order], hi[order]
    reach = np.maximum.accumulate(hi)
    # A new run of overlapping intervals starts where an interval begins past all before it.
    new_run = np.r_[True, lo[1:] > reach[:-1]]
    run_lo = lo[new_run]
    run_hi = np.maximum.reduceat(hi, np.flatnonzero(new_run))
    return float(np.clip(np.sum(run_hi - run_lo) / (2 * np.pi), 0.0, 1.0))


def end_coverage(V, F, axis: Axis, up, band):
    """Angular coverage of the faces within `band` of the top end along `up`.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    axis : Axis
    up : (3,) float
        Unit direction; the top end is the largest height along it.
    band : float
        Height band, in mesh units.

    Returns
    -------
    float
        In [0, 1].
    """
    h, _ = heights_and_radii(V, axis, up)
    near_top = h[F].max(axis=1) >= h.max() - band
    start, span = face_angle_intervals(V, F[near_top], axis)
    return angular_coverage(start, span)


def axis_sign(V, F, axis: Axis, support_mask=None, profile=None):
    """Decide the direction from base to rim.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    axis : Axis
    support_mask : (n,) bool, optional
        Vertices on the symmetric support; faces with all three vertices in
        it are used (handles and stray parts then do not vote). None uses
        every face.
    profile : core.profile.Profile, optional
        The section about `axis` (heights along `axis.direction`). When
        given, a floor at the end where the section closes over the axis,
        and only there, decides alone.

    Returns
    -------
    up : (3,) float
        `axis.direction` or its negative.
    decided_by : {"base", "rim", "opening"}
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    if support_mask is not None:
        mask = np.asarray(support_mask, dtype=bool)
        if mask.shape != (len(V),):
            raise ValueError(f"support_mask has {mask.size} entries for {len(V)} vertices")
        on = mask[F].all(axis=1)
        if on.sum() >= 50:  # too little support: the whole mesh says more
            F = F[on]
    if len(F) == 0:
        raise ValueError("the mesh has no faces to orient")
    d = axis.direction
    centroids = V[F].mean(axis=1)
    h, r = heights_and_radii(centroids, axis)
    area = face_areas(V, F)
    lo, hi = h.min(), h.max()
    span = max(hi - lo, 1e-300)

    # 1. The floor: surface across the axis, inside the wall, at one end.
    normal = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    across = np.abs(normal @ d) > FLAT * np.maximum(np.linalg.norm(normal, axis=1), 1e-300)
    floor = area * (across & (r < FLOOR_RADIUS * np.percentile(r, 99))) / area.sum()
    facing_up = normal @ d > 0

    def two_layers(end):
        # A floor has an outer and an inner face, facing opposite ways; a lip one.
        return 2 * min(floor[end & facing_up].sum(), floor[end & ~facing_up].sum())

    at_bottom = two_layers(h < lo + END_SHARE * span)
    at_top = two_layers(h > hi - END_SHARE * span)
    base_vote = np.log((at_bottom + MIN_FLOOR_AREA) / (at_top + MIN_FLOOR_AREA))
    if profile is not None:
        # Where the section closes over the axis: a floor, or a neck too narrow to trace.
        P = np.asarray(profile.polygon, dtype=float)
        on_axis = P[:, 0] == 0
        mid = 0.5 * (P[:, 1].min() + P[:, 1].max())
        below, above = (on_axis & (P[:, 1] < mid)).any(), (on_axis & (P[:, 1] > mid)).any()
        if below != above and (base_vote > 0) == below and abs(base_vote) >= DECISIVE:
            return (d if below else -d), "base"

    # 2. The rim: the end reached over the broader range of angles.
    edge = float(np.median(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1)))
    diag = bounding_box_diagonal(V)
    band = min(max(2.0 * edge, 0.01 * diag), 0.1 * span)
    top = end_coverage(V, F, axis, d, band)
    bottom = end_coverage(V, F, axis, -d, band)
    rim_vote = np.log((top + MIN_COVERAGE) / (bottom + MIN_COVERAGE))

    total = base_vote + rim_vote
    if abs(total) >= DECISIVE:
        cue = "base" if base_vote * total >= rim_vote * total else "rim"
        return (d if total > 0 else -d), cue

    # 3. The opening: the wider end.
    end_band = END_SHARE * span
    r_top = np.average(r[h > hi - end_band], weights=area[h > hi - end_band])
    r_bottom = np.average(r[h < lo + end_band], weights=area[h < lo + end_band])
    return (d if r_top >= r_bottom else -d), "opening"


def rotation_onto_z(u):
    """The smallest rotation (3, 3) taking the unit vector `u` onto +Z."""
    u = np.asarray(u, dtype=float)
    u = u / np.linalg.norm(u)
    z = np.array([0.0, 0.0, 1.0])
    c = float(u @ z)
    if c < -1 + 1e-12:  # opposite: half a turn about X
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(u, z)
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + K + K @ K / (1 + c)


def upright_transform(V, axis: Axis, up):
    """The 4x4 rigid transform that stands a piece upright.

    Parameters
    ----------
    V : (n, 3) float
        The piece's vertices (the lowest one along `up` goes to z = 0).
    axis : Axis
    up : (3,) float
        Unit direction from base to rim along the axis.

    Returns
    -------
    (4, 4) float
        `up` onto +Z, the axis onto the Z axis, the lowest point at z = 0.
    """
    up = np.asarray(up, dtype=float)
    up = up / np.linalg.norm(up)
    R = rotation_onto_z(up)
    h, _ = heights_and_radii(V, axis, up)
    foot = axis.point + h.min() * up
    A = np.eye(4)
    A[:3, :3] = R
    A[:3, 3] = -R @ foot
    return A


def orient(V, F, axis: Axis, support_mask=None, profile=None):
    """The orientation of a piece of pottery about its axis.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    axis : Axis
    support_mask : (n,) bool, optional
        Symmetric support (see `axis_sign`).
    profile : core.profile.Profile, optional
        The section about `axis`, for the base cue (see `axis_sign`).

    Returns
    -------
    Orientation

    Raises
    ------
    ValueError
        A support mask of the wrong length or a mesh without faces.
    """
    up, decided_by = axis_sign(V, F, axis, support_mask, profile)
    return Orientation(up=up, upright=upright_transform(V, axis, up), decided_by=decided_by)
