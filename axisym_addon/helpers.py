"""The parts of the Blender layer that need neither bpy nor core: numpy only.

World/local conversion of points and axes, the axis Empty's matrix, the
support heat map, and the mapping from operator settings to core's
parameters. Kept apart so that they are tested without Blender, and free of
core's imports at import time so that enabling the extension stays fast
(`axis_matrix` imports numpy-only `core.meshutil` when first called).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

# Tuning parameters of core.detect.detect_axis shown in the redo panel; the
# operator properties carry the same names.
DETECT_PARAMETERS = (
    "samples",
    "k",
    "hypotheses",
    "ransac_threshold",
    "orientation_alpha",
    "orientation_beta",
    "orientation_min_size",
    "axial_alpha",
    "axial_beta",
    "axial_min_size",
    "support_lambda",
)

# core.detect.DEFAULT_PARAMETERS for those names, copied so that registering the
# operators does not import core (scipy and libigl take seconds to import);
# tests/test_addon_helpers.py checks that they agree.
DETECT_DEFAULTS = {
    "samples": 500,
    "k": 200,
    "hypotheses": 500,
    "ransac_threshold": 0.005,
    "orientation_alpha": 0.005,
    "orientation_beta": 0.01,
    "orientation_min_size": 10,
    "axial_alpha": 0.02,
    "axial_beta": 0.04,
    "axial_min_size": 5,
    "support_lambda": 0.01,
}
SUPPORT_MEASURE = "coverage"
SUPPORT_THRESHOLD = 0.5
# core.descriptors.DESCRIPTORS, in that order (checked by the same test).
DESCRIPTOR_NAMES = ("curvature", "iks", "hks", "wks")
# core.repair.mode_defaults(mode) for the options the panel shows (same test).
REPAIR_DEFAULTS = {
    "rotate": {"max_copies": 12, "max_distance": 0.01, "blend": True},
    "revolve": {"complete_base": False, "fit_to_surface": True},
}

# Heat map control points in sRGB, from no support (deep blue) through the
# threshold region (pale yellow) to full support (red): readable in Solid view
# and by viewers with red-green colour blindness (the ends differ in lightness).
_HEAT_STOPS = np.array([0.0, 0.35, 0.5, 0.65, 1.0])
_HEAT_SRGB = np.array(
    [
        [0.06, 0.10, 0.45],
        [0.25, 0.55, 0.90],
        [0.95, 0.93, 0.65],
        [0.98, 0.60, 0.20],
        [0.75, 0.08, 0.05],
    ]
)


def to_world(V, matrix):
    """Vertices `V` (n, 3) in object space mapped by the 4x4 `matrix` into world space."""
    M = np.asarray(matrix, dtype=float)
    return np.asarray(V, dtype=float) @ M[:3, :3].T + M[:3, 3]


def to_local(X, matrix):
    """Points `X` (n, 3) in world space mapped into the object space of `matrix` (4, 4)."""
    M = np.linalg.inv(np.asarray(matrix, dtype=float))
    return to_world(X, M)


def axis_to_local(direction, point, matrix):
    """A world axis (direction (3,), point (3,)) in the object space of `matrix` (4, 4).

    A line maps to a line under any affine map: the point is mapped as a
    point and the direction by the inverse linear part (then normalised).
    """
    M = np.linalg.inv(np.asarray(matrix, dtype=float))
    d = M[:3, :3] @ np.asarray(direction, dtype=float)
    return d / np.linalg.norm(d), to_world(np.asarray(point, dtype=float)[None], M)[0]


def axis_to_world(direction, point, matrix):
    """An axis in the object space of `matrix` (4, 4) as (direction (3,), point (3,)) in world."""
    M = np.asarray(matrix, dtype=float)
    d = M[:3, :3] @ np.asarray(direction, dtype=float)
    norm = np.linalg.norm(d)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError("the object is scaled to zero along its axis")
    return d / norm, to_world(np.asarray(point, dtype=float)[None], M)[0]


def axis_matrix(direction, point):
    """World matrix (4, 4) of an Empty at `point` whose local +Z is `direction`.

    The matrix is a pure rotation plus translation (unit scale), so the Empty's
    display size alone sets how long the arrow is drawn.
    """
    from ..core.meshutil import frame_from_direction  # numpy only, imported on first use

    R = frame_from_direction(direction)  # rows x, y (the direction), z; right-handed
    M = np.eye(4)
    # Columns -x, z, y: still right-handed, with the direction as the Empty's local +Z.
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = -R[0], R[2], R[1], point
    return M


def axis_from_matrix(matrix):
    """(direction (3,), point (3,)) of the axis an Empty with world `matrix` shows.

    The direction is the Empty's local +Z in world space, normalised, so that
    scaling the Empty does not matter; the point is its location.
    """
    M = np.asarray(matrix, dtype=float)
    z = M[:3, 2]
    norm = np.linalg.norm(z)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError("the axis Empty is scaled to zero along its Z axis")
    return z / norm, M[:3, 3].copy()


def srgb_to_linear(c):
    """sRGB-encoded values in [0, 1] to linear light (Blender stores colours linear)."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def heat_colors(values):
    """Linear RGBA colours (n, 4) for support `values` (n,) in [0, 1] (clipped)."""
    v = np.clip(np.nan_to_num(np.asarray(values, dtype=float)), 0.0, 1.0)
    rgb = np.stack([np.interp(v, _HEAT_STOPS, _HEAT_SRGB[:, c]) for c in range(3)], axis=1)
    return np.c_[srgb_to_linear(rgb), np.ones(len(v))].astype(np.float32)


def weight_levels(values, resolution=1000):
    """Group vertex indices by support rounded to 1/`resolution`.

    Vertex groups are filled one weight at a time; a thousand levels keep that
    to at most a thousand calls whatever the vertex count.

    Returns a list of (weight, indices (k,) int).
    """
    q = np.round(np.clip(np.asarray(values, dtype=float), 0.0, 1.0) * resolution).astype(int)
    order = np.argsort(q, kind="stable")
    levels, starts = np.unique(q[order], return_index=True)
    groups = np.split(order, starts[1:])
    return [(float(level) / resolution, idx) for level, idx in zip(levels, groups, strict=True)]


def detect_parameters(settings, is_set=None):
    """Keyword arguments for core's `detect_axis` from operator `settings`.

    Parameters
    ----------
    settings : mapping or object
        Values by operator property name (an operator itself works: the
        properties are read as attributes).
    is_set : callable, optional
        `is_set(name)` tells whether a tuning parameter was given (by a script
        or in the redo panel); the others are passed as None, which core
        replaces by the chosen method's own value.

    Returns
    -------
    dict
        `method`, `descriptor` (None: the method's own), `rng` (the seed) and
        the tuning parameters of `DETECT_PARAMETERS`.
    """
    get = settings.get if isinstance(settings, dict) else lambda name: getattr(settings, name)
    descriptor = get("descriptor").lower()
    params = {
        "method": get("method").lower(),
        "descriptor": None if descriptor == "default" else descriptor,
        "rng": int(get("seed")),
    }
    for name in DETECT_PARAMETERS:
        params[name] = get(name) if is_set is None or is_set(name) else None
    return params


# Repair options shown in the redo panel per mode; the operator properties carry
# core's names (a segments value of 0 means core's automatic choice).
REPAIR_OPTIONS = {
    "auto": ("max_copies", "blend", "segments", "complete_base", "fit_to_surface"),
    "rotate": ("max_copies", "max_distance", "blend"),
    "revolve": ("segments", "complete_base", "fit_to_surface"),
}


def repair_parameters(settings):
    """Keyword arguments for core's `repair` from operator `settings`.

    Parameters
    ----------
    settings : mapping or object
        Values by operator property name: `mode` ("AUTO", "ROTATE" or "REVOLVE"),
        `make_piece`, `seed` and the options of `REPAIR_OPTIONS` for the mode.

    Returns
    -------
    dict
        `mode`, `want_piece`, `rng`, `stitch` ("auto": the scan stitched to its fill, one
        closed solid where the scan is closed) and the chosen mode's options only.
    """
    get = settings.get if isinstance(settings, dict) else lambda name: getattr(settings, name)
    mode = get("mode").lower()
    params = {"mode": mode, "want_piece": bool(get("make_piece")), "rng": int(get("seed")),
              "stitch": "auto"}
    for name in REPAIR_OPTIONS[mode]:
        params[name] = get(name)
    if mode in ("auto", "revolve") and not params["segments"]:
        params["segments"] = None
    return params


def support_mask(weights, threshold=0.5):
    """(n,) bool: vertices whose support weight (NaN: not in the group) reaches `threshold`."""
    w = np.asarray(weights, dtype=float)
    return np.nan_to_num(w, nan=0.0) >= threshold


def anchor_on_axis(direction, point, X):
    """The point of the axis nearest to the centroid of `X` (n, 3): where the Empty sits."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    p = np.asarray(point, dtype=float)
    c = np.asarray(X, dtype=float).mean(axis=0)
    return p + np.dot(c - p, d) * d


def mesh_edges(F):
    """The edges of triangles F (m, 3), as Blender stores them.

    Returns
    -------
    edges : (e, 2) int32
        Each undirected edge once, (smaller, larger) vertex index.
    corner_edge : (3 m,) int32
        For corner j of triangle i (at 3 i + j), the edge from its vertex to
        the next corner's.
    """
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    a, b = F.ravel(), np.roll(F, -1, axis=1).ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    keys, corner_edge = np.unique(lo * (int(F.max(initial=0)) + 1) + hi, return_inverse=True)
    n = int(F.max(initial=0)) + 1
    edges = np.c_[keys // n, keys % n].astype(np.int32)
    return edges, corner_edge.astype(np.int32).ravel()


def write_atomically(path, write):
    """Call `write(temporary_path)`, then move the file to `path`: whole or not at all.

    The temporary file is beside `path` (same folder, same suffix, so that
    writers choosing the format by extension choose the right one) and is
    removed if `write` fails; an existing `path` is replaced only by a
    complete file.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"the folder {path.parent} does not exist")
    handle, temporary = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix,
                                         dir=path.parent)
    os.close(handle)
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
