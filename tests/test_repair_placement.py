"""The repair runs in the mesh's unit frame: placement and scale change nothing."""

import numpy as np
import pytest

from core.axis import Axis
from core.repair import Repairer
from core.support import symmetric_support
from devtools import synthetic


@pytest.fixture(scope="module")
def base():
    intact = synthetic.make_pot("jar", rng=4, n_vertices=5000)
    broken = synthetic.break_band(intact, 0.62, 1.05, fragment=0.3, rng=5)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    result = Repairer(broken.V, broken.F, broken.axis, mask).run(want_piece=True, rng=0)
    return broken, mask, result


@pytest.mark.parametrize("offset, scale", [(1e7, 1.0), (3e-5, 1e-6)])
def test_same_repair_and_piece_at_any_placement_and_scale(base, offset, scale):
    broken, mask, expected = base
    shift = offset * np.array([1.0, -0.6, 0.3])

    def place(X):
        return X * scale + shift

    axis = Axis(broken.axis.direction, place(broken.axis.point))
    result = Repairer(place(broken.V), broken.F, axis, mask).run(want_piece=True, rng=0)
    diag = np.linalg.norm(np.ptp(broken.V, axis=0))
    for name in ("fill", "repaired", "piece"):
        (V0, F0), (V1, F1) = getattr(expected, name), getattr(result, name)
        assert len(F1) == len(F0), name
        np.testing.assert_array_equal(F1, F0)
        moved = np.linalg.norm((V1 - shift) / scale - V0, axis=1)
        if name == "piece":
            # Surfaced on voxels: a grid point within rounding of the surface may fall on
            # either side, which moves the vertices beside it by a fraction of a voxel.
            assert moved.max() < 2e-4 * diag and np.mean(moved < 1e-6 * diag) > 0.98
        else:
            assert moved.max() < 1e-6 * diag, name
    assert result.profile.wall_thickness == pytest.approx(
        expected.profile.wall_thickness * scale, rel=1e-6)
    # Heights of the profile are measured from the given axis point, in input units.
    np.testing.assert_allclose(result.profile.polygon / scale, expected.profile.polygon,
                               atol=1e-6 * diag)
