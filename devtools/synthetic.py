"""Synthetic damaged pots with a known axis of revolution.

A pot is a closed solid: the outer wall, a rim, the inner wall (the outer
profile offset along its normal by the wall thickness) and a base with an
outer and an inner floor, revolved about +Y through the origin. The surface
is triangulated irregularly, as scans are: rings of jittered vertices whose
count follows the local circumference, zipped together by angle. Handles are
swept tubes stitched into the outer wall (one connected surface); bumps are
local knobs pushed out of the outer wall. Both are marked in `Pot.handle`.

`cut_pot`, `break_pot` (chunks knocked out, break edges left open),
`fracture_pot` (fragments subtracted by an exact boolean: a closed solid with
break faces, as a real broken pot is scanned; `wear_breaks` rounds their edges, as
on an old sherd), `break_band` (a band lost all
round), `shatter_pot` (sherds lost) and `random_pose` then damage and place
the pot while keeping the ground-truth axis and handle mask consistent.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import igl
import numpy as np
from scipy import ndimage
from scipy.integrate import trapezoid
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from core.axis import Axis

KINDS = ("vase", "bowl", "bottle", "jar")

# Outer radius control values (fraction of the height) at fixed fractions of
# the height, each drawn uniformly from its (low, high) range.
_PROFILES = {
    "vase": ([0.0, 0.25, 0.55, 0.8, 1.0],
             [(0.16, 0.24), (0.30, 0.40), (0.24, 0.32), (0.10, 0.15), (0.15, 0.22)]),
    "bowl": ([0.0, 0.35, 0.7, 1.0],
             [(0.45, 0.60), (0.85, 1.00), (1.05, 1.20), (1.15, 1.30)]),
    "bottle": ([0.0, 0.2, 0.45, 0.62, 0.8, 1.0],
               [(0.20, 0.25), (0.30, 0.35), (0.29, 0.34), (0.13, 0.17), (0.08, 0.10),
                (0.09, 0.12)]),
    "jar": ([0.0, 0.3, 0.6, 0.85, 1.0],
            [(0.22, 0.28), (0.38, 0.45), (0.36, 0.42), (0.22, 0.28), (0.25, 0.31)]),
}

# Labels of the pieces of the cross-section, per profile sample.
_FLOOR_OUT, _WALL_OUT, _RIM, _WALL_IN, _FLOOR_IN = range(5)


@dataclass
class Pot:
    """A triangle mesh of a pot with its ground truth.

    Attributes
    ----------
    V : (n, 3) float
        Vertex positions.
    F : (m, 3) int
        Triangles, consistently oriented (outward normals for the intact solid).
    axis : Axis
        The axis of revolution of the pot's body.
    handle : (n,) bool
        True for vertices on handles or bumps, i.e. not on the axially
        symmetric body.
    name : str
        What was made and done to it, e.g. ``"jar, handles=1, cut 0.50"``.
    source : (n,) int
        Index of each vertex in the intact mesh it was cut from (by default
        `arange(n)`): carries per-vertex ground truth, such as the ring index
        of `revolved_grid`, through `cut_pot` and `break_pot`.
    """

    V: np.ndarray
    F: np.ndarray
    axis: Axis
    handle: np.ndarray
    name: str = "pot"
    source: np.ndarray | None = None

    def __post_init__(self):
        if self.source is None:
            self.source = np.arange(len(self.V))


@dataclass
class _Section:
    """The closed cross-section of the solid as an arc-length parametrised polyline.

    `s` (k,) arc length of the samples, `rz` (k, 2) their (radius, height),
    `label` (k,) which piece of the section each sample lies on. The polyline
    starts and ends on the axis (radius 0), so revolving it gives a closed
    surface of genus zero.
    """

    s: np.ndarray
    rz: np.ndarray
    label: np.ndarray

    @property
    def length(self):
        return float(self.s[-1])

    def at(self, s):
        """(radius, height) at arc lengths `s` (any shape) by linear interpolation."""
        s = np.asarray(s, dtype=float)
        return np.stack([np.interp(s, self.s, self.rz[:, 0]), np.interp(s, self.s, self.rz[:, 1])],
                        axis=-1)

    def normal_at(self, s):
        """Outward unit normal (radius, height) of the section at arc lengths `s`."""
        t = np.gradient(self.rz, self.s, axis=0)
        t = np.stack([np.interp(s, self.s, t[:, 0]), np.interp(s, self.s, t[:, 1])], axis=-1)
        t /= np.linalg.norm(t, axis=-1, keepdims=True)
        # The section runs outward along the base, up the outside, down the
        # inside: the solid lies to the left, so the outward normal is on the right.
        return np.stack([t[..., 1], -t[..., 0]], axis=-1)

    def label_at(self, s):
        idx = np.clip(np.searchsorted(self.s, s), 0, len(self.s) - 1)
        return self.label[idx]

    def range_of(self, label):
        """(first, last) arc length of the samples carrying `label`."""
        s = self.s[self.label == label]
        return float(s[0]), float(s[-1])


def _outer_profile(kind, rng):
    """The outer radius r(y) of a random pot of `kind`, height 1, as a spline."""
    heights, ranges = _PROFILES[kind]
    radii = [rng.uniform(lo, hi) for lo, hi in ranges]
    return CubicSpline(heights, radii, bc_type="natural")


def _make_section(kind, wall_thickness, rng, samples=4000):
    """Build the closed cross-section of a pot of `kind` (height 1)."""
    t = float(wall_thickness)
    radius = _outer_profile(kind, rng)
    floor_height = t * rng.uniform(1.2, 2.0)
    y = np.linspace(0.0, 1.0, samples)
    r = np.maximum(radius(y), 2.5 * t)
    outer = np.column_stack([r, y])
    dr = np.gradient(r, y)
    normal = np.column_stack([np.ones_like(y), -dr])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    inner = outer - t * normal
    # The inner wall runs down from the rim and ends exactly on the inner floor.
    r_floor = float(np.interp(floor_height, inner[:, 1], inner[:, 0]))
    inner = np.vstack([inner[inner[:, 1] > floor_height][::-1], [r_floor, floor_height]])

    top_out, top_in = outer[-1], inner[0]
    if rng.random() < 0.7:  # rounded rim: a half circle over the top
        centre = 0.5 * (top_out + top_in)
        start = np.arctan2(*(top_out - centre)[::-1])
        phi = start + np.linspace(0, np.pi, 40)[1:-1]
        rim = centre + 0.5 * t * np.column_stack([np.cos(phi), np.sin(phi)])
    else:  # flat rim
        rim = top_out + np.linspace(0, 1, 12)[1:-1, None] * (top_in - top_out)

    n_floor = 200
    floor_out = np.column_stack([np.linspace(0, r[0], n_floor, endpoint=False), np.zeros(n_floor)])
    floor_in = np.column_stack([np.linspace(r_floor, 0, n_floor + 1)[1:],
                                np.full(n_floor, floor_height)])
    pieces = [floor_out, outer, rim, inner, floor_in]
    rz = np.vstack(pieces)
    label = np.concatenate([np.full(len(p), i) for i, p in enumerate(pieces)])
    keep = np.r_[True, np.linalg.norm(np.diff(rz, axis=0), axis=1) > 1e-12]
    rz, label = rz[keep], label[keep]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(rz, axis=0), axis=1))]

    # Round the corners where the pieces meet (the foot, the inner floor, a
    # flat rim): a jittered triangulation folds over a sharp crease. Resample
    # uniformly, then blend in a Gaussian-smoothed copy near each junction.
    uniform = np.linspace(0, s[-1], 4 * samples)
    step = uniform[1]
    label = label[np.clip(np.searchsorted(s, uniform), 0, len(s) - 1)]
    rz = np.column_stack([np.interp(uniform, s, rz[:, 0]), np.interp(uniform, s, rz[:, 1])])
    sigma = 0.35 * t / step
    smooth = ndimage.gaussian_filter1d(rz, sigma, axis=0, mode="nearest")
    junctions = uniform[np.flatnonzero(np.diff(label)) + 1]
    near = np.exp(-0.5 * ((uniform[:, None] - junctions) / (1.5 * sigma * step)) ** 2).max(axis=1)
    rz = rz + near[:, None] * (smooth - rz)
    rz[[0, -1], 0] = 0.0  # the poles stay on the axis
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(rz, axis=0), axis=1))]
    if np.any(inner[:, 0] <= 0.5 * t):
        raise ValueError("the wall is too thick for this profile")
    return _Section(s=s, rz=rz, label=label)


def _zip_rings(a_idx, a_ang, b_idx, b_ang):
    """Triangulate the band between two closed rings of vertices.

    Parameters
    ----------
    a_idx, b_idx : (na,), (nb,) int
        Vertex indices of the rings, in increasing angle order.
    a_ang, b_ang : (na,), (nb,) float
        Angular parameter of each vertex (radians, increasing, span < 2 pi).

    Returns
    -------
    (na + nb, 3) int, minus triangles that collapse (a ring of one vertex
    gives a fan). Winding: (a_i, b_j, next) for each step.
    """
    na, nb = len(a_idx), len(b_idx)
    base = a_ang[0]
    rel_b = np.mod(b_ang - base, 2 * np.pi)
    start = int(np.argmin(rel_b))
    b_idx = np.roll(b_idx, -start)
    rel_b = np.roll(rel_b, -start)
    rel_b[rel_b < rel_b[0]] += 2 * np.pi
    rel_a = a_ang - base
    # Each step advances the ring whose next vertex comes first in angle.
    events = np.concatenate([np.r_[rel_a[1:], 2 * np.pi], np.r_[rel_b[1:], rel_b[0] + 2 * np.pi]])
    is_a = np.r_[np.ones(na, bool), np.zeros(nb, bool)]
    order = np.argsort(events, kind="stable")
    is_a = is_a[order]
    i = np.r_[0, np.cumsum(is_a)[:-1]]
    j = np.r_[0, np.cumsum(~is_a)[:-1]]
    ai, bj = a_idx[i % na], b_idx[j % nb]
    third = np.where(is_a, a_idx[(i + 1) % na], b_idx[(j + 1) % nb])
    tri = np.column_stack([ai, bj, third])
    ok = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    return tri[ok]


def _revolve_section(section, spacing, irregular, rng):
    """Revolve `section` into rings of vertices about +Y and zip them together.

    Returns V (n, 3), F (m, 3), s (n,) arc length and theta (n,) angle of each vertex.
    """
    L = section.length
    # Rings per unit arc length: the nominal spacing, varied smoothly along
    # the section when irregular (scans are denser in places, by up to about
    # +-25 %), and refined where the section turns sharply (the rim, the
    # foot) so that no two rings are more than ~30 degrees apart there.
    grid = np.linspace(0, L, 4000)
    nominal = np.ones_like(grid) / spacing
    if irregular:
        phase = rng.uniform(0, 2 * np.pi, 3)
        freq = rng.uniform(1, 4, 3) * 2 * np.pi / L
        nominal *= 1 + 0.25 * np.mean(np.sin(freq[:, None] * grid + phase[:, None]), axis=0)
    density = np.maximum(nominal, _section_curvature(section, grid, spacing) / 0.5)
    arc = np.r_[0, np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(grid))]
    n_rings = max(3, round(arc[-1]))
    ring_s = np.interp(np.linspace(0, arc[-1], n_rings + 1), arc, grid)
    ring_r = section.at(ring_s)[:, 0]
    gaps = np.diff(ring_s)
    local = np.r_[gaps[0], np.minimum(gaps[1:], gaps[:-1]), gaps[-1]]

    # Vertices along a ring follow the nominal spacing: where rings crowd
    # around a sharp turn the triangles stretch along it, as after decimation.
    along = 1.0 / np.interp(ring_s, grid, nominal)
    if irregular:
        counts = np.maximum(3, np.round(2 * np.pi * ring_r / along)).astype(int)
    else:
        counts = np.full(len(ring_s), max(3, round(2 * np.pi * ring_r.mean() / spacing)))
    counts[[0, -1]] = 1  # the two poles on the axis
    ring = np.repeat(np.arange(len(ring_s)), counts)
    first = np.r_[0, np.cumsum(counts)[:-1]]
    j = np.arange(len(ring)) - first[ring]
    phase = np.zeros(len(ring_s))
    s_jitter = np.zeros(len(ring))
    th_jitter = np.zeros(len(ring))
    if irregular:
        phase = rng.uniform(0, 2 * np.pi, len(ring_s))
        s_jitter = local[ring] * rng.uniform(-0.2, 0.2, len(ring))
        th_jitter = rng.uniform(-0.3, 0.3, len(ring))
    inner_vertex = (ring > 0) & (ring < len(ring_s) - 1)
    phase[[0, -1]] = 0.0
    s_jitter[~inner_vertex] = 0.0
    th_jitter[~inner_vertex] = 0.0
    bounds = np.r_[0, np.cumsum(counts)]
    # Jitter can fold a triangle over; where it does, the vertices involved
    # go back to their ring's regular positions (which never fold) and the
    # rings are zipped again.
    for _ in range(6):
        s = ring_s[ring] + s_jitter
        theta = phase[ring] + 2 * np.pi * (j + th_jitter) / counts[ring]
        rings = [np.arange(bounds[k], bounds[k + 1]) for k in range(len(ring_s))]
        F = np.vstack([_zip_rings(a, theta[a], b, theta[b])
                       for a, b in pairwise(rings)])
        rz = section.at(s)
        V = np.column_stack([rz[:, 0] * np.cos(theta), rz[:, 1], rz[:, 0] * np.sin(theta)])
        folded = _folded_faces(V, F, section.normal_at(s), theta)
        if not folded.any():
            break
        bad = np.unique(F[folded])
        s_jitter[bad] = 0.0
        th_jitter[bad] = 0.0
    return V, F, s, theta


def _section_curvature(section, s, spacing):
    """|curvature| of the section at arc lengths `s`, smoothed over about `spacing`."""
    d = np.diff(section.rz, axis=0)
    turn = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    mid = 0.5 * (section.s[1:] + section.s[:-1])
    kappa = np.abs(np.gradient(turn, mid))
    step = float(np.median(np.diff(mid)))
    kappa = ndimage.gaussian_filter1d(kappa, max(1.0, 0.5 * spacing / step), mode="nearest")
    return np.interp(s, mid, kappa)


def _folded_faces(V, F, normal_rz, theta, min_cos=0.3):
    """Faces whose normal disagrees with the exact surface normal of the section.

    The zipped triangulation has one consistent winding, so the sign is that
    of the majority; a face more than about 70 degrees off is folded.
    """
    exact = np.column_stack([normal_rz[:, 0] * np.cos(theta), normal_rz[:, 1],
                             normal_rz[:, 0] * np.sin(theta)])
    exact = exact[F].sum(axis=1)
    exact /= np.maximum(np.linalg.norm(exact, axis=1, keepdims=True), 1e-300)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    cos = np.einsum("ij,ij->i", n, exact)
    return np.sign(np.median(cos)) * cos < min_cos


def _signed_volume(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _outward(V, F):
    """Orient `F` consistently with outward normals (positive enclosed volume)."""
    F, _ = igl.bfs_orient(np.ascontiguousarray(F, dtype=np.int64))
    if _signed_volume(V, F) < 0:
        F = F[:, ::-1]
    return np.ascontiguousarray(F)


def _section_point(section, s, theta):
    """3D point and outward normal of the revolved section at (s, theta)."""
    r, y = section.at(s)
    nr, ny = section.normal_at(np.array([s]))[0]
    c, si = np.cos(theta), np.sin(theta)
    return np.array([r * c, y, r * si]), np.array([nr * c, ny, nr * si])


def _add_bumps(V, s, theta, section, count, wall_thickness, rng):
    """Push `count` smooth knobs out of the outer wall; return new V and the bump mask."""
    V = V.copy()
    mask = np.zeros(len(V), dtype=bool)
    outer = section.label_at(s) == _WALL_OUT
    lo, hi = section.range_of(_WALL_OUT)
    rz_n = section.normal_at(s)
    normal = np.column_stack([rz_n[:, 0] * np.cos(theta), rz_n[:, 1], rz_n[:, 0] * np.sin(theta)])
    for _ in range(count):
        sigma = rng.uniform(0.03, 0.06)
        height = wall_thickness * rng.uniform(0.6, 1.2)
        margin = min(3 * sigma, 0.3 * (hi - lo))
        centre, _ = _section_point(section, rng.uniform(lo + margin, hi - margin),
                                   rng.uniform(0, 2 * np.pi))
        d2 = np.sum((V - centre) ** 2, axis=1)
        lift = np.where(outer, height * np.exp(-d2 / (2 * sigma**2)), 0.0)
        V += lift[:, None] * normal
        # Below 5 % of its height a knob is indistinguishable from the body.
        mask |= lift > 0.05 * height
    return V, mask


def _handle_curve(section, s_top, s_bottom, theta, gap, thickness, rng):
    """Centre line (k, 3) of a handle from `s_top` to `s_bottom` in the half-plane `theta`.

    The curve must clear the wall and bend no tighter than 1.5 times the
    tube's half `thickness` in its plane (a bend tighter than the thickness
    folds the tube's inner side).
    """
    p_top, n_top = _section_point(section, s_top, theta)
    p_bot, n_bot = _section_point(section, s_bottom, theta)
    a, b = p_top + gap * n_top, p_bot + gap * n_bot
    span = np.linalg.norm(a - b)
    reach_top, reach_bot = span * rng.uniform(0.3, 0.6, 2)
    for _ in range(8):
        ctrl = np.array([a, a + reach_top * n_top, b + reach_bot * n_bot, b])
        u = np.linspace(0, 1, 400)[:, None]
        curve = ((1 - u) ** 3 * ctrl[0] + 3 * (1 - u) ** 2 * u * ctrl[1]
                 + 3 * (1 - u) * u**2 * ctrl[2] + u**3 * ctrl[3])
        # The middle of the handle must stay clear of the wall.
        radius = np.hypot(curve[:, 0], curve[:, 2])
        body_r = np.interp(curve[:, 1], *section.rz[section.label == _WALL_OUT][:, ::-1].T)
        middle = slice(40, -40)
        d1 = np.gradient(curve, axis=0)
        d2 = np.gradient(d1, axis=0)
        bend = np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3
        if np.all(radius[middle] > body_r[middle] + 2 * gap) and bend.max() < 1 / (1.5 * thickness):
            return curve
        reach_top, reach_bot = 1.3 * reach_top, 1.3 * reach_bot
    raise ValueError("could not route a handle clear of the wall")


def _add_handle(V, F, labels, section, spacing, wall_thickness, irregular, rng, theta_h):
    """Sweep a tube from neck to belly and stitch its ends into the outer wall.

    `labels` (n,) holds the section piece of each vertex (-1 off the body).
    Returns V, F, labels with the handle appended; the vertices inside the
    two holes are left unreferenced.
    """
    lo, hi = section.range_of(_WALL_OUT)
    wall = hi - lo
    s_top = lo + wall * rng.uniform(0.72, 0.85)
    s_bottom = lo + wall * rng.uniform(0.30, 0.50)
    # Handles are thicker than thin walls but stay slender beside thick
    # ones, and span a few triangles even on coarse meshes (their footprint
    # must contain vertices).
    half_width = max(min(wall_thickness, 0.05), 0.035, 1.2 * spacing) * rng.uniform(1.0, 1.6)
    half_depth = half_width * rng.uniform(0.7, 1.0)  # across: strap handles are flatter
    # (half_width runs along the circumference)
    gap = 1.5 * spacing
    curve = _handle_curve(section, s_top, s_bottom, theta_h, gap, half_depth, rng)

    seg = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    arc = np.r_[0, np.cumsum(seg)]
    n_rings = max(4, round(arc[-1] / spacing))
    at = np.linspace(0, arc[-1], n_rings + 1)
    centre = np.column_stack([np.interp(at, arc, curve[:, i]) for i in range(3)])
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    side = np.array([-np.sin(theta_h), 0.0, np.cos(theta_h)])  # the curve's plane normal
    across = np.cross(tangent, side)
    perimeter = np.pi * (3 * (half_width + half_depth)
                         - np.sqrt((3 * half_width + half_depth) * (half_width + 3 * half_depth)))
    n_around = max(12, round(perimeter / spacing))

    base = len(V)
    tube_pts, rings_idx, rings_ang = [], [], []
    for k in range(n_rings + 1):
        j = np.arange(n_around, dtype=float)
        if irregular:
            phi = 2 * np.pi * (j + rng.uniform(-0.3, 0.3, n_around)) / n_around
            phi += rng.uniform(0, 2 * np.pi / n_around)
        else:
            phi = 2 * np.pi * j / n_around
        pts = (centre[k] + half_width * np.cos(phi)[:, None] * side
               + half_depth * np.sin(phi)[:, None] * across[k])
        tube_pts.append(pts)
        rings_idx.append(base + k * n_around + np.arange(n_around))
        rings_ang.append(phi)
    tube_F = [_zip_rings(rings_idx[k], rings_ang[k], rings_idx[k + 1], rings_ang[k + 1])
              for k in range(n_rings)]
    V = np.vstack([V, *tube_pts])

    # Open an elliptical hole in the outer wall under each end and zip the
    # hole's rim to the end ring of the tube.
    outer_face = np.all(labels[F] == _WALL_OUT, axis=1)
    keep = np.ones(len(F), dtype=bool)
    holes = []
    for end, s_end in ((0, s_top), (n_rings, s_bottom)):
        p, n = _section_point(section, s_end, theta_h)
        rel = V[:base] - p
        u, v = rel @ side / half_width, rel @ across[end] / half_depth
        inside = (u**2 + v**2 < 1.0) & (np.abs(rel @ n) < half_width)
        hole = outer_face & np.any(inside[F], axis=1)
        keep &= ~hole
        holes.append((end, p, hole))

    body_F = F[keep]
    loops = [np.asarray(lp) for lp in igl.boundary_loop_all(np.ascontiguousarray(body_F))]
    if len(loops) != 2:
        raise ValueError("a handle's footprint did not open exactly one hole per end")
    new_F = [body_F, *tube_F]
    for end, p, hole in holes:
        hole_vertices = np.unique(F[hole])
        loop = max(loops, key=lambda lp: np.isin(lp, hole_vertices).sum())
        rel = V[loop] - p
        # Same (side, across) frame as the end ring, so both turn the same way.
        ang = np.arctan2(rel @ across[end] / half_depth, rel @ side / half_width)
        loop, param = _loop_parameter(V[loop], loop, ang)
        new_F.append(_zip_rings(loop, param, rings_idx[end], rings_ang[end]))
    labels = np.r_[labels, np.full(len(V) - base, -1)]
    return V, np.vstack(new_F), labels


def _loop_parameter(P, loop, ang):
    """An increasing angular parameter for a closed loop of vertices.

    The loop is made to turn counter-clockwise in `ang`; then its cumulative
    edge length, scaled to 2 pi and started at the first vertex's angle,
    parametrises it. Jagged hole rims are not star-shaped enough for raw
    angles to increase everywhere, but their length fraction always does.

    Returns the (possibly reversed) loop and its parameter.
    """
    turn = np.sum(np.angle(np.exp(1j * np.diff(np.r_[ang, ang[0]]))))
    if turn < 0:
        P, loop, ang = P[::-1], loop[::-1], ang[::-1]
    seg = np.linalg.norm(np.diff(np.vstack([P, P[:1]]), axis=0), axis=1)
    return loop, ang[0] + 2 * np.pi * np.r_[0, np.cumsum(seg[:-1])] / seg.sum()


def make_pot(kind="vase", *, rng=None, n_vertices=20000, wall_thickness=0.04, handles=0,
             bumps=0, irregular=True, noise=0.0, imperfection=0.0):
    """Make an intact pot: a closed, consistently oriented solid with a known axis.

    Parameters
    ----------
    kind : {"vase", "bowl", "bottle", "jar"}
        Family of the random outer profile (a spline through a few random
        radii at fixed heights).
    rng : None, int or numpy.random.Generator
        Seed or generator; the same seed gives the same pot.
    n_vertices : int
        Approximate number of vertices.
    wall_thickness : float
        Wall thickness as a fraction of the pot's height (the height is 1).
    handles : int
        Number of handles: swept tubes with an elliptical section from the
        neck to the belly, stitched into the outer wall.
    bumps : int
        Number of smooth knobs pushed out of the outer wall.
    irregular : bool
        Irregular triangulation (varying ring spacing, ring counts following
        the circumference, jittered vertices). False gives a regular
        (theta, height) grid with the same number of vertices per ring.
    noise : float
        Standard deviation of displacement along vertex normals, as a
        fraction of the mean edge length.
    imperfection : float
        Hand-made irregularity as a fraction of the radius: an oval section
        (cos 2 theta) and a slow wobble (three lobes turning with height),
        each of this amplitude. Both average out around the axis, so +Y
        remains the best axis of revolution. 0 gives an exact surface of
        revolution.

    Returns
    -------
    Pot
        Axis +Y through the origin; the base sits at height 0, the rim at 1.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown pot kind {kind!r}; use one of {', '.join(KINDS)}")
    if n_vertices < 500:
        raise ValueError("n_vertices must be at least 500")
    if not 0 < wall_thickness <= 0.15:
        raise ValueError("wall_thickness must lie in (0, 0.15] (fraction of the height)")
    rng = np.random.default_rng(rng)
    section = _make_section(kind, wall_thickness, rng)
    area = trapezoid(2 * np.pi * section.rz[:, 0], section.s)
    spacing = np.sqrt(area / n_vertices)
    V, F, s, theta = _revolve_section(section, spacing, irregular, rng)
    V, mask = _add_bumps(V, s, theta, section, int(bumps), wall_thickness, rng)
    labels = section.label_at(s)
    start = rng.uniform(0, 2 * np.pi)
    for i in range(int(handles)):
        for attempt in range(5):  # a rare footprint or route fails: draw another
            theta_h = start + 2 * np.pi * i / handles + rng.uniform(-0.3, 0.3)
            try:
                V, F, labels = _add_handle(V, F, labels, section, spacing, wall_thickness,
                                           irregular, rng, theta_h)
                break
            except ValueError as err:
                if attempt == 4:
                    raise ValueError(
                        f"could not attach handle {i + 1} of {handles} ({err}); the mesh is "
                        f"too coarse for it: use more than {n_vertices} vertices"
                    ) from err
    mask = np.r_[mask, labels[len(mask):] < 0]
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    new_index = np.cumsum(used) - 1
    V, F, mask = V[used], new_index[F], mask[used]
    F = _outward(V, F)
    if imperfection > 0:
        V = _hand_made(V, imperfection, rng)
    parts = [f"handles={handles}"] * bool(handles) + [f"bumps={bumps}"] * bool(bumps)
    parts += [f"imperfection {imperfection:g}"] * bool(imperfection > 0)
    pot = Pot(V=V, F=F, axis=Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0]), handle=mask,
              name=", ".join([kind, *parts]))
    return add_noise(pot, noise, rng) if noise > 0 else pot


def pot_section(kind="vase", *, rng=None, wall_thickness=0.04):
    """The exact wall section of the pot that `make_pot` makes with the same arguments.

    Parameters
    ----------
    kind : {"vase", "bowl", "bottle", "jar"}
    rng : None or int
        The seed given to `make_pot` (the section is the first thing drawn).
    wall_thickness : float

    Returns
    -------
    (k, 2) float
        Closed section (radius, height) about +Y, counter-clockwise (the
        wall to the left), from the base centre out, up the outside, over the
        rim and down the inside to the floor's centre; the last edge runs
        down the axis.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown pot kind {kind!r}; use one of {', '.join(KINDS)}")
    return _make_section(kind, wall_thickness, np.random.default_rng(rng)).rz.copy()

def _hand_made(V, amount, rng):
    """Warp space smoothly so the pot is slightly oval and wobbly about +Y."""
    theta = np.arctan2(V[:, 2], V[:, 0])
    oval_at, lobes_at, twist = rng.uniform(0, 2 * np.pi, 3)
    factor = (1 + amount * np.cos(2 * (theta - oval_at))
              + amount * np.sin(3 * theta + lobes_at + twist * V[:, 1]))
    return np.column_stack([V[:, 0] * factor, V[:, 1], V[:, 2] * factor])


def add_noise(pot, amount, rng=None):
    """Displace vertices along their normals by Gaussian noise.

    Parameters
    ----------
    pot : Pot
    amount : float
        Standard deviation as a fraction of the mean edge length.
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Pot
    """
    rng = np.random.default_rng(rng)
    N = igl.per_vertex_normals(pot.V, pot.F)
    N = np.nan_to_num(N)
    sigma = amount * igl.avg_edge_length(pot.V, pot.F)
    V = pot.V + rng.normal(0.0, sigma, len(pot.V))[:, None] * N
    return Pot(V=V, F=pot.F.copy(), axis=pot.axis, handle=pot.handle.copy(),
               name=f"{pot.name}, noise {amount:g}", source=pot.source.copy())


def _face_areas(V, F):
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def _keep_faces(pot, keep, name, min_part=0.01):
    """The sub-mesh of `pot` on faces `keep`, without crumbs and unused vertices.

    Connected parts with less than `min_part` of the kept area are dropped:
    a scan would not hold such crumbs.
    """
    F = pot.F[keep]
    if len(F) == 0:
        raise ValueError("nothing of the pot remains")
    area = _face_areas(pot.V, F)
    _, comp = igl.facet_components(np.ascontiguousarray(F, dtype=np.int64))
    part_area = np.bincount(comp, weights=area)
    F = F[part_area[comp] >= min_part * area.sum()]
    used = np.zeros(len(pot.V), dtype=bool)
    used[F.ravel()] = True
    new_index = np.cumsum(used) - 1
    return Pot(V=pot.V[used], F=new_index[F], axis=pot.axis, handle=pot.handle[used],
               name=f"{pot.name}, {name}", source=pot.source[used])


def cut_pot(pot, keep=0.5, rng=None):
    """Cut the pot with a large, randomly placed cube, leaving about `keep` of its area.

    The cube (side = bounding-box diagonal, random orientation) is slid along
    a random direction through the pot until the area outside it is `keep`
    of the whole; the faces inside are removed, as for the paper's partial
    objects (which kept a fraction of the volume; here it is the area).
    Separate parts with less than 1 % of the remaining area (crumbs, such
    as a sliver of handle) are dropped with their vertices.

    Parameters
    ----------
    pot : Pot
    keep : float in (0, 1)
        Fraction of surface area to keep.
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Pot
    """
    if not 0 < keep < 1:
        raise ValueError("keep must lie strictly between 0 and 1")
    rng = np.random.default_rng(rng)
    V, F = pot.V, pot.F
    lo, hi = V.min(axis=0), V.max(axis=0)
    diag = np.linalg.norm(hi - lo)
    centre = 0.5 * (lo + hi)
    R = Rotation.random(random_state=rng).as_matrix()
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    area = _face_areas(V, F)
    local = (V[F].mean(axis=1) - centre) @ R  # face centroids in the cube's frame
    local_dir = direction @ R
    half = 0.5 * diag

    def kept(t):
        return np.any(np.abs(local - t * local_dir) > half, axis=1)

    a, b = 0.0, 2.0 * diag  # at 0 the cube holds everything, at 2 diag nothing
    for _ in range(50):
        mid = 0.5 * (a + b)
        if area[kept(mid)].sum() < keep * area.sum():
            a = mid
        else:
            b = mid
    return _keep_faces(pot, kept(b), f"cut {keep:.2f}")


def break_pot(pot, fragments=1, size=0.2, rng=None):
    """Knock rough chunks out of the pot.

    Each chunk removes the faces inside a blob around a random surface point:
    a sphere of radius `size` times the bounding-box diagonal whose radius is
    perturbed by random low and high frequency waves over the direction, so
    the break line is irregular and noisy. A chunk larger than the wall
    thickness goes through both walls. The break edges stay open, as in a
    scan of the surface (no fracture faces are made). Separate parts with
    less than 1 % of the remaining area are dropped.

    Parameters
    ----------
    pot : Pot
    fragments : int
        Number of chunks to remove.
    size : float
        Mean chunk radius as a fraction of the bounding-box diagonal.
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Pot
    """
    if fragments < 0 or size <= 0:
        raise ValueError("fragments must be >= 0 and size > 0")
    rng = np.random.default_rng(rng)
    V, F = pot.V, pot.F
    diag = np.linalg.norm(V.max(axis=0) - V.min(axis=0))
    area = _face_areas(V, F)
    centroids = V[F].mean(axis=1)
    keep = np.ones(len(F), dtype=bool)
    for _ in range(int(fragments)):
        seed_face = rng.choice(len(F), p=area / area.sum())
        centre = centroids[seed_face]
        rel = centroids - centre
        dist = np.linalg.norm(rel, axis=1)
        unit = rel / np.maximum(dist, 1e-300)[:, None]
        waves = rng.normal(size=(12, 3)) * np.r_[[1.5] * 6, [8.0] * 6][:, None]
        amp = np.r_[[0.25] * 6, [0.04] * 6] / np.sqrt(3)
        phase = rng.uniform(0, 2 * np.pi, 12)
        wobble = np.sin(unit @ waves.T + phase) @ amp
        keep &= dist > size * diag * (1 + wobble)
    return _keep_faces(pot, keep, f"broken {fragments}x{size:g}")


def _heights(pot):
    """Height of each vertex along the pot's axis, as a fraction of its height range (0 to 1)."""
    h = (pot.V - pot.axis.point) @ pot.axis.direction
    return (h - h.min()) / max(float(np.ptp(h)), 1e-300)


def _angles(pot):
    """Angle of each vertex about the pot's axis (radians)."""
    d = pot.axis.direction
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    w = np.cross(d, u)
    X = pot.V - pot.axis.point
    return np.arctan2(X @ w, X @ u)


def _ragged(theta, roughness, rng):
    """A break line's height offset around the axis: slow waves plus fine teeth, mean zero."""
    k = np.r_[1:4, 9:15]
    amp = roughness * np.r_[[1.0] * 3, [0.25] * 6] / 2.0
    phase = rng.uniform(0, 2 * np.pi, len(k))
    return (amp[:, None] * np.sin(k[:, None] * np.asarray(theta)[None, :] + phase[:, None])).sum(0)


def break_band(pot, low, high, *, fragment=0.0, fragment_height=0.3, roughness=0.04,
               rng=None):
    """Break away a whole band of the pot, all the way round (a neck or a base lost).

    Unlike `break_pot`, whose chunks are blobs around a point, the two break
    lines here run round the axis: every face whose height lies between a
    ragged lower and upper line is lost. `fragment` keeps a sherd of the
    lost band at its far end (a lip fragment above a lost neck, a foot
    fragment below a lost base), spanning that share of the turn, in place
    as a restorer would position it.

    Parameters
    ----------
    pot : Pot
    low, high : float
        Mean heights of the two break lines as fractions of the pot's height
        (0 = base, 1 = rim); ``low <= 0`` loses the base, ``high >= 1`` the rim.
    fragment : float in [0, 1)
        Angular share of the sherd kept (0: none).
    fragment_height : float in (0, 1)
        Height of the sherd as a share of the band, from its far end (the rim
        side when the band reaches the rim, else the base side).
    roughness : float
        Height amplitude of the break lines (fraction of the pot's height).
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Pot
    """
    if not (high > low and high > 0 and low < 1):
        raise ValueError("the band must have low < high and overlap the pot's height (0..1)")
    if not 0 <= fragment < 1 or not 0 < fragment_height < 1:
        raise ValueError("fragment must lie in [0, 1) and fragment_height in (0, 1)")
    rng = np.random.default_rng(rng)
    h = _heights(pot)[pot.F].mean(axis=1)
    theta = np.angle(np.exp(1j * _angles(pot)[pot.F]).mean(axis=1))
    bottom = low + _ragged(theta, roughness, rng)
    top = high + _ragged(theta, roughness, rng)
    lost = (h > bottom) & (h < top)
    if fragment > 0:
        start = rng.uniform(-np.pi, np.pi)
        within = np.mod(theta - start, 2 * np.pi) < 2 * np.pi * fragment
        # A sherd's own break line, ragged too.
        span = (high - low) * fragment_height + _ragged(theta, roughness / 2, rng)
        at_top = high >= 1 or low > 0.5
        sherd = (h > top - span) if at_top else (h < bottom + span)
        lost &= ~(within & sherd)
    name = f"band {low:g}-{high:g}" + (f" with a {fragment:g} sherd" if fragment else "")
    return _keep_faces(pot, ~lost, name, min_part=0.002)


def shatter_pot(pot, pieces=24, lost=4, rng=None):
    """Shatter the pot into sherds and lose some of them (several breaks).

    The surface is split into `pieces` sherds, the Voronoi cells of random
    points on it (each cell goes through both walls, as a real sherd does);
    `lost` of them, a neighbouring group grown from a random sherd, are
    removed. The break lines are the straight-ish polygonal cell borders,
    not the blobs of `break_pot`.

    Parameters
    ----------
    pot : Pot
    pieces : int
        Number of sherds.
    lost : int
        Number of sherds removed (fewer than `pieces`).
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Pot
    """
    if not 0 <= lost < pieces:
        raise ValueError("lost must lie in [0, pieces)")
    rng = np.random.default_rng(rng)
    centroids = pot.V[pot.F].mean(axis=1)
    area = _face_areas(pot.V, pot.F)
    seeds = centroids[rng.choice(len(pot.F), size=int(pieces), replace=False, p=area / area.sum())]
    # Ragged cell borders: a small random warp of space before the nearest-seed test.
    diag = np.linalg.norm(np.ptp(pot.V, axis=0))
    waves = rng.normal(size=(3, 3)) * 20.0 / diag
    warp = 0.01 * diag * np.sin(centroids @ waves + rng.uniform(0, 2 * np.pi, 3))
    _, sherd = cKDTree(seeds).query(centroids + warp)
    # Lose a connected group: the sherds nearest to a random one.
    first = rng.integers(pieces)
    order = np.argsort(np.linalg.norm(seeds - seeds[first], axis=1))
    gone = np.isin(sherd, order[: int(lost)])
    return _keep_faces(pot, ~gone, f"shattered {lost}/{pieces}", min_part=0.002)


def fracture_solids(pot, fragments=1, size=0.15, rng=None, segments=None):
    """Rough closed blobs to break out of a pot: the lost fragments of `fracture_pot`.

    Each blob is a sphere of radius `size` times the bounding-box diagonal
    about a random surface point (area-weighted), its radius perturbed over
    the direction by random low and high frequency waves, as the chunks of
    `break_pot` are. A radial perturbation of a sphere keeps it star-shaped,
    so every blob is a closed manifold solid without self-intersections.

    Parameters
    ----------
    pot : Pot
    fragments : int
        Number of blobs.
    size : float
        Mean blob radius as a fraction of the bounding-box diagonal.
    rng : None, int or numpy.random.Generator
    segments : int, optional
        Segments round each blob's equator (default: the pot's mean edge
        length along it, so the break faces are meshed as finely as the pot).

    Returns
    -------
    manifold3d.Manifold
        The union of the blobs (empty for ``fragments == 0``).
    """
    import manifold3d

    if fragments < 0 or size <= 0:
        raise ValueError("fragments must be >= 0 and size > 0")
    rng = np.random.default_rng(rng)
    diag = np.linalg.norm(np.ptp(pot.V, axis=0))
    area = _face_areas(pot.V, pot.F)
    centroids = pot.V[pot.F].mean(axis=1)
    if segments is None:
        segments = np.clip(2 * np.pi * size * diag / igl.avg_edge_length(pot.V, pot.F), 16, 512)
    sphere = manifold3d.Manifold.sphere(1.0, int(segments)).to_mesh64()
    unit = np.array(sphere.vert_properties, dtype=float)[:, :3]
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    blobs = []
    for _ in range(int(fragments)):
        centre = centroids[rng.choice(len(pot.F), p=area / area.sum())]
        waves = rng.normal(size=(12, 3)) * np.r_[[1.5] * 6, [8.0] * 6][:, None]
        amp = np.r_[[0.25] * 6, [0.04] * 6] / np.sqrt(3)
        wobble = np.sin(unit @ waves.T + rng.uniform(0, 2 * np.pi, 12)) @ amp
        points = centre + unit * (size * diag * (1 + wobble))[:, None]
        mesh = manifold3d.Mesh64(vert_properties=np.ascontiguousarray(points),
                                 tri_verts=np.array(sphere.tri_verts, dtype=np.uint64))
        blobs.append(manifold3d.Manifold(mesh))
    return manifold3d.Manifold.batch_boolean(blobs, manifold3d.OpType.Add) if blobs else \
        manifold3d.Manifold()


def _inside_out(part):
    """A manifold3d solid with its triangles turned: a void as the solid it encloses."""
    import manifold3d

    mesh = part.to_mesh64()
    return manifold3d.Manifold(manifold3d.Mesh64(
        vert_properties=np.array(np.asarray(mesh.vert_properties)[:, :3], dtype=float),
        tri_verts=np.array(np.asarray(mesh.tri_verts)[:, ::-1], dtype=np.uint64)))


def fracture_pot(pot, fragments=1, size=0.15, rng=None, min_part=0.01):
    """Break rough fragments out of a closed pot, leaving a closed solid with break faces.

    Real broken pots are scanned whole, fracture faces included, so the scan
    is a closed solid. Here the blobs of `fracture_solids` are subtracted from
    the intact pot by manifold3d's exact boolean difference: the result is a
    closed, edge-manifold, outward-oriented solid whose break faces are the
    blobs' surface inside the wall. Separate solid parts with less than
    `min_part` of the remaining volume (crumbs) are dropped; parts that stay
    are kept in place, and so are voids (a hollow closed inside the pot).

    Parameters
    ----------
    pot : Pot
        A closed, manifold pot (`make_pot`).
    fragments : int
        Number of fragments lost.
    size : float
        Mean fragment radius as a fraction of the bounding-box diagonal.
    rng : None, int or numpy.random.Generator
    min_part : float
        Smallest share of the volume a separate part keeps.

    Returns
    -------
    Pot
        The broken solid. Vertices on the intact surface keep their `handle`
        flag and `source` index; vertices made by the boolean (on the break
        faces and the break lines) have ``handle False`` and ``source -1``.

    Raises
    ------
    ValueError
        If the pot is not a closed manifold solid, or nothing of it remains.
    """
    import manifold3d

    solid = manifold3d.Manifold(manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(pot.V, dtype=float),
        tri_verts=np.ascontiguousarray(pot.F, dtype=np.uint64)))
    if solid.status() != manifold3d.Error.NoError:
        raise ValueError(f"the pot is not a closed manifold solid ({solid.status()})")
    broken = solid - fracture_solids(pot, fragments, size, rng)
    parts = broken.decompose()
    volumes = np.array([part.volume() for part in parts])
    if len(parts) == 0 or volumes.sum() <= 0:
        raise ValueError("nothing of the pot remains")
    kept = [part for part, v in zip(parts, volumes, strict=True) if v >= min_part * volumes.sum()]
    broken = manifold3d.Manifold.batch_boolean(kept, manifold3d.OpType.Add)
    # A part of negative volume is a void inside another (a closed vessel's hollow): the
    # union of the solid parts fills it, so it is cut out again.
    voids = [_inside_out(part) for part, v in zip(parts, volumes, strict=True) if v < 0]
    if voids:
        broken = broken - manifold3d.Manifold.batch_boolean(voids, manifold3d.OpType.Add)
    mesh = broken.to_mesh64()
    V = np.asarray(mesh.vert_properties, dtype=float)[:, :3].copy()
    F = np.asarray(mesh.tri_verts, dtype=np.int64).copy()
    distance, nearest = cKDTree(pot.V).query(V)
    on_intact = distance <= 1e-9 * np.linalg.norm(np.ptp(pot.V, axis=0))
    return Pot(V=V, F=F, axis=pot.axis, handle=pot.handle[nearest] & on_intact,
               name=f"{pot.name}, fractured {fragments}x{size:g}",
               source=np.where(on_intact, pot.source[nearest], -1))


def wear_breaks(pot, passes=10, rings=3, depth=None):
    """Round the break edges of a fractured pot, as weathering rounds a sherd's.

    A fresh break (`fracture_pot`) meets the wall at a sharp crease; an old
    sherd's is worn round. Vertices within `rings` edge rings of the break
    faces' vertices (``source < 0``) are moved `passes` times half way to the
    mean of their neighbours (uniform Laplacian smoothing); the rest of the
    surface and the mesh's connectivity stay as they are. Smoothing by edge
    rings wears a coarse mesh much deeper than a fine one (on a scan whose
    edges are longer than its wall is thick, by several wall thicknesses):
    `depth`, a length, bounds how far any vertex moves and keeps the wear
    within twice that of the break, so that it is about the same on any
    triangulation.

    Parameters
    ----------
    pot : Pot
        A broken pot whose break vertices have ``source == -1``.
    passes : int
        Smoothing passes.
    rings : int
        How many edge rings around the break vertices are smoothed.
    depth : float, optional
        Largest displacement of a vertex; only vertices within twice it of a
        break vertex move (default: no bound).

    Returns
    -------
    Pot
    """
    A = igl.adjacency_matrix(pot.F).tocsr().astype(float)
    near = pot.source < 0
    for _ in range(rings):
        near = near | (A @ near.astype(float) > 0)
    if depth is not None:
        # Weathering rounds the edge within about its depth of the break.
        near &= cKDTree(pot.V[pot.source < 0]).query(pot.V)[0] <= 2.0 * depth
    degree = np.maximum(np.asarray(A.sum(axis=1)).ravel(), 1.0)
    V = pot.V.copy()
    for _ in range(passes):
        V[near] = 0.5 * V[near] + 0.5 * (A @ V)[near] / degree[near, None]
    if depth is not None:
        moved = V - pot.V
        length = np.linalg.norm(moved, axis=1)
        V = pot.V + moved * np.minimum(1.0, depth / np.maximum(length, 1e-300))[:, None]
    return Pot(V=V, F=pot.F.copy(), axis=pot.axis, handle=pot.handle.copy(),
               name=f"{pot.name}, breaks worn", source=pot.source.copy())


def swell(pot, amplitude):
    """A smooth, known deformation of a pot: a radial swelling, largest mid-height.

    The swelling is `amplitude` x the diagonal at most, zero at the base and
    rim, and varies around the axis (0.2 to 1 of its height-wise value), so
    that a registration has something non-rigid to undo.

    Parameters
    ----------
    pot : Pot
    amplitude : float
        Largest displacement as a fraction of the bounding-box diagonal.

    Returns
    -------
    V : (n, 3) float
        The swollen vertices.
    displacement : (n,) float
        How far each vertex moved (along its radial direction).
    """
    X = pot.V - pot.axis.point
    height = X @ pot.axis.direction
    radial = X - np.outer(height, pot.axis.direction)
    length = np.linalg.norm(radial, axis=1)
    radial /= np.maximum(length, 1e-12)[:, None]
    t = (height - height.min()) / np.ptp(height)
    angle = np.arctan2(radial[:, 2], radial[:, 0])
    diag = np.linalg.norm(np.ptp(pot.V, axis=0))
    displacement = amplitude * diag * np.sin(np.pi * t) * (0.6 + 0.4 * np.cos(angle))
    displacement[length <= 1e-12] = 0.0  # vertices on the axis have no radial direction
    return pot.V + displacement[:, None] * radial, displacement


def random_pose(pot, rng=None, *, scale=(0.3, 3.0), shift=1.0, noise=0.0):
    """Place the pot with a random rotation, translation and uniform scale.

    Parameters
    ----------
    pot : Pot
    rng : None, int or numpy.random.Generator
    scale : (float, float)
        Range of the scale factor (log-uniform).
    shift : float
        Standard deviation of the translation, in units of the scaled pot's
        bounding-box diagonal.
    noise : float
        If > 0, noise along the normals afterwards (see `add_noise`), as a
        fraction of the mean edge length.

    Returns
    -------
    Pot
        With `axis` mapped by the same transformation.
    """
    rng = np.random.default_rng(rng)
    R = Rotation.random(random_state=rng).as_matrix()
    k = float(np.exp(rng.uniform(np.log(scale[0]), np.log(scale[1]))))
    diag = np.linalg.norm(pot.V.max(axis=0) - pot.V.min(axis=0))
    A = np.eye(4)
    A[:3, :3] = k * R
    A[:3, 3] = rng.normal(0.0, shift * k * diag, 3)
    V = pot.V @ A[:3, :3].T + A[:3, 3]
    posed = Pot(V=V, F=pot.F.copy(), axis=pot.axis.transformed(A), handle=pot.handle.copy(),
                name=f"{pot.name}, posed", source=pot.source.copy())
    return add_noise(posed, noise, rng) if noise > 0 else posed


def revolved_grid(profile_xy, n_theta):
    """Revolve a profile about +Y on a regular (theta, profile) grid.

    Parameters
    ----------
    profile_xy : (m, 2) float
        Profile samples (radius x >= 0, height y), in order along the curve.
        Samples with x == 0 lie on the axis and give a single vertex (a pole).
    n_theta : int
        Vertices per ring.

    Returns
    -------
    V : (n, 3) float
    F : (k, 3) int
        Consistently oriented triangles (two per grid quad, a fan at poles);
        normals point to the right of the profile's direction of travel in
        the (x, y) half-plane, i.e. outward for a profile running upward.
    ring_index : (n,) int
        Profile-sample index of each vertex: all vertices with the same
        ring index are mutual axial-symmetry correspondences.

    Examples
    --------
    Partial versions keep the ground truth through `Pot.source`:

    >>> V, F, ring = revolved_grid(profile, 128)
    >>> pot = Pot(V, F, Axis([0, 1, 0], [0, 0, 0]), np.zeros(len(V), bool))
    >>> half = cut_pot(pot, 0.5, rng=0)
    >>> half_ring = ring[half.source]
    """
    P = np.asarray(profile_xy, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 2:
        raise ValueError("profile_xy must have shape (m, 2) with m >= 2")
    if np.any(P[:, 0] < 0) or not np.all(np.isfinite(P)):
        raise ValueError("profile radii (column 0) must be finite and >= 0")
    n_theta = int(n_theta)
    if n_theta < 3:
        raise ValueError("n_theta must be at least 3")
    theta = 2 * np.pi * np.arange(n_theta) / n_theta
    V, ring_index, rings, angles = [], [], [], []
    offset = 0
    for i, (x, y) in enumerate(P):
        if x == 0:
            pts, ang = np.array([[0.0, y, 0.0]]), np.zeros(1)
        else:
            pts = np.column_stack([x * np.cos(theta), np.full(n_theta, y), x * np.sin(theta)])
            ang = theta
        V.append(pts)
        ring_index.append(np.full(len(pts), i))
        rings.append(offset + np.arange(len(pts)))
        angles.append(ang)
        offset += len(pts)
    F = np.vstack([_zip_rings(rings[i], angles[i], rings[i + 1], angles[i + 1])
                   for i in range(len(P) - 1)])
    return np.vstack(V), F, np.concatenate(ring_index)
