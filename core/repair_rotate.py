"""Repair by rotation (section 5 of the paper): rotated copies of the symmetric support.

The missing part of a damaged vessel is filled with copies of its axially
symmetric region (the support) rotated about the generator axis. Where the
copies go is decided by coverage, not by a fixed count: in the axis frame
the support's height range is split into bands and the full turn into
angular bins; a cell is covered when the surface passes through it. Each
step picks the rotation whose copy of the support covers the most uncovered
cells (among nearly equal choices, the one overlapping the existing surface
most, so the blend has something to hold on to), keeps the part of the copy
that lands in uncovered cells plus a margin, blends it onto the existing
surface (original and copies placed so far) by non-rigid ICP, and trims the
faces that duplicate existing surface. Steps repeat while coverage grows,
which repairs severe damage incrementally, as the paper does.

The blend matches no point where the existing surface ends: on its boundary,
and on edges creased by more than `RotateSettings.crease_angle`, which is
where a closed scan's wall turns onto its break face; nor, by default, a point
farther than `RotateSettings.outlier_factor` times the median match distance,
which is where a worn break's rounded edge falls away from the wall.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import igl
import numpy as np

from .axis import Axis, frame_from_axis
from .fill_check import drop_small_parts
from .meshutil import boundary_edge_faces, bounding_box_diagonal, submesh, support_on_clean
from .nicp import NonRigidICP, closest_on_boundary, target_surface_ends
from .progress import report, sub_progress
from .repair_settings import RotateSettings, resolve_settings
from .validate import MIN_FACES, MIN_VERTICES, validated_mesh

# Fallback normal of degenerate faces in libigl's per_face_normals.
_Z = np.array([0.0, 0.0, 1.0])


@dataclass
class RotateRepair:
    """What a rotate-mode repair produced.

    Attributes
    ----------
    fill_V : (k, 3) float
        Vertices of the new geometry only.
    fill_F : (l, 3) int
        Triangles of the new geometry, indexing `fill_V`.
    fill_copy : (l,) int
        Which placed copy (index into `angles`) each fill triangle came from.
    repaired_V : (n + k, 3) float
        The (validated) original vertices followed by `fill_V`.
    repaired_F : (m + l, 3) int
        The original triangles followed by the fill's, offset.
    angles : (c,) float
        Rotation of each placed copy about the axis, in degrees.
    coverage_before, coverage_after : float
        Covered share of the angular cells in the height bands the support
        spans, before and after the repair.
    timings : dict
        Seconds per stage.
    notes : list of str
        What was done, in words.
    """

    fill_V: np.ndarray
    fill_F: np.ndarray
    fill_copy: np.ndarray
    repaired_V: np.ndarray
    repaired_F: np.ndarray
    angles: np.ndarray
    coverage_before: float
    coverage_after: float
    timings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


class _CoverageGrid:
    """Surface cells in the axis frame: (layer, band) rows x angular bins.

    Samples are split by the direction their normal faces: outward or inward
    (walls, banded by height) and up or down (floors and rim tops, banded by
    radius), so an inner wall does not count as covering a missing outer wall.
    Cells are about two edges wide: fine enough to see the damage, coarse
    enough that a whole surface leaves no cell empty. A sample covers the bins
    within one edge length of arc on either side, so cells near the axis,
    narrower than the mesh's edges, are not mistaken for holes.
    """

    def __init__(self, axis, V, edge):
        self.R = frame_from_axis(axis)
        self.point = axis.point
        self.edge = float(edge)
        Q = self.local(V)
        radius = np.hypot(Q[:, 0], Q[:, 2])
        self.h_low, self.h_high = float(Q[:, 1].min()), float(Q[:, 1].max())
        self.r_high = float(radius.max())
        self.n_bins = int(np.clip(2 * np.pi * np.median(radius) / (2 * edge), 24, 360))
        self.n_hbands = int(np.clip((self.h_high - self.h_low) / (2 * edge), 1, 200))
        self.n_rbands = int(np.clip(self.r_high / (2 * edge), 1, 200))
        self.n_rows = 2 * self.n_hbands + 2 * self.n_rbands

    def local(self, P):
        return (P - self.point) @ self.R.T

    def world(self, Q):
        return Q @ self.R + self.point

    def cells(self, P, N):
        """Row, bin, angular half-width (bins) and across-band coordinate of samples.

        Parameters
        ----------
        P, N : (k, 3) float
            Sample points and their unit normals.

        Returns
        -------
        row, angular, spread : (k,) int
            Row -1 marks samples outside the grid.
        across : (k,) float
            Radius for wall rows, height for floor rows.
        """
        Q = self.local(P)
        NQ = N @ self.R.T
        radius = np.hypot(Q[:, 0], Q[:, 2])
        radial = (NQ[:, 0] * Q[:, 0] + NQ[:, 2] * Q[:, 2]) / np.maximum(radius, 1e-300)
        axial = NQ[:, 1]
        wall = np.abs(radial) >= np.abs(axial)

        def band(x, low, high, n):
            b = np.floor((x - low) / max(high - low, 1e-300) * n).astype(np.int64)
            b = np.where(b == n, n - 1, b)
            return np.where((b < 0) | (b >= n), -1, b)

        hb = band(Q[:, 1], self.h_low, self.h_high, self.n_hbands)
        rb = band(radius, 0.0, self.r_high, self.n_rbands)
        hrow = np.where(radial >= 0, hb, hb + self.n_hbands)
        rrow = 2 * self.n_hbands + np.where(axial >= 0, rb, rb + self.n_rbands)
        row = np.where(wall, np.where(hb >= 0, hrow, -1), np.where(rb >= 0, rrow, -1))
        theta = np.mod(np.arctan2(Q[:, 2], Q[:, 0]), 2 * np.pi)
        width = 2 * np.pi / self.n_bins
        angular = np.minimum((theta / width).astype(np.int64), self.n_bins - 1)
        arc = self.edge / np.maximum(radius, 1e-300)
        spread = np.minimum(np.floor(arc / width), self.n_bins // 2).astype(np.int64)
        across = np.where(wall, radius, Q[:, 1])
        return row, angular, spread, across

    def occupancy(self, P, N, keep=None, cells=None):
        """(n_rows, n_bins) bool: cells the samples cover (`keep` (k,) bool selects).

        `cells` is what `cells(P, N)` returns, when already at hand.
        """
        grid = np.zeros((self.n_rows, self.n_bins), dtype=bool)
        row, angular, spread, _ = self.cells(P, N) if cells is None else cells
        inside = row >= 0 if keep is None else (row >= 0) & keep
        row, angular, spread = row[inside], angular[inside], spread[inside]
        grid[row, angular] = True
        for offset in range(1, int(spread.max(initial=0)) + 1):
            wide = spread >= offset
            grid[row[wide], (angular[wide] + offset) % self.n_bins] = True
            grid[row[wide], (angular[wide] - offset) % self.n_bins] = True
        return grid

    def dilate(self, cells, angular, vertical):
        """Grow (n_rows, n_bins) bool cells: circularly across bins, per layer across bands."""
        out = cells.copy()
        for k in range(1, angular + 1):
            out |= np.roll(cells, k, axis=1) | np.roll(cells, -k, axis=1)
        grown = out.copy()
        h, r = self.n_hbands, self.n_rbands
        for start, stop in ((0, h), (h, 2 * h), (2 * h, 2 * h + r), (2 * h + r, 2 * h + 2 * r)):
            layer, source = grown[start:stop], out[start:stop]
            for k in range(1, min(vertical, stop - start - 1) + 1):
                layer[k:] |= source[:-k]
                layer[:-k] |= source[k:]
        return grown

    def rotate(self, P, angle):
        """Rotate points (n, 3) about the axis by `angle` radians (increasing bin index)."""
        Q = self.local(P)
        c, s = np.cos(angle), np.sin(angle)
        x, z = Q[:, 0].copy(), Q[:, 2].copy()
        Q[:, 0] = c * x - s * z
        Q[:, 2] = s * x + c * z
        return self.world(Q)


def _samples(V, F):
    """Vertices and face centroids with their normals: enough to mark every cell crossed."""
    VN = igl.per_vertex_normals(V, F)
    FN = igl.per_face_normals(V, F, _Z)
    return np.vstack([V, V[F].mean(axis=1)]), np.vstack([VN, FN])


def _circular_correlation(A, S):
    """g[k] = sum over bands and bins j of A[:, j] * S[:, j - k] (circular in j)."""
    spectrum = np.fft.rfft(A.astype(float), axis=1) * np.conj(np.fft.rfft(S.astype(float), axis=1))
    return np.rint(np.fft.irfft(spectrum, n=A.shape[1], axis=1).sum(axis=0)).astype(np.int64)


def _middle_of_widest_run(candidates, n):
    """The middle of the longest run of consecutive (circular) values in sorted `candidates`."""
    chosen = np.zeros(n, dtype=bool)
    chosen[candidates] = True
    if chosen.all():
        return 0
    start = int(np.flatnonzero(~chosen)[0]) + 1  # rotate so no run wraps around
    order = (np.arange(n) + start) % n
    flags = chosen[order].astype(np.int8)
    edges = np.flatnonzero(np.diff(np.r_[0, flags, 0]))
    begins, ends = edges[::2], edges[1::2]
    widest = int(np.argmax(ends - begins))
    return int(order[(begins[widest] + ends[widest] - 1) // 2])


def repair_rotate(V, F, axis: Axis, support_mask, settings=None, *, rng=None, progress=None,
                  validated=False, **options):
    """Fill what is missing of an axially symmetric object with rotated copies of its support.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the damaged object.
    F : (m, 3) int
        Its triangles.
    axis : Axis
        The generator axis.
    support_mask : (n,) bool
        Vertices of the axially symmetric region (the support); only this
        region is copied.
    settings : RotateSettings, optional
        The tuning options (default: `RotateSettings()`).
    rng : None, int or numpy.random.Generator
        Unused by the deterministic steps; accepted for a uniform interface.
    progress : callable, optional
        ``progress(fraction, message)``; may raise `Cancelled`.
    validated : bool
        (V, F) came out of `core.validate.validate_mesh`: it is not validated again.
    **options
        Fields of `RotateSettings` (``max_copies``, ``stiffness``, ...)
        replacing those of `settings`.

    Returns
    -------
    RotateRepair

    Raises
    ------
    ValueError
        Bad mesh, an axis that is not a finite `Axis`, a support mask of the
        wrong shape, an empty (or too small) support, or a bad option.
    """
    settings = resolve_settings(RotateSettings, settings, **options)
    np.random.default_rng(rng)
    t_start = time.perf_counter()
    clean = validated_mesh(V, F, validated)
    if not isinstance(axis, Axis):
        raise ValueError("axis must be an Axis (direction and point)")
    if not (np.all(np.isfinite(axis.direction)) and np.all(np.isfinite(axis.point))):
        raise ValueError("the axis must have a finite direction and point")
    support = support_on_clean(support_mask, clean.vertex_map, len(clean.V))
    coverage = _Coverage(clean.V, clean.F, axis, support)
    timings = {"setup": time.perf_counter() - t_start, "nicp": 0.0, "trim": 0.0}
    coverage_before = coverage.share()
    fills, angles, notes = _place_copies(coverage, settings, timings, progress)

    fill_V, fill_F, fill_copy = _joined(fills)
    coverage_after = coverage.share()
    notes.append(f"placed {len(fills)} copies; coverage {coverage_before:.1%} -> "
                 f"{coverage_after:.1%} of {coverage.n_active} cells")
    timings["total"] = time.perf_counter() - t_start
    report(progress, 1.0, "rotate repair done")
    return RotateRepair(
        fill_V=fill_V,
        fill_F=fill_F,
        fill_copy=fill_copy,
        repaired_V=np.vstack([clean.V, fill_V]),
        repaired_F=np.vstack([clean.F, fill_F + len(clean.V)]),
        angles=np.asarray(angles),
        coverage_before=coverage_before,
        coverage_after=coverage_after,
        timings=timings,
        notes=clean.notes + notes,
    )


class _Coverage:
    """The coverage set-up: the support, its cells and those the surface covers so far.

    Parameters
    ----------
    OV : (n, 3) float
        Cleaned vertices of the original.
    OF : (m, 3) int
        Its triangles.
    axis : Axis
    support : (n,) bool
        Vertices of the support.

    Attributes
    ----------
    grid : _CoverageGrid
    SV, SF : (k, 3) float and (l, 3) int
        The support's whole triangles as a mesh: what is copied.
    source_cells : (n_rows, n_bins) bool
        Cells the support covers.
    active : (n_rows, n_bins) bool
        Cells in the rows the support reaches: those coverage is counted in.
    covered : (n_rows, n_bins) bool
        Cells covered by the original (within the support's range) and the
        copies placed so far.
    """

    def __init__(self, OV, OF, axis, support):
        support_faces = support[OF].all(axis=1)
        if not support.any():
            raise ValueError("the support is empty: no vertex is marked as axially symmetric")
        if support_faces.sum() < 20:
            raise ValueError(
                f"the support is too small to copy: {int(support_faces.sum())} whole triangles "
                "(at least 20 are needed)"
            )
        self.OV, self.OF = OV, OF
        self.diag = bounding_box_diagonal(OV)
        self.edge = float(igl.avg_edge_length(OV, OF))
        self.SV, self.SF, _ = submesh(OV, OF, support_faces)
        self.grid = _CoverageGrid(axis, self.SV, self.edge)
        source_P, source_N = _samples(self.SV, self.SF)
        original_P, original_N = _samples(OV, OF)
        # Each sample's cells once: the range test and the occupancy both need them.
        source = self.grid.cells(source_P, source_N)
        original = self.grid.cells(original_P, original_N)
        in_range = self._in_support_range(source, original)
        self.covered = self.grid.occupancy(original_P, original_N, keep=in_range, cells=original)
        self.source_cells = self.grid.occupancy(source_P, source_N, cells=source)
        self.active = np.repeat(self.source_cells.any(axis=1)[:, None], self.grid.n_bins, axis=1)
        self.n_active = int(self.active.sum())

    def _in_support_range(self, source, original):
        """Which samples of the original lie within the support's across-band range of their row.

        `source` and `original` are `_CoverageGrid.cells` of the support's samples and
        the original's. The original counts as covering a cell only there: a handle
        elsewhere does not.
        """
        grid = self.grid
        row_s, _, _, across_s = source
        low = np.full(grid.n_rows, np.inf)
        high = np.full(grid.n_rows, -np.inf)
        np.minimum.at(low, row_s[row_s >= 0], across_s[row_s >= 0])
        np.maximum.at(high, row_s[row_s >= 0], across_s[row_s >= 0])
        row_o, _, _, across_o = original
        margin = 2 * self.edge
        safe_row = np.maximum(row_o, 0)
        return (row_o >= 0) & (across_o >= low[safe_row] - margin) & (
            across_o <= high[safe_row] + margin)

    def share(self):
        """Covered share of the active cells."""
        return float((self.covered & self.active).sum() / self.n_active)

    def choose_rotation(self, used_shifts, min_gain):
        """The bin shift whose copy covers the most missing cells, or None if too few.

        Among the (nearly) best rotations, those overlapping the existing
        surface most (the blend has something to hold on to), and of these
        the middle of the widest run: it leaves room on both sides.
        """
        gain = _circular_correlation(self.active & ~self.covered, self.source_cells)
        gain[sorted(used_shifts)] = 0
        best = int(gain.max())
        if best <= max(0, min_gain * self.n_active):
            return None
        overlap_cells = _circular_correlation(self.covered & self.active, self.source_cells)
        candidates = np.flatnonzero(gain >= 0.98 * best)
        held = overlap_cells[candidates]
        candidates = candidates[held >= 0.98 * held.max()]
        return _middle_of_widest_run(candidates, self.grid.n_bins)

    def cut_copy(self, angle, overlap):
        """The part of the support rotated by `angle` that lands in missing cells, plus a margin.

        `overlap` is the margin in degrees on each side. Returns (CV, CF).
        """
        grid = self.grid
        CV = grid.rotate(self.SV, angle)
        row_c, bin_c, _, _ = grid.cells(CV[self.SF].mean(axis=1),
                                        igl.per_face_normals(CV, self.SF, _Z))
        margin_bins = max(1, int(np.ceil(overlap / 360.0 * grid.n_bins)))
        wanted = grid.dilate(self.active & ~self.covered, margin_bins, 1)
        keep = (row_c >= 0) & wanted[np.maximum(row_c, 0), bin_c]
        return drop_small_parts(CV, self.SF, keep, min_faces=10)

    def growth(self, FV, FF):
        """Active cells the fill (FV, FF) would newly cover, and the coverage grown by it."""
        grown = self.covered | self.grid.occupancy(*_samples(FV, FF))
        return int((grown & self.active).sum() - (self.covered & self.active).sum()), grown


def _place_copies(coverage, settings, timings, progress):
    """Place copies while coverage grows: the fills (FV, FF), their angles (deg) and notes."""
    max_copies = int(settings.max_copies)
    fills, angles, notes = [], [], []
    used_shifts = {0}
    target_V, target_F = coverage.OV, coverage.OF
    # The copies share no vertex with the original nor with each other, so the grown
    # target's surface ends are those of its parts side by side: each found once.
    target_ends = (target_surface_ends(target_V, target_F, settings.crease_angle)
                   if settings.blend else None)
    for copy_index in range(max_copies):
        step_progress = sub_progress(progress, copy_index / max_copies,
                                     (copy_index + 1) / max_copies)
        report(step_progress, 0.0, f"rotate repair: choosing copy {copy_index + 1}")
        shift = coverage.choose_rotation(used_shifts, settings.min_gain)
        if shift is None:
            break
        used_shifts.add(shift)
        angle = 2 * np.pi * shift / coverage.grid.n_bins
        where = f"the copy at {np.degrees(angle):.1f} deg"
        CV, CF = coverage.cut_copy(angle, settings.overlap)
        if len(CV) < MIN_VERTICES or len(CF) < MIN_FACES:
            notes.append(f"stopped: {where} adds too little")
            break

        t = time.perf_counter()
        registration = None
        if settings.blend:
            CV, registration = _blended(CV, CF, target_V, target_F, target_ends, coverage.diag,
                                        settings, sub_progress(step_progress, 0.1, 0.9))
        timings["nicp"] += time.perf_counter() - t
        t = time.perf_counter()
        FV, FF = _trimmed(CV, CF, target_V, target_F, settings.trim_distance * coverage.diag,
                          registration)
        timings["trim"] += time.perf_counter() - t
        if len(FF) == 0:
            notes.append(f"stopped: {where} duplicated existing surface only")
            break

        growth, grown = coverage.growth(FV, FF)
        if growth <= 0:
            notes.append(f"stopped: {where} did not grow coverage")
            break
        coverage.covered = grown
        fills.append((FV, FF))
        angles.append(float(np.degrees(angle)))
        target_V = np.vstack([target_V, FV])
        target_F = np.vstack([target_F, FF + (len(target_V) - len(FV))])
        if target_ends is not None:
            target_ends = np.vstack([target_ends,
                                     target_surface_ends(FV, FF, settings.crease_angle)])
        report(step_progress, 1.0, f"rotate repair: placed copy {copy_index + 1} "
               f"at {angles[-1]:.1f} deg")
        if growth < settings.min_gain * coverage.n_active:
            notes.append("stopped: coverage grows too little")
            break
    return fills, angles, notes


def _blended(CV, CF, target_V, target_F, target_ends, diag, settings, progress):
    """The copy's vertices blended onto the existing surface by non-rigid ICP, and the ICP.

    The copy and the target are built from the validated original (rigid
    copies, sub-meshes and earlier blends), so they are not validated again;
    `target_ends` are the target's `core.nicp.target_surface_ends`.
    """
    target_diag = bounding_box_diagonal(target_V)
    registration = NonRigidICP(CV, CF, target_V, target_F, validated=True,
                               max_distance=settings.max_distance * diag / target_diag,
                               max_normal_angle=settings.normal_angle,
                               crease_angle=settings.crease_angle, target_ends=target_ends,
                               outlier_factor=settings.outlier_factor)
    return registration.run(stiffness=settings.stiffness, progress=progress), registration


def _trimmed(CV, CF, target_V, target_F, trim_distance, registration=None):
    """The copy without what doubles existing surface, and without crumbs.

    A copy face doubles the surface when its centroid lies within
    `trim_distance` of the interior of the existing surface (not of its
    break), facing the same way. The target's trees, normals and boundary
    come from `registration` (a `NonRigidICP` onto the same target) when
    given: built once per copy, not twice.
    """
    centroids = CV[CF].mean(axis=1)
    if registration is not None and registration.target_boundary is not None:
        # A centroid is no nearer the target than a corner's distance bound minus
        # its way to that corner: those surely beyond the trim distance are not looked up.
        gap = np.sqrt(((CV[CF] - centroids[:, None]) ** 2).sum(axis=2))
        lower = (registration.distance_bounds[CF] - gap).max(axis=1)
        sqrD, face, closest = registration.target_closest(
            centroids, skip=lower > trim_distance * (1 + 1e-6))
        target_normals, boundary = registration.target_normals, registration.target_boundary
    else:
        tree = igl.AABB()
        tree.init(target_V, target_F)
        sqrD, face, closest = tree.squared_distance(target_V, target_F, centroids)
        target_normals = igl.per_face_normals(target_V, target_F, _Z)
        boundary = boundary_edge_faces(target_F, len(target_V))
    copy_normals = igl.per_face_normals(CV, CF, _Z)
    same_way = np.einsum("ij,ij->i", copy_normals, target_normals[face]) > 0.5
    on_break = closest_on_boundary(target_V, target_F, boundary, face, closest)
    duplicate = (np.sqrt(sqrD) < trim_distance) & same_way & ~on_break
    return drop_small_parts(CV, CF, ~duplicate, min_faces=10)


def _joined(fills):
    """The fills [(FV, FF), ...] as one mesh, and which fill each triangle came from."""
    if not fills:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64)
    offsets = np.cumsum([0] + [len(fv) for fv, _ in fills])
    fill_V = np.vstack([fv for fv, _ in fills])
    fill_F = np.vstack([ff + offsets[i] for i, (_, ff) in enumerate(fills)])
    fill_copy = np.concatenate([np.full(len(ff), i) for i, (_, ff) in enumerate(fills)])
    return fill_V, fill_F, fill_copy
