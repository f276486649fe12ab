"""Numerical safety and invariance of detection: slivers, placement, orientation, resolution."""

from pathlib import Path

import igl
import numpy as np
import pytest
from helpers import broken_pot, diagonal
from scipy.spatial.transform import Rotation

from core.axis import Axis
from core.detect import MAX_PIECE_OFFSET_SD, AxisDetector, detect_axis
from core.errors import AnalysisError, check_finite
from core.refine_axis import refine_axis_profile, vertex_normals
from core.validate import validate_mesh
from devtools import synthetic

DATA = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "real"


@pytest.fixture(scope="module")
def pot():
    """A posed half pot with a handle and a break (truth: `pot.axis`)."""
    return broken_pot(0.5, 7, n_vertices=6000)


@pytest.fixture(scope="module")
def base(pot):
    """Detection on `pot` where it is (seed 3)."""
    return detect_axis(pot.V, pot.F, rng=3)


def _assert_close(found, truth, V, degrees=1.0, offset=0.01):
    assert found is not None
    assert found.angle_to(truth) < degrees
    assert found.offset_to(truth, V.mean(axis=0)) < offset * diagonal(V)


def test_sliver_faces_are_dropped_and_the_axis_found(pot):
    # Five slivers with a vertex at (a hair's breadth from) an edge midpoint:
    # area about 1e-14 of the unit diagonal squared, cotangents about 1e10.
    rng = np.random.default_rng(0)
    V, F = pot.V.copy(), pot.F.copy()
    scale = diagonal(V)
    new_V, new_F = [], []
    for face in rng.choice(len(F), 5, replace=False):
        a, b, _ = F[face]
        new_V.append(0.5 * (V[a] + V[b]) + 1e-12 * scale * rng.normal(size=3))
        new_F.append([a, len(V) + len(new_V) - 1, b])
    V, F = np.vstack([V, new_V]), np.vstack([F, new_F])
    result = detect_axis(V, F, rng=0)
    assert any("sliver" in note for note in result.notes)
    _assert_close(result.axis, pot.axis, V)
    assert np.all(np.isfinite(result.support))


def test_zero_area_vertices_are_dropped_not_analysed(pot):
    # A vertex whose only face has zero area (it lies on the opposite edge):
    # it has no surface around it, so it is dropped and gets no support.
    a, b = pot.F[0, :2]
    V = np.vstack([pot.V, 0.3 * pot.V[a] + 0.7 * pot.V[b]])
    F = np.vstack([pot.F, [[a, b, len(pot.V)]]])
    mesh = validate_mesh(V, F)
    assert mesh.vertex_map[-1] == -1
    result = detect_axis(V, F, rng=0)
    _assert_close(result.axis, pot.axis, V)
    assert result.support[-1] == 0 and np.all(np.isfinite(result.support))


@pytest.mark.parametrize("decimals", [None, 6])
def test_collinear_mesh_is_bad_input_with_a_clear_message(decimals):
    # Exactly collinear, and as an ASCII file rounds it (points a hair off the line).
    t = np.linspace(0, 1, 300)
    V = np.column_stack([t, 2 * t + 1, -t])
    if decimals is not None:
        V = np.round(V, decimals)
    F = np.column_stack([np.arange(298), np.arange(1, 299), np.arange(2, 300)])
    with pytest.raises(ValueError, match="collinear"):
        detect_axis(V, F)


@pytest.mark.parametrize("offset, scale", [(1e7, 1.0), (0.0, 1e-6), (0.0, 1e6),
                                           (-5e6, 1e3)])
def test_placement_and_scale_change_neither_axis_nor_support(pot, base, offset, scale):
    moved = detect_axis(pot.V * scale + offset, pot.F, rng=3)
    assert base.axis is not None and moved.axis is not None
    mapped = base.axis.transformed(np.diag([scale, scale, scale, 1.0]) + _shift(offset))
    assert moved.axis.angle_to(mapped) < 1e-3
    assert moved.axis.offset_to(mapped, pot.V.mean(axis=0) * scale + offset) < 1e-6 * scale
    assert abs(moved.confidence - base.confidence) < 1e-3
    assert np.mean(moved.support_mask == base.support_mask) > 0.999
    assert np.abs(moved.support - base.support).max() < 0.05
    assert moved.source == base.source


def _shift(offset):
    A = np.zeros((4, 4))
    A[:3, 3] = offset
    return A


def test_support_query_takes_axes_in_input_coordinates(pot):
    detector = AxisDetector(pot.V + 2e6, pot.F)
    moved_axis = pot.axis.transformed(np.eye(4) + _shift(2e6))
    far = detector.support(moved_axis)
    near = AxisDetector(pot.V, pot.F).support(pot.axis)
    assert np.mean(far.mask == near.mask) > 0.999 and far.fraction > 0.5


def test_half_flipped_orientation_is_repaired_with_a_note(pot):
    rng = np.random.default_rng(1)
    F = pot.F.copy()
    flip = rng.random(len(F)) < 0.5
    F[flip] = F[flip][:, ::-1]
    result = detect_axis(pot.V, F, rng=0)
    assert any("re-oriented" in note for note in result.notes)
    _assert_close(result.axis, pot.axis, pot.V)
    # Every edge is now used once in each direction.
    G = validate_mesh(pot.V, F).F
    directed = np.concatenate([G[:, [0, 1]], G[:, [1, 2]], G[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)


def test_a_few_flipped_faces_take_the_orientation_of_the_rest(pot):
    F = pot.F.copy()
    flip = np.random.default_rng(2).random(len(F)) < 0.1
    F[flip] = F[flip][:, ::-1]
    mesh = validate_mesh(pot.V, F)
    assert any(f"re-oriented {int(flip.sum())} faces" in note for note in mesh.notes)
    agree = np.einsum("ij,ij->i", _face_normals(mesh.V, mesh.F), _face_normals(pot.V, pot.F))
    assert np.all(agree > 0)


def _face_normals(V, F):
    T = V[F]
    return np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])


def test_consistent_orientation_is_left_alone(pot):
    flipped_all = pot.F[:, ::-1]
    mesh = validate_mesh(pot.V, flipped_all)
    assert np.array_equal(mesh.F, flipped_all)
    assert not any("re-oriented" in note for note in mesh.notes)


def test_low_resolution_vessel_gets_its_axis():
    rng = np.random.default_rng(4)
    vessel = synthetic.random_pose(synthetic.make_pot("jar", rng=rng, n_vertices=1500), rng=rng)
    assert len(vessel.V) < 2000
    result = detect_axis(vessel.V, vessel.F, rng=0)
    _assert_close(result.axis, vessel.axis, vessel.V, degrees=0.5, offset=0.005)


def test_flower_pot_of_issue_8_far_off_and_rescaled():
    # The scan refused with a NaN message in its posed placement; anywhere
    # and at any scale it must give the same, correct axis.
    V, F = igl.read_triangle_mesh(str(DATA / "flower_pot_posed.ply"))
    truth = Axis([-0.70371, -0.70928, 0.04132], [0.29717, -0.48005, 0.55256])
    base = detect_axis(V, F, rng=0)
    _assert_close(base.axis, truth, V)
    offset, scale = 3e6, 1e3  # millimetres in georeferenced coordinates
    moved = detect_axis(V * scale + offset, F, rng=0)
    assert moved.axis is not None and np.all(np.isfinite(moved.support))
    back = moved.axis.transformed(np.diag([1 / scale] * 3 + [1.0]) - _shift(offset / scale))
    assert back.angle_to(base.axis) < 1e-3
    assert back.offset_to(base.axis, V.mean(axis=0)) < 1e-6 * diagonal(V)


def test_internal_non_finite_values_are_analysis_errors_naming_the_stage():
    check_finite("circles", radii=np.ones(3))
    with pytest.raises(AnalysisError, match="circles") as err:
        check_finite("circles", radii=np.array([1.0, np.nan]))
    assert err.value.stage == "circles" and not isinstance(err.value, ValueError)


def _sherd(fraction, n_vertices, seed):
    """A posed sherd: `fraction` of the turn, a third of the height, both walls."""
    rng = np.random.default_rng(seed)
    pot = synthetic.make_pot("jar", rng=rng, n_vertices=n_vertices)
    C = pot.V[pot.F].mean(axis=1)
    theta = np.angle(np.exp(1j * (np.arctan2(C[:, 2], C[:, 0]) - rng.uniform(-np.pi, np.pi))))
    keep = (np.abs(theta) < np.pi * fraction) & (C[:, 1] > 0.3) & (C[:, 1] < 0.65)
    used, F = np.unique(pot.F[keep], return_inverse=True)
    sherd = synthetic.Pot(V=pot.V[used], F=F.reshape(-1, 3), axis=pot.axis,
                          handle=np.zeros(len(used), dtype=bool), name="sherd", source=used)
    return synthetic.random_pose(synthetic.add_noise(sherd, 0.05, rng=rng), rng=rng)


def test_profile_refinement_places_the_axis_of_a_fifth_of_a_vessel():
    sherd = _sherd(0.2, 10000, 3)
    assert len(sherd.V) < 1500
    diag = diagonal(sherd.V)
    # Start half a degree and 3 % of the diagonal off, as the normals leave it on small sherds.
    R = Rotation.from_rotvec(np.radians(0.5) * np.cross(sherd.axis.direction, [0.0, 0.0, 1.0])
                             / np.linalg.norm(np.cross(sherd.axis.direction, [0.0, 0.0, 1.0])))
    side = np.cross(sherd.axis.direction, [1.0, 0.0, 0.0])
    start = Axis(R.apply(sherd.axis.direction),
                 sherd.axis.point + 0.03 * diag * side / np.linalg.norm(side))
    N = vertex_normals(sherd.V, sherd.F)
    fit = refine_axis_profile(sherd.V, N, start, np.ones(len(sherd.V)), scale=diag, rng=0)
    centre = sherd.V.mean(axis=0)
    assert start.offset_to(sherd.axis, centre) > 0.02 * diag
    assert fit.axis.offset_to(sherd.axis, centre) < 0.005 * diag
    assert fit.axis.angle_to(sherd.axis) < 0.6
    assert fit.offset_sd < MAX_PIECE_OFFSET_SD


def test_a_twentieth_of_a_vessel_is_refused_as_too_small():
    sherd = _sherd(0.05, 30000, 1)
    result = detect_axis(sherd.V, sherd.F, rng=0)
    assert result.axis is None and "too small or too flat" in result.reason
