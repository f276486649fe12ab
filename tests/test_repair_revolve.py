import igl
import numpy as np
import pytest
from vessels import remove_ball, section_volume, vase_mesh, vase_section

from core.axis import Axis
from core.meshutil import is_watertight, signed_volume
from core.repair_revolve import repair_revolve, revolve_profile


def check_closed_outward(V, F):
    assert is_watertight(F)
    assert igl.is_edge_manifold(F)[0]
    assert signed_volume(V, F) > 0
    area = igl.doublearea(V, F)
    assert area.min() > 0


def test_revolved_section_is_closed_oriented_and_has_the_pappus_volume():
    section = vase_section()
    axis = Axis([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    V, F = revolve_profile(section, axis, segments=256)
    check_closed_outward(V, F)
    # A regular polygon of n sides has area n sin(2 pi / n) / (2 pi) of its circle.
    n = 256
    shrink = n * np.sin(2 * np.pi / n) / (2 * np.pi)
    assert signed_volume(V, F) == pytest.approx(section_volume(section) * shrink, rel=1e-3)
    # Each vertex on the axis becomes one pole, placed on the axis.
    on_axis = axis.distance_to_points(V) < 1e-9
    assert on_axis.sum() == 2
    assert np.ptp((V - axis.point) @ axis.direction) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "section",
    [
        np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),  # a cone
        np.array([[0.0, 0.5], [1.0, 0.0], [1.0, 1.0]]),  # touches the axis at one point
        np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]]),  # a ring, no pole
    ],
)
def test_poles_and_rings_make_no_degenerate_or_non_manifold_faces(section):
    axis = Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])
    V, F = revolve_profile(section, axis, segments=64)
    check_closed_outward(V, F)
    assert igl.is_vertex_manifold(F)[0]
    assert signed_volume(V, F) == pytest.approx(section_volume(section), rel=0.01)


def test_revolve_rejects_bad_profiles():
    axis = Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError):
        revolve_profile(np.array([[0.0, 0.0], [1.0, 0.0]]), axis)
    with pytest.raises(ValueError):
        revolve_profile(np.array([[-1.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), axis)
    with pytest.raises(ValueError):
        revolve_profile(np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]]), axis)


def test_repair_of_a_broken_vase_restores_the_solid_and_fills_the_hole():
    V, F, axis, section = vase_mesh(rng=5)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    centre, radius = np.array([0.42, 0.55, 0.0]), 0.15
    BV, BF = remove_ball(V, F, centre, radius)
    support = np.ones(len(BV), dtype=bool)
    result = repair_revolve(BV, BF, axis, support, rng=0)
    check_closed_outward(result.solid_V, result.solid_F)
    assert signed_volume(result.solid_V, result.solid_F) == pytest.approx(
        section_volume(section), rel=0.02
    )
    # The fill covers the hole in both walls, and nothing else.
    assert len(result.fill_F) > 0
    assert np.linalg.norm(result.fill_V - centre, axis=1).max() < radius + 0.02 * diag
    fill_area = igl.doublearea(result.fill_V, result.fill_F).sum() / 2
    hole_area = (igl.doublearea(V, F).sum() - igl.doublearea(BV, BF).sum()) / 2
    assert 0.5 * hole_area < fill_area < 1.1 * hole_area
    assert set(result.timings) == {"profile", "revolve", "fill"}
    # The repaired output keeps the input beside the solid.
    assert len(result.repaired_F) == len(result.solid_F) + len(BF)
    assert len(result.repaired_V) == len(result.solid_V) + len(BV)
    # Default resolution follows the input's mean edge length.
    edge = igl.avg_edge_length(BV, BF)
    assert 0.3 * edge < igl.avg_edge_length(result.solid_V, result.solid_F) < 3 * edge


def test_repair_is_placed_back_in_the_input_coordinates():
    V, F, axis, section = vase_mesh(rng=6, segments=80)
    angle = 1.1
    R = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]])
    A = np.eye(4)
    A[:3, :3], A[:3, 3] = 2.0 * R, [5.0, -3.0, 1.0]  # rotation, scale 2, translation
    moved = V @ A[:3, :3].T + A[:3, 3]
    result = repair_revolve(moved, F, axis.transformed(A), None, rng=0)
    sqr, _, _ = igl.point_mesh_squared_distance(result.solid_V, moved, F)
    diag = np.linalg.norm(moved.max(0) - moved.min(0))
    assert np.sqrt(sqr).max() < 0.01 * diag
    assert signed_volume(result.solid_V, result.solid_F) == pytest.approx(
        8.0 * section_volume(section), rel=0.02
    )
    # Nothing is missing, so there is (almost) nothing to fill.
    assert len(result.fill_F) < 0.01 * len(result.solid_F)


def test_the_fill_of_an_out_of_round_vase_is_fitted_to_its_surface():
    # The vase is 3 % wider across the hole than a quarter turn away: the revolved
    # profile (the mean over every angle) stands inside its wall there.
    V, F, axis, _ = vase_mesh(rng=7)
    V = V * np.array([1.03, 1.0, 0.97])
    BV, BF = remove_ball(V, F, np.array([0.43, 0.55, 0.0]), 0.15)
    support = np.ones(len(BV), dtype=bool)
    off_by = {}
    for fit in (False, True):
        result = repair_revolve(BV, BF, axis, support, rng=0, fit_to_surface=fit)
        distance = np.sqrt(igl.point_mesh_squared_distance(result.fill_V, V, F)[0])
        off_by[fit] = np.median(distance)
        assert any(n.startswith("fill fitted to the surface") for n in result.notes) == fit
    diag = np.linalg.norm(np.ptp(V, axis=0))
    assert off_by[False] > 0.005 * diag
    assert off_by[True] < 0.4 * off_by[False]
