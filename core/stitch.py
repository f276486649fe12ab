"""One stitched surface: the original and its fill joined into a single mesh along the break.

Three routes, chosen by the input:

- **boolean** (the input is a closed, manifold solid, e.g. a scan with its
  fracture faces): the part the fill adds is voxelised with a two-voxel
  overlap into the original, its surface placed on the fill's by the signed
  distance to it, and joined to the original by an exact boolean union
  (manifold3d). The original's surface is kept exactly wherever it exists;
  the missing piece is then the exact difference stitched minus original,
  with no clearance step along the break.
- **bridge** (the input is open but edge-manifold, as most scans of broken
  pots are): the fill's triangles lying on the original are dropped, and the
  fill's border is bridged to the break's border by a strip of triangles
  (`bridge_fill`): one edge-manifold surface, closed wherever every break
  border found a fill border beside it. Borders that find none are left open
  as they are and named in the notes.
- **voxel** (the input is not edge-manifold): the inside of original plus
  fill (winding number above one half) is sampled on a voxel grid and its
  surface extracted by marching cubes of the signed distance to them: a
  closed, manifold surface on theirs, with the voxel's resolution.
"""

from __future__ import annotations

import igl
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from .meshutil import (
    distance_within,
    is_watertight,
    longest_edges_squared,
    occupancy,
    ragged_ranges,
    signed_volume,
)
from .piece import missing_piece, piece_voxel
from .progress import report, sub_progress
from .validate import degenerate_faces

MAX_VOXELS = 3_000_000
REGION_CHECK = 4  # every 4th voxel of a region off the surface is read (_occupancy_grid)
CROSSING_CHUNK = 2_000_000  # (face, grid line) pairs at a time in closed_inside_grid


def _grid(lo, hi, voxel, pad=2):
    counts = np.ceil((hi - lo) / voxel).astype(int) + 1 + 2 * pad
    origin = lo - pad * voxel
    axes = [origin[k] + voxel * np.arange(counts[k]) for k in range(3)]
    return counts, origin, axes


def _surface(occupied, axes, voxel, surface=None):
    """Closed, outward marching-cubes surface of a boolean grid.

    With ``surface`` (V, F), the mesh whose inside `occupied` samples, the
    field is the signed distance to it at the grid points beside a change of
    `occupied` (positive inside, clipped to two voxels): the surface then
    follows the mesh to well within a voxel wherever the mesh bounds the
    occupied region (a thin wall keeps its thickness), and elsewhere runs
    midway between the grid points. Without it, the field is the lightly
    blurred grid, which rounds and thins a wall a few voxels thick.
    """
    occupied = np.asarray(occupied, dtype=bool)
    if surface is None:
        field = ndimage.gaussian_filter(occupied.astype(float), sigma=0.6) - 0.5
    else:
        clip = 2.0 * voxel
        field = np.where(occupied, clip, -clip)
        # Marching cubes reads the field only at the ends of grid edges it crosses.
        beside = occupied ^ ndimage.binary_erosion(occupied, border_value=1)
        beside |= ~occupied & ndimage.binary_dilation(occupied)
        origin = np.array([a[0] for a in axes])
        distance = distance_within(*surface, origin + np.argwhere(beside) * voxel, clip)
        # Off zero, so that no grid point lies on the surface extracted.
        distance = np.maximum(distance, 1e-6 * voxel)
        field[beside] = np.where(occupied[beside], distance, -distance)
    counts = occupied.shape
    Z, Y, X = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    points = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    values = np.ascontiguousarray(field.transpose(2, 1, 0)).ravel()
    V, F, _ = igl.marching_cubes(values, points, int(counts[0]), int(counts[1]),
                                 int(counts[2]), 0.0)
    V, F = np.asarray(V), np.asarray(F, dtype=np.int64)
    if len(F) and signed_volume(V, F) < 0:
        F = F[:, ::-1]
    return V, np.ascontiguousarray(F)


def _surface_samples(V, F, voxel):
    """Points on the triangles of (V, F), at least one in every voxel they cross.

    Vertices, centroids and edge midpoints do for triangles up to two voxels
    long; a longer one (a coarse scan's triangle across a thin wall) is
    sampled on a barycentric grid of about a voxel, or the band of voxels
    evaluated one by one would have gaps through which inside and outside
    join. Returns (k, 3) float.
    """
    samples = [V, V[F].mean(axis=1), 0.5 * (V[F[:, 0]] + V[F[:, 1]]),
               0.5 * (V[F[:, 1]] + V[F[:, 2]]), 0.5 * (V[F[:, 2]] + V[F[:, 0]])]
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    longest = np.sqrt(longest_edges_squared(V, F))
    steps = np.ceil(longest / voxel).astype(np.int64)
    for n in np.unique(steps[longest > 2 * voxel]):
        i, j = np.triu_indices(n + 1)  # j >= i: weights (j - i, i) / n with a sum <= 1
        u, w = (j - i) / n, i / n
        chosen = steps == n
        a = A[chosen, None, :]
        samples.append((a + u[None, :, None] * (B[chosen, None, :] - a)
                        + w[None, :, None] * (C[chosen, None, :] - a)).reshape(-1, 3))
    return np.vstack(samples)


def _occupancy_grid(V, F, axes, band=3, known=None, band_surface=None):
    """Inside of (V, F) by winding number on the grid `axes`, evaluated where it matters.

    Only voxels within `band` voxels of the surface are evaluated one by one;
    a connected region of the voxels farther away is all inside or all
    outside where the surface bounds it, so one winding number decides it,
    checked on every `REGION_CHECK`-th voxel of the region: where an open
    surface leaves inside and outside to meet in air, a region whose checks
    disagree is evaluated voxel by voxel.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    axes : list of three (nx,), (ny,), (nz,) float
        Grid coordinates, equally spaced.
    band : int
        Voxels evaluated one by one on either side of the surface.
    known : (nx, ny, nz) bool, optional
        Inside of a closed solid that (V, F) adds to: the inside of both is
        `known` and, off it, where the winding number of (V, F) alone is
        above one half (the solid's own is 0 there: exactly, off its surface).
    band_surface : tuple of (p, 3) float and (q, 3) int, optional
        The surface the band follows (default: (V, F)); with `known`, that of
        the solid and (V, F) together, so that no region crosses either.

    Returns the (nx, ny, nz) bool occupancy and the (nx, ny, nz) bool near-surface mask.
    """
    counts = tuple(len(a) for a in axes)
    origin = np.array([a[0] for a in axes])
    voxel = float(axes[0][1] - axes[0][0])
    samples = _surface_samples(*(band_surface or (V, F)), voxel)
    ijk = np.clip(np.rint((samples - origin) / voxel).astype(np.int64), 0,
                  np.array(counts) - 1)
    near = np.zeros(counts, dtype=bool)
    near[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    near = ndimage.binary_dilation(near, iterations=band)
    # The voxels to read: those `known` does not settle.
    unknown = np.ones(counts, dtype=bool) if known is None else ~known
    evaluated = near & unknown
    labels, n_labels = ndimage.label(~near)
    reps = np.zeros((0, 3), dtype=np.int64)
    if n_labels:
        firsts = ndimage.minimum_position(np.ones(counts), labels, index=np.arange(1, n_labels + 1))
        reps = np.asarray(firsts, dtype=np.int64).reshape(-1, 3)
    # An open surface (a fill alone) does not bound those regions: its inside and outside
    # meet in air between its border and the break. Every REGION_CHECK-th voxel of a region
    # is read too; a region whose readings disagree is read voxel by voxel.
    lattice = np.zeros(counts, dtype=bool)
    lattice[::REGION_CHECK, ::REGION_CHECK, ::REGION_CHECK] = True
    checks = np.argwhere(lattice & (labels > 0) & unknown)
    idx = np.argwhere(evaluated)
    winding = occupancy(V, F, origin + np.vstack([idx, reps, checks]) * voxel)
    inside = np.zeros(counts, dtype=bool)
    inside[evaluated] = winding[:len(idx)]
    region_inside = winding[len(idx):len(idx) + len(reps)]
    check_inside = winding[len(idx) + len(reps):]
    check_label = labels[tuple(checks.T)]
    mixed = np.zeros(n_labels + 1, dtype=bool)
    mixed[check_label[check_inside != region_inside[check_label - 1]]] = True
    if known is not None:
        region_inside = region_inside | known[tuple(reps.T)]
        inside |= known
    if n_labels:
        inside |= np.r_[False, region_inside & ~mixed[1:]][labels]
    if mixed.any():
        rest = np.argwhere(mixed[labels] & unknown)
        inside[tuple(rest.T)] = occupancy(V, F, origin + rest * voxel)
    return inside, near


def closed_inside_grid(V, F, axes):
    """Inside of a closed, outward-oriented mesh on a grid, by crossings along grid lines.

    Each grid line along x is crossed with every triangle over it; a grid
    point's winding number is the signed count of the crossings beyond it
    (+1 where the surface faces +x), exact for a closed surface wherever the
    point is off it. The lines are moved off the grid by a few millionths of
    a voxel, so that none runs exactly through a vertex or an edge.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
        A closed, consistently oriented surface (`is_closed_manifold`).
    axes : list of three (nx,), (ny,), (nz,) float
        Grid coordinates, equally spaced with the same step.

    Returns
    -------
    (nx, ny, nz) bool
        Grid points inside.
    """
    counts = np.array([len(a) for a in axes])
    origin = np.array([a[0] for a in axes])
    voxel = float(axes[0][1] - axes[0][0])
    corners = (np.asarray(V, dtype=float)[np.asarray(F)] - origin) / voxel  # (m, 3, 3)
    corners[:, :, 1:] -= np.array([3.1e-6, 2.3e-6])  # the lines at (j + 3.1e-6, k + 2.3e-6)
    lo = np.maximum(np.ceil(corners[:, :, 1:].min(axis=1)), 0).astype(np.int64)
    hi = np.minimum(np.floor(corners[:, :, 1:].max(axis=1)), counts[1:] - 1).astype(np.int64)
    span = np.maximum(hi - lo + 1, 0)
    per_face = span[:, 0] * span[:, 1]
    # Faces in chunks of about CROSSING_CHUNK (face, line) pairs: long slivers over many
    # lines stay within memory.
    chunk_of_face = np.cumsum(per_face) // CROSSING_CHUNK
    n_slots = int(counts[1] * counts[2]) * (int(counts[0]) + 1)
    steps = np.zeros(n_slots)
    for chunk in np.unique(chunk_of_face[per_face > 0]):
        faces = np.flatnonzero((chunk_of_face == chunk) & (per_face > 0))
        line, stop, sign = _line_crossings(corners, lo, span, per_face, faces, counts)
        steps += np.bincount(line * (counts[0] + 1), weights=sign, minlength=n_slots)
        steps -= np.bincount(line * (counts[0] + 1) + stop, weights=sign, minlength=n_slots)
    winding = np.cumsum(steps.reshape(-1, counts[0] + 1)[:, :-1], axis=1)
    return (winding > 0.5).reshape(counts[1], counts[2], counts[0]).transpose(2, 0, 1)


def _line_crossings(corners, lo, span, per_face, faces, counts):
    """Crossings of `faces` with the grid lines over them: line index, stop index, sign."""
    run, local = ragged_ranges(per_face[faces])
    face = faces[run]
    j = lo[face, 0] + local // span[face, 1]
    k = lo[face, 1] + local % span[face, 1]
    A, B, C = corners[face, 0], corners[face, 1], corners[face, 2]

    def edge(P, Q):  # edge function of the line's point in the (y, z) projection
        return (Q[:, 1] - P[:, 1]) * (k - P[:, 2]) - (Q[:, 2] - P[:, 2]) * (j - P[:, 1])

    wa, wb, wc = edge(B, C), edge(C, A), edge(A, B)
    area = wa + wb + wc
    hit = ((wa > 0) & (wb > 0) & (wc > 0)) | ((wa < 0) & (wb < 0) & (wc < 0))
    x = (wa * A[:, 0] + wb * B[:, 0] + wc * C[:, 0])[hit] / area[hit]
    # The projected triangle is counter-clockwise (area > 0) when its normal faces +x.
    sign = np.where(area[hit] > 0, 1.0, -1.0)
    # A crossing at x counts for the grid points before it: i < x, i.e. i < ceil(x).
    stop = np.clip(np.ceil(x), 0, counts[0]).astype(np.int64)
    return j[hit] * counts[2] + k[hit], stop, sign


def default_voxel(V, F):
    """About the mean edge length, within 1/400 and 1/100 of the diagonal."""
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    return float(np.clip(igl.avg_edge_length(V, F), diag / 400.0, diag / 100.0))


def is_closed_manifold(F):
    """Every edge shared by exactly two faces, used once in each direction."""
    return is_watertight(F) and bool(igl.is_edge_manifold(np.asarray(F, dtype=np.int64))[0])


def is_edge_manifold(F):
    """No edge shared by more than two faces (an open surface may still qualify)."""
    F = np.asarray(F, dtype=np.int64)
    return len(F) > 0 and bool(igl.is_edge_manifold(F)[0])


def seal_pinholes(V, F, max_vertices=8):
    """Close the holes of zero area that dropping degenerate faces leaves in a closed solid.

    A sliver whose vertex lies on its opposite edge is dropped when a mesh is
    cleaned, which opens a closed solid (a boolean's output, say) at a hole
    of no area. Such a hole is closed again by a fan of (equally flat)
    triangles, so that the solid counts as closed.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    max_vertices : int
        Largest hole looked at.

    Returns
    -------
    F : (m', 3) int or None
        The triangles with the pinholes closed, or None if the mesh is not a
        closed manifold once they are (it has a real hole, or none at all).
    count : int
        Pinholes closed.
    """
    loops = boundary_loops(F, len(V))
    fans = [np.array([(loop[0], loop[k + 1], loop[k]) for k in range(1, len(loop) - 1)])
            for loop in loops if len(loop) <= max_vertices]
    if not loops or len(fans) < len(loops) or not all(degenerate_faces(V, fan).all()
                                                       for fan in fans):
        return None, 0
    sealed = np.vstack([F, *fans])
    return (sealed, len(fans)) if is_closed_manifold(sealed) else (None, 0)


def _manifold(V, F):
    import manifold3d

    mesh = manifold3d.Mesh(vert_properties=np.ascontiguousarray(V, dtype=np.float32),
                           tri_verts=np.ascontiguousarray(F, dtype=np.uint32))
    solid = manifold3d.Manifold(mesh)
    if solid.status() != manifold3d.Error.NoError:
        raise ValueError(f"not a manifold solid ({solid.status()})")
    return solid


def _from_manifold(solid):
    mesh = solid.to_mesh()
    return (np.asarray(mesh.vert_properties, dtype=float)[:, :3],
            np.asarray(mesh.tri_verts, dtype=np.int64))


# ---------------------------------------------------------------- bridging (open inputs)

def _half_edges(F):
    return np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])


def boundary_loops(F, n_vertices):
    """The boundary of a triangle mesh as closed loops of vertices, in half-edge order.

    Parameters
    ----------
    F : (m, 3) int
        Triangles.
    n_vertices : int

    Returns
    -------
    loops : list of (k,) int
        Each loop's vertices such that ``loop[i] -> loop[i + 1]`` is a
        boundary half-edge of a triangle (the surface lies to the left of
        the loop seen from outside). Loops through a vertex where the
        boundary touches itself are left out.
    """
    half = _half_edges(np.asarray(F, dtype=np.int64))
    key = half.min(axis=1) * n_vertices + half.max(axis=1)
    _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    border = half[counts[inverse] == 1]
    out_degree = np.bincount(border[:, 0], minlength=n_vertices)
    in_degree = np.bincount(border[:, 1], minlength=n_vertices)
    simple = (out_degree == 1) & (in_degree == 1)
    following = np.full(n_vertices, -1)
    following[border[:, 0]] = border[:, 1]
    seen = np.zeros(n_vertices, dtype=bool)
    loops = []
    for start in border[:, 0]:
        if seen[start]:
            continue
        loop, v = [], start
        while not seen[v]:
            seen[v] = True
            loop.append(v)
            v = following[v]
        if v == start and simple[loop].all() and len(loop) >= 3:
            loops.append(np.array(loop, dtype=np.int64))
    return loops


def _trim_fill(V, F, fill_V, fill_F, clearance):
    """The fill without the triangles lying on the original, nor what that leaves ragged.

    Drops fill triangles whose centroid is within `clearance` of the original
    (they double its surface), then triangles at vertices where the fill's
    boundary would touch itself, so that each fill border is a simple loop.
    """
    if len(fill_F) == 0:
        return fill_F
    sqr, _, _ = igl.point_mesh_squared_distance(fill_V[fill_F].mean(axis=1), V, F)
    fill_F = fill_F[sqr > clearance**2]
    for _ in range(4):
        if len(fill_F) == 0:
            break
        half = _half_edges(fill_F)
        n = len(fill_V)
        key = half.min(axis=1) * n + half.max(axis=1)
        _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
        out_degree = np.bincount(half[counts[inverse] == 1, 0], minlength=n)
        pinched = out_degree > 1
        if not pinched.any():
            break
        fill_F = fill_F[~pinched[fill_F].any(axis=1)]
    return fill_F


class _Border:
    """The open boundary of the joined mesh, to find which border lies beside which.

    `loops` (list of (k,) int), `part` (per loop, (k,) int: the part of each
    vertex, 0 for the original, 1.. for each connected part of the fill),
    `claimed` (per loop, (k,) bool: edge ``i -> i + 1`` already bridged in
    this pass) and a KD-tree of points sampled along every loop edge, each
    with its loop, its parameter (edge index plus fraction) and its part (-1
    for an edge between two parts, a bridge's own edge).
    """

    def __init__(self, V, F, part_of_vertex, samples_per_edge=4):
        self.V = V
        self.loops = boundary_loops(F, len(V))
        self.part = [part_of_vertex[loop] for loop in self.loops]
        self.claimed = [np.zeros(len(loop), dtype=bool) for loop in self.loops]
        fractions = np.arange(samples_per_edge) / samples_per_edge
        points, owner, param, part = [], [], [], []
        for index, loop in enumerate(self.loops):
            a, b = V[loop], V[np.roll(loop, -1)]
            points.append((a[:, None] + fractions[None, :, None] * (b - a)[:, None]).reshape(-1, 3))
            owner.append(np.full(len(loop) * samples_per_edge, index))
            param.append((np.arange(len(loop))[:, None] + fractions[None, :]).ravel())
            p = self.part[index]
            part.append(np.repeat(np.where(p == np.roll(p, -1), p, -1), samples_per_edge))
        self.points = np.vstack(points) if points else np.zeros((0, 3))
        self.owner = np.concatenate(owner) if owner else np.zeros(0, dtype=np.int64)
        self.param = np.concatenate(param) if param else np.zeros(0)
        self.sample_part = np.concatenate(part) if part else np.zeros(0, dtype=np.int64)
        self._all_samples = None

    def _tree(self):
        """A KD-tree of the samples of every part (not of bridges' own edges), and their indices."""
        if self._all_samples is None:
            valid = np.flatnonzero(self.sample_part >= 0)
            self._all_samples = (cKDTree(self.points[valid]) if len(valid) else None, valid)
        return self._all_samples

    def partners(self, index, tolerance):
        """For each vertex of loop `index`: the nearest border of another part within `tolerance`.

        Returns (partner loop or -1, parameter on it) per vertex.
        """
        loop, own = self.loops[index], self.part[index]
        partner = np.full(len(loop), -1)
        param = np.zeros(len(loop))
        for part in np.unique(own):
            rows = np.flatnonzero(own == part)
            chosen = self._nearest_of_others(self.V[loop[rows]], int(part), tolerance)
            found = chosen >= 0
            partner[rows[found]] = self.owner[chosen[found]]
            param[rows[found]] = self.param[chosen[found]]
        return partner, param

    def _nearest_of_others(self, points, part, tolerance):
        """Per point, the nearest sample of another part within `tolerance` (its index), or -1.

        From one tree of all samples, asked for every sample within reach:
        a tree per part without its own samples cost more (a fill in many
        parts built hundreds of them).
        """
        tree, valid = self._tree()
        chosen = np.full(len(points), -1)
        if tree is None or len(points) == 0:
            return chosen
        near = tree.query_ball_point(points, tolerance)
        row = np.repeat(np.arange(len(points)), [len(n) for n in near])
        sample = valid[np.concatenate([np.asarray(n, dtype=np.int64) for n in near])]
        other = self.sample_part[sample] != part
        row, sample = row[other], sample[other]
        squared = ((self.points[sample] - points[row]) ** 2).sum(axis=1)
        # Per point (row) the sample of least distance: the first of its rows in this order.
        order = np.lexsort((squared, row))
        row, sample = row[order], sample[order]
        first = np.r_[True, row[1:] != row[:-1]] if len(row) else np.zeros(0, dtype=bool)
        chosen[row[first]] = sample[first]
        return chosen


def _zip(a, b, position):
    """Triangles joining the arc `a` to the arc `b` run alongside it in the opposite sense.

    `a` follows its loop's half-edges, `b` runs against its loop's;
    `position` is where each vertex of `a` projects onto `b` (as a fractional
    index into `b`, non-decreasing). Each step advances along `a` while its
    next vertex projects before `b`'s next vertex, else along `b`, so the
    strip follows the projection whatever the two borders' spacing. The
    triangles use each arc edge once, in the sense opposite to its own
    triangle, so the joined surface is consistently oriented.
    """
    i = j = 0
    p, q = len(a) - 1, len(b) - 1
    triangles = []
    while i < p or j < q:
        if j == q or (i < p and position[i + 1] <= j + 0.5):
            triangles.append((a[i + 1], a[i], b[j]))
            i += 1
        else:
            triangles.append((b[j], b[j + 1], a[i]))
            j += 1
    # Where the two arcs meet (the end of a slit), a step would repeat a vertex.
    return [t for t in triangles if len(set(t)) == 3]


def _runs(partner, claimed, part):
    """Maximal runs of fill edges whose two ends share a partner loop, not yet bridged.

    Returns a list of (first vertex, edge count, partner); a run of all the
    loop's edges is the whole loop.
    """
    m = len(partner)
    good = ((partner >= 0) & (partner == np.roll(partner, -1)) & ~claimed & (part > 0)
            & (part == np.roll(part, -1)))
    if good.all() and (partner == partner[0]).all() and (part == part[0]).all():
        return [(0, m, int(partner[0]))]
    runs = []
    # Start after an edge that breaks the run, so that no run wraps past index 0 unseen.
    start = int(np.flatnonzero(~good)[0]) + 1 if (~good).any() else 0
    i = 0
    while i < m:
        e = (start + i) % m
        if not good[e]:
            i += 1
            continue
        length = 1
        while i + length < m and good[(e + length) % m] and \
                partner[(e + length) % m] == partner[e] and part[(e + length) % m] == part[e]:
            length += 1
        runs.append((e, length, int(partner[e])))
        i += length
    return runs


def _bridge_run(border, index, first, length, partner, param):
    """The triangles bridging one run of loop `index` to its partner loop, or None."""
    loop, other = border.loops[index], border.loops[partner]
    m, mo = len(loop), len(other)
    whole = length == m
    a_idx = (first + np.arange(length + 1)) % m
    j0 = int(np.rint(param[a_idx[0]])) % mo
    if whole and partner != index:
        b_idx = (j0 - np.arange(mo + 1)) % mo
    else:
        j1 = int(np.rint(param[a_idx[-1]])) % mo
        b_idx = (j0 - np.arange((j0 - j1) % mo + 1)) % mo
    edges_b = b_idx[1:]
    if border.claimed[partner][edges_b].any():
        return None
    if partner == index and np.isin(edges_b, a_idx[:-1]).any():
        return None  # a slit's two sides would overlap
    Va, Vb = border.V[loop[a_idx]], border.V[other[b_idx]]
    length_a = np.linalg.norm(np.diff(Va, axis=0), axis=1).sum()
    length_b = np.linalg.norm(np.diff(Vb, axis=0), axis=1).sum()
    # A partner arc far longer or shorter than the run runs the wrong way round; a whole
    # loop zipped to a far longer one (a small fill part to the whole break) is a lid of
    # long triangles across the hole.
    ratio = (length_b + 1e-12) / (length_a + 1e-12)
    if not 0.4 <= ratio <= 2.5:
        return None
    border.claimed[index][a_idx[:-1]] = True
    border.claimed[partner][edges_b] = True
    # Where each vertex of the run projects onto the partner arc, counted along it.
    steps = np.diff(param[a_idx])
    steps = np.mod(steps + 0.5 * mo, mo) - 0.5 * mo  # unwrapped across the loop's index 0
    position = j0 - (param[a_idx[0]] + np.r_[0.0, np.cumsum(steps)])
    position = np.maximum.accumulate(np.clip(position, 0, len(b_idx) - 1))
    if whole and partner != index:
        position[-1] = len(b_idx) - 1
    return _zip(loop[a_idx], other[b_idx], position)


def _orient_fill_parts(border, JF, fill_part, n_original, tolerance):
    """Flip the fill parts whose border runs the same way as the break border beside it.

    Beside a seam of two consistently oriented surfaces the two borders run
    in opposite senses. Returns the triangles with those parts reversed and
    whether any was.
    """
    V = border.V
    votes = np.zeros(int(fill_part.max(initial=0)) + 1)
    for index, loop in enumerate(border.loops):
        part = int(border.part[index][0])
        if part == 0:
            continue
        partner, param = border.partners(index, tolerance)
        near = np.flatnonzero(partner >= 0)
        near = near[[border.part[partner[i]][0] == 0 for i in near]]
        if len(near) == 0:
            continue
        tangent = V[loop[(near + 1) % len(loop)]] - V[loop[near - 1]]
        theirs = []
        for i in near:
            other = border.loops[partner[i]]
            e = int(np.floor(param[i])) % len(other)
            theirs.append(V[other[(e + 1) % len(other)]] - V[other[e]])
        agree = np.einsum("ij,ij->i", tangent, np.asarray(theirs))
        votes[part - 1] += np.sign(agree).sum()
    flip = votes > 0
    if not flip.any():
        return JF, False
    JF = JF.copy()
    rows = n_original + np.flatnonzero(flip[fill_part])
    JF[rows] = JF[rows, ::-1]
    return JF, True


def _bridge_pass(JV, SF, part_of_vertex, tolerance, *, slits_only=False):
    """One pass over the open borders: the bridge triangles of every run that finds a partner.

    With `slits_only`, only the two sides of one loop holding both the
    original and fill (a slit a partial bridge left) are bridged.
    """
    border = _Border(JV, SF, part_of_vertex)
    bridges = []
    for index in range(len(border.loops)):
        parts = border.part[index]
        if not (parts > 0).any() or (slits_only and (parts == parts[0]).all()):
            continue
        partner, param = border.partners(index, tolerance)
        if slits_only:
            partner = np.where(partner == index, partner, -1)
        for first, length, other in _runs(partner, border.claimed[index], parts):
            triangles = _bridge_run(border, index, first, length, other, param)
            if triangles:
                bridges += triangles
    return np.asarray(bridges, dtype=np.int64).reshape(-1, 3)


def _close_small_holes(JV, JF, part_of_vertex, spacing, max_vertices=16):
    """Triangles over the small holes the bridges leave, where the fill meets the original.

    A small hole with two sides (an arc of the original facing an arc of the
    fill) is zipped side to side by arc length; a smaller one (at most half
    as many vertices) where more sides meet, or in the fill itself, gets a
    fan. The original's own holes are left as they are.
    """
    triangles = []
    for loop in boundary_loops(JF, len(JV)):
        parts = part_of_vertex[loop]
        perimeter = np.linalg.norm(JV[loop] - JV[np.roll(loop, -1)], axis=1).sum()
        if len(loop) > max_vertices or perimeter > 2 * max_vertices * spacing:
            continue
        side = parts > 0  # fill or original
        starts = np.flatnonzero(side != np.roll(side, 1))
        if len(starts) == 2:
            loop = np.roll(loop, -starts[0])
            a, b = loop[: starts[1] - starts[0]], loop[starts[1] - starts[0]:][::-1]
            ua = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(JV[a], axis=0), axis=1))]
            ub = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(JV[b], axis=0), axis=1))]
            position = np.interp(ua / max(ua[-1], 1e-300) * ub[-1], ub, np.arange(len(b)))
            triangles += _zip(a, b, position)
        elif len(loop) <= max_vertices // 2 and (parts > 0).any():
            triangles += [(loop[0], loop[k + 1], loop[k]) for k in range(1, len(loop) - 1)]
    return np.asarray(triangles, dtype=np.int64).reshape(-1, 3)


def _non_manifold_rows(F, n_vertices, candidates):
    """Rows among `candidates` on an edge with more than two triangles or two of one sense."""
    half = _half_edges(F)
    rows = np.tile(np.arange(len(F)), 3)
    directed = half[:, 0] * n_vertices + half[:, 1]
    undirected = half.min(axis=1) * n_vertices + half.max(axis=1)
    _, d_inv, d_count = np.unique(directed, return_inverse=True, return_counts=True)
    _, u_inv, u_count = np.unique(undirected, return_inverse=True, return_counts=True)
    bad = (d_count[d_inv] > 1) | (u_count[u_inv] > 2)
    bad_rows = np.zeros(len(F), dtype=bool)
    bad_rows[rows[bad]] = True
    return np.flatnonzero(bad_rows & candidates)


def _add_manifold(SF, added, n_vertices):
    """`SF` with the rows `added` appended, less those that would break edge-manifoldness."""
    SF = np.vstack([SF, added])
    new = np.arange(len(SF)) >= len(SF) - len(added)
    dropped = 0
    for _ in range(8):
        bad = _non_manifold_rows(SF, n_vertices, new)
        if len(bad) == 0:
            break
        dropped += len(bad)
        SF, new = np.delete(SF, bad, axis=0), np.delete(new, bad)
    return SF, dropped


def bridge_fill(V, F, fill_V, fill_F, *, tolerance=None, passes=3):
    """Join an open original and its fill into one surface along the break.

    The fill's triangles lying on the original are dropped; every fill
    border within `tolerance` of the break border (or of another fill part's
    border) is then bridged to it with a strip of triangles, walking both
    borders by arc length (each border edge used once). Further passes bridge
    the slits that partial bridges leave, and a last pass reaches three times
    as far across such slits; the small holes left after that are closed
    (`_close_small_holes`). A border that
    finds no partner within `tolerance` is left open as it is.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the original (an edge-manifold surface, usually open).
    F : (m, 3) int
        Its triangles.
    fill_V : (k, 3) float
        Vertices of the fill.
    fill_F : (l, 3) int
        Its triangles, oriented like the original (a part oriented the other
        way is flipped).
    tolerance : float, optional
        Largest gap bridged (default: three mean edge lengths).
    passes : int
        Bridging passes at `tolerance` (before the slit pass).

    Returns
    -------
    stitched : tuple of (p, 3) float and (q, 3) int
        One edge-manifold, consistently oriented surface: the original's
        vertices first, unchanged, then the fill's it uses.
    summary : dict
        ``bridged`` share of the original's border length bridged,
        ``open_loops`` boundary loops left, ``open_share`` their length over
        the original's border length, ``flipped`` whether a fill part was
        reversed, ``dropped`` bridge triangles left out to keep it manifold.
    """
    n = len(V)
    edge = float(igl.avg_edge_length(V, F))
    spacing = max(edge, float(igl.avg_edge_length(fill_V, fill_F)) if len(fill_F) else edge)
    tolerance = 3.0 * spacing if tolerance is None else float(tolerance)
    fill_F = _trim_fill(V, F, fill_V, fill_F, clearance=0.5 * edge)
    fill_part = (igl.facet_components(fill_F)[1] if len(fill_F)
                 else np.zeros(0, dtype=np.int64))
    JV = np.vstack([V, fill_V])
    JF = np.vstack([F, fill_F + n])
    part_of_vertex = np.zeros(len(JV), dtype=np.int64)
    part_of_vertex[(fill_F + n).ravel()] = np.repeat(fill_part + 1, 3)
    SF, flipped = _orient_fill_parts(_Border(JV, JF, part_of_vertex), JF, fill_part, len(F),
                                     tolerance)
    dropped = 0
    for k in range(int(passes) + 1):
        # The last pass reaches three times as far, but only across slits.
        last = k == int(passes)
        bridges = _bridge_pass(JV, SF, part_of_vertex, tolerance * (3.0 if last else 1.0),
                               slits_only=last)
        if len(bridges) == 0 and not last:
            continue
        SF, lost = _add_manifold(SF, bridges, len(JV))
        dropped += lost
    SF, lost = _add_manifold(SF, _close_small_holes(JV, SF, part_of_vertex, spacing), len(JV))
    dropped += lost
    # Fill vertices no triangle uses go; the original's stay, in order.
    used = np.zeros(len(JV), dtype=bool)
    used[:n] = True
    used[SF.ravel()] = True
    SV, SF = JV[used], (np.cumsum(used) - 1)[SF]
    return (SV, SF), _bridge_summary(V, F, SV, SF, flipped, dropped)


def _bridge_summary(V, F, SV, SF, flipped, dropped):
    """What `bridge_fill` reports: the share of the break border bridged and what stayed open."""
    n = len(V)

    def border_length(X, loops, only_original):
        total = 0.0
        for loop in loops:
            step = np.linalg.norm(X[loop] - X[np.roll(loop, -1)], axis=1)
            if only_original:
                step = step[(loop < n) & (np.roll(loop, -1) < n)]
            total += float(step.sum())
        return total

    before = border_length(V, boundary_loops(F, n), False)
    open_loops = boundary_loops(SF, len(SV))
    still_open = border_length(SV, open_loops, True)
    return {"bridged": 1.0 - still_open / before if before > 0 else 1.0,
            "open_loops": len(open_loops),
            "open_share": border_length(SV, open_loops, False) / before if before > 0 else 0.0,
            "flipped": flipped, "dropped": dropped}


def _stitch_boolean(V, F, fill_V, fill_F, voxel, want_piece, progress):
    """The boolean route, or the reason it failed (a str) if manifold3d refuses a solid."""
    RV, RF, axes = _fill_grid(V, F, fill_V, fill_F, voxel, closed=True)
    try:
        original = _manifold(V, F)
        in_original = closed_inside_grid(V, F, axes)
        report(progress, 0.1, "stitching: inside of original and fill")
        # The closed original's winding number is exactly 1 inside it and 0 outside: the
        # fill's alone decides the rest (a third of the time of both together's).
        inside, _ = _occupancy_grid(fill_V, fill_F, axes, known=in_original,
                                    band_surface=(RV, RF))
        added = inside & ~in_original
        # Small specks of winding-number noise along the original's surface are no fill.
        added = ndimage.binary_opening(added)
        if not added.any():
            return (V, F), _EMPTY, "boolean", ["stitched: the fill adds nothing to the closed "
                                               "original"]
        report(progress, 0.6, "stitching: exact union with the original")
        # Two voxels into the original, so that the union fuses instead of touching; out of
        # it, the inside before the opening, so that a thin part beside the fill's body keeps
        # its thickness. Its surface then follows the fill's to within the voxel.
        grown = ndimage.binary_dilation(added, iterations=2) & inside
        PV, PF = _surface(grown, axes, voxel, surface=(RV, RF))
        grown_solid = _manifold(PV, PF)
        stitched = original + grown_solid
        # Stitched minus original is the grown solid minus the original: the same solid (the
        # same triangles, on the pots measured), a tenth of the time of a boolean with the union.
        piece = _from_manifold(grown_solid - original) if want_piece else _EMPTY
        notes = ["stitched by exact boolean union (manifold3d): the original's surface is kept "
                 "as it is"]
        return _from_manifold(stitched), piece, "boolean", notes
    except ValueError as err:
        return f"boolean route failed ({err}): stitched on voxels"


_EMPTY = (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))


def _fill_grid(V, F, fill_V, fill_F, voxel, *, closed):
    """Original plus fill as one mesh, and the grid axes: around the fill only if `closed`."""
    RV = np.vstack([V, fill_V])
    RF = np.vstack([F, fill_F + len(V)])
    if closed:
        lo = np.maximum(fill_V.min(axis=0) - 4 * voxel, RV.min(axis=0))
        hi = np.minimum(fill_V.max(axis=0) + 4 * voxel, RV.max(axis=0))
    else:
        lo, hi = RV.min(axis=0), RV.max(axis=0)
    _, _, axes = _grid(lo, hi, voxel)
    return RV, RF, axes


def _stitch_voxel(V, F, fill_V, fill_F, voxel, route_note, want_piece, progress):
    """The voxel route: marching cubes of the inside of original plus fill."""
    RV, RF, axes = _fill_grid(V, F, fill_V, fill_F, voxel, closed=False)
    report(progress, 0.1, "stitching: inside of original and fill")
    inside, near = _occupancy_grid(RV, RF, axes)
    origin = np.array([a[0] for a in axes])
    report(progress, 0.6, "stitching: surface of the solid")
    SV, SF = _surface(inside, axes, voxel, surface=(RV, RF))
    if not is_watertight(SF):
        raise ValueError("the stitched surface could not be closed; try another voxel size")
    if not want_piece:
        return (SV, SF), _EMPTY, "voxel", [route_note]
    report(progress, 0.8, "stitching: the missing piece")
    # The piece: inside, not within a voxel of the original nor inside it.
    candidates = np.argwhere(inside & near)
    points = origin + candidates * voxel
    sqr, _, _ = igl.point_mesh_squared_distance(points, V, F)
    covered = (sqr < voxel**2) | occupancy(V, F, points)
    added = inside & ~near
    added[tuple(candidates[~covered].T)] = True
    added &= ~_occupancy_grid(V, F, axes)[0] | near
    added = ndimage.binary_opening(added)
    piece = _surface(added, axes, voxel) if added.any() else _EMPTY
    return (SV, SF), piece, "voxel", [route_note]


def _capped_voxel(voxel, points):
    """`voxel`, grown if need be so that the box of `points` (k, 3) holds at most MAX_VOXELS."""
    volume = float(np.prod(np.ptp(points, axis=0) + 8 * voxel))
    return max(float(voxel), (volume / MAX_VOXELS) ** (1.0 / 3.0))


def _stitch_bridge(V, F, fill_V, fill_F, want_piece, progress):
    """The bridge route, with notes on what stayed open."""
    report(progress, 0.1, "stitching: bridging the fill's border to the break's")
    (SV, SF), summary = bridge_fill(V, F, fill_V, fill_F)
    notes = [f"stitched by bridging the fill's border to the break's border: "
             f"{summary['bridged']:.0%} of the original's open border bridged"]
    if summary["open_loops"]:
        notes.append(f"{summary['open_loops']} border loop(s) left open as they are (as long "
                     f"as {summary['open_share']:.0%} of the original's open border): no fill "
                     "border beside them to bridge to (the vessel's own rim, or damage the "
                     "fill does not reach)")
    else:
        notes.append("the stitched surface is closed (watertight)")
    if summary["flipped"]:
        notes.append("a fill part faced the other way and was reversed to match the original")
    if summary["dropped"]:
        notes.append(f"{summary['dropped']} bridge triangle(s) left out where they would have "
                     "made an edge with more than two triangles")
    piece = _EMPTY
    if want_piece:
        report(progress, 0.6, "stitching: the missing piece")
        piece = bridge_piece(V, F, fill_V, fill_F, (SV, SF),
                             progress=sub_progress(progress, 0.6, 1.0))
    return (SV, SF), piece, "bridge", notes


def bridge_piece(V, F, fill_V, fill_F, stitched, *, progress=None):
    """The missing piece of a bridged mesh: what it encloses beyond the original, on voxels.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the original.
    F : (m, 3) int
        Its triangles.
    fill_V : (k, 3) float
        Vertices of the fill bridged to it.
    fill_F : (l, 3) int
        Its triangles.
    stitched : tuple of (p, 3) float and (q, 3) int
        The bridged mesh (`bridge_fill`).
    progress : callable, optional
        ``progress(fraction, message)``.

    Returns
    -------
    V : (a, 3) float
    F : (b, 3) int
        A closed, outward-oriented solid (empty arrays if nothing is added).
    """
    # The voxel is that of the original with its fill side by side: read on the bridged
    # mesh, whose bridges the thickness estimate takes for thin walls, it came out about
    # half as large and the piece cost 8 times as much for the same shape.
    voxel = piece_voxel(np.vstack([V, fill_V]), np.vstack([F, np.asarray(fill_F) + len(V)]))
    return missing_piece(*stitched, V, F, voxel=voxel, progress=progress)


def stitch_fill(V, F, fill_V, fill_F, *, voxel=None, want_piece=True, piece_on_bridge=True,
                progress=None):
    """Join an original and its fill into one mesh along the break.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the (cleaned) original.
    F : (m, 3) int
        Its triangles.
    fill_V : (k, 3) float
        Vertices of the fill.
    fill_F : (l, 3) int
        Its triangles.
    voxel : float, optional
        Voxel edge length of the boolean and voxel routes (default:
        `default_voxel` of the original).
    want_piece : bool
        Also make the missing piece (empty arrays if not).
    piece_on_bridge : bool
        With `want_piece`, also make the bridge route's piece here (a voxel
        pass of its own); False leaves it to `bridge_piece`, after a check of
        the bridged mesh. The other routes make theirs with the stitching.
    progress : callable, optional
        ``progress(fraction, message)``.

    Returns
    -------
    stitched : tuple of (p, 3) float and (q, 3) int
        One edge-manifold, outward-oriented surface: closed on the boolean
        and voxel routes, and on the bridge route wherever every break border
        had a fill border beside it (the notes say what stayed open).
    piece : tuple of (a, 3) float and (b, 3) int
        What the stitched solid adds to the original (the missing piece):
        the exact difference on the boolean route, a voxel solid otherwise
        (empty arrays if nothing is added, or if it was not asked for).
    route : str
        "boolean" (closed manifold original), "bridge" (open, edge-manifold)
        or "voxel" (not edge-manifold, or the boolean failed).
    notes : list of str

    Raises
    ------
    ValueError
        If no surface could be made (an empty original, or no closed voxel
        surface).
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    fill_V = np.asarray(fill_V, dtype=float).reshape(-1, 3)
    fill_F = np.asarray(fill_F, dtype=np.int64).reshape(-1, 3)
    if len(F) == 0:
        raise ValueError("nothing to stitch: the original has no triangles")
    closed = is_closed_manifold(F)
    pinhole_notes = []
    if not closed:
        sealed, count = seal_pinholes(V, F)
        if sealed is not None:
            F, closed = sealed, True
            pinhole_notes = [f"closed {count} hole(s) of no area left by dropped degenerate "
                             "faces: the original is a closed solid"]
    if len(fill_F) == 0:
        return (V, F), _EMPTY, "boolean" if closed else "bridge", [
            "stitched: no fill, the original as it is"]
    if not closed and is_edge_manifold(F):
        return _stitch_bridge(V, F, fill_V, fill_F, want_piece and piece_on_bridge, progress)
    if voxel is None:
        voxel = default_voxel(V, F)
    if closed:
        # The boolean route grids the fill's box only: capped by the whole vessel's box,
        # the voxel outgrew a thin wall and the union lost every voxel of the fill.
        done = _stitch_boolean(V, F, fill_V, fill_F, _capped_voxel(voxel, fill_V), want_piece,
                               progress)
        if not isinstance(done, str):
            return (*done[:3], pinhole_notes + done[3])
        route_note = done
    voxel = _capped_voxel(voxel, np.vstack([V, fill_V]))
    if not closed:
        route_note = ("the original is not edge-manifold: stitched on voxels of "
                      f"{voxel:.4g}")
    stitched, piece, route, notes = _stitch_voxel(V, F, fill_V, fill_F, voxel, route_note,
                                                  want_piece, progress)
    return stitched, piece, route, pinhole_notes + notes
