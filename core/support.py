"""The symmetric support: which part of a mesh a detected axis explains (paper, section 3.3).

Every vertex p defines an implicit circle about the axis (its height h and
radius r). The paper counts the mesh points within lambda of that circle.
In the axis frame that is a disc query in the (radius, height) half-plane;
we bin the half-plane at lambda / 2 and count with a disc filter, which is
exact up to the binning and linear in the number of vertices.

Counts depend on the sampling density and on how much of the vessel
survives, so the default measure is the circle's *angular coverage*: the
fraction of the 360 degrees at which the mesh passes within lambda of the
circle. A handle covers a few degrees of its circle, a wall covers as much
as the break left at its height. Coverage is therefore compared with the
best coverage at the same height (within lambda), floored at half the
mesh-wide reference (the area-weighted 90th percentile) so that a handle
rising above the rim is not its own yardstick; a quarter of a pot still
scores 1 on its body. Values are clipped to [0, 1]; the mask is
`values >= threshold` (default 0.5).

Wall that survives at a height over less than half the circle (a shoulder
that three chunks left at a sixth of it) scores under the threshold there,
so a repair would never copy it and the wall lost beside it stayed open. The
support a repair is given (`extended`, the default) also holds such wall
where it is seen over an eighth of the circle: its coverage against a
floor of a quarter of the reference (`WALL_FLOOR`; at a fifth a handle on a
quarter of a pot began to count), farther than `WALL_BORDER_REACH` lambdas
from where the surface ends (its border, or a crease onto a break face) and
in connected patches of at least `MIN_WALL_PATCH` of the mesh's area: a few
vertices along a break's edge, added to a section part's end, turned the
profile's bridge across a lost band outward. The axis refinement of
`core.detect` weighs the support without it: a floor of a fifth there too
made the axes of real pieces cut to a quarter less precise.

The paper's count is normalised by the mesh-wide reference alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage as ndi
from scipy.sparse import coo_matrix, csgraph
from scipy.spatial import cKDTree

from .axis import Axis, frame_from_axis
from .frame import UnitFrame
from .meshutil import (
    boundary_or_crease_edge_faces,
    edge_samples,
    vertex_areas,
    weighted_percentile,
)
from .validate import mesh_scale, validate_points

ANGULAR_BINS = 72
# Meshes up to this many vertices get extra samples at their face centres; on
# denser ones the vertices alone are far closer than an angular bin.
FACE_SAMPLES_BELOW = 200_000
REFERENCE_PERCENTILE = 90
# The extended support (see the module's notes): wall scored against this share of the
# reference coverage, farther than this many lambdas from where the surface ends, in
# connected patches of at least this share of the area.
WALL_FLOOR = 0.25
WALL_BORDER_REACH = 2.0
MIN_WALL_PATCH = 0.002
# A closed scan's surface turns onto its break faces at creases of more than this many
# degrees (`core.fill_check.BREAK_CREASE_ANGLE`).
WALL_CREASE_ANGLE = 60.0


@dataclass
class SupportResult:
    """Per-vertex symmetric support for one axis.

    Attributes
    ----------
    values : (n,) float
        Support in [0, 1].
    mask : (n,) bool
        `values >= threshold`.
    threshold : float
    coverage : (n,) float
        Raw angular coverage of each vertex' circle (fraction of 360 degrees),
        or the raw neighbour count for the paper's measure.
    reference : float
        The mesh-wide reference coverage (or count).
    fraction : float
        Area fraction of the mesh inside the mask.
    wall : (n,) bool
        The vertices the extended support adds (none when it is not extended).
    """

    values: np.ndarray
    mask: np.ndarray
    threshold: float
    coverage: np.ndarray
    reference: float
    fraction: float
    wall: np.ndarray


class SymmetricSupport:
    """Support of many candidate axes on one mesh (set up once, query per axis).

    Parameters
    ----------
    V : (n, 3) float
        Vertices.
    F : (m, 3) int, optional
        Faces; used for area weights and extra samples at face centres.
        Without faces every vertex weighs the same.
    lam : float
        Band half-width as a fraction of the bounding-box diagonal (paper: 1 %).
    measure : {"coverage", "count"}
        Angular coverage (default) or the paper's neighbour count.
    threshold : float
        Support at or above which a vertex is in the mask.

    The grid is built in the mesh's unit frame (`core.frame.UnitFrame`), so
    far-off or tiny coordinates bin exactly as the same mesh at the origin.
    """

    def __init__(self, V, F=None, *, lam=0.01, measure="coverage", threshold=0.5):
        if measure not in ("coverage", "count"):
            raise ValueError(f"unknown support measure {measure!r} (use 'coverage' or 'count')")
        if not 0 < lam < 1:
            raise ValueError("lam is a fraction of the diagonal and must lie in (0, 1)")
        self.F = None if F is None else np.asarray(F, dtype=np.int64)
        self.frame = UnitFrame(validate_points(V), self.F)
        self.V = self.frame.to_unit(V)
        self.diag, self.edge = mesh_scale(self.V, self.F)
        self.lam = lam * self.diag
        self.measure = measure
        self.threshold = float(threshold)
        self._last = None
        self._ends, self._ends_found = None, False
        n = len(self.V)
        if self.F is None:
            self.weights = np.ones(n)
            self.samples = self.V
            self.edge = self.lam
        else:
            self.weights = vertex_areas(self.V, self.F)
            self.samples = self.V
            if n <= FACE_SAMPLES_BELOW:
                # Face centres fill the angular gaps between vertices of coarse meshes.
                centres = sum(self.V[self.F[:, k]] for k in range(3)) / 3
                self.samples = np.concatenate([self.V, centres])

    def __call__(self, axis: Axis, extended=True) -> SupportResult:
        """Support of `axis` (in the input's coordinates).

        `extended` adds the wall seen over less than half the circle at its
        height (see the module's notes; only with faces and the coverage
        measure). The coverage of the last axis is kept, so asking for the
        other kind of support of it makes no new pass over the mesh.
        """
        key = (*np.asarray(axis.direction, dtype=float), *np.asarray(axis.point, dtype=float))
        if self._last is None or self._last[0] != key:
            self._last = (key, *self._coverage(axis))
        _, raw, best, reference = self._last
        n, w = len(self.V), self.weights
        yardstick = np.full(n, reference) if best is None else np.maximum(best, 0.5 * reference)
        values = _scored(raw, yardstick)
        mask = values >= self.threshold
        wall = np.zeros(n, dtype=bool)
        if extended and self.F is not None and best is not None:
            wall_values = _scored(raw, np.maximum(best, WALL_FLOOR * reference))
            candidates = np.flatnonzero(~mask & (wall_values >= self.threshold))
            if len(candidates):
                candidates = candidates[~self._near_ends(self.V[candidates])]
            wall[candidates] = True
            if len(candidates):
                wall = self._patches(wall, MIN_WALL_PATCH)
            values = np.where(wall, wall_values, values)
            mask = mask | wall
        fraction = float(w[mask].sum() / w.sum())
        return SupportResult(values, mask, self.threshold, raw, reference, fraction, wall)

    def _coverage(self, axis):
        """Raw coverage (or count) (n,), the best coverage at each height (None for the
        count) and the mesh-wide reference, for `axis` in the input's coordinates."""
        axis = self.frame.axis_to_unit(axis)
        R = frame_from_axis(axis)
        local = (self.samples - axis.point) @ R.T
        h = local[:, 1]
        r = np.hypot(local[:, 0], local[:, 2])
        n = len(self.V)
        cell = self.lam / 2
        # Radii from the smallest one: an axis far from a small sherd keeps the grid small.
        r0 = r.min()
        ri = np.floor((r - r0) / cell).astype(np.int64)
        hi = np.floor((h - h.min()) / cell).astype(np.int64)
        shape = (ri.max() + 1, hi.max() + 1)
        disc = _disc(2)
        best = None
        if self.measure == "count":
            counts = np.zeros(shape)
            np.add.at(counts, (ri[:n], hi[:n]), 1.0)
            raw = ndi.convolve(counts, disc.astype(float), mode="constant")[ri[:n], hi[:n]]
        else:
            theta = np.arctan2(local[:, 2], local[:, 0])
            ti = np.floor((theta + np.pi) / (2 * np.pi) * ANGULAR_BINS).astype(np.int64)
            ti = np.minimum(ti, ANGULAR_BINS - 1)
            occupied = np.zeros((*shape, ANGULAR_BINS), dtype=bool)
            occupied[ri, hi, ti] = True
            occupied = ndi.maximum_filter(occupied, footprint=disc[:, :, None], mode="constant")
            occupied = _close_angular_gaps(occupied, r0, cell, self.edge)
            grid = occupied.mean(axis=2)
            raw = grid[ri[:n], hi[:n]]
            best = ndi.maximum_filter1d(grid.max(axis=0), size=5, mode="nearest")[hi[:n]]
        return raw, best, weighted_percentile(raw, self.weights, REFERENCE_PERCENTILE)

    def _near_ends(self, points):
        """(k,) bool: which `points` (k, 3) (unit frame) lie within `WALL_BORDER_REACH`
        lambdas of where the surface ends (border, non-manifold or creased edges)."""
        if not self._ends_found:
            # Found once: points along those edges at most half the reach apart, so that a
            # point within the reach of an edge is within 1.25 times it of one of them.
            ends = self.F[:, [[1, 2], [2, 0], [0, 1]]][
                boundary_or_crease_edge_faces(self.V, self.F, WALL_CREASE_ANGLE)]
            samples = edge_samples(self.V[ends[:, 0]], self.V[ends[:, 1]],
                                   0.5 * WALL_BORDER_REACH * self.lam)
            self._ends = cKDTree(samples) if len(samples) else None
            self._ends_found = True
        if self._ends is None:
            return np.zeros(len(points), dtype=bool)
        near, _ = self._ends.query(points, distance_upper_bound=WALL_BORDER_REACH * self.lam)
        return np.isfinite(near)

    def _patches(self, selected, min_share):
        """The `selected` (n,) vertices in connected patches of at least `min_share` of the area."""
        edges = self.F[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
        edges = edges[selected[edges].all(axis=1)]
        n = len(self.V)
        graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
        _, patch = csgraph.connected_components(graph, directed=False)
        area = np.bincount(patch, weights=self.weights * selected)
        return selected & (area[patch] >= min_share * self.weights.sum())


def symmetric_support(V, axis, *, lam=0.01, F=None, measure="coverage", threshold=0.5):
    """Support of one axis on a mesh: see `SymmetricSupport` for the parameters.

    Returns
    -------
    SupportResult
    """
    return SymmetricSupport(V, F, lam=lam, measure=measure, threshold=threshold)(axis)


def _scored(coverage, scale):
    """Coverage (n,) against its yardstick (n,), clipped to [0, 1] (0 where there is none)."""
    return np.clip(coverage / np.where(scale > 0, scale, 1.0), 0, 1) * (scale > 0)


def _disc(radius):
    i = np.arange(-radius, radius + 1)
    return (i[:, None] ** 2 + i[None, :] ** 2) <= radius * radius + radius


def _close_angular_gaps(occupied, r0, cell, edge):
    """Fill angular gaps narrower than the sample spacing, per radius row.

    Near the axis an angular bin is shorter than the distance between
    samples, so an intact ring would look patchy without this.
    """
    n_r = occupied.shape[0]
    radius = r0 + (np.arange(n_r) + 0.5) * cell
    arc = radius * 2 * np.pi / ANGULAR_BINS
    width = np.minimum(np.ceil(edge / np.maximum(arc, 1e-300)).astype(int), ANGULAR_BINS)
    out = occupied.copy()
    for w in np.unique(width[width > 1]):
        rows = width == w
        out[rows] = ndi.maximum_filter1d(occupied[rows], size=int(w) + 1, axis=2, mode="wrap")
    return out


