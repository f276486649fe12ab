"""The helpers of benchmarks/base_inference.py that cut a real scan's base off."""

import numpy as np
import pytest

from benchmarks.base_inference import base_up_direction, cut_bottom
from devtools import synthetic


@pytest.fixture(scope="module")
def jar():
    return synthetic.make_pot("jar", rng=2, n_vertices=4000)


def test_the_way_up_points_from_the_base_to_the_rim(jar):
    assert base_up_direction(jar.V, jar.axis) == pytest.approx([0, 1, 0])
    # The same jar upside down: the base is now at the top end of the same axis.
    flipped = jar.V * [1, -1, 1]
    assert base_up_direction(flipped, jar.axis) == pytest.approx([0, -1, 0])


def test_the_cut_keeps_the_faces_above_the_plane_and_drops_the_floor(jar):
    V, F = cut_bottom(jar.V, jar.F, jar.axis.point, [0, 1, 0], 0.2)
    # The plane lies at 0.2 of the height from the base (the rounded rim rises above 1).
    plane = jar.V[:, 1].min() + 0.2 * np.ptp(jar.V[:, 1])
    assert V[F].mean(axis=1)[:, 1].min() > plane
    # Every face of the intact jar above the plane is kept, and no vertex is left unused.
    assert len(F) == (jar.V[jar.F].mean(axis=1)[:, 1] > plane).sum()
    assert len(np.unique(F)) == len(V)
    # The floor (faces lying across the axis) is gone.
    radius = np.hypot(V[:, 0], V[:, 2])
    assert radius.min() > 0.1
