"""The never-worse check drops fill that turns the input's inside outside.

An open input's inside is barely so near its open border: a solid puck whose
bottom face is lost has a winding number of 0.52 just above the opening. A
band facing the axis just below the opening (the inner face of a revolved
ring) has a winding number of -0.03 to -0.04 there, enough to turn the
puck's bottom layer outside; a disc closing the opening, facing down, adds
to it. The known answers: the band is dropped, the disc kept, and the band
beside the input scores below it.
"""

import igl
import numpy as np
import pytest
from helpers import closed_polygon

from core.axis import Axis
from core.completion import completion_score
from core.fill_check import check_fill, hollows_input
from core.meshutil import submesh
from core.repair_revolve import revolve_profile

AXIS = Axis(np.array([0.0, 1.0, 0.0]), np.zeros(3))
SEGMENTS = 96


def _facing(V, F, direction_of):
    """F with every triangle turned so that its normal agrees with direction_of(centroids)."""
    normals = igl.per_face_normals(V, F, np.array([0.0, 0.0, 1.0]))
    wrong = np.einsum("ij,ij->i", normals, direction_of(V[F].mean(axis=1))) < 0
    F = F.copy()
    F[wrong] = F[wrong][:, ::-1]
    return F


def band(radius, low, high, rows=4):
    """A cylinder band about the y axis, facing the axis: (V, F)."""
    theta = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    V = np.array([[radius * np.cos(t), y, radius * np.sin(t)]
                  for y in np.linspace(low, high, rows + 1) for t in theta])
    F = []
    for i in range(rows):
        for j in range(SEGMENTS):
            a, b = i * SEGMENTS + j, i * SEGMENTS + (j + 1) % SEGMENTS
            F += [[a, b, b + SEGMENTS], [a, b + SEGMENTS, a + SEGMENTS]]
    return V, _facing(V, np.array(F), lambda c: -c * np.array([1.0, 0.0, 1.0]))


def disc(radius, height):
    """A disc across the y axis at `height`, facing down: (V, F)."""
    theta = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    V = np.vstack([[0.0, height, 0.0], np.stack([radius * np.cos(theta),
                                                 np.full(SEGMENTS, height),
                                                 radius * np.sin(theta)], axis=1)])
    F = np.array([[0, 1 + j, 1 + (j + 1) % SEGMENTS] for j in range(SEGMENTS)])
    return V, _facing(V, F, lambda c: np.tile([0.0, -1.0, 0.0], (len(c), 1)))


@pytest.fixture(scope="module")
def puck():
    """The intact solid puck (radius 1, height 1) and the puck without its bottom face."""
    V, F = revolve_profile(closed_polygon(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0],
                                                 [0.0, 1.0]]), 0.05), AXIS, segments=SEGMENTS)
    return (V, F), submesh(V, F, V[F].mean(axis=1)[:, 1] > 0.01)[:2]


def test_a_band_facing_the_barely_inside_region_is_dropped_and_a_closing_disc_is_kept(puck):
    _, (V, F) = puck
    band_V, band_F = band(0.9, -0.06, 0.0)
    assert hollows_input(band_V, band_F, V, F, 0.1).all()
    assert not hollows_input(*disc(1.0, 0.0), V, F, 0.1).any()
    keep, counts = check_fill(band_V, band_F, V, F, AXIS)
    assert not keep.any()
    assert counts["hollows input"] == len(band_F)


def test_the_band_beside_the_input_scores_below_it(puck):
    (V, F), (BV, BF) = puck
    band_V, band_F = band(0.9, -0.06, 0.0)
    e_input = completion_score(V, F, BV, BF, n_points=100_000, rng=0)
    e_band = completion_score(V, F, np.vstack([BV, band_V]),
                              np.vstack([BF, band_F + len(BV)]), n_points=100_000, rng=0)
    assert e_band < e_input - 0.02
