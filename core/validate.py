"""The one input validator: every entry point of core passes meshes through here.

Bad input raises `ValueError` with a message a restorer can act on. Repairs
that lose nothing of substance (degenerate faces, duplicate or unreferenced
vertices) are made and reported in `CleanMesh.notes`, and `vertex_map` carries
results on the cleaned mesh back to the caller's vertices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import igl
import numpy as np
import scipy.sparse as sp

from .meshutil import bounding_box_diagonal, submesh

MIN_VERTICES = 100
MIN_FACES = 100
# A face is degenerate when its height is below this fraction of its longest
# edge (an angle of about 1e-6 radians): its cotangents and normal are round-off.
DEGENERATE_HEIGHT = 1e-6
# A mesh whose second principal spread is below this fraction of the first is a line.
COLLINEAR_SPREAD = 1e-5


@dataclass
class CleanMesh:
    """A validated triangle mesh and how it relates to the input.

    Attributes
    ----------
    V : (n, 3) float
        Vertices of the cleaned mesh.
    F : (m, 3) int
        Triangles of the cleaned mesh, all of non-zero area.
    vertex_map : (n_input,) int
        For each input vertex, its index in `V`, or -1 if it was dropped
        (unreferenced by any face).
    n_components : int
        Number of connected components of the cleaned mesh. All of them are
        analysed together: the fragments of one vessel share its axis.
        Counted when first read if not given (`components` None): the
        algorithms pass meshes on without reading it.
    notes : list of str
        What was repaired, in words.
    """

    V: np.ndarray
    F: np.ndarray
    vertex_map: np.ndarray
    notes: list = field(default_factory=list)
    components: int | None = field(default=None, repr=False)

    @property
    def n_components(self):
        if self.components is None:
            self.components = count_components(self.F, len(self.V))
        return self.components

    def to_input(self, values, fill=0.0):
        """Carry per-vertex `values` (n, ...) on the cleaned mesh back to the input vertices."""
        values = np.asarray(values)
        out = np.full((len(self.vertex_map), *values.shape[1:]), fill, dtype=values.dtype)
        kept = self.vertex_map >= 0
        out[kept] = values[self.vertex_map[kept]]
        return out


def validate_points(V, name="V"):
    """Check an (n, 3) array of finite coordinates; return it as float64."""
    try:
        V = np.asarray(V, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be an (n, 3) array of numbers") from err
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3); got {V.shape}")
    if len(V) == 0:
        raise ValueError("the mesh is empty: it has no vertices")
    if not np.isfinite(V).all():  # one flat pass; the rows only to name the bad ones
        bad = ~np.isfinite(V).all(axis=1)
        raise ValueError(
            f"{int(bad.sum())} vertices have NaN or infinite coordinates "
            f"(first at index {int(np.flatnonzero(bad)[0])}); fix or delete them first"
        )
    return V


def validate_faces(F, n_vertices):
    """Check a triangle index array into `n_vertices` vertices; return it as int64.

    Parameters
    ----------
    F : (m, 3) int, or whole numbers of another dtype
    n_vertices : int

    Returns
    -------
    (m, 3) int64

    Raises
    ------
    ValueError
        No faces (a point cloud), a wrong shape, indices that are not whole
        numbers or out of range.
    """
    if F is None or np.size(F) == 0:
        raise ValueError(
            f"the mesh has {n_vertices} vertices but no faces: point clouds are not "
            "supported; mesh it first (for example Poisson reconstruction)"
        )
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F must have shape (m, 3) (triangles); got {F.shape}")
    if not np.issubdtype(F.dtype, np.integer):
        if not np.all(np.isfinite(F)) or np.any(F != np.round(F)):
            raise ValueError("F must hold whole vertex indices")
    F = F.astype(np.int64)
    if F.min() < 0 or F.max() >= n_vertices:
        raise ValueError(
            f"face indices must lie in [0, {n_vertices - 1}]; found {F.min()}..{F.max()}"
        )
    return F


def validate_mesh(V, F, *, min_vertices=MIN_VERTICES, merge_tolerance=1e-9):
    """Validate and clean a triangle mesh.

    Parameters
    ----------
    V : (n, 3) float
        Vertex positions.
    F : (m, 3) int
        Triangle indices into `V`.
    min_vertices : int
        Fewest vertices (after cleaning) worth analysing.
    merge_tolerance : float
        Vertices closer than this fraction of the bounding-box diagonal are
        merged (scans often split vertices along seams).

    Returns
    -------
    CleanMesh

    Raises
    ------
    ValueError
        Empty mesh, wrong shapes, non-finite coordinates, face indices out of
        range, a point cloud (no faces), no face of non-zero area, or a mesh
        too small to analyse.
    """
    V = validate_points(V)
    F = validate_faces(F, len(V))
    notes = []
    n_input = len(V)

    diag = bounding_box_diagonal(V)
    if diag == 0:
        raise ValueError("all vertices coincide: the mesh has no extent")

    # Merge coincident vertices first: it turns split seams into shared edges
    # and exposes faces that collapse to an edge or a point.
    vertex_map = np.arange(n_input)
    SV = V
    if _may_have_coincident_vertices(V, merge_tolerance * diag):
        SV, _, SVJ, SF = igl.remove_duplicate_vertices(V, F, merge_tolerance * diag)
    if len(SV) < len(V):
        notes.append(f"merged {len(V) - len(SV)} duplicate vertices")
        V, F = np.asarray(SV, dtype=float), np.asarray(SF, dtype=np.int64)
        vertex_map = np.asarray(SVJ, dtype=np.int64).ravel()

    degenerate = degenerate_faces(V, F)
    if degenerate.all():
        raise ValueError("every face of the mesh has zero area (its vertices are collinear or "
                         "coincide): there is no surface to analyse")
    if degenerate.any():
        notes.append(f"dropped {int(degenerate.sum())} degenerate (zero-area or sliver) faces")
        F = F[~degenerate]

    # Duplicate faces (the same three vertices) add nothing but weight.
    _, first = np.unique(_row_keys(np.sort(F, axis=1), len(V)), return_index=True)
    if len(first) < len(F):
        notes.append(f"dropped {len(F) - len(first)} duplicate faces")
        F = F[np.sort(first)]

    fins = fin_faces(F, len(V))
    if fins.any():
        notes.append(f"dropped {int(fins.sum())} fin faces (a triangle hanging by one edge "
                     "from the surface, making that edge non-manifold)")
        F = F[~fins]

    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    if not used.all():
        notes.append(f"ignored {int((~used).sum())} vertices that no face uses")
        V, F, kept = submesh(V, F)
        new_index = np.full(len(used), -1, dtype=np.int64)
        new_index[kept] = np.arange(len(kept))
        vertex_map = new_index[vertex_map]

    # Faces can pass one by one while the whole mesh is a line (an ASCII file
    # rounds collinear points a hair apart): no surface to analyse either.
    spread = np.sqrt(np.maximum(np.linalg.eigvalsh(np.cov(V.T)), 0.0))
    if spread[1] <= COLLINEAR_SPREAD * spread[2]:
        raise ValueError("the vertices lie on a line (the mesh is collinear): there is no "
                         "surface to analyse")

    if len(V) < min_vertices or len(F) < MIN_FACES:
        raise ValueError(
            f"the mesh is too small to analyse: {len(V)} vertices and {len(F)} faces "
            f"after cleaning (at least {min_vertices} and {MIN_FACES} are needed)"
        )

    # One directed-edge matrix serves the orientation check and the components
    # (re-orienting faces reverses edges but joins no new vertices).
    edges = directed_edge_counts(F, len(V))
    F, flipped = orient_consistently(V, F, edges=edges)
    if flipped:
        notes.append(f"re-oriented {flipped} faces whose orientation disagreed with their "
                     "neighbours")

    n_components = _components(edges)
    if n_components > 1:
        notes.append(f"the mesh has {n_components} separate parts; all are analysed together")
    assert len(vertex_map) == n_input
    return CleanMesh(V=V, F=F, vertex_map=vertex_map, notes=notes, components=int(n_components))


def _may_have_coincident_vertices(V, tolerance):
    """False when no two rows of `V` (n, 3) round to one point of a grid of spacing `tolerance`.

    That is libigl's test in `remove_duplicate_vertices` (coordinates over
    `tolerance`, rounded half away from zero), made with one hash per
    vertex and a sort of n numbers instead of a sort of its rows: equal
    rows give equal hashes, so distinct hashes prove there is nothing to
    merge. True (a collision, or coordinates too large to hash) leaves the
    answer to libigl.
    """
    Q = V / tolerance
    # floor(|q| + 0.5) with q's sign is libigl's ceil(q - 0.5) for q < 0 exactly.
    rounded = np.abs(Q)
    rounded += 0.5
    np.floor(rounded, out=rounded)
    if not rounded.max() < 2.0**62:
        return True
    K = np.copysign(rounded, Q, out=rounded).astype(np.int64).view(np.uint64)
    # Multipliers: the 64-bit golden-ratio constant and two of xxHash64's primes; the
    # products wrap around, which a hash may do.
    key = np.sort(K[:, 0] * np.uint64(0x9E3779B97F4A7C15) + K[:, 1] * np.uint64(0xC2B2AE3D27D4EB4F)
                  + K[:, 2] * np.uint64(0x165667B19E3779F9))
    return bool(np.any(key[1:] == key[:-1]))


def fin_faces(F, n_vertices):
    """Faces whose other two edges are free while one edge has more than two faces.

    Such a fin (left on real scans by merging a seam's vertices) encloses
    nothing and makes an otherwise closed scan non-manifold, so that it is
    neither closed nor stitched. Checked only where libigl finds the mesh
    not edge-manifold.

    Parameters
    ----------
    F : (m, 3) int
    n_vertices : int

    Returns
    -------
    (m,) bool
    """
    fins = np.zeros(len(F), dtype=bool)
    if len(F) == 0 or igl.is_edge_manifold(np.asarray(F, dtype=np.int64))[0]:
        return fins
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, index, counts = np.unique(_row_keys(edges, n_vertices), return_inverse=True,
                                 return_counts=True)
    faces_on_edge = counts[index.ravel()].reshape(3, -1).T  # (m, 3): per face, per edge
    return ((faces_on_edge == 1).sum(axis=1) == 2) & (faces_on_edge > 2).any(axis=1)


def degenerate_faces(V, F, *, height=DEGENERATE_HEIGHT):
    """Faces with a repeated vertex or a height below `height` times their longest edge.

    The test is relative to each face, so it does not depend on the mesh's
    scale or placement: a sliver with a vertex on the opposite edge is caught
    whatever its absolute area.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    (m,) bool
    """
    # Contiguous per-coordinate columns: several times faster than (m, 3)
    # rows and np.cross.
    P = [np.ascontiguousarray(V[:, k]) for k in range(3)]
    C = [np.ascontiguousarray(F[:, j]) for j in range(3)]
    u = [p[C[1]] - p[C[0]] for p in P]
    v = [p[C[2]] - p[C[0]] for p in P]
    collapsed = (C[0] == C[1]) | (C[1] == C[2]) | (C[0] == C[2])
    area2_sq = ((u[1] * v[2] - u[2] * v[1]) ** 2 + (u[2] * v[0] - u[0] * v[2]) ** 2
                + (u[0] * v[1] - u[1] * v[0]) ** 2)
    uu = u[0] ** 2 + u[1] ** 2 + u[2] ** 2
    vv = v[0] ** 2 + v[1] ** 2 + v[2] ** 2
    ww = (v[0] - u[0]) ** 2 + (v[1] - u[1]) ** 2 + (v[2] - u[2]) ** 2
    longest2 = np.maximum(np.maximum(uu, vv), ww)
    # area2 = height * longest edge, so height / longest = area2 / longest^2.
    return collapsed | ~(area2_sq > (height * longest2) ** 2)


def orient_consistently(V, F, *, edges=None):
    """Make neighbouring faces agree in orientation, component by component.

    A consistently oriented mesh uses each edge once in each direction.
    Where some edge is used twice in the same direction, every orientable
    patch is re-oriented by breadth-first search (libigl `bfs_orient`) and
    then given the sign most of its area had in the input; where the input
    is split about evenly (a clear majority is missing), the sign whose
    normals point away from the mesh's centroid (for a closed part:
    positive volume).

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    edges : (n, n) sparse csr, optional
        `directed_edge_counts(F, n)`, if already built.

    Returns
    -------
    F : (m, 3) int
        Faces (the input array itself if nothing needed flipping).
    flipped : int
        Number of faces whose orientation changed.
    """
    if edges is None:
        edges = directed_edge_counts(F, int(F.max()) + 1)
    if not edges.nnz or edges.data.max() <= 1:
        return F, 0
    G, patch = igl.bfs_orient(F)
    G = np.asarray(G, dtype=np.int64)
    patch = np.asarray(patch).ravel()
    T = V[F]
    normal2 = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])  # twice the area times the normal
    area2 = np.linalg.norm(normal2, axis=1)
    # bfs_orient may also rotate a face's corners: compare orientations by normals.
    TG = V[G]
    kept = np.einsum("ij,ij->i", np.cross(TG[:, 1] - TG[:, 0], TG[:, 2] - TG[:, 0]),
                     normal2) > 0
    vote = np.bincount(patch, weights=np.where(kept, area2, -area2))
    total = np.bincount(patch, weights=area2)
    centroid = (area2 @ T.mean(axis=1)) / area2.sum()
    outward = np.einsum("ij,ij->i", TG.mean(axis=1) - centroid,
                        np.cross(TG[:, 1] - TG[:, 0], TG[:, 2] - TG[:, 0]))
    outward = np.bincount(patch, weights=outward)
    decisive = np.abs(vote) >= 0.1 * total
    flip_patch = np.where(decisive, vote < 0, outward < 0)
    flip = flip_patch[patch]
    G[flip] = G[flip][:, ::-1]
    TG = V[G]
    changed = np.einsum("ij,ij->i", np.cross(TG[:, 1] - TG[:, 0], TG[:, 2] - TG[:, 0]),
                        normal2) < 0
    flipped = int(np.count_nonzero(changed))
    return (G, flipped) if flipped else (F, 0)


def directed_edge_counts(F, n):
    """How often each directed edge (i, j) of the faces `F` (m, 3) occurs, (n, n) sparse csr.

    A consistently oriented mesh uses each edge at most once per direction,
    so an entry above 1 is an orientation conflict (or a non-manifold edge).
    The sparse build sorts each vertex' few edges, not all 3m of them.
    """
    rows, cols = F.ravel(), F[:, [1, 2, 0]].ravel()
    counts = sp.csr_matrix((np.ones(len(rows), dtype=np.int32), (rows, cols)), shape=(n, n))
    counts.sum_duplicates()
    return counts


def _row_keys(rows, n):
    """One integer per row of `rows` (k, c) int in [0, n): equal rows, equal keys."""
    rows = np.asarray(rows, dtype=np.int64)
    if float(n) ** rows.shape[1] < 2.0**63:
        key = np.zeros(len(rows), dtype=np.int64)
        for col in rows.T:
            key = key * n + col
        return key
    return np.ascontiguousarray(rows).view(np.dtype((np.void, 8 * rows.shape[1]))).ravel()


def mesh_scale(V, F=None):
    """Length scales of a mesh: (bounding-box diagonal, mean edge length or None).

    The mean edge length of large meshes is estimated on an even subset of
    about 100k faces (it is a scale, not a measurement).
    """
    diag = bounding_box_diagonal(V)
    if F is None:
        return diag, None
    F = np.asarray(F)
    F = F[::max(1, len(F) // 100_000)]
    return diag, float(igl.avg_edge_length(V, F))


def validated_mesh(V, F, validated=False):
    """`validate_mesh(V, F)`, or the same result without the work for a mesh already through it.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    validated : bool
        (V, F) came out of `validate_mesh` (or was built from such meshes by
        the algorithms: sub-meshes, rigid copies, blends), so it is used as
        it is: every vertex kept, no notes. Validation is idempotent, so on
        such a mesh this is what `validate_mesh` would return.

    Returns
    -------
    CleanMesh
    """
    if not validated:
        return validate_mesh(V, F)
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    return CleanMesh(V=V, F=F, vertex_map=np.arange(len(V)))


def count_components(F, n):
    """Number of connected parts of the triangles `F` (m, 3) int over `n` vertices."""
    return _components(directed_edge_counts(F, n))


def _components(edges):
    # One direction of each face's edges suffices for weak connectivity.
    return int(sp.csgraph.connected_components(edges, directed=True, connection="weak")[0])
