import json
from pathlib import Path

import igl
import numpy as np
import pytest
from helpers import diagonal, sphere_mesh
from scipy.spatial import cKDTree

from core.axis import Axis, frame_from_axis
from core.meshio import read_mesh
from core.meshutil import boundary_or_crease_edge_faces, occupancy
from core.normal_line_fit import normal_line_axis_mesh
from core.validate import validate_mesh
from devtools.synthetic import (
    KINDS,
    Pot,
    add_noise,
    break_band,
    break_pot,
    cut_pot,
    fracture_pot,
    fracture_solids,
    make_pot,
    random_pose,
    revolved_grid,
    shatter_pot,
    wear_breaks,
)


def area(pot):
    return 0.5 * igl.doublearea(pot.V, pot.F).sum()


def signed_volume(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0


def axis_coordinates(V, axis):
    """(radius, height) of each vertex about `axis`."""
    X = (V - axis.point) @ frame_from_axis(axis).T
    return np.hypot(X[:, 0], X[:, 2]), X[:, 1]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("handles", [0, 2])
def test_intact_pot_is_a_closed_oriented_solid(kind, handles):
    pot = make_pot(kind, rng=3, n_vertices=5000, handles=handles, bumps=handles)
    mesh = validate_mesh(pot.V, pot.F)
    assert mesh.notes == []
    assert mesh.n_components == 1
    assert abs(len(pot.V) - 5000) < 0.25 * 5000
    assert len(pot.handle) == len(pot.V)
    # Edge-manifold with consistently (oppositely) oriented neighbours, no
    # boundary, every vertex a disk, enclosing a positive volume.
    assert igl.is_edge_manifold(pot.F)[0]
    assert igl.is_vertex_manifold(pot.F).all()
    assert len(igl.boundary_facets(pot.F)[0]) == 0
    assert signed_volume(pot.V, pot.F) > 0
    assert len(pot.V) - 3 * len(pot.F) // 2 + len(pot.F) == 2 - 2 * handles  # Euler: genus


def test_triangulation_is_irregular_and_unfolded():
    pot = make_pot("vase", rng=0, n_vertices=6000)
    valence = np.bincount(pot.F.ravel())
    assert len(np.unique(valence)) >= 4  # not a grid of valence-6 vertices
    _, height = axis_coordinates(pot.V, pot.axis)
    # Vertices do not sit on a few shared heights (rings of a grid).
    assert len(np.unique(np.round(height, 9))) > 0.5 * len(pot.V)
    N = igl.per_face_normals(pot.V, pot.F, np.ones(3) / np.sqrt(3))
    TT, _ = igl.triangle_triangle_adjacency(pot.F)
    cos = np.einsum("ij,kij->ki", N, N[TT.T])
    assert (cos < -0.5).sum() == 0  # no face folded over its neighbour

    grid = make_pot("vase", rng=0, n_vertices=6000, irregular=False)
    counts = np.unique(np.round(axis_coordinates(grid.V, grid.axis)[1], 9), return_counts=True)[1]
    assert np.median(counts) > 20  # regular rings of many vertices at one height


def test_handle_mask_marks_what_sticks_out_of_the_body():
    plain = make_pot("jar", rng=5, n_vertices=6000)
    assert not plain.handle.any()
    for pot in (make_pot("jar", rng=5, n_vertices=6000, handles=1),
                make_pot("jar", rng=5, n_vertices=6000, bumps=3)):
        assert pot.handle.any()
        radius, height = axis_coordinates(pot.V, pot.axis)
        body_r, body_h = radius[~pot.handle], height[~pot.handle]
        bins = np.linspace(0, 1, 101)
        idx = np.clip(np.digitize(height, bins), 1, 100)
        body_idx = np.clip(np.digitize(body_h, bins), 1, 100)
        outer = np.zeros(102)
        np.maximum.at(outer, body_idx, body_r)
        # Handle and bump vertices lie outside the body's outer wall.
        outside = radius[pot.handle] > outer[idx[pot.handle]] - 1e-3
        assert outside.mean() > 0.9


def test_pose_moves_axis_with_the_vertices():
    pot = make_pot("bottle", rng=2, n_vertices=4000, handles=1)
    posed = random_pose(pot, rng=7)
    r0, h0 = axis_coordinates(pot.V, pot.axis)
    r1, h1 = axis_coordinates(posed.V, posed.axis)
    scale = np.median(r1[r0 > 0.1] / r0[r0 > 0.1])
    assert scale > 0
    np.testing.assert_allclose(r1, scale * r0, atol=1e-9 * scale)
    sign = np.sign(np.corrcoef(h0, h1)[0, 1])
    np.testing.assert_allclose(h1 - sign * scale * h0, (h1 - sign * scale * h0).mean(),
                               atol=1e-9 * scale)
    np.testing.assert_array_equal(posed.handle, pot.handle)
    np.testing.assert_array_equal(posed.F, pot.F)


def test_posed_body_is_rotationally_symmetric_about_the_true_axis():
    pot = random_pose(make_pot("vase", rng=4, n_vertices=8000), rng=1)
    diag = diagonal(pot.V)

    def outer_wall_spread(axis):
        radius, height = axis_coordinates(pot.V, axis)
        width = 0.002 * diag
        band = np.floor((height - height.min()) / width).astype(int)
        spreads = []
        for b in np.unique(band)[5:-5:7]:
            r = radius[band == b]
            outer = r[r > r.max() - 0.01 * diag]  # the outer wall, not the inner one
            if len(outer) > 10:
                spreads.append(np.ptp(outer))
        return np.median(spreads) / diag

    assert outer_wall_spread(pot.axis) < 0.004
    tilted = Axis(pot.axis.direction + 0.05 * np.cross(pot.axis.direction, [1.0, 0, 0]),
                  pot.axis.point)
    assert outer_wall_spread(tilted) > 3 * outer_wall_spread(pot.axis)


def test_same_seed_same_pot():
    a = make_pot("bowl", rng=11, n_vertices=3000, handles=1, bumps=2, noise=0.1)
    b = make_pot("bowl", rng=11, n_vertices=3000, handles=1, bumps=2, noise=0.1)
    c = make_pot("bowl", rng=12, n_vertices=3000, handles=1, bumps=2, noise=0.1)
    np.testing.assert_array_equal(a.V, b.V)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.handle, b.handle)
    assert a.V.shape != c.V.shape or not np.allclose(a.V, c.V)
    da = break_pot(cut_pot(a, 0.5, rng=3), 2, 0.1, rng=4)
    db = break_pot(cut_pot(b, 0.5, rng=3), 2, 0.1, rng=4)
    np.testing.assert_array_equal(da.V, db.V)
    np.testing.assert_array_equal(random_pose(da, rng=1).V, random_pose(db, rng=1).V)


def assert_sub_pot(part, whole):
    """`part` is `whole` restricted to some faces, with handle flags carried along."""
    dist, idx = cKDTree(whole.V).query(part.V)
    assert dist.max() == 0
    np.testing.assert_array_equal(part.handle, whole.handle[idx])
    assert part.axis == whole.axis
    used = np.zeros(len(part.V), bool)
    used[part.F.ravel()] = True
    assert used.all()
    # Nothing to repair: no degenerate faces, duplicates or unused vertices.
    assert all("separate parts" in note for note in validate_mesh(part.V, part.F).notes)


@pytest.mark.parametrize("keep", [0.75, 0.5, 0.25])
def test_cut_keeps_the_requested_area(keep):
    pot = make_pot("jar", rng=8, n_vertices=6000, handles=1)
    for seed in range(3):
        part = cut_pot(pot, keep, rng=seed)
        assert abs(area(part) / area(pot) - keep) < 0.03
        assert len(igl.boundary_facets(part.F)[0]) > 0
        assert_sub_pot(part, pot)


def test_cut_position_is_random():
    pot = make_pot("vase", rng=8, n_vertices=4000)
    centres = [cut_pot(pot, 0.5, rng=s).V.mean(axis=0) for s in range(4)]
    assert np.ptp(np.array(centres), axis=0).max() > 0.05


def test_break_removes_rough_chunks():
    pot = make_pot("vase", rng=9, n_vertices=6000, handles=1)
    broken = break_pot(pot, fragments=3, size=0.15, rng=2)
    assert 0.4 < area(broken) / area(pot) < 0.97
    assert_sub_pot(broken, pot)
    loops = igl.boundary_loop_all(broken.F)
    assert len(loops) >= 1
    # The break line is rough: longer than a circle around the same area.
    assert max(len(lp) for lp in loops) > 20
    assert break_pot(pot, fragments=0, rng=1).V.shape == pot.V.shape


def test_fracture_leaves_a_closed_solid_with_break_faces_and_the_blobs_volume_lost():
    pot = make_pot("jar", rng=4, n_vertices=6000, handles=1)
    broken = fracture_pot(pot, fragments=2, size=0.15, rng=5)
    F = broken.F
    assert len(igl.boundary_facets(F)[0]) == 0 and igl.is_edge_manifold(F)[0]
    # Break faces: surface that is not on the intact pot.
    assert 0.05 < (broken.source < 0).mean() < 0.5
    on_intact = broken.source >= 0
    assert np.allclose(broken.V[on_intact], pot.V[broken.source[on_intact]])
    assert np.array_equal(broken.handle[on_intact], pot.handle[broken.source[on_intact]])
    # The volume lost is the pot's volume inside the blobs, checked against
    # winding numbers at random points (independent of the boolean).
    lost = signed_volume(pot.V, pot.F) - signed_volume(broken.V, F)
    assert lost > 0.03 * signed_volume(pot.V, pot.F)
    blobs = fracture_solids(pot, fragments=2, size=0.15, rng=5).to_mesh64()
    BV = np.asarray(blobs.vert_properties)[:, :3]
    BF = np.asarray(blobs.tri_verts, dtype=np.int64)
    rng = np.random.default_rng(0)
    lo, hi = pot.V.min(axis=0), pot.V.max(axis=0)
    points = rng.uniform(lo, hi, size=(40_000, 3))
    inside_pot = occupancy(pot.V, pot.F, points)
    inside_both = inside_pot & occupancy(BV, BF, points)
    box = np.prod(hi - lo)
    assert inside_both.mean() * box == pytest.approx(lost, rel=0.15)
    in_broken = occupancy(broken.V, F, points)
    assert not (in_broken & ~inside_pot).any()
    assert (in_broken == (inside_pot & ~inside_both)).mean() > 0.995
    with pytest.raises(ValueError, match="closed manifold"):
        fracture_pot(break_pot(pot, size=0.1, rng=1), rng=2)


def test_a_band_lost_all_round_leaves_no_height_of_it_at_any_angle():
    pot = random_pose(make_pot("bottle", rng=3, n_vertices=6000), rng=1)
    _, h = axis_coordinates(pot.V, pot.axis)
    lo, top = h.min(), h.max()
    broken = break_band(pot, 0.55, 0.8, roughness=0.02, rng=2)
    assert_sub_pot(broken, pot)
    _, hb = axis_coordinates(broken.V, broken.axis)
    frac = (hb - lo) / (top - lo)
    # Ragged lines +- about 0.02: nothing survives in the band's middle, at any angle.
    assert not ((frac > 0.6) & (frac < 0.75)).any()
    assert ((frac > 0.85).sum() > 100) and ((frac < 0.5).sum() > 100)
    assert "band 0.55-0.8" in broken.name


def test_a_band_with_a_sherd_keeps_part_of_the_turn_at_its_far_end():
    pot = make_pot("bottle", rng=3, n_vertices=6000)
    broken = break_band(pot, 0.62, 1.05, fragment=0.25, rng=2)
    _, h = axis_coordinates(broken.V, broken.axis)
    lip = broken.V[h > 0.95]
    assert len(lip) > 30
    angles = np.arctan2(lip[:, 2], lip[:, 0])
    # The sherd spans about a quarter of the turn, no more.
    hist = np.histogram(angles, bins=24, range=(-np.pi, np.pi))[0]
    assert 3 <= (hist > 0).sum() <= 10
    assert not ((h > 0.7) & (h < 0.85)).any()
    with pytest.raises(ValueError):
        break_band(pot, 0.8, 0.6)


def test_shatter_loses_whole_sherds_through_both_walls():
    pot = make_pot("jar", rng=5, n_vertices=6000)
    broken = shatter_pot(pot, pieces=20, lost=4, rng=1)
    assert_sub_pot(broken, pot)
    assert 0.6 < area(broken) / area(pot) < 0.95
    # Lost sherds go through the wall: where the outer wall is gone, so is the inner one.
    kept = np.zeros(len(pot.V), dtype=bool)
    kept[broken.source] = True
    _, h = axis_coordinates(pot.V, pot.axis)
    theta = np.arctan2(pot.V[:, 2], pot.V[:, 0])
    radial = np.column_stack([np.cos(theta), np.zeros_like(theta), np.sin(theta)])
    facing = np.einsum("ij,ij->i", igl.per_vertex_normals(pot.V, pot.F), radial)
    cells = np.floor((theta + np.pi) / (2 * np.pi) * 24).astype(int) * 100 + np.floor(
        h * 20).astype(int)
    outer_gone = set(cells[(facing > 0.7) & ~kept])
    inner_kept = set(cells[(facing < -0.7) & kept])
    assert len(outer_gone) > 5
    assert len(outer_gone & inner_kept) < 0.5 * len(outer_gone)
    assert shatter_pot(pot, 20, 0, rng=1).V.shape == pot.V.shape
    with pytest.raises(ValueError):
        shatter_pot(pot, 5, 5)


def test_noise_moves_vertices_by_the_requested_amount():
    pot = make_pot("jar", rng=1, n_vertices=4000)
    noisy = add_noise(pot, 0.2, rng=3)
    shift = np.linalg.norm(noisy.V - pot.V, axis=1)
    edge = igl.avg_edge_length(pot.V, pot.F)
    assert 0.15 * edge < np.sqrt(np.mean(shift**2)) < 0.25 * edge


def test_revolved_grid_ring_index_gives_symmetric_sets():
    profile = np.array([[0.0, 0.0], [0.3, 0.05], [0.4, 0.4], [0.2, 0.8], [0.25, 1.0], [0.0, 1.0]])
    V, F, ring = revolved_grid(profile, 32)
    assert len(V) == 2 + 4 * 32
    assert validate_mesh(V, F).notes == []
    assert igl.is_edge_manifold(F)[0]
    assert len(igl.boundary_facets(F)[0]) == 0  # both ends on the axis: closed
    assert signed_volume(V, F) > 0  # the profile runs upward: normals point outward
    for i, (x, y) in enumerate(profile):
        members = V[ring == i]
        np.testing.assert_allclose(np.hypot(members[:, 0], members[:, 2]), x, atol=1e-12)
        np.testing.assert_allclose(members[:, 1], y)
    open_V, open_F, open_ring = revolved_grid(profile[1:-1], 16)
    assert len(open_V) == 4 * 16 and set(open_ring) == {0, 1, 2, 3}
    assert len(igl.boundary_loop_all(open_F)) == 2


def test_ground_truth_survives_cuts_through_source():
    profile = np.column_stack([0.3 + 0.1 * np.sin(np.linspace(0, 3, 60)), np.linspace(0, 1, 60)])
    V, F, ring = revolved_grid(profile, 96)
    pot = Pot(V, F, Axis([0.0, 1.0, 0.0], [0.0, 0.0, 0.0]), np.zeros(len(V), dtype=bool))
    part = random_pose(cut_pot(pot, 0.25, rng=3), rng=4)
    kept_ring = ring[part.source]
    radius, height = axis_coordinates(part.V, part.axis)
    scale = np.median(radius / profile[kept_ring, 0])
    np.testing.assert_allclose(radius, scale * profile[kept_ring, 0], rtol=1e-9)
    # Heights agree up to the pose's sign and offset.
    h = profile[kept_ring, 1]
    fit = np.polyfit(h, height, 1)
    np.testing.assert_allclose(np.polyval(fit, h), height, atol=1e-9 * scale)
    assert abs(abs(fit[0]) - scale) < 1e-9 * scale


def test_imperfect_pot_keeps_its_axis():
    pot = random_pose(make_pot("jar", rng=2, n_vertices=5000, imperfection=0.02), rng=2)
    radius, _ = axis_coordinates(pot.V, pot.axis)
    exact = random_pose(make_pot("jar", rng=2, n_vertices=5000), rng=2)
    r0, _ = axis_coordinates(exact.V, exact.axis)
    # Noticeably out of round, yet no other axis fits it better.
    assert np.abs(radius / r0.clip(1e-9) - 1)[r0 > 0.1 * r0.max()].max() > 0.02
    assert normal_line_axis_mesh(pot.V, pot.F, rng=0).angle_to(pot.axis) < 0.3


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="kind"):
        make_pot("amphora")
    with pytest.raises(ValueError):
        cut_pot(make_pot("jar", rng=0, n_vertices=1000), keep=1.5)
    with pytest.raises(ValueError):
        revolved_grid(np.array([[1.0, 0.0], [-1.0, 1.0]]), 8)


def test_bundled_sample_matches_its_truth():
    root = Path(__file__).resolve().parents[1] / "samples"
    V, F = read_mesh(root / "broken_jar.ply")
    truth = json.loads((root / "broken_jar.truth.json").read_text())
    assert (len(V), len(F)) == (truth["vertices"], truth["faces"])
    assert 15000 <= len(V) <= 20000
    assert 0.5 <= truth["remaining_area_fraction"] <= 0.6
    assert validate_mesh(V, F).notes == []
    axis = Axis.from_dict(truth["axis"])
    assert normal_line_axis_mesh(V, F, rng=0).angle_to(axis) < 0.5


def test_swell_is_smooth_radial_and_bounded():
    from devtools.synthetic import make_pot, swell

    pot = make_pot("jar", rng=4, n_vertices=3000)
    diag = diagonal(pot.V)
    V, moved = swell(pot, 0.01)
    assert np.allclose(np.linalg.norm(V - pot.V, axis=1), moved)
    assert 0.009 * diag < moved.max() <= 0.01 * diag + 1e-12
    height = (pot.V - pot.axis.point) @ pot.axis.direction
    ends = (height < height.min() + 1e-9) | (height > height.max() - 1e-9)
    assert np.allclose(moved[ends], 0, atol=1e-12)
    # Radial: the height of every vertex is unchanged.
    assert np.allclose((V - pot.axis.point) @ pot.axis.direction, height)


def test_fracture_keeps_a_hollow_closed_inside_the_solid():
    # A hollow ball: the outer sphere and, turned inward, the void's sphere. A small
    # fragment off the outside leaves the void a separate shell of negative volume,
    # which is no crumb to drop.
    OV, OF = sphere_mesh(4)
    IV, IF = sphere_mesh(4, radius=0.75)
    V = np.concatenate([OV, IV])
    F = np.concatenate([OF, IF[:, ::-1] + len(OV)])
    hollow = Pot(V=V, F=F, axis=Axis([0, 0, 1], [0, 0, 0]),
                 handle=np.zeros(len(V), dtype=bool), name="hollow ball")
    broken = next(b for seed in range(20)
                  if (b := fracture_pot(hollow, 1, 0.03, rng=seed)).source.min() < 0
                  and np.linalg.norm(b.V[b.source < 0], axis=1).min() > 0.8)
    assert len(igl.boundary_facets(broken.F)[0]) == 0
    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, size=(20_000, 3))
    radius = np.linalg.norm(points, axis=1)
    inside = occupancy(broken.V, broken.F, points)
    assert not inside[radius < 0.7].any()
    assert inside[(radius > 0.8) & (radius < 0.95)].mean() > 0.9


def test_worn_breaks_lose_their_creases_and_nothing_else_moves():
    pot = make_pot("jar", rng=4, n_vertices=6000)
    broken = fracture_pot(pot, fragments=1, size=0.15, rng=5)
    worn = wear_breaks(broken, passes=10, rings=3)
    assert np.array_equal(worn.F, broken.F) and np.array_equal(worn.source, broken.source)
    moved = np.linalg.norm(worn.V - broken.V, axis=1) > 0
    # Only vertices near the break move: within a few edge lengths of a break vertex.
    edge = igl.avg_edge_length(broken.V, broken.F)
    near_break = cKDTree(broken.V[broken.source < 0]).query(broken.V)[0] < 6 * edge
    assert moved.any() and not (moved & ~near_break).any()
    # The fresh break's creases are worn round: most of its creased faces are gone.
    creased = [boundary_or_crease_edge_faces(p.V, p.F, 60).any(axis=1).sum()
               for p in (broken, worn)]
    assert creased[1] < 0.4 * creased[0]
    assert len(igl.boundary_facets(worn.F)[0]) == 0
    assert 0.97 * signed_volume(broken.V, broken.F) < signed_volume(worn.V, worn.F) \
        < signed_volume(broken.V, broken.F)


def test_worn_breaks_bounded_by_a_depth_move_no_vertex_farther():
    pot = make_pot("jar", rng=4, n_vertices=6000)
    broken = fracture_pot(pot, fragments=1, size=0.15, rng=5)
    free = np.linalg.norm(wear_breaks(broken).V - broken.V, axis=1)
    depth = 0.5 * free.max()
    bounded = np.linalg.norm(wear_breaks(broken, depth=depth).V - broken.V, axis=1)
    assert bounded.max() <= depth * (1 + 1e-12)
    # Only vertices within twice the depth of the break move.
    from_break = cKDTree(broken.V[broken.source < 0]).query(broken.V)[0]
    assert bounded.any() and not (bounded[from_break > 2 * depth] > 0).any()
    # The break's creases are still worn round, the volume lost is less.
    worn = wear_breaks(broken, depth=depth)
    creased = [boundary_or_crease_edge_faces(p.V, p.F, 60).any(axis=1).sum()
               for p in (broken, worn)]
    assert creased[1] < 0.6 * creased[0]
    assert signed_volume(wear_breaks(broken).V, broken.F) < signed_volume(worn.V, worn.F) \
        < signed_volume(broken.V, broken.F)
