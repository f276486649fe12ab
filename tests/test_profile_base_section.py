"""A base cut off by a plane through a hollow foot ring: the section does not close the
air the ring holds (issue 11).

A generated pot with a known section, revolved and cut below a given height, and the
real scan of `benchmarks/base_inference.py` that scored far below its input for it.
"""

import numpy as np
from helpers import closed_polygon

from core.axis import Axis
from core.fill_check import polygon_signed_distance
from core.profile import extract_profile
from core.repair_revolve import revolve_profile

AXIS = Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])


def cut_below(V, F, height):
    """The faces of (V, F) whose centroid lies above `height`, re-indexed."""
    kept = F[V[F].mean(axis=1)[:, 1] > height]
    used, inverse = np.unique(kept.ravel(), return_inverse=True)
    return V[used], inverse.reshape(kept.shape)


def moat_pot_section():
    """A pot whose raised floor stands on a cone; a moat, open to the inside, rings it.

    Counter-clockwise (r, h): the underside of the floor, the inside of the cone, the
    bottom plate, the outer wall, the rim, the inner wall, the moat's bottom, the cone's
    outside and the floor's top. Wall 0.04.
    """
    return closed_polygon([(0.0, 0.10), (0.20, 0.10), (0.25, 0.0), (0.45, 0.0), (0.50, 1.0),
                           (0.46, 1.0), (0.41, 0.04), (0.29, 0.04), (0.24, 0.14), (0.0, 0.14)],
                          0.005)


def test_the_hollow_of_a_foot_ring_is_not_closed_into_the_section():
    """Cut at 0.07 the pot keeps its floor on the upper cone and its wall, but not the
    bottom plate that joined them: the two section parts were joined by a straight wall
    across the moat, whose inside (r 0.29 to 0.41) both the cone's outside and the wall's
    inside face. The lines of sight between them show it empty, so the parts are not
    joined there and the moat stays out of the section."""
    V, F = revolve_profile(moat_pot_section(), AXIS, segments=160)
    BV, BF = cut_below(V, F, 0.07)
    profile = extract_profile(BV, BF, AXIS, rng=0, n_samples=100_000)
    moat = np.array([[0.32, 0.10], [0.35, 0.09], [0.38, 0.11], [0.35, 0.12]])
    assert (polygon_signed_distance(moat, profile.polygon) > 0).all(), profile.notes
    wall = np.array([[0.455, 0.5], [0.44, 0.2]])
    assert (polygon_signed_distance(wall, profile.polygon) < 0).all()


def test_a_real_pot_cut_through_its_foot_ring_scores_at_least_its_input():
    """benchmarks/base_inference.py's flower pot pot_nova_6 cut at 0.07 of the height and
    repaired about the true axis with the default settings: its floor, standing on a
    cone inside a hollow foot ring, was joined to its wall across the hollow (won back
    -1.00 in auto and revolve)."""
    from benchmarks.base_inference import real_cases, run_case

    (_, _, _, intact, broken, axis), = real_cases(["pot_nova_6"], [0.07])
    row = run_case(intact, broken, axis, n_points=100_000, seed=1)
    assert row["auto_off"] >= -0.005 and row["revolve_off"] >= -0.005, row
