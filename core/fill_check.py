"""The never-worse check: which triangles of a repair's fill contradict the input.

Every mode's fill is checked before a repair returns (`core.repair`): a fill
triangle is dropped if it runs through the surviving wall, lies outside the
vessel's envelope (the profile's section grown by the wall thickness),
doubles fill that is already kept, (profile fill) stands beside a wall
the input still has, or lies in front of an intact part of the input's
surface (past a lip that ends lower at its angle than at others, across the
mouth), or belongs to a part that turns more of the input's inside outside
than it adds. What survives only adds surface where the input has none,
consistent with its profile. A stitched mesh is judged
against the original with its fill beside it (`stitch_shortfall`).
"""

from __future__ import annotations

import igl
import numpy as np
from scipy.sparse import coo_matrix, csgraph
from scipy.spatial import cKDTree

from .axis import frame_from_axis
from .meshutil import (
    boundary_edge_faces,
    boundary_or_crease_edge_faces,
    edge_samples,
    occupancy,
    smooth_parts,
    submesh,
    winding_number,
)

# Connected parts of a checked fill below this many triangles are crumbs.
MIN_PART_FACES = 10
# Grid points of the test of fill that turns the input's inside outside (`hollows_input`).
HOLLOWS_GRID_POINTS = 60_000
# A fill's sides part at creases of more than this many degrees (a revolved wall's ends
# turn at right angles onto its outer and inner sides).
SIDE_CREASE_ANGLE = 60.0
# A side's rays (`_faces_deep_inside`): this many, and the first point inside the input
# they meet must lie this many wall thicknesses from its surface.
SIDE_RAYS = 200
DEEP_INSIDE = 1.5
MAX_SIDE_STEPS = 1000
# At most this many sides of a fill are dropped for the input's inside they turn outside.
SIDE_ROUNDS = 3
# About this many of the points the fill turns outside (or inside) are put down to its parts.
HOLLOWS_SAMPLES = 4000
# The top of the support is a break all round where, in this share of TOP_SECTORS sectors
# around the axis, its highest point lies within TOP_BREAK_REACH of the break reach from a
# break, and those points' heights spread over TOP_LEVEL_SPREAD wall thicknesses.
TOP_SECTORS = 36
TOP_BREAK_SHARE = 0.9
TOP_BREAK_REACH = 0.25
TOP_LEVEL_SPREAD = 0.15
# A closed scan's surface turns onto its break faces at creases of more than this many
# degrees (the copies' blend uses the same default, `BLEND_CREASE_ANGLE`).
BREAK_CREASE_ANGLE = 60.0
# A break face crosses the wall: every point of it lies within about a wall thickness of
# its creases, more where it crosses obliquely (at 2, fill across urn_natural's oblique
# break was dropped: E 0.002 lower; at 3 and 4 it is kept).
CLOSED_BREAK_REACH = 3.0


def _to_half_plane(P, axis):
    """(radius, height) of points (k, 3) about `axis`."""
    Q = (P - axis.point) @ frame_from_axis(axis).T
    return np.stack([np.hypot(Q[:, 0], Q[:, 2]), Q[:, 1]], axis=1)


def _segment_distance(X, A, AB, length2):
    """Distance from each point X (k, 2) to segments A + t AB ((k or 1), c, 2), and t."""
    t = np.clip(((X[:, None, :] - A) * AB).sum(-1) / length2, 0.0, 1.0)
    nearest = A + t[..., None] * AB
    return np.sqrt(((X[:, None, :] - nearest) ** 2).sum(-1)), t


def polygon_signed_distance(points, polygon, candidates=8):
    """Distance of 2D points to a closed polygon's boundary, negative inside.

    The edges at the `candidates` nearest vertices (a KD-tree query) and
    the few edges over twice the median length are measured; a closer point
    on another edge would have an end within the distance found plus half
    the longest other edge, so the points whose candidates do not reach that
    far (few, far from the polygon) are measured against every edge. The
    sign comes from the nearest edge's side, or at a vertex from
    the sum of its two edges' outward normals (exact for a simple polygon).

    Parameters
    ----------
    points : (k, 2) float
    polygon : (p, 2) float
        Closed polygon, counter-clockwise or clockwise, first vertex not repeated.
    candidates : int
        Nearest vertices whose edges are measured first.

    Returns
    -------
    (k,) float
    """
    X = np.asarray(points, dtype=float).reshape(-1, 2)
    A = np.asarray(polygon, dtype=float)
    p = len(A)
    B = np.roll(A, -1, axis=0)
    AB = B - A
    length2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-300)
    r, h = A[:, 0], A[:, 1]
    orientation = 1.0 if np.sum(r * np.roll(h, -1) - np.roll(r, -1) * h) > 0 else -1.0
    # Outward normal of each edge (to its right for a counter-clockwise polygon).
    normal = orientation * np.stack([AB[:, 1], -AB[:, 0]], axis=1) / np.sqrt(length2)[:, None]
    vertex_normal = normal + np.roll(normal, 1, axis=0)  # edges p-1 and p meet at vertex p
    k = min(candidates, p)
    near_d, near_i = cKDTree(A).query(X, k=k)
    near_d, near_i = near_d.reshape(len(X), k), near_i.reshape(len(X), k)
    # Edges starting and ending at each candidate vertex, and the few long ones (a base
    # along the axis) for every point.
    length = np.sqrt(length2)
    long = np.flatnonzero(length > 2.0 * np.median(length))
    edges = np.concatenate([near_i, (near_i - 1) % p,
                            np.broadcast_to(long, (len(X), len(long)))], axis=1)
    dist, t = _segment_distance(X, A[edges], AB[edges], length2[edges])
    best = np.argmin(dist, axis=1)
    edge = edges[np.arange(len(X)), best]
    t_best = t[np.arange(len(X)), best]
    d = dist[np.arange(len(X)), best]
    # A closer point on an edge not measured has an end within d + half that edge.
    short = np.delete(length, long)
    longest = float(short.max()) if len(short) else 0.0
    unsure = (k < p) & (near_d[:, -1] < d + 0.5 * longest)
    for start in range(0, int(unsure.sum()), 1024):
        which = np.flatnonzero(unsure)[start:start + 1024]
        dist_all, t_all = _segment_distance(X[which], A[None], AB[None], length2[None])
        best_all = np.argmin(dist_all, axis=1)
        edge[which] = best_all
        t_best[which] = t_all[np.arange(len(which)), best_all]
        d[which] = dist_all[np.arange(len(which)), best_all]
    # Side of the nearest feature: the edge itself, or the vertex at either end.
    at_start, at_end = t_best <= 0.0, t_best >= 1.0
    vertex = np.where(at_end, (edge + 1) % p, edge)
    direction = np.where((at_start | at_end)[:, None], vertex_normal[vertex], normal[edge])
    outside = np.einsum("ij,ij->i", X - A[vertex], direction) > 0
    return np.where(outside, d, -d)


def _farther_than(points, V, F, reach):
    """(p,) bool: each point (p, 3) farther than `reach` from the triangles (V, F).

    Only the triangles that may come within `reach` of some point are
    measured (a triangle within reach of a point has its centroid within reach
    plus the triangle's radius of it): the decision is the same as against the
    whole mesh, without building a tree of all its triangles.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    corners = V[F]
    centres = corners.mean(axis=1)
    radius = np.sqrt(((corners - centres[:, None]) ** 2).sum(axis=-1).max())
    near, _ = cKDTree(points).query(centres, distance_upper_bound=1.01 * (reach + radius) + 1e-12)
    F_near = F[np.isfinite(near)]
    if len(F_near) == 0:
        return np.ones(len(points), dtype=bool)
    sqr, _, _ = igl.point_mesh_squared_distance(points, V, F_near)
    return sqr > reach**2


def _face_normals(V, F):
    return igl.per_face_normals(V, F, np.array([0.0, 0.0, 1.0]))


def doubled_wall(centroids, normals, original_V, original_F, reach, gap):
    """Which fill triangles stand in front of or behind a wall the input still has.

    Points are stepped along each triangle's normal, both ways, up to `reach`;
    a triangle doubles the input's wall when one of them comes within `gap`
    of the input's surface where it faces the same way (the other side of
    the wall faces the other way: a fill across a surface lost on one side
    of the wall only is kept). A profile that took a handle's root for wall
    revolves it into a skin beside the surviving wall, farther from it than
    the fill tolerance, so it counts as uncovered; a fill across a hole has
    the hole's edge beside it, not along its normal.

    Parameters
    ----------
    centroids, normals : (k, 3) float
        The triangles' centroids and unit normals (outward).
    original_V : (n, 3) float
    original_F : (m, 3) int
        The input, outward-oriented.
    reach : float
        How far along the normal to look (the wall thickness).
    gap : float
        Distance below which a point meets the input's surface; the steps are
        at most `gap` apart, so a surface the normal crosses is met.

    Returns
    -------
    (k,) bool
    """
    steps = max(int(np.ceil(reach / gap)), 1)
    offsets = np.linspace(-reach, reach, 2 * steps + 1)
    offsets = offsets[offsets != 0.0]
    P = (centroids[:, None, :] + offsets[None, :, None] * normals[:, None, :]).reshape(-1, 3)
    sqr, face, _ = igl.point_mesh_squared_distance(P, original_V, original_F)
    same_way = np.einsum("ij,ij->i", np.repeat(normals, len(offsets), axis=0),
                         _face_normals(original_V, original_F)[face]) > 0.5
    met = (sqr < gap**2) & same_way
    return met.reshape(len(centroids), len(offsets)).any(axis=1)


def beyond_intact_end(centroids, original_V, original_F, support, border_reach, min_cos=0.5,
                      parts=None, breaks=None):
    """Which fill triangles lie in front of an intact part of the input's surface.

    The nearest point of the input to each centroid is found. The triangle
    lies in front of the input there when the offset from it is within 60
    degrees (``min_cos``) of the outward normal; the input is intact there
    when that face is on the symmetric support and farther than
    `border_reach` from the input's open border. Such fill continues a wall
    past where the input at the same angle shows it ending (a lip lower at
    some angles than at others, which the profile's union over angles
    carries all round) or spans the space in front of a wall (a plate across
    the mouth): neither is missing material. Fill beyond a break is kept: its
    nearest point is on the border; so is fill across a hole, which meets the
    hole's edge edge on, not in front. An input without a border (a closed
    scan of a broken pot) has its breaks as surface too, on the support
    like the wall they cut through; its wall turns onto them at creases,
    which there take the border's place (`BreakEnds`): a break face lies
    near its creases, a rounded lip has none. Pinholes do not count as a
    border. Off the support (a spout, a handle's root) the
    surface may be intact or a break's worn edge, so a triangle in front of
    it is dropped only with its whole connected part (`parts`) when every
    triangle of that part lies in front of the input's surface away from the
    border: a revolved lip above a spout or a handle's root that the profile
    carries all round. A fill across a hole has triangles beside its edge.

    Parameters
    ----------
    centroids : (k, 3) float
    original_V : (n, 3) float
    original_F : (m, 3) int
        The input, outward-oriented.
    support : (n,) bool
        The input's vertices on the symmetric support.
    border_reach : float
        Distance from the open border within which the input's surface is a break
        (from a crease, on a closed input: `CLOSED_BREAK_REACH` times it, `BreakEnds`).
    min_cos : float
        Cosine of the widest angle between the offset and the normal.
    parts : (k,) int, optional
        The connected fill part of each triangle; turns on the test of whole
        parts in front of the surface off the support.
    breaks : BreakEnds, optional
        The input's break ends at `border_reach`, found once for several
        checks (default: found here).

    Returns
    -------
    (k,) bool
    """
    if breaks is None:
        breaks = BreakEnds(original_V, original_F, border_reach)
    if len(breaks.edges) == 0:
        return np.zeros(len(centroids), dtype=bool)
    # The pseudonormal (angle-weighted at a vertex, the mean at an edge): a point over a
    # sharp lip's corner lies in front of it, not edge on to the wall below the corner.
    _, face, closest, normals = igl.signed_distance(
        np.ascontiguousarray(centroids, dtype=float), np.ascontiguousarray(original_V, dtype=float),
        np.ascontiguousarray(original_F, dtype=np.int64),
        sign_type=igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
    offset = centroids - closest
    distance = np.sqrt(np.einsum("ij,ij->i", offset, offset))
    length = np.maximum(np.linalg.norm(normals, axis=1), 1e-300)
    in_front = np.einsum("ij,ij->i", offset, normals) / length > min_cos * distance
    intact = np.asarray(support, dtype=bool)[original_F[face]].all(axis=1)
    away = in_front & ~breaks.near(closest) & (distance > 0)
    beyond = away & intact
    if parts is not None and len(parts):
        whole = np.bincount(parts, weights=away) == np.bincount(parts)
        beyond |= whole[parts]
    return beyond


def _edges(F, flags):
    """The edges (k, 2) int flagged in `flags` (m, 3): entry j is the edge opposite corner j."""
    return F[:, [[1, 2], [2, 0], [0, 1]]][flags]


class BreakEnds:
    """Where the input's wall ends at a break: found once, asked of many points.

    An open input shows its breaks by its border (`break_border_edges`),
    within `reach` of it. A closed one (pinholes aside) shows them as
    surface, onto which its wall turns at creases (`BREAK_CREASE_ANGLE`; a
    pinhole's edges are no crease): every point of a break face lies within
    `CLOSED_BREAK_REACH` times `reach` of them. An auto repair asks this of
    its input three times (the two fills' checks and the seam fit); on a
    dense closed scan the crease search is the costly part.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
        The input, outward-oriented.
    reach : float
        Distance from the open border within which the input's surface is a
        break (the wall thickness).

    Attributes
    ----------
    edges : (k, 2) int
        The border edges, or on a closed input the creased ones; none where
        the input shows no break.
    reach : float
        The reach about them: `reach`, or `CLOSED_BREAK_REACH` times it.
    """

    def __init__(self, V, F, reach):
        self.V = np.asarray(V, dtype=float)
        F = np.asarray(F, dtype=np.int64)
        self.edges, self.reach = break_border_edges(self.V, F, reach), reach
        if not len(self.edges):
            creased = (boundary_or_crease_edge_faces(self.V, F, BREAK_CREASE_ANGLE)
                       & ~boundary_edge_faces(F, len(self.V)))
            self.edges, self.reach = _edges(F, creased), CLOSED_BREAK_REACH * reach

    def near(self, points):
        """Which points (k, 3) lie where the wall ends at a break: (k,) bool."""
        return _near_edges(points, self.V, self.edges, self.reach)


def top_is_a_break(V, F, axis, breaks, thickness):
    """Whether the input ends at a break all round at its top.

    Around the axis in `TOP_SECTORS` sectors, the highest vertex of the
    input in each (along `axis.direction`, the profile's up) is at a break
    when it lies within `TOP_BREAK_REACH` of the reach of `breaks` from where
    the wall ends; the top is a break when `TOP_BREAK_SHARE` of the sectors
    that hold any are, and those highest points are not level (their
    heights' spread is over `TOP_LEVEL_SPREAD` wall thicknesses: an edge level
    all round is a rim, or a clean cut that cannot be told from one). Nothing
    above it shows how the vessel went on: a neck lost all round with no lip
    sherd left. A rim scanned from one side is an open edge too, which this
    tells from a break only by its being level.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    axis : Axis
    breaks : BreakEnds
    thickness : float
        The wall thickness.

    Returns
    -------
    bool
    """
    used = np.unique(F)
    if len(used) == 0 or len(breaks.edges) == 0:
        return False
    X = np.asarray(V, dtype=float)[used]
    Q = (X - axis.point) @ frame_from_axis(axis).T
    angle = np.arctan2(Q[:, 2], Q[:, 0])
    sector = np.minimum(((angle + np.pi) / (2 * np.pi) * TOP_SECTORS).astype(int),
                        TOP_SECTORS - 1)
    order = np.lexsort((Q[:, 1], sector))
    last = np.r_[sector[order][1:] != sector[order][:-1], True]
    highest = order[last]
    if np.std(Q[highest, 1]) <= TOP_LEVEL_SPREAD * thickness:
        return False
    at_break = _near_edges(X[highest], breaks.V, breaks.edges, TOP_BREAK_REACH * breaks.reach)
    return bool(at_break.mean() >= TOP_BREAK_SHARE)


TOP_NOTE = ("no top: the wall's highest part along the axis is a break (or an edge scanned "
            "from one side) all round, and nothing above it shows how the vessel went on; "
            "the fill stops there and none is invented")


def _near_edges(points, V, edges, reach):
    """Which points (k, 3) lie within about `reach` of the edges (e, 2) of V: (k,) bool."""
    if len(edges) == 0:
        return np.zeros(len(points), dtype=bool)
    # Edges sampled at a tenth of the reach: a point within the reach of an edge is
    # within about 1.05 times it of a sample.
    samples = edge_samples(V[edges[:, 0]], V[edges[:, 1]], 0.1 * reach)
    distance, _ = cKDTree(samples).query(points, distance_upper_bound=1.05 * reach)
    return np.isfinite(distance)


def break_border_edges(V, F, reach):
    """The open border edges of (V, F) on loops long enough to be a break, (k, 2) int.

    A loop shorter than the circumference of a circle of radius `reach` (a
    pinhole where cleaning dropped a degenerate face of a closed scan) has
    lost no wall: it leaves the input as closed as it was.
    """
    F = np.asarray(F, dtype=np.int64)
    ends = _edges(F, boundary_edge_faces(F, len(V)))
    if len(ends) == 0:
        return ends.reshape(0, 2)
    graph = coo_matrix((np.ones(len(ends)), (ends[:, 0], ends[:, 1])), shape=(len(V),) * 2)
    _, loop = csgraph.connected_components(graph, directed=True, connection="weak")
    length = np.linalg.norm(V[ends[:, 0]] - V[ends[:, 1]], axis=1)
    loop_length = np.bincount(loop[ends[:, 0]], weights=length)
    return ends[loop_length[loop[ends[:, 0]]] >= 2.0 * np.pi * reach]


def _box_grid(lo, hi, n_points):
    """About `n_points` points on a grid of cubes filling the box [lo, hi] (3,), (p, 3)."""
    size = np.maximum(hi - lo, 1e-12)
    step = (np.prod(size) / n_points) ** (1.0 / 3.0)
    axes = [lo[i] + (np.arange(max(int(size[i] / step), 1)) + 0.5) * size[i]
            / max(int(size[i] / step), 1) for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def hollows_input(fill_V, fill_F, original_V, original_F, reach, *, others=None,
                  n_points=HOLLOWS_GRID_POINTS):
    """Which fill triangles take more of the input's inside than they add.

    An open input's inside (winding number above one half) is barely so
    near its open border: across a cut floor, below the rim of a cut neck,
    it is 0.5-0.6. A fill part's own winding number there, a few hundredths
    below zero where its surface faces that region (the inner face of a
    revolved ring), turns it outside: the repair then encloses less of what
    the input shows than the input does. On a grid of cubes in the fill's box
    grown by `reach`, each point the fill turns outside is blamed on the
    connected fill parts whose winding number there is negative, in
    proportion, and each point the fill turns inside is credited likewise to
    the parts whose winding number is positive; a part blamed for more points
    than it is credited with is dropped. Of the parts kept, one that the grid
    without it shows to add no more than it takes, beyond the count's own
    noise, is dropped too (`_hollowing_parts`).

    Where the input is a solid lump (a closed scan of a vessel's outside, its
    top then lost), the inner side of a revolved wall across the loss faces
    the lump's inside: with it the fill encloses only its wall and turns the
    input's inside below the break outside; without it the outer side closes
    the lump. A side of the fill (a part of it between creases,
    `core.meshutil.smooth_parts`) that faces the inside of a lump
    (`_faces_deep_inside`) is dropped when, without it, the fill turns less
    of the input's inside outside and gains more than it loses, counted on
    the same grid (at most `SIDE_ROUNDS` sides, best first). Over a hollow
    vessel no side faces a lump: there, gains on the grid without a side are
    no evidence (without the wall's other side the fill encloses the hollow).

    Parameters
    ----------
    fill_V : (k, 3) float
    fill_F : (l, 3) int
    original_V : (n, 3) float
    original_F : (m, 3) int
        The input, outward-oriented.
    reach : float
        How far beyond the fill's box to look (the wall thickness).
    others : tuple of (p, 3) float and (q, 3) int, optional
        Fill kept before this one, part of the repair's inside.
    n_points : int
        Grid points in the box.

    Returns
    -------
    (l,) bool
    """
    fill_F = np.asarray(fill_F, dtype=np.int64)
    drop = np.zeros(len(fill_F), dtype=bool)
    if len(fill_F) == 0:
        return drop
    used = fill_V[np.unique(fill_F)]
    P = _box_grid(used.min(axis=0) - reach, used.max(axis=0) + reach, n_points)
    w_input = winding_number(original_V, original_F, P)
    w_base = w_input + (winding_number(*others, P) if others is not None else 0.0)
    w_fill = winding_number(fill_V, fill_F, P)
    inside = (w_input > 0.5) & (w_base >= 0.5)
    outside = w_base < 0.5
    total = w_base + w_fill
    lost = inside & (total < 0.5)
    if not lost.any():
        return drop
    gained = outside & (total >= 0.5)
    _, part = igl.facet_components(fill_F)
    # Both sets thinned by one stride, so that blame and credit stay comparable.
    lost_at, gained_at = np.flatnonzero(lost), np.flatnonzero(gained)
    every = max(int(np.ceil(max(len(lost_at), len(gained_at)) / HOLLOWS_SAMPLES)), 1)
    lost_at, gained_at = lost_at[::every], gained_at[::every]
    at = np.concatenate([lost_at, gained_at])
    w_part = np.stack([winding_number(fill_V, fill_F[part == c], P[at])
                       for c in range(part.max() + 1)])
    negative = np.maximum(-w_part[:, :len(lost_at)], 0.0)
    positive = np.maximum(w_part[:, len(lost_at):], 0.0)
    blame = (negative / np.maximum(negative.sum(axis=0), 1e-300)).sum(axis=1)
    credit = (positive / np.maximum(positive.sum(axis=0), 1e-300)).sum(axis=1)
    drop = (blame > credit)[part]
    if drop.any():  # the kept fill's own (the fast winding number is not exactly additive)
        total = w_base + winding_number(fill_V, fill_F[~drop], P)
    parts_drop, total = _hollowing_parts(fill_V, fill_F, part, drop, P, total, inside, outside)
    drop |= parts_drop
    return drop | _hollowing_sides(fill_V, fill_F, ~drop, P, total, inside, outside,
                                   original_V, original_F, reach)


def _balance(total, inside, outside):
    """Grid points of the input's inside turned outside, and gained minus lost (int, int)."""
    lost = int((inside & (total < 0.5)).sum())
    return lost, int((outside & (total >= 0.5)).sum()) - lost


def _hollowing_parts(fill_V, fill_F, part, drop, P, total, inside, outside):
    """The kept connected parts that do not clearly add more than they take.

    The share of blame and credit splits a point among the parts whose
    winding number there has the right sign; once the worst are dropped, a
    part kept by its share may still take about as much of the input's
    inside as it adds (its credit was shared with a dropped neighbour). Each
    kept part whose winding number is negative at a lost point is weighed
    against the grid without it: it takes the points lost only with it, and
    adds those gained only with it and those lost only without it (points
    gained only without it are no evidence: without a wall's inner side the
    fill may enclose a vessel's hollow). A part that takes any, and fewer
    than the grid without it gains, is one side of a wall and is not weighed
    here; any other that takes some stays only where it adds more than it
    takes by more than the square root of the two (the count's own noise).
    The worst goes first and the rest are weighed again. `part` (l,) are the
    fill's connected parts, `drop` (l,) bool those dropped; returns the parts
    dropped here (l,) bool and `total` without them.
    """
    dropped = np.zeros(len(fill_F), dtype=bool)
    lost = inside & (total < 0.5)
    if not lost.any():
        return dropped, total
    candidates = [c for c in np.unique(part[~drop])
                  if winding_number(fill_V, fill_F[part == c], P[lost]).min() < 0.0]
    w_part = {c: winding_number(fill_V, fill_F[part == c], P) for c in candidates}
    while candidates:
        gained = outside & (total >= 0.5)
        margins = {}
        for c in candidates:
            without = total - w_part[c]
            lost_without = inside & (without < 0.5)
            takes = np.sum(lost & ~lost_without)
            adds = np.sum(gained & (without < 0.5)) + np.sum(lost_without & ~lost)
            opens = np.sum(outside & (total < 0.5) & (without >= 0.5))
            margins[c] = (adds - takes - np.sqrt(adds + takes) if 0 < takes >= opens
                          else np.inf)
        worst = min(candidates, key=margins.get)
        if margins[worst] > 0.0:
            break
        dropped |= part == worst
        total = total - w_part[worst]
        lost = inside & (total < 0.5)
        candidates.remove(worst)
    return dropped, total


def _faces_deep_inside(fill_V, fill_F, original_V, original_F, thickness, length):
    """Whether most of a fill side faces the inside of a solid lump of the input.

    From up to `SIDE_RAYS` of its triangles, a ray along the normal is
    stepped by `thickness` up to `length` (at most `MAX_SIDE_STEPS` steps);
    where it first comes inside the input (winding number above one half),
    that point must be farther than `DEEP_INSIDE` wall thicknesses from the
    input's surface: a ray that meets a wall of a hollow vessel first is
    within half a wall of it.
    """
    every = max(len(fill_F) // SIDE_RAYS, 1)
    corners = fill_V[fill_F[::every]]
    normals = _face_normals(fill_V, fill_F[::every])
    # At most MAX_SIDE_STEPS steps: a guard against a thickness tiny against the fill.
    step = max(thickness, length / MAX_SIDE_STEPS)
    steps = step * np.arange(1, max(int(length / step), 1) + 1)
    ahead = corners.mean(axis=1)[:, None, :] + steps[None, :, None] * normals[:, None, :]
    inside = (winding_number(original_V, original_F, ahead.reshape(-1, 3)) > 0.5).reshape(
        len(corners), len(steps))
    met = inside.any(axis=1)
    if not met.any():
        return False
    first = ahead[np.flatnonzero(met), inside[met].argmax(axis=1)]
    deep = _farther_than(first, original_V, original_F, DEEP_INSIDE * thickness)
    return deep.sum() > 0.5 * len(corners)


def _hollowing_sides(fill_V, fill_F, keep, P, total, inside, outside, original_V, original_F,
                     thickness):
    """The sides of the kept fill whose removal loses less of the input's inside (l,) bool.

    `P` (p, 3) are the grid points, `total` their winding number of the
    input with the kept fill (and fill kept before), `inside` and `outside`
    those the input (with fill kept before) has inside and outside; only a
    side facing the inside of a solid lump of the input
    (`_faces_deep_inside`) is a candidate.
    """
    drop = np.zeros(len(fill_F), dtype=bool)
    lost, net = _balance(total, inside, outside)
    if lost == 0 or not keep.any():
        return drop
    side = np.full(len(fill_F), -1)
    side[keep] = smooth_parts(fill_V, fill_F[keep], SIDE_CREASE_ANGLE)
    sizes = np.bincount(side[keep])
    candidates = list(np.flatnonzero(sizes >= MIN_PART_FACES))
    length = float(np.linalg.norm(np.ptp(P, axis=0)))
    for round_ in range(SIDE_ROUNDS):
        lost_at = P[inside & (total < 0.5)]
        # Only a side whose winding number is negative at a point it helps turn outside can
        # give that point back: the others are not measured on the whole grid.
        candidates = [c for c in candidates
                      if winding_number(fill_V, fill_F[side == c], lost_at).min() < 0.0]
        if round_ == 0:
            candidates = [c for c in candidates
                          if _faces_deep_inside(fill_V, fill_F[side == c], original_V,
                                                original_F, thickness, length)]
        w_side = {c: winding_number(fill_V, fill_F[side == c], P) for c in candidates}
        trials = {c: _balance(total - w, inside, outside) for c, w in w_side.items()}
        better = [c for c, (n_lost, n_net) in trials.items() if n_lost < lost and n_net > net]
        if not better:
            break
        best = max(better, key=lambda c: trials[c][1])
        drop |= side == best
        total = total - w_side[best]
        lost, net = trials[best]
        candidates.remove(best)
        if lost == 0:
            break
    return drop


def check_fill(fill_V, fill_F, original_V, original_F, axis, profile=None, *, others=None,
               edge=None, covered=None, support=None, breaks=None):
    """Which fill triangles contradict the input: the never-worse check.

    A fill triangle fails when its centroid

    - lies inside the existing wall: inside the original by winding number
      and more than a quarter of the wall thickness from its surface (the
      fill passes through material that survives);
    - lies outside the profile's section by more than the wall thickness
      (outside the vessel's envelope);
    - doubles fill that is already kept (`others`): within half a wall
      thickness of it and facing the same way (self-overlap);
    - lies in a height range the profile only guessed (`Profile.guessed_heights`);
    - for a fill farther than `covered` from the input (the profile's), has
      the input's surface within the wall thickness along its normal, facing
      the same way: it doubles a wall the input still has (`doubled_wall`);
    - given the `support`, lies in front of an intact end or face of the
      input's wall, away from its break, which an input with an open
      border shows, or belongs to a connected part wholly in front of the
      input's surface off the support (`beyond_intact_end`);
    - belongs to a connected part that turns more of the input's inside
      (winding number above one half) outside than it turns inside, or to
      a side of the fill without which less of it is turned outside and
      more is gained (`hollows_input`; with `others` counted as part of the
      repair).

    Parameters
    ----------
    fill_V : (k, 3) float
    fill_F : (l, 3) int
    original_V : (n, 3) float
    original_F : (m, 3) int
    axis : Axis
    profile : Profile, optional
        Without one, the envelope test is skipped.
    others : tuple of (p, 3) float and (q, 3) int, optional
        Fill kept before this one.
    edge : float, optional
        Mean edge length of the original (default: measured), for the wall
        thickness when there is no profile.
    covered : float, optional
        The distance from the input within which a revolved profile counts
        as covered (its fill lies farther); with a profile, turns on the
        doubled-wall test, whose steps are half this apart.
    support : (n,) bool, optional
        The original's vertices on the symmetric support; turns on the
        intact-end test.
    breaks : BreakEnds, optional
        The original's break ends at the wall thickness this check uses (the
        profile's, else twice `edge`), found once for several checks.

    Returns
    -------
    keep : (l,) bool
    counts : dict of str to int
        How many triangles failed each test ("inside wall", "outside
        envelope", "overlap", "guessed", "doubles wall", "beyond intact end",
        "hollows input").
    """
    counts = {"inside wall": 0, "outside envelope": 0, "overlap": 0, "guessed": 0,
              "doubles wall": 0, "beyond intact end": 0, "hollows input": 0}
    if len(fill_F) == 0:
        return np.zeros(0, dtype=bool), counts
    if profile is not None:
        thickness = profile.wall_thickness
    else:
        if edge is None:
            edge = float(igl.avg_edge_length(original_V, original_F))
        thickness = 2.0 * edge
    centroids = fill_V[fill_F].mean(axis=1)
    inside_wall = winding_number(original_V, original_F, centroids) > 0.5
    inside_wall[inside_wall] = _farther_than(centroids[inside_wall], original_V, original_F,
                                             0.25 * thickness)
    counts["inside wall"] = int(inside_wall.sum())
    keep = ~inside_wall
    if profile is not None:
        rh = _to_half_plane(centroids, axis)
        outside = polygon_signed_distance(rh, profile.polygon) > thickness
        counts["outside envelope"] = int((outside & keep).sum())
        keep &= ~outside
    if profile is not None and len(profile.guessed_heights):
        h = rh[:, 1]
        guessed = np.zeros(len(h), dtype=bool)
        for low, high in profile.guessed_heights:
            guessed |= (h > low) & (h < high)
        counts["guessed"] = int((guessed & keep).sum())
        keep &= ~guessed
    if profile is not None and covered is not None:
        doubles = np.zeros(len(keep), dtype=bool)
        doubles[keep] = doubled_wall(centroids[keep], _face_normals(fill_V, fill_F)[keep],
                                     original_V, original_F, thickness, 0.5 * covered)
        counts["doubles wall"] = int(doubles.sum())
        keep &= ~doubles
    if support is not None:
        beyond = np.zeros(len(keep), dtype=bool)
        beyond[keep] = beyond_intact_end(centroids[keep], original_V, original_F, support,
                                         thickness, parts=igl.facet_components(fill_F[keep])[1],
                                         breaks=breaks)
        counts["beyond intact end"] = int(beyond.sum())
        keep &= ~beyond
    if others is not None and len(others[1]):
        OV, OF = others
        sqr, face, _ = igl.point_mesh_squared_distance(centroids, OV, OF)
        same_way = np.einsum("ij,ij->i", _face_normals(fill_V, fill_F),
                             _face_normals(OV, OF)[face]) > 0.5
        overlap = (sqr < (0.5 * thickness) ** 2) & same_way
        counts["overlap"] = int((overlap & keep).sum())
        keep &= ~overlap
    hollows = np.zeros(len(keep), dtype=bool)
    hollows[keep] = hollows_input(fill_V, fill_F[keep], original_V, original_F, thickness,
                                  others=others)
    counts["hollows input"] = int(hollows.sum())
    return keep & ~hollows, counts


def drop_small_parts(V, F, keep, min_faces=MIN_PART_FACES):
    """The triangles `keep` of (V, F) without connected parts under `min_faces`: (V', F')."""
    F = np.asarray(F, dtype=np.int64)[keep]
    if len(F) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    _, component = igl.facet_components(F)
    size = np.bincount(component)
    return submesh(V, F, size[component] >= min_faces)[:2]


def describe_failures(counts, what):
    """A note on the triangles a check dropped, or None when none were."""
    parts = [f"{n} {name}" for name, n in counts.items() if n]
    if not parts:
        return None
    return f"never-worse check dropped {what} triangles: " + ", ".join(parts)


def stitch_shortfall(original, repaired, joined, *, n_points=40_000, rng=0):
    """How much of what the fill wins over the original a stitched mesh gives up.

    The repaired mesh (the original with its fill beside it) stands in for
    the intact vessel: the original differs from it by what the fill adds,
    the stitched mesh should differ from it by little. The shortfall is the
    volume where the stitched mesh and the repaired one disagree over the
    volume where the original and the repaired one do: 0 for a stitched mesh
    that encloses just what the repaired one does, 1 for one no closer to it
    than the original (it undoes the whole repair). Occupancy is the
    generalised winding number (`core.meshutil.occupancy`), sampled in the
    box of the stitched mesh's new triangles and the fill, where the meshes
    differ, and more sparsely (a quarter of the points) in the box of all
    three, for differences far from the break.

    Parameters
    ----------
    original, repaired, joined : tuple of (n, 3) float and (m, 3) int
        The original, the original followed by its fill, and the stitched
        mesh (the original's vertices first, as `core.stitch` returns it).
    n_points : int
        Points drawn near the new triangles (a quarter as many in the whole box).
    rng : None, int or numpy.random.Generator
        Seed for the points.

    Returns
    -------
    shortfall : float
        At least 0; above 1 when the stitched mesh is farther from the
        repaired one than the original is (0 when all three agree).
    shares : dict of str to float
        Volumes as shares of what the original encloses: "fill gain" (where
        the original and the repaired mesh disagree), "lost original",
        "lost fill" (enclosed by the repaired mesh, not the stitched one) and
        "added" (enclosed by the stitched mesh, not the repaired one).
    """
    rng = np.random.default_rng(rng)
    n = len(original[0])
    new = [np.asarray(repaired[0])[n:]]
    JF = np.asarray(joined[1], dtype=np.int64)
    new.append(np.asarray(joined[0])[JF[(JF >= n).any(axis=1)].ravel()])
    new = np.vstack(new)
    every = np.vstack([original[0], repaired[0], joined[0]])
    lo, hi = every.min(axis=0), every.max(axis=0)
    P = lo + rng.random((max(int(n_points) // 4, 1), 3)) * (hi - lo)
    weight = np.full(len(P), np.prod(hi - lo) / len(P))
    if len(new):
        margin = 0.02 * float(np.linalg.norm(hi - lo))
        near_lo, near_hi = np.maximum(new.min(axis=0) - margin, lo), np.minimum(
            new.max(axis=0) + margin, hi)
        outside = ~((P >= near_lo) & (P <= near_hi)).all(axis=1)
        near = near_lo + rng.random((int(n_points), 3)) * (near_hi - near_lo)
        P = np.vstack([P[outside], near])
        weight = np.r_[weight[outside], np.full(len(near), np.prod(near_hi - near_lo) / len(near))]
    in_o, in_r, in_j = (occupancy(*mesh, P) for mesh in (original, repaired, joined))
    volume = float(weight[in_o].sum())

    def share(mask):
        return float(weight[mask].sum()) / volume if volume > 0 else 0.0

    shares = {"fill gain": share(in_o != in_r), "lost original": share(in_o & in_r & ~in_j),
              "lost fill": share(~in_o & in_r & ~in_j), "added": share(in_j & ~in_r)}
    disagree = share(in_j != in_r)
    if shares["fill gain"] <= 0:
        return (0.0 if disagree <= 0 else float("inf")), shares
    return disagree / shares["fill gain"], shares
