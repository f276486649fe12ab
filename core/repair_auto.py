"""Auto mode: rotated copies where some angle shows each height, the profile where none does.

Per height band the evidence differs. Where the support exists at a height
(at some angle), rotated copies of it blended by non-rigid ICP
(`core.repair_rotate`) restore the surface with its own detail. Where the
damage runs all the way round (a neck or a base lost all round), no copy
exists; there the profile (`core.profile`), completed across the gap or
extrapolated to close a lost base, is revolved and the part of it that
neither the original nor the copies cover becomes the fill. That holds at
every height: where the copies leave a hole (too few of them reach it, or
the check dropped them), the profile fills it as revolve mode would. Both
fills are checked against the input (`check_fill`) so that the repair never
adds what contradicts it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import igl
import numpy as np

from .axis import Axis
from .fill_check import (
    TOP_NOTE,
    BreakEnds,
    check_fill,
    describe_failures,
    drop_small_parts,
    top_is_a_break,
)
from .meshutil import bounding_box_diagonal, submesh, support_on_clean
from .profile import Profile, extract_profile
from .progress import report, sub_progress
from .repair_revolve import revolve_profile
from .repair_rotate import repair_rotate
from .repair_settings import AutoSettings, resolve_settings
from .seam_fit import fit_fill_to_input
from .validate import validated_mesh


@dataclass
class AutoRepair:
    """What an auto-mode repair produced.

    Attributes
    ----------
    fill_V : (k, 3) float
        Vertices of the new geometry only.
    fill_F : (l, 3) int
        Its triangles.
    fill_source : (l,) int
        0 for triangles from rotated copies, 1 for those from the profile.
    repaired_V : (n + k, 3) float
        The (validated) original vertices followed by `fill_V`.
    repaired_F : (m + l, 3) int
        The original triangles followed by the fill's, offset.
    profile : Profile or None
        The profile used (None if none could be extracted).
    coverage_before, coverage_after : float
        Covered share of the support's angular cells (rotate stage).
    timings : dict
        Seconds per stage.
    notes : list of str
        What was done, in words.
    """

    fill_V: np.ndarray
    fill_F: np.ndarray
    fill_source: np.ndarray
    repaired_V: np.ndarray
    repaired_F: np.ndarray
    profile: Profile | None
    coverage_before: float
    coverage_after: float
    timings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def repair_auto(V, F, axis: Axis, support_mask, settings=None, *, rng=None, progress=None,
                validated=False, **options):
    """Repair by rotated copies where the support shows a height, by the profile elsewhere.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the damaged vessel.
    F : (m, 3) int
        Its triangles.
    axis : Axis
        The generator axis.
    support_mask : (n,) bool
        Vertices on the axially symmetric support.
    settings : AutoSettings, optional
        The tuning options (default: `AutoSettings()`).
    rng : None, int or numpy.random.Generator
        Seed for the profile's surface sampling.
    progress : callable, optional
        ``progress(fraction, message)``; may raise `core.progress.Cancelled`.
    validated : bool
        (V, F) came out of `core.validate.validate_mesh`: it is not validated again.
    **options
        Fields of `AutoSettings` (``max_copies``, ``complete_base``, ...)
        replacing those of `settings`.

    Returns
    -------
    AutoRepair

    Raises
    ------
    ValueError
        Bad mesh, axis or support (see `core.repair_rotate.repair_rotate`).
    """
    settings = resolve_settings(AutoSettings, settings, **options)
    rng = np.random.default_rng(rng)
    t_start = time.perf_counter()
    clean = validated_mesh(V, F, validated)
    OV, OF = clean.V, clean.F
    on_clean = support_on_clean(support_mask, clean.vertex_map, len(OV))
    notes = []
    timings = {}
    diag = bounding_box_diagonal(OV)
    edge = float(igl.avg_edge_length(OV, OF))

    report(progress, 0.0, "auto repair: rotated copies")
    rotated = repair_rotate(OV, OF, axis, on_clean, settings.rotate(), rng=rng,
                            progress=sub_progress(progress, 0.0, 0.6), validated=True)
    timings["rotate"] = time.perf_counter() - t_start
    notes += [n for n in rotated.notes if n not in clean.notes]

    t = time.perf_counter()
    report(progress, 0.6, "auto repair: the profile")
    try:
        profile = extract_profile(OV, OF, axis, on_clean, rng=rng,
                                  complete_base=settings.complete_base, validated=True)
    except ValueError as err:
        profile = None
        notes.append(f"no profile ({err}): heights that no angle shows are left open")
    timings["profile"] = time.perf_counter() - t

    t = time.perf_counter()
    report(progress, 0.75, "auto repair: checking the copies")
    # Where the input's wall ends, at the thickness both checks and the seam fit use.
    breaks = BreakEnds(OV, OF, profile.wall_thickness if profile is not None else 2.0 * edge)
    keep, counts = check_fill(rotated.fill_V, rotated.fill_F, OV, OF, axis, profile, edge=edge,
                              support=on_clean, breaks=breaks)
    RV, RF = drop_small_parts(rotated.fill_V, rotated.fill_F, keep)
    note = describe_failures(counts, "copy")
    if note:
        notes.append(note)

    PV = np.zeros((0, 3))
    PF = np.zeros((0, 3), dtype=np.int64)
    if profile is not None:
        report(progress, 0.85, "auto repair: the profile where no copy reaches")
        SV, SF = revolve_profile(profile, axis, segments=settings.segments)
        # What neither the original nor the kept copies cover: heights lost all round.
        covered_V = np.vstack([OV, RV])
        covered_F = np.vstack([OF, RF + len(OV)])
        centroids = SV[SF].mean(axis=1)
        sqr, _, _ = igl.point_mesh_squared_distance(centroids, covered_V, covered_F)
        uncovered = sqr > (settings.fill_tolerance * diag) ** 2
        if settings.fit_to_surface:
            SV, _, _ = fit_fill_to_input(SV, SF, uncovered, covered_V, covered_F,
                                         settings.fill_tolerance * diag, profile.wall_thickness,
                                         breaks=breaks, axis=axis)
        PV, PF, _ = submesh(SV, SF, uncovered)
        keep, counts = check_fill(PV, PF, OV, OF, axis, profile, others=(RV, RF), edge=edge,
                                  covered=settings.fill_tolerance * diag, support=on_clean,
                                  breaks=breaks)
        PV, PF = drop_small_parts(PV, PF, keep)
        note = describe_failures(counts, "profile")
        if note:
            notes.append(note)
        if len(PF):
            notes.append(f"the profile fills {len(PF)} triangles where neither the input nor "
                         "a rotated copy shows the surface")
        notes += [n for n in profile.notes if n not in notes]
        if top_is_a_break(OV, OF, axis, breaks, profile.wall_thickness):
            notes.append(TOP_NOTE)
    timings["check"] = time.perf_counter() - t

    fill_V = np.vstack([RV, PV])
    fill_F = np.vstack([RF, PF + len(RV)]).astype(np.int64)
    fill_source = np.r_[np.zeros(len(RF), dtype=np.int64), np.ones(len(PF), dtype=np.int64)]
    notes.append(f"auto: {len(RF)} triangles from rotated copies, {len(PF)} from the profile")
    timings["total"] = time.perf_counter() - t_start
    report(progress, 1.0, "auto repair done")
    return AutoRepair(
        fill_V=fill_V,
        fill_F=fill_F,
        fill_source=fill_source,
        repaired_V=np.vstack([OV, fill_V]),
        repaired_F=np.vstack([OF, fill_F + len(OV)]),
        profile=profile,
        coverage_before=rotated.coverage_before,
        coverage_after=rotated.coverage_after,
        timings=timings,
        notes=clean.notes + notes,
    )
