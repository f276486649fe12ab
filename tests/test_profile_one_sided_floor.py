"""A floor seen from above only, beside a wall much thicker higher up (issue 11).

A section stretch seen from one side is thickened behind its samples; by the
median wall thickness, a thick rim made the floor of a saucer cut at 0.07 of its
height (benchmarks/base_inference.py) reach below its true underside. The
thickness measured nearest to the stretch is used instead where it differs
clearly from the median.
"""

import numpy as np
from helpers import closed_polygon

from core.axis import Axis
from core.fill_check import polygon_signed_distance
from core.profile import extract_profile
from core.repair_revolve import revolve_profile

AXIS = Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])


def thick_rim_thin_floor_section():
    """Counter-clockwise (r, h): a floor 0.02 thick, a wall 0.02 thick up to 0.09 that
    widens to 0.05 from 0.12 up to the rim at 0.40."""
    return closed_polygon([(0.0, 0.0), (0.40, 0.0), (0.40, 0.40), (0.35, 0.40), (0.35, 0.12),
                           (0.38, 0.09), (0.38, 0.02), (0.0, 0.02)], 0.005)


def test_a_floor_seen_from_above_only_gets_the_thickness_of_the_wall_beside_it():
    """Cut at 0.01 the pot keeps the floor's top (h 0.02) but not its underside (h 0):
    the floor is seen from above only. The wall's median thickness is the rim's 0.05,
    which put the floor's underside at -0.03; the wall measured beside the floor is
    0.02 thick, which puts it at 0."""
    V, F = revolve_profile(thick_rim_thin_floor_section(), AXIS, segments=160)
    kept = F[V[F].mean(axis=1)[:, 1] > 0.01]
    used, inverse = np.unique(kept.ravel(), return_inverse=True)
    profile = extract_profile(V[used], inverse.reshape(kept.shape), AXIS, rng=0,
                              n_samples=100_000)
    assert any("one side only" in note for note in profile.notes), profile.notes
    assert profile.wall_thickness > 0.04
    radii = np.linspace(0.05, 0.3, 6)
    below = np.column_stack([radii, np.full(6, -0.008)])
    within = np.column_stack([radii, np.full(6, 0.008)])
    assert (polygon_signed_distance(below, profile.polygon) > 0).all(), profile.notes
    assert (polygon_signed_distance(within, profile.polygon) < 0).all(), profile.notes


def test_a_real_saucer_cut_above_its_floor_scores_at_least_its_input():
    """benchmarks/base_inference.py's saucer_brown cut at 0.07 of the height, repaired
    about the true axis with the default settings: its floor, seen from above only,
    was given the thicker rim's median thickness (won back -0.66 in auto and revolve)."""
    from benchmarks.base_inference import real_cases, run_case

    (_, _, _, intact, broken, axis), = real_cases(["saucer_brown"], [0.07])
    row = run_case(intact, broken, axis, n_points=100_000, seed=1)
    assert row["auto_off"] >= -0.005 and row["revolve_off"] >= -0.005, row
