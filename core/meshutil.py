"""Small mesh and statistics helpers shared by the algorithm modules.

Each is a few lines, but written once here so that every module measures
the same thing the same way: the bounding-box diagonal that relative
lengths refer to, the sub-mesh of some faces, the enclosed volume, face and
vertex areas, weighted
quantiles, an orthonormal frame around a direction, the foot of a point on
a line, inside/outside by winding number and the faces' boundary edges.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

# Winding number above which a point counts as inside (robust to open and overlapping parts).
INSIDE_WINDING = 0.5
# `occupancy` halves triangles longer than this many times the median longest edge.
LONG_TRIANGLE = 2.0
# libigl's fast winding number is within about 0.0025 of the exact one (measured on real
# scans and generated pots); `occupancy(..., exact=True)` re-evaluates exactly the points
# within twice that of one half, up to this many point-triangle pairs.
EXACT_BAND = 0.005
EXACT_BUDGET = 2_000_000_000


def bounding_box_diagonal(V):
    """Length of the diagonal of the axis-aligned bounding box of `V`.

    Parameters
    ----------
    V : (n, 3) float
        Points (n >= 1).

    Returns
    -------
    float
        0.0 if all points coincide.
    """
    lo, hi = coordinate_range(V)
    return float(np.linalg.norm(hi - lo))


def coordinate_range(V):
    """Lowest and highest coordinates of the points `V` (n, 3): two (3,) float arrays.

    Column by column: on a million points several times faster than
    ``V.min(axis=0)``, which reduces across the short rows.
    """
    V = np.asarray(V, dtype=float)
    return (np.array([V[:, k].min() for k in range(V.shape[1])]),
            np.array([V[:, k].max() for k in range(V.shape[1])]))


def submesh(V, F, keep=None):
    """The faces `keep` of (V, F) with only the vertices they use, re-indexed.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    keep : (m,) bool or (k,) int, optional
        Faces to keep (a mask or indices); None keeps every face, which drops
        the vertices no face uses.

    Returns
    -------
    sub_V : (p, 3) float
        The used vertices, in their input order.
    sub_F : (k, 3) int64
        The kept faces, indexing `sub_V`.
    vertex_index : (p,) int64
        For each vertex of `sub_V`, its index in `V`.
    """
    V = np.asarray(V)
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if keep is not None:
        F = F[keep]
    vertex_index, inverse = np.unique(F.ravel(), return_inverse=True)
    return V[vertex_index], inverse.reshape(F.shape).astype(np.int64), vertex_index


def signed_volume(V, F):
    """Volume enclosed by a closed triangle mesh, positive if it is oriented outward.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    float
        Sum of the signed volumes of the tetrahedra joining the origin to each
        face; independent of the origin only if the mesh is closed.
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", A, np.cross(B, C)).sum() / 6.0)


def face_areas(V, F):
    """Area of each triangle.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    (m,) float
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    # Coordinate by coordinate: several times faster than np.cross on (m, 3) rows.
    X = [V[:, k] for k in range(3)]
    u = [x[F[:, 1]] - x[F[:, 0]] for x in X]
    w = [x[F[:, 2]] - x[F[:, 0]] for x in X]
    return 0.5 * np.sqrt((u[1] * w[2] - u[2] * w[1]) ** 2 + (u[2] * w[0] - u[0] * w[2]) ** 2
                         + (u[0] * w[1] - u[1] * w[0]) ** 2)


def vertex_areas(V, F):
    """A third of the area of each incident face, summed per vertex (the lumped mass).

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    (n,) float
        Zero for vertices no face uses; the entries sum to the surface area.
    """
    F = np.asarray(F, dtype=np.int64)
    return np.bincount(F.ravel(), weights=np.repeat(face_areas(V, F) / 3.0, 3),
                       minlength=len(V))


def weighted_percentile(x, w, q):
    """The smallest value of `x` at which the cumulative weight reaches `q` % of the total.

    Parameters
    ----------
    x : (n,) float
        Values (n >= 1).
    w : (n,) float
        Non-negative weights, not all zero.
    q : float
        Percentile in [0, 100].

    Returns
    -------
    float
    """
    x = np.asarray(x, dtype=float).ravel()
    w = np.asarray(w, dtype=float).ravel()
    if len(x) == 0 or len(w) != len(x):
        raise ValueError(f"a weighted percentile needs as many weights as values (n >= 1); "
                         f"got {len(x)} values and {len(w)} weights")
    order = np.argsort(x, kind="stable")
    cumulative = np.cumsum(w[order])
    index = np.searchsorted(cumulative, q / 100.0 * cumulative[-1])
    return float(x[order][min(index, len(x) - 1)])


def weighted_median(x, w):
    """`weighted_percentile(x, w, 50)`: the value splitting the total weight in half."""
    return weighted_percentile(x, w, 50.0)


def frame_from_direction(direction):
    """Rotation R (3, 3) taking `direction` onto +Y (rows are the new x, y, z axes).

    Parameters
    ----------
    direction : (3,) float
        Non-zero; need not be of unit length.

    Returns
    -------
    R : (3, 3) float
        Orthonormal, determinant +1, ``R[1]`` the unit direction, so
        ``X @ R.T`` has the height along the direction in its second column.
    """
    y = np.asarray(direction, dtype=float)
    y = y / np.linalg.norm(y)
    # Cross with the coordinate axis farthest from `y`, so the product never vanishes.
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.stack([x, y, z])


def foot_on_line(point, direction, X):
    """Foot of each point of `X` on the line through `point` along unit `direction`.

    Parameters
    ----------
    point : (3,) float
    direction : (3,) float
        Unit length.
    X : (3,) or (n, 3) float

    Returns
    -------
    (3,) or (n, 3) float
        Like `X`.
    """
    point = np.asarray(point, dtype=float)
    direction = np.asarray(direction, dtype=float)
    X = np.asarray(X, dtype=float)
    return point + np.multiply.outer((X - point) @ direction, direction)


def occupancy(V, F, points, *, exact=False):
    """Whether each point is inside the mesh (V, F): generalised winding number above one half.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
        Need not be closed: the winding number degrades gracefully on open,
        overlapping or self-intersecting surfaces.
    points : (p, 3) float
    exact : bool
        Re-evaluate with the exact winding number the points whose fast one
        is within `EXACT_BAND` of one half (beside an open border the fast
        one can be on the wrong side), where they are few enough
        (`EXACT_BUDGET` point-triangle pairs).

    Returns
    -------
    (p,) bool
        All False for a mesh without faces.
    """
    V = np.ascontiguousarray(V, dtype=float)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if len(F) == 0:
        return np.zeros(len(points), dtype=bool)
    # A long triangle is evaluated exactly for every point within its length (the tree's
    # far-field test fails there): a few hundred slivers bridging a break made this 20 times
    # slower. Halving them gives the same surface, so the same winding number, in short parts.
    squared = longest_edges_squared(V, F)
    limit = LONG_TRIANGLE**2 * float(np.median(squared))
    long = squared > limit
    if limit > 0 and long.any():
        V, halves = split_long_triangles(V, F[long], np.sqrt(limit))
        F = np.concatenate([F[~long], halves])
    w = winding_number(V, F, points)
    if exact:
        import igl

        near = np.flatnonzero(np.abs(w - INSIDE_WINDING) < EXACT_BAND)
        if 0 < len(near) * len(F) <= EXACT_BUDGET:
            w[near] = igl.winding_number(V, F, np.ascontiguousarray(points[near], dtype=float))
    return w > INSIDE_WINDING


def winding_number(V, F, points):
    """The generalised winding number of the mesh (V, F) at each point (libigl's fast one).

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    points : (p, 3) float

    Returns
    -------
    (p,) float
        Zero for a mesh without faces.
    """
    import igl  # here, not at the top: the Blender layer uses the numpy-only helpers

    if len(F) == 0:
        return np.zeros(len(points))
    return igl.fast_winding_number(np.ascontiguousarray(V, dtype=float),
                                   np.ascontiguousarray(F, dtype=np.int64),
                                   np.ascontiguousarray(points, dtype=float))


def distance_within(V, F, points, reach):
    """Distance of each point to the mesh (V, F), measured up to `reach`.

    Only the triangles whose box comes within `reach` of the points' box are
    searched (a grid about a break reads a small part of the vessel); a point
    farther than `reach` from every triangle gets `reach`.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    points : (p, 3) float
    reach : float

    Returns
    -------
    (p,) float
        At most `reach`.
    """
    import igl  # here, not at the top: the Blender layer uses the numpy-only helpers

    points = np.asarray(points, dtype=float).reshape(-1, 3)
    distance = np.full(len(points), float(reach))
    if len(points) == 0 or len(F) == 0:
        return distance
    corners = np.asarray(V, dtype=float)[np.asarray(F)]
    within = np.all((corners.min(axis=1) <= points.max(axis=0) + reach)
                    & (corners.max(axis=1) >= points.min(axis=0) - reach), axis=1)
    if within.any():
        sqr, _, _ = igl.point_mesh_squared_distance(
            points, np.asarray(V, dtype=float), np.ascontiguousarray(np.asarray(F)[within],
                                                                     dtype=np.int64))
        distance = np.minimum(np.sqrt(sqr), reach)
    return distance


def longest_edges_squared(V, F):
    """(m,) squared length of the longest edge of each triangle of (V, F).

    One coordinate at a time over contiguous columns (a quarter of the time of
    gathering V[F] on a 1M vertex scan); the sums run in the same order, so the
    lengths are the same to the bit.
    """
    corners = [np.ascontiguousarray(F[:, k]) for k in range(3)]
    columns = [np.ascontiguousarray(V[:, k]) for k in range(3)]
    longest = None
    for a, b in ((0, 1), (1, 2), (2, 0)):
        squared = 0.0
        for x in columns:
            d = x[corners[b]] - x[corners[a]]
            squared = squared + d * d
        longest = squared if longest is None else np.maximum(longest, squared)
    return longest


def split_long_triangles(V, F, max_edge):
    """The same surface with no edge longer than `max_edge`: long triangles halved repeatedly.

    Each triangle whose longest edge exceeds `max_edge` is cut at that edge's
    midpoint into two of the same orientation, until none does. The cuts
    leave T-junctions (the neighbour across the cut edge keeps it whole), so
    the result is a triangle soup covering exactly the same points: right
    for a winding number, not for topology.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    max_edge : float
        Positive length.

    Returns
    -------
    V : (n + k, 3) float
        `V` followed by the k midpoints added.
    F : (m', 3) int
        The short triangles of `F` unchanged, then the halves.
    """
    if not max_edge > 0:
        raise ValueError("max_edge must be a positive length")
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    short = []
    while len(F):
        P = V[F]
        squared = ((P[:, [1, 2, 0]] - P) ** 2).sum(axis=-1)
        corner = squared.argmax(axis=1)
        long = squared[np.arange(len(F)), corner] > max_edge**2
        short.append(F[~long])
        F, corner, P = F[long], corner[long], P[long]
        rows = np.arange(len(F))
        # Corners a, b of the long edge and c opposite: (a, b, c) -> (a, m, c), (m, b, c).
        a, b, c = F[rows, corner], F[rows, (corner + 1) % 3], F[rows, (corner + 2) % 3]
        middle = len(V) + rows
        V = np.concatenate([V, 0.5 * (P[rows, corner] + P[rows, (corner + 1) % 3])])
        F = np.concatenate([np.stack([a, middle, c], axis=1), np.stack([middle, b, c], axis=1)])
    return V, np.concatenate(short)


def ragged_ranges(counts):
    """The run and the place in it of each element of runs `counts` long, one after another.

    Parameters
    ----------
    counts : (k,) int
        Length of each run.

    Returns
    -------
    run : (counts.sum(),) int
        Which run each element belongs to.
    local : (counts.sum(),) int
        Its place in that run, from 0.
    """
    counts = np.asarray(counts, dtype=np.int64)
    run = np.repeat(np.arange(len(counts)), counts)
    local = np.arange(len(run)) - np.repeat(np.cumsum(counts) - counts, counts)
    return run, local


def edge_samples(A, B, step):
    """Points along the segments A[i] B[i] (k, 3), at most `step` apart, ends included.

    Parameters
    ----------
    A, B : (k, 3) float
        The segments' ends.
    step : float

    Returns
    -------
    (p, 3) float
    """
    length = np.linalg.norm(B - A, axis=1)
    count = np.maximum(np.ceil(length / max(step, 1e-300)).astype(np.int64), 1)
    which, local = ragged_ranges(count + 1)
    t = local / count[which]
    return A[which] + t[:, None] * (B[which] - A[which])


def boundary_edge_faces(F, n):
    """Which edges of each face lie on the mesh boundary.

    Parameters
    ----------
    F : (m, 3) int
        Triangles.
    n : int
        Number of vertices.

    Returns
    -------
    (m, 3) bool
        Entry k is True when the edge opposite corner k is a boundary edge.
    """
    # A boundary edge is one whose integer occurs once.
    _, index, counts = np.unique(_face_edge_keys(F, n), return_inverse=True,
                                 return_counts=True)
    return (counts[index] == 1).reshape(-1, 3)


def _face_edge_keys(F, n):
    """(3 m,) int: one integer per undirected edge, for edge k of each face in turn.

    Edge k of a face joins its corners k + 1 and k + 2.
    """
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    opposite = F[:, [[1, 2], [2, 0], [0, 1]]]
    return (opposite.min(axis=2) * n + opposite.max(axis=2)).ravel()


def _manifold_edge_pairs(V, F):
    """The faces on either side of each edge of exactly two faces, and their normals' cosine.

    Returns
    -------
    first, second : (e,) int
        Face-edge slots (3 face + k) of the two sides of each such edge.
    cosine : (e,) float
        Cosine between the two faces' normals; 0 where one has zero area
        (no normal).
    ends : (3 m,) bool
        Face-edge slots of boundary and non-manifold edges.
    """
    keys = _face_edge_keys(F, len(V))
    order = np.argsort(keys, kind="stable")
    _, start, counts = np.unique(keys[order], return_index=True, return_counts=True)
    ends = np.zeros(len(keys), dtype=bool)
    ends[order[np.repeat(counts != 2, counts)]] = True
    pairs = np.flatnonzero(counts == 2)
    first, second = order[start[pairs]], order[start[pairs] + 1]
    corners = np.asarray(V, dtype=float)[F]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normals, axis=1)
    normals /= np.where(length > 0, length, np.inf)[:, None]
    cosine = np.einsum("ij,ij->i", normals[first // 3], normals[second // 3])
    return first, second, cosine, ends


def boundary_or_crease_edge_faces(V, F, angle):
    """Which edges of each face end the surface: boundary, non-manifold or creased.

    A closed scan of a broken pot has no boundary at its break: its surface
    turns there, at a crease, onto the break face. An edge is creased when
    the normals of its two faces differ by more than `angle` degrees; a
    zero-area face has no normal, so its edges count as creases (at angles
    under 90 degrees).

    Parameters
    ----------
    V : (n, 3) float
        Vertices.
    F : (m, 3) int
        Triangles.
    angle : float
        Crease angle in degrees.

    Returns
    -------
    (m, 3) bool
        Entry k is True when the edge opposite corner k is a boundary edge,
        an edge of more than two faces, or a crease.
    """
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    first, second, cosine, ends = _manifold_edge_pairs(V, F)
    creased = cosine < np.cos(np.radians(angle))
    ends[first[creased]] = True
    ends[second[creased]] = True
    return ends.reshape(-1, 3)


def smooth_parts(V, F, angle):
    """Parts of a surface joined across edges that do not crease: a label per face.

    Faces are joined across edges of exactly two faces whose normals differ
    by at most `angle` degrees; a revolved wall's outer and inner sides, joined
    by its ends at right angles, come apart.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    angle : float
        Crease angle in degrees.

    Returns
    -------
    (m,) int
        Part of each face, 0 to the number of parts - 1.
    """
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0:
        return np.zeros(0, dtype=np.int64)
    first, second, cosine, _ = _manifold_edge_pairs(V, F)
    joined = cosine >= np.cos(np.radians(angle))
    graph = sparse.coo_matrix((np.ones(int(joined.sum())),
                               (first[joined] // 3, second[joined] // 3)),
                              shape=(len(F), len(F)))
    return csgraph.connected_components(graph, directed=False)[1]


# Helpers of the repair side: watertightness, and input-vertex values on the cleaned mesh.


def is_watertight(F):
    """True if every edge of `F` (m, 3) int has exactly two faces, used in opposite directions.

    An empty face array is not watertight.
    """
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0:
        return False
    half = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    # Each edge as one integer: sorting those is several times faster than sorting rows.
    n = int(F.max()) + 1
    directed = np.unique(half[:, 0] * n + half[:, 1], return_counts=True)[1]
    if (directed != 1).any():
        return False
    undirected = np.unique(half.min(axis=1) * n + half.max(axis=1), return_counts=True)[1]
    return bool((undirected == 2).all())


def values_on_clean(values, vertex_map, n_clean):
    """Carry per-input-vertex values onto the cleaned mesh: the largest of those merged.

    Cleaning merges coincident input vertices and drops unused ones
    (`core.validate.CleanMesh.vertex_map`). Each cleaned vertex takes the
    largest value of the input vertices merged into it, so that a boolean
    mask marks a cleaned vertex if any of its input vertices is marked.

    Parameters
    ----------
    values : (n_input,) bool or float
        One value per input vertex.
    vertex_map : (n_input,) int
        The cleaned index of each input vertex, -1 where it was dropped.
    n_clean : int
        Number of cleaned vertices; each has at least one input vertex.

    Returns
    -------
    (n_clean,) array of the dtype of `values`
    """
    values = np.asarray(values)
    vertex_map = np.asarray(vertex_map, dtype=np.int64)
    if values.shape != vertex_map.shape:
        raise ValueError(f"one value per input vertex is needed ({len(vertex_map)}); "
                         f"got shape {values.shape}")
    kept = vertex_map >= 0
    if values.dtype == bool:
        out = np.zeros(n_clean, dtype=bool)
        out[vertex_map[kept & values]] = True
        return out
    out = np.full(n_clean, -np.inf)
    np.maximum.at(out, vertex_map[kept], values[kept])
    return out.astype(values.dtype)


def support_on_clean(support_mask, vertex_map, n_clean):
    """A support mask on the input vertices, checked and carried onto the cleaned mesh.

    Parameters
    ----------
    support_mask : (n_input,) bool or 0/1
    vertex_map : (n_input,) int
        The cleaned index of each input vertex, -1 where it was dropped.
    n_clean : int
        Number of cleaned vertices.

    Returns
    -------
    (n_clean,) bool
        True where any input vertex merged into the cleaned one is marked.

    Raises
    ------
    ValueError
        A mask of the wrong shape, or one that is neither boolean nor 0/1.
    """
    mask = np.asarray(support_mask)
    if mask.shape != np.shape(vertex_map):
        raise ValueError(f"the support mask must hold one value per vertex ({len(vertex_map)}); "
                         f"got shape {mask.shape}")
    if mask.dtype != bool:
        if not np.isin(mask, (0, 1)).all():
            raise ValueError("the support mask must be boolean (or 0/1)")
        mask = mask.astype(bool)
    return values_on_clean(mask, vertex_map, n_clean)
