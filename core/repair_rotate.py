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
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import igl
import numpy as np

from .axis import Axis, frame_from_axis
from .nicp import DEFAULT_STIFFNESS, NonRigidICP, boundary_edge_faces, closest_on_boundary
from .progress import report, sub_progress
from .validate import MIN_FACES, MIN_VERTICES, validate_mesh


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

    def occupancy(self, P, N, keep=None):
        """(n_rows, n_bins) bool: cells the samples cover (`keep` (k,) bool selects)."""
        grid = np.zeros((self.n_rows, self.n_bins), dtype=bool)
        row, angular, spread, _ = self.cells(P, N)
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
    FN = igl.per_face_normals(V, F, np.array([0.0, 0.0, 1.0]))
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


def _submesh(V, F, keep_faces):
    """The faces `keep_faces` of (V, F) with their vertices only."""
    F = F[keep_faces]
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    index = np.cumsum(used) - 1
    return V[used], index[F]


def _drop_crumbs(V, F, min_faces):
    """Remove connected parts with fewer than `min_faces` triangles."""
    if len(F) == 0:
        return V, F
    _, component = igl.facet_components(F)
    size = np.bincount(component)
    return _submesh(V, F, size[component] >= min_faces)


def repair_rotate(
    V,
    F,
    axis: Axis,
    support_mask,
    *,
    max_copies=12,
    min_gain=0.005,
    overlap=10.0,
    max_distance=0.01,
    trim_distance=0.01,
    stiffness=DEFAULT_STIFFNESS,
    blend=True,
    rng=None,
    progress=None,
):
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
    max_copies : int
        Most copies to place.
    min_gain : float
        Stop once the best rotation would cover less than this share of the
        cells.
    overlap : float
        Degrees by which a copy reaches over the existing surface on each
        side, giving the non-rigid blend correspondences.
    max_distance : float
        Non-rigid ICP ignores correspondences farther than this fraction of
        the object's diagonal (1 % in the paper).
    trim_distance : float
        Copy faces closer than this fraction of the diagonal to the interior
        of existing surface, facing the same way, are removed.
    stiffness : sequence of float
        Stiffness schedule of the non-rigid ICP (see `core.nicp`).
    blend : bool
        Blend each copy by non-rigid ICP; False places rigid copies.
    rng : None, int or numpy.random.Generator
        Unused by the deterministic steps; accepted for a uniform interface.
    progress : callable, optional
        ``progress(fraction, message)``; may raise `Cancelled`.

    Returns
    -------
    RotateRepair

    Raises
    ------
    ValueError
        Bad mesh, an axis that is not a finite `Axis`, a support mask of the
        wrong shape, or an empty (or too small) support.
    """
    np.random.default_rng(rng)
    t_start = time.perf_counter()
    clean = validate_mesh(V, F)
    if not isinstance(axis, Axis):
        raise ValueError("axis must be an Axis (direction and point)")
    if not (np.all(np.isfinite(axis.direction)) and np.all(np.isfinite(axis.point))):
        raise ValueError("the axis must have a finite direction and point")
    support_mask = np.asarray(support_mask)
    if support_mask.shape != (len(clean.vertex_map),):
        raise ValueError(
            f"support_mask must have one entry per vertex, shape ({len(clean.vertex_map)},); "
            f"got {support_mask.shape}"
        )
    if support_mask.dtype != bool:
        if not np.all(np.isin(support_mask, (0, 1))):
            raise ValueError("support_mask must be boolean (or 0/1)")
        support_mask = support_mask.astype(bool)
    if int(max_copies) < 0:
        raise ValueError("max_copies must be >= 0")
    for name, value in [("overlap", overlap), ("max_distance", max_distance),
                        ("trim_distance", trim_distance), ("min_gain", min_gain)]:
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a non-negative number; got {value}")

    OV, OF = clean.V, clean.F
    support = np.zeros(len(OV), dtype=bool)
    kept = clean.vertex_map >= 0
    support[clean.vertex_map[kept & support_mask]] = True
    support_faces = support[OF].all(axis=1)
    if not support.any():
        raise ValueError("the support is empty: no vertex is marked as axially symmetric")
    if support_faces.sum() < 20:
        raise ValueError(
            f"the support is too small to copy: {int(support_faces.sum())} whole triangles "
            "(at least 20 are needed)"
        )
    notes = []
    diag = float(np.linalg.norm(OV.max(axis=0) - OV.min(axis=0)))
    edge = float(igl.avg_edge_length(OV, OF))
    SV, SF = _submesh(OV, OF, support_faces)

    grid = _CoverageGrid(axis, SV, edge)
    n_bins = grid.n_bins

    # The original counts as covering a cell where it lies within the
    # support's across-band range for that row (a handle elsewhere does not).
    source_P, source_N = _samples(SV, SF)
    row_s, _, _, across_s = grid.cells(source_P, source_N)
    low = np.full(grid.n_rows, np.inf)
    high = np.full(grid.n_rows, -np.inf)
    np.minimum.at(low, row_s[row_s >= 0], across_s[row_s >= 0])
    np.maximum.at(high, row_s[row_s >= 0], across_s[row_s >= 0])
    original_P, original_N = _samples(OV, OF)
    row_o, _, _, across_o = grid.cells(original_P, original_N)
    margin = 2 * edge
    safe_row = np.maximum(row_o, 0)
    in_range = (row_o >= 0) & (across_o >= low[safe_row] - margin) & (
        across_o <= high[safe_row] + margin)
    covered = grid.occupancy(original_P, original_N, keep=in_range)
    source_cells = grid.occupancy(source_P, source_N)
    active = np.repeat(source_cells.any(axis=1)[:, None], n_bins, axis=1)
    n_active = int(active.sum())
    coverage_before = float((covered & active).sum() / n_active)
    timings = {"setup": time.perf_counter() - t_start, "nicp": 0.0, "trim": 0.0}

    margin_bins = max(1, int(np.ceil(overlap / 360.0 * n_bins)))
    fills = []
    angles = []
    used_shifts = {0}
    target_V, target_F = OV, OF
    for copy_index in range(int(max_copies)):
        step_progress = sub_progress(progress, copy_index / max_copies,
                                     (copy_index + 1) / max_copies)
        report(step_progress, 0.0, f"rotate repair: choosing copy {copy_index + 1}")
        missing = active & ~covered
        gain = _circular_correlation(missing, source_cells)
        gain[sorted(used_shifts)] = 0
        best = int(gain.max())
        if best <= max(0, min_gain * n_active):
            break
        # Among the (nearly) best rotations, those overlapping most, and of
        # these the middle of the widest run: it leaves room on both sides.
        overlap_cells = _circular_correlation(covered & active, source_cells)
        candidates = np.flatnonzero(gain >= 0.98 * best)
        held = overlap_cells[candidates]
        candidates = candidates[held >= 0.98 * held.max()]
        shift = _middle_of_widest_run(candidates, n_bins)
        used_shifts.add(shift)
        angle = 2 * np.pi * shift / n_bins

        # The part of the rotated copy that lands in missing cells, plus a margin.
        CV = grid.rotate(SV, angle)
        row_c, bin_c, _, _ = grid.cells(CV[SF].mean(axis=1),
                                        igl.per_face_normals(CV, SF, np.array([0.0, 0.0, 1.0])))
        wanted = grid.dilate(missing, margin_bins, 1)
        keep = (row_c >= 0) & wanted[np.maximum(row_c, 0), bin_c]
        CV, CF = _drop_crumbs(*_submesh(CV, SF, keep), min_faces=10)
        if len(CV) < MIN_VERTICES or len(CF) < MIN_FACES:
            notes.append(f"stopped: the copy at {np.degrees(angle):.1f} deg adds too little")
            break

        t = time.perf_counter()
        target_diag = float(np.linalg.norm(target_V.max(axis=0) - target_V.min(axis=0)))
        if blend:
            registration = NonRigidICP(CV, CF, target_V, target_F,
                                       max_distance=max_distance * diag / target_diag)
            CV = registration.run(stiffness=stiffness, progress=sub_progress(step_progress, 0.1,
                                                                               0.9))
        timings["nicp"] += time.perf_counter() - t

        # Trim what doubles existing surface: faces that project onto the
        # interior of the existing surface, close and facing the same way.
        t = time.perf_counter()
        tree = igl.AABB()
        tree.init(target_V, target_F)
        centroids = CV[CF].mean(axis=1)
        sqrD, face, closest = tree.squared_distance(target_V, target_F, centroids)
        copy_normals = igl.per_face_normals(CV, CF, np.array([0.0, 0.0, 1.0]))
        target_normals = igl.per_face_normals(target_V, target_F, np.array([0.0, 0.0, 1.0]))
        same_way = np.einsum("ij,ij->i", copy_normals, target_normals[face]) > 0.5
        on_break = closest_on_boundary(target_V, target_F,
                                       boundary_edge_faces(target_F, len(target_V)), face, closest)
        duplicate = (np.sqrt(sqrD) < trim_distance * diag) & same_way & ~on_break
        FV, FF = _drop_crumbs(*_submesh(CV, CF, ~duplicate), min_faces=10)
        timings["trim"] += time.perf_counter() - t
        if len(FF) == 0:
            notes.append(f"stopped: the copy at {np.degrees(angle):.1f} deg duplicated "
                         "existing surface only")
            break

        grown = covered | grid.occupancy(*_samples(FV, FF))
        growth = int((grown & active).sum() - (covered & active).sum())
        if growth <= 0:
            notes.append(f"stopped: the copy at {np.degrees(angle):.1f} deg did not grow coverage")
            break
        covered = grown
        fills.append((FV, FF))
        angles.append(float(np.degrees(angle)))
        target_V = np.vstack([target_V, FV])
        target_F = np.vstack([target_F, FF + (len(target_V) - len(FV))])
        report(step_progress, 1.0, f"rotate repair: placed copy {copy_index + 1} "
               f"at {angles[-1]:.1f} deg")
        if growth < min_gain * n_active:
            notes.append("stopped: coverage grows too little")
            break

    offsets = np.cumsum([0] + [len(fv) for fv, _ in fills])
    fill_V = np.vstack([fv for fv, _ in fills]) if fills else np.zeros((0, 3))
    fill_F = (np.vstack([ff + offsets[i] for i, (_, ff) in enumerate(fills)])
              if fills else np.zeros((0, 3), dtype=np.int64))
    fill_copy = (np.concatenate([np.full(len(ff), i) for i, (_, ff) in enumerate(fills)])
                 if fills else np.zeros(0, dtype=np.int64))
    coverage_after = float((covered & active).sum() / n_active)
    notes.append(f"placed {len(fills)} copies; coverage {coverage_before:.1%} -> "
                 f"{coverage_after:.1%} of {n_active} cells")
    timings["total"] = time.perf_counter() - t_start
    report(progress, 1.0, "rotate repair done")
    return RotateRepair(
        fill_V=fill_V,
        fill_F=fill_F,
        fill_copy=fill_copy,
        repaired_V=np.vstack([OV, fill_V]),
        repaired_F=np.vstack([OF, fill_F + len(OV)]),
        angles=np.asarray(angles),
        coverage_before=coverage_before,
        coverage_after=coverage_after,
        timings=timings,
        notes=clean.notes + notes,
    )
