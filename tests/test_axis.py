import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.axis import Axis, frame_from_axis


def test_direction_is_unit_and_canonical():
    a = Axis([0, -2, 0], [1, 2, 3])
    assert np.allclose(a.direction, [0, 1, 0])
    assert Axis([1, -3, 0.5], [0, 0, 0]).angle_to(Axis([-1, 3, -0.5], [5, 5, 5])) == 0


def test_angle_and_offset():
    a = Axis([0, 1, 0], [0, 0, 0])
    tilted = Axis([np.sin(np.radians(10)), np.cos(np.radians(10)), 0], [0, 0, 0])
    assert a.angle_to(tilted) == pytest.approx(10)
    shifted = Axis([0, 1, 0], [0.3, 0, 0.4])
    assert a.offset_to(shifted, at=[0, 5, 0]) == pytest.approx(0.5)
    assert np.allclose(a.distance_to_points([[3, 7, 4]]), [5])


def test_transform_moves_the_line_with_the_points():
    rot = Rotation.from_euler("xyz", [20, 40, 70], degrees=True).as_matrix()
    A = np.eye(4)
    A[:3, :3] = 2.5 * rot
    A[:3, 3] = [1, -2, 3]
    a = Axis([0, 1, 0], [1, 0, 0])
    on_line = np.array([[1, 0, 0], [1, 5, 0]])
    moved = on_line @ A[:3, :3].T + A[:3, 3]
    assert np.allclose(a.transformed(A).distance_to_points(moved), 0, atol=1e-12)


def test_frame_takes_the_direction_to_y():
    a = Axis([1, 2, 3], [0, 0, 0])
    R = frame_from_axis(a)
    assert np.allclose(R @ R.T, np.eye(3))
    assert np.allclose(R @ a.direction, [0, 1, 0])


def test_bad_axes_and_dicts():
    with pytest.raises(ValueError):
        Axis([0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError):
        Axis([0, 1, 0], [np.nan, 0, 0])
    with pytest.raises(ValueError):
        Axis.from_dict({"direction": [0, 1, 0]})
    d = Axis([0, 0, 1], [1, 2, 3]).to_dict()
    assert Axis.from_dict(d).angle_to(Axis([0, 0, 1], [0, 0, 0])) == 0
