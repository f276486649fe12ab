import numpy as np
import pytest
from helpers import diagonal

from core.normal_line_fit import (
    NormalLines,
    fit_normal_lines,
    normal_line_axis,
    normal_line_axis_mesh,
    pca_axis,
    vertex_normals_and_areas,
)
from devtools.synthetic import cut_pot, make_pot, random_pose


@pytest.mark.parametrize("kind", ["vase", "bowl", "bottle", "jar"])
def test_recovers_the_axis_of_a_clean_posed_pot(kind):
    pot = random_pose(make_pot(kind, rng=1, n_vertices=5000), rng=2)
    axis = normal_line_axis_mesh(pot.V, pot.F, rng=0)
    assert axis.angle_to(pot.axis) < 0.5
    assert axis.offset_to(pot.axis, pot.V.mean(axis=0)) < 0.002 * diagonal(pot.V)


def test_reweighting_beats_the_plain_fit_when_handles_are_present():
    pot = random_pose(make_pot("jar", rng=4, n_vertices=6000, handles=2, bumps=2), rng=5)
    N, area = vertex_normals_and_areas(pot.V, pot.F)
    plain = fit_normal_lines(pot.V, N, area, iterations=0, hypotheses=0)
    robust = fit_normal_lines(pot.V, N, area, rng=0)
    assert plain.axis.angle_to(pot.axis) > 0.5  # the handles pull the plain fit off
    assert robust.axis.angle_to(pot.axis) < 0.2
    assert robust.axis.angle_to(pot.axis) < 0.2 * plain.axis.angle_to(pot.axis)
    # Handle normals miss the axis and end up with little weight.
    assert robust.weights[pot.handle].mean() < 0.25 * robust.weights[~pot.handle].mean()
    assert abs(robust.pitch) < 1e-3


def test_prior_weights_restrict_the_fit():
    pot = random_pose(make_pot("vase", rng=6, n_vertices=5000, handles=1), rng=1)
    N, area = vertex_normals_and_areas(pot.V, pot.F)
    # Only the handle: a tube whose normals do not meet the pot's axis.
    on_handle = fit_normal_lines(pot.V, N, area * pot.handle, rng=0, hypotheses=0)
    assert on_handle.axis.angle_to(pot.axis) > 5
    body = normal_line_axis_mesh(pot.V, pot.F, weights=(~pot.handle).astype(float), rng=0)
    assert body.angle_to(pot.axis) < 0.2


def test_partial_pot_and_determinism():
    pot = random_pose(cut_pot(make_pot("bottle", rng=3, n_vertices=8000, handles=1), 0.3, rng=1),
                      rng=2)
    a = normal_line_axis_mesh(pot.V, pot.F, rng=5)
    b = normal_line_axis_mesh(pot.V, pot.F, rng=5)
    np.testing.assert_array_equal(a.direction, b.direction)
    np.testing.assert_array_equal(a.point, b.point)
    assert a.angle_to(pot.axis) < 1.0


def test_cylinder_axis_and_pitch_zero():
    rng = np.random.default_rng(0)
    theta = rng.uniform(0, np.pi, 500)  # half a cylinder: its normals span a plane only
    V = np.column_stack([2 * np.cos(theta), rng.uniform(0, 3, 500), 2 * np.sin(theta)]) + 1.0
    N = np.column_stack([np.cos(theta), np.zeros(500), np.sin(theta)])
    fit = fit_normal_lines(V, N, rng=0)
    assert fit.axis.angle_to(normal_line_axis(V, N, rng=1)) < 1e-6
    assert abs(fit.axis.direction[1]) == pytest.approx(1.0)
    assert fit.axis.distance_to_points(np.array([[1.0, 0.0, 1.0]]))[0] < 1e-9
    assert fit.pitch == pytest.approx(0.0, abs=1e-9)


def test_degenerate_surfaces_raise_clear_errors():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(2000, 3))
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    with pytest.raises(ValueError, match="sphere"):
        normal_line_axis(3 * X + 1, X)
    with pytest.raises(ValueError, match="sphere"):
        normal_line_axis(X, X + 0.01 * rng.normal(size=X.shape), rng=0)
    P = np.column_stack([rng.random((500, 2)), np.zeros(500)])
    with pytest.raises(ValueError, match="parallel"):
        normal_line_axis(P, np.tile([0.0, 0.0, 1.0], (500, 1)))


def test_bad_input_is_rejected():
    V = np.random.default_rng(0).normal(size=(50, 3))
    with pytest.raises(ValueError, match="same length"):
        normal_line_axis(V, V[:-1])
    with pytest.raises(ValueError, match="weights"):
        normal_line_axis(V, V, weights=-np.ones(50))
    with pytest.raises(ValueError, match="at least 6"):
        normal_line_axis(V, V, weights=np.r_[np.ones(5), np.zeros(45)])
    pot = make_pot("jar", rng=0, n_vertices=1000)
    with pytest.raises(ValueError, match="one value per vertex"):
        normal_line_axis_mesh(pot.V, pot.F, weights=np.ones(3))


def test_pca_axis_on_clean_pots_and_its_weakness():
    for kind in ("bottle", "bowl"):  # elongated and flat: the odd moment is the axis
        pot = random_pose(make_pot(kind, rng=2, n_vertices=4000), rng=3)
        axis = pca_axis(pot.V, pot.F)
        assert axis.angle_to(pot.axis) < 0.5
        assert axis.offset_to(pot.axis, pot.V.mean(axis=0)) < 0.005 * diagonal(pot.V)
    half = random_pose(cut_pot(make_pot("vase", rng=2, n_vertices=4000), 0.4, rng=0), rng=3)
    assert pca_axis(half.V, half.F).angle_to(half.axis) > 2  # why it is only a baseline


def test_smoothing_normals_tames_scan_noise():
    # A noisy piece of a shallow bowl is nearly a spherical cap: raw vertex
    # normals tilted by noise leave the axis barely determined.
    pot = random_pose(cut_pot(make_pot("bowl", rng=1, n_vertices=6000), 0.3, rng=1), rng=1,
                      noise=0.2)
    raw = normal_line_axis_mesh(pot.V, pot.F, rng=0, smoothing=0).angle_to(pot.axis)
    smooth = normal_line_axis_mesh(pot.V, pot.F, rng=0, smoothing=2).angle_to(pot.axis)
    assert smooth < 3.0
    assert smooth < 0.3 * raw


def test_prepared_lines_fit_many_supports():
    pot = random_pose(make_pot("bottle", rng=7, n_vertices=5000, handles=2), rng=3)
    N, area = vertex_normals_and_areas(pot.V, pot.F, smoothing=2)
    lines = NormalLines(pot.V, N)
    whole = lines.fit(area, rng=0)
    again = fit_normal_lines(pot.V, N, area, rng=0)
    np.testing.assert_allclose(whole.axis.direction, again.axis.direction, atol=1e-12)
    body = lines.fit(area * ~pot.handle, rng=0, hypotheses=0)
    assert body.axis.angle_to(pot.axis) < 0.1
    assert np.all(body.weights[pot.handle] == 0)  # no weight where the prior has none
    with pytest.raises(ValueError, match="weights"):
        lines.fit(np.ones(3))
