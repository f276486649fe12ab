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
doubles other fill or lies where the profile is only a guess is dropped; a
stitched mesh joined by bridging is returned only if it keeps what the fill
adds (`core.fill_check.stitch_shortfall`).
Optionally the missing piece alone, as a watertight solid for 3D printing
(`core.piece.missing_piece`), and the profile for a drawing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .axis import Axis
from .fill_check import check_fill, describe_failures, drop_small_parts, stitch_shortfall
from .frame import UnitFrame
from .meshutil import support_on_clean
from .piece import missing_piece
from .profile import Profile, extract_profile
from .progress import report, sub_progress
from .repair_auto import repair_auto
from .repair_revolve import repair_revolve
from .repair_rotate import repair_rotate
from .repair_settings import SETTINGS, option_names, resolve_settings
from .stitch import bridge_piece, is_edge_manifold, stitch_fill
from .validate import mesh_scale, validate_mesh, validate_points

MODES = ("auto", "rotate", "revolve")
# Share of what the fill wins over the original that a bridged mesh may give up
# (`core.fill_check.stitch_shortfall`): beyond it the original with its fill beside it is
# the better result.
STITCH_SHORTFALL_LIMIT = 0.1
_MODE_FUNCTIONS = {"auto": repair_auto, "rotate": repair_rotate, "revolve": repair_revolve}


def _settings_class(mode):
    if mode not in SETTINGS:
        raise ValueError(f"unknown repair mode {mode!r}: use one of {', '.join(MODES)}")
    return SETTINGS[mode]


def mode_defaults(mode):
    """The tuning options `repair(..., mode=mode, **options)` accepts, with their defaults.

    They are the fields of the mode's settings class (`core.repair_settings`).
    """
    return {f.name: f.default for f in fields(_settings_class(mode))}


def mode_options(mode):
    """Names of the tuning options `repair(..., mode=mode, **options)` accepts."""
    return option_names(_settings_class(mode))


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
    once, here; `run` passes the validated mesh on to the repair modes, the
    never-worse check and the missing piece, and may be called for each mode
    or set of options.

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
        # A cleaned vertex supports if any input vertex merged into it does.
        self.support = support_on_clean(support_mask, self.clean.vertex_map, len(self.clean.V))
        if not self.support.any():
            if not np.asarray(support_mask).astype(bool).any():
                raise ValueError("the support mask is empty: no vertex is marked as symmetric")
            raise ValueError("the support mask marks only vertices that no triangle uses")

    def run(self, *, mode="auto", want_piece=False, want_profile=False, stitch=False,
            rng=None, progress=None, settings=None, **options):
        """Repair in `mode`; see `repair` for the parameters and the result."""
        if stitch not in (False, True, "auto"):
            raise ValueError(f"stitch must be False, True or 'auto'; got {stitch!r}")
        settings = resolve_settings(_settings_class(mode), settings, **options)
        rng = np.random.default_rng(rng)
        t_start = time.perf_counter()
        # Shares of the progress bar: the repair, then the piece or the stitching if asked.
        stop_repair = 0.6 if want_piece or stitch else 1.0
        report(progress, 0.0, f"{mode} repair")
        made = self._repair(mode, settings, rng, sub_progress(progress, 0.0, stop_repair))
        made.timings[mode] = time.perf_counter() - t_start

        do_stitch = stitch is True or (stitch == "auto" and is_edge_manifold(self.clean.F))
        if stitch == "auto" and not do_stitch:
            made.notes.append("not stitched: the original is not edge-manifold, so the fill "
                              "is returned beside it (stitch=True joins them on voxels)")
        rest = sub_progress(progress, stop_repair, 1.0)
        if do_stitch:
            self._stitch(made, want_piece, rest)
        elif want_piece:
            self._piece(made, rest)
        made.timings["total"] = time.perf_counter() - t_start
        report(progress, 1.0, "repair done")
        return self._in_input_coordinates(made)

    def _repair(self, mode, settings, rng, progress):
        """Run the mode on the validated mesh and check its fill: a `_Made`, unit frame."""
        V, F, axis = self.clean.V, self.clean.F, self.unit_axis
        done = _MODE_FUNCTIONS[mode](V, F, axis, self.support, settings, rng=rng,
                                     progress=progress, validated=True)
        made = _Made(mode=mode, fill=(done.fill_V, done.fill_F), notes=list(self.clean.notes),
                     profile=getattr(done, "profile", None))
        if mode != "revolve":
            made.coverage = (float(done.coverage_before), float(done.coverage_after))
        made.notes += [n for n in done.notes if n not in made.notes]
        made.timings.update({f"{mode}: {k}": float(v) for k, v in done.timings.items()
                             if k != "total"})
        if mode != "auto":  # auto checks each of its two fills itself, the second against the first
            # Revolve's fill is the profile's: it is also checked for doubling a wall.
            covered = (settings.fill_tolerance * mesh_scale(V)[0] if mode == "revolve"
                       else None)
            self._check(made, rng, covered, breaks=getattr(done, "breaks", None))
        # The input with the checked fill: it only adds surface where the input has none.
        made.repaired = (np.vstack([V, made.fill[0]]), np.vstack([F, made.fill[1] + len(V)]))
        # What the missing piece is cut from: the revolved solid, or for the other modes
        # the original with its fill, whose inside the winding number defines.
        made.completed = (done.solid_V, done.solid_F) if mode == "revolve" else made.repaired
        if mode == "revolve":
            made.solid = made.completed
        return made

    def _check(self, made, rng, covered=None, breaks=None):
        """The never-worse check of the fill (`core.fill_check`), in place.

        `breaks`: the input's break ends at the profile's wall thickness, if the
        mode found them (`core.fill_check.BreakEnds`).
        """
        t = time.perf_counter()
        V, F, axis = self.clean.V, self.clean.F, self.unit_axis
        if made.profile is None:
            try:
                made.profile = extract_profile(V, F, axis, self.support, rng=rng, validated=True)
            except ValueError as err:
                made.notes.append(f"never-worse check without the envelope test ({err})")
        keep, counts = check_fill(*made.fill, V, F, axis, made.profile, covered=covered,
                                  support=self.support, breaks=breaks)
        made.fill = drop_small_parts(*made.fill, keep)
        note = describe_failures(counts, "fill")
        if note:
            made.notes.append(note)
        made.timings["check"] = time.perf_counter() - t

    def _stitch(self, made, want_piece, progress):
        """Original and fill joined into one mesh (`core.stitch`), in place.

        A bridged mesh is returned only if it gives up at most
        `STITCH_SHORTFALL_LIMIT` of what the fill wins over the original
        (`core.fill_check.stitch_shortfall`); otherwise the fill stays beside
        the original, with a note. The check comes before the bridged mesh's
        missing piece, which is then made from the original with its fill.
        """
        t = time.perf_counter()
        voxel = None if made.profile is None else made.profile.wall_thickness / 5.0
        stop = 0.6 if want_piece else 1.0
        # The bridge route's piece waits for the check; the other routes make theirs with it.
        stitched, piece, route, stitch_notes = stitch_fill(
            self.clean.V, self.clean.F, *made.fill, voxel=voxel, want_piece=want_piece,
            piece_on_bridge=False, progress=sub_progress(progress, 0.0, stop))
        made.timings["stitch"] = time.perf_counter() - t
        rest = sub_progress(progress, stop, 1.0)
        if route == "bridge":
            refusal = self._stitch_refusal(made, stitched)
            if refusal:
                made.notes.append(refusal)
                if want_piece:
                    self._piece(made, rest)
                return
        made.stitched = stitched
        made.notes += stitch_notes
        if want_piece and route == "bridge":
            t = time.perf_counter()
            piece = bridge_piece(self.clean.V, self.clean.F, *made.fill, stitched, progress=rest)
            made.timings["piece"] = time.perf_counter() - t
        made.piece = piece if want_piece else None

    def _stitch_refusal(self, made, stitched):
        """Why a bridged mesh is not returned (the never-worse rule), or None if it is."""
        t = time.perf_counter()
        shortfall, shares = stitch_shortfall((self.clean.V, self.clean.F), made.repaired,
                                             stitched)
        made.timings["stitch check"] = time.perf_counter() - t
        if shortfall <= STITCH_SHORTFALL_LIMIT:
            return None
        return (f"not stitched: the bridged mesh would differ from the original with its fill "
                f"beside it by {shortfall:.0%} of what the fill adds (it would lose "
                f"{shares['lost original']:.1%} of the original's volume from the original and "
                f"{shares['lost fill']:.1%} from the fill, and enclose {shares['added']:.1%} "
                "more); the fill is returned beside the original")

    def _piece(self, made, progress):
        """The completed solid minus the original, as a printable solid, in place."""
        t = time.perf_counter()
        made.piece = missing_piece(*made.completed, self.clean.V, self.clean.F,
                                   progress=progress, validated=True)
        made.timings["piece"] = time.perf_counter() - t
        if len(made.piece[1]) == 0:
            made.notes.append("no missing piece: the completed solid adds nothing printable")
        else:
            made.notes.append(f"missing piece: {len(made.piece[1])} triangles, watertight")

    def _in_input_coordinates(self, made):
        """The `RepairResult` of a `_Made` in the unit frame."""
        def back(mesh):
            return None if mesh is None else (self.frame.from_unit(mesh[0]), mesh[1])

        n = len(self.clean.V)
        # The original part of `repaired` in the input's own coordinates, bit for bit.
        repaired = (np.vstack([self.input_V, self.frame.from_unit(made.repaired[0][n:])]),
                    made.repaired[1])
        profile = None if made.profile is None else scaled_profile(
            made.profile, self.frame.scale, self.height_offset)
        return RepairResult(mode=made.mode, axis=self.axis, fill=back(made.fill),
                            repaired=repaired, piece=back(made.piece),
                            stitched=back(made.stitched), profile=profile,
                            solid=back(made.solid), coverage=made.coverage,
                            timings=made.timings, notes=made.notes)


@dataclass
class _Made:
    """What a run has made so far, in the unit frame (see `RepairResult` for the fields)."""

    mode: str
    fill: tuple
    notes: list
    profile: Profile | None = None
    coverage: tuple | None = None
    repaired: tuple | None = None
    completed: tuple | None = None
    solid: tuple | None = None
    piece: tuple | None = None
    stitched: tuple | None = None
    timings: dict = field(default_factory=dict)


def repair(V, F, axis, support_mask, *, mode="auto", want_piece=False, want_profile=False,
           stitch=False, rng=None, progress=None, settings=None, **options):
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
    settings : AutoSettings, RotateSettings or RevolveSettings, optional
        The mode's tuning options as one object (`core.repair_settings`);
        default: the settings class's defaults.
    **options
        Tuning options by name, replacing those fields of `settings`
        (`mode_options(mode)` lists them: e.g. ``max_copies`` or
        ``stiffness`` for rotate, ``segments`` or ``complete_base`` for
        revolve).

    Returns
    -------
    RepairResult

    Raises
    ------
    ValueError
        Bad mesh, axis, support mask, option or settings (see `Repairer`),
        an unknown mode, or a support too small to repair from.
    """
    return Repairer(V, F, axis, support_mask).run(
        mode=mode, want_piece=want_piece, want_profile=want_profile, stitch=stitch, rng=rng,
        progress=progress, settings=settings, **options)
