"""Fit a revolved fill to the surface it continues, so that it meets the break without a step.

A real vessel is never quite round: beside a break its surface can lie a
millimetre inside or outside the revolved profile, which is the mean over
every angle. The fill cut from the revolved solid then starts with a step at
the break and stays off the vessel's surface across the gap. The revolved
solid's vertices around the fill (where the input covers the solid) measure
how far the input's surface lies along their normal, where it lies straight
across, faces the same way and is away from the break (so that a break
face, a break's worn edge, the input's own border beside the vertex or the
far side of the wall does not count). Those displacements (each along its
own normal) are carried across the fill harmonically, as vectors (the
smoothest field with those values around it), so that a floor's offset
carried round a corner slides the wall along itself instead of thickening it
(a radial offset carried up a band lost all round fades slowly, over about
the radius).

Given the axis, the offsets measured everywhere the input covers the solid
first fit how the vessel's cross-sections sit off the revolved ones
(`SectionDeformation`): each section shifted off the axis and scaled about
it, linearly with height (a slightly tilted axis, a profile a little inside
or outside the wall). The fill takes that deformation at its own height and
angle, so that the middle of a wide gap follows the wall measured all round
instead of the mean of the gap's two sides; the harmonic field then carries
only what the deformation leaves at the fill's edge. (An elliptic term and a
third height knot were tried too and lowered more real scans than they
raised: see the README, "The sections' shift and scale".)
"""

from __future__ import annotations

import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve
from scipy.spatial import cKDTree

from .axis import frame_from_axis
from .fill_check import BreakEnds

# Edge lengths of the revolved solid beyond the break's reach and the fill's tolerance
# within which its vertices around the fill measure offsets.
SEAM_MARGIN_EDGES = 2.0
# The input's face at the nearest point faces within 60 degrees of the vertex's normal...
SEAM_MIN_COS = 0.5
# ... and that point lies within about 25 degrees of the vertex's normal line.
SEAM_ALONG_COS = 0.9
# Heights (knots) at which the sections' deformation is fitted, linear between them, and
# its pull towards no deformation (a share of the mean squared feature): two knots, so the
# shift and the scale change linearly with height, as a tilted axis moves a section.
SECTION_KNOTS = 2
SECTION_RIDGE = 1e-2
# Reweighting rounds of the deformation's fit, and the residual (in robust standard
# deviations) beyond which a measurement's weight falls (Huber).
SECTION_ROUNDS = 3
SECTION_HUBER = 2.5
# At most this many of the solid's covered vertices measure it (every k-th): plenty for its
# six coefficients, and a full-resolution scan's solid pays no more than a benchmark pot's.
SECTION_MAX_POINTS = 100_000


def _unit(X):
    return X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-300)


def surface_offsets(P, normals, original_V, original_F, reach, min_cos=SEAM_MIN_COS,
                    along_cos=SEAM_ALONG_COS):
    """How far the input's surface lies along each point's normal, where it lies across.

    Parameters
    ----------
    P : (k, 3) float
        Points.
    normals : (k, 3) float
        Their unit normals (outward).
    original_V : (n, 3) float
    original_F : (m, 3) int
        The input, outward-oriented.
    reach : float
        Offsets farther than this are not measured.
    min_cos : float
        The input's face at the nearest point faces within this cosine of the normal.
    along_cos : float
        The nearest point lies within this cosine of the normal line.

    Returns
    -------
    measured : (k,) bool
    offset : (k,) float
        Signed distance along the normal (positive: the input lies outside);
        zero where not measured.
    closest : (k, 3) float
        The nearest point of the input.
    """
    offset = np.zeros(len(P))
    if len(P) == 0:
        return np.zeros(0, dtype=bool), offset, np.zeros((0, 3))
    original_F = np.asarray(original_F, dtype=np.int64)
    sqr, face, C = igl.point_mesh_squared_distance(P, original_V, original_F)
    face_normals = igl.per_face_normals(original_V, original_F, np.array([0.0, 0.0, 1.0]))
    facing = np.einsum("ij,ij->i", normals, face_normals[face]) > min_cos
    along = np.einsum("ij,ij->i", C - P, normals)
    across = along**2 >= along_cos**2 * sqr
    measured = facing & across & (sqr <= reach**2)
    offset[measured] = along[measured]
    return measured, offset, C


def _hat_basis(h, knots):
    """(k, len(knots)) weights of piecewise-linear interpolation between knots, constant beyond."""
    h = np.clip(h, knots[0], knots[-1])
    j = np.clip(np.searchsorted(knots, h) - 1, 0, len(knots) - 2)
    t = (h - knots[j]) / (knots[j + 1] - knots[j])
    B = np.zeros((len(h), len(knots)))
    rows = np.arange(len(h))
    B[rows, j] = 1.0 - t
    B[rows, j + 1] = t
    return B


class SectionDeformation:
    """How a vessel's cross-sections sit off the revolved ones, fitted to measured offsets.

    Each cross-section (height h along the axis) is moved by
    ``d(p) = t(h) + s(h) p``, p its in-plane position from the axis: t a
    shift off the axis and s a scale about it (the radius's first angular
    harmonic and its mean), which a slightly wrong axis and a profile a
    little inside or outside the wall leave. t and s are linear between
    `SECTION_KNOTS` heights spread over the measured points and constant
    beyond them; the fit is a ridge-regularised least squares of the offsets
    along the normals, reweighted (Huber) so that a lug or a dent does not
    pull it.

    Parameters
    ----------
    P : (k, 3) float
        Points of the revolved surface where the input's offset was measured.
    normals : (k, 3) float
        Their unit normals.
    offsets : (k,) float
        The input's signed distance along each normal.
    axis : Axis
        The axis the surface was revolved about.
    knots : int
        Heights at which t and s are fitted.
    ridge : float
        Pull towards no deformation.

    Raises
    ------
    ValueError
        Fewer measured points than four per coefficient, or no height span.
    """

    def __init__(self, P, normals, offsets, axis, knots=SECTION_KNOTS, ridge=SECTION_RIDGE):
        self._R = frame_from_axis(axis)
        self._origin = np.asarray(axis.point, dtype=float)
        local = (np.asarray(P, dtype=float) - self._origin) @ self._R.T
        self._knots = np.unique(np.quantile(local[:, 1], np.linspace(0.0, 1.0, knots)))
        if len(self._knots) < 2 or len(P) < 4 * 3 * len(self._knots):
            raise ValueError("too few measured points, or no height span, to fit the sections")
        n = (np.asarray(normals, dtype=float) @ self._R.T)[:, [0, 2]]
        p = local[:, [0, 2]]
        # n . d for the coefficients (tx, ty, s) of d = t + s p.
        features = np.column_stack([n, np.einsum("ij,ij->i", n, p)])
        B = _hat_basis(local[:, 1], self._knots)
        X = (B[:, :, None] * features[:, None, :]).reshape(len(P), -1)
        offsets = np.asarray(offsets, dtype=float)
        pull = ridge * float((X**2).sum(axis=0).mean()) * np.eye(X.shape[1])
        weight = np.ones(len(P))
        for _ in range(SECTION_ROUNDS):
            coefficients = np.linalg.solve((X * weight[:, None]).T @ X + pull,
                                           (X * weight[:, None]).T @ offsets)
            residual = offsets - X @ coefficients
            spread = 1.4826 * float(np.median(np.abs(residual))) + 1e-300
            weight = 1.0 / np.maximum(1.0, np.abs(residual) / (SECTION_HUBER * spread))
        self._coefficients = coefficients.reshape(len(self._knots), 3)

    def __call__(self, Q):
        """The displacement (k, 3) of the points Q (k, 3), perpendicular to the axis."""
        local = (np.asarray(Q, dtype=float) - self._origin) @ self._R.T
        c = _hat_basis(local[:, 1], self._knots) @ self._coefficients
        D = np.zeros_like(local)
        D[:, 0] = c[:, 0] + c[:, 2] * local[:, 0]
        D[:, 2] = c[:, 1] + c[:, 2] * local[:, 2]
        return D @ self._R


def harmonic_offsets(V, F, at, values):
    """The harmonic field on the mesh (V, F) taking `values` at vertices `at`.

    Cotangent weights, so that on a flat stretch the field is linear.
    Vertices of a connected part with no value get zero. `values` (b,) or
    (b, d) gives a field (n,) or (n, d).
    """
    F = np.asarray(F, dtype=np.int64)
    values = np.asarray(values, dtype=float)
    field = np.zeros((len(V), *values.shape[1:]))
    if len(at) == 0:
        return field
    L = -igl.cotmatrix(V, F)
    known = np.zeros(len(V), dtype=bool)
    known[at] = True
    field[at] = values
    free = np.flatnonzero(~known)
    if len(free) == 0:
        return field
    # A small pull to zero: a part with no measured value stays where it is. (libigl's
    # harmonic has none, and fails outright on some closed pots' fill regions.)
    system = (L[free][:, free] + 1e-9 * sp.identity(len(free))).tocsc()
    rhs = -L[free][:, np.flatnonzero(known)] @ field[known]
    field[free] = np.reshape(spsolve(system, rhs), field[free].shape)
    return field


def fit_fill_to_input(V, F, fill, original_V, original_F, reach, break_reach, *,
                      breaks=None, axis=None):
    """The fill faces of a revolved solid moved to continue the input's surface.

    Parameters
    ----------
    V : (p, 3) float
    F : (q, 3) int
        The revolved solid, outward-oriented.
    fill : (q,) bool
        Its faces that the input does not cover (the fill).
    original_V : (n, 3) float
    original_F : (m, 3) int
        What covers the rest: the input, outward-oriented.
    reach : float
        Offsets larger than this are not measured (the fill's tolerance).
    break_reach : float
        Input surface this near where its wall ends at a break (the wall
        thickness: `core.fill_check.BreakEnds`) measures nothing.
    breaks : core.fill_check.BreakEnds, optional
        Those break ends, found at `break_reach` (default: the original's; the
        input's alone where the original is the input with copies beside it).
    axis : Axis, optional
        The axis the solid was revolved about: the fill then first takes the
        sections' deformation (`SectionDeformation`) measured wherever the
        input covers the solid. Without it, or with too little measured,
        only the offsets around the fill are carried across it.

    Returns
    -------
    V : (p, 3) float
        The solid's vertices, those of the fill moved.
    measured : int
        Vertices around the fill that measured an offset.
    shift : float
        Median movement of the fill's vertices.
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    if not fill.any():
        return V, 0, 0.0
    on_fill = np.zeros(len(V), dtype=bool)
    on_fill[F[fill].ravel()] = True
    if breaks is None:
        breaks = BreakEnds(original_V, original_F, break_reach)
    others = np.flatnonzero(~on_fill)
    deformation = (None if axis is None else
                   _section_deformation(V, F, others, original_V, original_F, reach, breaks,
                                        axis))
    # Around the fill: out to twice the break's reach past the fill's tolerance, so that
    # some of it lies beyond the stretch beside the break, which measures nothing.
    margin = reach + 2.0 * break_reach + SEAM_MARGIN_EDGES * igl.avg_edge_length(V, F)
    distance, _ = cKDTree(V[on_fill]).query(V[others], distance_upper_bound=margin)
    around = np.zeros(len(V), dtype=bool)
    around[others[np.isfinite(distance)]] = True
    region = fill | around[F].any(axis=1)
    used, local = np.unique(F[region].ravel(), return_inverse=True)
    RV, RF = V[used], local.reshape(-1, 3)
    normals = _unit(igl.per_vertex_normals(RV, RF))
    ring = np.flatnonzero(around[used])
    measured, offset = _offsets_off_breaks(RV[ring], normals[ring], original_V, original_F,
                                           reach, breaks)
    at = ring[measured]
    # What the sections' deformation leaves around the fill is carried across it.
    moved_by = np.zeros((len(RV), 3)) if deformation is None else deformation(RV)
    left = offset[measured] - np.einsum("ij,ij->i", moved_by[at], normals[at])
    field = moved_by + harmonic_offsets(RV, RF, at, left[:, None] * normals[at])
    moved = V.copy()
    inside = on_fill[used]
    moved[used[inside]] += field[inside]
    shift = float(np.median(np.linalg.norm(field[inside], axis=1)))
    return moved, int(measured.sum()), shift


def _offsets_off_breaks(P, normals, original_V, original_F, reach, breaks):
    """`surface_offsets` (measured, offset) with what lies beside a break end not measured."""
    measured, offset, closest = surface_offsets(P, normals, original_V, original_F, reach)
    measured[measured] = ~breaks.near(closest[measured])
    return measured, offset


def _section_deformation(V, F, covered, original_V, original_F, reach, breaks, axis):
    """`SectionDeformation` of the solid's vertices `covered` by the input, or None."""
    covered = covered[::max(1, -(-len(covered) // SECTION_MAX_POINTS))]
    normals = _unit(igl.per_vertex_normals(V, F))
    measured, offset = _offsets_off_breaks(V[covered], normals[covered], original_V, original_F,
                                           reach, breaks)
    at = covered[measured]
    try:
        return SectionDeformation(V[at], normals[at], offset[measured], axis)
    except ValueError:
        return None
