"""The Blender layer's numpy-only helpers, tested without Blender."""

import numpy as np
import pytest
from helpers import extension_module
from scipy.spatial.transform import Rotation

from core.axis import Axis

# The add-on's helpers as the extension imports them (they import core relatively).
helpers = extension_module("axisym_addon.helpers")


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


def test_copied_defaults_are_cores():
    """The add-on copies core's defaults (importing core at registration is slow)."""
    from core.descriptors import DESCRIPTORS
    from core.detect import DEFAULT_PARAMETERS
    from core.repair import mode_defaults

    assert helpers.DETECT_DEFAULTS == {n: DEFAULT_PARAMETERS[n] for n in helpers.DETECT_PARAMETERS}
    assert helpers.SUPPORT_MEASURE == DEFAULT_PARAMETERS["support_measure"]
    assert helpers.SUPPORT_THRESHOLD == DEFAULT_PARAMETERS["support_threshold"]
    assert helpers.DESCRIPTOR_NAMES == tuple(DESCRIPTORS)
    for mode, defaults in helpers.REPAIR_DEFAULTS.items():
        assert defaults == {n: mode_defaults(mode)[n] for n in defaults}


def test_redo_panel_parameters_are_cores():
    from core.detect import METHODS, resolve_parameters

    for method, preset in METHODS.items():
        params = preset.as_dict()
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


def test_repair_parameters_pass_the_chosen_modes_options_only():
    settings = {"mode": "ROTATE", "make_piece": True, "seed": 4, "max_copies": 5,
                "max_distance": 0.02, "blend": False, "segments": 96, "complete_base": True,
                "fit_to_surface": False}
    common = {"want_piece": True, "rng": 4, "stitch": "auto"}
    assert helpers.repair_parameters(settings) == {
        "mode": "rotate", **common, "max_copies": 5, "max_distance": 0.02, "blend": False}
    revolve = helpers.repair_parameters({**settings, "mode": "REVOLVE"})
    assert revolve == {"mode": "revolve", **common, "segments": 96, "complete_base": True,
                       "fit_to_surface": False}
    auto = helpers.repair_parameters({**settings, "mode": "AUTO"})
    assert auto == {"mode": "auto", **common, "max_copies": 5, "blend": False, "segments": 96,
                    "complete_base": True, "fit_to_surface": False}
    # 0 segments: core chooses from the mesh's edge length.
    for mode in ("REVOLVE", "AUTO"):
        assert helpers.repair_parameters({**settings, "mode": mode, "segments": 0})[
            "segments"] is None


def test_repair_options_are_cores():
    from core.repair import mode_options

    for mode, names in helpers.REPAIR_OPTIONS.items():
        assert set(names) <= set(mode_options(mode))


def test_support_mask_thresholds_weights_and_leaves_out_ungrouped_vertices():
    weights = np.array([0.0, 0.49, 0.5, 1.0, np.nan])
    np.testing.assert_array_equal(helpers.support_mask(weights), [False, False, True, True, False])
    np.testing.assert_array_equal(helpers.support_mask(weights, 0.4),
                                  [False, True, True, True, False])


def test_axis_to_local_and_back_under_a_non_uniform_scale():
    A = pose(3)
    A[:3, :3] = A[:3, :3] @ np.diag([1.0, 3.0, 0.5])
    truth = Axis([0.3, 0.4, 0.8], [1.0, -1.0, 2.0])
    d, p = helpers.axis_to_local(truth.direction, truth.point, A)
    # Points on the local axis map onto the world axis.
    local_points = p + np.outer([-2.0, 0.0, 3.0], d)
    world = helpers.to_world(local_points, A)
    assert truth.distance_to_points(world).max() < 1e-9
    back_d, back_p = helpers.axis_to_world(d, p, A)
    assert Axis(back_d, back_p).angle_to(truth) < 1e-6
    assert truth.distance_to_points(back_p[None])[0] < 1e-9
    np.testing.assert_allclose(helpers.to_local(world, A), local_points, atol=1e-9)


def test_write_atomically_leaves_no_partial_file(tmp_path):
    target = tmp_path / "piece.stl"
    target.write_text("old")

    def fails(path):
        with open(path, "w") as out:
            out.write("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        helpers.write_atomically(target, fails)
    assert target.read_text() == "old" and sorted(tmp_path.iterdir()) == [target]
    helpers.write_atomically(target, lambda path: open(path, "w").write("new"))
    assert target.read_text() == "new" and sorted(tmp_path.iterdir()) == [target]
    with pytest.raises(ValueError, match="does not exist"):
        helpers.write_atomically(tmp_path / "missing" / "x.stl", lambda path: None)
