"""The never-worse check drops fill that turns the input's inside outside.

An open input's inside is barely so near its open border: a solid puck whose
bottom face is lost has a winding number of 0.52 just above the opening. A
band facing the axis just below the opening (the inner face of a revolved
ring) has a winding number of -0.03 to -0.04 there, enough to turn the
puck's bottom layer outside; a disc closing the opening, facing down, adds
to it. The known answers: the band is dropped, the disc kept, and the band
beside the input scores below it.

A solid ball (a closed scan of a lump) whose top is lost, with a thin dome
over the loss, open round the pole, its outer and inner sides joined there by
the wall's end, the outer side stopping short of the break (as the check
leaves a fill whose foot runs inside the wall): the dome's inner side faces
the ball's inside and turns its top layer outside, yet the dome as one part
adds more than it takes. The known answers: the inner side is dropped, the
outer side and the end kept, and the repair then encloses nearly all of the
ball; over a hollow cup cut below its rim, the ring's inner side, which
faces the cup's hollow, is kept.
"""

import igl
import numpy as np
import pytest
from helpers import closed_polygon
from solids import cylinder_cup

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


def test_a_part_that_adds_about_what_it_takes_is_dropped(puck):
    """A disc below the open floor, facing up, turns the input's barely-inside region above it
    outside and the region below it inside, about as much of each: it is dropped, where a
    share of blame no larger than its share of credit had kept it (the repair then scored
    under 0.9 against the intact puck)."""
    (V, F), (BV, BF) = puck
    DV, DF = disc(0.5, -0.03)
    DF = DF[:, ::-1]
    assert hollows_input(DV, DF, BV, BF, 0.1).all()
    e_disc = completion_score(V, F, np.vstack([BV, DV]), np.vstack([BF, DF + len(BV)]),
                              n_points=100_000, rng=0)
    assert e_disc < completion_score(V, F, BV, BF, n_points=100_000, rng=0) - 0.05


def _ball_and_dome(cut, wall, gap):
    """A solid unit ball, the ball without its faces above `cut`, and a dome over the loss.

    The dome is a wall `wall` thick revolved from just below `cut` to 80
    degrees of latitude, where an end joins its sides, open at its foot, its
    outer side missing below ``cut + gap``.
    Returns (V, F) of the ball, of the broken ball, of the dome, and which
    dome triangles are on its inner side.
    """
    phi = np.linspace(-np.pi / 2, np.pi / 2, 60)
    section = np.stack([np.maximum(np.cos(phi), 0.0), np.sin(phi)], axis=1)
    V, F = revolve_profile(closed_polygon(section, 0.05), AXIS, segments=SEGMENTS)
    broken = submesh(V, F, V[F].mean(axis=1)[:, 1] < cut)[:2]
    phi = np.linspace(np.arcsin(cut) - 0.05, np.radians(80.0), 30)
    outer = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    inner = (1.0 - wall) * outer[::-1]
    DV, DF = revolve_profile(closed_polygon(np.vstack([outer, inner]), 0.05), AXIS,
                             segments=SEGMENTS)
    c = DV[DF].mean(axis=1)
    radius = np.linalg.norm(c, axis=1)
    foot = (c[:, 1] < cut) & (radius > 1.0 - wall - 0.01) & (radius < 0.99)
    short = (radius > 1.0 - wall / 2) & (c[:, 1] < cut + gap)
    DV, DF = submesh(DV, DF, ~foot & ~short)[:2]
    on_inner = np.linalg.norm(DV[DF].mean(axis=1), axis=1) < 1.0 - wall + 0.01
    return (V, F), broken, (DV, DF), on_inner


def _with_fill(V, F, fill_V, fill_F):
    return np.vstack([V, fill_V]), np.vstack([F, fill_F + len(V)])


def test_the_inner_side_of_a_dome_over_a_lump_is_dropped_and_its_outer_side_closes_it():
    (V, F), (BV, BF), (DV, DF), on_inner = _ball_and_dome(cut=0.3, wall=0.1, gap=0.1)
    drop = hollows_input(DV, DF, BV, BF, 0.1)
    assert igl.facet_components(DF)[0] == 1
    assert drop[on_inner].all()
    assert not drop[~on_inner].any()
    e_input = completion_score(V, F, BV, BF, n_points=100_000, rng=0)
    e_dome = completion_score(V, F, *_with_fill(BV, BF, DV, DF), n_points=100_000, rng=0)
    kept = submesh(DV, DF, ~drop)[:2]
    e_kept = completion_score(V, F, *_with_fill(BV, BF, *kept), n_points=100_000, rng=0)
    assert e_dome < e_input + 0.1
    assert e_kept > 0.99


def test_the_inner_side_of_a_ring_over_a_hollow_cup_is_kept():
    cup = cylinder_cup(n_theta=128, step=0.02)
    c = cup.V[cup.F].mean(axis=1)
    BV, BF = submesh(cup.V, cup.F, c[:, 1] < 0.7)[:2]
    radius = np.hypot(c[:, 0], c[:, 2])
    # The ring's outer side stops short of the break, as over the ball.
    RV, RF = submesh(cup.V, cup.F, (c[:, 1] > 0.7) & ~((radius > 0.475) & (c[:, 1] < 0.8)))[:2]
    assert not hollows_input(RV, RF, BV, BF, 0.05).any()
