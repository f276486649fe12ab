"""TEMPORARY stand-in for the symmetric support (paper section 3.3), for extension tests only."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .axis import frame_from_axis
from .validate import validate_points


@dataclass
class SupportResult:
    values: np.ndarray
    mask: np.ndarray
    threshold: float


def symmetric_support(V, axis, *, lam=0.01, F=None):
    """Per-vertex support: points near each vertex's implicit circle, density-normalised."""
    V = validate_points(V)
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    band = lam * diag
    X = (V - axis.point) @ frame_from_axis(axis).T
    h, r = X[:, 1], np.hypot(X[:, 0], X[:, 2])
    ring = cKDTree(np.c_[h, r]).query_ball_point(np.c_[h, r], band, return_length=True)
    local = cKDTree(V).query_ball_point(V, band, return_length=True)
    coverage = ring / (local * np.maximum(r, band) / band)
    scale = np.percentile(coverage, 90)
    values = np.clip(coverage / scale, 0.0, 1.0) if scale > 0 else np.zeros(len(V))
    threshold = 0.5
    return SupportResult(values=values, mask=values >= threshold, threshold=threshold)
