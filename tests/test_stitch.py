"""Stitching original and fill into one mesh: exact booleans for a closed original, bridges
along the break for an open one, voxels only for a non-manifold one."""

import igl
import manifold3d
import numpy as np
import pytest
from helpers import box_mesh, sphere_mesh

import core.repair
import core.stitch
from core.completion import CompletionReference
from core.fill_check import stitch_shortfall
from core.meshutil import signed_volume
from core.repair import repair
from core.stitch import (
    _from_manifold,
    _manifold,
    boundary_loops,
    bridge_fill,
    closed_inside_grid,
    is_closed_manifold,
    stitch_fill,
)
from core.support import symmetric_support
from devtools import synthetic


@pytest.fixture(scope="module")
def closed_break():
    """A jar with a corner cut away by an exact boolean: a closed solid with fracture faces."""
    intact = synthetic.make_pot("jar", rng=1, n_vertices=6000)
    cube = manifold3d.Manifold.cube([0.4, 0.4, 0.4]).translate([0.15, 0.45, 0.0])
    V, F = _from_manifold(_manifold(intact.V, intact.F) - cube)
    mask = symmetric_support(V, intact.axis, F=F).mask
    reference = CompletionReference(intact.V, intact.F, n_points=60_000, rng=0)
    return intact, V, F, mask, reference


def test_a_closed_original_is_stitched_exactly_into_one_solid(closed_break):
    intact, V, F, mask, reference = closed_break
    assert is_closed_manifold(F)
    result = repair(V, F, intact.axis, mask, stitch="auto", want_piece=True, rng=0)
    SV, SF = result.stitched
    assert is_closed_manifold(SF)
    assert len(np.unique(igl.facet_components(SF)[1])) == 1
    assert any("exact boolean union" in note for note in result.notes)
    # The original surface is kept where it is: its vertices lie on the stitched surface.
    diag = np.linalg.norm(np.ptp(V, axis=0))
    on = np.sqrt(igl.point_mesh_squared_distance(V, SV, SF)[0]) < 1e-5 * diag
    assert on.mean() > 0.9
    before = reference.score(V, F)
    after = reference.score(SV, SF)
    assert (after - before) / (1 - before) > 0.5, f"E {before:.3f} -> {after:.3f}"
    # The piece is exactly what the stitched solid adds: no clearance between them.
    PV, PF = result.piece
    assert is_closed_manifold(PF)
    added = signed_volume(SV, SF) - signed_volume(V, F)
    assert signed_volume(PV, PF) == pytest.approx(added, rel=1e-3)


def test_the_boolean_union_follows_the_fill_surface_not_its_voxels(closed_break):
    """The fill is the intact jar's own surface where the cube cut it away (a wall about
    2.5 voxels thick): the stitched solid's new surface lies on it, not a blurred voxel
    surface inside it (that one stood a tenth of a voxel off at the median, a quarter at
    the 90th percentile, and lost 5.5 % of the wall's volume)."""
    intact, V, F, _, _ = closed_break
    centroids = intact.V[intact.F].mean(axis=1)
    cut = np.all((centroids > [0.15, 0.45, 0.0]) & (centroids < [0.55, 0.85, 0.4]), axis=1)
    used, FF = np.unique(intact.F[cut], return_inverse=True)
    FV, FF = intact.V[used], FF.reshape(-1, 3)
    (SV, SF), _, route, _ = stitch_fill(V, F, FV, FF, want_piece=False)
    assert route == "boolean" and is_closed_manifold(SF)
    new = np.sqrt(igl.point_mesh_squared_distance(SV, V, F)[0]) > 1e-9
    off = np.sqrt(igl.point_mesh_squared_distance(SV[new], intact.V, intact.F)[0])
    voxel = core.stitch.default_voxel(V, F)
    assert np.median(off) < 0.02 * voxel and np.percentile(off, 90) < 0.05 * voxel
    added = signed_volume(SV, SF) - signed_volume(V, F)
    missing = signed_volume(intact.V, intact.F) - signed_volume(V, F)
    assert added == pytest.approx(missing, rel=0.04)


R, H = 0.5, 1.0  # the cup of the bridging tests


def _angle_height(V):
    return np.arctan2(V[:, 2], V[:, 0]), V[:, 1]


def _cup_with_a_window():
    """An open cylinder cup (floor, wall, rim) with a window cut out of its wall.

    Returns the cup (V, F) and a fill for the window cut from a cylinder of
    another triangulation: its border is jagged, short of the window's on
    three sides and lying over the original on the fourth.
    """
    step = 2 * np.pi * R / 96
    profile = np.vstack([np.column_stack([np.linspace(0, R, 16), np.zeros(16)])[:-1],
                         np.column_stack([np.full(31, R), np.linspace(0, H, 31)])])
    V, F, _ = synthetic.revolved_grid(profile, 96)
    theta, h = _angle_height(V[F].mean(axis=1))
    window = (theta > 0.3) & (theta < 1.3) & (h > 0.3) & (h < 0.7)
    V, F = V, F[~window]
    wall = np.column_stack([np.full(25, R), np.linspace(0.25, 0.75, 25)])
    fill_V, fill_F, _ = synthetic.revolved_grid(wall, 128)
    theta, h = _angle_height(fill_V[fill_F].mean(axis=1))
    margin = 0.3 * step
    keep = ((theta > 0.2) & (theta < 1.3 - margin / R) & (h > 0.3 + margin)
            & (h < 0.7 - margin))
    return (V, F), (fill_V, fill_F[keep])


def _assert_one_surface_open_only_at_the_rim(SV, SF):
    assert igl.is_edge_manifold(SF)[0]
    half = np.concatenate([SF[:, [0, 1]], SF[:, [1, 2]], SF[:, [2, 0]]])
    assert len(np.unique(half, axis=0)) == len(half), "not consistently oriented"
    assert len(np.unique(igl.facet_components(SF)[1])) == 1
    loops = boundary_loops(SF, len(SV))
    assert len(loops) == 1
    assert np.allclose(SV[loops[0], 1], H) and len(loops[0]) == 96
    # The whole cup's area, floor and wall: no slit, no double surface.
    area = igl.doublearea(SV, SF).sum() / 2
    assert area == pytest.approx(2 * np.pi * R * H + np.pi * R**2, rel=0.01)


def test_an_open_cup_and_its_fill_are_bridged_into_one_surface_open_only_at_its_rim():
    (V, F), fill = _cup_with_a_window()
    assert len(boundary_loops(F, len(V))) == 2  # the rim and the window
    (SV, SF), piece, route, notes = stitch_fill(V, F, *fill, want_piece=False)
    assert route == "bridge" and len(piece[1]) == 0
    assert np.array_equal(SV[: len(V)], V)
    _assert_one_surface_open_only_at_the_rim(SV, SF)
    # The rim has no fill border beside it, and the notes say so.
    rim = 2 * np.pi * R * np.sin(np.pi / 96) / (np.pi / 96)
    window = sum(np.linalg.norm(V[lp] - V[np.roll(lp, -1)], axis=1).sum()
                 for lp in boundary_loops(F, len(V))) - rim
    share = window / (window + rim)
    assert any(f"{share:.0%} of the original's open border bridged" in n for n in notes)
    assert any("1 border loop(s) left open" in note for note in notes)


def test_a_fill_facing_the_other_way_is_reversed_before_bridging():
    (V, F), (fill_V, fill_F) = _cup_with_a_window()
    (SV, SF), summary = bridge_fill(V, F, fill_V, fill_F[:, ::-1])
    assert summary["flipped"]
    _assert_one_surface_open_only_at_the_rim(SV, SF)


def test_a_fill_out_of_reach_of_the_break_is_left_beside_it_with_a_note():
    (V, F), (fill_V, fill_F) = _cup_with_a_window()
    far = fill_V * np.array([1.3, 1.0, 1.3])  # a tenth of the radius outside the wall
    (SV, SF), _, route, notes = stitch_fill(V, F, far, fill_F, want_piece=False)
    assert route == "bridge" and igl.is_edge_manifold(SF)[0]
    assert len(SF) == len(F) + len(fill_F)  # nothing bridged, nothing dropped
    assert len(boundary_loops(SF, len(SV))) == 3  # rim, window and the fill's own border
    assert any(" 0% of the original's open border bridged" in note for note in notes)
    assert any("3 border loop(s) left open" in note for note in notes)


def test_an_open_broken_pot_is_stitched_into_one_closed_surface_by_default():
    intact = synthetic.make_pot("jar", rng=1, n_vertices=6000)
    broken = synthetic.break_pot(intact, 1, 0.15, rng=2)
    assert not is_closed_manifold(broken.F)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    result = repair(broken.V, broken.F, broken.axis, mask, stitch="auto", want_piece=True,
                    rng=0)
    SV, SF = result.stitched
    # The generated pot is a closed solid, so a fully bridged break leaves no border.
    assert is_closed_manifold(SF)
    assert len(np.unique(igl.facet_components(SF)[1])) == 1
    assert any("bridging" in note for note in result.notes)
    assert signed_volume(SV, SF) == pytest.approx(signed_volume(intact.V, intact.F), rel=0.02)
    assert is_closed_manifold(result.piece[1])
    with pytest.raises(ValueError, match="stitch"):
        repair(broken.V, broken.F, broken.axis, mask, stitch="yes")


def test_a_closed_fractured_pot_is_stitched_watertight():
    intact = synthetic.make_pot("vase", rng=3, n_vertices=4000)
    broken = synthetic.fracture_pot(intact, 1, 0.15, rng=4)
    assert is_closed_manifold(broken.F)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    reference = CompletionReference(intact.V, intact.F, n_points=40_000, rng=0)
    before = reference.score(broken.V, broken.F)
    # Copies and profile (auto), the profile alone (revolve); the benchmark runs every mode.
    for mode in ("auto", "revolve"):
        result = repair(broken.V, broken.F, broken.axis, mask, mode=mode, stitch="auto", rng=0)
        SV, SF = result.stitched
        assert is_closed_manifold(SF), mode
        assert any("exact boolean union" in note for note in result.notes), mode
        assert reference.score(SV, SF) > before, mode


def test_a_non_manifold_original_is_stitched_on_voxels_only_when_asked():
    intact = synthetic.make_pot("jar", rng=1, n_vertices=6000)
    broken = synthetic.break_pot(intact, 1, 0.15, rng=2)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    fill = repair(broken.V, broken.F, broken.axis, mask, stitch=False, rng=0).fill
    # A fin: a third triangle on an edge of the wall.
    a, b = broken.F[0, :2]
    V = np.vstack([broken.V, broken.V[[a, b]].mean(axis=0) + np.array([0.0, 0.0, 0.01])])
    F = np.vstack([broken.F, [[a, b, len(broken.V)]]])
    assert not igl.is_edge_manifold(F)[0]
    (SV, SF), piece, route, notes = stitch_fill(V, F, *fill, voxel=0.02)
    assert route == "voxel" and is_closed_manifold(SF)
    # On the surface of the original and its fill, not a voxel surface beside it (the
    # blurred grid's stood a tenth of a voxel off at the median, a quarter at the 90th
    # percentile).
    off = np.sqrt(igl.point_mesh_squared_distance(
        SV, np.vstack([V, fill[0]]), np.vstack([F, fill[1] + len(V)]))[0])
    assert np.median(off) < 0.01 * 0.02 and np.percentile(off, 90) < 0.05 * 0.02
    assert is_closed_manifold(piece[1])
    assert any("not edge-manifold" in note for note in notes)


def _box(lo, hi):
    """A closed, outward box from corner `lo` to corner `hi`."""
    solid = manifold3d.Manifold.cube(np.subtract(hi, lo).tolist()).translate(list(lo))
    return _from_manifold(solid)


def _joined(*meshes):
    V = np.vstack([m[0] for m in meshes])
    offsets = np.cumsum([0] + [len(m[0]) for m in meshes[:-1]])
    return V, np.vstack([m[1] + k for m, k in zip(meshes, offsets, strict=True)])


def test_stitch_shortfall_weighs_what_a_join_loses_against_what_the_fill_adds():
    original = _box([0, 0, 0], [1, 1, 1])
    fill = _box([1, 0, 0], [1.5, 1, 1])  # adds half the original's volume
    repaired = _joined(original, fill)
    assert stitch_shortfall(original, repaired, repaired) == (0.0, pytest.approx(
        {"fill gain": 0.5, "lost original": 0.0, "lost fill": 0.0, "added": 0.0}, abs=0.01))
    # A join that drops the fill gives up all it wins; one that drops half, half of it.
    assert stitch_shortfall(original, repaired, original)[0] == pytest.approx(1.0)
    half_fill = _joined(original, _box([1, 0, 0], [1.25, 1, 1]))
    assert stitch_shortfall(original, repaired, half_fill)[0] == pytest.approx(0.5, abs=0.03)
    # A join that turns a tenth of the original inside out gives up a fifth of the gain
    # (a tenth of the original is a fifth of what the fill adds).
    tenth = _box([0, 0, 0], [0.1, 1, 1])
    rest = _box([0.1, 0, 0], [1, 1, 1])
    turned = _joined((tenth[0], tenth[1][:, ::-1]), rest, fill)
    shortfall, shares = stitch_shortfall(original, repaired, turned)
    assert shares["lost original"] == pytest.approx(0.1, abs=0.01)
    assert shortfall == pytest.approx(0.2, abs=0.03)


@pytest.fixture(scope="module")
def open_break():
    """A jar with a chunk knocked out, the break left open, and its support."""
    intact = synthetic.make_pot("jar", rng=1, n_vertices=6000)
    broken = synthetic.break_pot(intact, 1, 0.15, rng=2)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    return broken, mask


def test_a_bridged_mesh_that_loses_some_of_the_original_is_not_returned(open_break,
                                                                         monkeypatch):
    broken, mask = open_break
    real_stitch_fill = core.repair.stitch_fill
    bad = {}

    def stitch_turning_the_wall_inside_out(V, F, *args, **kwargs):
        """The real bridged mesh with the wall along the break turned inside out, as a
        bridge running the wrong way does: about 1 % of what the original encloses lost,
        under the former limit of 2 %, but a quarter of what the fill adds."""
        (SV, SF), piece, route, notes = real_stitch_fill(V, F, *args, **kwargs)
        border = V[np.concatenate(boundary_loops(F, len(V)))]
        diag = np.linalg.norm(np.ptp(V, axis=0))
        near = np.min(np.linalg.norm(V[F].mean(axis=1)[:, None] - border[None], axis=2),
                      axis=1) < 0.012 * diag
        SF = SF.copy()
        SF[np.flatnonzero(near)] = SF[np.flatnonzero(near), ::-1]
        bad["mesh"] = (SV, SF)
        return (SV, SF), piece, route, notes

    monkeypatch.setattr(core.repair, "stitch_fill", stitch_turning_the_wall_inside_out)
    result = repair(broken.V, broken.F, broken.axis, mask, stitch="auto", want_piece=True,
                    rng=0)
    assert "mesh" in bad  # the bridge route ran
    assert result.stitched is None
    assert any(note.startswith("not stitched: the bridged mesh would differ") for note in
               result.notes)
    # The piece is then cut from the original with its fill beside it, and is still made.
    assert is_closed_manifold(result.piece[1])


def test_a_small_fill_part_is_not_zipped_to_the_whole_break_around_it():
    (V, F), (fill_V, fill_F) = _cup_with_a_window()
    # Only a corner of the fill, all of it within reach of the window's border: zipping
    # its whole border to the window's whole border would lay a lid of long triangles
    # across the window.
    theta, h = _angle_height(fill_V[fill_F].mean(axis=1))
    corner = fill_F[(theta < 0.45) & (h < 0.38)]
    (SV, SF), _ = bridge_fill(V, F, fill_V, corner)
    assert igl.is_edge_manifold(SF)[0]
    longest = np.linalg.norm(SV[SF] - SV[np.roll(SF, 1, axis=1)], axis=2).max()
    assert longest < 6 * (2 * np.pi * R / 96), longest


def _grid_points(axes):
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    return np.stack([X, Y, Z], axis=-1)


def test_the_occupancy_grid_of_an_open_surface_matches_its_winding_number_everywhere():
    """A box with its top face missing: inside and outside meet in air through the opening,
    far from any triangle, so a region off the surface is not all one side. Each grid
    point is compared with its own winding number (the open box's inside is about 5/6)."""
    V, F = box_mesh(subdivisions=4)
    top = V[F].mean(axis=1)[:, 2] > 0.5 - 1e-9
    used, F = np.unique(F[~top], return_inverse=True)
    V, F = V[used], F.reshape(-1, 3)
    axes = [np.linspace(-1.0, 1.0, 41)] * 3
    inside, near = core.stitch._occupancy_grid(V, F, axes)
    points = _grid_points(axes)
    expected = core.stitch.occupancy(V, F, points.reshape(-1, 3)).reshape(inside.shape)
    assert expected[20, 20, 20] and not expected[0, 0, 0]
    assert (~near).sum() > 10_000  # most points are off the surface, read by region
    np.testing.assert_array_equal(inside, expected)


def test_closed_inside_grid_box_with_vertices_on_the_grid_lines():
    # Box faces at +-1 and vertices every 0.25: grid lines run along faces and through
    # edges and vertices, the case the lines' small offset is for.
    V, F = box_mesh(size=(2.0, 2.0, 2.0), subdivisions=3)
    axes = [np.arange(-1.5, 1.51, 0.25) for _ in range(3)]
    inside = closed_inside_grid(V, F, axes)
    extent = np.abs(_grid_points(axes)).max(axis=-1)
    off_surface = ~np.isclose(extent, 1.0)
    assert inside.shape == extent.shape
    np.testing.assert_array_equal(inside[off_surface], (extent < 1.0)[off_surface])


def test_closed_inside_grid_hollow_sphere_matches_the_shell():
    # Outer sphere outward, inner one reversed: inside is the shell between radii 0.5 and 1.
    outer_V, outer_F = sphere_mesh(subdivisions=4, radius=1.0)
    inner_V, inner_F = sphere_mesh(subdivisions=3, radius=0.5)
    V = np.vstack([outer_V, inner_V])
    F = np.vstack([outer_F, inner_F[:, ::-1] + len(outer_V)])
    axes = [np.linspace(-1.2, 1.2, 41) + shift for shift in (0.0, 0.013, -0.021)]
    inside = closed_inside_grid(V, F, axes)
    radius = np.linalg.norm(_grid_points(axes), axis=-1)
    clear = (np.abs(radius - 1.0) > 0.02) & (np.abs(radius - 0.5) > 0.02)
    expected = (radius > 0.5) & (radius < 1.0)
    np.testing.assert_array_equal(inside[clear], expected[clear])
    assert expected[clear].sum() > 1000 and (~expected[clear]).sum() > 1000


def test_closed_inside_grid_same_in_small_chunks(monkeypatch):
    V, F = sphere_mesh(subdivisions=3, radius=1.0)
    axes = [np.linspace(-1.1, 1.1, 23) + shift for shift in (0.0, 0.017, -0.011)]
    whole = closed_inside_grid(V, F, axes)
    monkeypatch.setattr(core.stitch, "CROSSING_CHUNK", 50)
    np.testing.assert_array_equal(closed_inside_grid(V, F, axes), whole)
    assert 0 < whole.sum() < whole.size
