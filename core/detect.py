"""TEMPORARY stand-in for axis detection (robust normal-line fit), for extension tests only."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import igl
import numpy as np
import scipy.linalg

from .axis import Axis
from .progress import report
from .support import symmetric_support
from .validate import validate_mesh


@dataclass
class DetectionResult:
    axis: Axis | None
    reason: str | None
    confidence: float
    support: np.ndarray
    support_mask: np.ndarray
    support_threshold: float
    timings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def to_json(self):
        return {"axis": None if self.axis is None else self.axis.to_dict(),
                "reason": self.reason, "confidence": self.confidence}


def _line_fit(V, N, w):
    L = np.c_[N, np.cross(V, N)]
    M = (L * w[:, None]).T @ L
    D = np.diag([0.0, 0, 0, 1, 1, 1])
    vals, vecs = scipy.linalg.eigh(M, D + 1e-12 * np.eye(6))
    x = vecs[:, np.argmin(vals)]
    c_bar, c = x[:3], x[3:]
    point = np.cross(c, c_bar) / np.dot(c, c)
    return Axis(c, point)


def detect_axis(V, F, *, method="default", descriptor=None, rng=None, progress=None,
                **parameters):
    t0 = time.perf_counter()
    clean = validate_mesh(V, F)
    lam = parameters.get("lam", 0.01)
    N = igl.per_vertex_normals(clean.V, clean.F)
    diag = float(np.linalg.norm(clean.V.max(axis=0) - clean.V.min(axis=0)))
    w = np.ones(len(clean.V))
    axis = None
    for it in range(12):
        report(progress, it / 12, "fitting normal lines")
        axis = _line_fit(clean.V, N, w)
        X = clean.V - axis.point
        dist = np.linalg.norm(np.cross(X, N) @ axis.direction[:, None], axis=1) / diag
        w = 1.0 / (dist**2 + 1e-4)
        if it >= 6:
            support = symmetric_support(clean.V, axis, lam=lam)
            w = w * (support.values + 1e-3)
    support = symmetric_support(clean.V, axis, lam=lam)
    confidence = float(support.mask.mean())
    reason = None
    if confidence < 0.2:
        axis, reason = None, "no axially symmetric region was found"
    return DetectionResult(
        axis=axis, reason=reason, confidence=confidence,
        support=clean.to_input(support.values), support_mask=clean.to_input(support.mask, False),
        support_threshold=support.threshold, timings={"total": time.perf_counter() - t0},
        parameters=dict(parameters, method=method, descriptor=descriptor), notes=clean.notes)
