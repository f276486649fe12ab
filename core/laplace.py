"""Cotangent Laplace-Beltrami operator, its eigenpairs, and a coarse proxy mesh.

The spectral descriptors (HKS, WKS) need the low end of the spectrum of the
generalised problem ``L phi = lambda M phi`` with the cotangent stiffness
matrix ``L`` (positive semi-definite here) and the Voronoi mass matrix ``M``
(Meyer et al. 2003, the scheme of the paper). Eigenpairs come from ARPACK in
shift-invert mode around a slightly negative shift, so the factorised matrix
``L - sigma M`` is positive definite even though ``L`` is singular.

Eigenpairs cost grows fast with the mesh and with ``k`` (the HKS and WKS
times in ``benchmarks/results/descriptor_matching.md``), so `ProxyMesh` offers the
interactive alternative: decimate to a few thousand vertices, compute there,
and carry per-vertex functions back to the full mesh by barycentric
interpolation on the closest proxy triangle.
"""

from __future__ import annotations

import fast_simplification
import igl
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import AnalysisError
from .meshutil import face_areas, submesh
from .validate import degenerate_faces

# fast-simplification's gentlest schedule: its default (7) leaves several times
# larger eigenvalue errors on large reductions (benchmarks/results/descriptor_matching.md).
SIMPLIFICATION_AGGRESSIVENESS = 3
# Cotangent weights are clamped to this magnitude (angles within about 0.006
# degrees of 0 or 180): a sliver that survives validation must not put 1e10
# into the operator. Well-shaped meshes never reach it.
MAX_COTANGENT = 1e4


def cotangent_operators(V, F):
    """Cotangent stiffness and Voronoi mass matrices.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    L : (n, n) sparse csc, positive semi-definite (minus libigl's cotmatrix, with the
        weights clamped to `MAX_COTANGENT`)
    M : (n, n) sparse csc, diagonal Voronoi areas
    """
    V = np.ascontiguousarray(V, dtype=float)
    F = np.ascontiguousarray(F, dtype=np.int64)
    n = len(V)
    # Half cotangents per face, column k for the edge opposite corner k.
    half_cot = np.clip(np.nan_to_num(igl.cotmatrix_entries(V, F), nan=0.0),
                       -MAX_COTANGENT / 2, MAX_COTANGENT / 2)
    i = F[:, [1, 2, 0]].ravel()
    j = F[:, [2, 0, 1]].ravel()
    w = half_cot.ravel()
    W = sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([i, j]), np.concatenate([j, i]))),
                      shape=(n, n)).tocsr()
    L = sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W
    M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)
    # Meshes with slivers can produce zero Voronoi areas; a tiny floor keeps
    # M positive definite without changing any meaningful entry.
    area = np.nan_to_num(M.diagonal(), nan=0.0)
    floor = 1e-12 * max(float(area.max()), np.finfo(float).tiny)
    if np.any(~(area > floor)):
        M = sp.diags(np.maximum(area, floor)).tocsc()
    return sp.csc_matrix(L), sp.csc_matrix(M)


class LaplaceBeltrami:
    """The Laplace-Beltrami operator of one mesh: build once, query eigenpairs many times.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Attributes
    ----------
    L : (n, n) sparse, cotangent stiffness (positive semi-definite)
    M : (n, n) sparse, diagonal Voronoi mass
    area : float
        Total surface area (the trace of M).
    """

    def __init__(self, V, F):
        V = np.asarray(V, dtype=float)
        F = np.asarray(F, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
            raise ValueError("V must be (n, 3) and F must be (m, 3)")
        self.n = len(V)
        self.L, self.M = cotangent_operators(V, F)
        self.area = float(self.M.diagonal().sum())
        # Shift relative to the scale of the first non-zero eigenvalue
        # (about 1 / area), so the shifted matrix is definite but the
        # eigenvalues near zero stay the best-separated ones.
        self._sigma = -1e-3 / self.area
        self._cache = None

    def eigenpairs(self, k, *, progress=None):
        """The `k` smallest eigenpairs of L phi = lambda M phi.

        Parameters
        ----------
        k : int
            Number of eigenpairs, 1 <= k < n.

        Returns
        -------
        evals : (k,) float, ascending, the first one close to 0 (per component)
        evecs : (n, k) float, M-orthonormal (phi.T M phi = I)
        """
        k = int(k)
        if not 1 <= k < self.n - 1:
            raise ValueError(f"eigenpairs: k must lie in [1, {self.n - 2}]; got {k}")
        if self._cache is not None and self._cache[0].shape[0] >= k:
            evals, evecs = self._cache
            return evals[:k], evecs[:, :k]
        # Lanczos finds repeated eigenvalues (symmetric shapes have many) only
        # through restarts and round-off, and at the end of the wanted set it
        # can miss copies; computing a few more than asked keeps the returned
        # ones complete. ncv near 1.5 k keeps ARPACK's re-orthogonalisation
        # (the dominant cost at large k) below that of the default 2 k + 1.
        wanted = min(self.n - 2, k + max(6, k // 20))
        ncv = min(self.n - 1, max(2 * wanted + 1, 20) if wanted < 40 else int(1.5 * wanted) + 10)
        # A fixed start vector: ARPACK's own is random, so results would
        # differ from call to call.
        v0 = np.random.default_rng(0).uniform(0.5, 1.5, self.n)
        evals, evecs = spla.eigsh(
            self.L, k=wanted, M=self.M, sigma=self._sigma, which="LM", ncv=ncv, tol=1e-8, v0=v0
        )
        order = np.argsort(evals)
        evals = np.maximum(evals[order], 0.0)
        evecs = evecs[:, order]
        self._cache = (evals, evecs)
        return evals[:k], evecs[:, :k]


# Quadric decimation costs about 6 microseconds per input vertex; above this
# size a linear vertex clustering first brings the mesh to CLUSTER_FACTOR
# times the target, so the quadric pass only sees a few hundred thousand.
CLUSTER_ABOVE = 300_000
CLUSTER_FACTOR = 2


def decimate(V, F, target_vertices):
    """A coarse copy of a mesh with about `target_vertices` vertices.

    Quadric edge collapse (fast-simplification, gentle schedule); very
    large meshes are first reduced by vertex clustering on a grid of cells
    several input edges wide (linear time). Degenerate faces and
    unreferenced vertices are removed, face orientation is kept.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    target_vertices : int

    Returns
    -------
    U : (k, 3) float
    G : (l, 3) int

    Raises
    ------
    AnalysisError
        If nothing usable is left (every face degenerate).
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    if len(V) > max(CLUSTER_ABOVE, 2 * CLUSTER_FACTOR * target_vertices):
        V, F = cluster_vertices(V, F, CLUSTER_FACTOR * target_vertices)
    # Faces ~ 2 x vertices on a closed surface; scale by the input's ratio
    # so open scans get about the requested vertex count too.
    faces = max(4, round(target_vertices * len(F) / len(V)))
    if faces < len(F):
        U, G = fast_simplification.simplify(
            V, F.astype(np.int32), target_count=faces, agg=SIMPLIFICATION_AGGRESSIVENESS
        )
        V, F = np.asarray(U, dtype=float), np.asarray(G, dtype=np.int64)
    # Edge collapses can leave slivers; their cotangents and barycentric
    # coordinates are round-off, so they go (the validator's test).
    F = F[~degenerate_faces(V, F)]
    if len(F) == 0:
        raise AnalysisError("proxy decimation", "every proxy face is degenerate")
    V, F, _ = submesh(V, F)
    return V, F


def cluster_vertices(V, F, target_vertices):
    """Vertex clustering: merge the vertices in each cell of a grid sized for the target.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    target_vertices : int
        About how many clusters to make (the cell is sized from the area).

    Returns
    -------
    U : (k, 3) float
        Mean position of each cluster.
    G : (l, 3) int
        The faces whose corners fell in three different cells, without duplicates.
    """
    area = float(face_areas(V, F).sum())
    # A surface crosses about area / cell^2 cells (a little more where it bends).
    cell = np.sqrt(area / target_vertices)
    index = np.floor((V - V.min(axis=0)) / cell).astype(np.int64)
    dims = index.max(axis=0) + 1
    key = (index[:, 0] * dims[1] + index[:, 1]) * dims[2] + index[:, 2]
    _, cluster = np.unique(key, return_inverse=True)
    cluster = cluster.ravel()
    counts = np.bincount(cluster)
    U = np.column_stack([np.bincount(cluster, V[:, k]) for k in range(3)]) / counts[:, None]
    G = cluster[F]
    G = G[(G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 0] != G[:, 2])]
    s = np.sort(G, axis=1)
    n = len(U)
    _, first = np.unique((s[:, 0] * n + s[:, 1]) * n + s[:, 2], return_index=True)
    return U, G[np.sort(first)]


def laplace_eigenpairs(V, F, k):
    """The `k` smallest eigenpairs of the cotangent Laplacian (one-off use).

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    k : int

    Returns
    -------
    evals : (k,) float
    evecs : (n, k) float, M-orthonormal
    """
    return LaplaceBeltrami(V, F).eigenpairs(k)


class ProxyMesh:
    """A decimated copy of a mesh and the map that carries functions back to it.

    Decimation is quadric edge collapse by fast-simplification at a gentle
    aggressiveness rather than libigl's `igl.decimate` (shortest edge
    first): on a 200k-vertex vase reduced to 5k it is faster and keeps the
    low eigenvalues closer, folding no face (the figures are in
    ``benchmarks/results/descriptor_matching.md``).

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    target_vertices : int
        Approximate vertex count of the proxy. If the mesh is not larger
        than about 1.2 times this, the proxy is the mesh itself.

    Attributes
    ----------
    V, F : the proxy mesh
    is_identity : bool
        True if no decimation was needed.
    n_folded : int
        Proxy faces flipped against the input surface (0 on a good proxy):
        the input vertices that land on them mostly have opposite normals.
    """

    def __init__(self, V, F, target_vertices=5000):
        V = np.asarray(V, dtype=float)
        F = np.asarray(F, dtype=np.int64)
        target_vertices = int(target_vertices)
        if target_vertices < 100:
            raise ValueError(f"proxy_vertices must be at least 100; got {target_vertices}")
        self.n_full = len(V)
        self.is_identity = len(V) <= 1.2 * target_vertices
        if self.is_identity:
            self.V, self.F, self.n_folded = V, F, 0
            return
        self.V, self.F = decimate(V, F, target_vertices)
        self._face, self._bary = self._locate(V)
        self.n_folded = self._count_folded(V, F)

    def _locate(self, P):
        _, face, closest = igl.point_mesh_squared_distance(P, self.V, self.F)
        T = self.F[face]
        bary = igl.barycentric_coordinates(
            closest, self.V[T[:, 0]], self.V[T[:, 1]], self.V[T[:, 2]]
        )
        # Clamp round-off outside the triangle; rows still sum to one. A row
        # that is not finite or sums to nothing (a near-degenerate triangle)
        # takes the value of the nearest corner instead.
        bary = np.clip(np.nan_to_num(bary, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
        total = bary.sum(axis=1)
        bad = ~(total > 1e-12)
        if bad.any():
            corner_d = np.linalg.norm(self.V[T[bad]] - closest[bad, None, :], axis=2)
            bary[bad] = np.eye(3)[np.argmin(corner_d, axis=1)]
            total[bad] = 1.0
        bary /= total[:, None]
        return face, bary

    def _count_folded(self, V, F):
        # A proxy face is folded if the input vertices that land on it have
        # normals pointing, on average, against it.
        normals = igl.per_vertex_normals(V, F)
        T = self.V[self.F]
        face_normals = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        agreement = np.einsum("ij,ij->i", normals, face_normals[self._face])
        votes = np.bincount(self._face, weights=np.sign(agreement), minlength=len(self.F))
        return int(np.count_nonzero(votes < 0))

    def to_full(self, values):
        """Carry per-proxy-vertex `values` (n_proxy, ...) to the full mesh (n, ...)."""
        values = np.asarray(values)
        if values.shape[0] != len(self.V):
            raise ValueError(
                f"values must have one row per proxy vertex ({len(self.V)}); got {values.shape[0]}"
            )
        if self.is_identity:
            return values.copy()
        T = self.F[self._face]
        out = np.zeros((self.n_full, *values.shape[1:]), dtype=float)
        for c in range(3):
            w = self._bary[:, c].reshape((-1,) + (1,) * (values.ndim - 1))
            out += w * values[T[:, c]]
        return out

