"""The measurements pottery specialists record, from the axis and the profile, with a +/-.

The piece is first stood upright (`core.orientation`: axis on +Z, base to
rim, lowest point at z = 0) and its generating profile extracted there
(`core.profile.extract_profile`), so heights are heights above the lowest
point present. The figures are then read off the profile section and the
mesh:

- **height** of the whole vessel (the section's) when rim and base are both
  present; of what is present (the supporting surface's extent) otherwise;
- **rim diameters** over the top wall thickness of the section: the outer is
  the widest outer radius there, the inner the narrowest opening;
- **base diameter**: the widest radius over the bottom wall thickness, when
  the section reaches the axis at the bottom (a base is present);
- **maximum diameter** of the outer outline and its height;
- **neck diameter**: the narrowest outer radius between the maximum and the
  rim, where the outline widens again above it by more than half a wall
  thickness; none otherwise;
- **wall thickness**: the distance from each point of the inner surface of
  the section to the outer surface (min, median, max), leaving out the rim
  lip and a broken end; at the rim, its median one to two wall thicknesses
  below the top;
- **capacity** to the rim (the cavity's volume, brim full) and **material
  volume** (the revolved section), when both rim and base are present;
- **rim EVE and base EVE**: the share of the circle covered by the surface
  at the rim (the top wall thickness) and at the base's outer edge;
- the **parts** present: rim, neck, body, base.

Each figure's +/- is the 95 % Student-t interval of the figure over refits
of the axis on the support resampled by patches (a block bootstrap:
neighbouring vertices share their errors), each with a fresh sampling of
the profile, and no less than the resolution of the profile
(`resolution_floors`).

On a rim sherd (rim EVE below `ARC_FIT_BELOW_EVE`) the rim diameters are
read from circles fitted to the rim arc in the plane perpendicular to the
axis, their centre free (`fit_rim_circle`): the arc places the axis at the
rim better than the rest of a small piece does. The fit's own uncertainty
(its covariance: the arc's angular extent and the residual about the
circle, over the mesh vertices behind the samples) and the difference
between the arc's and the profile's readings (how far the axis is off
across the arc, which the refits, all started from the same axis,
underrate) are combined with the refits' spread.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import trapezoid
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.stats import t as student_t

from .axis import Axis
from .fps import farthest_point_sampling
from .meshutil import ragged_ranges, values_on_clean, vertex_areas
from .orientation import (
    Orientation,
    angular_coverage,
    face_angle_intervals,
    orient,
    upright_transform,
)
from .profile import Profile, extract_profile, sample_surface, to_half_plane
from .progress import report, sub_progress
from .refine_axis import refine_axis, vertex_normals
from .validate import mesh_scale, validate_mesh

# Metres per unit of the lengths that convert to litres.
METRES_PER_UNIT = {"um": 1e-6, "mm": 1e-3, "cm": 1e-2, "dm": 0.1, "m": 1.0,
                   "in": 0.0254, "ft": 0.3048}
LENGTH_FIGURES = ("height", "rim_diameter_outer", "rim_diameter_inner", "base_diameter",
                  "max_diameter", "neck_diameter")
VOLUME_FIGURES = ("capacity", "material_volume")
SHARE_FIGURES = ("rim_eve", "base_eve")
THICKNESS_STATS = ("min", "median", "max", "at_rim")
# A rim is present when the surface within a wall thickness of the top covers at
# least this share of the circle, and this share of what the piece covers at all.
RIM_MIN_COVERAGE = 0.03
RIM_SHARE_OF_PIECE = 0.3
# Few, large patches: with 30 the refits of a 25 % sherd spread half as far as the
# detected axis was off (the errors of neighbouring regions go together).
PATCHES = 10
SURFACE_SAMPLES = 30_000
LEVELS = 1000
# Below this rim EVE the rim diameters come from circles fitted to the rim arc itself:
# on less than half a circle the axis position across the arc is poorly held by the
# rest of the piece, while the arc still fixes its own radius.
ARC_FIT_BELOW_EVE = 0.5


@dataclass
class Figure:
    """A measured value with its +/- and unit."""

    value: float
    plusminus: float
    unit: str
    extra: dict = field(default_factory=dict)

    def to_json(self, digits=6):
        doc = {"value": _round(self.value, digits), "plusminus": _round(self.plusminus, digits),
               "unit": self.unit}
        doc.update({k: _round(v, digits) if isinstance(v, float) else v
                    for k, v in self.extra.items()})
        return doc


def _round(x, digits):
    return float(f"{x:.{digits}g}")


@dataclass
class Measurements:
    """What `measure` found.

    Attributes
    ----------
    figures : dict of str to Figure
        Keyed by the names in `LENGTH_FIGURES`, `VOLUME_FIGURES`,
        `SHARE_FIGURES`, and "wall_thickness_<stat>" for `THICKNESS_STATS`;
        a figure that could not be measured is absent.
    reasons : dict of str to str
        Why an absent figure could not be measured.
    parts : list of str
        Present parts, of "rim", "neck", "body", "base".
    orientation : Orientation
    units : str
        Unit of the mesh coordinates.
    profile : Profile
        The profile in the upright frame (heights above the lowest point).
    refits : int
        Axis refits behind the +/-.
    notes : list of str
    """

    figures: dict
    reasons: dict
    parts: list
    orientation: Orientation
    units: str
    profile: Profile
    refits: int
    notes: list = field(default_factory=list)

    def to_json(self):
        """The command line's JSON document."""
        doc = {}
        for name in LENGTH_FIGURES:
            doc[name] = self._figure(name)
        doc["wall_thickness"] = {stat: self._figure(f"wall_thickness_{stat}")
                                 for stat in THICKNESS_STATS}
        for name in (*VOLUME_FIGURES, *SHARE_FIGURES):
            doc[name] = self._figure(name)
        doc["reasons"] = dict(self.reasons)
        doc["parts"] = list(self.parts)
        doc["orientation"] = self.orientation.to_json()
        doc["units"] = self.units
        doc["refits"] = self.refits
        doc["notes"] = list(self.notes)
        return doc

    def _figure(self, name):
        figure = self.figures.get(name)
        return None if figure is None else figure.to_json()


def volume_unit(units):
    """(unit name, factor from cubed mesh units) for volumes: litres for known lengths."""
    if units in METRES_PER_UNIT:
        return "l", METRES_PER_UNIT[units] ** 3 * 1000.0
    return f"{units}^3", 1.0


def section_crossings(polygon, heights):
    """Radii where horizontal lines cross a closed section.

    Parameters
    ----------
    polygon : (k, 2) float
        Closed section (r, h).
    heights : (p,) float

    Returns
    -------
    (p, k) float
        Radius of each edge's crossing at each height, NaN where it does not cross.
    """
    P = np.asarray(polygon, dtype=float)
    Q = np.roll(P, -1, axis=0)
    h0, h1 = P[:, 1][None, :], Q[:, 1][None, :]
    H = np.asarray(heights, dtype=float)[:, None]
    # Half-open on each edge, so a vertex at height H counts once.
    crosses = ((h0 <= H) & (H < h1)) | ((h1 <= H) & (H < h0))
    t = np.where(crosses, (H - h0) / np.where(h0 != h1, h1 - h0, 1.0), 0.0)
    r = P[:, 0][None, :] + t * (Q[:, 0] - P[:, 0])[None, :]
    return np.where(crosses, r, np.nan)


def outline_and_cavity(polygon, heights):
    """Outer radius and cavity radius of a section at each height.

    The cavity radius is the smallest crossing when the axis at that height
    lies outside the section (an even number of crossings off the axis), 0
    where the section covers the axis (the floor) or the line misses it.

    Returns
    -------
    r_out, r_cavity : (p,) float
        NaN for r_out where the line misses the section.
    """
    X = section_crossings(polygon, heights)
    scale = max(float(np.nanmax(np.abs(np.asarray(polygon)[:, 0]))), 1e-300)
    off_axis = np.where(X > 1e-9 * scale, X, np.nan)
    count = np.sum(np.isfinite(off_axis), axis=1)
    with np.errstate(all="ignore"):
        r_out = np.nanmax(X, axis=1) if X.size else np.full(len(heights), np.nan)
        r_min = np.nanmin(off_axis, axis=1)
    r_cavity = np.where((count > 0) & (count % 2 == 0), r_min, 0.0)
    return r_out, np.nan_to_num(r_cavity)


def _densify(points, step, closed):
    """Points along a polyline (closed: back to the first point) at most `step` apart."""
    P = np.asarray(points, dtype=float)
    Q = np.roll(P, -1, axis=0)
    if not closed:
        P, Q = P[:-1], Q[:-1]
    length = np.linalg.norm(Q - P, axis=1)
    count = np.maximum(1, np.ceil(length / step).astype(int))
    edge, local = ragged_ranges(count)
    t = local / count[edge]
    dense = P[edge] + t[:, None] * (Q[edge] - P[edge])
    return dense if closed else np.concatenate([dense, points[-1:]])


def section_figures(polygon, wall, *, rim, base):
    """The geometric figures of a section standing upright (pure geometry).

    Used for the measured profile and, in the benchmark, for the exact
    generating section, so that both are read the same way.

    Parameters
    ----------
    polygon : (k, 2) float
        Closed section (r, h), h upward.
    wall : float
        Wall thickness: the height of the rim and base bands.
    rim, base : bool
        Whether the top is a rim and the bottom a base (not breaks).

    Returns
    -------
    values : dict of str to float
        Lengths in the polygon's units, volumes in its cubed units; absent
        keys are figures that cannot be measured (see `reasons`).
    reasons : dict of str to str
    neck : bool
        Whether a neck was found.
    """
    P = np.asarray(polygon, dtype=float)
    lo, hi = float(P[:, 1].min()), float(P[:, 1].max())
    span = hi - lo
    eps = 1e-7 * max(span, 1e-300)
    levels = np.linspace(lo + eps, hi - eps, LEVELS)
    r_out, r_cav = outline_and_cavity(P, levels)
    values, reasons = {"height": span}, {}
    top_band = levels >= hi - wall
    _rim_and_base_diameters(values, reasons, r_out, r_cav, top_band, levels <= lo + wall,
                            rim=rim, base=base)
    neck = _widest_and_neck(values, reasons, levels, r_out, top_band, wall, lo)
    _wall_thickness(values, reasons, P, levels, r_out, wall, rim=rim, base=base)
    _volumes(values, reasons, P, levels, r_cav, rim=rim, base=base)
    return values, reasons, neck


# The steps of `section_figures`. Each adds its figures to `values` and, for
# the figures it cannot measure, a reason to `reasons`. The section is read
# at the heights `levels` (ascending): `r_out` is the outline's radius there
# (NaN where the outline is missing), `r_cav` the cavity's; `top_band` and
# `bottom_band` are the levels within a wall thickness of the top and bottom.

def _rim_and_base_diameters(values, reasons, r_out, r_cav, top_band, bottom_band, *, rim, base):
    if rim:
        values["rim_diameter_outer"] = 2 * float(np.nanmax(r_out[top_band]))
        opening = r_cav[top_band]
        opening = opening[opening > 0]
        if len(opening):
            values["rim_diameter_inner"] = 2 * float(opening.min())
        else:
            reasons["rim_diameter_inner"] = "the section closes over the axis at the top"
    else:
        for name in ("rim_diameter_outer", "rim_diameter_inner"):
            reasons[name] = "no rim present (the top of the piece is a break)"
    if base:
        values["base_diameter"] = 2 * float(np.nanmax(r_out[bottom_band]))
    else:
        reasons["base_diameter"] = "no base present (the section does not reach the axis below)"


def _widest_and_neck(values, reasons, levels, r_out, top_band, wall, lo):
    """The widest point and the neck (heights above `lo`); returns whether a neck was found."""
    ok = np.isfinite(r_out)
    i_max = int(np.nanargmax(np.where(ok, r_out, -np.inf)))
    values["max_diameter"] = 2 * float(r_out[i_max])
    values["max_diameter_height"] = float(levels[i_max] - lo)

    # The neck: a narrowing between the widest point and the top that widens again above.
    above = np.flatnonzero(ok & (levels > levels[i_max]) & ~top_band)
    if len(above):
        j = above[np.argmin(r_out[above])]
        higher = ok & (levels > levels[j])
        if higher.any() and np.nanmax(r_out[higher]) - r_out[j] > 0.5 * wall:
            values["neck_diameter"] = 2 * float(r_out[j])
            values["neck_diameter_height"] = float(levels[j] - lo)
            return True
    reasons["neck_diameter"] = "no neck: the outline does not narrow below the top"
    return False


def _wall_thickness(values, reasons, P, levels, r_out, wall, *, rim, base):
    """From the inner surface of the section `P` to the outer outline."""
    ok = np.isfinite(r_out)
    lo, hi = float(P[:, 1].min()), float(P[:, 1].max())
    step = wall / 20.0
    boundary = _densify(P, step, closed=True)
    outer = np.stack([r_out[ok], levels[ok]], axis=1)
    if base:
        bottom = np.stack([np.linspace(0.0, r_out[ok][0], 200), np.full(200, lo)], axis=1)
        outer = np.concatenate([bottom, outer])
    outer = _densify(outer, step, closed=False)
    depth, _ = cKDTree(outer).query(boundary)
    inner = (depth > 0.25 * wall) & (boundary[:, 0] > 0.25 * wall) & (boundary[:, 1] < hi - wall)
    if not base:
        inner &= boundary[:, 1] > lo + wall
    if inner.sum() >= 10:
        d, h = depth[inner], boundary[inner, 1]
        values["wall_thickness_min"] = float(d.min())
        values["wall_thickness_median"] = float(np.median(d))
        values["wall_thickness_max"] = float(d.max())
        near_rim = (h >= hi - 2 * wall) & (h < hi - wall)
        if rim and near_rim.sum() >= 3:
            values["wall_thickness_at_rim"] = float(np.median(d[near_rim]))
    else:
        for stat in ("min", "median", "max"):
            reasons[f"wall_thickness_{stat}"] = "no inner surface in the section"
    if "wall_thickness_at_rim" not in values:
        reasons["wall_thickness_at_rim"] = "no rim present" if not rim else \
            "no inner surface just below the rim"


def _volumes(values, reasons, P, levels, r_cav, *, rim, base):
    """Capacity and material volume, for a whole profile only (rim and base present)."""
    if rim and base:
        values["capacity"] = float(trapezoid(np.pi * r_cav**2, levels))
        r, h = P[:, 0], P[:, 1]
        r1, h1 = np.roll(r, -1), np.roll(h, -1)
        values["material_volume"] = abs(float(np.pi * np.sum((r + r1) * (r * h1 - r1 * h)) / 3))
    else:
        missing = " and ".join(p for p, present in (("rim", rim), ("base", base)) if not present)
        for name in VOLUME_FIGURES:
            reasons[name] = f"the profile is incomplete: no {missing} present"


def mesh_eve(U, F, profile_top, profile_bottom, wall, *, rim, base, base_radius=None):
    """Rim and base EVE of an upright mesh: the share of the circle present.

    Parameters
    ----------
    U : (n, 3) float
        Upright vertices (axis +Z through the origin).
    F : (m, 3) int
        Faces on the support.
    profile_top, profile_bottom : float
        Heights of the top and bottom of the section.
    wall : float
    rim, base : bool
    base_radius : float, optional
        Outer radius of the base: its EVE counts faces beyond half of it.

    Returns
    -------
    rim_eve, base_eve : float
        In [0, 1]; 0 for a part that is not present.
    """
    axis = Axis([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    z = U[F, 2]
    rim_eve = base_eve = 0.0
    if rim:
        start, span = face_angle_intervals(U, F[z.max(axis=1) >= profile_top - wall], axis)
        rim_eve = angular_coverage(start, span)
    if base:
        centroid_r = np.hypot(*U[F][:, :, :2].mean(axis=1).T)
        ring = (z.min(axis=1) <= profile_bottom + wall)
        if base_radius is not None:
            ring &= centroid_r >= 0.5 * base_radius
        start, span = face_angle_intervals(U, F[ring], axis)
        base_eve = angular_coverage(start, span)
    return rim_eve, base_eve


def offset_polygon(polygon, distance):
    """Move each vertex of a counter-clockwise section inward by `distance` (negative: out).

    Vertices on the axis stay on it.
    """
    P = np.asarray(polygon, dtype=float)
    edge = np.roll(P, -1, axis=0) - P
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)  # outward for counter-clockwise
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    vertex = normal + np.roll(normal, 1, axis=0)
    vertex /= np.maximum(np.linalg.norm(vertex, axis=1, keepdims=True), 1e-300)
    Q = P - distance * vertex
    Q[:, 0] = np.where(P[:, 0] == 0, 0.0, np.maximum(Q[:, 0], 0.0))
    return Q


def centred_on_samples(profile, rh):
    """The profile with its surfaces moved onto the middle of the surface samples.

    The section is traced around the occupancy of the samples, so scan noise
    puts its boundary at the outside of their spread: every surface moves
    out by about the noise, the wall thickens and the cavity shrinks. The
    median signed depth of the samples under the boundary measures that
    shift; the section is moved back by it.

    Parameters
    ----------
    profile : Profile
    rh : (n, 2) float
        Surface samples (radius, height) in the profile's half-plane.

    Returns
    -------
    Profile
    """
    P = profile.polygon
    step = 0.25 * profile.pixel
    edge = np.roll(P, -1, axis=0) - P
    count = np.maximum(1, np.ceil(np.linalg.norm(edge, axis=1) / step).astype(int))
    which, local = ragged_ranges(count)
    t = local / count[which]
    dense = P[which] + t[:, None] * edge[which]
    normal = np.stack([edge[which, 1], -edge[which, 0]], axis=1)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    distance, nearest = cKDTree(dense).query(rh)
    near = distance < 3 * profile.pixel
    if near.sum() < 100:
        return profile
    depth = np.einsum("ij,ij->i", dense[nearest[near]] - rh[near], normal[nearest[near]])
    shift = float(np.median(depth))
    if abs(shift) < 0.02 * profile.pixel:
        return profile
    polygon = offset_polygon(P, shift)
    return replace(profile, polygon=polygon,
                   height_range=np.array([polygon[:, 1].min(), polygon[:, 1].max()]),
                   notes=[*profile.notes, f"moved the section's surfaces {shift:.3g} inward, "
                          "onto the middle of the surface samples (scan noise)"])


def _patches(V, weights, n_patches, rng):
    """Label (n,) of the nearest of `n_patches` well-spread supporting vertices."""
    on = np.flatnonzero(weights > 0)
    seeds = on[farthest_point_sampling(V[on], min(n_patches, len(on)), rng=rng)]
    _, label = cKDTree(V[seeds]).query(V)
    return label, len(seeds)


def fit_rim_circle(P, N, polygon, top, wall, side, n_independent):
    """Radius of the rim's outer or inner surface from its arc, about a free centre.

    The surface samples within a wall thickness of the top on the wall
    (normals mostly radial) and on the given side of the middle of the
    section are fitted with a cone cut: a circle in the plane perpendicular
    to the axis whose radius varies linearly with height, centre (cx, cy)
    free.

    Parameters
    ----------
    P, N : (n, 3) float
        Surface samples and their unit normals, upright (axis +Z through the origin).
    polygon : (k, 2) float
        The section (r, h) in the same frame: its middle at each height
        tells the outer surface's samples from the inner's (whatever the
        faces' winding).
    top, wall : float
        Height of the top of the section and the wall thickness.
    side : {"outer", "inner"}
    n_independent : int
        Independent measurements behind the samples (the mesh vertices on
        that surface in the band): the samples interpolate the vertices, so
        their errors are not independent.

    Returns
    -------
    radius : float
        The widest outer (narrowest inner) radius over the band; NaN when
        the arc has too few samples.
    sd : float
        Its standard deviation from the fit's covariance.
    """
    z = P[:, 2]
    rho = np.maximum(np.hypot(P[:, 0], P[:, 1]), 1e-300)
    n_r = (N[:, 0] * P[:, 0] + N[:, 1] * P[:, 1]) / rho
    band = np.flatnonzero((np.abs(n_r) > 0.5) & (z >= top - wall) & (z <= top))
    if len(band) < 50:
        return np.nan, np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # heights off the section: NaN
        r_out, r_cav = outline_and_cavity(polygon, z[band])
    middle = 0.5 * (r_out + r_cav)
    keep = rho[band] > middle if side == "outer" else rho[band] < middle
    on = band[keep & np.isfinite(r_out)]
    if len(on) < 50:
        return np.nan, np.nan
    xy, zz = P[on, :2], z[on]
    z_mid, half = 0.5 * (zz.min() + zz.max()), 0.5 * (zz.max() - zz.min())

    def residual(q):
        return np.hypot(xy[:, 0] - q[0], xy[:, 1] - q[1]) - q[2] - q[3] * (zz - z_mid)

    fit = least_squares(residual, [0.0, 0.0, float(np.median(rho[on])), 0.0], method="lm")
    dof = max(len(zz) - 4, 1)
    sigma2 = float(fit.fun @ fit.fun) / dof
    try:
        cov = np.linalg.inv(fit.jac.T @ fit.jac) * sigma2
    except np.linalg.LinAlgError:
        return np.nan, np.nan
    cov *= len(zz) / max(min(n_independent, len(zz)), 1)
    sign = 1.0 if side == "outer" else -1.0
    # Widest (narrowest) radius over the band: at the end where the cone is widest (narrowest).
    end = sign * (1.0 if fit.x[3] >= 0 else -1.0) * half
    g = np.array([0.0, 0.0, 1.0, end])
    return float(fit.x[2] + fit.x[3] * end), float(np.sqrt(max(g @ cov @ g, 0.0)))


class _Reader:
    """Reads the figures of a piece about a given axis (one fit of the bootstrap)."""

    def __init__(self, V, F, support_mask, up, n_samples):
        self.V, self.F, self.mask, self.up, self.n_samples = V, F, support_mask, up, n_samples
        self.F_on = F if support_mask is None else F[support_mask[F].all(axis=1)]

    def read(self, axis, rng, *, rim=None, base=None):
        up = axis.direction if axis.direction @ self.up > 0 else -axis.direction
        A = upright_transform(self.V, axis, up)
        U = self.V @ A[:3, :3].T + A[:3, 3]
        upright_axis = Axis([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        profile = extract_profile(U, self.F, upright_axis, self.mask, rng=rng,
                                  n_samples=self.n_samples)
        P, N = sample_surface(U, self.F_on, SURFACE_SAMPLES, rng)
        r, h, _, _ = to_half_plane(P, N, upright_axis)
        profile = centred_on_samples(profile, np.stack([r, h], axis=1))
        top, bottom = float(profile.polygon[:, 1].max()), float(profile.polygon[:, 1].min())
        wall = profile.wall_thickness
        if rim is None:
            rim = self.rim_present(U, top, wall)
        if base is None:
            base = profile.has_base
        values, reasons, neck = section_figures(profile.polygon, wall, rim=rim, base=base)
        if not (rim and base):
            # The section's ends are closed across the breaks: the surface's extent is truer.
            z = U[np.unique(self.F_on), 2]
            values["height"] = float(z.max() - z.min())
        base_radius = values.get("base_diameter", 0.0) / 2 or None
        values["rim_eve"], values["base_eve"] = mesh_eve(
            U, self.F_on, top, bottom, wall, rim=rim, base=base, base_radius=base_radius)
        fit_sd = {}
        if rim and values["rim_eve"] < ARC_FIT_BELOW_EVE:
            used = np.unique(self.F_on)
            # The surface's own top: the traced section reaches a pixel beyond it.
            surface_top = float(U[used, 2].max())
            in_band = int(np.sum(U[used, 2] >= surface_top - wall))
            for side in ("outer", "inner"):
                name = f"rim_diameter_{side}"
                if name not in values:
                    continue
                # Each surface holds about half of the band's vertices.
                radius, sd = fit_rim_circle(P, N, profile.polygon, surface_top, wall, side,
                                            in_band // 2)
                # An axis off by a fraction of a wall thickness moves the profile's reading
                # by about as much; an arc further off than a wall thickness is a failed fit
                # (a flaring lip, too few samples), not a better axis.
                if np.isfinite(radius) and abs(2 * radius - values[name]) <= 2 * wall:
                    # The two readings differ by how far the axis is off across the arc.
                    fit_sd[name] = float(np.hypot(2 * sd, abs(2 * radius - values[name]) / 1.96))
                    values[name] = 2 * radius
        return values, reasons, neck, rim, base, profile, A, fit_sd

    def rim_present(self, U, top, wall):
        axis = Axis([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        start, span = face_angle_intervals(U, self.F_on, axis)
        piece = angular_coverage(start, span)
        at_top = U[self.F_on, 2].max(axis=1) >= top - wall
        top_cover = angular_coverage(start[at_top], span[at_top])
        return top_cover >= max(RIM_MIN_COVERAGE, RIM_SHARE_OF_PIECE * piece)


def measure(V, F, axis: Axis, support_mask=None, *, units="mm", refits=8, rng=None,
            n_samples=100_000, progress=None):
    """Measure a (partial) vessel about its axis.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in `units`.
    F : (m, 3) int
        Triangles.
    axis : Axis
        The generator axis (e.g. `core.detect.detect_axis(...).axis`).
    support_mask : (n,) bool, optional
        Vertices on the symmetric support (handles and strays left out);
        None uses the whole mesh.
    units : str
        Unit of the coordinates. Known lengths (mm, cm, m, in, ...) give
        volumes in litres, others the cubed unit.
    refits : int
        Axis refits on resampled support for the +/- (0: +/- from the
        profile resolution only).
    rng : None, int or numpy.random.Generator
    n_samples : int
        Surface samples for each profile extraction.
    progress : callable, optional
        `progress(fraction, message)`.

    Returns
    -------
    Measurements

    Raises
    ------
    ValueError
        Bad mesh, support mask or too little support for a profile.
    """
    rng = np.random.default_rng(rng)
    if not isinstance(axis, Axis):
        raise ValueError("measure needs an Axis (see core.detect.detect_axis)")
    if not isinstance(units, str) or not units.strip():
        raise ValueError("units must be a non-empty name, e.g. mm")
    Vc, Fc, mask = _clean_mesh_and_mask(V, F, support_mask)

    report(progress, 0.0, "orienting")
    section = extract_profile(Vc, Fc, axis, mask, rng=rng, n_samples=max(n_samples // 2, 20_000))
    orientation = orient(Vc, Fc, axis, mask, profile=section)
    reader = _Reader(Vc, Fc, mask, orientation.up, n_samples)
    report(progress, 0.05, "reading the profile")
    values, reasons, neck, rim, base, profile, _, fit_sd = reader.read(axis, rng)
    fits = []
    if refits > 0:
        fits = _refit_values(Vc, Fc, mask, axis, orientation.up, refits, n_samples, rng,
                             sub_progress(progress, 0.15, 1.0), rim=rim, base=base)
    report(progress, 1.0, "done")

    figures = _figures(values, fits, fit_sd, resolution_floors(values, profile.pixel), units,
                       whole_vessel=bool(rim and base))
    body = _has_body(profile, rim, base)
    parts = [p for p, present in (("rim", rim), ("neck", neck), ("body", body), ("base", base))
             if present]
    notes = list(profile.notes)
    notes.append(f"up decided by the {orientation.decided_by}")
    if refits > 0 and len(fits) < refits:
        notes.append(f"{refits - len(fits)} of {refits} refits gave no profile")
    return Measurements(figures=figures, reasons=reasons, parts=parts, orientation=orientation,
                        units=units, profile=profile, refits=len(fits),
                        notes=notes)


def _clean_mesh_and_mask(V, F, support_mask):
    """The validated mesh (Vc, Fc) and the support mask carried onto it (or None)."""
    n_input = len(np.asarray(V))
    clean = validate_mesh(V, F)
    if support_mask is None:
        return clean.V, clean.F, None
    given = np.asarray(support_mask, dtype=bool).ravel()
    if len(given) != n_input:
        raise ValueError(f"support_mask has {len(given)} entries but the mesh has "
                         f"{n_input} vertices")
    return clean.V, clean.F, values_on_clean(given, clean.vertex_map, len(clean.V))


def _refit_values(Vc, Fc, mask, axis, up, refits, n_samples, rng, progress, *, rim, base):
    """The section figures read about `refits` axes refitted on patch-resampled support.

    Returns a list of dicts like `section_figures`'s values, one per refit
    that gave a profile.
    """
    diag, _ = mesh_scale(Vc)
    normals = vertex_normals(Vc, Fc)
    area = vertex_areas(Vc, Fc)
    support = area if mask is None else area * mask
    label, n_patches = _patches(Vc, support, PATCHES, rng)
    refit_reader = _Reader(Vc, Fc, mask, up, max(n_samples // 2, 20_000))
    fits = []
    for k in range(refits):
        report(progress, k / refits, f"refit {k + 1} of {refits}")
        weight = rng.poisson(1.0, n_patches)[label] * support
        refit = refine_axis(Vc, normals, axis, weight, scale=diag, rng=rng)
        try:
            fits.append(refit_reader.read(refit, rng, rim=rim, base=base)[0])
        except ValueError:
            continue  # a resampled support too thin for a profile: that refit says nothing
    return fits


def _figures(values, fits, fit_sd, floors, units, *, whole_vessel):
    """Each measured value with its +/- (refit spread and profile fit, at least `floors`)."""
    vol_name, vol_factor = volume_unit(units)
    figures = {}
    for name, value in values.items():
        if name.endswith("_height"):
            continue
        spread = [fit[name] for fit in fits if name in fit]
        if len(spread) >= 2:
            # Few refits: the Student-t quantile, not the normal one.
            refit_half = float(student_t.ppf(0.975, len(spread) - 1) * np.std(spread, ddof=1))
        else:
            refit_half = 0.0
        fit_half = 1.96 * fit_sd.get(name, 0.0)
        plusminus = max(float(np.hypot(refit_half, fit_half)), floors[name])
        extra = {}
        if name in ("max_diameter", "neck_diameter"):
            extra["height"] = values[f"{name}_height"]
        if name == "height":
            extra["whole_vessel"] = whole_vessel
        if name in VOLUME_FIGURES:
            figures[name] = Figure(value * vol_factor, plusminus * vol_factor, vol_name)
        elif name in SHARE_FIGURES:
            figures[name] = Figure(value, plusminus, "share")
        else:
            figures[name] = Figure(value, plusminus, units, extra)
    return figures


def resolution_floors(values, pixel):
    """The smallest +/- of each figure: what the profile's resolution allows.

    The traced section is good to about half a pixel on each surface
    (`benchmarks/measure_accuracy.py`), so a height or a thickness to half a
    pixel, a diameter to a pixel, a volume to half a pixel over its bounding
    surface (its height and mean radius give that area); an EVE to one
    percentage point.
    """
    floors = {}
    height = values["height"]
    for name, value in values.items():
        if name in SHARE_FIGURES:
            floors[name] = 0.01
        elif name in VOLUME_FIGURES:
            r_mean = np.sqrt(value / (np.pi * height))
            floors[name] = 0.5 * pixel * (2 * value / r_mean + 2 * value / height)
        elif "diameter" in name:
            floors[name] = pixel
        else:
            floors[name] = 0.5 * pixel
    return floors


def _has_body(profile, rim, base):
    """Wall present beyond the rim and base bands."""
    top, bottom = profile.polygon[:, 1].max(), profile.polygon[:, 1].min()
    wall = profile.wall_thickness
    return (top - 2 * wall * rim) - (bottom + 2 * wall * base) > 2 * wall
