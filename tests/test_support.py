import igl
import numpy as np
import pytest
from helpers import broken_pot
from scipy.spatial import cKDTree

from core.axis import Axis
from core.support import SymmetricSupport, symmetric_support
from devtools import synthetic


@pytest.fixture(scope="module")
def full_pot():
    return synthetic.make_pot("jar", rng=3, n_vertices=8000, handles=1)


def test_body_supported_handle_not(full_pot):
    s = symmetric_support(full_pot.V, full_pot.axis, F=full_pot.F)
    body = ~full_pot.handle
    assert np.median(s.values[body]) > 0.95
    assert s.values[full_pot.handle].mean() < 0.5 * s.values[body].mean()
    assert s.mask.dtype == bool and len(s.values) == len(full_pot.V)
    assert 0.8 < s.fraction <= 1.0
    assert np.all((s.values >= 0) & (s.values <= 1))
    assert np.array_equal(s.mask, s.values >= s.threshold)


def test_partial_pot_still_supported_on_its_body():
    pot = broken_pot(0.25, seed=5, n_vertices=10000)
    s = symmetric_support(pot.V, pot.axis, F=pot.F)
    body = ~pot.handle
    assert s.mask[body].mean() > 0.85
    assert s.mask[pot.handle].mean() < 0.1
    # The raw coverage shows the partiality: much less than a full turn.
    assert np.median(s.coverage[body]) < 0.8


def test_wrong_axis_has_less_support(full_pot):
    helper = SymmetricSupport(full_pot.V, full_pot.F)
    right = helper(full_pot.axis)
    tilted = helper(Axis([0.3, 1, 0], [0.05, 0, 0]))
    assert tilted.coverage.mean() < 0.6 * right.coverage.mean()


def test_paper_count_measure(full_pot):
    s = symmetric_support(full_pot.V, full_pot.axis, F=full_pot.F, measure="count")
    body = ~full_pot.handle
    assert s.coverage[body].mean() > 3 * s.coverage[full_pot.handle].mean()
    # Count: a whole number of vertices within lambda of each circle.
    assert np.allclose(s.coverage, np.round(s.coverage))


def test_point_cloud_input_and_bad_arguments(full_pot):
    s = symmetric_support(full_pot.V, full_pot.axis)
    assert np.median(s.values[~full_pot.handle]) > 0.9
    with pytest.raises(ValueError):
        symmetric_support(full_pot.V, full_pot.axis, measure="area")
    with pytest.raises(ValueError):
        symmetric_support(full_pot.V, full_pot.axis, lam=2)


def test_wall_left_at_a_sixth_of_the_circle_is_support_and_the_handle_is_not():
    # A jar whose upper half survives only over 60 degrees (a shoulder three chunks left):
    # a repair may copy that wall, so it is support; the handle, a few degrees of its
    # circles, is not. Without the extension (the axis refinement's) the wall is left out.
    pot = synthetic.make_pot("jar", rng=3, n_vertices=8000, handles=1)
    local = pot.V - pot.axis.point
    height = local[:, 1] / np.ptp(local[:, 1])
    angle = np.degrees(np.arctan2(local[:, 2], local[:, 0]))
    V, F, handle = _faces_on(pot, (height < 0.5) | ((angle > 0) & (angle < 60)))
    kept = synthetic.Pot(V=V, F=F, axis=pot.axis, handle=handle, name="jar, upper half at 60 deg")
    upper_wall = (kept.V[:, 1] - pot.axis.point[1] > 0.6 * np.ptp(local[:, 1])) & ~kept.handle
    # Away from where the surface ends (the cut, the rim): within two lambdas of it a few
    # vertices would be a section part's ragged end, not wall.
    border = np.unique(igl.boundary_facets(kept.F)[0])
    diag = np.linalg.norm(np.ptp(kept.V, axis=0))
    to_border = cKDTree(kept.V[border]).query(kept.V)[0]
    away = to_border > 0.03 * diag
    helper = SymmetricSupport(kept.V, kept.F)
    support = helper(kept.axis)
    assert (upper_wall & away).sum() > 50 and kept.handle.any()
    assert support.mask[upper_wall & away].mean() > 0.9
    assert support.wall[upper_wall & away].mean() > 0.9
    assert not support.wall[to_border < 0.015 * diag].any()
    assert not support.wall[height_below(kept, 0.4)].any()
    assert support.mask[kept.handle].mean() < 0.1
    assert np.array_equal(support.mask, support.values >= support.threshold)
    strict = helper(kept.axis, extended=False)
    assert strict.mask[upper_wall].mean() < 0.1 and not strict.wall.any()
    assert np.array_equal(strict.mask, support.mask & ~support.wall)
    # Without faces there are no patches to tell wall from a break's edge: not extended.
    assert not symmetric_support(kept.V, kept.axis).wall.any()


def test_a_few_vertices_along_a_break_are_no_wall_patch():
    # The bottle that lost its neck with a lip sherd left: only 9 vertices along the
    # breaks' edges score over an eighth of their circle, too few to be a patch of wall.
    intact = synthetic.make_pot("bottle", rng=3, n_vertices=6000)
    broken = synthetic.break_band(intact, rng=4, low=0.62, high=1.01, fragment=0.25)
    support = symmetric_support(broken.V, broken.axis, F=broken.F)
    assert not support.wall.any()


def height_below(pot, share):
    local = pot.V[:, 1] - pot.V[:, 1].min()
    return local < share * np.ptp(local)


def _faces_on(pot, keep_vertex):
    """(V, F, handle) of the faces of `pot` whose three vertices are kept, re-indexed."""
    F = pot.F[keep_vertex[pot.F].all(axis=1)]
    used, F = np.unique(F, return_inverse=True)
    return pot.V[used], F.reshape(-1, 3), pot.handle[used]
