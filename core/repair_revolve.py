"""Revolve mode: repair a vessel by revolving its extracted profile into an idealised solid.

Unlike rotating copies of the surviving surface (the paper's repair), this
completes what no angle of the input shows, such as a base or rim missing
all round, as far as the profile evidence reaches (see `core.profile`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import igl
import numpy as np

from .axis import Axis, frame_from_axis
from .profile import Profile, extract_profile
from .progress import report
from .validate import mesh_scale, validate_mesh

MIN_SEGMENTS = 24
MAX_SEGMENTS = 720


@dataclass
class RevolveRepair:
    """The result of `repair_revolve`.

    Attributes
    ----------
    solid_V : (p, 3) float
        Vertices of the complete idealised vessel (input coordinates).
    solid_F : (q, 3) int
        Its triangles: a closed, edge-manifold, outward-oriented surface.
    fill_V : (s, 3) float
        Vertices of the fill: the part of the solid not covered by the input.
    fill_F : (t, 3) int
        Its triangles (an open surface patch, possibly several).
    repaired_V : (p + n, 3) float
        The repaired object: the solid and the (cleaned) input side by side.
    repaired_F : (q + m, 3) int
        Its triangles. Overlapping parts, not merged: the inside is well
        defined by winding number (the solid is closed) and handles and
        surface detail of the input are kept.
    profile : Profile
        The profile that was revolved.
    timings : dict
        Seconds per stage.
    notes : list of str
        What was done, in words.
    """

    solid_V: np.ndarray
    solid_F: np.ndarray
    fill_V: np.ndarray
    fill_F: np.ndarray
    repaired_V: np.ndarray
    repaired_F: np.ndarray
    profile: Profile
    timings: dict
    notes: list = field(default_factory=list)


def signed_volume(V, F):
    """Volume enclosed by a closed triangle mesh, positive if it is oriented outward."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", A, np.cross(B, C)).sum() / 6.0)


def is_watertight(F):
    """True if every edge of `F` (m, 3) has exactly two faces, used in opposite directions."""
    F = np.asarray(F, dtype=np.int64)
    if len(F) == 0:
        return False
    half = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    directed = np.unique(half, axis=0, return_counts=True)[1]
    if (directed != 1).any():
        return False
    undirected = np.unique(np.sort(half, axis=1), axis=0, return_counts=True)[1]
    return bool((undirected == 2).all())


def prepare_polygon(polygon, scale):
    """Profile vertices ready for revolving, and which of them are poles on the axis.

    Interior vertices of a run along the axis are dropped (they would make
    zero-area faces); a lone vertex on the axis becomes two very close ones,
    so that the surface does not pinch to a single non-manifold point.
    """
    P = np.asarray(polygon, dtype=float)
    on_axis = P[:, 0] <= 1e-12 * scale
    prev_on, next_on = np.roll(on_axis, 1), np.roll(on_axis, -1)
    keep = ~(on_axis & prev_on & next_on)
    P, on_axis = P[keep], on_axis[keep]
    prev_on, next_on = np.roll(on_axis, 1), np.roll(on_axis, -1)
    lone = on_axis & ~prev_on & ~next_on
    if lone.any():
        delta = 1e-4 * scale
        out, flags = [], []
        for p, pole, alone in zip(P, on_axis, lone, strict=True):
            if alone:
                # Counter-clockwise with the section at r > 0 runs down the axis.
                out += [[0.0, p[1] + delta], [0.0, p[1] - delta]]
                flags += [True, True]
            else:
                out.append(p)
                flags.append(pole)
        P, on_axis = np.asarray(out), np.asarray(flags)
    P[on_axis, 0] = 0.0
    return P, on_axis


def revolve_profile(profile, axis: Axis, *, segments=None):
    """Revolve a closed profile about an axis into a closed triangle mesh.

    Parameters
    ----------
    profile : Profile or (k, 2) float
        The section polygon (r, h) (a `Profile` or its polygon).
    axis : Axis
        Axis to revolve about; heights are measured from `axis.point`.
    segments : int, optional
        Number of angular steps. Default: the circumference at the largest
        radius divided by the profile's `spacing` (the source mesh's mean
        edge length), within [24, 720].

    Returns
    -------
    V : (p, 3) float
        Vertices; one per profile vertex on the axis, `segments` per other.
    F : (q, 3) int
        Triangles, outward-oriented, closed and edge-manifold if the profile
        polygon is simple.
    """
    if isinstance(profile, Profile):
        polygon, spacing = profile.polygon, profile.spacing
    else:
        polygon, spacing = np.asarray(profile, dtype=float), None
    if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3:
        raise ValueError("a profile must be a (k, 2) polygon of (radius, height) with k >= 3")
    if not np.isfinite(polygon).all() or (polygon[:, 0] < 0).any():
        raise ValueError("profile radii must be finite and non-negative")
    scale = float(np.ptp(polygon, axis=0).max())
    if scale == 0:
        raise ValueError("the profile has no extent")
    P, on_axis = prepare_polygon(polygon, scale)
    r_max = float(P[:, 0].max())
    if r_max <= 0:
        raise ValueError("the profile lies entirely on the axis")
    if segments is None:
        step = spacing if spacing else scale / 100.0
        segments = int(np.clip(np.ceil(2 * np.pi * r_max / step), MIN_SEGMENTS, MAX_SEGMENTS))
    n = int(segments)
    if n < 3:
        raise ValueError("segments must be at least 3")

    theta = 2 * np.pi * np.arange(n) / n
    counts = np.where(on_axis, 1, n)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    # ring[i, k]: the vertex of profile vertex i at angle k (a pole repeats one index).
    ring = first[:, None] + np.where(on_axis[:, None], 0, np.arange(n)[None, :])

    local = []
    for (r, h), pole in zip(P, on_axis, strict=True):
        if pole:
            local.append([[0.0, h, 0.0]])
        else:
            local.append(np.stack([r * np.cos(theta), np.full(n, h), r * np.sin(theta)], axis=1))
    R = frame_from_axis(axis)
    V = np.concatenate(local) @ R + axis.point

    a = ring
    b = np.roll(ring, -1, axis=1)
    c = np.roll(b, -1, axis=0)
    d = np.roll(ring, -1, axis=0)
    T = np.concatenate(
        [np.stack([a, b, c], axis=-1).reshape(-1, 3), np.stack([a, c, d], axis=-1).reshape(-1, 3)]
    )
    degenerate = (T[:, 0] == T[:, 1]) | (T[:, 1] == T[:, 2]) | (T[:, 0] == T[:, 2])
    F = T[~degenerate].astype(np.int64)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1]
    return V, np.ascontiguousarray(F)


def uncovered_faces(V, F, original_V, original_F, tolerance):
    """Faces of (V, F) whose centroid lies farther than `tolerance` from the original surface."""
    centroids = V[F].mean(axis=1)
    sqr, _, _ = igl.point_mesh_squared_distance(centroids, original_V, original_F)
    return sqr > tolerance**2


def submesh(V, F):
    """The vertices `F` uses, re-indexed: (V', F')."""
    if len(F) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    used, inverse = np.unique(F.ravel(), return_inverse=True)
    return V[used], inverse.reshape(F.shape).astype(np.int64)


def repair_revolve(
    V,
    F,
    axis: Axis,
    support_mask=None,
    *,
    rng=None,
    segments=None,
    fill_tolerance=0.01,
    complete_base=False,
    progress=None,
):
    """Repair a vessel by revolving the profile of its symmetric support.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the damaged vessel.
    F : (m, 3) int
        Triangles.
    axis : Axis
        Its generator axis.
    support_mask : (n,) bool, optional
        Vertices on the symmetric support (None: all).
    rng : int or numpy.random.Generator, optional
        Seed for the profile's surface sampling.
    segments : int, optional
        Angular resolution (see `revolve_profile`).
    fill_tolerance : float
        Faces of the solid farther than this fraction of the bounding-box
        diagonal from the input form the fill.
    complete_base : bool
        Add a flat base if the support does not reach the base (see
        `core.profile.extract_profile`).
    progress : callable, optional
        `progress(fraction, message)`; may raise `core.progress.Cancelled`.

    Returns
    -------
    RevolveRepair
    """
    timings = {}
    t0 = time.perf_counter()
    report(progress, 0.0, "extracting the profile")
    profile = extract_profile(V, F, axis, support_mask, rng=rng, complete_base=complete_base)
    timings["profile"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    report(progress, 0.5, "revolving the profile")
    solid_V, solid_F = revolve_profile(profile, axis, segments=segments)
    timings["revolve"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    report(progress, 0.7, "finding the fill")
    clean = validate_mesh(V, F)
    diag, _ = mesh_scale(clean.V)
    far = uncovered_faces(solid_V, solid_F, clean.V, clean.F, fill_tolerance * diag)
    fill_V, fill_F = submesh(solid_V, solid_F[far])
    timings["fill"] = time.perf_counter() - t0
    report(progress, 1.0, "done")
    notes = list(profile.notes)
    notes.append(f"{int(far.sum())} of {len(solid_F)} solid faces are new (fill)")
    return RevolveRepair(
        solid_V=solid_V,
        solid_F=solid_F,
        fill_V=fill_V,
        fill_F=fill_F,
        repaired_V=np.concatenate([solid_V, clean.V]),
        repaired_F=np.concatenate([solid_F, clean.F + len(solid_V)]),
        profile=profile,
        timings=timings,
        notes=notes,
    )
