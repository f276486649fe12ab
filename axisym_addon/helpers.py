"""The parts of the Blender layer that need neither bpy nor core: numpy only.

World-space conversion, the axis Empty's matrix, the support heat map, the
mapping from operator settings to core's parameters, and the worker thread
that runs core while Blender keeps drawing. Kept apart so that they are
tested without Blender.
"""

from __future__ import annotations

import threading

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


def axis_matrix(direction, point):
    """World matrix (4, 4) of an Empty at `point` whose local +Z is `direction`.

    The matrix is a pure rotation plus translation (unit scale), so the Empty's
    display size alone sets how long the arrow is drawn.
    """
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = x, y, z, point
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


def anchor_on_axis(direction, point, X):
    """The point of the axis nearest to the centroid of `X` (n, 3): where the Empty sits."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    p = np.asarray(point, dtype=float)
    c = np.asarray(X, dtype=float).mean(axis=0)
    return p + np.dot(c - p, d) * d


class BackgroundJob:
    """Run `function(*args, progress=callback, **kwargs)` in a worker thread.

    The main thread polls `fraction`, `message` and `done`; `cancel()` makes
    the next progress callback raise `cancel_error`, which the function (core
    code) lets through, ending the thread. `outcome()` returns the result or
    re-raises what the function raised.
    """

    def __init__(self, function, *args, cancel_error, **kwargs):
        self.fraction = 0.0
        self.message = "starting"
        self._cancel = threading.Event()
        self._cancel_error = cancel_error
        self._result = None
        self._error = None
        self._thread = threading.Thread(
            target=self._run, args=(function, args, kwargs), daemon=True
        )

    def _progress(self, fraction, message):
        if self._cancel.is_set():
            raise self._cancel_error("cancelled by the user")
        self.fraction, self.message = float(fraction), str(message)

    def _run(self, function, args, kwargs):
        try:
            self._result = function(*args, progress=self._progress, **kwargs)
        except BaseException as err:  # handed to the main thread by outcome()
            self._error = err

    def start(self):
        self._thread.start()
        return self

    def cancel(self):
        self._cancel.set()

    @property
    def cancelled(self):
        return self._cancel.is_set()

    @property
    def done(self):
        return not self._thread.is_alive()

    def join(self, timeout=None):
        self._thread.join(timeout)

    def outcome(self):
        """The function's return value; raises its exception instead if it raised."""
        if not self.done:
            raise RuntimeError("the job is still running")
        if self._error is not None:
            raise self._error
        return self._result
