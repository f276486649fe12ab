import numpy as np
import pytest
from vessels import WALL, hausdorff, vase_mesh

from core.profile import extract_profile


def test_profile_of_a_surface_of_revolution_matches_its_generator():
    V, F, axis, section = vase_mesh()
    diag = np.linalg.norm(V.max(0) - V.min(0))
    profile = extract_profile(V, F, axis, rng=0, n_samples=100_000)
    assert hausdorff(profile.polygon, section) < 0.01 * diag
    assert profile.has_base and profile.has_rim
    assert profile.wall_thickness == pytest.approx(WALL, rel=0.2)
    true_area = 0.5 * np.sum(section[:, 0] * np.roll(section[:, 1], -1)
                             - np.roll(section[:, 0], -1) * section[:, 1])
    assert profile.area == pytest.approx(true_area, rel=0.03)
    assert profile.angular_coverage > 0.9
    # Counter-clockwise, radii non-negative, the base centre on the axis.
    assert profile.area > 0 and (profile.polygon[:, 0] >= 0).all()
    assert (profile.polygon[:, 0] == 0).sum() >= 2


def test_same_seed_same_profile_and_any_pose():
    V, F, axis, section = vase_mesh()
    a = extract_profile(V, F, axis, rng=3, n_samples=50_000)
    b = extract_profile(V, F, axis, rng=3, n_samples=50_000)
    np.testing.assert_array_equal(a.polygon, b.polygon)
    # A rigid motion of mesh and axis together leaves the profile where it was.
    angle = 0.7
    R = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    A = np.eye(4)
    A[:3, :3], A[:3, 3] = R, [0.3, -1.0, 2.0]
    moved = axis.transformed(A)
    c = extract_profile(V @ R.T + A[:3, 3], F, moved, rng=3, n_samples=50_000)
    # Heights are measured from the axis point, which moved with the mesh.
    diag = np.linalg.norm(V.max(0) - V.min(0))
    assert hausdorff(c.polygon, section) < 0.01 * diag


def test_half_a_vessel_gives_the_whole_profile():
    V, F, axis, section = vase_mesh(rng=1)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    half = V[:, 0] > 0.05
    profile = extract_profile(V, F, axis, half, rng=0, n_samples=100_000)
    assert hausdorff(profile.polygon, section) < 0.01 * diag
    assert 0.4 < profile.angular_coverage < 0.6


def test_a_handle_outside_the_support_is_rejected():
    V, F, axis, section = vase_mesh(rng=2)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    # A closed handle: a small tube bent along the outside of the wall at one angle.
    t = np.linspace(0, np.pi, 40)
    s = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    centre = np.stack([0.42 + 0.15 * np.sin(t), 0.5 + 0.2 * np.cos(t), np.zeros_like(t)], 1)
    T, S = np.meshgrid(np.arange(40), np.arange(12), indexing="ij")
    tube = centre[T] + 0.03 * np.stack(
        [np.cos(s)[S] * np.sin(t)[T], np.cos(s)[S] * np.cos(t)[T], np.sin(s)[S]], -1
    )
    HV = tube.reshape(-1, 3)
    a = (T[:-1] * 12 + S[:-1]).ravel()
    b = (T[:-1] * 12 + (S[:-1] + 1) % 12).ravel()
    c, d = b + 12, a + 12
    HF = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + len(V)
    V2, F2 = np.concatenate([V, HV]), np.concatenate([F, HF])
    with_handle = extract_profile(V2, F2, axis, rng=0, n_samples=100_000)
    assert hausdorff(with_handle.polygon, section) < 0.01 * diag
    assert with_handle.polygon[:, 0].max() < section[:, 0].max() + 0.01 * diag
    assert any("few angles" in note for note in with_handle.notes)


def test_missing_base_is_closed_across_the_break_or_completed_on_request():
    V, F, axis, section = vase_mesh(rng=4)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    upper = V[:, 1] > 0.4
    profile = extract_profile(V, F, axis, upper, rng=0, n_samples=100_000)
    assert not profile.has_base and profile.has_rim
    assert profile.height_range[0] == pytest.approx(0.4, abs=0.02)
    # Everything extracted lies on or between the true walls above the break.
    truth_above = section[section[:, 1] > 0.38]
    assert (profile.polygon[:, 0] > 0.15).all()
    assert hausdorff(profile.polygon[profile.polygon[:, 1] > 0.45],
                     truth_above[truth_above[:, 1] > 0.45]) < 0.02 * diag
    # Nothing shows how far down the floor was: the notes say so and none is invented.
    assert any("none is invented" in note for note in profile.notes)
    completed = extract_profile(V, F, axis, upper, rng=0, n_samples=100_000, complete_base=True)
    assert completed.has_base
    assert any("inferred a base" in note and "a guess" in note for note in completed.notes)
    assert completed.area > profile.area
    assert (completed.polygon[:, 0] == 0).any()


def test_bad_input():
    V, F, axis, _ = vase_mesh()
    with pytest.raises(ValueError, match="support_mask"):
        extract_profile(V, F, axis, np.ones(10, dtype=bool))
    with pytest.raises(ValueError, match="support"):
        extract_profile(V, F, axis, np.zeros(len(V), dtype=bool))
    with pytest.raises(ValueError):
        extract_profile(V[:, :2], F, axis)


def test_a_curved_band_missing_all_round_is_bridged_smoothly_with_the_wall_thickness():
    V, F, axis, section = vase_mesh(rng=8)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    # The wall bulges out and back in across the lost band: a chord would cut the bulge.
    outside_band = (V[:, 1] < 0.25) | (V[:, 1] > 0.6)
    profile = extract_profile(V, F, axis, outside_band, rng=0, n_samples=100_000)
    assert any("smooth wall" in note for note in profile.notes)
    assert hausdorff(profile.polygon, section) < 0.01 * diag
    true_area = 0.5 * np.sum(section[:, 0] * np.roll(section[:, 1], -1)
                             - np.roll(section[:, 0], -1) * section[:, 1])
    assert profile.area == pytest.approx(true_area, rel=0.06)


def test_a_band_missing_all_round_is_bridged():
    V, F, axis, section = vase_mesh(rng=8)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    outside_band = (V[:, 1] < 0.5) | (V[:, 1] > 0.62)
    profile = extract_profile(V, F, axis, outside_band, rng=0, n_samples=100_000)
    assert any("bridged" in note for note in profile.notes)
    assert profile.height_range == pytest.approx([0.0, 1.0], abs=0.01)
    assert profile.has_base and profile.has_rim
    # The gentle wall of this vase is nearly straight across the band.
    assert hausdorff(profile.polygon, section) < 0.015 * diag


def test_a_wall_seen_from_one_side_only_gets_the_wall_thickness():
    V, F, axis, section = vase_mesh(rng=9)
    diag = np.linalg.norm(V.max(0) - V.min(0))
    # Strip the outer wall, all round, over a band of heights; the inner wall stays.
    centroid = V[F].mean(axis=1)
    radius = np.hypot(centroid[:, 0], centroid[:, 2])
    h = centroid[:, 1]
    r_mid = 0.3 + 0.12 * np.sin(1.3 * np.pi * h) - WALL / 2
    outer_band = (h > 0.45) & (h < 0.6) & (radius > r_mid)
    kept = F[~outer_band]
    used, inverse = np.unique(kept.ravel(), return_inverse=True)
    BV, BF = V[used], inverse.reshape(kept.shape)
    profile = extract_profile(BV, BF, axis, rng=0, n_samples=100_000)
    assert any("one side only" in note for note in profile.notes)
    assert hausdorff(profile.polygon, section) < 0.01 * diag
    true_area = 0.5 * np.sum(section[:, 0] * np.roll(section[:, 1], -1)
                             - np.roll(section[:, 0], -1) * section[:, 1])
    assert profile.area == pytest.approx(true_area, rel=0.05)


def test_a_floor_broken_short_of_the_axis_is_continued_to_it():
    from devtools import synthetic

    pot = synthetic.make_pot("vase", rng=3, n_vertices=8000)
    h = pot.V[:, 1]
    radius = np.hypot(pot.V[:, 0], pot.V[:, 2])
    # The floor's centre broken away (radius below 0.08, both floor surfaces): the ring
    # left runs from there out to the wall, and is continued to the axis.
    holed = ~((radius[pot.F] < 0.08) & (h[pot.F] < 0.15)).any(axis=1)
    with_hole = extract_profile(pot.V, pot.F[holed], pot.axis, rng=0, n_samples=60_000)
    assert any("extended the base" in note for note in with_hole.notes)
    assert with_hole.has_base
    on_axis = with_hole.polygon[with_hole.polygon[:, 0] == 0]
    assert on_axis[:, 1].min() == pytest.approx(0.0, abs=0.02)
