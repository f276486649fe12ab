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
"""

from __future__ import annotations

import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve
from scipy.spatial import cKDTree

from .fill_check import BreakEnds

# Edge lengths of the revolved solid beyond the break's reach and the fill's tolerance
# within which its vertices around the fill measure offsets.
SEAM_MARGIN_EDGES = 2.0
# The input's face at the nearest point faces within 60 degrees of the vertex's normal...
SEAM_MIN_COS = 0.5
# ... and that point lies within about 25 degrees of the vertex's normal line.
SEAM_ALONG_COS = 0.9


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
                      breaks=None):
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
    # Around the fill: out to twice the break's reach past the fill's tolerance, so that
    # some of it lies beyond the stretch beside the break, which measures nothing.
    margin = reach + 2.0 * break_reach + SEAM_MARGIN_EDGES * igl.avg_edge_length(V, F)
    others = np.flatnonzero(~on_fill)
    distance, _ = cKDTree(V[on_fill]).query(V[others], distance_upper_bound=margin)
    around = np.zeros(len(V), dtype=bool)
    around[others[np.isfinite(distance)]] = True
    region = fill | around[F].any(axis=1)
    used, local = np.unique(F[region].ravel(), return_inverse=True)
    RV, RF = V[used], local.reshape(-1, 3)
    normals = _unit(igl.per_vertex_normals(RV, RF))
    ring = np.flatnonzero(around[used])
    measured, offset, closest = surface_offsets(RV[ring], normals[ring], original_V, original_F,
                                                reach)
    if breaks is None:
        breaks = BreakEnds(original_V, original_F, break_reach)
    measured[measured] = ~breaks.near(closest[measured])
    at = ring[measured]
    field = harmonic_offsets(RV, RF, at, offset[measured, None] * normals[at])
    moved = V.copy()
    inside = on_fill[used]
    moved[used[inside]] += field[inside]
    shift = float(np.median(np.linalg.norm(field[inside], axis=1)))
    return moved, int(measured.sum()), shift
