"""Refinement of an axis on its symmetric support, and how well an axis explains a surface.

Every normal line of a surface of revolution meets the axis, so each normal
lies in the meridian plane spanned by the axis and the point. The sine of
the angle between a normal and its meridian plane is minimised with a robust
loss over the supporting vertices, starting from the consensus axis of the
circles. This is not in the paper: its axis is the plain mean of the
clustered circles, which carries their sampling noise. (Pottmann & Randrup's
moment residual n . (a x (p - c)) was tried first: weighting by the radius
let near-spherical bowls drift by tens of degrees.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .axis import Axis
from .fps import farthest_point_sampling
from .meshutil import frame_from_direction, weighted_percentile

MERIDIAN_TOLERANCE_DEG = 10.0
NORMAL_SMOOTHING = 2
# Points nearer the axis than this fraction of the diagonal have no usable
# meridian plane.
NEAR_AXIS = 0.02
# Meridian-angle residual (a sine: 3 degrees) beyond which a point counts as an outlier.
LOSS_SCALE = float(np.sin(np.radians(3.0)))


def vertex_normals(V, F, smoothing=NORMAL_SMOOTHING):
    """Unit vertex normals, area-weighted and smoothed over `smoothing` rings.

    Scanner noise tilts single-vertex normals by several degrees; averaging
    over a couple of rings removes most of it, and on a surface of
    revolution the average of neighbouring normals stays in the meridian
    plane. Vertices of zero-area stars get a zero normal.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    smoothing : int
        Rounds of averaging: each vertex' normal becomes the sum over its
        incident faces of the other corners' normals, plus twice its own.

    Returns
    -------
    (n, 3) float
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    n = len(V)
    # Column by column, with contiguous copies of the coordinates and the
    # face corners: no sparse matrix to build and no strided (m, 3) gathers,
    # which on a million-vertex scan cost more than the arithmetic.
    corners = [np.ascontiguousarray(F[:, j]) for j in range(3)]
    X = [np.ascontiguousarray(V[:, k]) for k in range(3)]

    def per_vertex(face_values):
        return sum(np.bincount(c, weights=face_values, minlength=n) for c in corners)

    u = [x[corners[1]] - x[corners[0]] for x in X]
    w = [x[corners[2]] - x[corners[0]] for x in X]
    # The cross product is twice the area times the unit normal, so its sum
    # per vertex is the area-weighted normal.
    N = _unit_columns([per_vertex(u[1] * w[2] - u[2] * w[1]), per_vertex(u[2] * w[0] - u[0] * w[2]),
                       per_vertex(u[0] * w[1] - u[1] * w[0])])
    if smoothing > 0:
        # A face adds its three corners to each corner; a vertex in k faces
        # thus counts itself k times, so k - 2 copies come off to leave
        # twice its own normal (an interior edge is seen from both of its
        # faces, so a vertex weighs as one interior edge).
        surplus = sum(np.bincount(c, minlength=n) for c in corners) - 2.0
        for _ in range(smoothing):
            N = _unit_columns([per_vertex(x[corners[0]] + x[corners[1]] + x[corners[2]])
                               - surplus * x for x in N])
    return np.column_stack(N)


def _unit_columns(X):
    """The rows of a vector field given as three (n,) columns, scaled to unit length.

    Zero rows stay zero. Returns the three scaled columns.
    """
    norm = np.sqrt(X[0] * X[0] + X[1] * X[1] + X[2] * X[2])
    inverse = np.divide(1.0, norm, out=np.zeros_like(norm), where=norm > 0)
    return [x * inverse for x in X]


def refine_axis(V, N, axis, weights, *, scale, max_points=40000, loss_scale=LOSS_SCALE,
                rng=None):
    """Robust least-squares refinement of `axis` from points and normals.

    The residual of a point is the sine of the angle between its normal and
    its meridian plane, n . t, with t the unit tangent of the point's circle;
    this is the quantity `axis_fit` scores, so refinement and confidence
    agree on what a better axis is.

    Parameters
    ----------
    V : (n, 3) float
        Points.
    N : (n, 3) float
        Unit normals at the points.
    axis : Axis
        Starting axis (must be near the answer: this is a local method).
    weights : (n,) float
        Non-negative weights (support times area); zero rows are ignored.
    scale : float
        Length scale of the object (bounding-box diagonal).
    max_points : int
        Points used at most (a weighted random subset above that).
    loss_scale : float
        Residual (a sine) above which the soft-L1 loss stops growing
        quadratically, so that handles and breaks weigh little.
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Axis
    """
    rng = np.random.default_rng(rng)
    t = _tangents(V, axis)
    radius = np.sqrt(np.einsum("ij,ij->i", t, t))
    w = np.asarray(weights, dtype=float) * (radius > NEAR_AXIS * scale)
    idx = np.flatnonzero(w > 0)
    if len(idx) < 10:
        return axis
    if len(idx) > max_points:
        idx = rng.choice(idx, max_points, replace=False, p=w[idx] / w[idx].sum())
        sw = np.ones(len(idx))
    else:
        sw = np.sqrt(w[idx] / w[idx].mean())
    P = (V[idx] - axis.point) / scale
    Nn = N[idx]
    line = _AxisChart(axis.direction).line

    def residuals(x):
        a, c = line(x)
        t = np.cross(a, P - c)
        t /= np.maximum(np.linalg.norm(t, axis=1), NEAR_AXIS / 2)[:, None]
        return sw * np.einsum("ij,ij->i", Nn, t)

    fit = least_squares(residuals, np.zeros(4), loss="soft_l1", f_scale=loss_scale,
                        x_scale=np.array([0.05, 0.05, 0.05, 0.05]))
    a, c = line(fit.x)
    return Axis(a, axis.point + c * scale)


class _AxisChart:
    """Lines near an axis direction `a0` (unit), four numbers each: tilt and shift.

    ``line(x)`` is the unit direction ``a0`` tilted by ``x[0], x[1]`` along two
    directions normal to it and the point shifted by ``x[2], x[3]`` along them.
    """

    def __init__(self, a0):
        R = frame_from_direction(a0)
        self.a0, self.e1, self.e2 = np.asarray(a0, dtype=float), R[0], -R[2]

    def line(self, x):
        a = self.a0 + x[0] * self.e1 + x[1] * self.e2
        a /= np.linalg.norm(a)
        return a, x[2] * self.e1 + x[3] * self.e2


@dataclass
class AxisFit:
    """How well an axis explains the normals of a surface.

    Attributes
    ----------
    consistency : float
        Area share of the wall-like surface whose normals lie within the
        tolerance of their meridian plane (soft count), in [0, 1].
    informative : float
        Area share of the surface that constrains the axis (normals not
        parallel to it, points off it); flat faces across the axis do not.
    """

    consistency: float
    informative: float


def axis_fit(V, N, areas, axis, *, scale, tolerance_deg=MERIDIAN_TOLERANCE_DEG):
    """Meridian consistency of an axis on a surface (used for the confidence).

    Parameters
    ----------
    V : (n, 3) float
    N : (n, 3) float
        Unit normals.
    areas : (n,) float
        Vertex areas.
    axis : Axis
    scale : float
        Bounding-box diagonal: points closer than 2 % of it to the axis are
        ignored (their meridian plane is ill-defined).

    Returns
    -------
    AxisFit
    """
    a = axis.direction
    t = _tangents(V, axis)
    radius = np.sqrt(np.einsum("ij,ij->i", t, t))
    near_axis = radius < NEAR_AXIS * scale
    t = t / np.where(near_axis, 1.0, radius)[:, None]
    sin_meridian = np.abs(np.einsum("ij,ij->i", N, t))
    # Normals along the axis say nothing about where the axis is.
    along = N @ a
    across = np.sqrt(np.maximum(np.einsum("ij,ij->i", N, N) - along**2, 0.0))
    w = areas * across * ~near_axis
    total = areas.sum()
    if w.sum() <= 0 or total <= 0:
        return AxisFit(0.0, 0.0)
    tol = np.sin(np.radians(tolerance_deg))
    score = np.exp(-((sin_meridian / tol) ** 2))
    return AxisFit(float((w * score).sum() / w.sum()), float(w.sum() / total))


def _tangents(V, axis):
    """a x (p - c) for the points `V` (n, 3): tangent to each point's circle, radius long.

    A matrix product with the cross-product matrix of a: far faster than
    np.cross, or than subtracting the axial part, on a large mesh.
    """
    a = axis.direction
    skew = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return (V - axis.point) @ skew.T


def sphere_likeness(V, N, weights, *, scale, share=0.5):
    """How nearly all normal lines pass through one point (as on a sphere).

    Parameters
    ----------
    V : (n, 3) float
    N : (n, 3) float
        Unit normals.
    weights : (n,) float
    scale : float
        Bounding-box diagonal.
    share : float
        In (0, 1]: the share of the weight whose normal lines `spread` bounds.

    Returns
    -------
    centre : (3,) float
        The point nearest to all normal lines (weighted least squares).
    spread : float
        Distance from `centre` within which the normal lines of `share` of
        the weight pass (the weighted median for 0.5), as a fraction of
        `scale`: near 0 on a sphere, where every axis through the centre fits
        and none can be singled out.
    """
    w = np.asarray(weights, dtype=float)
    # Projector onto the plane normal to each line: |(I - n n^T)(p - c)| is
    # the distance of the line through p along n from c.
    P = np.eye(3)[None] - N[:, :, None] * N[:, None, :]
    A = np.einsum("i,ijk->jk", w, P)
    b = np.einsum("i,ijk,ik->j", w, P, V)
    try:
        centre = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return V.mean(axis=0), np.inf
    dist = np.linalg.norm(np.einsum("ijk,ik->ij", P, V - centre), axis=1)
    return centre, weighted_percentile(dist, w, 100.0 * share) / scale


@dataclass
class ProfileFit:
    """An axis refined on the positions of a piece, and how well they determine it.

    Attributes
    ----------
    axis : Axis
    angle_sd : float
        Standard error of the direction, in degrees (0 when it was held fixed).
    offset_sd : float
        Standard error of the position, as a fraction of the scale.
    rms : float
        Robust RMS distance of the points from the fitted profile, as a
        fraction of the scale.
    """

    axis: Axis
    angle_sd: float
    offset_sd: float
    rms: float


PROFILE_KNOTS = 12
# Distance from the profile (fraction of the diagonal) beyond which the
# soft-L1 loss of the profile fit stops growing quadratically.
PROFILE_LOSS_SCALE = 0.002


def refine_axis_profile(V, N, axis, weights, *, scale, max_points=6000, rng=None,
                        direction=False):
    """Refine `axis` so that the piece's points lie on one profile curve per wall.

    About a true axis every point of a wall has the radius its height
    dictates: r = g(h). With g a piecewise-linear function of the height
    (fitted anew for each trial axis, one for the surface facing away from
    the axis and one for the surface facing it), the distances r - g(h) are
    minimised over the axis with a robust loss. Positions are far less
    noisy than normals, so on a small sherd, whose normals barely converge,
    this places the axis much better than the meridian fit (`refine_axis`).
    Only points whose normal is mostly radial count (walls, not rims or
    break faces).

    Parameters
    ----------
    V : (n, 3) float
    N : (n, 3) float
        Unit normals.
    axis : Axis
        Starting axis (near the answer: a local method).
    weights : (n,) float
        Non-negative weights (support times area).
    scale : float
        Length scale (bounding-box diagonal).
    max_points : int
        Points used at most (a weighted random subset above that).
    rng : None, int or numpy.random.Generator
    direction : bool
        Also refine the direction. Off by default: on a small piece a tilt
        trades against the profile's slope, so the positions fix the
        direction poorly (measured: worse than the normals as often as
        better), while they place the axis well.

    Returns
    -------
    ProfileFit or None
        None when too few wall points remain.
    """
    rng = np.random.default_rng(rng)
    d = V - axis.point
    h0 = d @ axis.direction
    rho = d - np.outer(h0, axis.direction)
    r0 = np.linalg.norm(rho, axis=1)
    facing = np.einsum("ij,ij->i", N, rho) / np.maximum(r0, 1e-12)
    w = np.asarray(weights, dtype=float) * (np.abs(facing) > 0.5) * (r0 > NEAR_AXIS * scale)
    idx = np.flatnonzero(w > 0)
    if len(idx) < 50:
        return None
    if len(idx) > max_points:
        idx = rng.choice(idx, max_points, replace=False, p=w[idx] / w[idx].sum())
    outer = facing[idx] > 0
    # A wall side with too few points gets no profile of its own; its points
    # are left out of the fit altogether (they would have no residual).
    sides = [side for side in (outer, ~outer) if np.count_nonzero(side) >= 20]
    if not sides:
        return None
    kept = np.logical_or.reduce(sides)
    P = (V[idx[kept]] - axis.point) / scale
    sides = [np.flatnonzero(side[kept]) for side in sides]
    a0 = axis.direction
    line = _AxisChart(a0).line
    h_start = P @ a0
    lo, hi = h_start.min(), h_start.max()

    def hat_basis(h):
        t = np.clip((h - lo) / (hi - lo) * (PROFILE_KNOTS - 1), 0, PROFILE_KNOTS - 1 - 1e-9)
        k = np.floor(t).astype(int)
        f = t - k
        B = np.zeros((len(h), PROFILE_KNOTS))
        B[np.arange(len(h)), k] = 1 - f
        B[np.arange(len(h)), k + 1] = f
        return B

    def residuals(x):
        a, c = line(x)
        Q = P - c
        h = Q @ a
        r = np.linalg.norm(Q - np.outer(h, a), axis=1)
        out = np.empty(len(P))
        for s in sides:
            B = hat_basis(h[s])
            # A little smoothing keeps knots without points determined.
            coef = np.linalg.lstsq(np.vstack([B, 1e-3 * np.diff(np.eye(PROFILE_KNOTS), axis=0)]),
                                   np.concatenate([r[s], np.zeros(PROFILE_KNOTS - 1)]),
                                   rcond=None)[0]
            out[s] = r[s] - B @ coef
        return out

    if direction:
        fit = least_squares(residuals, np.zeros(4), loss="soft_l1", f_scale=PROFILE_LOSS_SCALE,
                            x_scale=np.full(4, 0.01))
        x = fit.x
    else:
        fit = least_squares(lambda y: residuals(np.r_[0.0, 0.0, y]), np.zeros(2),
                            loss="soft_l1", f_scale=PROFILE_LOSS_SCALE, x_scale=np.full(2, 0.01))
        x = np.r_[0.0, 0.0, fit.x]
    a, c = line(x)
    res = fit.fun
    dof = max(len(res) - 4 - PROFILE_KNOTS * len(sides), 1)
    sigma2 = float(np.sum(res**2) / dof)
    J = fit.jac
    try:
        cov = np.linalg.inv(J.T @ J) * sigma2
    except np.linalg.LinAlgError:
        cov = np.full((4, 4), np.inf)
    variances = np.diag(cov)
    if direction:
        angle_sd = float(np.degrees(np.sqrt(max(variances[0], 0) + max(variances[1], 0))))
    else:
        angle_sd = 0.0
    offset_sd = float(np.sqrt(max(variances[-2], 0) + max(variances[-1], 0)))
    return ProfileFit(Axis(a, axis.point + c * scale), angle_sd, offset_sd,
                      float(np.sqrt(np.median(res**2))))


@dataclass
class AxisSpread:
    """How far an axis moves when parts of the surface are left out (block jackknife).

    Attributes
    ----------
    angle_sd : float
        Jackknife standard error of the direction, in degrees.
    offset_sd : float
        Jackknife standard error of the position near the surface's
        weighted centroid, as a fraction of the scale.
    """

    angle_sd: float
    offset_sd: float


JACKKNIFE_BLOCKS = 8
# Only points whose normal lies within this angle (degrees, twice the loss
# scale) of their meridian plane about the axis enter the jackknife. A
# handle root or a break rim inside the support (normals 10-40 deg off the
# meridian) pulls the soft-L1 fit a little wherever it is; the patch that
# holds it then moved the axis of a real mug piece by 1.4 deg, as much as the
# patches that fix the axis.
JACKKNIFE_BODY_DEG = 6.0


def meridian_sine(V, N, axis):
    """|sin| of the angle between each normal and its meridian plane about `axis`, (n,).

    Points on the axis (no meridian plane) get 0.
    """
    t = _tangents(V, axis)
    norm = np.sqrt(np.einsum("ij,ij->i", t, t))
    t = np.divide(t, norm[:, None], out=np.zeros_like(t), where=norm[:, None] > 0)
    return np.abs(np.einsum("ij,ij->i", N, t))


def axis_jackknife(V, N, axis, weights, *, scale, blocks=JACKKNIFE_BLOCKS, profile=True,
                   body_deg=JACKKNIFE_BODY_DEG, rng=None):
    """Spread of the axis refinement over a block jackknife of the surface.

    The supported points whose normals the axis explains within `body_deg`
    are split into `blocks` compact patches (nearest of farthest-point
    seeds); the axis is refined on all of them and again without each patch
    in turn, as the detector refines it: the direction and position from the
    normals (`refine_axis`), then, with `profile`, the position from the
    points (`refine_axis_profile`). Leaving out whole patches, not single
    points, keeps the estimate honest where errors are correlated along the
    surface (smoothed normals, a hand-made wobble): the least-squares
    standard errors of a small sherd come out several times too small.

    The patches' deviations are taken from the refinement on all points,
    and how far that lies from `axis` (the start's own pull) is added once:
    taken from `axis` instead, a pull common to every replicate entered the
    sum of squares once per patch (a real mug piece: 0.44 deg of pull read as
    1.2 deg of spread).

    Parameters
    ----------
    V : (n, 3) float
    N : (n, 3) float
        Unit normals.
    axis : Axis
        The axis refined on all points.
    weights : (n,) float
        Non-negative weights (support times area).
    scale : float
        Length scale (bounding-box diagonal).
    blocks : int
    profile : bool
        Refine the position on the points too, as for a piece.
    body_deg : float
        Meridian tolerance (degrees) of the points that enter.
    rng : None, int or numpy.random.Generator

    Returns
    -------
    AxisSpread
        Infinite spreads when too few points are supported to split.
    """
    rng = np.random.default_rng(rng)
    body = meridian_sine(V, N, axis) < np.sin(np.radians(body_deg))
    w = np.asarray(weights, dtype=float) * body
    idx = np.flatnonzero(w > 0)
    if len(idx) < 10 * blocks:
        return AxisSpread(np.inf, np.inf)
    seeds = farthest_point_sampling(V[idx], blocks, rng=rng)
    d2 = ((V[idx][:, None, :] - V[idx][seeds][None, :, :]) ** 2).sum(axis=2)
    block = np.argmin(d2, axis=1)
    centre = np.average(V[idx], axis=0, weights=w[idx])

    def refined(wb):
        a = refine_axis(V, N, axis, wb, scale=scale, rng=rng)
        fit = refine_axis_profile(V, N, a, wb, scale=scale, rng=rng) if profile else None
        return a if fit is None else fit.axis

    whole = refined(w)
    angles, offsets = np.zeros(blocks), np.zeros(blocks)
    for b in range(blocks):
        wb = w.copy()
        wb[idx[block == b]] = 0.0
        a = refined(wb)
        angles[b] = a.angle_to(whole)
        offsets[b] = a.offset_to(whole, centre) / scale
    factor = (blocks - 1) / blocks
    pull_angle, pull_offset = whole.angle_to(axis), whole.offset_to(axis, centre) / scale
    return AxisSpread(float(np.sqrt(factor * np.sum(angles**2) + pull_angle**2)),
                      float(np.sqrt(factor * np.sum(offsets**2) + pull_offset**2)))
