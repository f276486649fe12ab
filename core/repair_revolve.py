"""Revolve mode: repair a vessel by revolving its extracted profile into an idealised solid.

Unlike rotating copies of the surviving surface (the paper's repair), this
completes what no angle of the input shows, such as a base or rim missing
all round, as far as the profile evidence reaches (see `core.profile`). The
fill is then fitted to the surface beside it (`core.seam_fit`), where the
vessel is not quite round: to where its sections measure the wall all
round, and onto the wall at the gap's edge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import igl
import numpy as np

from .axis import Axis, frame_from_axis
from .fill_check import TOP_NOTE, BreakEnds, top_is_a_break
from .meshutil import signed_volume, submesh, support_on_clean
from .profile import Profile, extract_profile
from .progress import report
from .repair_settings import RevolveSettings, resolve_settings
from .seam_fit import fit_fill_to_input
from .validate import mesh_scale, validated_mesh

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
        Vertices of the fill: the part of the solid not covered by the input,
        fitted to the surface beside it unless ``fit_to_surface=False``.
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
    breaks : core.fill_check.BreakEnds
        The input's break ends at the profile's wall thickness, found for
        the seam fit and the note on the top, for the never-worse check to
        reuse.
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
    breaks: BreakEnds
    timings: dict
    notes: list = field(default_factory=list)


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


def repair_revolve(V, F, axis: Axis, support_mask=None, settings=None, *, rng=None,
                   progress=None, validated=False, **options):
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
    settings : RevolveSettings, optional
        The tuning options (default: `RevolveSettings()`).
    rng : int or numpy.random.Generator, optional
        Seed for the profile's surface sampling.
    progress : callable, optional
        `progress(fraction, message)`; may raise `core.progress.Cancelled`.
    validated : bool
        (V, F) came out of `core.validate.validate_mesh`: it is not validated again.
    **options
        Fields of `RevolveSettings` (``segments``, ``fill_tolerance``,
        ``complete_base``, ``fit_to_surface``) replacing those of `settings`.

    Returns
    -------
    RevolveRepair
    """
    settings = resolve_settings(RevolveSettings, settings, **options)
    timings = {}
    t0 = time.perf_counter()
    clean = validated_mesh(V, F, validated)
    support = (None if support_mask is None else
               support_on_clean(support_mask, clean.vertex_map, len(clean.V)))
    report(progress, 0.0, "extracting the profile")
    profile = extract_profile(clean.V, clean.F, axis, support, rng=rng,
                              complete_base=settings.complete_base, validated=True)
    timings["profile"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    report(progress, 0.5, "revolving the profile")
    solid_V, solid_F = revolve_profile(profile, axis, segments=settings.segments)
    timings["revolve"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    report(progress, 0.7, "finding the fill")
    diag, _ = mesh_scale(clean.V)
    far = uncovered_faces(solid_V, solid_F, clean.V, clean.F, settings.fill_tolerance * diag)
    fitted_V, measured, shift = solid_V, 0, 0.0
    # Where the input's wall ends: the fit and the note on the top use it, and the check after.
    breaks = BreakEnds(clean.V, clean.F, profile.wall_thickness)
    if settings.fit_to_surface:
        fitted_V, measured, shift = fit_fill_to_input(solid_V, solid_F, far, clean.V, clean.F,
                                                      settings.fill_tolerance * diag,
                                                      profile.wall_thickness, breaks=breaks,
                                                      axis=axis)
    fill_V, fill_F, _ = submesh(fitted_V, solid_F, far)
    timings["fill"] = time.perf_counter() - t0
    report(progress, 1.0, "done")
    notes = list(profile.notes)
    notes.append(f"{int(far.sum())} of {len(solid_F)} solid faces are new (fill)")
    if top_is_a_break(clean.V, clean.F, axis, breaks, profile.wall_thickness):
        notes.append(TOP_NOTE)
    if measured:
        notes.append(f"fill fitted to the surface beside it ({measured} vertices measured; "
                     f"median shift {shift / diag:.2%} of the diagonal)")
    return RevolveRepair(
        solid_V=solid_V,
        solid_F=solid_F,
        fill_V=fill_V,
        fill_F=fill_F,
        repaired_V=np.concatenate([solid_V, clean.V]),
        repaired_F=np.concatenate([solid_F, clean.F + len(solid_V)]),
        profile=profile,
        breaks=breaks,
        timings=timings,
        notes=notes,
    )
