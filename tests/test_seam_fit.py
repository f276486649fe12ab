import numpy as np
import pytest
from helpers import revolved

from core.axis import Axis
from core.meshutil import submesh
from core.repair_revolve import uncovered_faces
from core.seam_fit import (
    SectionDeformation,
    fit_fill_to_input,
    harmonic_offsets,
    surface_offsets,
)


def cylinder(radius, n_rings=41, n_theta=120):
    """A cylinder of height 1 about +Y, outward-oriented: V, F, angle and height per face."""
    profile = np.column_stack([np.full(n_rings, radius), np.linspace(0.0, 1.0, n_rings)])
    V, F, _ = revolved(profile, n_theta)
    centroids = V[F].mean(axis=1)
    return V, F, np.arctan2(centroids[:, 2], centroids[:, 0]), centroids[:, 1]


def window(angle, height):
    return (np.abs(angle) < 0.6) & (np.abs(height - 0.5) < 0.25)


def radii(V):
    return np.hypot(V[:, 0], V[:, 2])


def test_a_fill_cut_from_a_rounder_solid_is_fitted_onto_the_out_of_round_wall():
    # The input is an ellipse in section, 3 % wider than the revolved solid where a
    # window was knocked out (angle 0) and 3 % narrower a quarter turn away.
    V, F, angle, height = cylinder(1.0)
    in_V, in_F, _ = submesh(V * np.array([1.03, 1.0, 0.97]), F, ~window(angle, height))
    fill = uncovered_faces(V, F, in_V, in_F, 0.05)
    assert 0 < fill.sum() < window(angle, height).sum()
    moved, measured, shift = fit_fill_to_input(V, F, fill, in_V, in_F, reach=0.05,
                                               break_reach=0.01)
    assert measured > 50
    used = np.unique(F[fill])
    # Onto the ellipse: the radius the stretched surface has at each vertex's angle.
    theta = np.arctan2(moved[used, 2], moved[used, 0])
    wall = 1.0 / np.hypot(np.cos(theta) / 1.03, np.sin(theta) / 0.97)
    assert np.abs(radii(V[used]) - wall).max() > 0.02  # a step of 2-3 % before
    assert np.abs(radii(moved[used]) - wall).max() < 0.008
    assert shift == pytest.approx(0.025, abs=0.005)
    # Only the fill moves.
    others = np.setdiff1d(np.arange(len(V)), used)
    np.testing.assert_array_equal(moved[others], V[others])


def test_with_the_axis_a_wide_gap_follows_the_wall_measured_all_round():
    # A third of the circumference knocked out of a wall set off the revolved solid by a
    # shift towards the gap's middle and a scale, both changing with height (as a tilted
    # axis and a profile inside the wall leave): the offsets at the gap's two edges alone
    # miss how far the wall stands out in its middle.
    V, F, angle, height = cylinder(1.0, n_theta=180)
    gap = (np.abs(angle) < 1.05) & (np.abs(height - 0.5) < 0.3)

    def centre(h):
        return np.column_stack([0.02 + 0.01 * h, np.zeros_like(h), np.zeros_like(h)])

    def scale(h):
        return 1.02 + 0.01 * h

    h = V[:, 1]
    wall = V * np.column_stack([scale(h), np.ones_like(h), scale(h)]) + centre(h)
    in_V, in_F, _ = submesh(wall, F, ~gap)
    fill = uncovered_faces(V, F, in_V, in_F, 0.08)
    used = np.unique(F[fill])
    axis = Axis(direction=np.array([0.0, 1.0, 0.0]), point=np.zeros(3))

    def error(moved):  # distance from the wall at the moved vertex's height and angle
        q = moved[used]
        return np.abs(radii(q - centre(q[:, 1])) - scale(q[:, 1]))

    edges_only, _, _ = fit_fill_to_input(V, F, fill, in_V, in_F, reach=0.08, break_reach=0.01)
    with_axis, measured, _ = fit_fill_to_input(V, F, fill, in_V, in_F, reach=0.08,
                                               break_reach=0.01, axis=axis)
    assert measured > 50
    assert error(V).max() > 0.05  # the solid as revolved
    assert error(edges_only).max() > 0.003
    assert error(with_axis).max() < 0.001
    assert np.median(error(with_axis)) < 0.3 * np.median(error(edges_only))


def test_section_deformation_recovers_a_shift_and_a_scale_that_change_with_height():
    # Points of a unit cylinder; the measured surface is shifted by 0.02 + 0.01 h along x
    # and scaled by 1 + 0.03 - 0.02 h.
    rng = np.random.default_rng(0)
    theta, h = rng.uniform(-np.pi, np.pi, 3000), rng.uniform(0.0, 1.0, 3000)
    P = np.column_stack([np.cos(theta), h, np.sin(theta)])
    normals = P * np.array([1.0, 0.0, 1.0])
    offsets = (0.02 + 0.01 * h) * np.cos(theta) + (0.03 - 0.02 * h)
    axis = Axis(direction=np.array([0.0, 1.0, 0.0]), point=np.zeros(3))
    moved = SectionDeformation(P, normals, offsets, axis)(P)
    np.testing.assert_allclose(moved[:, 1], 0.0, atol=1e-12)  # perpendicular to the axis
    # To within the pull towards no deformation: 5 % of the largest offset.
    np.testing.assert_allclose(np.einsum("ij,ij->i", moved, normals), offsets,
                               atol=0.05 * np.abs(offsets).max())
    # A dent (a tenth of the points 0.2 inside) pulls it little: unweighted, the scale
    # would fall by 0.02; reweighted, the fit stays within 0.0075 of the wall.
    dented = offsets - 0.2 * (np.arange(3000) % 10 == 0)
    moved = SectionDeformation(P, normals, dented, axis)(P)
    np.testing.assert_allclose(np.einsum("ij,ij->i", moved, normals), offsets, atol=0.0075)
    # Too few points for its coefficients: refused, not guessed.
    with pytest.raises(ValueError, match="too few"):
        SectionDeformation(P[:10], normals[:10], offsets[:10], axis)


def test_a_band_lost_above_a_cut_takes_the_offset_measured_below_it():
    # The input's wall lies 2 % outside the solid and lost everything above half its
    # height: the fill continues it at about its own radius, not the solid's.
    V, F, _, height = cylinder(1.0)
    in_V, in_F, _ = submesh(V * np.array([1.02, 1.0, 1.02]), F, height < 0.5)
    fill = uncovered_faces(V, F, in_V, in_F, 0.05)
    moved, measured, _ = fit_fill_to_input(V, F, fill, in_V, in_F, reach=0.05,
                                           break_reach=0.01)
    assert measured > 100
    used = np.unique(F[fill])
    # Carried as vectors, a radial offset fades slowly over the radius's length: 0.0175
    # at the top, half the radius above the cut.
    assert radii(moved[used]).min() > 1.015 and radii(moved[used]).max() < 1.0205


def test_a_sheet_facing_away_from_the_input_measures_nothing_and_stays():
    # The inner sheet of a revolved wall beside an input with no inner surface (a solid
    # lump): the input's faces there face the other way, so nothing is moved.
    V, F, angle, height = cylinder(0.95)
    V_in, F_in = V, F[:, ::-1]
    lump_V, lump_F, _ = submesh(V / 0.95 * 0.96, F, ~window(angle, height))
    fill = uncovered_faces(V_in, F_in, lump_V, lump_F, 0.02)
    assert 0 < fill.sum() < len(F_in)
    moved, measured, shift = fit_fill_to_input(V_in, F_in, fill, lump_V, lump_F, reach=0.1,
                                               break_reach=0.01)
    assert measured == 0 and shift == 0.0
    np.testing.assert_array_equal(moved, V_in)
    # The lump's surface does lie straight across: only the way it faces rules it out.
    inward = -V_in * np.array([1.0, 0.0, 1.0])
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    across, _, _ = surface_offsets(V_in, inward, lump_V, lump_F, reach=0.1, min_cos=-1.1)
    assert across.sum() > 100


def test_surface_offsets_measure_only_surface_straight_across_and_within_reach():
    V, F, _, _ = cylinder(1.0)
    P = np.array([[0.98, 0.5, 0.0], [0.8, 0.5, 0.0], [0.98, 1.2, 0.0]])
    normals = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    measured, offset, _ = surface_offsets(P, normals, V, F, reach=0.1)
    # Straight across; too far; beside the top edge, not across.
    assert measured.tolist() == [True, False, False]
    assert offset[0] == pytest.approx(0.02, abs=2e-3)


def test_harmonic_offsets_are_linear_along_a_strip_and_zero_on_a_part_without_values():
    # A strip of 11 x 2 vertices, and a separate triangle.
    x = np.arange(11, dtype=float)
    V = np.concatenate([np.column_stack([x, np.zeros(11)]), np.column_stack([x, np.ones(11)])])
    V = np.column_stack([V, np.zeros(22)])
    i = np.arange(10)
    F = np.concatenate([np.column_stack([i, i + 1, i + 11]),
                        np.column_stack([i + 1, i + 12, i + 11])])
    F = np.concatenate([F, [[22, 23, 24]]])
    V = np.concatenate([V, [[0.0, 5.0, 0.0], [1.0, 5.0, 0.0], [0.0, 6.0, 0.0]]])
    ends = np.array([0, 11, 10, 21])
    field = harmonic_offsets(V, F, ends, np.array([0.0, 0.0, 1.0, 1.0]))
    np.testing.assert_allclose(field[:11], x / 10.0, atol=1e-6)
    np.testing.assert_allclose(field[11:22], x / 10.0, atol=1e-6)
    np.testing.assert_allclose(field[22:], 0.0, atol=1e-6)
