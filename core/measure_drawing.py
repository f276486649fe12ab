"""The profile drawing (`core.profile_svg`) annotated with dimension lines, as SVG.

Around the archaeological drawing (section right of the axis, exterior
left, rim at the top, scale bar) this adds, in the drawing's scale: the rim
diameter above the rim, the maximum diameter above that (with extension
lines down to the widest point), the height on the left, and the wall
thickness across the wall on the right, each labelled with its value and
+/- in the mesh's units.
"""

from __future__ import annotations

import re
from xml.sax.saxutils import escape

import numpy as np

from .measure import Measurements, outline_and_cavity
from .profile_svg import DRAWING_SIZE, MARGIN, profile_svg

# Extra room around the base drawing for the dimension lines and their labels.
ROOM_LEFT, ROOM_TOP, ROOM_RIGHT = 70.0, 60.0, 170.0
TITLE_SPACE = 30.0
FONT = 'font-family="sans-serif" font-size="12"'


def _label(figure, prefix=""):
    # The +/- to two significant digits, the value to the same decimals.
    digits = int(np.clip(1 - np.floor(np.log10(max(figure.plusminus, 1e-300))), 0, 6))
    return (f"{prefix}{figure.value:.{digits}f} \u00b1 {figure.plusminus:.{digits}f} "
            f"{escape(figure.unit)}")


def _arrow_line(x0, y0, x1, y1, stroke):
    """A dimension line with a short tick across each end."""
    dx, dy = x1 - x0, y1 - y0
    length = max(np.hypot(dx, dy), 1e-9)
    nx, ny = -dy / length * 5, dx / length * 5
    return (f'<line x1="{x0:.2f}" y1="{y0:.2f}" x2="{x1:.2f}" y2="{y1:.2f}"/>'
            f'<line x1="{x0 - nx:.2f}" y1="{y0 - ny:.2f}" x2="{x0 + nx:.2f}" '
            f'y2="{y0 + ny:.2f}" stroke-width="{stroke:.2f}"/>'
            f'<line x1="{x1 - nx:.2f}" y1="{y1 - ny:.2f}" x2="{x1 + nx:.2f}" '
            f'y2="{y1 + ny:.2f}" stroke-width="{stroke:.2f}"/>')


def _text_elements(labels, title, total_width):
    """SVG <text> elements of the dimension labels (x, y, anchor, words) and the title."""
    text = []
    for tx, ty, anchor, words in labels:
        if anchor == "middle rotate":
            text.append(f'<text x="{tx:.2f}" y="{ty:.2f}" text-anchor="middle" {FONT} '
                        f'transform="rotate(-90 {tx:.2f} {ty:.2f})">{words}</text>')
        else:
            text.append(f'<text x="{tx:.2f}" y="{ty:.2f}" text-anchor="{anchor}" {FONT}>'
                        f'{words}</text>')
    if title:
        text.append(f'<text id="title" x="{total_width / 2:.2f}" '
                    f'y="{MARGIN:.2f}" text-anchor="middle" font-family="sans-serif" '
                    f'font-size="18">{escape(title)}</text>')
    return text


class _Page:
    """Where the base drawing puts a point (r, h) of the section, in the page's user units.

    Parameters
    ----------
    P : (k, 2) float
        The section (r, h).
    room_top : float
        Space above the base drawing (dimension lines and the title).
    """

    def __init__(self, P, room_top):
        self.r_max = float(P[:, 0].max())
        self.h_lo, self.h_hi = float(P[:, 1].min()), float(P[:, 1].max())
        self.k = DRAWING_SIZE / max(2 * self.r_max, self.h_hi - self.h_lo)
        self.cx = ROOM_LEFT + MARGIN + self.r_max * self.k
        self.top = room_top + MARGIN
        self.stroke = max(1.0, DRAWING_SIZE / 400)

    def x(self, r):
        return self.cx + r * self.k

    def y(self, h):
        return self.top + (self.h_hi - h) * self.k


# One dimension each: (SVG lines, labels as (x, y, anchor, words)).

def _rim_dimension(page, rim):
    yy = page.y(page.h_hi) - 18
    half = rim.value / 2
    return ([_arrow_line(page.x(-half), yy, page.x(half), yy, page.stroke)],
            [(page.cx, yy - 5, "middle", _label(rim, "rim \u2300 "))])


def _widest_dimension(page, widest):
    yy = page.y(page.h_hi) - 48
    half = widest.value / 2
    at = page.y(widest.extra["height"] + page.h_lo)
    lines = [_arrow_line(page.x(-half), yy, page.x(half), yy, page.stroke)]
    for side in (-half, half):
        lines.append(f'<line x1="{page.x(side):.2f}" y1="{yy:.2f}" x2="{page.x(side):.2f}" '
                     f'y2="{at:.2f}" stroke-width="{page.stroke / 3:.2f}" '
                     f'stroke-dasharray="3,3"/>')
    return lines, [(page.cx, yy - 5, "middle", _label(widest, "max \u2300 "))]


def _height_dimension(page, tall):
    xx = page.x(-page.r_max) - 30
    bottom, top = page.y(page.h_lo), page.y(page.h_hi)
    return ([_arrow_line(xx, bottom, xx, top, page.stroke)],
            [(xx - 8, (bottom + top) / 2, "middle rotate", _label(tall, "H "))])


def _wall_dimension(page, P, wall):
    """Across the wall at mid-height of the section, where it has an inside (else nothing)."""
    heights = np.linspace(page.h_lo, page.h_hi, 201)[1:-1]
    r_out, r_cav = outline_and_cavity(P, heights)
    usable = np.flatnonzero(r_cav > 0)
    if not len(usable):
        return [], []
    i = usable[np.argmin(np.abs(heights[usable] - 0.5 * (page.h_lo + page.h_hi)))]
    yy = page.y(heights[i])
    x, stroke = page.x, page.stroke
    # White across the black section, so that it shows.
    lines = [f'<g stroke="white">{_arrow_line(x(r_cav[i]), yy, x(r_out[i]), yy, stroke / 2)}</g>',
             f'<line x1="{x(r_out[i]):.2f}" y1="{yy:.2f}" x2="{x(page.r_max) + 12:.2f}" '
             f'y2="{yy:.2f}" stroke-width="{stroke / 3:.2f}"/>']
    return lines, [(x(page.r_max) + 16, yy + 4, "start", _label(wall, "wall "))]


def measurement_svg(result: Measurements, *, title=None):
    """The annotated profile drawing of a measured piece.

    Parameters
    ----------
    result : Measurements
        From `core.measure.measure`.
    title : str, optional

    Returns
    -------
    str
        A complete SVG document.
    """
    if not isinstance(result, Measurements):
        raise ValueError("measurement_svg needs the result of core.measure.measure")
    profile = result.profile
    base = profile_svg(profile, units=result.units)  # the title goes above the dimensions
    opening = re.search(r"<svg [^>]*>", base)
    match = re.search(r'width="([0-9.]+)" height="([0-9.]+)"', opening.group(0))
    width, height = float(match.group(1)), float(match.group(2))
    inner = base[opening.end():base.rindex("</svg>")]

    P = np.asarray(profile.polygon, dtype=float)
    room_top = ROOM_TOP + (TITLE_SPACE if title else 0.0)
    page = _Page(P, room_top)
    lines, labels = [], []
    for name, dimension in (("rim_diameter_outer", _rim_dimension),
                            ("max_diameter", _widest_dimension),
                            ("height", _height_dimension),
                            ("wall_thickness_median",
                             lambda page, figure: _wall_dimension(page, P, figure))):
        figure = result.figures.get(name)
        if figure is not None:
            new_lines, new_labels = dimension(page, figure)
            lines += new_lines
            labels += new_labels

    stroke = page.stroke
    text = _text_elements(labels, title, width + ROOM_LEFT + ROOM_RIGHT)
    total_w, total_h = width + ROOM_LEFT + ROOM_RIGHT, height + room_top
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.1f}" height="{total_h:.1f}" '
        f'viewBox="0 0 {total_w:.2f} {total_h:.2f}">',
        '<rect width="100%" height="100%" fill="white"/>',
        f'<g id="drawing" transform="translate({ROOM_LEFT:.2f},{room_top:.2f})">{inner}</g>',
        f'<g id="dimensions" stroke="black" stroke-width="{stroke / 2:.2f}" fill="none">'
        + "".join(lines) + "</g>",
        '<g id="dimension-labels" fill="black">' + "".join(text) + "</g>",
        "</svg>",
    ]) + "\n"
