"""Repair of a damaged vessel from its axis and symmetric support: one entry point.

Three ways to complete what is missing, all from the same input (a mesh, its
generator axis and the mask of its axially symmetric region):

- ``mode="auto"`` (the default, `core.repair_auto`): rotated copies where
  some angle of the support shows each height, the profile where the damage
  runs all the way round (a neck or base lost all round), joined into one fill;
- ``mode="rotate"`` (the paper, section 5): rotated copies of the support
  blended onto the surface by non-rigid ICP (`core.repair_rotate`);
- ``mode="revolve"``: the profile extracted from the support revolved into
  a complete idealised vessel (`core.repair_revolve`).

Every fill passes the never-worse check (`core.fill_check`) before it is
returned: what runs through the surviving wall, leaves the vessel's envelope,
doubles other fill or lies where the profile is only a guess is dropped.
Optionally the missing piece alone, as a watertight solid for 3D printing
(`core.piece.missing_piece`), and the profile for a drawing.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .axis import Axis
from .fill_check import check_fill, describe_failures, drop_small_parts
from .frame import UnitFrame
from .piece import missing_piece
from .profile import Profile, extract_profile
from .progress import report, sub_progress
from .repair_auto import repair_auto
from .repair_revolve import repair_revolve
from .repair_rotate import repair_rotate
from .stitch import is_edge_manifold, stitch_fill
from .validate import validate_mesh, validate_points

MODES = ("auto", "rotate", "revolve")
_MODE_FUNCTIONS = {"auto": repair_auto, "rotate": repair_rotate, "revolve": repair_revolve}
# Keyword arguments `repair` sets itself; the rest of each function's keywords are options.
_FIXED = {"rng", "progress", "support_mask"}


def mode_defaults(mode):
    """The tuning options `repair(..., mode=mode, **options)` accepts, with their defaults."""
    if mode not in _MODE_FUNCTIONS:
        raise ValueError(f"unknown repair mode {mode!r}: use one of {', '.join(MODES)}")
    signature = inspect.signature(_MODE_FUNCTIONS[mode])
    return {name: p.default for name, p in signature.parameters.items()
            if p.kind is p.KEYWORD_ONLY and name not in _FIXED}


def mode_options(mode):
    """Names of the tuning options `repair(..., mode=mode, **options)` accepts."""
    return tuple(mode_defaults(mode))


@dataclass
class RepairResult:
    """What `repair` produced, in the input's coordinates.

    Attributes
    ----------
    mode : str
        "auto", "rotate" or "revolve".
    axis : Axis
        The axis the repair used.
    fill : tuple of (k, 3) float and (l, 3) int
        The new geometry only (an open surface patch, possibly several);
        empty arrays if nothing was missing.
    repaired : tuple of (p, 3) float and (q, 3) int
        The (cleaned) original followed by the checked fill, in every mode:
        one mesh whose inside is well defined by winding number. This is
        what the completion measure scores.
    piece : tuple of (a, 3) float and (b, 3) int, or None
        The missing part alone as a closed, outward-oriented solid (empty
        arrays if nothing is missing); None unless asked for. With a
        stitched result it is what the stitched solid adds to the original
        (exact on the boolean route).
    stitched : tuple of (s, 3) float and (t, 3) int, or None
        Original and fill joined into one edge-manifold mesh (see
        `core.stitch`; closed wherever every break border was bridged),
        when stitching was asked for and done.
    profile : Profile or None
        The extracted profile (None only if none could be extracted).
    solid : tuple of (s, 3) float and (t, 3) int, or None
        The revolved solid alone (revolve mode), else None.
    coverage : tuple of float, or None
        Covered share of the surface cells before and after (auto, rotate).
    timings : dict of str to float
        Seconds per stage, and "total".
    notes : list of str
        What was done, in words.
    """

    mode: str
    axis: Axis
    fill: tuple
    repaired: tuple
    piece: tuple | None = None
    stitched: tuple | None = None
    profile: Profile | None = None
    solid: tuple | None = None
    coverage: tuple | None = None
    timings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def summary(self):
        """A short dictionary for reports: sizes, coverage, timings, notes."""
        sizes = {"fill": self.fill, "repaired": self.repaired, "piece": self.piece,
                 "stitched": self.stitched}
        doc = {
            "mode": self.mode,
            "axis": self.axis.to_dict(),
            "meshes": {name: None if mesh is None else
                       {"vertices": len(mesh[0]), "faces": len(mesh[1])}
                       for name, mesh in sizes.items()},
            "timings": {k: round(float(v), 4) for k, v in self.timings.items()},
            "notes": list(self.notes),
        }
        if self.coverage is not None:
            doc["coverage"] = {"before": round(self.coverage[0], 4),
                               "after": round(self.coverage[1], 4)}
        if self.profile is not None:
            doc["profile"] = {"vertices": len(self.profile.polygon),
                              "wall_thickness": float(self.profile.wall_thickness),
                              "has_base": bool(self.profile.has_base),
                              "has_rim": bool(self.profile.has_rim)}
        return doc


def scaled_profile(profile, scale, height_offset=0.0):
    """The profile from the unit frame in input units: lengths times `scale`, heights shifted.

    `height_offset` is where the unit frame's axis anchor lies along the
    input's axis, measured from the input axis point, in input units.
    """
    shift = np.array([0.0, height_offset])
    return replace(
        profile,
        polygon=profile.polygon * scale + shift,
        height_range=profile.height_range * scale + height_offset,
        wall_thickness=profile.wall_thickness * scale,
        spacing=profile.spacing * scale,
        pixel=profile.pixel * scale,
        guessed_heights=profile.guessed_heights * scale + height_offset,
    )


class Repairer:
    """A validated mesh with its axis and support, ready to be repaired in any mode.

    Validation and the mapping of the support onto the cleaned mesh are done
    once; `run` may then be called for each mode or set of options.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the damaged object.
    F : (m, 3) int
        Its triangles.
    axis : Axis
        Its generator axis.
    support_mask : (n,) bool or 0/1
        Input vertices on the axially symmetric region (the support).

    Raises
    ------
    ValueError
        A mesh `core.validate.validate_mesh` rejects, an axis that is not an
        `Axis`, or a support mask of the wrong length, not boolean, or empty.
    """

    def __init__(self, V, F, axis, support_mask):
        V = validate_points(V)
        # Every stage runs in the mesh's unit frame (centred, unit diagonal), so that a scan
        # far from the origin or in any unit repairs as it would near the origin in metres.
        self.frame = UnitFrame(V, F)
        self.clean = validate_mesh(self.frame.to_unit(V), F)
        # The cleaned vertices in input units exactly as given (not through the frame and
        # back): each from the first input vertex merged into it.
        kept = np.flatnonzero(self.clean.vertex_map >= 0)
        first = np.full(len(self.clean.V), -1)
        first[self.clean.vertex_map[kept[::-1]]] = kept[::-1]
        self.input_V = V[first]
        if not isinstance(axis, Axis):
            raise ValueError("axis must be a core.axis.Axis (a direction and a point)")
        self.axis = axis
        # Anchored at the mesh's centre: heights along it stay of order one.
        self.unit_axis = self.frame.axis_to_unit(axis).anchored(np.zeros(3))
        # Heights from that anchor, in input units, start this far along the input's axis.
        self.height_offset = float(
            (self.frame.from_unit(self.unit_axis.point) - axis.point) @ axis.direction)
        n_input = len(self.clean.vertex_map)
        mask = np.asarray(support_mask)
        if mask.shape != (n_input,):
            raise ValueError(f"the support mask must hold one value per vertex ({n_input}); "
                             f"got shape {mask.shape}")
        if mask.dtype != bool:
            if not np.isin(mask, (0, 1)).all():
                raise ValueError("the support mask must be boolean (or 0/1)")
            mask = mask.astype(bool)
        if not mask.any():
            raise ValueError("the support mask is empty: no vertex is marked as symmetric")
        kept = self.clean.vertex_map >= 0
        # A cleaned vertex supports if any input vertex merged into it does.
        self.support = np.zeros(len(self.clean.V), dtype=bool)
        self.support[self.clean.vertex_map[kept & mask]] = True
        if not self.support.any():
            raise ValueError("the support mask marks only vertices that no triangle uses")

    def run(self, *, mode="auto", want_piece=False, want_profile=False, stitch=False,
            rng=None, progress=None, **options):
        """Repair in `mode`; see `repair` for the parameters and the result."""
        if stitch not in (False, True, "auto"):
            raise ValueError(f"stitch must be False, True or 'auto'; got {stitch!r}")
        allowed = mode_options(mode)
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise ValueError(f"unknown option(s) for {mode} mode: {', '.join(unknown)} "
                             f"(accepted: {', '.join(allowed)})")
        rng = np.random.default_rng(rng)
        V, F, axis = self.clean.V, self.clean.F, self.unit_axis
        notes = list(self.clean.notes)
        timings = {}
        t_start = time.perf_counter()
        # Shares of the progress bar: the repair, then the piece or the stitching if asked.
        stop_repair = 0.6 if want_piece or stitch else 1.0
        repair_progress = sub_progress(progress, 0.0, stop_repair)
        report(progress, 0.0, f"{mode} repair")

        solid = coverage = profile = None
        if mode == "rotate":
            done = repair_rotate(V, F, axis, self.support, rng=rng, progress=repair_progress,
                                 **options)
            fill = (done.fill_V, done.fill_F)
            coverage = (float(done.coverage_before), float(done.coverage_after))
        elif mode == "auto":
            done = repair_auto(V, F, axis, self.support, rng=rng, progress=repair_progress,
                               **options)
            fill = (done.fill_V, done.fill_F)
            coverage = (float(done.coverage_before), float(done.coverage_after))
            profile = done.profile
        else:
            done = repair_revolve(V, F, axis, self.support, rng=rng, progress=repair_progress,
                                  **options)
            fill = (done.fill_V, done.fill_F)
            solid = completed = (done.solid_V, done.solid_F)
            profile = done.profile
        notes += [n for n in done.notes if n not in notes]
        timings.update({f"{mode}: {k}": float(v) for k, v in done.timings.items()
                        if k != "total"})
        if mode != "auto":  # auto checks each of its two fills itself, the second against the first
            t = time.perf_counter()
            if profile is None:
                try:
                    profile = extract_profile(V, F, axis, self.support, rng=rng)
                except ValueError as err:
                    notes.append(f"never-worse check without the envelope test ({err})")
            keep, counts = check_fill(*fill, V, F, axis, profile)
            fill = drop_small_parts(*fill, keep)
            note = describe_failures(counts, "fill")
            if note:
                notes.append(note)
            timings["check"] = time.perf_counter() - t
        # The input with the checked fill: it only adds surface where the input has none.
        repaired = (np.vstack([V, fill[0]]), np.vstack([F, fill[1] + len(V)]))
        if mode != "revolve":
            completed = repaired
        timings[mode] = time.perf_counter() - t_start

        piece = stitched = None
        do_stitch = stitch is True or (stitch == "auto" and is_edge_manifold(F))
        if stitch == "auto" and not do_stitch:
            notes.append("not stitched: the original is not edge-manifold, so the fill is "
                         "returned beside it (stitch=True joins them on voxels)")
        if do_stitch:
            t = time.perf_counter()
            voxel = None if profile is None else profile.wall_thickness / 5.0
            stitched, piece, _, stitch_notes = stitch_fill(
                V, F, *fill, voxel=voxel, want_piece=want_piece,
                progress=sub_progress(progress, stop_repair, 1.0))
            notes += stitch_notes
            timings["stitch"] = time.perf_counter() - t
            if not want_piece:
                piece = None
        elif want_piece:
            t = time.perf_counter()
            # The completed solid minus the original: for rotate mode the original
            # with its fill, whose inside the winding number defines where the fill
            # closes the holes.
            piece = missing_piece(*completed, V, F,
                                  progress=sub_progress(progress, stop_repair, 1.0))
            timings["piece"] = time.perf_counter() - t
            if len(piece[1]) == 0:
                notes.append("no missing piece: the completed solid adds nothing printable")
            else:
                notes.append(f"missing piece: {len(piece[1])} triangles, watertight")
        timings["total"] = time.perf_counter() - t_start
        report(progress, 1.0, "repair done")

        def back(mesh):
            return None if mesh is None else (self.frame.from_unit(mesh[0]), mesh[1])

        # The original part of `repaired` in the input's own coordinates, bit for bit.
        repaired = (np.vstack([self.input_V, self.frame.from_unit(repaired[0][len(V):])]),
                    repaired[1])

        return RepairResult(mode=mode, axis=self.axis, fill=back(fill), repaired=repaired,
                            piece=back(piece), stitched=back(stitched),
                            profile=None if profile is None else scaled_profile(
                                profile, self.frame.scale, self.height_offset),
                            solid=back(solid), coverage=coverage, timings=timings, notes=notes)


def repair(V, F, axis, support_mask, *, mode="auto", want_piece=False, want_profile=False,
           stitch=False, rng=None, progress=None, **options):
    """Complete a damaged vessel from its axis and symmetric support.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the damaged object (never modified).
    F : (m, 3) int
        Its triangles.
    axis : Axis
        The generator axis (for example `core.detect.detect_axis(...).axis`).
    support_mask : (n,) bool or 0/1
        Input vertices on the axially symmetric region; only this region is
        copied (rotate) or profiled (revolve), so handles stay out.
    mode : {"auto", "rotate", "revolve"}
        Copies where the support shows a height and the profile where the
        damage runs all round (auto); rotated copies blended by non-rigid
        ICP only (the paper); or the revolved profile only.
    want_piece : bool
        Also compute the missing piece as a watertight solid.
    want_profile : bool
        Kept for callers of earlier versions: every mode now returns the
        profile (the never-worse check needs it).
    stitch : {False, "auto", True}
        Join original and fill into one mesh (`RepairResult.stitched`):
        "auto" does so where the original is edge-manifold (a closed solid by
        exact boolean union, an open surface by bridging the fill's border to
        the break's; see `core.stitch`), True also for a non-manifold
        original (on voxels about a fifth of the wall thick).
    rng : None, int or numpy.random.Generator
        Seed; same seed, same repair.
    progress : callable, optional
        ``progress(fraction, message)``; may raise `core.progress.Cancelled`.
    **options
        Tuning options of the mode's algorithm (`mode_options(mode)` lists
        them: e.g. ``max_copies`` or ``stiffness`` for rotate, ``segments``
        or ``complete_base`` for revolve).

    Returns
    -------
    RepairResult

    Raises
    ------
    ValueError
        Bad mesh, axis, support mask or option (see `Repairer`), an unknown
        mode, or a support too small to repair from.
    """
    return Repairer(V, F, axis, support_mask).run(
        mode=mode, want_piece=want_piece, want_profile=want_profile, stitch=stitch, rng=rng,
        progress=progress, **options)
