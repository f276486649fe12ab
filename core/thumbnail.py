"""Thumbnails of a scan as PNG: two views, the surface coloured by its support, the axis drawn.

A depth-buffered point-splatting rasteriser in numpy (vertices and face
centroids, shaded by their normals) and a minimal PNG encoder on zlib: a
thumbnail of a 50k-vertex scan costs a few tens of milliseconds and needs no
image library, so it runs in every batch worker.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

# Support 1 (on the axially symmetric region) and 0 (handles, breaks, other).
SUPPORTED_RGB = np.array([38, 110, 190], dtype=float)
UNSUPPORTED_RGB = np.array([235, 125, 30], dtype=float)
# Without an axis the scan is drawn grey and no axis is drawn.
NO_AXIS_RGB = np.array([160, 160, 160], dtype=float)
AXIS_RGB = np.array([200, 20, 60], dtype=float)
BACKGROUND = 255
# The second view looks down on the first by this angle (degrees), so that
# the rim's circle and the axis' position inside it are both visible.
ELEVATION = 35.0
MARGIN = 0.06
# Where the axis lies behind the surface it is blended at this opacity.
HIDDEN_AXIS_ALPHA = 0.4
# Largest splat: (2 * MAX_SPLAT + 1) pixels square.
MAX_SPLAT = 3


def view_frames(V, axis=None):
    """Two orthographic camera frames for the scan.

    With an axis, the first view looks at the scan from the side its
    surface lies on, the axis vertical; the second looks down on that view
    by `ELEVATION` degrees. Without one, the principal directions of the
    vertices choose the views.

    Parameters
    ----------
    V : (n, 3) float
    axis : Axis, optional

    Returns
    -------
    list of two (3, 3) float
        Rows: screen right, screen up, toward the viewer.
    """
    centre = V.mean(axis=0)
    if axis is None:
        _, _, vt = np.linalg.svd(V - centre, full_matrices=False)
        up, toward = vt[0], vt[2]
    else:
        up = axis.direction
        offset = centre - axis.point
        toward = offset - (offset @ up) * up
        if np.linalg.norm(toward) < 1e-9 * max(1.0, np.linalg.norm(offset)):
            # The scan is centred on its axis: any side view will do.
            toward = np.cross(up, np.eye(3)[np.argmin(np.abs(up))])
        toward = toward / np.linalg.norm(toward)
    right = np.cross(up, toward)
    e = np.radians(ELEVATION)
    raised = (np.cos(e) * toward + np.sin(e) * up, -np.sin(e) * toward + np.cos(e) * up)
    return [np.array([right, up, toward]), np.array([right, raised[1], raised[0]])]


def _face_normals(V, F):
    N = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    length = np.linalg.norm(N, axis=1, keepdims=True)
    return N / np.where(length > 0, length, 1.0)


def _vertex_normals(V, F, face_normals):
    N = np.stack([np.bincount(F.ravel(), np.repeat(face_normals[:, k], 3), minlength=len(V))
                  for k in range(3)], axis=1)
    length = np.linalg.norm(N, axis=1, keepdims=True)
    return N / np.where(length > 0, length, 1.0)


def _samples(V, F, colours, edge_pixels, normals):
    """Points to splat, their normals (k, 3) and colours (k, 3), about a pixel apart.

    Vertices, plus face centroids where edges are longer than the largest
    splat; a deterministic subset of the vertices where many fall on one pixel.
    `normals` is the pair (vertex normals (n, 3), face normals (m, 3)).
    """
    points, (normals, face_normals) = V, normals
    if edge_pixels > 2 * MAX_SPLAT + 1:
        points = np.concatenate([V, V[F].mean(axis=1)])
        normals = np.concatenate([normals, face_normals])
        colours = np.concatenate([colours, colours[F].mean(axis=1)])
    elif edge_pixels < 0.5:
        keep = np.random.default_rng(0).random(len(V)) < (2 * edge_pixels) ** 2
        points, normals, colours = points[keep], normals[keep], colours[keep]
    return points, normals, colours


def _rasterise(V, F, colours, normals, frame, size, edge):
    """One view: image (size, size, 3) float, depth (size, size), and the screen mapping."""
    extent = V @ frame[:2].T
    low, high = extent.min(axis=0), extent.max(axis=0)
    scale = size * (1 - 2 * MARGIN) / max(float((high - low).max()), 1e-12)
    middle = (low + high) / 2

    def to_pixels(xyz):
        col = (xyz[:, 0] - middle[0]) * scale + size / 2
        row = size / 2 - (xyz[:, 1] - middle[1]) * scale
        return np.floor(col).astype(np.int64), np.floor(row).astype(np.int64)

    points, normals, colours = _samples(V, F, colours, edge * scale, normals)
    screen = points @ frame.T
    # Square splats about an edge wide close the gaps between the samples.
    half = int(np.clip(np.round(0.5 * edge * scale), 1, MAX_SPLAT))
    col, row = to_pixels(screen)
    shade = 0.3 + 0.7 * np.abs(normals @ frame[2])
    rgb = colours * shade[:, None]
    offsets = np.arange(-half, half + 1)
    dc, dr = (a.ravel() for a in np.meshgrid(offsets, offsets))
    c = (col[:, None] + dc[None, :]).ravel()
    r = (row[:, None] + dr[None, :]).ravel()
    source = np.repeat(np.arange(len(points)), len(dc))
    inside = (c >= 0) & (c < size) & (r >= 0) & (r < size)
    pixel, source = (r * size + c)[inside], source[inside]
    # Depth buffer: the nearest sample's rank (0 = nearest to the viewer) per pixel.
    by_depth = np.argsort(-screen[:, 2], kind="stable")
    rank = np.empty(len(points), dtype=np.int64)
    rank[by_depth] = np.arange(len(points))
    nearest = np.full(size * size, len(points), dtype=np.int64)
    np.minimum.at(nearest, pixel, rank[source])
    covered = np.flatnonzero(nearest < len(points))
    winner = by_depth[nearest[covered]]
    image = np.full((size * size, 3), float(BACKGROUND))
    depth = np.full(size * size, -np.inf)
    image[covered] = rgb[winner]
    depth[covered] = screen[winner, 2]
    return image.reshape(size, size, 3), depth.reshape(size, size), to_pixels


def _draw_axis(image, depth, frame, to_pixels, axis, V):
    """Draw the axis line over the extent of the scan, fainter where the surface hides it."""
    size = image.shape[0]
    along = (V - axis.point) @ axis.direction
    reach = along.max() - along.min()
    t = np.linspace(along.min() - 0.1 * reach, along.max() + 0.1 * reach, 4 * size)
    line = (axis.point + t[:, None] * axis.direction) @ frame.T
    col, row = to_pixels(line)
    for dc, dr in [(0, 0), (1, 0), (0, 1), (1, 1)]:
        c, r = col + dc, row + dr
        inside = (c >= 0) & (c < size) & (r >= 0) & (r < size)
        c, r, z = c[inside], r[inside], line[inside, 2]
        alpha = np.where(z >= depth[r, c], 1.0, HIDDEN_AXIS_ALPHA)[:, None]
        image[r, c] = alpha * AXIS_RGB + (1 - alpha) * image[r, c]


def render_thumbnail(V, F, support=None, axis=None, *, size=220):
    """Two views of a scan side by side, coloured by support, with the axis.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    support : (n,) float, optional
        Symmetric support in [0, 1]: blue on the symmetric region, orange off
        it. Without it (or without an axis) the scan is grey.
    axis : Axis, optional
        Drawn as a red line; also orients the views.
    size : int
        Height of the image and width of each view, in pixels.

    Returns
    -------
    (size, 2 * size + 1, 3) uint8
        RGB image; a grey column separates the views.
    """
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if axis is None or support is None:
        colours = np.tile(NO_AXIS_RGB, (len(V), 1))
    else:
        s = np.clip(np.asarray(support, dtype=float), 0, 1)[:, None]
        colours = s * SUPPORTED_RGB + (1 - s) * UNSUPPORTED_RGB
    edge = float(np.linalg.norm(V[F[:, 1]] - V[F[:, 0]], axis=1).mean())
    face_normals = _face_normals(V, F)
    normals = (_vertex_normals(V, F, face_normals), face_normals)  # the same for both views
    views = []
    for frame in view_frames(V, axis):
        image, depth, to_pixels = _rasterise(V, F, colours, normals, frame, size, edge)
        if axis is not None:
            _draw_axis(image, depth, frame, to_pixels, axis, V)
        views.append(image)
    separator = np.full((size, 1, 3), 200.0)
    return np.clip(np.concatenate([views[0], separator, views[1]], axis=1), 0, 255).astype(np.uint8)


def png_bytes(image):
    """Encode an RGB image as PNG.

    Parameters
    ----------
    image : (h, w, 3) uint8

    Returns
    -------
    bytes
    """
    image = np.ascontiguousarray(image, dtype=np.uint8)
    h, w, _ = image.shape
    # Filter type 0 (none) before each row; zlib does the compression.
    raw = np.concatenate([np.zeros((h, 1), np.uint8), image.reshape(h, 3 * w)], axis=1)

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + chunk(b"IEND", b""))

