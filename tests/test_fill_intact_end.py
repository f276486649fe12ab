"""The never-worse check drops fill past a lip that the input shows ending lower at its angle.

A jug's lip is higher at some angles than at others; the profile, the union
over angles, carries the highest lip all round. Revolved, it adds a band
above the lower lip that the intact jug never had. The known answer: a cup
whose lip height varies with the angle, with a hole knocked through its
wall; the fill closes the hole and adds nothing above the lip at its angle.
"""

import igl
import numpy as np
import pytest
from helpers import closed_polygon, diagonal, sphere_mesh
from scipy.spatial import cKDTree

from core.axis import Axis
from core.completion import completion_score
from core.fill_check import BreakEnds, beyond_intact_end
from core.meshutil import submesh
from core.piece import solid_thickness
from core.repair import Repairer
from core.repair_revolve import revolve_profile
from core.support import symmetric_support
from devtools.synthetic import fracture_pot, make_pot

HEIGHT = 2.0
# The lip is 2.0 high at angle 0 and 1.6 opposite; the wall below 1.0 is level.
LEVEL = 1.0


def lip_height(theta):
    """Height of the cup's lip at angles `theta` (k,)."""
    return LEVEL + (HEIGHT - LEVEL) * (0.8 + 0.2 * np.cos(theta))


def angle_and_height(P):
    return np.arctan2(P[:, 2], P[:, 0]), P[:, 1]


@pytest.fixture(scope="module")
def cup():
    """The intact cup, the cup with a hole through its wall, and the hole's faces."""
    # Counter-clockwise (r, h) section: outer wall up, lip, inner wall down, floor.
    section = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, HEIGHT], [0.9, HEIGHT], [0.9, 0.1],
                        [0.0, 0.1]])
    V, F = revolve_profile(closed_polygon(section, 0.04), Axis(np.array([0.0, 1.0, 0.0]),
                                                               np.zeros(3)), segments=120)
    theta, h = angle_and_height(V)
    above = h > LEVEL
    V[above, 1] = LEVEL + (h[above] - LEVEL) * (lip_height(theta[above]) - LEVEL) / (HEIGHT - LEVEL)
    centroid_theta, centroid_h = angle_and_height(V[F].mean(axis=1))
    hole = (np.abs(centroid_theta - 2.0) < 0.4) & (np.abs(centroid_h - 0.6) < 0.3)
    broken = submesh(V, F, ~hole)[:2]
    return (V, F), broken, hole


@pytest.fixture(scope="module")
def repaired(cup):
    _, (V, F), _ = cup
    axis = Axis(np.array([0.0, 1.0, 0.0]), np.zeros(3))
    repairer = Repairer(V, F, axis, symmetric_support(V, axis, F=F).mask)
    return {mode: repairer.run(mode=mode, rng=0) for mode in ("revolve", "auto")}


@pytest.mark.parametrize("mode", ["revolve", "auto"])
def test_no_fill_above_the_lip_at_its_angle(cup, repaired, mode):
    fill_V, fill_F = repaired[mode].fill
    theta, h = angle_and_height(fill_V[fill_F].mean(axis=1))
    above = h > lip_height(theta) + 0.02
    assert above.sum() <= 0.01 * len(fill_F), f"{above.sum()} of {len(fill_F)} above the lip"


@pytest.mark.parametrize("mode", ["revolve", "auto"])
def test_the_hole_is_filled_and_the_score_not_below_the_input(cup, repaired, mode):
    (V, F), (BV, BF), hole = cup
    fill_V, fill_F = repaired[mode].fill
    theta, h = angle_and_height(fill_V[fill_F].mean(axis=1))
    over_hole = (np.abs(theta - 2.0) < 0.4) & (np.abs(h - 0.6) < 0.3)
    assert over_hole.sum() > 0.5 * hole.sum()
    before = completion_score(V, F, BV, BF, n_points=100_000, rng=0)
    after = completion_score(V, F, *repaired[mode].repaired, n_points=100_000, rng=0)
    assert after > before


def test_fill_in_front_of_an_intact_face_is_beyond_it_and_at_a_break_is_not():
    # Two unit squares side by side in z = 0, facing +z: the left one on the support.
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0.0]])
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    support = np.array([True, True, True, True, False, False])
    points = np.array([[0.3, 0.5, 0.3],    # above the supported square's middle
                       [0.3, 0.5, -0.3],   # behind it
                       [-0.5, 0.5, 0.05],  # beside it, edge on
                       [1.7, 0.5, 0.3]])   # above the square off the support
    # Every edge is on the open border but the shared one: within a reach of 0.1 of it
    # the square is a break, from 0.3 of the border on it is intact.
    assert beyond_intact_end(points, V, F, support, 0.1).tolist() == [True, False, False,
                                                                        False]
    assert not beyond_intact_end(points, V, F, support, 0.35).any()


def test_a_closed_input_breaks_at_its_creases_not_on_its_smooth_wall():
    # A closed jar with a fragment subtracted: its wall turns onto the break faces at
    # creases. The intact jar's surface the fragment took (what a fill restores) lies in
    # front of the break faces, near their creases: kept. Points in front of the smooth
    # wall away from the break and the rim (a lip carried round where the jar has none)
    # are beyond.
    pot = make_pot("jar", rng=4, n_vertices=6000)
    broken = fracture_pot(pot, 1, 0.15, rng=3)
    V, F = broken.V, broken.F
    support = np.ones(len(V), dtype=bool)
    thickness = 0.04 * diagonal(pot.V)
    lost = pot.V[pot.F].mean(axis=1)
    lost = lost[cKDTree(V).query(lost)[0] > 0.5 * thickness]
    assert len(lost) > 50
    assert beyond_intact_end(lost, V, F, support, thickness).mean() < 0.05
    far = cKDTree(V[broken.source < 0]).query(pot.V)[0] > 6 * thickness
    height = (pot.V - pot.axis.point) @ pot.axis.direction
    wall = height < height.min() + 0.8 * np.ptp(height)
    normals = igl.per_vertex_normals(pot.V, pot.F)
    in_front = (pot.V + 0.3 * thickness * normals)[far & wall][::20]
    assert len(in_front) > 20
    assert beyond_intact_end(in_front, V, F, support, thickness).all()


def test_a_closed_input_shows_no_break_so_nothing_is_beyond_an_intact_end():
    V, F = sphere_mesh(3)
    points = np.array([[0.0, 0.0, 1.5], [1.2, 0.0, 0.0]])
    assert not beyond_intact_end(points, V, F, np.ones(len(V), dtype=bool), 0.01).any()


def test_a_pinhole_is_no_break_but_a_lost_cap_is():
    # A closed scan whose cleaning dropped one degenerate face keeps a pinhole: its breaks
    # are still surface, so nothing may be dropped as beyond an intact end.
    V, F = sphere_mesh(3)
    support = np.ones(len(V), dtype=bool)
    in_front = np.array([[1.2, 0.0, 0.0]])
    top = np.argmax(V[F].mean(axis=1)[:, 2])
    pinhole = np.delete(F, top, axis=0)
    assert not beyond_intact_end(in_front, V, pinhole, support, 0.2).any()
    # A cap lost at the top is a break: the wall away from it is intact.
    capped = F[V[F].mean(axis=1)[:, 2] < 0.8]
    assert beyond_intact_end(in_front, V, capped, support, 0.2).all()


def test_break_ends_of_an_open_and_of_a_closed_input():
    V, F = sphere_mesh(3)
    # Open: the lost cap's border, at the reach given.
    capped = F[V[F].mean(axis=1)[:, 2] < 0.8]
    open_ends = BreakEnds(V, capped, 0.2)
    assert len(open_ends.edges) and open_ends.reach == 0.2
    assert np.all(V[open_ends.edges][..., 2] > 0.5)
    assert open_ends.near(np.array([[0.0, 0.5, 0.75], [0.0, 0.0, -1.0]])).tolist() == [True, False]
    # Closed, with a pinhole: no border, no crease (a sphere turns nowhere): no break.
    pinhole = np.delete(F, np.argmax(V[F].mean(axis=1)[:, 2]), axis=0)
    assert len(BreakEnds(V, pinhole, 0.2).edges) == 0
    # Closed and broken: the creases where the wall turns onto the break, 3 times the reach.
    pot = fracture_pot(make_pot("jar", n_vertices=4000, rng=0), 1, 0.2, rng=0)
    wall = solid_thickness(pot.V, pot.F)
    ends = BreakEnds(pot.V, pot.F, wall)
    assert len(ends.edges) and ends.reach == pytest.approx(3.0 * wall)
    assert ends.near(pot.V[pot.source < 0]).all()
    assert not ends.near(pot.V[pot.source >= 0]).all()
    # Found once and passed on, the check answers as it does finding them itself.
    points = pot.V[::7] + 0.5 * wall
    support = np.ones(len(pot.V), dtype=bool)
    assert np.array_equal(beyond_intact_end(points, pot.V, pot.F, support, wall, breaks=ends),
                          beyond_intact_end(points, pot.V, pot.F, support, wall))


def test_a_part_wholly_in_front_of_the_surface_off_the_support_is_beyond_it():
    # The two squares of the test above; the right one is off the support (a spout, a
    # handle's root). A part of two triangles in front of it, away from the border, is
    # dropped whole; a part with a triangle edge on beside it (a fill across a hole
    # meets the hole's edge) is kept, and so is every triangle without the parts.
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0.0]])
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    support = np.array([True, True, True, True, False, False])
    points = np.array([[1.7, 0.5, 0.3], [1.5, 0.5, 0.2],    # part 0: in front
                       [1.6, 0.5, 0.3], [2.5, 0.5, 0.05]])  # part 1: one edge on
    parts = np.array([0, 0, 1, 1])
    assert beyond_intact_end(points, V, F, support, 0.1, parts=parts).tolist() == [
        True, True, False, False]
    assert not beyond_intact_end(points, V, F, support, 0.1).any()
