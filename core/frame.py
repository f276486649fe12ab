"""Normalised coordinates: the mesh centred on its bounding box and scaled to unit diagonal.

Every analysis stage works in this frame and maps its results back, so a
scan in georeferenced metres (offsets of 1e6 and more) or in micrometres
behaves exactly as the same scan near the origin: tolerances, grid cells
and solver residuals all see lengths of order one. The map is a translation
and a uniform scale, so directions and angles are unchanged.
"""

from __future__ import annotations

import numpy as np

from .axis import Axis
from .meshutil import coordinate_range


class UnitFrame:
    """Centre and scale of a point set, and the maps to and from its unit frame.

    ``unit = (x - centre) / scale`` with `centre` the bounding-box centre and
    `scale` the bounding-box diagonal, so the points fit in a box of unit
    diagonal around the origin.

    Parameters
    ----------
    V : (n, 3) float
        Finite vertex positions.
    F : (m, 3) int, optional
        Faces; if given (and valid), only the vertices they use define the
        frame, so a stray unreferenced vertex cannot shrink the mesh to a dot.

    Attributes
    ----------
    centre : (3,) float
    scale : float
        Bounding-box diagonal in input units (1.0 if all points coincide,
        which the validator refuses anyway).
    """

    def __init__(self, V, F=None):
        V = np.asarray(V, dtype=float)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
            raise ValueError(f"a frame needs an (n, 3) array of points; got shape {V.shape}")
        used = V
        if F is not None and np.size(F) > 0:
            F = np.asarray(F)
            if (F.ndim == 2 and np.issubdtype(F.dtype, np.integer) and F.min() >= 0
                    and F.max() < len(V)):
                referenced = np.zeros(len(V), dtype=bool)
                referenced[F.ravel()] = True
                if not referenced.all():
                    used = V[referenced]
        lo, hi = coordinate_range(used)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError("a frame needs finite coordinates")
        self.centre = 0.5 * (lo + hi)
        # Halve before subtracting so that extents near the float range cannot overflow.
        diag = 2.0 * float(np.linalg.norm(0.5 * hi - 0.5 * lo))
        self.scale = diag if diag > 0 and np.isfinite(diag) else 1.0

    # Points ---------------------------------------------------------------
    def to_unit(self, X):
        """Points (..., 3) in input units -> unit frame."""
        return (np.asarray(X, dtype=float) - self.centre) / self.scale

    def from_unit(self, X):
        """Points (..., 3) in the unit frame -> input units."""
        return np.asarray(X, dtype=float) * self.scale + self.centre

    # Lengths (a translation leaves them alone) ----------------------------
    def length_to_unit(self, d):
        """Lengths (any shape) in input units -> unit frame."""
        return np.asarray(d, dtype=float) / self.scale if np.ndim(d) else float(d) / self.scale

    def length_from_unit(self, d):
        """Lengths (any shape) in the unit frame -> input units."""
        return np.asarray(d, dtype=float) * self.scale if np.ndim(d) else float(d) * self.scale

    # Directions (a uniform scale leaves them alone) -----------------------
    @staticmethod
    def direction_to_unit(D):
        """Directions (..., 3): unchanged (returned as a float copy)."""
        return np.array(D, dtype=float)

    direction_from_unit = direction_to_unit

    # Axes -----------------------------------------------------------------
    def axis_to_unit(self, axis: Axis) -> Axis:
        """An axis in input units -> the same line in the unit frame."""
        return Axis(axis.direction, self.to_unit(axis.point))

    def axis_from_unit(self, axis: Axis) -> Axis:
        """An axis in the unit frame -> the same line in input units."""
        return Axis(axis.direction, self.from_unit(axis.point))

    def matrix_to_unit(self):
        """The map to the unit frame as a (4, 4) affine matrix (for `Axis.transformed`)."""
        A = np.eye(4) / self.scale
        A[:3, 3] = -self.centre / self.scale
        A[3, 3] = 1.0
        return A

    def matrix_from_unit(self):
        """The map from the unit frame as a (4, 4) affine matrix."""
        A = np.eye(4) * self.scale
        A[:3, 3] = self.centre
        A[3, 3] = 1.0
        return A

    def __repr__(self):
        return f"UnitFrame(centre={self.centre.tolist()}, scale={self.scale:g})"
