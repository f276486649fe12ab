"""A vessel profile drawn in the archaeological convention, as SVG.

The vertical axis of revolution is a dash-dot line. To its right, the wall
section (the profile polygon) is filled black, which shows the interior
contour and the wall thickness; to its left, the exterior outline (the
silhouette of the outer wall, mirrored), as a line drawing. A scale bar in
the mesh's units and an optional title complete the drawing.
"""

from __future__ import annotations

from xml.sax.saxutils import escape

import numpy as np

from .profile import Profile

DRAWING_SIZE = 480.0  # user units of the largest side of the vessel in the drawing
MARGIN = 40.0


def exterior_outline(polygon, n_heights=400):
    """The outer silhouette r_out(h) of a section: its largest radius at each height.

    Parameters
    ----------
    polygon : (k, 2) float
        Closed section (r, h).

    Returns
    -------
    (p, 2) float
        Points (r_out, h), from the bottom up.
    """
    P = np.asarray(polygon, dtype=float)
    Q = np.roll(P, -1, axis=0)
    lo, hi = P[:, 1].min(), P[:, 1].max()
    heights = np.linspace(lo, hi, n_heights)
    # Nudge the end heights inside so that the horizontal lines meet the edges.
    eps = 1e-9 * max(hi - lo, 1e-12)
    heights[0] += eps
    heights[-1] -= eps
    h0, h1 = P[:, 1][None, :], Q[:, 1][None, :]
    H = heights[:, None]
    crosses = (np.minimum(h0, h1) <= H) & (np.maximum(h0, h1) >= H) & (h0 != h1)
    t = np.where(crosses, (H - h0) / np.where(h0 != h1, h1 - h0, 1.0), 0.0)
    r = np.where(crosses, P[:, 0][None, :] + t * (Q[:, 0] - P[:, 0])[None, :], -np.inf)
    r_out = r.max(axis=1)
    ok = np.isfinite(r_out)
    return np.stack([r_out[ok], heights[ok]], axis=1)


def nice_length(target):
    """A round length (1, 2 or 5 times a power of ten) not above `target`."""
    power = 10.0 ** np.floor(np.log10(target))
    for step in (5.0, 2.0, 1.0):
        if step * power <= target:
            return step * power
    return power


def format_length(x):
    return f"{x:g}"


def profile_svg(profile, *, units="mm", title=None):
    """Draw a profile as an SVG document.

    Parameters
    ----------
    profile : Profile
        The profile (`core.profile.extract_profile`).
    units : str
        Name of the mesh's length unit, for the scale bar.
    title : str, optional
        Title written above the drawing.

    Returns
    -------
    str
        A complete, well-formed SVG document.
    """
    if not isinstance(profile, Profile):
        raise ValueError("profile_svg needs a Profile (see core.profile.extract_profile)")
    P = np.asarray(profile.polygon, dtype=float)
    r_max = float(P[:, 0].max())
    h_lo, h_hi = float(P[:, 1].min()), float(P[:, 1].max())
    extent = max(2 * r_max, h_hi - h_lo)
    if not extent > 0:
        raise ValueError("the profile has no extent to draw")
    k = DRAWING_SIZE / extent

    title_space = 30.0 if title else 0.0
    bar_space = 50.0
    width = 2 * r_max * k + 2 * MARGIN
    height = (h_hi - h_lo) * k + 2 * MARGIN + title_space + bar_space
    cx = MARGIN + r_max * k
    top = MARGIN + title_space

    def xy(r, h):
        return cx + r * k, top + (h_hi - h) * k

    def path(points, close):
        coords = " L ".join(f"{x:.2f},{y:.2f}" for x, y in (xy(r, h) for r, h in points))
        return "M " + coords + (" Z" if close else "")

    outline = exterior_outline(P)
    # Exterior outline on the left: base line from the axis, the outer wall, rim line back.
    mirrored = np.concatenate(
        [[[0.0, outline[0, 1]]], outline * [-1.0, 1.0], [[0.0, outline[-1, 1]]]]
    )
    stroke = max(1.0, DRAWING_SIZE / 400)

    bar = nice_length(0.4 * extent)
    bar_y = top + (h_hi - h_lo) * k + 30.0
    bar_x0 = cx - 0.5 * bar * k
    bar_x1 = cx + 0.5 * bar * k
    ticks = "".join(
        f'<line x1="{x:.2f}" y1="{bar_y - 5:.2f}" x2="{x:.2f}" y2="{bar_y + 5:.2f}"/>'
        for x in np.linspace(bar_x0, bar_x1, 3)
    )
    axis_top, axis_bottom = top - 15.0, top + (h_hi - h_lo) * k + 15.0

    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.1f}" height="{height:.1f}" '
        f'viewBox="0 0 {width:.2f} {height:.2f}">',
        f"<desc>Vessel profile: section right of the axis, exterior left; "
        f"height {format_length(h_hi - h_lo)} {escape(units)}, wall about "
        f"{format_length(round(profile.wall_thickness, 6))} {escape(units)}</desc>",
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    if title:
        parts.append(
            f'<text id="title" x="{width / 2:.2f}" y="{MARGIN:.2f}" text-anchor="middle" '
            f'font-family="sans-serif" font-size="18">{escape(title)}</text>'
        )
    parts += [
        f'<path id="section" d="{path(P, True)}" fill="black" stroke="black" '
        f'stroke-width="{stroke / 2:.2f}" fill-rule="evenodd"/>',
        f'<path id="exterior" d="{path(mirrored, False)}" fill="none" stroke="black" '
        f'stroke-width="{stroke:.2f}" stroke-linejoin="round"/>',
        f'<line id="axis" x1="{cx:.2f}" y1="{axis_top:.2f}" x2="{cx:.2f}" y2="{axis_bottom:.2f}" '
        f'stroke="black" stroke-width="{stroke / 2:.2f}" stroke-dasharray="12,3,2,3"/>',
        f'<g id="scale-bar" stroke="black" stroke-width="{stroke:.2f}">'
        f'<line x1="{bar_x0:.2f}" y1="{bar_y:.2f}" x2="{bar_x1:.2f}" y2="{bar_y:.2f}"/>{ticks}'
        f'<text x="{cx:.2f}" y="{bar_y + 20:.2f}" text-anchor="middle" stroke="none" '
        f'font-family="sans-serif" font-size="12">{format_length(bar)} {escape(units)}</text></g>',
        "</svg>",
    ]
    return "\n".join(parts) + "\n"


def write_profile_svg(path, profile, *, units="mm", title=None):
    """Write `profile_svg(profile, units=units, title=title)` to the file `path`."""
    with open(path, "w", encoding="utf-8") as out:
        out.write(profile_svg(profile, units=units, title=title))
