import numpy as np
from helpers import blob_mesh, box_mesh, broken_pot, diagonal, sphere_mesh

from core.axis import Axis
from core.refine_axis import (
    axis_fit,
    axis_jackknife,
    refine_axis,
    sphere_likeness,
    vertex_normals,
)
from core.support import symmetric_support


def _areas(V, F):
    import igl

    return igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI).diagonal()


def test_refinement_recovers_a_perturbed_axis():
    pot = broken_pot(0.5, seed=21)
    V, F = pot.V, pot.F
    N = vertex_normals(V, F)
    diag = diagonal(V)
    d = pot.axis.direction
    e = np.cross(d, [1, 0, 0])
    e /= np.linalg.norm(e)
    start = Axis(d + np.tan(np.radians(4)) * e, pot.axis.point + 0.02 * diag * e)
    assert start.angle_to(pot.axis) > 3.9
    support = symmetric_support(V, start, F=F)
    refined = refine_axis(V, N, start, support.values * _areas(V, F), scale=diag, rng=0)
    assert refined.angle_to(pot.axis) < 0.5
    assert refined.offset_to(pot.axis, V.mean(axis=0)) < 0.005 * diag


def test_consistency_separates_pots_from_other_shapes():
    pot = broken_pot(0.5, seed=22)
    fit = axis_fit(pot.V, vertex_normals(pot.V, pot.F), _areas(pot.V, pot.F), pot.axis,
                   scale=diagonal(pot.V))
    assert fit.consistency > 0.85 and fit.informative > 0.5
    for V, F in (box_mesh(), blob_mesh()):
        fit = axis_fit(V, vertex_normals(V, F), _areas(V, F), Axis([0, 1, 0], [0, 0, 0]),
                       scale=diagonal(V))
        assert fit.consistency < 0.5


def test_sphere_likeness():
    V, F = sphere_mesh(4, radius=2.0)
    centre, spread = sphere_likeness(V + 1.0, vertex_normals(V, F), _areas(V, F),
                                     scale=diagonal(V))
    assert spread < 1e-3 and np.allclose(centre, 1.0, atol=1e-3)
    pot = broken_pot(1.0, seed=23)
    _, spread = sphere_likeness(pot.V, vertex_normals(pot.V, pot.F), _areas(pot.V, pot.F),
                                scale=diagonal(pot.V))
    assert spread > 0.01


def _quarter_of_revolution(n_h=40, n_theta=40):
    """A quarter turn of a wavy wall about the y axis, (V, F), one sheet."""
    H, T = np.meshgrid(np.linspace(-0.5, 0.5, n_h), np.linspace(0, np.pi / 2, n_theta),
                       indexing="ij")
    R = 0.5 + 0.15 * np.sin(3 * H)
    V = np.c_[(R * np.cos(T)).ravel(), H.ravel(), (R * np.sin(T)).ravel()]
    idx = np.arange(n_h * n_theta).reshape(n_h, n_theta)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.r_[np.c_[a, b, c], np.c_[a, c, d]]


def test_jackknife_counts_the_pull_of_its_start_once():
    # Started 0.5 deg off the axis that the refinement finds, every patch
    # deviates by about 0.5 deg from the start; counted per patch that read
    # as 1.3 deg of spread, while the surface fixes the axis to 0.2 deg.
    V, F = _quarter_of_revolution()
    N, areas, diag = vertex_normals(V, F), _areas(V, F), diagonal(V)
    truth = Axis([0, 1, 0], [0, 0, 0])
    clean = axis_jackknife(V, N, truth, areas, scale=diag, rng=0)
    assert clean.angle_sd < 0.25 and clean.offset_sd < 0.002
    start = Axis([np.tan(np.radians(0.5)), 1, 0], [0, 0, 0])
    spread = axis_jackknife(V, N, start, areas, scale=diag, rng=0)
    assert 0.45 < spread.angle_sd < 0.8


def test_jackknife_leaves_out_normals_off_the_meridian():
    # A patch of 6 % of the surface whose normals turn 20 deg out of the
    # meridian plane (the blend at a handle root) decides the spread when it
    # enters: leaving it out moves the axis by about a degree.
    V, F = _quarter_of_revolution()
    N, areas, diag = vertex_normals(V, F), _areas(V, F), diagonal(V)
    radial = V * [1, 0, 1] / np.linalg.norm(V * [1, 0, 1], axis=1)[:, None]
    tangent = np.cross([0, 1, 0], radial)
    patch = (np.abs(V[:, 1] - 0.2) < 0.12) & (np.arctan2(V[:, 2], V[:, 0]) < 0.35)
    assert 0.04 < areas[patch].sum() / areas.sum() < 0.08
    turn = np.radians(20)
    N[patch] = np.cos(turn) * N[patch] + np.sin(turn) * tangent[patch]
    truth = Axis([0, 1, 0], [0, 0, 0])
    assert axis_jackknife(V, N, truth, areas, scale=diag, rng=0).angle_sd < 0.25
    assert axis_jackknife(V, N, truth, areas, scale=diag, rng=0, body_deg=90).angle_sd > 0.6


def test_vertex_normals_are_the_smoothed_area_weighted_normals():
    import scipy.sparse as sp

    V, F = blob_mesh(seed=3)
    n = len(V)
    # Reference: area-weighted face normals summed per vertex, then averaged
    # with the edge neighbours (an edge weighs once per face using it) and
    # twice the vertex itself.
    face = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    N = np.zeros((n, 3))
    for j in range(3):
        np.add.at(N, F[:, j], face)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    rows = F[:, [0, 1, 2, 1, 2, 0]].ravel()
    cols = F[:, [1, 2, 0, 0, 1, 2]].ravel()
    A = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr() + 2 * sp.eye(n)
    assert np.allclose(vertex_normals(V, F, smoothing=0), N, atol=1e-12)
    for _ in range(2):
        N = A @ N
        N /= np.linalg.norm(N, axis=1, keepdims=True)
    assert np.allclose(vertex_normals(V, F), N, atol=1e-12)
    # On a sphere the smoothed normals stay radial.
    S, G = sphere_mesh(3)
    radial = S / np.linalg.norm(S, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", vertex_normals(S, G), radial).min() > 0.999


def test_profile_fit_leaves_out_a_wall_side_too_small_to_fit():
    # A handful of inner-wall points (fewer than a profile needs) must not
    # enter the fit: the result equals the fit without them, bit for bit.
    from core.refine_axis import refine_axis_profile

    rng = np.random.default_rng(4)
    theta = rng.uniform(0, np.pi / 2, 3000)
    h = rng.uniform(0, 1, 3000)
    r = 1.0 + 0.2 * h
    V = np.column_stack([r * np.cos(theta), h, r * np.sin(theta)])
    N = np.column_stack([np.cos(theta), -0.2 * np.ones_like(h), np.sin(theta)])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    N[:10] *= -1  # ten points seen as the inner wall
    start = Axis([0, 1, 0], [0.01, 0, 0.005])
    w = np.ones(len(V))
    without = w.copy()
    without[:10] = 0.0
    fits = [refine_axis_profile(V, N, start, weights, scale=1.5, rng=0)
            for weights in (w, without)]
    assert np.array_equal(fits[0].axis.point, fits[1].axis.point)
    assert fits[0].offset_sd == fits[1].offset_sd
