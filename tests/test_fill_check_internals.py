"""The shortcuts in the never-worse check and the missing piece decide as full queries do."""

import igl
import numpy as np
from helpers import box_mesh, sphere_mesh

from core.fill_check import _farther_than
from core.piece import _Surface


def test_farther_than_decides_as_the_distance_to_the_whole_mesh():
    V, F = sphere_mesh(4)
    rng = np.random.default_rng(3)
    direction = rng.normal(size=(400, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    # Radii on both sides of the unit sphere, some within 0.1 of it, some beyond.
    radius = rng.choice([0.5, 0.85, 0.95, 0.98, 1.03, 1.06, 1.2, 2.0], size=400)
    points = direction * radius[:, None]
    far = _farther_than(points, V, F, 0.1)
    sqr, _, _ = igl.point_mesh_squared_distance(points, V, F)
    np.testing.assert_array_equal(far, sqr > 0.1**2)
    np.testing.assert_array_equal(far, np.abs(radius - 1.0) > 0.1)
    # Nothing within reach of any triangle: every point is farther, none measured.
    assert _farther_than(np.array([[5.0, 0.0, 0.0]]), V, F, 0.1).all()
    assert _farther_than(np.zeros((0, 3)), V, F, 0.1).shape == (0,)


def test_surface_queries_match_fresh_trees():
    V, F = box_mesh(subdivisions=3)
    surface = _Surface(V, F)
    rng = np.random.default_rng(4)
    points = rng.uniform(-0.7, 0.7, size=(500, 3))
    sqr, _, _ = igl.point_mesh_squared_distance(points, V, F)
    np.testing.assert_array_equal(surface.squared_distance(points), sqr)
    # The cube's surface: a point is within 0.05 when its largest |coordinate| is within
    # 0.05 of 0.5 (inside), or its distance to the box is (outside).
    outside = np.linalg.norm(np.maximum(np.abs(points) - 0.5, 0.0), axis=1)
    inside_gap = 0.5 - np.abs(points).max(axis=1)
    truth = np.where(outside > 0, outside, inside_gap) <= 0.05
    np.testing.assert_array_equal(surface.within(points, 0.05), truth)
    vertex_distance = np.linalg.norm(points[:, None] - V[None], axis=2).min(axis=1)
    np.testing.assert_array_equal(surface.far_from_vertices(points, 0.1), vertex_distance >= 0.1)


def test_registration_answers_closest_points_in_input_coordinates():
    from core.nicp import NonRigidICP

    V, F = sphere_mesh(3)
    target_V = 3.0 * V + [10.0, -2.0, 1.0]
    registration = NonRigidICP(1.01 * target_V, F, target_V, F)
    # Off face centres along their normals: one nearest face each, no ties at vertices.
    normals = igl.per_face_normals(target_V, F, np.array([0.0, 0.0, 1.0]))
    points = (target_V[F].mean(axis=1) + 0.3 * normals)[::7]
    sqr, face, closest = registration.target_closest(points)
    tree = igl.AABB()
    tree.init(target_V, F)
    sqr_ref, face_ref, closest_ref = tree.squared_distance(target_V, F, points)
    np.testing.assert_allclose(sqr, sqr_ref, rtol=1e-9)
    np.testing.assert_allclose(sqr, 0.09, rtol=0.05)  # 0.3 outside a radius-3 sphere
    np.testing.assert_array_equal(face, face_ref)
    np.testing.assert_allclose(closest, closest_ref, atol=1e-12)
    assert registration.target_boundary is not None and not registration.target_boundary.any()
