import numpy as np
import pytest
from helpers import broken_pot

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
