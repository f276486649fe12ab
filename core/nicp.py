"""Optimal-step non-rigid ICP (Amberg, Romdhani and Vetter 2007).

Every source vertex i carries an affine transform X_i (4, 3) acting on
homogeneous coordinates, so vertex v_i moves to ``[v_i, 1] @ X_i``. For a
decreasing sequence of stiffness values alpha the energy

    E(X) = sum_i a_i w_i^2 |[v_i, 1] X_i - u_i|^2
           + (alpha * stiffness_length)^2 sum_(i,j) k_ij |G (X_i - X_j)|^2
           + landmark term

is minimised repeatedly, each time with fresh closest-point correspondences
u_i on the target, until the deformed vertices stop moving. G =
diag(1, 1, 1, gamma) weighs the translational part of the transforms.

Normalisation (so that stiffness values mean the same on every mesh):
coordinates are centred on the source centroid and divided by the target's
bounding-box diagonal; a_i is vertex i's share of the source area (sum 1);
k_ij = (2/3) (a_i + a_j) / 2 / |v_i - v_j|^2, which makes the edge sum
approximate the area-normalised Dirichlet integral of the transform field
on any triangulation. With these units, stiffness alpha suppresses
deformations shorter than about ``alpha * stiffness_length`` diagonals, and
the paper's schedule (equally spaced from 2 to 1) with the default
``stiffness_length = 0.05`` blends over 10 % down to 5 % of the diagonal.

Correspondences farther than ``max_distance`` (1 % of the diagonal, as in the
paper) get weight zero, so geometry that has no counterpart on the target
keeps its shape instead of collapsing onto it; so do correspondences on the
target's boundary (with ``crease_angle``, also on its sharp creases, where a
closed surface ends as sharply as at a boundary) and those whose normals
disagree. With ``outlier_factor``, so do those farther than that many times
the median distance of the first matches (the usual ICP outlier rule, its
limit set where the source starts): where the source already lies on the
target, a surface that has worn away from it (a break's edge rounded off)
pulls nothing. A vertex's last distance
minus the steps it has taken since bounds its distance from below: it is
looked up again only once that bound is within ``max_distance``, which leaves
out most of a copy that is far from the surface (the weights are the same).

The normal equations (4n unknowns, three right-hand sides) are solved by
preconditioned conjugate gradients warm-started from the previous iterate.
The preconditioner drops, within each vertex's 4 x 4 data block, the
coupling between the four rows of X_i; what remains is four scalar sparse
SPD systems of size n, factorised once per stiffness step (SuperLU) and
reused by every inner iteration of that step. ``solver="direct"`` instead
factorises the whole normal matrix at every inner iteration and solves it
exactly: much slower, it is the reference the conjugate gradients are
measured against (benchmarks/nicp_speed.py).
"""

from __future__ import annotations

import time

import igl
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from .meshutil import boundary_edge_faces, boundary_or_crease_edge_faces, bounding_box_diagonal
from .progress import report
from .validate import validate_points, validated_mesh

DEFAULT_STIFFNESS = (2.0, 5.0 / 3.0, 4.0 / 3.0, 1.0)
SOLVERS = ("cg", "direct")


def closest_on_boundary(V, F, boundary, face, closest):
    """Whether closest points lie on a boundary edge of the mesh.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    boundary : (m, 3) bool
        From `boundary_edge_faces`.
    face : (k,) int
        Face holding each closest point.
    closest : (k, 3) float
        The closest points.

    Returns
    -------
    (k,) bool
    """
    out = np.zeros(len(face), dtype=bool)
    on_edge = boundary[face]
    candidates = np.flatnonzero(on_edge.any(axis=1))
    if len(candidates):
        corners = V[F[face[candidates]]]
        bary = np.asarray(igl.barycentric_coordinates(
            closest[candidates], corners[:, 0].copy(), corners[:, 1].copy(), corners[:, 2].copy()
        ))
        out[candidates] = (on_edge[candidates] & (bary < 1e-6)).any(axis=1)
    return out


def target_surface_ends(V, F, crease_angle=None):
    """(m, 3) bool: the edges of each face that end the surface (`NonRigidICP`'s test).

    Its boundary edges, and with `crease_angle` (degrees) its non-manifold
    edges and those creased by more than that angle.
    """
    if crease_angle is None:
        return boundary_edge_faces(F, len(V))
    return boundary_or_crease_edge_faces(V, F, crease_angle)


def _check_options(*, gamma, stiffness_length, max_distance, tol, max_normal_angle, crease_angle,
                   outlier_factor, max_inner, solver):
    """Raise ValueError, naming the option, for a setting `NonRigidICP` cannot use."""
    if outlier_factor is not None and not (np.isfinite(outlier_factor) and outlier_factor > 0):
        raise ValueError(f"outlier_factor must be a positive number or None; got {outlier_factor}")
    for name, value in [("gamma", gamma), ("stiffness_length", stiffness_length),
                        ("max_distance", max_distance), ("tol", tol)]:
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a positive number; got {value}")
    if max_normal_angle is not None and not 0 < max_normal_angle <= 180:
        raise ValueError("max_normal_angle must lie in (0, 180] degrees or be None")
    if crease_angle is not None and not 0 < crease_angle <= 180:
        raise ValueError("crease_angle must lie in (0, 180] degrees or be None")
    if int(max_inner) < 1:
        raise ValueError("max_inner must be at least 1")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {', '.join(SOLVERS)}; got {solver!r}")


def _area_and_stiffness(V, F):
    """Area shares and the edge stiffness operator of a normalised mesh.

    Parameters
    ----------
    V : (n, 3) float
        Vertices in normalised coordinates.
    F : (m, 3) int

    Returns
    -------
    area : (n,) float
        Voronoi area of each vertex as a share of the total (sum 1).
    laplacian : (n, n) sparse csr
        Graph Laplacian with edge weights k_ij = (2/3) (a_i + a_j) / 2 / |v_i - v_j|^2.
    """
    area = np.asarray(igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI).diagonal())
    area = np.maximum(area, 1e-12 * area.max())
    area = area / area.sum()
    E = np.asarray(igl.edges(F), dtype=np.int64)
    length2 = np.maximum(((V[E[:, 0]] - V[E[:, 1]]) ** 2).sum(axis=1), 1e-16)
    kappa = (2.0 / 3.0) * 0.5 * (area[E[:, 0]] + area[E[:, 1]]) / length2
    i, j = E[:, 0], E[:, 1]
    laplacian = sp.coo_matrix(
        (np.r_[kappa, kappa, -kappa, -kappa], (np.r_[i, j, i, j], np.r_[i, j, j, i])),
        shape=(len(V), len(V)),
    ).tocsr()
    return area, laplacian


def _landmarks(landmarks, vertex_map):
    """Checked landmarks: cleaned-mesh vertex indices (k,) int and target points (k, 3).

    Parameters
    ----------
    landmarks : tuple of (k,) int and (k, 3) float, or None
        Input source vertex indices and the target positions they must reach.
    vertex_map : (n_input,) int
        Cleaned index of each input vertex, -1 where no face uses it.
    """
    if landmarks is None:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    index, points = landmarks
    index = np.asarray(index, dtype=np.int64).ravel()
    points = validate_points(points, "landmark points")
    if len(index) != len(points):
        raise ValueError("landmarks need as many target points as source indices")
    if index.min() < 0 or index.max() >= len(vertex_map):
        raise ValueError("landmark indices must be source vertex indices")
    mapped = vertex_map[index]
    if (mapped < 0).any():
        raise ValueError("a landmark lies on a vertex that no face uses")
    return mapped, points


class _NormalMatrix:
    """The normal matrix on its fixed sparsity, filled anew at every inner iteration.

    The matrix is kron(stiffness Laplacian, diag(G2)) plus each vertex's 4 x 4
    data block plus the damping on the diagonal. Only the values change during
    a run, so the pattern and where each term's entries go in it are found
    once; the values are summed term by term in the order the three sparse
    matrices would be added and zero sums dropped, so the matrix is the same
    to the bit.

    Parameters
    ----------
    laplacian : (n, n) sparse csr
        The edge stiffness operator (canonical: sorted, no duplicates).
    G2 : (4,) float
        Weights of the four rows of a transform in the stiffness term.
    """

    def __init__(self, laplacian, G2):
        n = laplacian.shape[0]
        size = 4 * n
        self.shape = (size, size)
        self._laplacian_values = laplacian.data
        self._G2 = G2
        lap_rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(laplacian.indptr))
        lap_cols = laplacian.indices.astype(np.int64)
        k = np.arange(4)
        stiffness_keys = ((4 * lap_rows[:, None] + k) * size + 4 * lap_cols[:, None] + k).ravel()
        # Data block of vertex i: rows 4i..4i+3 by columns 4i..4i+3, row-major.
        block_rows = np.repeat(4 * np.arange(n, dtype=np.int64), 16) + np.tile(np.repeat(k, 4), n)
        block_cols = np.repeat(4 * np.arange(n, dtype=np.int64), 16) + np.tile(np.tile(k, 4), n)
        block_keys = block_rows * size + block_cols
        diagonal_keys = np.arange(size, dtype=np.int64) * (size + 1)
        keys = np.unique(np.concatenate([stiffness_keys, block_keys, diagonal_keys]))
        index_type = np.int32 if len(keys) < 2**31 else np.int64
        self.indices = (keys % size).astype(index_type)
        self.indptr = np.r_[0, np.cumsum(np.bincount(keys // size, minlength=size))].astype(
            index_type)
        self._stiffness_slots = np.searchsorted(keys, stiffness_keys)
        self._block_slots = np.searchsorted(keys, block_keys)
        self._diagonal_slots = np.searchsorted(keys, diagonal_keys)

    def stiffness_values(self, scale):
        """kron(scale * laplacian, diag(G2)), one stiffness step's term, on the pattern.

        Returns
        -------
        (nnz,) float
            The term's value at each entry of the pattern (zero where it has none).
        """
        values = np.zeros(len(self.indices))
        values[self._stiffness_slots] = ((self._laplacian_values * scale)[:, None]
                                         * self._G2).ravel()
        return values

    def matrix(self, stiffness_values, c, Vh, damping):
        """The normal matrix (4n, 4n) sparse csr.

        Parameters
        ----------
        stiffness_values : (nnz,) float
            From `stiffness_values`.
        c : (n,) float
            Data weight of each vertex.
        Vh : (n, 4) float
            Homogeneous source vertices.
        damping : (n,) float
            Pull towards the previous iterate, per vertex.
        """
        data = stiffness_values.copy()
        weighted = c[:, None] * Vh
        data[self._block_slots] += (weighted[:, :, None] * Vh[:, None, :]).ravel()
        data[self._diagonal_slots] += np.repeat(damping, 4)
        K = sp.csr_matrix((data, self.indices.copy(), self.indptr.copy()), shape=self.shape)
        # As adding the terms would: entries that sum to zero (the blocks of vertices
        # without a correspondence) are dropped, a quarter of the products saved.
        K.eliminate_zeros()
        return K


class NonRigidICP:
    """Register a source mesh onto a target surface by optimal-step non-rigid ICP.

    The target's AABB tree, the source's stiffness operator and its area
    weights are built once; `run` may be called several times (each run
    starts from the identity transforms).

    Parameters
    ----------
    source_V : (n, 3) float
        Source vertices (the surface that deforms).
    source_F : (m, 3) int
        Source triangles.
    target_V : (p, 3) float
        Target vertices.
    target_F : (q, 3) int
        Target triangles.
    gamma : float
        Weight of the translational part of the transforms in the stiffness term.
    stiffness_length : float
        Length unit of the stiffness, a fraction of the target's diagonal.
    max_distance : float
        Correspondences farther than this fraction of the target's diagonal get
        weight zero.
    max_normal_angle : float or None
        Correspondences whose source and target normals differ by more than this
        many degrees get weight zero; None disables the test.
    exclude_boundary : bool
        Give weight zero to correspondences on the target's boundary.
    crease_angle : float or None
        With `exclude_boundary`, also give weight zero to correspondences on
        target edges whose two faces' normals differ by more than this many
        degrees: where a closed scan's surface turns onto a break face, which
        is its boundary in all but name. None: the boundary only.
    target_ends : (q, 3) bool, optional
        The target's edges that end its surface, as `target_boundary` would
        find them with these options, when the caller already has them (a
        target grown by disjoint parts: its ends are theirs side by side).
    outlier_factor : float or None
        Also give weight zero to correspondences farther than this many times
        the median distance of those that pass the tests above at the first
        iteration of `run` (but never to those within a tenth of the source's
        mean edge length); None: no such test, as in the paper.
    landmarks : tuple (k,) int and (k, 3) float, optional
        Source vertex indices and the target positions they must reach.
    landmark_weight : float
        Total weight of the landmarks relative to a data term covering the
        whole source with weight one.
    tol : float
        An inner iteration stops once no vertex moves by more than this
        fraction of the diagonal.
    max_inner : int
        Most inner iterations per stiffness value.
    cg_rtol : float
        Relative residual at which the conjugate-gradient solve stops.
    solver : {"cg", "direct"}
        How the normal equations are solved: preconditioned conjugate
        gradients (fast, the default) or an exact sparse LU factorisation at
        every inner iteration (the slow reference).
    validated : bool
        Both meshes came out of `core.validate.validate_mesh` (or are built
        from such meshes: sub-meshes, rigid copies, earlier blends): they are
        used as they are, not validated again.
    """

    def __init__(
        self,
        source_V,
        source_F,
        target_V,
        target_F,
        *,
        gamma=1.0,
        stiffness_length=0.05,
        max_distance=0.01,
        max_normal_angle=60.0,
        exclude_boundary=True,
        crease_angle=None,
        target_ends=None,
        outlier_factor=None,
        landmarks=None,
        landmark_weight=1.0,
        tol=1e-3,
        max_inner=10,
        cg_rtol=1e-3,
        solver="cg",
        validated=False,
    ):
        t0 = time.perf_counter()
        source = validated_mesh(source_V, source_F, validated)
        target = validated_mesh(target_V, target_F, validated)
        _check_options(gamma=gamma, stiffness_length=stiffness_length,
                       max_distance=max_distance, tol=tol, max_normal_angle=max_normal_angle,
                       crease_angle=crease_angle, outlier_factor=outlier_factor,
                       max_inner=max_inner, solver=solver)

        self._input_V = validate_points(source_V, "source_V").copy()
        self._source = source
        self.gamma = float(gamma)
        self.stiffness_length = float(stiffness_length)
        self.max_distance = float(max_distance)
        self.max_normal_angle = max_normal_angle
        self.exclude_boundary = bool(exclude_boundary)
        self.crease_angle = crease_angle
        self.outlier_factor = None if outlier_factor is None else float(outlier_factor)
        self.landmark_weight = float(landmark_weight)
        self.tol = float(tol)
        self.max_inner = int(max_inner)
        self.cg_rtol = float(cg_rtol)
        self.solver = solver

        # Normalised coordinates: centred on the source, unit target diagonal.
        self._centre = source.V.mean(axis=0)
        self._scale = bounding_box_diagonal(target.V)
        V = (source.V - self._centre) / self._scale
        TV = (target.V - self._centre) / self._scale
        self._V, self._F = V, source.F
        self._TV, self._TF = TV, target.F
        n = len(V)
        self._area, self._laplacian = _area_and_stiffness(V, source.F)
        # Below this (a tenth of an edge) a distance is triangulation, not an outlier.
        self._inlier_distance = 0.1 * float(igl.avg_edge_length(V, source.F))
        self._Vh = np.c_[V, np.ones(n)]
        self._G2 = np.array([1.0, 1.0, 1.0, self.gamma**2])
        self._normal = _NormalMatrix(self._laplacian, self._G2)

        self._landmark_index, points = _landmarks(landmarks, source.vertex_map)
        self._landmark_points = (points - self._centre) / self._scale

        self._tree = igl.AABB()
        self._tree.init(TV, target.F)
        self._target_normals = igl.per_face_normals(TV, target.F, np.array([0.0, 0.0, 1.0]))
        if not self.exclude_boundary:
            self._target_boundary = None
        elif target_ends is not None:
            self._target_boundary = np.asarray(target_ends, dtype=bool).reshape(-1, 3)
        else:
            self._target_boundary = target_surface_ends(TV, target.F, crease_angle)
        self.transforms = None
        self.weights = None
        self._outlier_limit = None
        self._deformed = None
        self._distances = None
        self.iterations = []
        self.timings = {"setup": time.perf_counter() - t0}

    def target_closest(self, P, skip=None):
        """Closest points on the target, from the tree built for the registration.

        Parameters
        ----------
        P : (k, 3) float
            Query points in input coordinates.
        skip : (k,) bool, optional
            Points not to look up (known to be far): their squared distance is
            returned as inf, their face as 0 and their closest point as themselves.

        Returns
        -------
        sqrD : (k,) float
            Squared distances.
        face : (k,) int
            Target face holding each closest point.
        closest : (k, 3) float
            The closest points, in input coordinates.
        """
        P = np.asarray(P, dtype=float)
        query = slice(None) if skip is None else np.flatnonzero(~np.asarray(skip, dtype=bool))
        sqrD, face, closest = np.full(len(P), np.inf), np.zeros(len(P), dtype=np.int64), P.copy()
        Q = (P[query] - self._centre) / self._scale
        sqrD[query], face[query], closest[query] = self._tree.squared_distance(self._TV,
                                                                               self._TF, Q)
        sqrD[query] *= self._scale**2
        closest[query] = closest[query] * self._scale + self._centre
        return sqrD, face, closest

    @property
    def distance_bounds(self):
        """(n_input,) float: lower bounds of `distances`, exact within `max_distance`.

        What the registration knew at its end without looking far vertices up
        (in input units; 0 where no face uses the vertex, None before `run`).
        """
        if self._deformed is None:
            return None
        return self._source.to_input(self._lower * self._scale, fill=0.0)

    @property
    def distances(self):
        """(n_input,) float: distance of each deformed source vertex to the target.

        Inf where no face uses the vertex; None before `run`. Looked up on first
        use: the registration itself only needs those of the vertices near the target.
        """
        if self._distances is None and self._deformed is not None:
            sqrD, _, _ = self._tree.squared_distance(self._TV, self._TF, self._deformed)
            self._distances = self._source.to_input(np.sqrt(sqrD) * self._scale, fill=np.inf)
        return self._distances

    @property
    def target_normals(self):
        """(q, 3) float: unit normals of the target's faces."""
        return self._target_normals

    @property
    def target_boundary(self):
        """(q, 3) bool: the target's edges that end its surface; None without `exclude_boundary`.

        Its boundary (`boundary_edge_faces`), and with `crease_angle` its creases too
        (`boundary_or_crease_edge_faces`).
        """
        return self._target_boundary

    def _correspondences(self, P, lower=None):
        """Closest target points of `P` (n, 3), their weights (n,) in {0, 1} and distances (n,).

        `lower` (n,) float, optional, bounds each vertex's distance to the
        target from below: vertices whose bound exceeds `max_distance` are not
        looked up (their weight is zero whatever their closest point; their
        closest point is returned as the vertex itself, their distance as the
        bound). Without it every vertex is looked up.
        """
        closest, distance = P.copy(), np.zeros(len(P)) if lower is None else lower.copy()
        query = (slice(None) if lower is None
                 else np.flatnonzero(lower <= self.max_distance * (1 + 1e-9)))
        sqrD, face, closest[query] = self._tree.squared_distance(self._TV, self._TF, P[query])
        distance[query] = np.sqrt(sqrD)
        weight = (distance <= self.max_distance).astype(float)
        in_range = weight[query] > 0
        if self.max_normal_angle is not None:
            normals = igl.per_vertex_normals(P, self._F)[query]
            cosine = np.einsum("ij,ij->i", normals, self._target_normals[face])
            in_range &= ~(cosine < np.cos(np.radians(self.max_normal_angle)))
        if self._target_boundary is not None:
            in_range &= ~closest_on_boundary(self._TV, self._TF, self._target_boundary,
                                             face, closest[query])
        if self.outlier_factor is not None and in_range.any():
            found = distance[query]
            if self._outlier_limit is None:
                # Set once, from where the source starts: a limit following the
                # shrinking median would drop matches not yet reached (an inexact axis).
                self._outlier_limit = max(self._inlier_distance,
                                          self.outlier_factor * np.median(found[in_range]))
            in_range &= found <= self._outlier_limit
        weight[query] = in_range
        return closest, weight, distance

    def _data_terms(self, closest, weight):
        """Per-vertex data weight c (n,) and its target positions (n, 3), landmarks included."""
        c = self._area * weight**2
        target = closest * c[:, None]
        if len(self._landmark_index):
            share = self.landmark_weight / len(self._landmark_index)
            np.add.at(c, self._landmark_index, share)
            np.add.at(target, self._landmark_index, share * self._landmark_points)
        safe = np.where(c > 0, c, 1.0)
        return c, target / safe[:, None]

    def _preconditioner(self, stiffness_L, c, damping):
        """Two scalar factorisations approximating the normal matrix.

        Within each vertex's data block c [v, 1]^T [v, 1] the coupling between
        rows is dropped and the three linear rows share one mean diagonal, so
        the linear rows (nine right-hand sides) need one factorisation and the
        translational row (three) another.
        """
        n = len(self._V)
        linear_diag = c * (self._Vh[:, :3] ** 2).sum(axis=1) / 3.0 + damping
        factors = []
        for g2, diag in ((1.0, linear_diag), (self._G2[3], c + damping)):
            A = (g2 * stiffness_L + sp.diags(diag)).tocsc()
            factors.append(sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                    options={"SymmetricMode": True}))

        def apply(r):
            # Per vertex, the twelve unknowns are the nine linear ones, then the three
            # translational: strided views, copied once by the solves.
            r = r.reshape(n, 12)
            out = np.empty_like(r)
            out[:, :9] = factors[0].solve(r[:, :9])
            out[:, 9:] = factors[1].solve(r[:, 9:])
            return out.reshape(4 * n, 3)

        return apply

    @staticmethod
    def _solve_direct(K, B):
        """Exact solve by one sparse LU factorisation of the whole matrix (K is SPD)."""
        lu = sla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
        return lu.solve(B), 0

    def _solve_cg(self, K, B, x0, precondition):
        """Conjugate gradients on the three columns at once (K is SPD).

        The column dot products are einsums: the same sums in the same order as
        ``(a * b).sum(axis=0)``, without the temporary (a sixth of the ICP's time).
        """
        x = x0.copy()
        r = B - K @ x
        b_norm = np.maximum(np.sqrt(np.einsum("ij,ij->j", B, B)), 1e-300)
        limit = (self.cg_rtol * b_norm) ** 2
        p = precondition(r)
        rz = np.einsum("ij,ij->j", r, p)
        work = np.empty_like(x)  # the updates in place: the same numbers, no temporaries
        for step in range(1, 501):
            Kp = K @ p
            pKp = np.einsum("ij,ij->j", p, Kp)
            step_size = np.where(pKp > 0, rz / np.where(pKp > 0, pKp, 1.0), 0.0)
            x += np.multiply(step_size, p, out=work)
            r -= np.multiply(step_size, Kp, out=work)
            if np.all(np.einsum("ij,ij->j", r, r) <= limit):
                return x, step
            z = precondition(r)
            rz_new = np.einsum("ij,ij->j", r, z)
            p *= rz_new / np.where(rz != 0, rz, 1.0)
            p += z
            rz = rz_new
        return x, step

    def run(self, stiffness=DEFAULT_STIFFNESS, progress=None):
        """Deform the source onto the target.

        Parameters
        ----------
        stiffness : sequence of float
            Stiffness values, used in order (normally decreasing).
        progress : callable, optional
            ``progress(fraction, message)``; may raise `Cancelled`.

        Returns
        -------
        V : (n, 3) float
            Deformed source vertices, indexed like the input `source_V`
            (vertices no face uses stay where they were).
        """
        stiffness = np.asarray(stiffness, dtype=float).ravel()
        if len(stiffness) == 0 or not np.all(np.isfinite(stiffness)) or np.any(stiffness <= 0):
            raise ValueError("stiffness must be a non-empty sequence of positive numbers")
        t0 = time.perf_counter()
        self._outlier_limit = None
        n = len(self._V)
        X = np.tile(np.vstack([np.eye(3), np.zeros((1, 3))]), (n, 1))
        P = self._V.copy()
        # A faint pull towards the previous iterate keeps the system definite
        # where no vertex of a connected part has a correspondence.
        damping = 1e-4 * self._area
        self.iterations = []
        time_solve = time_match = 0.0
        precondition, factored_alpha = None, None
        lower = np.zeros(n)  # distance to the target from below: look every vertex up
        for s_index, alpha in enumerate(stiffness):
            stiffness_L = (alpha * self.stiffness_length) ** 2 * self._laplacian
            stiffness_values = self._normal.stiffness_values((alpha * self.stiffness_length) ** 2)
            # The factorisation is only a preconditioner: keep it while the
            # stiffness term it was made with is within a factor of two.
            if precondition is not None and (factored_alpha / alpha) ** 2 > 2.0:
                precondition = None
            for inner in range(self.max_inner):
                report(progress, (s_index + inner / self.max_inner) / len(stiffness),
                       f"non-rigid ICP: stiffness {alpha:.3g}, iteration {inner + 1}")
                t = time.perf_counter()
                closest, weight, lower = self._correspondences(P, lower)
                c, U = self._data_terms(closest, weight)
                time_match += time.perf_counter() - t
                t = time.perf_counter()
                K = self._normal.matrix(stiffness_values, c, self._Vh, damping)
                B = (self._Vh[:, :, None] * (c[:, None] * U)[:, None, :]).reshape(4 * n, 3)
                B += np.repeat(damping, 4)[:, None] * X
                if self.solver == "direct":
                    X, cg_steps = self._solve_direct(K, B)
                else:
                    if precondition is None:
                        precondition = self._preconditioner(stiffness_L, c, damping)
                        factored_alpha = alpha
                    X, cg_steps = self._solve_cg(K, B, X, precondition)
                time_solve += time.perf_counter() - t
                P_new = np.einsum("ik,ikj->ij", self._Vh, X.reshape(n, 4, 3))
                step = np.sqrt(((P_new - P) ** 2).sum(axis=1))
                moved = float(step.max())
                # A vertex's distance to the target shrinks by at most its step.
                lower -= step
                P = P_new
                self.iterations.append({"stiffness": float(alpha), "inner": inner + 1,
                                        "cg_steps": int(cg_steps), "moved": moved,
                                        "matched": int((weight > 0).sum())})
                if moved < self.tol:
                    break
        closest, weight, lower = self._correspondences(P, lower)
        self.transforms = X.reshape(n, 4, 3)
        self.weights = self._source.to_input(weight)
        self._deformed, self._lower, self._distances = P, lower, None
        self.timings.update({"correspondences": time_match, "solve": time_solve,
                             "run": time.perf_counter() - t0})
        report(progress, 1.0, "non-rigid ICP done")
        out = self._input_V.copy()
        kept = self._source.vertex_map >= 0
        out[kept] = (P * self._scale + self._centre)[self._source.vertex_map[kept]]
        return out


def nonrigid_icp(source_V, source_F, target_V, target_F, *, stiffness=DEFAULT_STIFFNESS,
                 progress=None, **options):
    """One-off non-rigid ICP: `NonRigidICP(...).run(stiffness, progress)`.

    Parameters
    ----------
    source_V : (n, 3) float
    source_F : (m, 3) int
    target_V : (p, 3) float
    target_F : (q, 3) int
    stiffness : sequence of float
        Decreasing stiffness values (default: equally spaced from 2 to 1).
    progress : callable, optional
    **options
        Passed to `NonRigidICP`.

    Returns
    -------
    V : (n, 3) float
        Deformed source vertices.
    """
    registration = NonRigidICP(source_V, source_F, target_V, target_F, **options)
    return registration.run(stiffness=stiffness, progress=progress)
