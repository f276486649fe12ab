"""The completion measure of the paper (eq. 6): E = vol(O ∩ C) / vol(O ∪ C).

Volumes come from occupancy at stratified random points (one uniform point
per cell of a grid over the reference's bounding box), with inside decided
by the generalised winding number being above one half: libigl's fast one,
and the exact one where the fast one is too near one half to tell (just
across an open border). That is robust to what repairs produce: open
surfaces, overlapping closed parts (winding number 2 where they overlap) and
self-intersections.
"""

from __future__ import annotations

import numpy as np

from .meshutil import bounding_box_diagonal, occupancy
from .progress import report
from .validate import validate_mesh, validate_points


def stratified_points(lo, hi, n_points, rng):
    """About `n_points` points, one uniformly random in each cell of a grid over the box [lo, hi].

    Returns the points (p, 3) and the volume each stands for.
    """
    extent = np.maximum(hi - lo, 1e-12 * np.max(hi - lo))
    cell = (np.prod(extent) / n_points) ** (1.0 / 3.0)
    counts = np.maximum(1, np.round(extent / cell)).astype(int)
    size = extent / counts
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1).reshape(-1, 3)
    points = lo + (grid + rng.random(grid.shape)) * size
    return points, float(np.prod(size))


class CompletionReference:
    """Occupancy of an intact reference object O, sampled once, for scoring many repairs.

    Parameters
    ----------
    V : (n, 3) float
        Vertices of the reference (intact) object.
    F : (m, 3) int
        Its triangles (a closed surface, or overlapping closed parts).
    n_points : int
        Number of stratified sample points in the (padded) bounding box.
    rng : int or numpy.random.Generator, optional
        Seed; same seed, same points, same scores.
    padding : float
        The sampled box is the bounding box grown by this fraction of its
        diagonal on every side.
    """

    def __init__(self, V, F, *, n_points=1_000_000, rng=None, padding=0.05):
        clean = validate_mesh(V, F)
        self.rng = np.random.default_rng(rng)
        self.n_points = int(n_points)
        lo, hi = clean.V.min(axis=0), clean.V.max(axis=0)
        pad = padding * bounding_box_diagonal(clean.V)
        self.lo, self.hi = lo - pad, hi + pad
        self.points, self.cell_volume = stratified_points(self.lo, self.hi, self.n_points, self.rng)
        self.inside = occupancy(clean.V, clean.F, self.points, exact=True)
        self.volume = float(self.inside.sum()) * self.cell_volume

    def score(self, V, F, *, progress=None):
        """E = vol(O ∩ C) / vol(O ∪ C) for a repaired object C = (V, F), in [0, 1].

        Parameters
        ----------
        V : (p, 3) float
            Vertices of the repair (may be open, overlapping, several parts).
        F : (q, 3) int
            Its triangles.

        Returns
        -------
        float
        """
        V = validate_points(V, "repaired V")
        F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
        if len(F) == 0:
            return 0.0
        if F.min() < 0 or F.max() >= len(V):
            raise ValueError("repaired F indexes vertices that do not exist")
        report(progress, 0.0, "occupancy of the repair")
        inside = occupancy(V, F, self.points, exact=True)
        both = float((inside & self.inside).sum()) * self.cell_volume
        either = float((inside | self.inside).sum()) * self.cell_volume
        # Whatever of C lies outside the sampled box counts towards the union only.
        lo, hi = V.min(axis=0), V.max(axis=0)
        if (lo < self.lo).any() or (hi > self.hi).any():
            report(progress, 0.5, "occupancy of the repair outside the reference box")
            points, cell_volume = stratified_points(lo, hi, self.n_points, self.rng)
            outside = ((points < self.lo) | (points > self.hi)).any(axis=1)
            either += float(occupancy(V, F, points[outside], exact=True).sum()) * cell_volume
        report(progress, 1.0, "done")
        return both / either if either > 0 else 0.0


def completion_score(original_V, original_F, repaired_V, repaired_F, *, n_points=1_000_000,
                     rng=None, progress=None):
    """The paper's completion measure between an intact object O and a repair C.

    Parameters
    ----------
    original_V : (n, 3) float
        Vertices of the intact object O.
    original_F : (m, 3) int
        Its triangles.
    repaired_V : (p, 3) float
        Vertices of the repaired object C.
    repaired_F : (q, 3) int
        Its triangles.
    n_points : int
        Number of stratified sample points.
    rng : int or numpy.random.Generator, optional
        Seed.

    Returns
    -------
    float
        vol(O ∩ C) / vol(O ∪ C) in [0, 1]; 1 for identical objects.
    """
    reference = CompletionReference(original_V, original_F, n_points=n_points, rng=rng)
    return reference.score(repaired_V, repaired_F, progress=progress)
