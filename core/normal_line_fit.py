"""Axis of revolution from surface normals: the classical line-complex fit.

Every surface normal of a surface of revolution meets the axis (Pottmann and
Randrup 1998, "Rotational and helical surface approximation for reverse
engineering"). In Plücker coordinates a normal line is (n, x × n) and the
normals of a helical surface belong to a linear line complex C = (c, c̄):
c̄ · n + c · (x × n) = 0. The least-squares complex under |c| = 1 is the
smallest generalised eigenvector of the 6 × 6 moment matrix; its axis is
the axis of revolution (its pitch, ideally 0, is reported).

Handles, knobs and broken edges carry normals that miss the axis. The fit is
made robust by MSAC over random small sets of normals followed by iterative
reweighting (Tukey's biweight on the residual, scale from the median absolute
residual), so the trimmed fit describes the symmetric body only.

`NormalLines` prepares the lines once for fits under many weightings (a
detector refining on candidate supports); `fit_normal_lines` and
`normal_line_axis` are one-off forms, `normal_line_axis_mesh` starts from a
mesh (area weights, smoothed vertex normals). Also here: `pca_axis`, the
area-weighted principal axis, the crudest baseline.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import scipy.sparse as sp

from .axis import Axis
from .frame import UnitFrame
from .meshutil import face_areas, values_on_clean, vertex_areas, weighted_median
from .validate import validate_mesh, validate_points

TUKEY_C = 4.685  # 95 % efficiency under Gaussian residuals
MAD_TO_SIGMA = 1.4826
PROBE_SIZE = 20000


@dataclass
class NormalLineFit:
    """Result of a robust line-complex fit.

    Attributes
    ----------
    axis : Axis
        The fitted axis of revolution.
    pitch : float
        Pitch of the fitted helical complex, as a fraction of the RMS distance
        of the points from their centroid; near 0 for a surface of revolution.
    weights : (n,) float
        Final weight of each normal line in [0, 1] (robust weight times the
        caller's weight, scaled to a maximum of 1); 0 marks an outlier.
    scale : float
        Robust residual scale, as a fraction of the RMS distance of the points
        from their centroid (a residual is the distance of a normal line
        from the axis times the sine of their angle).
    iterations : int
        Reweighting iterations done.
    """

    axis: Axis
    pitch: float
    weights: np.ndarray
    scale: float
    iterations: int


def _solve_complex(M):
    """Smallest line complex of moment matrices `M` (..., 6, 6) under |c| = 1.

    With C = (c, c̄) and M = [[A, B], [Bᵀ, D]], minimising Cᵀ M C over c̄ gives
    c̄ = -D⁺ Bᵀ c; c is then the smallest eigenvector of the Schur complement
    A - B D⁺ Bᵀ. The pseudo-inverse covers cylinders, whose normals span a
    plane only (their pitch is then left at 0).

    Returns c (..., 3), c̄ (..., 3) and the eigenvalues (..., 3), ascending.
    """
    A, B, D = M[..., :3, :3], M[..., :3, 3:], M[..., 3:, 3:]
    D_pinv = np.linalg.pinv(D, rcond=1e-10, hermitian=True)
    G = D_pinv @ np.swapaxes(B, -1, -2)
    S = A - B @ G
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    evals, evecs = np.linalg.eigh(S)
    c = evecs[..., :, 0]
    c_bar = -np.einsum("...ij,...j->...i", G, c)
    return c, c_bar, evals


def _moments(P, w):
    """Weighted moment matrix Σ w p pᵀ (6, 6) of Plücker rows `P` (n, 6)."""
    return (P * w[:, None]).T @ P


class NormalLines:
    """The normal lines of a surface, prepared once for repeated robust axis fits.

    A detector refining its axis on several candidate supports pays for the
    Plücker coordinates once; each `fit` costs a few passes over the lines.

    Parameters
    ----------
    V : (n, 3) float
        Points on the surface.
    N : (n, 3) float
        Normals at the points (any length; zero rows are ignored).

    Raises
    ------
    ValueError
        Shapes do not match, or fewer than 6 points have a normal.
    """

    def __init__(self, V, N):
        V = validate_points(V)
        N = validate_points(N, "N")
        if len(N) != len(V):
            raise ValueError(f"V and N must have the same length; got {len(V)} and {len(N)}")
        length = np.linalg.norm(N, axis=1)
        self.n = len(V)
        self.usable = length > 0
        if self.usable.sum() < 6:
            raise ValueError("at least 6 points with a non-zero normal are needed")
        # Centred and scaled to unit RMS radius, so that moments and
        # directions are of the same magnitude.
        Vu = V[self.usable]
        self.centre = Vu.mean(axis=0)
        self.size = float(np.sqrt(np.mean(np.sum((Vu - self.centre) ** 2, axis=1))))
        if self.size == 0:
            raise ValueError("all points coincide")
        self.X = (Vu - self.centre) / self.size
        self.N = N[self.usable] / length[self.usable, None]
        self.P = np.hstack([np.cross(self.X, self.N), self.N])  # residual: P @ (c, c̄)

    def fit(self, weights=None, rng=None, *, iterations=30, hypotheses=64, sample_size=8):
        """Robustly fit the axis that the (weighted) normal lines meet.

        Parameters
        ----------
        weights : (n,) float, optional
            Non-negative prior weight of each point (for example its area,
            or the symmetric support found by a detector).
        rng : None, int or numpy.random.Generator
            Seed for the random sets of normals of the robust start.
        iterations : int
            Most reweighting iterations (it stops once the axis settles).
        hypotheses : int
            Random sets of `sample_size` normal lines tried for the robust
            start (0: start from the plain least-squares fit).
        sample_size : int
            Normal lines per random set.

        Returns
        -------
        NormalLineFit

        Raises
        ------
        ValueError
            Bad weights, fewer than 6 weighted normals, or normals that do not
            determine an axis: all parallel (a plane: any perpendicular axis
            fits) or all through one point (a sphere: any axis through its
            centre fits).
        """
        w = np.ones(self.n) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
        if len(w) != self.n or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError("weights must be one finite, non-negative number per point")
        w = w[self.usable]
        if np.count_nonzero(w) < 6:
            raise ValueError("at least 6 points with a normal and a positive weight are needed")
        rng = np.random.default_rng(rng)
        w = w / w.sum()
        P = self.P

        d_evals = np.linalg.eigvalsh(_moments(self.N, w))
        if d_evals[1] < 1e-6 * d_evals[2]:
            raise ValueError(
                "the normals are all parallel (a flat surface): every perpendicular axis "
                "fits equally well, so no axis can be found"
            )

        c, c_bar, _ = _solve_complex(_moments(P, w))
        best = np.concatenate([c, c_bar])
        # Robust statistics (MSAC cost, residual scale) need no more than a
        # random subset of the weighted lines.
        weighted = np.flatnonzero(w)
        probe = (np.sort(rng.choice(weighted, PROBE_SIZE, replace=False))
                 if len(weighted) > PROBE_SIZE else weighted)
        if hypotheses > 0:
            best = _msac_start(P, w, best, rng, hypotheses, sample_size, probe)

        robust = np.ones(len(P))
        done = 0
        while done < iterations:
            done += 1
            r = P @ best
            u = r / (TUKEY_C * _robust_scale(r[probe], w[probe]))
            robust = np.where(np.abs(u) < 1, (1 - u**2) ** 2, 0.0)
            c, c_bar, _ = _solve_complex(_moments(P, w * robust))
            new = np.concatenate([c, c_bar])
            if new[:3] @ best[:3] < 0:
                new = -new
            change = np.linalg.norm(new - best)
            best = new
            if change < 1e-8:
                break

        r = P[probe] @ best
        if _meet_in_a_point(self.X[probe], self.N[probe], w[probe], r):
            raise ValueError(
                "the normals do not determine an axis: they meet (nearly) in one point, as on "
                "a sphere, where every axis through the centre fits"
            )
        c, c_bar = best[:3], best[3:]
        out_w = np.zeros(self.n)
        out_w[self.usable] = w * robust
        out_w /= out_w.max() if out_w.max() > 0 else 1.0
        return NormalLineFit(
            axis=Axis(c, self.centre + self.size * np.cross(c, c_bar)),
            pitch=float(c @ c_bar),
            weights=out_w,
            scale=_robust_scale(r, w[probe]),
            iterations=done,
        )


def fit_normal_lines(V, N, weights=None, rng=None, *, iterations=30, hypotheses=64,
                     sample_size=8):
    """Robustly fit the axis that the normal lines (V, N) meet.

    One-off form of `NormalLines(V, N).fit(...)`; see there for the
    parameters and errors.

    Returns
    -------
    NormalLineFit
    """
    return NormalLines(V, N).fit(weights, rng, iterations=iterations, hypotheses=hypotheses,
                                 sample_size=sample_size)


def _meet_in_a_point(X, N, w, r):
    """Whether the normal lines pass about as close to one point as to the axis.

    The point q nearest to all lines minimises Σ w |(I - n nᵀ)(q - x)|². On a
    sphere it is the centre and every line passes through it, so the robust
    scale of the distances to q is no larger than that of the axis residuals
    `r` (on a pot it is hundreds of times larger).
    """
    Q = w.sum() * np.eye(3) - (N * w[:, None]).T @ N
    along = np.einsum("ij,ij->i", N, X)
    b = w @ X - (N * (w * along)[:, None]).sum(axis=0)
    q = np.linalg.lstsq(Q, b, rcond=None)[0]
    rel = q - X
    d = np.linalg.norm(rel - N * np.einsum("ij,ij->i", rel, N)[:, None], axis=1)
    return _robust_scale(d, w) < 3.0 * _robust_scale(r, w)


def _robust_scale(r, w):
    """Weighted median absolute residual, as a Gaussian sigma (never zero)."""
    return max(MAD_TO_SIGMA * weighted_median(np.abs(r), w), 1e-12)


def _msac_start(P, w, plain, rng, hypotheses, sample_size, probe):
    """Best of the plain fit and fits to random small sets of lines, by MSAC cost.

    The cost is evaluated on the `probe` subset of lines. The truncation
    threshold is 2 % of the RMS radius: well above the residuals of a good
    axis on a scanned pot, well below those of handles.
    """
    idx = rng.choice(len(P), size=(hypotheses, sample_size), p=w, replace=True)
    S = P[idx]
    c, c_bar, _ = _solve_complex(np.einsum("hki,hkj->hij", S, S))
    candidates = np.vstack([plain, np.hstack([c, c_bar])])
    threshold = 0.02
    r = P[probe] @ candidates.T
    cost = w[probe] @ np.minimum(r**2, threshold**2)
    return candidates[int(np.argmin(cost))]


def normal_line_axis(V, N, weights=None, rng=None, iterations=30):
    """Axis of revolution met by the normal lines (V, N), robust to outliers.

    Parameters
    ----------
    V : (n, 3) float
        Points on the surface.
    N : (n, 3) float
        Normals at the points.
    weights : (n,) float, optional
        Non-negative prior weights (area, symmetric support).
    rng : None, int or numpy.random.Generator
    iterations : int
        Most reweighting iterations.

    Returns
    -------
    Axis

    Raises
    ------
    ValueError
        See `fit_normal_lines`.
    """
    return fit_normal_lines(V, N, weights, rng, iterations=iterations).axis


def vertex_normals_and_areas(V, F, smoothing=0):
    """Area-weighted vertex normals and vertex areas of a mesh.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    smoothing : int
        Rounds of area-weighted averaging of each normal with its one-ring
        neighbours. Scan noise of a few percent of the edge length tilts
        vertex normals by degrees; two rounds cut that several-fold at a
        bias of a few hundredths of a degree on the fitted axis.

    Returns
    -------
    N : (n, 3) float
        Unit normals (zero rows for unreferenced vertices).
    area : (n,) float
        A third of the area of each incident face, summed.
    """
    N = igl.per_vertex_normals(
        V, F, igl.PerVertexNormalsWeightingType.PER_VERTEX_NORMALS_WEIGHTING_TYPE_AREA
    )
    N = np.nan_to_num(N)
    area = vertex_areas(V, F)
    if smoothing > 0:
        average = igl.adjacency_matrix(F).astype(float) @ sp.diags(area) + sp.diags(area)
        for _ in range(int(smoothing)):
            N = average @ N
            N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    return N, area


def normal_line_axis_mesh(V, F, weights=None, rng=None, iterations=30, smoothing=2):
    """Robust normal-line axis of a triangle mesh.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    weights : (n,) float, optional
        Non-negative per-vertex weights (e.g. the symmetric support); they
        multiply each vertex's area.
    rng : None, int or numpy.random.Generator
    iterations : int
        Most reweighting iterations.
    smoothing : int
        Rounds of one-ring averaging of the vertex normals against scan
        noise (see `vertex_normals_and_areas`).

    Returns
    -------
    Axis

    Raises
    ------
    ValueError
        Bad mesh (see `validate_mesh`) or an axis the normals do not determine.
    """
    V = validate_points(V)
    frame = UnitFrame(V, F)
    mesh = validate_mesh(frame.to_unit(V), F)
    N, area = vertex_normals_and_areas(mesh.V, mesh.F, smoothing)
    if weights is not None:
        weights = np.asarray(weights, dtype=float).reshape(-1)
        if len(weights) != len(mesh.vertex_map):
            raise ValueError(f"weights must have one value per vertex ({len(mesh.vertex_map)})")
        area = area * values_on_clean(weights, mesh.vertex_map, len(mesh.V))
    axis = fit_normal_lines(mesh.V, N, area, rng, iterations=iterations).axis
    return frame.axis_from_unit(axis)


def pca_axis(V, F):
    """Area-weighted principal axis through the surface centroid.

    The axis is the principal direction whose second moment is most unlike
    the other two (for a surface of revolution two are equal), using the
    exact second moments of the triangles.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    Axis
    """
    V = validate_points(V)
    frame = UnitFrame(V, F)
    mesh = validate_mesh(frame.to_unit(V), F)
    T = mesh.V[mesh.F]  # (m, 3 corners, 3)
    area = face_areas(mesh.V, mesh.F)
    total = area.sum()
    s = T.sum(axis=1)
    centroid = (area @ s) / (3 * total)
    # Integral of x xᵀ over a triangle: A / 12 (Σ vᵢ vᵢᵀ + s sᵀ), s = Σ vᵢ.
    second = sum((T[:, k] * area[:, None]).T @ T[:, k] for k in range(3))
    second = second + (s * area[:, None]).T @ s
    cov = second / (12 * total) - np.outer(centroid, centroid)
    evals, evecs = np.linalg.eigh(cov)
    low_gap, high_gap = evals[1] - evals[0], evals[2] - evals[1]
    return frame.axis_from_unit(Axis(evecs[:, 0] if low_gap > high_gap else evecs[:, 2], centroid))
