"""Detection of the generator axis of a partial surface of revolution.

The paper's pipeline (sections 3.1-3.2): an intrinsic or local surface
function f on the mesh; farthest point samples p_i; for each, its k nearest
vertices in f-space, Q_i, which on an axially symmetric region lie on a
circle about the axis; a RANSAC circle per Q_i; medoid clustering of the
circles by orientation, then by axial distance; the largest group's mean
normal and mean centre give the axis. Section 3.3 then gives the symmetric
support.

`method="paper"` runs exactly that with the paper's parameters. The default
method adds, each measured against the paper path in
`benchmarks/axis_accuracy.py`:

- a least-squares re-fit of each RANSAC circle to its inliers;
- axial clustering at a tighter spread (the paper's alpha = 0.2 and
  beta = 0.4 are read as fractions of the diagonal, which lets circles 10 %
  of the object apart agree);
- a second candidate axis from the robust normal-line fit
  (`core.normal_line_fit`), the classical method; the candidate whose
  refined axis explains the surface normals better wins;
- refinement of each candidate on its symmetric support by a robust fit of
  the meridian angles, iterated with the support (`core.refine_axis`);
- coarse to fine on dense meshes: the search on a decimated copy of about
  50k vertices, the final refinement and the support on the full mesh;
- a confidence in [0, 1] from how well the axis explains the surface
  normals; below `min_confidence`, or when the surface is sphere-like or
  flat, no axis is returned and `reason` says why.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np
from scipy.spatial import cKDTree

from .axis import Axis, frame_from_axis
from .descriptors import DEFAULT_DESCRIPTOR, PAPER_DESCRIPTOR, compute_descriptor
from .errors import AnalysisError, check_finite
from .fps import farthest_point_sampling
from .frame import UnitFrame
from .laplace import decimate
from .medoid_clustering import medoid_clustering
from .meshutil import coordinate_range
from .normal_line_fit import fit_normal_lines
from .progress import report, sub_progress
from .ransac_circle import Circles, ransac_circles
from .refine_axis import (
    axis_fit,
    axis_jackknife,
    refine_axis,
    refine_axis_profile,
    sphere_likeness,
    vertex_normals,
)
from .support import SymmetricSupport
from .validate import CleanMesh, mesh_scale, validate_mesh, validate_points


@dataclass(frozen=True)
class DetectionSettings:
    """The tuning parameters of one detection; the field defaults are the paper's.

    Lengths are fractions of the bounding-box diagonal. The names are those of
    the command line's flags, the detect JSON's ``parameters`` and the
    add-on's settings.

    Attributes
    ----------
    descriptor : str
        Surface function (`core.descriptors`).
    samples, k, hypotheses : int
        Farthest point samples, their neighbours in descriptor space, RANSAC
        hypotheses per sample.
    ransac_threshold : float
        RANSAC inlier distance.
    ransac_preselect : int or None
        Score each hypothesis on this many points first, the best on all
        (None: all of them, as the paper).
    orientation_alpha, orientation_beta : float
    orientation_min_size : int
        Medoid clustering of the circles' normals.
    axial_alpha, axial_beta : float
    axial_min_size : int
        Medoid clustering of the circles' centres along the axis.
    support_lambda : float
        The support band's width (the paper's lambda).
    support_measure : {"count", "coverage"}
    support_threshold : float
        See `core.support.SymmetricSupport`.
    refine_circles, refine_axis, normal_line_candidate : bool
        The default method's additions (see the module docstring).
    min_confidence : float
        Below this confidence no axis is returned.
    descriptor_options : dict
        Passed to `core.descriptors.compute_descriptor`.
    coarse_vertices : int or None
        Search on a copy of about this many vertices (None: the full mesh).
    """

    descriptor: str = PAPER_DESCRIPTOR
    samples: int = 500
    k: int = 200
    hypotheses: int = 500
    ransac_threshold: float = 0.005
    ransac_preselect: int | None = None
    orientation_alpha: float = 0.005
    orientation_beta: float = 0.01
    orientation_min_size: int = 10
    axial_alpha: float = 0.2
    axial_beta: float = 0.4
    axial_min_size: int = 5
    support_lambda: float = 0.01
    support_measure: str = "count"
    support_threshold: float = 0.5
    refine_circles: bool = False
    refine_axis: bool = False
    normal_line_candidate: bool = False
    min_confidence: float = 0.0
    descriptor_options: dict = field(
        default_factory=lambda: {"eigenpairs": 300, "proxy_vertices": None})
    coarse_vertices: int | None = None

    def __post_init__(self):
        if self.samples < 10 or self.k < 3 or self.hypotheses < 1:
            raise ValueError("samples must be >= 10, k >= 3 and hypotheses >= 1")

    def as_dict(self):
        """The settings by name (a copy), as the detect JSON records them."""
        return {f.name: copy.deepcopy(getattr(self, f.name)) for f in fields(self)}

    def support_options(self):
        """Keyword arguments of `core.support.SymmetricSupport` for these settings."""
        return support_options(self.as_dict())


def support_options(parameters):
    """`SymmetricSupport` keywords from detection parameters by name (e.g. a detect JSON's)."""
    return {"lam": float(parameters["support_lambda"]),
            "measure": parameters["support_measure"],
            "threshold": float(parameters["support_threshold"])}


PAPER_SETTINGS = DetectionSettings()
DEFAULT_SETTINGS = replace(
    PAPER_SETTINGS,
    descriptor=DEFAULT_DESCRIPTOR,
    axial_alpha=0.02,
    axial_beta=0.04,
    support_measure="coverage",
    ransac_preselect=48,
    refine_circles=True,
    refine_axis=True,
    normal_line_candidate=True,
    min_confidence=0.5,
    descriptor_options={},
    coarse_vertices=50_000,
)
METHODS = {"default": DEFAULT_SETTINGS, "paper": PAPER_SETTINGS}
# The same by name, for callers that read or copy parameters as a mapping.
PAPER_PARAMETERS = PAPER_SETTINGS.as_dict()
DEFAULT_PARAMETERS = DEFAULT_SETTINGS.as_dict()

# The surface is a sphere, its axis arbitrary, when the normal lines of this share of
# its area pass within SPHERE_SPREAD of the diagonal of one common point. A median
# test (half the area within 0.01) refused bowls whose foot, floor and lip sherd,
# a quarter to a third of their area off the sphere, fix the axis to 0.001 deg.
SPHERE_SHARE = 0.9
SPHERE_SPREAD = 0.03
# An axis farther than this many diagonals from the object's centre is a
# sign of a nearly flat surface, whose curvature cannot place the axis.
MAX_AXIS_DISTANCE = 2.0
# Share of the surface that must constrain the axis (not flat across it).
MIN_INFORMATIVE_AREA = 0.15
# Meridian consistency mapped linearly to confidence 0 and 1: clean broken
# pots score 0.9 and more; boxes and random blobs below 0.57, and so does a
# wrong axis on a noisy, slightly oval quarter pot (about 0.69: refused).
CONSISTENCY_AT_ZERO = 0.55
CONSISTENCY_AT_ONE = 0.85
# The search runs on a decimated copy when the mesh has more than this many
# times `coarse_vertices` vertices.
COARSE_ABOVE_FACTOR = 2
# A supported surface spanning less than this share of the full turn is a
# piece: its axis is refined on the positions too (`refine_axis_profile`), and
# refused when they leave its position uncertain by more than
# MAX_PIECE_OFFSET_SD (standard error, fraction of the diagonal). Measured on
# synthetic sherds: a fifth of a vessel 0.1-0.2 %, a twentieth several per cent.
PIECE_EXTENT = 0.5
# A candidate axis this close to one already refined (degrees, fraction of
# the diagonal) is not refined again: both land on the same axis.
SAME_START_DEG = 0.5
SAME_START_OFFSET = 0.005
# Meridian tolerance (degrees) of the check that a refinement improved the axis.
TIGHT_TOLERANCE_DEG = 2.0
MAX_PIECE_OFFSET_SD = 0.006
# A piece's axis is refused when a block jackknife (`axis_jackknife`: the
# refinement repeated without each of 8 patches) moves it by more than this
# (standard errors: degrees, fraction of the piece's diagonal), i.e. when
# about two standard errors exceed the 2-degree, 1-% tolerance a restorer
# works to. Without it, 4 of 12 generated twentieth-of-a-vessel sherds got
# an axis 2-8 deg off at confidence 1 (benchmarks/sherds.py).
MAX_PIECE_ANGLE_SD = 1.0
MAX_PIECE_SPREAD = 0.01


@dataclass
class DetectionResult:
    """What `detect_axis` found, in the input's coordinates and vertex order.

    Attributes
    ----------
    axis : Axis or None
        The generator axis, its point the foot of the bounding-box centre;
        None when no reliable axis was found.
    reason : str or None
        Why `axis` is None.
    confidence : float
        In [0, 1]: high for a surface well explained by the axis.
    support : (n,) float
        Symmetric support of each input vertex in [0, 1] (zeros without axis).
    support_mask : (n,) bool
        `support >= support_threshold`.
    support_threshold : float
    support_fraction : float
        Area share of the mesh in the mask.
    timings : dict of str to float
        Seconds per stage.
    parameters : dict
        Every parameter used, including the method and seed.
    notes : list of str
        What input validation repaired, and other remarks.
    circles : Circles or None
        The circles of the winning group (for display and diagnosis).
    source : str or None
        Which candidate gave the axis: "circles" (the paper's consensus) or
        "normal lines".
    n_vertices, n_faces : int
        Size of the input mesh.
    uncertainty : dict or None
        For a piece spanning less than half a turn: standard errors of the
        axis from a block jackknife, ``{"angle_deg": float, "offset": float}``
        (the offset in the input's units, near the piece); None otherwise.
    """

    axis: Axis | None
    reason: str | None
    confidence: float
    support: np.ndarray
    support_mask: np.ndarray
    support_threshold: float
    support_fraction: float
    timings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    circles: Circles | None = None
    source: str | None = None
    n_vertices: int = 0
    n_faces: int = 0
    uncertainty: dict | None = None

    def to_json(self):
        """The command line's JSON document (a stable contract)."""
        return {
            "axis": None if self.axis is None else self.axis.to_dict(),
            "reason": self.reason,
            "confidence": round(float(self.confidence), 4),
            "support": {
                "fraction": round(float(self.support_fraction), 4),
                "threshold": float(self.support_threshold),
            },
            "mesh": {"vertices": int(self.n_vertices), "faces": int(self.n_faces)},
            "source": self.source,
            "uncertainty": None if self.uncertainty is None else {
                k: round(float(v), 6) for k, v in self.uncertainty.items()},
            "timings": {k: round(float(v), 4) for k, v in self.timings.items()},
            "parameters": self.parameters,
            "notes": list(self.notes),
        }


def resolve_settings(method="default", **overrides):
    """The `DetectionSettings` of a method with overrides (None keeps the method's value).

    Raises
    ------
    ValueError
        An unknown method or parameter name, or values out of range.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (use one of {', '.join(METHODS)})")
    given = {name: value for name, value in overrides.items() if value is not None}
    names = {f.name for f in fields(DetectionSettings)}
    unknown = [name for name in given if name not in names]
    if unknown:
        raise ValueError(f"unknown parameter {unknown[0]!r}")
    return replace(METHODS[method], **given)


def resolve_parameters(method="default", **overrides):
    """`resolve_settings` as a mapping by name."""
    return resolve_settings(method, **overrides).as_dict()


class _Surface:
    """One resolution level of the mesh (unit frame): normals and support set up once."""

    def __init__(self, V, F):
        self.V, self.F = V, F
        self.diag, _ = mesh_scale(V)
        self.normals = vertex_normals(V, F)
        check_finite("vertex normals", normals=self.normals)
        self._support = {}

    def support_helper(self, *, lam, measure, threshold):
        key = (lam, measure, threshold)
        if key not in self._support:
            self._support[key] = SymmetricSupport(
                self.V, self.F, lam=lam, measure=measure, threshold=threshold)
        return self._support[key]

    def support(self, axis, *, lam, measure, threshold, extended=True):
        # The refinement weighs the support without the wall seen over less than
        # half the circle (`core.support`); the result is the extended one. The
        # helper keeps the last axis's coverage, so the refinement's last support
        # asked for again (piece check, the result) makes no new pass over the mesh.
        helper = self.support_helper(lam=lam, measure=measure, threshold=threshold)
        return helper(axis, extended=extended)

    @property
    def bbox_centre(self):
        lo, hi = coordinate_range(self.V)
        return 0.5 * (lo + hi)


class _Stopwatch:
    """Seconds per named stage: `lap(stage)` adds the time since the previous lap to it."""

    def __init__(self, timings):
        self.timings = timings
        self.clock = time.perf_counter()

    def lap(self, stage):
        now = time.perf_counter()
        self.timings[stage] = self.timings.get(stage, 0.0) + now - self.clock
        self.clock = now


class AxisDetector:
    """Axis detection on one mesh: validate once, then detect and query support.

    The analysis runs in the mesh's unit frame (`core.frame.UnitFrame`:
    centred, unit diagonal), so placement and scale change neither the
    answer nor the time; axes go in and out in the input's coordinates.

    Dense meshes (more than `coarse_above` vertices) are searched coarse to
    fine: descriptor, samples, circles, the normal-line candidate and a
    first refinement run on a decimated copy of about `coarse_vertices`
    vertices (`core.laplace.decimate`); the final refinement, confidence
    and support run on the full mesh, a few linear passes over it.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Attributes
    ----------
    frame : UnitFrame
        Map between the input's coordinates and the unit frame.
    mesh : CleanMesh
        The validated mesh, in the unit frame.
    """

    def __init__(self, V, F):
        t0 = time.perf_counter()
        V = validate_points(V)
        self.n_input = len(V)
        self.frame = UnitFrame(V, F)
        self.mesh: CleanMesh = validate_mesh(self.frame.to_unit(V), F)
        self.full = _Surface(self.mesh.V, self.mesh.F)
        self._coarse = {}
        self._descriptors = {}
        self.validate_seconds = time.perf_counter() - t0

    def support(self, axis, *, lam=0.01, measure="coverage", threshold=0.5):
        """Support of `axis` (input coordinates) on the cleaned mesh (`SupportResult`)."""
        return self.full.support(self.frame.axis_to_unit(axis), lam=lam, measure=measure,
                                 threshold=threshold)

    def confidence(self, axis, *, lam=0.01, measure="coverage"):
        """Confidence (0..1) of `axis` (input coordinates): the meridian consistency of
        the full mesh's normals about it, weighted by its support, as `detect` scores it."""
        full = self.full
        areas = full.support_helper(lam=lam, measure=measure, threshold=0.5).weights
        fit = axis_fit(full.V, full.normals, areas, self.frame.axis_to_unit(axis),
                       scale=full.diag)
        return confidence_from_consistency(fit.consistency)

    def search_surface(self, coarse_vertices):
        """The level the search runs on: the full mesh, or its decimated copy if it is dense."""
        if coarse_vertices is None or len(self.full.V) <= COARSE_ABOVE_FACTOR * coarse_vertices:
            return self.full
        if coarse_vertices not in self._coarse:
            U, G = decimate(self.full.V, self.full.F, int(coarse_vertices))
            check_finite("proxy decimation", vertices=U)
            self._coarse[coarse_vertices] = _Surface(U, G)
        return self._coarse[coarse_vertices]

    def descriptor(self, surface, name, rng, progress, **options):
        key = (id(surface), name, tuple(sorted(options.items())))
        if key not in self._descriptors:
            self._descriptors[key] = compute_descriptor(
                surface.V, surface.F, name, rng=rng, progress=progress, **options)
        return self._descriptors[key]

    def detect(self, *, method="default", rng=None, progress=None, **overrides):
        """Find the axis; see `detect_axis` for the parameters."""
        settings = resolve_settings(method, **overrides)
        seed = rng if isinstance(rng, (int, np.integer)) else None
        rng = np.random.default_rng(rng)
        watch = _Stopwatch({"validate": self.validate_seconds})
        full = self.full
        work = self.search_surface(settings.coarse_vertices)
        if work is not full:
            watch.lap("proxy")
        group = self._circle_group(work, settings, rng, progress, watch)

        parameters = {"method": method, "seed": seed, **settings.as_dict()}
        result = dict(parameters=parameters, timings=watch.timings, notes=list(self.mesh.notes))
        if work is not full:
            result["notes"].append(f"searched on a {len(work.V)}-vertex copy of the "
                                   f"{len(full.V)}-vertex mesh, refined on the full mesh")
        support_args = settings.support_options()
        areas = work.support_helper(**support_args).weights
        candidates = self._candidates(work, group, areas, settings, rng, watch)
        if not candidates:
            return self._no_axis(
                "no consistent group of circles: the surface shows no axial symmetry", **result)

        source, axis, fit = self._best_candidate(work, candidates, areas, settings, support_args,
                                                 rng, progress, watch)
        _, sphere_spread = sphere_likeness(work.V, work.normals, areas, scale=work.diag,
                                            share=SPHERE_SHARE)
        axis, fit, piece_reason, spread = self._finish(work, axis, fit, settings, support_args,
                                                       rng, watch)
        confidence = confidence_from_consistency(fit.consistency)
        if spread is not None:
            confidence = min(confidence, confidence_from_spread(spread))
        watch.lap("confidence")
        confidence, reason = self._doubt(axis, fit, confidence, piece_reason, sphere_spread,
                                         settings.min_confidence)
        if reason is not None:
            if settings.min_confidence > 0:
                return self._no_axis(reason, confidence=confidence, **result)
            result["notes"].append(f"warning: {reason}")

        s = full.support(axis, **support_args)
        check_finite("support", support=s.values)
        watch.lap("support")
        report(progress, 1.0, "done")
        return DetectionResult(
            axis=self.frame.axis_from_unit(axis), reason=None, confidence=confidence,
            support=self.mesh.to_input(s.values), support_mask=self.mesh.to_input(s.mask, False),
            support_threshold=s.threshold, support_fraction=s.fraction,
            timings=watch.timings, parameters=parameters, notes=result["notes"],
            circles=self._circles_from_unit(group), source=source, n_vertices=self.n_input,
            n_faces=len(full.F), uncertainty=None if spread is None else {
                "angle_deg": spread.angle_sd,
                "offset": float(self.frame.length_from_unit(spread.offset_sd * full.diag))})

    def _circle_group(self, work, settings, rng, progress, watch):
        """The paper's search on `work`: descriptor, samples, neighbours, circles, clustering.

        Returns
        -------
        Circles or None
            The largest consistent group of circles, None if there is none.
        """
        V, diag = work.V, work.diag
        report(progress, 0.0, "computing the surface function")
        f = self.descriptor(work, settings.descriptor, rng, sub_progress(progress, 0.0, 0.45),
                            **settings.descriptor_options)
        check_finite(f"{settings.descriptor} descriptor", descriptor=f)
        watch.lap("descriptor")

        report(progress, 0.45, "sampling")
        samples = farthest_point_sampling(V, settings.samples, rng=rng)
        watch.lap("sampling")
        k = min(settings.k, len(V))
        _, neighbours = cKDTree(f).query(f[samples], k=k)
        watch.lap("neighbours")

        circles = ransac_circles(
            V, neighbours, settings.ransac_threshold * diag,
            hypotheses=settings.hypotheses, max_radius=diag,
            refine=settings.refine_circles, preselect=settings.ransac_preselect, rng=rng,
            progress=sub_progress(progress, 0.5, 0.85))
        check_finite("circles", centres=circles.centers[circles.valid],
                     normals=circles.normals[circles.valid], radii=circles.radii[circles.valid])
        watch.lap("circles")

        report(progress, 0.85, "clustering circles")
        group = cluster_circles(circles, settings, diag)
        watch.lap("clustering")
        return group

    def _candidates(self, work, group, areas, settings, rng, watch):
        """Candidate axes on `work` by source ("circles", "normal lines"): a dict, maybe empty."""
        candidates = {}
        if group is not None:
            candidates["circles"] = axis_from_circles(group).anchored(work.bbox_centre)
        if settings.normal_line_candidate:
            try:
                fitted = fit_normal_lines(work.V, work.normals, areas, rng=rng).axis
                candidates["normal lines"] = fitted.anchored(work.bbox_centre)
            except ValueError:
                pass  # degenerate normals (plane, sphere): the circles decide alone
            except np.linalg.LinAlgError as err:
                raise AnalysisError("normal-line fit", str(err)) from err
            watch.lap("normal lines")
        return candidates

    def _best_candidate(self, work, candidates, areas, settings, support_args, rng, progress,
                        watch):
        """(source, axis, fit) of the candidate most consistent with `work`, each refined.

        A candidate that starts next to an axis already refined (within
        `SAME_START_DEG` and `SAME_START_OFFSET`) would settle on the same
        axis: it is not refined again.
        """
        best = None
        refined = []
        for source, axis in candidates.items():
            if any(axis.angle_to(done) < SAME_START_DEG
                   and axis.offset_to(done, work.bbox_centre) < SAME_START_OFFSET * work.diag
                   for done in refined):
                continue
            fit = axis_fit(work.V, work.normals, areas, axis, scale=work.diag)
            if settings.refine_axis:
                report(progress, 0.9, "refining the axis")
                axis, fit = self._refine(work, axis, fit, support_args, rng)
                watch.lap("refinement")
                refined.append(axis)
            if best is None or fit.consistency > best[2].consistency:
                best = (source, axis, fit)
        return best

    def _finish(self, work, axis, fit, settings, support_args, rng, watch):
        """The winner finished on the full mesh, then refined on its piece.

        Returns
        -------
        axis : Axis
        fit : ProfileFit
        piece_reason : str or None
            Why the piece refinement rejects the axis, None if it does not.
        spread : AxisSpread or None
            The jackknife spread of a piece's axis (None for larger surfaces).
        """
        full = self.full
        if work is not full:
            full_areas = full.support_helper(**support_args).weights
            fit = axis_fit(full.V, full.normals, full_areas, axis, scale=full.diag)
            if settings.refine_axis:
                axis, fit = self._refine(full, axis, fit, support_args, rng, rounds=2)
            watch.lap("refinement")
        piece_reason = spread = None
        if settings.refine_axis:
            axis, fit, piece_reason, spread = self._refine_piece(axis, fit, support_args, rng)
            watch.lap("refinement")
        return axis, fit, piece_reason, spread

    def _doubt(self, axis, fit, confidence, piece_reason, sphere_spread, min_confidence):
        """(confidence, reason): why the axis is not to be trusted, None if it is.

        An axis that any other axis would fit as well (sphere, flat surface, far
        outside the object) gets confidence 0; a merely poor fit keeps its own.
        """
        full = self.full
        if piece_reason is not None:
            return 0.0, piece_reason
        if sphere_spread < SPHERE_SPREAD:
            return 0.0, ("the surface is close to a sphere: every axis through its centre "
                         "fits as well, so none can be singled out")
        if axis.distance_to_points(full.bbox_centre[None])[0] > MAX_AXIS_DISTANCE * full.diag:
            return 0.0, ("the best axis passes far outside the object: the surface is too "
                         "flat to place an axis")
        if fit.informative < MIN_INFORMATIVE_AREA:
            return 0.0, ("the surface is almost flat across the candidate axis, so the axis "
                         "position is undetermined")
        if confidence < min_confidence:
            return confidence, (f"the best axis explains the surface poorly (confidence "
                                f"{confidence:.2f} < {min_confidence}): no reliable axial "
                                "symmetry")
        return confidence, None

    def _refine(self, surface, axis, fit, support_args, rng, rounds=4):
        """Alternate support and robust refinement on `surface` until the axis settles.

        A local fit on a nearly degenerate surface can wander, so the start
        (`axis`, whose `AxisFit` is `fit`) is kept unless the refined axis
        explains the normals as well. Returns the axis kept and its fit.
        """
        V, diag, centre = surface.V, surface.diag, surface.bbox_centre
        areas = surface.support_helper(**support_args).weights
        start = axis
        for _ in range(rounds):
            s = surface.support(axis, **support_args, extended=False)
            new = refine_axis(V, surface.normals, axis, s.values * s.mask * areas,
                              scale=diag, rng=rng).anchored(centre)
            settled = new.angle_to(axis) < 0.01 and new.offset_to(axis, centre) < 1e-4 * diag
            axis = new
            if settled:
                break
        after = axis_fit(V, surface.normals, areas, axis, scale=diag)
        if after.consistency < fit.consistency - 0.02:
            return start, fit
        # At the scale of a degree or two the 10-degree consistency barely
        # changes; a tight tolerance tells whether the refinement helped.
        tight = [axis_fit(V, surface.normals, areas, a, scale=diag,
                          tolerance_deg=TIGHT_TOLERANCE_DEG).consistency for a in (start, axis)]
        return (axis, after) if tight[1] >= tight[0] else (start, fit)

    def _refine_piece(self, axis, fit, support_args, rng):
        """Profile refinement of the axis of a piece covering less than half the circle.

        Returns the axis and fit kept, a refusal reason when the piece leaves
        the axis too uncertain (else None), and the axis' `AxisSpread` (None
        for a surface spanning half a turn or more, whose axis is well fixed).
        """
        full = self.full
        s = full.support(axis, **support_args, extended=False)
        if angular_extent(full.V, axis, s.mask, full.F) >= PIECE_EXTENT:
            return axis, fit, None, None
        areas = full.support_helper(**support_args).weights
        weights = s.values * s.mask * areas
        profile = refine_axis_profile(full.V, full.normals, axis, weights, scale=full.diag,
                                      rng=rng)
        if profile is not None and profile.offset_sd > MAX_PIECE_OFFSET_SD:
            return axis, fit, (
                "the piece is too small or too flat: its surface leaves the axis position "
                f"uncertain by about {100 * profile.offset_sd:.1f} % of its size"), None
        if profile is not None:
            refined = profile.axis.anchored(full.bbox_centre)
            after = axis_fit(full.V, full.normals, areas, refined, scale=full.diag)
            if after.consistency >= fit.consistency - 0.02:
                axis, fit = refined, after
        spread = axis_jackknife(full.V, full.normals, axis, weights, scale=full.diag,
                                profile=profile is not None, rng=rng)
        if spread.angle_sd > MAX_PIECE_ANGLE_SD or spread.offset_sd > MAX_PIECE_SPREAD:
            return axis, fit, (
                "the piece is too small or too flat: leaving out parts of it moves the axis "
                f"by about {spread.angle_sd:.1f} deg and {100 * spread.offset_sd:.1f} % of its "
                "size (standard errors)"), spread
        return axis, fit, None, spread

    def _circles_from_unit(self, circles):
        if circles is None:
            return None
        return Circles(self.frame.from_unit(circles.centers),
                       self.frame.length_from_unit(circles.radii), circles.normals.copy(),
                       circles.inliers, circles.valid)

    def _no_axis(self, reason, *, parameters, timings, notes, confidence=0.0):
        n = self.n_input
        return DetectionResult(
            axis=None, reason=reason, confidence=float(confidence), support=np.zeros(n),
            support_mask=np.zeros(n, dtype=bool), support_threshold=parameters["support_threshold"],
            support_fraction=0.0, timings=timings, parameters=parameters, notes=notes,
            n_vertices=n, n_faces=len(self.mesh.F))


def detect_axis(V, F, *, method="default", rng=None, progress=None, **parameters):
    """Find the generator axis of a (partial) surface of revolution.

    Parameters
    ----------
    V : (n, 3) float
        Vertex positions.
    F : (m, 3) int
        Triangles.
    method : {"default", "paper"}
        "paper" runs the paper's pipeline with its parameters (section 4.1).
    rng : None, int or numpy.random.Generator
        Seed: the same seed gives the same answer.
    progress : callable, optional
        `progress(fraction, message)`; may raise `core.progress.Cancelled`.
    **parameters
        Overrides of the method's parameters (`METHODS[method]`): descriptor,
        samples, k, hypotheses, ransac_threshold (fraction of the diagonal),
        ransac_preselect (points each hypothesis is first scored on; None: all),
        orientation_alpha/beta/min_size, axial_alpha/beta (fractions of the
        diagonal)/min_size, support_lambda, support_measure,
        support_threshold, refine_circles, refine_axis, min_confidence,
        descriptor_options, coarse_vertices (the size of the decimated copy
        that meshes above twice that size are searched on; None searches the
        full mesh, as the paper does).

    Returns
    -------
    DetectionResult

    Raises
    ------
    ValueError
        Invalid mesh (see `core.validate.validate_mesh`) or parameters.
    core.errors.AnalysisError
        A stage produced non-finite values from a valid mesh (a defect of the
        analysis, not of the input); its `stage` names the stage.
    """
    return AxisDetector(V, F).detect(method=method, rng=rng, progress=progress, **parameters)


def angular_extent(V, axis, mask, F=None, bins=72):
    """Share of the full turn about `axis` that the points `V[mask]` (n, 3) occupy, in [0, 1].

    With faces `F` (m, 3), the centres of the faces whose corners are all in
    the mask count too: on a coarse mesh, whose vertices are farther apart
    than a bin, the vertices alone leave an intact wall looking patchy (a
    40-segment vase spanning 0.7 of the turn read 0.40).
    """
    R = frame_from_axis(axis)
    x, z = ((V - axis.point) @ R[[0, 2]].T).T

    def sector(x, z):
        return np.floor((np.arctan2(z, x) + np.pi) / (2 * np.pi) * bins).astype(int) % bins

    at_vertex = sector(x, z)
    occupied = [at_vertex[mask]]
    if F is not None:
        corners = F[mask[F[:, 0]] & mask[F[:, 1]] & mask[F[:, 2]]]
        # A sector is convex and the centre of a face is the mean of its
        # corners in the radial plane too, so only faces whose corners lie
        # in different sectors can add one (a few percent on a dense scan).
        s = at_vertex[corners]
        corners = corners[(s[:, 0] != s[:, 1]) | (s[:, 0] != s[:, 2])].T
        occupied.append(sector((x[corners[0]] + x[corners[1]] + x[corners[2]]) / 3,
                               (z[corners[0]] + z[corners[1]] + z[corners[2]]) / 3))
    occupied = np.concatenate(occupied)
    if len(occupied) == 0:
        return 0.0
    return np.count_nonzero(np.bincount(occupied, minlength=bins)) / bins


def confidence_from_consistency(consistency):
    """Map the meridian consistency of an axis (see `core.refine_axis.axis_fit`) to [0, 1]."""
    span = CONSISTENCY_AT_ONE - CONSISTENCY_AT_ZERO
    return float(np.clip((consistency - CONSISTENCY_AT_ZERO) / span, 0, 1))


def confidence_from_spread(spread):
    """The most confidence a piece's jackknife spread allows, in [0, 1].

    1 for a piece whose axis does not move, 0.5 (the default `min_confidence`)
    at the refusal limits `MAX_PIECE_ANGLE_SD` and `MAX_PIECE_SPREAD`, so that
    the spread alone refuses exactly there. (Multiplying the confidence by it
    instead refused 2 of 40 real scans cut to 25 % well inside the limits.)
    """
    worst = max(spread.angle_sd / MAX_PIECE_ANGLE_SD, spread.offset_sd / MAX_PIECE_SPREAD)
    return float(np.clip(1.0 - 0.5 * worst, 0.0, 1.0))


def cluster_circles(circles: Circles, settings, diag):
    """The paper's two-stage clustering; returns the winning group of circles or None."""
    good = circles.subset(circles.valid)
    if len(good.radii) <= settings.orientation_min_size:
        return None
    N = good.normals
    d_angle = 1 - np.abs(N @ N.T)
    labels, _ = medoid_clustering(d_angle, settings.orientation_alpha,
                                  settings.orientation_beta, settings.orientation_min_size)
    best = None
    for c in range(labels.max() + 1):
        members = np.flatnonzero(labels == c)
        sub = good.subset(members)
        d_axial = axial_distance(sub.centers, sub.normals) / diag
        sub_labels, _ = medoid_clustering(d_axial, settings.axial_alpha, settings.axial_beta,
                                          settings.axial_min_size)
        if sub_labels.max() < 0:
            continue
        winner = sub.subset(sub_labels == 0)
        if best is None or len(winner.radii) > len(best.radii):
            best = winner
    return best


def axial_distance(C, N):
    """The paper's d_E between all pairs of circles (eq. 2), (s, s) in object units.

    Parameters
    ----------
    C : (s, 3) float
        Circle centres.
    N : (s, 3) float
        Unit circle normals.
    """
    diff = C[:, None, :] - C[None, :, :]
    return (np.linalg.norm(np.cross(N[:, None, :], diff), axis=2)
            + np.linalg.norm(np.cross(N[None, :, :], diff), axis=2))


def axis_from_circles(group: Circles):
    """Mean normal (signs aligned) and mean centre of a group of circles."""
    N = group.normals
    ref = N[np.argmax(group.inliers)]
    N = N * np.sign(N @ ref)[:, None]
    return Axis(N.mean(axis=0), group.centers.mean(axis=0))
