"""The generating profile of a vessel: its wall cross-section in the (radius, height) half-plane.

Every point of a surface of revolution maps to one point of its profile
curve when written as (radius about the axis, height along it), whatever its
angle. The supporting surface of a broken or partial vessel therefore traces
the whole profile as long as each height is present at *some* angle. The
extraction works on an occupancy image of those (r, h) samples:

1. area-uniform samples of the supporting faces, so that an irregular
   triangulation does not bias the result;
2. outlier rejection by angular coverage: a (r, h) cell that only a narrow
   range of angles reaches (a handle, a bump, a stray fragment) is not part
   of the revolved body;
3. the wall thickness from pairs of facing walls along the surface normal;
4. a binary image of the samples mirrored across the axis, closed with a
   disc of about the wall thickness (fills the wall between outer and inner
   surface and bridges an open end) and hole-filled; the largest component
   is the section; a stretch thinner than 0.6 wall thicknesses (a wall seen
   from one side only) is given the wall thickness behind its samples (that
   measured nearest to it where that differs clearly from the median, up to
   twice it), and
   separate parts are joined by walls
   across the gaps, except across what lines of sight between two surfaces
   show as air (the hollow of a foot ring); a base
   that stops short of the axis (its centre broken away) is continued
   horizontally to the axis, where its lowest rows cross a floor rather
   than the cut end of a wall;
5. its boundary traced as a pixel polygon, smoothed, each vertex moved onto
   a line fitted to the nearby samples (sub-pixel accuracy), simplified.

Where the support is missing (a pot cut below the rim or above the base),
the section is closed across the break by the closing of step 4: the profile
ends where the evidence ends, with a flat face across the wall; no rim or
base is invented. `complete_base=True` infers a base under a section that
does not reach the axis at the bottom: the lowest wall continued down its own
curve and closed by a floor of the estimated wall thickness.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import interpolate, ndimage
from scipy.spatial import Delaunay, QhullError, cKDTree

from .axis import Axis, frame_from_axis
from .meshutil import ragged_ranges, values_on_clean
from .validate import mesh_scale, validated_mesh

ANGLE_BINS = 48
AXIS_GAP = 0.5  # the base is extended to the axis across at most this share of the radius
# A wall interpolated across a gap longer than this share of the diagonal is a guess.
MAX_BRIDGE = 0.3
# A base inferred below the lowest surviving wall lies at most this share of the
# surviving height further down.
BASE_DEPTH = 0.15
# A bridge between section parts more than this share of which the surviving surface
# shows as air (lines of sight between two surfaces cross it) joins nothing: the part
# is dropped. A bridge less empty is made without its empty pixels.
MAX_EMPTY_BRIDGE = 2.0 / 3.0
# A wall thickness measured near a stretch seen from one side that differs from the
# median by at most this share is within the measurements' scatter: the median is kept.
LOCAL_THICKNESS_SCATTER = 0.15
# One over this many times the median is not a wall's: its two sides belong to different
# walls (a lip sherd facing the body across the air), and the median is kept.
MAX_LOCAL_THICKNESS = 2.0


@dataclass
class Profile:
    """A closed generating profile in the (radius, height) half-plane of an axis.

    Attributes
    ----------
    polygon : (k, 2) float
        Vertices (r, h) of the wall cross-section, counter-clockwise (the
        section lies to the left of each edge), first vertex not repeated.
        `r >= 0`; vertices with `r == 0` lie on the axis (the base centre).
        Heights are measured along `axis.direction` from `axis.point`.
    height_range : (2,) float
        Lowest and highest height of the section.
    wall_thickness : float
        Median distance between facing walls (outer/inner wall, base).
    has_base : bool
        The section reaches the axis in its lower half: the vessel is closed
        at the bottom.
    has_rim : bool
        The section does not reach the axis in its upper half: the vessel is
        open at the top.
    spacing : float
        Mean edge length of the source mesh; the resolution for revolving.
    pixel : float
        Pixel size of the occupancy image the profile was traced on.
    angular_coverage : float
        Median share of angles around the axis at which the support was
        seen, over the profile (1 for an intact vessel, 0.5 for a half).
    guessed_heights : (g, 2) float
        Height ranges where the section was bridged across a gap too long
        to interpolate with confidence (see `MAX_BRIDGE`); a repair leaves
        them open.
    notes : list of str
        What was done, in words.
    """

    polygon: np.ndarray
    height_range: np.ndarray
    wall_thickness: float
    has_base: bool
    has_rim: bool
    spacing: float
    pixel: float
    angular_coverage: float
    guessed_heights: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    notes: list = field(default_factory=list)

    @property
    def area(self):
        """Area of the section (shoelace formula)."""
        r, h = self.polygon[:, 0], self.polygon[:, 1]
        return 0.5 * float(np.sum(r * np.roll(h, -1) - np.roll(r, -1) * h))

    def volume(self):
        """Volume of the solid of revolution (Pappus: area times centroid path)."""
        r, h = self.polygon[:, 0], self.polygon[:, 1]
        r1, h1 = np.roll(r, -1), np.roll(h, -1)
        cross = r * h1 - r1 * h
        # Integral of r over the section, times 2 pi.
        return float(np.pi * np.sum((r + r1) * cross) / 3.0)

    def to_dict(self):
        return {
            "polygon": self.polygon.tolist(),
            "height_range": [float(x) for x in self.height_range],
            "wall_thickness": self.wall_thickness,
            "has_base": self.has_base,
            "has_rim": self.has_rim,
            "spacing": self.spacing,
            "pixel": self.pixel,
            "angular_coverage": self.angular_coverage,
            "guessed_heights": np.asarray(self.guessed_heights).tolist(),
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class SectionGrid:
    """The raster a section is drawn on: row = height, column = radius.

    The image of the samples is mirrored across the axis (so that closing
    fills across it): its columns ``axis_column + c`` and
    ``axis_column - 1 - c`` both hold radius column ``c``; the right half
    (from `axis_column` on) is the section itself.

    Attributes
    ----------
    pixel : float
        Pixel size.
    axis_column : int
        Column of the mirrored image where the axis lies (r = 0 is a pixel edge).
    h0 : float
        Height of the bottom edge of row 0.
    """

    pixel: float
    axis_column: int
    h0: float

    def row(self, h):
        """Row index of heights `h` (k,)."""
        return np.floor((h - self.h0) / self.pixel).astype(np.int64)

    def column(self, r):
        """Radius column (right half, from 0) of radii `r` (k,)."""
        return np.floor(r / self.pixel).astype(np.int64)

    def height(self, row):
        """Height of the bottom edge of `row`."""
        return self.h0 + row * self.pixel

    def to_half_plane(self, corners):
        """(r, h) (k, 2) of pixel corners (k, 2) given as (column, row) of the right half."""
        return np.stack([corners[:, 0] * self.pixel, self.height(corners[:, 1])], axis=1)

    def lowered(self, rows):
        """The same grid with `rows` rows added below row 0."""
        return SectionGrid(self.pixel, self.axis_column, self.h0 - rows * self.pixel)


def sample_surface(V, F, n, rng):
    """Area-uniform random points on a triangle mesh.

    Returns
    -------
    P : (n, 3) float
        Points.
    N : (n, 3) float
        Unit normal of the face each point lies on.
    """
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    cross = np.cross(B - A, C - A)
    area = np.linalg.norm(cross, axis=1)
    face = rng.choice(len(F), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    P = A[face] + u[:, None] * (B[face] - A[face]) + v[:, None] * (C[face] - A[face])
    N = cross[face] / area[face, None]
    return P, N


def to_half_plane(P, N, axis: Axis):
    """Radius, height, angle and the in-plane unit normal (n_r, n_h) of points with normals."""
    R = frame_from_axis(axis)
    Q = (P - axis.point) @ R.T
    NQ = N @ R.T
    r = np.hypot(Q[:, 0], Q[:, 2])
    theta = np.arctan2(Q[:, 2], Q[:, 0])
    n_r = NQ[:, 0] * np.cos(theta) + NQ[:, 2] * np.sin(theta)
    n2 = np.stack([n_r, NQ[:, 1]], axis=1)
    return r, Q[:, 1], theta, n2


def coverage_filter(r, h, theta, cell):
    """Keep samples whose (r, h) cell is seen over a broad range of angles.

    A cell is rejected when only a few angles (a handle, a bump, a handle's
    root on the wall) reach it, unless a revolved surface at its radius
    would give it too few samples to tell (near the axis, where a cell's
    ring has little area).

    Returns the keep mask (n,) and the median angular coverage of kept cells.
    """
    ir = np.floor(r / cell).astype(np.int64)
    ih = np.floor((h - h.min()) / cell).astype(np.int64)
    it = np.minimum((theta + np.pi) / (2 * np.pi) * ANGLE_BINS, ANGLE_BINS - 1).astype(np.int64)
    cell_id = ir * (ih.max() + 1) + ih
    cells, inverse = np.unique(cell_id, return_inverse=True)
    # Number of distinct angle bins per cell.
    pairs = np.unique(inverse * ANGLE_BINS + it)
    seen = np.bincount(pairs // ANGLE_BINS, minlength=len(cells))
    count = np.bincount(inverse, minlength=len(cells))
    threshold = max(4, 0.12 * np.percentile(seen, 90))
    broad = seen >= threshold
    # Samples per cell of a surface of revolution grow with the radius.
    radius = (cells // (ih.max() + 1) + 0.5) * cell
    per_radius = np.median(count[broad] / radius[broad]) if broad.any() else 0.0
    keep_cell = broad | (per_radius * radius < 3 * threshold)
    coverage = float(np.median(seen[keep_cell])) / ANGLE_BINS if keep_cell.any() else 0.0
    return keep_cell[inverse], coverage


def facing_wall_distances(rh, n2, diag, rng, n_queries=1000, n_points=6000):
    """Distances from samples to the nearest facing wall along their normals (wall thicknesses).

    Parameters
    ----------
    rh : (n, 2) float
        Samples in the half-plane.
    n2 : (n, 2) float
        Their in-plane normals (any sign, not necessarily unit).
    diag : float
        Length scale of the mesh.

    Returns
    -------
    at : (k, 2) float
        The samples where a facing wall was found.
    distance : (k,) float
        The distance to it; k is 0 when too few samples have normals.
    """
    length = np.linalg.norm(n2, axis=1)
    usable = np.flatnonzero(length > 0.5)
    if len(usable) < 50:
        return np.zeros((0, 2)), np.zeros(0)
    if len(usable) > n_points:
        usable = rng.choice(usable, n_points, replace=False)
    pts = rh[usable]
    nrm = n2[usable] / length[usable, None]
    tree = cKDTree(pts)
    reach = 0.15 * diag
    queries = rng.choice(len(pts), min(n_queries, len(pts)), replace=False)
    lateral_tol = 2e-3 * diag
    at, found = [], []
    for q in queries:
        idx = np.asarray(tree.query_ball_point(pts[q], reach))
        d = pts[idx] - pts[q]
        along = d @ nrm[q]
        lateral = np.abs(d[:, 0] * nrm[q, 1] - d[:, 1] * nrm[q, 0])
        facing = np.abs(nrm[idx] @ nrm[q]) > 0.7
        ok = facing & (lateral < lateral_tol) & (np.abs(along) > 2 * lateral_tol)
        if ok.any():
            at.append(q)
            found.append(np.abs(along[ok]).min())
    return pts[np.asarray(at, dtype=np.int64)].reshape(-1, 2), np.asarray(found, dtype=float)


def outward_sign(rh, n2, bins=50):
    """+1 or -1 if the normals mostly point out of or into the material, else 0.

    The outermost sample at each height lies on the outer wall, whose outward
    normal points away from the axis.
    """
    h = rh[:, 1]
    edges = np.linspace(h.min(), h.max(), bins + 1)
    which = np.clip(np.searchsorted(edges, h) - 1, 0, bins - 1)
    order = np.lexsort((rh[:, 0], which))
    last = np.r_[which[order][1:] != which[order][:-1], True]
    outer = order[last]
    n_r = n2[outer, 0]
    n_r = n_r[np.abs(n_r) > 0.3]
    if len(n_r) < 10:
        return 0
    agree = np.mean(n_r > 0)
    return 1 if agree > 0.7 else -1 if agree < 0.3 else 0


def nearest_wall_thickness(stretch, at, distance, window):
    """The median wall thickness measured nearest to a stretch of section seen from one side.

    Parameters
    ----------
    stretch : (k, 2) float
        Samples (r, h) of the stretch.
    at : (m, 2) float
        Where wall thicknesses were measured (both sides seen).
    distance : (m,) float
        The thicknesses measured there.
    window : float
        Measurements up to this much further from the stretch than the
        nearest one count.

    Returns
    -------
    float or None
        None without measurements.
    """
    if len(at) == 0 or len(stretch) == 0:
        return None
    gap, _ = cKDTree(stretch).query(at)
    return float(np.median(distance[gap <= gap.min() + window]))


def thicken_one_sided_walls(section, grid, rh, n2, thickness, measured=None, min_samples=20):
    """Give a wall seen from one side only (the other missing at every angle) its thickness.

    Stretches of the section thinner than 0.6 wall thicknesses are such
    walls. Behind each of their samples, against its outward normal, a wall
    thickness is added: the median `thickness`, or that measured nearest to
    the stretch where both sides are seen (`nearest_wall_thickness`) where
    it differs from the median by more than `LOCAL_THICKNESS_SCATTER` (and is
    at most `MAX_LOCAL_THICKNESS` times it), so that a floor beside a thin
    wall is not given a thicker rim's thickness.
    Needs consistently oriented normals; without them nothing is done.

    Parameters
    ----------
    section : (ny, nx) bool
        The mirrored section image on `grid`.
    grid : SectionGrid
    rh : (n, 2) float
        Samples (r, h).
    n2 : (n, 2) float
        Their in-plane normals.
    thickness : float
        Median wall thickness.
    measured : ((m, 2) float, (m,) float), optional
        Where wall thicknesses were measured and their values
        (`facing_wall_distances`).

    Returns the new mirrored section image and the number of samples used.
    """
    pixel, half = grid.pixel, grid.axis_column
    sign = outward_sign(rh, n2)
    if sign == 0:
        return section, 0
    radius = 0.3 * thickness / pixel
    core = ndimage.distance_transform_edt(section) > radius
    thin = section & ~(ndimage.distance_transform_edt(~core) <= radius)
    col, row = grid.column(rh[:, 0]), grid.row(rh[:, 1])
    on_thin = thin[row, half + col] & (np.linalg.norm(n2, axis=1) > 0.5)
    if on_thin.sum() < min_samples:
        return section, 0
    samples, sample_normals = rh[on_thin], n2[on_thin]
    depth = np.full(len(samples), thickness)
    if measured is not None:
        at, distance = measured
        # A measurement on a stretch seen from one side spans a cavity, not a wall.
        col_at, row_at = grid.column(at[:, 0]), grid.row(at[:, 1])
        wall = (row_at >= 0) & (row_at < section.shape[0]) & (col_at < half)
        wall[wall] = ~thin[row_at[wall], half + col_at[wall]]
        stretches, _ = ndimage.label(thin)
        which = stretches[row[on_thin], half + col[on_thin]]
        for label in np.unique(which):
            local = nearest_wall_thickness(samples[which == label], at[wall], distance[wall],
                                           thickness)
            if (local is not None and abs(local / thickness - 1.0) > LOCAL_THICKNESS_SCATTER
                    and local <= MAX_LOCAL_THICKNESS * thickness):
                depth[which == label] = local
    normal = sign * sample_normals / np.linalg.norm(sample_normals, axis=1, keepdims=True)
    steps = np.linspace(0.0, 1.0, int(np.ceil(2 * depth.max() / pixel)) + 1)
    behind = (samples[:, None, :]
              - (depth[:, None] * steps[None, :])[..., None] * normal[:, None, :])
    behind = behind.reshape(-1, 2)
    behind = behind[behind[:, 0] >= 0]
    col, row = grid.column(behind[:, 0]), grid.row(behind[:, 1])
    ok = (row >= 0) & (row < section.shape[0]) & (col < half)
    added = np.zeros_like(section)
    added[row[ok], half + col[ok]] = True
    added[row[ok], half - 1 - col[ok]] = True
    # The added strips are only as solid as their sample spacing: close them.
    added = ndimage.binary_closing(added, iterations=2)
    return ndimage.binary_fill_holes(section | added), len(samples)


def _pixels_along(image, start, toward, steps):
    """Column, row and whether inside `image` of the points start + steps * toward, (k, s)."""
    at = start[:, None, :] + steps[..., None] * toward[:, None, :]
    col, row = np.floor(at[..., 0]).astype(np.int64), np.floor(at[..., 1]).astype(np.int64)
    inside = (col >= 0) & (col < image.shape[1]) & (row >= 0) & (row < image.shape[0])
    solid = np.zeros(inside.shape, dtype=bool)
    solid[inside] = image[row[inside], col[inside]]
    return col, row, inside, solid


def _sight_lines(image, start, toward, n_steps, block=64):
    """Where each line start + step * toward (half-pixel steps) leaves `image` and meets it again.

    Lines are followed a block of steps at a time, and dropped once they
    meet the image's region again or leave the image. Returns the first
    step outside the region and the first step back in, (k,) int each; -1
    where the line leaves the image first or meets nothing within `n_steps`.
    """
    k = len(start)
    exits, ends = np.full(k, -1), np.full(k, -1)
    active = np.arange(k)
    for first in range(0, n_steps, block):
        if len(active) == 0:
            break
        step = np.arange(first, min(first + block, n_steps))
        _, _, inside, solid = _pixels_along(image, start[active], toward[active],
                                            0.5 * (step[None, :] + 1))
        never = n_steps
        out = exits[active]
        first_out = np.where(~solid, step, never).min(axis=1)
        out = np.where((out < 0) & (first_out < never), first_out, out)
        exits[active] = out
        met = np.where(solid & (out[:, None] >= 0) & (step > out[:, None]), step, never).min(axis=1)
        gone = np.where(~inside, step, never).min(axis=1)
        done = (met < never) | (gone < never)
        reached = active[(met < gone) & done]
        ends[reached] = met[(met < gone) & done]
        active = active[~done]
    exits[ends < 0] = -1
    return exits, ends


def seen_empty(right, grid, rh, n2, reach, max_rays=8000, chunk=500):
    """The pixels of the half-plane that the surviving surface shows as empty.

    A surface of revolution's normal lies in its meridian plane, so in the
    half-plane a sample's outward normal is a straight line of sight. Where
    it leaves the section and meets the section again within `reach`, it
    runs through air from one surface to another (the space between a foot
    ring and the wall): no material can lie there at any angle, since the
    surfaces at either end would then not face it. A line that leaves the
    image or meets nothing shows nothing; one that crosses the axis (the
    half-plane is mirrored across it) runs through the vessel's far side,
    where it may pass a band of wall lost all round, and counts only if it
    meets the far side of the section part it started from. Needs
    consistently oriented normals; without them nothing is shown empty.

    Parameters
    ----------
    right : (ny, nx) bool
        The section (right half, row = height, column = radius) as the
        samples close it, before any part is bridged.
    grid : SectionGrid
    rh : (n, 2) float
        Samples (r, h).
    n2 : (n, 2) float
        Their in-plane normals.
    reach : float
        Longest line of sight followed.
    max_rays : int
        At most this many samples (evenly spread through `rh`) cast a line.
    chunk : int
        Lines whose pixels are marked at once (memory).

    Returns
    -------
    (ny, nx) bool
        Pixels on a line of sight between two surfaces, outside `right`.
    """
    sign = outward_sign(rh, n2)
    length = np.linalg.norm(n2, axis=1)
    usable = np.flatnonzero(length > 0.5)
    if sign == 0 or len(usable) == 0:
        return np.zeros(right.shape, dtype=bool)
    usable = usable[np.unique(np.linspace(0, len(usable) - 1, max_rays).astype(np.int64))]
    nx = right.shape[1]
    # The mirrored image: column nx + c and nx - 1 - c both hold radius column c.
    parts, _ = ndimage.label(right)
    parts = np.hstack([parts[:, ::-1], parts])
    pixel = grid.pixel
    start = np.stack([nx + rh[usable, 0] / pixel, (rh[usable, 1] - grid.h0) / pixel], axis=1)
    toward = sign * n2[usable] / length[usable, None]
    # Half-pixel steps: a line cannot pass a wall of the section between two steps.
    exits, ends = _sight_lines(parts > 0, start, toward, int(np.ceil(2.0 * reach / pixel)))
    # Past the axis a line runs through the vessel's far side, where it may pass a band
    # lost all round: only a line that meets the far side of its own part counts there.
    col, row, _, _ = _pixels_along(parts > 0, start, toward,
                                   0.5 * (np.maximum(ends, 0) + 1)[:, None])
    met = parts[row[:, 0].clip(0, parts.shape[0] - 1), col[:, 0].clip(0, 2 * nx - 1)]
    own = parts[np.floor(start[:, 1]).astype(np.int64), np.floor(start[:, 0]).astype(np.int64)]
    ends[(col[:, 0] < nx) & (met != own)] = -1
    seen = np.zeros(parts.shape, dtype=bool)
    lines = np.flatnonzero(ends > exits)
    for first in range(0, len(lines), chunk):
        line = lines[first:first + chunk]
        count = ends[line] - exits[line]
        run, local = ragged_ranges(count)
        which = line[run]
        step = exits[which] + local
        col, row, _, _ = _pixels_along(parts, start[which], toward[which],
                                       0.5 * (step[:, None] + 1))
        seen[row.ravel(), col.ravel()] = True
    # Neighbouring lines pass a pixel or two apart: the pixels between them are swept too.
    seen = ndimage.binary_closing(seen)
    return (seen[:, nx:] | seen[:, :nx][:, ::-1]) & ~right


def _wall_end(B, rows, end_row, thickness):
    """Outer edge column at `end_row`, wall width and slope (columns per row) over `rows`.

    In each row the outermost pixel is on the outer wall; a line fitted to
    those gives the wall's direction. The width is that of the outermost
    run of pixels, at most 1.5 wall thicknesses across the wall's direction
    (a floor joining the wall makes the run longer than the wall is thick).
    Returns None where fewer than three rows hold pixels.
    """
    outer, widths, used = [], [], []
    for row in rows:
        if not 0 <= row < B.shape[0]:
            continue
        cols = np.flatnonzero(B[row])
        if len(cols) == 0:
            continue
        breaks = np.flatnonzero(np.diff(cols) > 1)
        first = cols[breaks[-1] + 1] if len(breaks) else cols[0]
        outer.append(cols[-1] + 1.0)
        widths.append(cols[-1] + 1 - first)
        used.append(row)
    if len(used) < 3:
        return None
    slope, intercept = np.polyfit(used, outer, 1)
    width = min(float(np.median(widths)), 1.5 * thickness * np.hypot(1.0, slope))
    return float(intercept + slope * end_row), width, float(slope)


def _wall_edges(B, rows):
    """Outer and inner edge of the outermost run of pixels in each of `rows` that holds any.

    Returns (k, 3) float: row, outer edge column (past the last pixel), inner edge column.
    """
    out = []
    for row in rows:
        if not 0 <= row < B.shape[0]:
            continue
        cols = np.flatnonzero(B[row])
        if len(cols) == 0:
            continue
        breaks = np.flatnonzero(np.diff(cols) > 1)
        first = cols[breaks[-1] + 1] if len(breaks) else cols[0]
        out.append((row, cols[-1] + 1.0, float(first)))
    return np.asarray(out, dtype=float).reshape(-1, 3)


def _shows_a_wall(edges, thickness):
    """Whether most rows of `edges` (see `_wall_edges`) cross a wall, not a floor.

    A wall's run is at most 1.5 wall thicknesses wide across its direction; a
    floor or a foot ring joining it makes the run wider.
    """
    slope = np.polyfit(edges[:, 0], edges[:, 1], 1)[0]
    wide = edges[:, 1] - edges[:, 2] > 1.5 * thickness * np.hypot(1.0, slope)
    return float(np.mean(wide)) <= 0.3


def _fill_rows(shape, rows, inner, outer):
    """A (ny, nx) bool image with each of `rows` filled between its `inner` and `outer` edge."""
    added = np.zeros(shape, dtype=bool)
    cols = np.arange(shape[1]) + 0.5
    for row, low, high in zip(rows, inner, outer, strict=True):
        if 0 <= row < shape[0]:
            added[row] = (cols >= max(low, 0)) & (cols <= high)
    return added


def _spline_bridge(lower, upper, rows):
    """Outer and inner wall across the gap: a smoothing spline of each through both ends.

    Each wall edge (outer and inner separately) is fitted by one cubic
    smoothing spline (`scipy.interpolate.make_smoothing_spline`, smoothing
    chosen by generalised cross-validation) to its rows on both sides of the
    gap; across the gap the spline is the smoothest curve that continues both
    ends' position, direction and bending, and so the thickness is carried
    across from one end to the other.
    """
    x = np.r_[lower[:, 0], upper[:, 0]]
    outer = interpolate.make_smoothing_spline(x, np.r_[lower[:, 1], upper[:, 1]])(rows)
    inner = interpolate.make_smoothing_spline(x, np.r_[lower[:, 2], upper[:, 2]])(rows)
    return outer, np.minimum(inner, outer - 2.0)


def _hermite_bridge(below, above, start, stop, thickness):
    """Outer edge along a cubic Hermite curve leaving each end along its direction.

    The width goes linearly from the wall width at one end to that at the
    other. Returns (outer, inner) per row of start..stop, or None when either
    end shows no wall to follow.
    """
    reach = max(3, round(2.0 * thickness))
    lower = _wall_end(below, np.arange(max(0, start - reach), start + 1), start, thickness)
    upper = _wall_end(above, np.arange(stop, stop + reach + 1), stop, thickness)
    if lower is None or upper is None:
        return None
    (c0, w0, m0), (c1, w1, m1) = lower, upper
    # The ends' slopes are bounded so that a noisy fit cannot throw the wall sideways.
    limit = 3.0
    m0, m1 = np.clip(m0, -limit, limit), np.clip(m1, -limit, limit)
    gap = stop - start
    curve = interpolate.CubicHermiteSpline([start, stop], [c0, c1], [m0, m1])
    rows = np.arange(start, stop + 1)
    width = np.maximum(w0 + (rows - start) / gap * (w1 - w0), 2.0)
    outer = curve(rows)
    return outer, outer - width


def _smooth_bridge(below, above, thickness):
    """Fill the rows between a section part `below` and one `above` with a smooth wall.

    Where both ends show a wall (a shoulder below a lost neck, a lip sherd
    above it), the outer and inner walls are continued across separately
    (`_spline_bridge`). Where an end is a floor or foot ring (a foot sherd
    below a lost base), whose rows show no inner wall to follow, the outer
    wall follows a Hermite curve along the ends' directions with the width
    interpolated (`_hermite_bridge`). Returns the pixels to add, or None when
    an end shows no wall at all (then the caller bridges straight).
    """
    top_of_below = int(np.flatnonzero(below.any(axis=1)).max())
    bottom_of_above = int(np.flatnonzero(above.any(axis=1)).min())
    if bottom_of_above - top_of_below < 2:
        return None
    # The closing rounded each end into a cap about a wall thickness long: the bridge
    # starts where it begins, and each end's wall is read on the rows before it.
    cap = max(1, round(thickness))
    start, stop = top_of_below - cap, bottom_of_above + cap
    rows = np.arange(start, stop + 1)
    window = max(3, round(min(4.0 * thickness, 0.3 * (stop - start))))
    lower = _wall_edges(below, np.arange(start - window, start + 1))
    upper = _wall_edges(above, np.arange(stop, stop + window + 1))
    if (len(lower) >= 3 and len(upper) >= 3 and _shows_a_wall(lower, thickness)
            and _shows_a_wall(upper, thickness)):
        outer, inner = _spline_bridge(lower, upper, rows)
    else:
        edges = _hermite_bridge(below, above, start, stop, thickness)
        if edges is None:
            return None
        outer, inner = edges
    return _fill_rows(below.shape, rows, inner, outer)


def _mostly_air(bridge, empty):
    """Whether over `MAX_EMPTY_BRIDGE` of the pixels of `bridge` are shown `empty` (None: no)."""
    return empty is not None and bridge.any() and empty[bridge].mean() > MAX_EMPTY_BRIDGE


def _without_air(bridge, empty, ends):
    """The pixels of `bridge` not shown empty, without the bits left cut off from `ends`.

    `bridge`, `empty` and `ends` are (ny, nx) bool; `empty` None keeps the bridge whole.
    """
    if empty is None:
        return bridge
    kept = bridge & ~empty
    labels, _ = ndimage.label(kept | ends)
    touching = np.unique(labels[ends])
    return kept & np.isin(labels, touching[touching > 0])


def bridge_parts(B, thickness, min_share=0.05, empty=None):
    """Join the sizeable separate parts of a section into one, across the gaps between them.

    A band of the vessel that is missing at every angle splits the section.
    Each part of at least `min_share` of the largest part's area is joined to
    the growing section. A part wholly above or below it (a lip sherd over a
    lost neck, a foot sherd under a lost base) is joined by a smooth wall of
    the interpolated thickness (`_smooth_bridge`); otherwise, or where an end
    shows no wall to follow, by the convex hull of the two facing ends (the
    pixels of each within the gap plus 1.5 `thickness` of the other): a
    straight wall across the gap. Smaller parts are dropped. A straight
    wall leaves out what the surface shows as air (`empty`, see
    `seen_empty`); a part that it would join mostly across air (a floor on a
    cone inside a foot ring's hollow, joined to the wall only below the
    break), or only across it, is dropped: the hollow is not closed. A
    smooth wall continues walls seen on both sides of a band lost all round,
    which lines of sight through the lost band cannot disprove: it is kept.

    Returns
    -------
    B : (ny, nx) bool
        One region.
    gaps : list of (float, str, (int, int) or None)
        The gaps bridged, in pixels, how ("smooth" or "straight"), and the
        rows between the parts' facing ends (None if they overlap in height).
    dropped : int
        Number of parts dropped.
    """
    labels, n_labels = ndimage.label(B)
    if n_labels == 0:
        raise ValueError("no section could be formed from the support")
    sizes = np.bincount(labels.ravel())[1:]
    order = np.argsort(sizes)[::-1]
    result = labels == 1 + order[0]
    gaps = []
    big = [k for k in order[1:] if sizes[k] >= min_share * sizes[order[0]]]
    for k in big:
        part = labels == 1 + k
        to_result = ndimage.distance_transform_edt(~result)
        gap = float(to_result[part].min())
        rows_result = np.flatnonzero(result.any(axis=1))
        rows_part = np.flatnonzero(part.any(axis=1))
        smooth = None
        # The rows the bridge spans: between the two parts' facing ends.
        if rows_part.min() > rows_result.max():
            span = (int(rows_result.max()), int(rows_part.min()))
        elif rows_part.max() < rows_result.min():
            span = (int(rows_part.max()), int(rows_result.min()))
        else:
            span = None
        if rows_part.min() > rows_result.max():
            smooth = _smooth_bridge(result, part, thickness)
        elif rows_part.max() < rows_result.min():
            smooth = _smooth_bridge(part, result, thickness)
        if smooth is not None:
            result |= part | smooth
            result = ndimage.binary_fill_holes(result)
            if ndimage.label(result)[1] == 1:
                gaps.append((gap, "smooth", span))
                continue
        to_part = ndimage.distance_transform_edt(~part)
        reach = gap + 1.5 * thickness
        ends = np.argwhere((result & (to_part <= reach)) | (part & (to_result <= reach)))
        lo, hi = ends.min(axis=0), ends.max(axis=0) + 1
        box = np.stack(
            np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij"), -1
        ).reshape(-1, 2)
        try:
            inside = Delaunay(ends).find_simplex(box) >= 0
        except QhullError:  # the ends are collinear: the pixels themselves bridge
            inside = np.zeros(len(box), dtype=bool)
        hull = np.zeros_like(result)
        hull[box[inside, 0], box[inside, 1]] = True
        if _mostly_air(hull & ~result & ~part, empty):
            continue
        joined = result | part | _without_air(hull, empty, result | part)
        if empty is not None and ndimage.label(joined)[1] > 1:
            continue  # no wall joins the part to the section but across air
        result = joined
        gaps.append((gap, "straight", span))
    return result, gaps, n_labels - 1 - len(gaps)


def extend_base_to_axis(B, max_gap, near_bottom, reach, thickness):
    """Continue a base that stops short of the axis horizontally to it.

    The innermost end of the lower half of the section counts as a broken
    base if it lies within `max_gap` columns of the axis and within
    `near_bottom` rows of the section's lowest row (a wall seen in section
    ends far from the axis, or high above the bottom), and if the rows up to
    it cross a floor rather than a wall (their runs of pixels at least twice
    `thickness` across): the cut end of a narrow wall, a base lost below it,
    lies near the axis too. Every row from the lowest up to that end whose
    section starts within `reach` columns of the innermost end is filled to
    the axis, which keeps the base's thickness. Returns the new image and the
    number of rows extended.
    """
    rows = np.flatnonzero(B.any(axis=1))
    if len(rows) == 0:
        return B, 0
    lower = rows[rows <= (rows.min() + rows.max()) / 2]
    start = np.argmax(B[lower], axis=1)
    innermost = start.min()
    end_top = lower[start <= innermost + 2].max()
    if innermost == 0 or innermost > max_gap or end_top > rows.min() + near_bottom:
        return B, 0
    # A floor's rows run from its broken end out to the wall; a wall's cut end is
    # about a wall thickness across (thicker near the base: 2 thicknesses allowed).
    edges = _wall_edges(B, np.arange(rows.min(), max(end_top, rows.min() + 2) + 1))
    slope = np.polyfit(edges[:, 0], edges[:, 1], 1)[0] if len(edges) >= 2 else 0.0
    if len(edges) and np.median(edges[:, 1] - edges[:, 2]) < 2.0 * thickness * np.hypot(1.0, slope):
        return B, 0
    band = (lower <= end_top) & (start <= innermost + reach)
    B = B.copy()
    for row, first in zip(lower[band], start[band], strict=True):
        B[row, :first] = True
    return B, int(band.sum())


def extrapolate_base(B, thickness, max_depth):
    """Continue the lowest wall downward along its own curve and close it with a floor.

    The outer and inner edges of the lowest stretch of wall (past the
    rounded cap at the break) are fitted by quadratics in the row, so the
    wall goes on bending as it did, and continued down by `max_depth` rows,
    or less where the outer wall would reach the axis first; a floor of the
    wall thickness then closes the bottom from the axis to the outer wall.

    Parameters
    ----------
    B : (ny, nx) bool
        The section (row = height, column = radius), base not reaching the axis.
    thickness : float
        Wall thickness in pixels.
    max_depth : float
        Most rows to continue the wall down by.

    Returns
    -------
    B : (ny + pad, nx) bool or None
        The section with `pad` rows added below (None when the lowest rows
        show no wall to continue).
    pad : int
        Rows added at the bottom of the image (heights shift by that many).
    depth : int
        Rows the wall was continued down by.
    """
    rows = np.flatnonzero(B.any(axis=1))
    cap = max(1, round(thickness))
    start = int(rows.min()) + cap
    window = max(4, round(4.0 * thickness))
    edges = _wall_edges(B, np.arange(start, start + window + 1))
    if len(edges) < 4 or not _shows_a_wall(edges, thickness):
        return None, 0, 0
    outer_fit = np.polyfit(edges[:, 0], edges[:, 1], 2)
    inner_fit = np.polyfit(edges[:, 0], edges[:, 2], 2)
    depth = max(1, round(max_depth))
    below = start - np.arange(1, depth + 1)
    outer = np.polyval(outer_fit, below)
    # Stop where the outer wall would come within a floor's width of the axis.
    reaches = np.flatnonzero(outer < 2.0 * thickness)
    if len(reaches):
        depth = max(1, int(reaches[0]))
    floor_rows = max(2, round(thickness))
    pad = max(0, depth + floor_rows - start + 2)
    out = np.pad(B, ((pad, 0), (0, 0)))
    start += pad
    ext_rows = start - np.arange(0, depth + 1)
    outer = np.clip(np.polyval(outer_fit, ext_rows - pad), 0, B.shape[1] - 1)
    inner = np.minimum(np.polyval(inner_fit, ext_rows - pad), outer - 2.0)
    out |= _fill_rows(out.shape, ext_rows, inner, outer)
    bottom = start - depth
    floor_outer = outer[-1]
    out |= _fill_rows(out.shape, np.arange(bottom, bottom + floor_rows),
                      np.zeros(floor_rows), np.full(floor_rows, floor_outer))
    return ndimage.binary_fill_holes(out), pad, depth


def trace_boundary(B):
    """The outer boundary of a binary image region as a closed pixel-corner loop.

    Parameters
    ----------
    B : (ny, nx) bool
        One 4-connected region without holes or diagonal-only pixel contacts;
        row index = height, column index = radius.

    Returns
    -------
    (k, 2) int
        Corners (column, row), counter-clockwise (region on the left).
    """
    P = np.pad(B, 1)
    nx = P.shape[1]
    i, j = np.nonzero(P)
    width = nx + 1
    starts, ends = [], []
    # For each side facing an empty pixel, a directed edge with the region on its left.
    for di, dj, a, b in (
        (-1, 0, (0, 0), (0, 1)),
        (0, 1, (0, 1), (1, 1)),
        (1, 0, (1, 1), (1, 0)),
        (0, -1, (1, 0), (0, 0)),
    ):
        side = ~P[i + di, j + dj]
        starts.append((i[side] + a[0]) * width + j[side] + a[1])
        ends.append((i[side] + b[0]) * width + j[side] + b[1])
    starts, ends = np.concatenate(starts), np.concatenate(ends)
    following = dict(zip(starts.tolist(), ends.tolist(), strict=True))
    loop = [int(starts[0])]
    while True:
        nxt = following[loop[-1]]
        if nxt == loop[0]:
            break
        loop.append(nxt)
    loop = np.asarray(loop)
    # Back to unpadded image corner coordinates.
    return np.stack([loop % width - 1, loop // width - 1], axis=1)


def remove_diagonal_contacts(B):
    """Fill pixels so that no two pixels touch only at a corner (the loop is then unique)."""
    B = B.copy()
    while True:
        a, b, c, d = B[:-1, :-1], B[:-1, 1:], B[1:, :-1], B[1:, 1:]
        bad = (a & d & ~b & ~c) | (b & c & ~a & ~d)
        if not bad.any():
            return B
        ii, jj = np.nonzero(bad)
        B[ii, jj] = B[ii, jj + 1] = B[ii + 1, jj] = B[ii + 1, jj + 1] = True


def douglas_peucker_closed(X, tol, keep):
    """Simplify a closed polyline, keeping the vertices flagged in `keep` (k,) bool.

    Returns the (k,) bool mask of the vertices kept.
    """
    k = len(X)
    anchors = np.flatnonzero(keep)
    if len(anchors) < 2:
        far = int(np.argmax(np.linalg.norm(X - X[0], axis=1)))
        anchors = np.unique(np.concatenate([anchors, [0, far]]))
    kept = np.zeros(k, dtype=bool)
    kept[anchors] = True
    stack = [(anchors[n], anchors[(n + 1) % len(anchors)]) for n in range(len(anchors))]
    while stack:
        s, e = stack.pop()
        span = (np.arange(s + 1, s + ((e - s) % k))) % k
        if len(span) == 0:
            continue
        d = X[e] - X[s]
        length = np.linalg.norm(d)
        rel = X[span] - X[s]
        if length > 0:
            dist = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) / length
        else:
            dist = np.linalg.norm(rel, axis=1)
        worst = int(np.argmax(dist))
        if dist[worst] > tol:
            m = int(span[worst])
            kept[m] = True
            stack.extend([(s, m), (m, e)])
    return kept


def subdivide_closed(X, on_axis, max_length):
    """Split edges longer than `max_length`, except along the axis."""
    out, flags = [], []
    k = len(X)
    for n in range(k):
        a, b = X[n], X[(n + 1) % k]
        out.append(a)
        flags.append(on_axis[n])
        if on_axis[n] and on_axis[(n + 1) % k]:
            continue
        pieces = int(np.ceil(np.linalg.norm(b - a) / max_length))
        for t in np.arange(1, pieces) / max(pieces, 1):
            out.append(a + t * (b - a))
            flags.append(False)
    return np.asarray(out), np.asarray(flags)


def fit_to_samples(X, movable, tree, rh, radius, min_samples=6):
    """Move each movable vertex onto the principal line of the samples around it."""
    dist, idx = tree.query(X[movable], k=32, distance_upper_bound=radius)
    valid = np.isfinite(dist)
    count = valid.sum(axis=1)
    idx = np.where(valid, idx, 0)
    pts = rh[idx]
    w = valid[..., None].astype(float)
    mean = (pts * w).sum(axis=1) / np.maximum(count, 1)[:, None]
    d = (pts - mean[:, None, :]) * w
    cov = np.einsum("kni,knj->kij", d, d)
    _, vecs = np.linalg.eigh(cov)
    tangent = vecs[:, :, 1]
    rel = X[movable] - mean
    projected = mean + (rel * tangent).sum(axis=1)[:, None] * tangent
    ok = count >= min_samples
    Y = X.copy()
    rows = np.flatnonzero(movable)[ok]
    Y[rows] = projected[ok]
    return Y


def _support_faces(V, F, support_mask, validated=False):
    """The cleaned mesh and the faces of it with all three vertices on the support.

    Returns (Vc, Fc) and the mesh's diagonal and mean edge length.
    """
    n_input = len(np.asarray(V))
    clean = validated_mesh(V, F, validated)
    Vc, Fc = clean.V, clean.F
    diag, spacing = mesh_scale(Vc, Fc)
    if support_mask is not None:
        mask = np.asarray(support_mask, dtype=bool).ravel()
        if len(mask) != n_input:
            raise ValueError(
                f"support_mask has {len(mask)} entries but the mesh has {n_input} vertices"
            )
        on_clean = values_on_clean(mask, clean.vertex_map, len(Vc))
        Fc = Fc[on_clean[Fc].all(axis=1)]
        if len(Fc) < 50:
            raise ValueError(
                f"only {len(Fc)} faces lie on the symmetric support: "
                "too little to extract a profile"
            )
    return Vc, Fc, diag, spacing


def _half_plane_samples(V, F, axis, n_samples, diag, rng, notes):
    """Samples of the revolved body in the half-plane, the wall thickness and the pixel size.

    Returns rh (k, 2), their normals n2 (k, 2), the median thickness, where
    thicknesses were measured and their values (`facing_wall_distances`;
    None where too few were found), the pixel size and the median angular
    coverage.
    """
    P, N = sample_surface(V, F, int(n_samples), rng)
    r, h, theta, n2 = to_half_plane(P, N, axis)
    keep, coverage = coverage_filter(r, h, theta, diag / 100.0)
    r, h, theta, n2 = r[keep], h[keep], theta[keep], n2[keep]
    rh = np.stack([r, h], axis=1)
    measured = facing_wall_distances(rh, n2, diag, rng)
    if len(measured[1]) >= 20:
        thickness = float(np.median(measured[1]))
    else:
        measured, thickness = None, 0.02 * diag
        notes.append("no facing walls found: wall thickness assumed 2 % of the diagonal")
    pixel = float(np.clip(thickness / 8.0, diag / 3000.0, diag / 300.0))
    # Again at a quarter of the wall thickness: a handle's root is a bump on the wall.
    fine, _ = coverage_filter(r, h, theta, 2.0 * pixel)
    rejected = 1.0 - keep.mean() * fine.mean()
    if rejected > 0:
        notes.append(f"rejected {100 * rejected:.1f} % of samples seen at few angles")
    return rh[fine], n2[fine], thickness, measured, pixel, coverage


def _closed_section(rh, n2, thickness, measured, pixel, notes):
    """The section image: the samples mirrored across the axis, closed and hole-filled.

    Returns the right half (row = height, column = radius from the axis) and
    its `SectionGrid`.
    """
    r, h = rh[:, 0], rh[:, 1]
    # Wide enough to fill a floor of twice the wall thickness and to bridge a
    # broken end; a cavity narrower than 2.2 wall thicknesses gets filled.
    close_radius = 1.1 * thickness
    pad = close_radius + 4 * pixel
    half = int(np.ceil((r.max() + pad) / pixel))
    grid = SectionGrid(pixel, half, h.min() - pad)
    rows = int(np.ceil((h.max() + pad - grid.h0) / pixel))
    col, row = grid.column(r), grid.row(h)
    image = np.zeros((rows, 2 * half), dtype=bool)
    image[row, half + col] = True
    image[row, half - 1 - col] = True
    # Closing by a disc (via distance transforms: exact discs of any radius).
    grown = ndimage.distance_transform_edt(~image) <= close_radius / pixel
    closed = ndimage.distance_transform_edt(grown) > close_radius / pixel
    closed |= image
    section = ndimage.binary_fill_holes(closed)
    section, thickened = thicken_one_sided_walls(section, grid, rh, n2, thickness, measured)
    if thickened:
        notes.append(
            f"gave {thickened} samples of a wall seen from one side only the wall thickness"
        )
    # The mirror image only served to close the section across the axis.
    return section[:, half:], grid


def _join_parts(right, grid, thickness, diag, notes, rh=None, n2=None):
    """Bridge the section's separate parts (`bridge_parts`); returns it and the guessed heights.

    With the samples `rh` and normals `n2`, no bridge is made across what
    they show as air (`seen_empty`).
    """
    pixel = grid.pixel
    empty = None
    if rh is not None and ndimage.label(right)[1] > 1:
        empty = seen_empty(right, grid, rh, n2, diag)
    right, gaps, dropped = bridge_parts(right, thickness / pixel, empty=empty)
    guessed = []
    for gap, how, span in gaps:
        wall = ("a smooth wall of interpolated thickness" if how == "smooth"
                else "a straight wall")
        notes.append(
            f"bridged a gap of {gap * pixel:.4g} between section parts with {wall} "
            "(no angle shows it)"
        )
        if gap * pixel > MAX_BRIDGE * diag and span is not None:
            guessed.append([grid.height(span[0]), grid.height(span[1] + 1)])
            notes.append(
                f"the gap of {gap * pixel:.4g} is too long to interpolate with confidence "
                f"(over {MAX_BRIDGE:.0%} of the diagonal): heights "
                f"{guessed[-1][0]:.4g} to {guessed[-1][1]:.4g} are a guess"
            )
    if dropped:
        notes.append(f"dropped {dropped} separate section parts (small, or joined only "
                     "across what the surface shows as air)")
    return right, np.asarray(guessed, dtype=float).reshape(-1, 2)


def _base_and_rim(right, grid, r_max, thickness, complete_base, notes):
    """Close a base broken short of the axis, infer a lost one if asked; find base and rim.

    Returns the section, its grid (lowered if rows were added below), and
    whether it has a base and a rim.
    """
    pixel = grid.pixel
    right, extended = extend_base_to_axis(
        right, AXIS_GAP * r_max / pixel, 4.0 * thickness / pixel, 4.0 * thickness / pixel,
        thickness / pixel,
    )
    if extended:
        notes.append(f"extended the base horizontally to the axis over {extended} pixel rows")
    low_rows = np.flatnonzero(right.any(axis=1))
    bottom, top = low_rows.min(), low_rows.max()
    mid = (bottom + top) / 2.0
    reaches_axis = np.flatnonzero(right[:, 0])
    has_base = bool(np.any(reaches_axis < mid))
    if complete_base and not has_base:
        surviving = (top - bottom) * pixel
        extended, pad, depth = extrapolate_base(right, thickness / pixel,
                                                BASE_DEPTH * surviving / pixel)
        if extended is None:
            notes.append("no base inferred: the lowest rows show no wall to continue")
        else:
            right, grid = extended, grid.lowered(pad)
            low_rows = np.flatnonzero(right.any(axis=1))
            bottom, top = low_rows.min(), low_rows.max()
            mid = (bottom + top) / 2.0
            reaches_axis = np.flatnonzero(right[:, 0])
            has_base = True
            notes.append(
                f"inferred a base (nothing below the lowest break shows it): the wall "
                f"continued {depth * pixel:.4g} down its own curve and closed by a floor "
                f"of the wall thickness at height {grid.height(bottom):.4g}; that depth is "
                f"a guess ({BASE_DEPTH:.0%} of the surviving height at most), not measured")
    elif not has_base:
        notes.append(
            "no base: nothing below the lowest break shows the floor, and the surviving wall "
            "does not fix how far down it was; none is invented (complete_base=True "
            "guesses one by continuing the wall down its own curve)")
    has_rim = not bool(np.any(reaches_axis > mid))
    return right, grid, has_base, has_rim


def _trace_polygon(right, grid, rh, spacing):
    """The section's boundary as a smooth polygon fitted to the samples, edges up to `spacing`."""
    pixel = grid.pixel
    right = ndimage.binary_fill_holes(remove_diagonal_contacts(right))
    corners = trace_boundary(right)
    X = grid.to_half_plane(corners)
    on_axis = corners[:, 0] == 0
    # Smooth away the staircase (closed loop), keeping axis vertices on the axis.
    X = ndimage.gaussian_filter1d(X, sigma=1.5, axis=0, mode="wrap")
    X[on_axis, 0] = 0.0
    X[:, 0] = np.maximum(X[:, 0], 0.0)
    tree = cKDTree(rh)
    X = fit_to_samples(X, ~on_axis, tree, rh, radius=3.0 * pixel)
    X[:, 0] = np.maximum(X[:, 0], 0.0)
    run_ends = on_axis & ~(np.roll(on_axis, 1) & np.roll(on_axis, -1))
    kept = douglas_peucker_closed(X, 0.2 * pixel, run_ends)
    X, on_axis = X[kept], on_axis[kept]
    X, on_axis = subdivide_closed(X, on_axis, spacing)
    X[on_axis, 0] = 0.0
    if not np.isfinite(X).all() or len(X) < 3:
        raise ValueError("the extracted profile is degenerate")
    return X


def extract_profile(
    V,
    F,
    axis: Axis,
    support_mask=None,
    *,
    rng=None,
    n_samples=200_000,
    complete_base=False,
    validated=False,
):
    """Extract the closed generating profile of a vessel from its supporting surface.

    Parameters
    ----------
    V : (n, 3) float
        Vertices.
    F : (m, 3) int
        Triangles.
    axis : Axis
        The generator axis.
    support_mask : (n,) bool, optional
        Vertices on the symmetric support; faces with all three vertices
        supporting are used. None uses the whole mesh.
    rng : int or numpy.random.Generator, optional
        Seed for the surface sampling.
    n_samples : int
        Number of random surface samples.
    complete_base : bool
        If the section does not reach the axis at the bottom (the base is
        missing from the evidence), infer one: the lowest wall is continued
        down its own curve and closed by a floor of the wall thickness
        (`extrapolate_base`, at most `BASE_DEPTH` of the surviving height
        lower). The notes give the inferred base's height.
    validated : bool
        (V, F) came out of `core.validate.validate_mesh`: it is not validated again.

    Returns
    -------
    Profile

    Raises
    ------
    ValueError
        Bad mesh, a support mask of the wrong length, too little support, or
        no closed section could be formed.
    """
    rng = np.random.default_rng(rng)
    notes = []
    Vc, Fc, diag, spacing = _support_faces(V, F, support_mask, validated)
    rh, n2, thickness, measured, pixel, coverage = _half_plane_samples(
        Vc, Fc, axis, n_samples, diag, rng, notes)
    right, grid = _closed_section(rh, n2, thickness, measured, pixel, notes)
    right, guessed = _join_parts(right, grid, thickness, diag, notes, rh, n2)
    right, grid, has_base, has_rim = _base_and_rim(right, grid, rh[:, 0].max(), thickness,
                                                   complete_base, notes)
    polygon = _trace_polygon(right, grid, rh, spacing)
    return Profile(
        polygon=polygon,
        height_range=np.array([polygon[:, 1].min(), polygon[:, 1].max()]),
        wall_thickness=float(thickness),
        has_base=has_base,
        has_rim=has_rim,
        spacing=float(spacing),
        pixel=pixel,
        angular_coverage=coverage,
        guessed_heights=np.asarray(guessed, dtype=float).reshape(-1, 2),
        notes=notes,
    )
