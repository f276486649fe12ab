"""RANSAC fit of a 3D circle to each of many small point sets (paper, section 3.1).

Each hypothesis is the circle through three random points: its centre is
where the perpendicular bisectors of qa-qb and qb-qc meet, its radius the
distance from the centre to qa, its normal qa->qb x qb->qc. A point votes for
a hypothesis when its distance to the circle is below the threshold; the
hypothesis with most votes wins. Many sets are processed together as batched
matrix products, which is what makes 500 hypotheses x 500 sets cheap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .progress import report


@dataclass
class Circles:
    """One circle per point set.

    Attributes
    ----------
    centers : (s, 3) float
    radii : (s,) float
    normals : (s, 3) float
        Unit normals of the circles' planes (sign arbitrary).
    inliers : (s,) int
        Votes of the winning hypothesis (after refinement, if any).
    valid : (s,) bool
        False where no hypothesis was usable (degenerate sets).
    """

    centers: np.ndarray
    radii: np.ndarray
    normals: np.ndarray
    inliers: np.ndarray
    valid: np.ndarray

    def subset(self, mask):
        return Circles(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))


# Hypotheses re-scored on all points after the preselection (`preselect`).
FINALISTS = 8


def circle_through(a, b, c):
    """Circles through three points, for stacks of triples.

    Parameters
    ----------
    a, b, c : (..., 3) float

    Returns
    -------
    center : (..., 3) float
    radius : (...,) float
    normal : (..., 3) float
        Unit normal (qa->qb x qb->qc); zero where the points are collinear.
    """
    u = b - a
    v = c - a
    w = np.cross(u, v)
    w2 = np.einsum("...i,...i->...", w, w)
    safe = np.where(w2 > 0, w2, 1.0)
    center = a + (
        np.einsum("...i,...i->...", u, u)[..., None] * np.cross(v, w)
        + np.einsum("...i,...i->...", v, v)[..., None] * np.cross(w, u)
    ) / (2 * safe[..., None])
    radius = np.linalg.norm(center - a, axis=-1)
    normal = w / np.sqrt(safe)[..., None]
    normal[w2 <= 0] = 0
    return center, radius, normal


def circle_distances(P, centers, radii, normals):
    """Distance of points to circles, for a batch.

    Parameters
    ----------
    P : (b, k, 3) float
        The points of each set.
    centers, normals : (b, h, 3) float
    radii : (b, h) float

    Returns
    -------
    (b, h, k) float
    """
    # |q - c|^2 and (q - c).N from two batched matrix products.
    qc = np.matmul(centers, P.transpose(0, 2, 1))
    qn = np.matmul(normals, P.transpose(0, 2, 1))
    q2 = np.einsum("bki,bki->bk", P, P)[:, None, :]
    c2 = np.einsum("bhi,bhi->bh", centers, centers)[..., None]
    cn = np.einsum("bhi,bhi->bh", centers, normals)[..., None]
    d2 = np.maximum(q2 - 2 * qc + c2, 0)
    z = qn - cn
    rho = np.sqrt(np.maximum(d2 - z * z, 0))
    return np.sqrt(z * z + (rho - radii[..., None]) ** 2)


def circle_votes(P, centers, radii, normals, threshold):
    """Number of points within `threshold` of each circle, for a batch.

    The same test as ``circle_distances(...) < threshold`` without its two
    square roots: with d the distance of a point from the centre, z its
    height over the circle's plane and rho = sqrt(d^2 - z^2), the point is
    within t when d^2 + r^2 - t^2 < 2 r rho, i.e. when the left side is
    negative or its square is below 4 r^2 rho^2.

    Parameters
    ----------
    P : (b, k, 3) float
    centers, normals : (b, h, 3) float
    radii : (b, h) float
    threshold : float

    Returns
    -------
    (b, h) int
    """
    Pt = P.transpose(0, 2, 1)
    qc = np.matmul(centers, Pt)
    z = np.matmul(normals, Pt)
    z -= np.einsum("bhi,bhi->bh", centers, normals)[..., None]
    # d^2 = |q|^2 - 2 q.c + |c|^2, kept in qc.
    qc *= -2
    qc += np.einsum("bki,bki->bk", P, P)[:, None, :]
    qc += np.einsum("bhi,bhi->bh", centers, centers)[..., None]
    np.maximum(qc, 0, out=qc)
    r2 = (radii * radii)[..., None]
    z *= z
    np.subtract(qc, z, out=z)  # rho^2
    np.maximum(z, 0, out=z)
    z *= 4 * r2
    qc += r2 - threshold * threshold  # d^2 + r^2 - t^2
    inside = qc < 0
    qc *= qc
    inside |= qc < z
    return np.count_nonzero(inside, axis=2)


def fit_circle_lsq(P):
    """Least-squares circle through points: plane by SVD, then an algebraic circle fit in it.

    Parameters
    ----------
    P : (k, 3) float, k >= 3

    Returns
    -------
    center : (3,) float, radius : float, normal : (3,) float, ok : bool
        `ok` is False when the points do not determine a circle (nearly collinear).
    """
    mean = P.mean(axis=0)
    Q = P - mean
    _, s, Vt = np.linalg.svd(Q, full_matrices=False)
    if s[1] <= 1e-9 * max(s[0], 1e-300):
        return mean, 0.0, Vt[-1], False
    e1, e2, normal = Vt[0], Vt[1], Vt[2]
    x, y = Q @ e1, Q @ e2
    # Kasa fit: x^2 + y^2 = 2 a x + 2 b y + c, linear in (a, b, c).
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    a, b, c = sol
    r2 = c + a * a + b * b
    if not np.isfinite(r2) or r2 <= 0:
        return mean, 0.0, normal, False
    return mean + a * e1 + b * e2, float(np.sqrt(r2)), normal, True


def ransac_circles(
    X,
    neighbourhoods,
    threshold,
    *,
    hypotheses=500,
    max_radius=np.inf,
    refine=False,
    preselect=None,
    batch=32,
    rng=None,
    progress=None,
):
    """Fit one circle to each point set by RANSAC.

    Parameters
    ----------
    X : (n, 3) float
        All points.
    neighbourhoods : (s, k) int
        Row i holds the indices of the points of set i (k >= 3).
    threshold : float
        Inlier distance to the circle (the paper: 0.5 % of the diagonal).
    hypotheses : int
        Random circles tried per set (the paper: 500).
    max_radius : float
        Hypotheses with a larger radius (near-collinear triples) are ignored.
    refine : bool
        Re-fit the winner to its inliers by least squares and keep the
        re-fit when it has at least as many votes. Not in the paper.
    preselect : int or None
        Score every hypothesis first on this many random points of its set,
        then only the best `FINALISTS` on all of them (preemptive RANSAC;
        not in the paper). With 48 of 200 points this cuts the cost about
        threefold while the winner keeps its votes (see the tests); None
        scores every hypothesis on every point, as the paper does.
    batch : int
        Sets processed per batched product (memory ~ batch x hypotheses x k).
    rng : None, int or numpy.random.Generator
    progress : callable, optional

    Returns
    -------
    Circles
    """
    X = np.asarray(X, dtype=float)
    Q = np.asarray(neighbourhoods, dtype=np.int64)
    if Q.ndim != 2 or Q.shape[1] < 3:
        raise ValueError("each point set needs at least three points")
    rng = np.random.default_rng(rng)
    s, k = Q.shape
    centers = np.zeros((s, 3))
    radii = np.zeros(s)
    normals = np.zeros((s, 3))
    inliers = np.zeros(s, dtype=np.int64)
    valid = np.zeros(s, dtype=bool)
    # Work relative to the centroid in float32: the products are the cost.
    origin = X.mean(axis=0)
    for start in range(0, s, batch):
        stop = min(s, start + batch)
        P = (X[Q[start:stop]] - origin).astype(np.float32)
        b = stop - start
        ia = rng.integers(k, size=(b, hypotheses))
        ib = (ia + 1 + rng.integers(k - 1, size=(b, hypotheses))) % k
        ic = rng.integers(k, size=(b, hypotheses))
        rows = np.arange(b)[:, None]
        c, r, nrm = circle_through(P[rows, ia], P[rows, ib], P[rows, ic])
        usable = (ic != ia) & (ic != ib) & (r < max_radius) & np.any(nrm != 0, axis=-1)
        t = np.float32(threshold)
        if preselect is not None and preselect < k and FINALISTS < hypotheses:
            sub = rng.choice(k, int(preselect), replace=False)
            rough = circle_votes(P[:, sub], c, r, nrm, t)
            rough[~usable] = -1
            top = np.argpartition(-rough, FINALISTS - 1, axis=1)[:, :FINALISTS]
            c, r, nrm, usable = c[rows, top], r[rows, top], nrm[rows, top], usable[rows, top]
        votes = circle_votes(P, c, r, nrm, t)
        votes[~usable] = -1
        best = np.argmax(votes, axis=1)
        sel = np.arange(b)
        valid[start:stop] = votes[sel, best] >= 3
        centers[start:stop] = c[sel, best] + origin
        radii[start:stop] = r[sel, best]
        normals[start:stop] = nrm[sel, best]
        inliers[start:stop] = np.maximum(votes[sel, best], 0)
        report(progress, stop / s, "fitting circles")

    if refine:
        _refine(X, Q, threshold, centers, radii, normals, inliers, valid, max_radius)
    return Circles(centers, radii, normals, inliers, valid)


def _refine(X, Q, threshold, centers, radii, normals, inliers, valid, max_radius):
    for i in np.flatnonzero(valid):
        P = X[Q[i]]
        d = circle_distances(P[None], centers[i][None, None], radii[i][None, None],
                             normals[i][None, None])[0, 0]
        members = P[d < threshold]
        if len(members) < 4:
            continue
        c, r, nrm, ok = fit_circle_lsq(members)
        if not ok or r >= max_radius:
            continue
        d_new = circle_distances(P[None], c[None, None], np.array([[r]]), nrm[None, None])[0, 0]
        votes = int((d_new < threshold).sum())
        if votes >= inliers[i]:
            centers[i], radii[i], normals[i], inliers[i] = c, r, nrm, votes
