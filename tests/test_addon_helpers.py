"""The Blender layer's numpy-only helpers, tested without Blender."""

import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from axisym_addon import helpers
from core.axis import Axis
from core.progress import Cancelled


def pose(seed):
    rng = np.random.default_rng(seed)
    A = np.eye(4)
    A[:3, :3] = Rotation.random(random_state=rng).as_matrix() * 2.5
    A[:3, 3] = rng.uniform(-3, 3, 3)
    return A


def test_to_world_applies_rotation_scale_and_translation():
    A = pose(0)
    V = np.random.default_rng(1).normal(size=(20, 3))
    W = helpers.to_world(V, A)
    homogeneous = (A @ np.c_[V, np.ones(len(V))].T).T[:, :3]
    np.testing.assert_allclose(W, homogeneous, atol=1e-12)
    # Distances scale by the uniform scale only.
    assert np.isclose(np.linalg.norm(W[0] - W[1]), 2.5 * np.linalg.norm(V[0] - V[1]))


@pytest.mark.parametrize("direction", [[0, 0, 1], [1, 0, 0], [0.3, -0.8, 0.2], [-1, 1e-9, 0]])
def test_axis_matrix_puts_local_z_on_the_axis(direction):
    point = np.array([1.0, -2.0, 0.5])
    M = helpers.axis_matrix(direction, point)
    R = M[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    np.testing.assert_allclose(M[:3, 2], d, atol=1e-12)
    np.testing.assert_allclose(M[:3, 3], point)
    np.testing.assert_array_equal(M[3], [0, 0, 0, 1])


def test_axis_from_matrix_inverts_axis_matrix_and_ignores_scale():
    d = np.array([0.2, 0.9, -0.1])
    M = helpers.axis_matrix(d, [0.5, 0.0, 2.0])
    M[:3, :3] *= 4.0  # the user scaled the Empty
    direction, point = helpers.axis_from_matrix(M)
    np.testing.assert_allclose(direction, d / np.linalg.norm(d), atol=1e-12)
    np.testing.assert_allclose(point, [0.5, 0.0, 2.0])
    assert Axis(direction, point).angle_to(Axis(d, point)) < 1e-6


def test_axis_from_matrix_rejects_a_flattened_empty():
    M = np.eye(4)
    M[2, 2] = 0.0
    with pytest.raises(ValueError, match="scaled to zero"):
        helpers.axis_from_matrix(M)


def test_anchor_is_the_foot_of_the_centroid_on_the_axis():
    X = np.array([[3.0, 1.0, 0.0], [3.0, 3.0, 0.0]])  # centroid (3, 2, 0)
    anchor = helpers.anchor_on_axis([0, 1, 0], [0, -5, 0], X)
    np.testing.assert_allclose(anchor, [0, 2, 0])


def test_srgb_to_linear_known_values():
    np.testing.assert_allclose(helpers.srgb_to_linear([0.0, 0.5, 1.0]), [0.0, 0.21404, 1.0],
                               atol=1e-5)


def test_heat_colors_are_a_readable_map():
    values = np.linspace(0, 1, 101)
    C = helpers.heat_colors(values)
    assert C.shape == (101, 4) and C.dtype == np.float32
    assert np.all((C >= 0) & (C <= 1)) and np.all(C[:, 3] == 1)
    low, high = C[0, :3], C[-1, :3]
    assert low[2] > low[0] and high[0] > high[2]  # blue for none, red for full support
    # Neighbouring values give neighbouring colours, distant values distinct ones.
    assert np.abs(np.diff(C[:, :3], axis=0)).max() < 0.1
    assert np.linalg.norm(low - high) > 0.5
    # Out-of-range and NaN values are clipped, not passed to Blender.
    np.testing.assert_array_equal(helpers.heat_colors([-3.0, 7.0, np.nan]),
                                  helpers.heat_colors([0.0, 1.0, 0.0]))


def test_weight_levels_cover_every_vertex_once():
    values = np.random.default_rng(2).uniform(-0.1, 1.1, 5000)
    levels = helpers.weight_levels(values)
    assert len(levels) <= 1001
    indices = np.concatenate([idx for _, idx in levels])
    np.testing.assert_array_equal(np.sort(indices), np.arange(len(values)))
    got = np.empty(len(values))
    for weight, idx in levels:
        got[idx] = weight
    np.testing.assert_allclose(got, np.clip(values, 0, 1), atol=0.5e-3 + 1e-12)


def operator_settings(**changes):
    settings = {"method": "DEFAULT", "descriptor": "DEFAULT", "seed": 3, "samples": 500,
                "k": 200, "hypotheses": 500, "ransac_threshold": 0.005,
                "orientation_alpha": 0.005, "orientation_beta": 0.01,
                "orientation_min_size": 10, "axial_alpha": 0.2, "axial_beta": 0.4,
                "axial_min_size": 5, "support_lambda": 0.01}
    settings.update(changes)
    return settings


def test_detect_parameters_maps_operator_settings_to_core_names():
    params = helpers.detect_parameters(operator_settings())
    assert params["method"] == "default" and params["descriptor"] is None
    assert params["rng"] == 3 and params["k"] == 200 and params["support_lambda"] == 0.01
    assert set(params) == {"method", "descriptor", "rng", *helpers.DETECT_PARAMETERS}
    paper = helpers.detect_parameters(operator_settings(method="PAPER", descriptor="IKS"))
    assert paper["method"] == "paper" and paper["descriptor"] == "iks"


def test_redo_panel_parameters_are_cores():
    from core.detect import METHODS, resolve_parameters

    for method, params in METHODS.items():
        assert set(helpers.DETECT_PARAMETERS) <= set(params)
        settings = operator_settings(method=method.upper(),
                                     **{n: params[n] for n in helpers.DETECT_PARAMETERS})
        resolved = resolve_parameters(**helpers.detect_parameters(settings) | {"rng": None})
        assert resolved == params  # the method's own values reproduce the method


def test_parameters_left_unset_are_the_methods_own():
    from core.detect import PAPER_PARAMETERS, resolve_parameters

    settings = operator_settings(method="PAPER", axial_alpha=0.02, k=50)
    params = helpers.detect_parameters(settings, is_set=lambda name: name == "k")
    assert params["k"] == 50 and params["axial_alpha"] is None
    resolved = resolve_parameters(**params | {"rng": None})
    assert resolved["axial_alpha"] == PAPER_PARAMETERS["axial_alpha"] and resolved["k"] == 50


def test_detect_parameters_reads_attributes_of_an_operator():
    class FakeOperator:
        pass

    op = FakeOperator()
    for name, value in operator_settings(seed=9).items():
        setattr(op, name, value)
    assert helpers.detect_parameters(op) == helpers.detect_parameters(operator_settings(seed=9))


def slow_sum(values, *, progress, pause):
    total = 0
    for i, v in enumerate(values):
        progress(i / len(values), f"adding {i}")
        pause.wait(0.01)
        total += v
    return total


def test_background_job_returns_the_result_and_reports_progress():
    pause = threading.Event()
    job = helpers.BackgroundJob(slow_sum, [1, 2, 3], cancel_error=Cancelled, pause=pause).start()
    job.join(5)
    assert job.done and job.outcome() == 6
    assert job.message == "adding 2" and job.fraction == pytest.approx(2 / 3)


def test_background_job_cancel_raises_in_the_worker():
    pause = threading.Event()
    job = helpers.BackgroundJob(slow_sum, range(10000), cancel_error=Cancelled, pause=pause)
    job.start()
    job.cancel()
    job.join(5)
    assert job.done and job.cancelled
    with pytest.raises(Cancelled):
        job.outcome()


def test_background_job_hands_errors_to_the_caller():
    def fails(*, progress):
        raise ValueError("the mesh is empty")

    job = helpers.BackgroundJob(fails, cancel_error=Cancelled).start()
    job.join(5)
    with pytest.raises(ValueError, match="empty"):
        job.outcome()
