"""Auto mode and the never-worse check, on pots that lost a band all the way round."""

import igl
import numpy as np
import pytest

from core.completion import CompletionReference
from core.fill_check import TOP_NOTE, check_fill, doubled_wall, polygon_signed_distance
from core.profile import extract_profile
from core.repair import MODES, Repairer, repair
from core.support import symmetric_support
from devtools import synthetic


def won_back(after, before):
    return (after - before) / (1 - before)


def distance(X, V, F):
    return np.sqrt(igl.point_mesh_squared_distance(X, V, F)[0])


def broken_case(kind, seed, n_vertices=6000, **band):
    intact = synthetic.make_pot(kind, rng=seed, n_vertices=n_vertices)
    broken = synthetic.break_band(intact, rng=seed + 1, **band)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    reference = CompletionReference(intact.V, intact.F, n_points=60_000, rng=0)
    return intact, broken, mask, reference


@pytest.fixture(scope="module")
def neck_with_lip():
    """A bottle whose neck is lost all round, a quarter of the lip left in place."""
    return broken_case("bottle", 3, low=0.62, high=1.01, fragment=0.25)


@pytest.fixture(scope="module")
def base_with_foot():
    """A jar whose base is lost all round, a sherd of the foot left in place."""
    return broken_case("jar", 5, low=-0.01, high=0.18, fragment=0.3)


def heights_of(X, axis):
    return (X - axis.point) @ axis.direction


def test_a_neck_lost_all_round_is_filled_from_the_profile_and_the_lip_from_copies(
        neck_with_lip):
    intact, broken, mask, reference = neck_with_lip
    before = reference.score(broken.V, broken.F)
    result = repair(broken.V, broken.F, broken.axis, mask, rng=0)
    assert result.mode == "auto"
    after = reference.score(*result.repaired)
    # The outer and inner wall continued across by splines: 0.77 here (0.55 when the
    # bridge followed the outer edge's end directions only).
    assert won_back(after, before) > 0.7, f"E {before:.3f} -> {after:.3f}"
    fill_V, fill_F = result.fill
    diag = np.linalg.norm(np.ptp(intact.V, axis=0))
    # The fill lies on the intact pot: copies and profile alike.
    assert np.quantile(distance(fill_V, intact.V, intact.F), 0.9) < 0.03 * diag
    # Heights between the shoulder and the lip sherd were filled: none of them survived.
    h = heights_of(fill_V[fill_F].mean(axis=1), broken.axis)
    assert ((h > 0.72) & (h < 0.85)).sum() > 100
    assert any("smooth wall" in note for note in result.notes)
    assert any("from the profile" in note for note in result.notes)
    assert TOP_NOTE not in result.notes  # the lip sherd shows the top
    # Rotate mode alone has no copy at heights lost all round: the reason for auto mode.
    rotated = repair(broken.V, broken.F, broken.axis, mask, mode="rotate", rng=0)
    assert won_back(after, before) > won_back(reference.score(*rotated.repaired), before) + 0.2


def test_a_neck_lost_with_nothing_above_is_said_so_and_not_invented():
    _, broken, mask, _ = broken_case("bottle", 3, low=0.62, high=1.05)
    highest = heights_of(broken.V, broken.axis).max()
    for mode in ("auto", "revolve"):
        result = repair(broken.V, broken.F, broken.axis, mask, mode=mode, rng=0)
        assert TOP_NOTE in result.notes, mode
        # The fill stops at the break: it rises no higher than a wall thickness above it.
        fill_h = heights_of(result.fill[0], broken.axis)
        assert fill_h.max() < highest + result.profile.wall_thickness, mode


def test_a_base_lost_all_round_with_a_foot_sherd_is_joined_across(base_with_foot):
    _, broken, mask, reference = base_with_foot
    before = reference.score(broken.V, broken.F)
    result = repair(broken.V, broken.F, broken.axis, mask, rng=0)
    after = reference.score(*result.repaired)
    assert won_back(after, before) > 0.4, f"E {before:.3f} -> {after:.3f}"
    assert result.profile.has_base


def test_a_base_lost_with_nothing_below_is_inferred_only_when_asked_and_said_so():
    _, broken, mask, reference = broken_case("vase", 7, low=-0.06, high=0.15)
    before = reference.score(broken.V, broken.F)
    plain = repair(broken.V, broken.F, broken.axis, mask, rng=0)
    assert any("none is invented" in note for note in plain.notes)
    assert TOP_NOTE not in plain.notes  # the rim survives
    assert not plain.profile.has_base
    plain_after = reference.score(*plain.repaired)
    assert plain_after >= before
    # Revolve mode says so too, and its solid has no floor: nothing near the axis.
    revolved = repair(broken.V, broken.F, broken.axis, mask, mode="revolve", rng=0)
    assert any("none is invented" in note for note in revolved.notes)
    solid_V = revolved.solid[0]
    off_axis = np.linalg.norm(np.cross(solid_V - broken.axis.point, broken.axis.direction),
                              axis=1)
    # The narrowest inner wall (a neck) lies 1.5 wall thicknesses (0.06) from the axis.
    assert off_axis.min() > 0.03
    closed = repair(broken.V, broken.F, broken.axis, mask, rng=0, complete_base=True)
    assert closed.profile.has_base
    inferred = [note for note in closed.notes if "inferred a base" in note]
    assert len(inferred) == 1 and "at height" in inferred[0] and "a guess" in inferred[0]
    assert not any("none is invented" in note for note in closed.notes)
    # The wall goes on down its own curve and a floor closes it, below the lowest
    # surviving wall and at most BASE_DEPTH of the surviving height lower.
    fill_V = closed.fill[0]
    h = heights_of(fill_V, broken.axis)
    radius = np.linalg.norm(np.cross(fill_V - broken.axis.point, broken.axis.direction), axis=1)
    surviving = heights_of(broken.V, broken.axis)
    lowest, height = surviving.min(), np.ptp(surviving)
    floor = radius < 0.05
    assert floor.any()
    assert (h[floor] < lowest).all() and (h[floor] > lowest - 0.16 * height).all()
    # Here (a base lost up to 0.15 of the height) the inferred base wins most of it back.
    after = reference.score(*closed.repaired)
    assert won_back(after, before) > won_back(plain_after, before) + 0.3, (
        f"E {before:.3f}: plain {plain_after:.3f}, inferred {after:.3f}")


def test_auto_is_never_below_revolve_where_copies_leave_holes():
    """A jar with a handle lost its base, a foot sherd left: the copies cover only part of
    the heights the sherd shows; the profile fills the rest (auto 0.33 against revolve
    0.73 when the profile was kept off every height some angle shows)."""
    intact = synthetic.make_pot("jar", rng=5, n_vertices=6000, handles=1)
    broken = synthetic.break_band(intact, -0.01, 0.18, fragment=0.3, rng=6)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    reference = CompletionReference(intact.V, intact.F, n_points=60_000, rng=0)
    before = reference.score(broken.V, broken.F)
    repairer = Repairer(broken.V, broken.F, broken.axis, mask)
    score = {mode: reference.score(*repairer.run(mode=mode, rng=0).repaired) for mode in MODES}
    assert score["auto"] >= before
    assert won_back(score["auto"], before) > 0.6, score
    assert score["auto"] >= max(score["rotate"], score["revolve"]) - 0.005, score


def test_never_worse_than_the_input_in_any_mode_when_most_of_the_body_is_lost():
    """A vase keeps its base and a lip sherd only: across that gap the profile is a guess
    (the note says so), and no mode may score below the broken input."""
    intact = synthetic.make_pot("vase", rng=0, n_vertices=6000)
    broken = synthetic.break_band(intact, 0.2, 0.96, fragment=0.3, rng=1)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    reference = CompletionReference(intact.V, intact.F, n_points=60_000, rng=0)
    before = reference.score(broken.V, broken.F)
    repairer = Repairer(broken.V, broken.F, broken.axis, mask)
    notes = []
    for mode in MODES:
        result = repairer.run(mode=mode, rng=0)
        assert reference.score(*result.repaired) >= before, mode
        notes += result.notes
    assert any("too long to interpolate" in note for note in notes)


def test_the_check_drops_fill_through_the_wall_outside_the_envelope_or_doubled():
    pot = synthetic.make_pot("jar", rng=2, n_vertices=6000)
    axis = pot.axis
    profile = extract_profile(pot.V, pot.F, axis, rng=0, n_samples=60_000)
    t = profile.wall_thickness
    # Small triangles: in the middle of the wall, far outside the pot, and on the outer wall.
    outer = np.hypot(pot.V[:, 0], pot.V[:, 2])[np.abs(pot.V[:, 1] - 0.5) < 0.01].max()
    centres = np.array([[outer - 0.5 * t, 0.5, 0.0], [outer + 5 * t, 0.5, 0.0],
                        [0.0, 0.5, outer + 0.3 * t]])
    tri = np.array([[0.0, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]])
    fill_V = np.vstack([c + tri for c in centres])
    fill_F = np.arange(9).reshape(3, 3)
    keep, counts = check_fill(fill_V, fill_F, pot.V, pot.F, axis, profile)
    assert keep.tolist() == [False, False, True]
    assert counts["inside wall"] == 1 and counts["outside envelope"] == 1
    # The same triangle again, facing the same way, is a double of the kept one.
    keep, counts = check_fill(fill_V[6:], fill_F[:1], pot.V, pot.F, axis, profile,
                              others=(fill_V[6:] + np.array([0, 0, 0.1 * t]), fill_F[:1]))
    assert keep.tolist() == [False] and counts["overlap"] == 1


def test_the_check_drops_a_profile_skin_beside_a_wall_the_input_still_has():
    """A fill triangle 0.6 wall thicknesses outside the outer wall, facing out as the wall
    does, doubles it (a profile that took a handle's root for wall revolves such a skin);
    the same triangle facing in has only the wall's far side along its normal, beyond the
    wall thickness; in a hole through the wall the triangle has nothing along its normal."""
    pot = synthetic.make_pot("jar", rng=2, n_vertices=6000)
    profile = extract_profile(pot.V, pot.F, pot.axis, rng=0, n_samples=60_000)
    t = profile.wall_thickness
    outer = np.hypot(pot.V[:, 0], pot.V[:, 2])[np.abs(pot.V[:, 1] - 0.5) < 0.01].max()
    covered = 0.01 * float(np.linalg.norm(np.ptp(pot.V, axis=0)))
    out_tri = np.array([[-0.005, -0.005, 0.0], [0.005, -0.005, 0.0], [0.0, 0.005, 0.0]])
    skin = out_tri + np.array([0.0, 0.5, outer + 0.6 * t])
    fill_V = np.vstack([skin, skin])
    fill_F = np.array([[0, 1, 2], [5, 4, 3]])  # facing out (+z, radial), facing in
    keep, counts = check_fill(fill_V, fill_F, pot.V, pot.F, pot.axis, profile,
                              covered=covered)
    assert keep.tolist() == [False, True] and counts["doubles wall"] == 1
    # Without `covered` the test is off (the copies of rotate mode are not checked so).
    assert check_fill(fill_V, fill_F, pot.V, pot.F, pot.axis, profile)[0].all()
    # A hole 4 wall thicknesses across the wall there: the skin has no wall beside it.
    at = np.array([0.0, 0.5, outer])
    far = np.linalg.norm(pot.V[pot.F].mean(axis=1) - at, axis=1) > 4 * t
    centroid = skin.mean(axis=0, keepdims=True)
    normal = np.array([[0.0, 0.0, 1.0]])
    assert doubled_wall(centroid, normal, pot.V, pot.F, t, 0.5 * covered).tolist() == [True]
    assert doubled_wall(centroid, normal, pot.V, pot.F[far], t,
                        0.5 * covered).tolist() == [False]


def test_polygon_signed_distance_is_negative_inside():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    points = np.array([[0.5, 0.5], [0.5, 0.9], [2.0, 0.5], [0.5, -0.25]])
    np.testing.assert_allclose(polygon_signed_distance(points, square),
                               [-0.5, -0.1, 1.0, 0.25])


def test_polygon_signed_distance_matches_every_edge_measured():
    """The KD-tree shortcut gives what measuring every edge gives, near and far, on a
    profile-like polygon with one long edge along the axis."""
    s = np.linspace(0, np.pi, 200)
    outer = np.c_[0.3 + 0.1 * np.sin(3 * s), s / np.pi]
    inner = outer[::-1] - [0.05, 0.0]
    polygon = np.vstack([[0.0, -0.05], [0.3, -0.05], outer, inner[:-20], [0.0, 0.3]])
    rng = np.random.default_rng(0)
    points = np.vstack([rng.uniform([-0.2, -0.3], [0.7, 1.3], size=(2000, 2)),
                        polygon + rng.normal(0.0, 0.01, polygon.shape)])
    A, AB = polygon, np.roll(polygon, -1, axis=0) - polygon
    t = np.clip(np.einsum("kpi,pi->kp", points[:, None] - A, AB) / (AB**2).sum(1), 0, 1)
    distance = np.linalg.norm(points[:, None] - (A + t[..., None] * AB), axis=2).min(axis=1)
    y = points[:, None, 1]
    B = A + AB
    crosses = ((A[:, 1] > y) != (B[:, 1] > y)) & (
        points[:, None, 0] < A[:, 0] + (y - A[:, 1]) * AB[:, 0] / np.where(AB[:, 1], AB[:, 1], 1))
    inside = crosses.sum(axis=1) % 2 == 1
    np.testing.assert_allclose(polygon_signed_distance(points, polygon),
                               np.where(inside, -distance, distance), atol=1e-12)


def test_the_cut_end_of_a_narrow_wall_is_not_taken_for_a_broken_floor():
    """A real flower pot, its bottom 0.15 of the height cut off square to the axis.

    Its tapered wall ends within half the largest radius of the axis, where a floor
    broken short of the axis would end; read as one, a floor was laid across the cut
    (all false volume) and the repair scored below its input (E 0.831 -> 0.780).
    """
    from benchmarks.base_inference import real_cases

    _, _, _, intact, (V, F), axis = next(real_cases(["flower_pot_goo"], [0.15]))
    reference = CompletionReference(*intact, n_points=60_000, rng=0)
    before = reference.score(V, F)
    mask = symmetric_support(V, axis, F=F).mask
    result = repair(V, F, axis, mask, rng=1)
    assert not result.profile.has_base
    assert not any("extended the base" in note for note in result.notes)
    assert any("none is invented" in note for note in result.notes)
    assert reference.score(*result.repaired) >= before
