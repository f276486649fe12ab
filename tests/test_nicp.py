import igl
import numpy as np
import pytest
import scipy.sparse as sp
from helpers import box_mesh, diagonal
from scipy.spatial import Delaunay

from core.nicp import (
    NonRigidICP,
    _area_and_stiffness,
    _NormalMatrix,
    nonrigid_icp,
    target_surface_ends,
)
from devtools.synthetic import make_pot, swell


@pytest.fixture(scope="module")
def pot():
    return make_pot("vase", rng=0, n_vertices=4000, irregular=True)



def surface_distance(P, V, F):
    return np.sqrt(igl.point_mesh_squared_distance(P, V, F)[0])


def roughness(V, F, displacement):
    """Size of the uniform Laplacian of a displacement field: large when it is not smooth."""
    A = igl.adjacency_matrix(F).astype(float)
    degree = np.asarray(A.sum(axis=1)).ravel()
    return float(np.linalg.norm(displacement - (A @ displacement) / degree[:, None]))


def test_recovers_a_smooth_deformation(pot):
    source, bump = swell(pot, 0.008)
    before = surface_distance(source, pot.V, pot.F)
    out = nonrigid_icp(source, pot.F, pot.V, pot.F)
    after = surface_distance(out, pot.V, pot.F)
    # The paper's schedule stops at stiffness 1, which keeps some of the
    # smooth swelling: about a ninefold reduction on this pot.
    assert after.mean() < before.mean() / 8
    assert after.max() < 0.4 * before.max()  # the worst vertex sits on the rim's tight turn
    # Closest points let vertices slide along the surface, but the swelling
    # itself is undone: vertices end nearer their true places than they began.
    moved = bump > 0.5 * bump.max()
    error = np.linalg.norm(out[moved] - pot.V[moved], axis=1)
    assert np.median(error) < 0.5 * np.median(bump[moved])


def test_stiffness_trades_fit_for_smoothness(pot):
    rng = np.random.default_rng(1)
    diag = diagonal(pot.V)
    # A noisy target: a stiff registration follows the shape, not the noise.
    target = pot.V + rng.normal(scale=0.002 * diag, size=pot.V.shape)
    results = {}
    for stiffness in [(20.0,), (0.2,)]:
        out = nonrigid_icp(pot.V, pot.F, target, pot.F, stiffness=stiffness,
                           max_normal_angle=None)
        results[stiffness[0]] = (roughness(pot.V, pot.F, out - pot.V),
                                 surface_distance(out, target, pot.F).mean())
    assert results[20.0][0] < 0.5 * results[0.2][0]
    assert results[20.0][1] > results[0.2][1]


def test_far_correspondences_are_ignored(pot):
    diag = diagonal(pot.V)
    # Farther than 1 % of the diagonal everywhere: nothing may collapse onto the target.
    source = pot.V + np.array([1.2 * diag, 0.0, 0.0])
    registration = NonRigidICP(source, pot.F, pot.V, pot.F)
    out = registration.run()
    assert np.abs(out - source).max() < 1e-6 * diag
    assert not registration.weights.any()
    # A source a few percent off is pulled in once the threshold allows it.
    near = pot.V + np.array([0.0, 0.03 * diag, 0.0])
    pulled = nonrigid_icp(near, pot.F, pot.V, pot.F, max_distance=0.1)
    before = surface_distance(near, pot.V, pot.F).mean()
    assert surface_distance(pulled, pot.V, pot.F).mean() < 0.2 * before


def test_partial_overlap_keeps_new_geometry(pot):
    """Only the part near the target is pulled; the rest follows smoothly, without collapsing."""
    diag = diagonal(pot.V)
    near = pot.V[:, 0] < 0
    keep = near[pot.F].all(axis=1)
    half_F = pot.F[keep]
    source = pot.V + np.array([0.0, 0.004 * diag, 0.0])
    out = nonrigid_icp(source, pot.F, pot.V, half_F)
    far = pot.V[:, 0] > 0.3 * pot.V[:, 0].max()
    # The far half keeps its shape: its displacement is nearly uniform.
    displacement = out[far] - source[far]
    assert np.linalg.norm(displacement - displacement.mean(axis=0), axis=1).max() < 0.004 * diag
    assert surface_distance(out[far], pot.V, half_F).min() > 0.01 * diag


def test_landmarks_pull_beyond_the_distance_threshold(pot):
    diag = diagonal(pot.V)
    source = pot.V + np.array([0.0, 0.0, 0.04 * diag])
    index = np.random.default_rng(2).choice(len(pot.V), 20, replace=False)
    out = nonrigid_icp(source, pot.F, pot.V, pot.F, landmarks=(index, pot.V[index]))
    assert np.linalg.norm(out - pot.V, axis=1).mean() < 0.1 * 0.04 * diag


def test_deterministic_and_inputs_untouched(pot):
    source, _ = swell(pot, 0.006)
    source_copy, target_copy = source.copy(), pot.V.copy()
    registration = NonRigidICP(source, pot.F, pot.V, pot.F)
    first = registration.run()
    second = registration.run()
    third = nonrigid_icp(source, pot.F, pot.V, pot.F)
    assert np.array_equal(first, second)
    assert np.array_equal(first, third)
    assert np.array_equal(source, source_copy) and np.array_equal(pot.V, target_copy)
    assert registration.transforms.shape == (len(pot.V), 4, 3)
    assert registration.iterations and registration.timings["run"] > 0


def test_direct_solver_agrees_with_conjugate_gradients():
    """The exact LU reference lands where the preconditioned CG does, well within tolerance."""
    pot = make_pot("vase", rng=3, n_vertices=1500)
    source, _ = swell(pot, 0.006)
    diag = diagonal(pot.V)
    results = {}
    for solver in ("cg", "direct"):
        registration = NonRigidICP(source, pot.F, pot.V, pot.F, solver=solver)
        results[solver] = (registration.run(stiffness=(2.0, 1.0)), registration.iterations)
    (cg, cg_iterations), (direct, direct_iterations) = results["cg"], results["direct"]
    assert sum(it["cg_steps"] for it in cg_iterations) > 0
    assert all(it["cg_steps"] == 0 for it in direct_iterations)
    assert np.abs(cg - direct).max() < 1e-3 * diag  # the swelling is 6e-3
    before = surface_distance(source, pot.V, pot.F).mean()
    assert surface_distance(direct, pot.V, pot.F).mean() < 0.5 * before


def test_normal_matrix_is_the_sum_of_its_terms_to_the_bit(pot):
    """The fixed-pattern matrix equals the three sparse terms added, entry for entry."""
    V = pot.V / diagonal(pot.V)
    n = len(V)
    _, laplacian = _area_and_stiffness(V, pot.F)
    G2 = np.array([1.0, 1.0, 1.0, 0.3])
    normal = _NormalMatrix(laplacian, G2)
    rng = np.random.default_rng(4)
    c = rng.random(n) * (rng.random(n) < 0.5)  # half the vertices without a correspondence
    damping = 1e-4 * rng.random(n)
    Vh = np.c_[V, np.ones(n)]
    K = normal.matrix(normal.stiffness_values(0.01), c, Vh, damping)
    rows = np.repeat(4 * np.arange(n), 16) + np.tile(np.repeat(np.arange(4), 4), n)
    cols = np.repeat(4 * np.arange(n), 16) + np.tile(np.tile(np.arange(4), 4), n)
    blocks = (c[:, None, None] * Vh[:, :, None] * Vh[:, None, :]).ravel()
    expected = (sp.kron(0.01 * laplacian, sp.diags(G2), format="csr")
                + sp.coo_matrix((blocks, (rows, cols)), shape=K.shape).tocsr()
                + sp.diags(np.repeat(damping, 4)))
    assert K.has_sorted_indices and expected.has_sorted_indices
    assert np.array_equal(K.indptr, expected.indptr)
    assert np.array_equal(K.indices, expected.indices)
    assert np.array_equal(K.data, expected.data)
    # The pattern is reused: a second matrix with other weights is right as well.
    K2 = normal.matrix(normal.stiffness_values(0.02), 2 * c, Vh, damping)
    twice = K + K - sp.diags(np.repeat(damping, 4))
    assert abs(K2 - twice).max() < 1e-12 * abs(twice).max()
    x = rng.standard_normal((4 * n, 3))
    assert np.array_equal(K @ x, expected @ x)


def test_far_vertices_are_skipped_without_changing_weights(pot):
    """Vertices whose distance bound exceeds max_distance are not looked up; weights agree."""
    diag = diagonal(pot.V)
    source = pot.V + np.array([0.0, 0.0, 0.006 * diag])
    source[: len(source) // 2, 2] += 0.05 * diag  # half the source far from the target
    registration = NonRigidICP(source, pot.F, pot.V, pot.F)
    P = registration._V
    closest, weight, distance = registration._correspondences(P)
    assert 0 < weight.sum() < len(P)
    slack = np.random.default_rng(5).random(len(P)) * 0.02
    lower = np.maximum(distance - slack, 0.0)
    skipped = lower > registration.max_distance
    assert skipped.sum() > len(P) // 8
    closest_b, weight_b, distance_b = registration._correspondences(P, lower)
    assert np.array_equal(weight_b, weight)
    assert np.array_equal(closest_b[~skipped], closest[~skipped])
    assert np.array_equal(distance_b[skipped], lower[skipped])
    out = registration.run()
    distances = registration.distances
    assert np.allclose(distances, surface_distance(out, pot.V, pot.F),
                       rtol=1e-9, atol=1e-12 * diag)
    bounds = registration.distance_bounds
    near = distances <= registration.max_distance * diag
    assert near.any() and (~near).any()
    assert np.all(bounds <= distances * (1 + 1e-9))
    assert np.allclose(bounds[near], distances[near], rtol=1e-9, atol=1e-12 * diag)
    # Skipped points come back as infinitely far; the others as if all were looked up.
    skip = ~near
    sqrD, face, closest = registration.target_closest(out, skip=skip)
    sqrD_all, face_all, closest_all = registration.target_closest(out)
    assert np.all(np.isinf(sqrD[skip])) and np.array_equal(closest[skip], out[skip])
    assert np.array_equal(sqrD[near], sqrD_all[near]) and np.array_equal(face[near], face_all[near])
    assert np.array_equal(closest[near], closest_all[near])


def test_creases_of_a_closed_target_end_it_as_a_boundary_would():
    """A patch reaching past the top of a closed box: past the crease nothing holds it."""
    TV, TF = box_mesh(subdivisions=4)
    x, y = np.meshgrid(np.linspace(0.1, 0.7, 61), np.linspace(-0.3, 0.3, 61), indexing="ij")
    V = np.c_[x.ravel(), y.ravel(), np.full(x.size, 0.5)]
    F = Delaunay(V[:, :2]).simplices
    past_the_edge = V[:, 0] > 0.5 + 1e-9
    with_creases = NonRigidICP(V, F, TV, TF, crease_angle=60.0)
    with_creases.run(stiffness=(2.0,))
    assert with_creases.weights[~past_the_edge].mean() > 0.95
    assert not with_creases.weights[past_the_edge].any()
    boundary_only = NonRigidICP(V, F, TV, TF)
    boundary_only.run(stiffness=(2.0,))
    # Without the crease test, the points just past the edge match the edge itself.
    assert boundary_only.weights[past_the_edge].any()
    with pytest.raises(ValueError, match="crease_angle"):
        NonRigidICP(V, F, TV, TF, crease_angle=0.0)


def test_surface_ends_of_disjoint_parts_are_theirs_side_by_side(pot):
    """What the rotate repair relies on to find a grown target's ends once per part."""
    BV, BF = box_mesh(subdivisions=2)
    V = np.vstack([pot.V, BV + 10.0])
    F = np.vstack([pot.F, BF + len(pot.V)])
    for crease in (None, 60.0):
        parts = np.vstack([target_surface_ends(pot.V, pot.F, crease),
                           target_surface_ends(BV, BF, crease)])
        np.testing.assert_array_equal(target_surface_ends(V, F, crease), parts)
    assert target_surface_ends(BV, BF, 60.0).any() and not target_surface_ends(BV, BF).any()


def test_progress_is_reported(pot):
    seen = []
    nonrigid_icp(pot.V, pot.F, pot.V, pot.F, progress=lambda f, m: seen.append(f))
    assert seen and all(0 <= f <= 1 for f in seen) and seen[-1] == 1.0


def test_bad_input(pot):
    with pytest.raises(ValueError, match="stiffness"):
        NonRigidICP(pot.V, pot.F, pot.V, pot.F).run(stiffness=(1.0, -1.0))
    with pytest.raises(ValueError, match="stiffness"):
        NonRigidICP(pot.V, pot.F, pot.V, pot.F).run(stiffness=())
    with pytest.raises(ValueError, match="solver must be one of cg, direct"):
        NonRigidICP(pot.V, pot.F, pot.V, pot.F, solver="lu")
    with pytest.raises(ValueError, match="max_distance"):
        NonRigidICP(pot.V, pot.F, pot.V, pot.F, max_distance=0)
    with pytest.raises(ValueError, match="landmarks"):
        NonRigidICP(pot.V, pot.F, pot.V, pot.F, landmarks=([0, 1], pot.V[:3]))
    bad = pot.V.copy()
    bad[5] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        NonRigidICP(bad, pot.F, pot.V, pot.F)
    with pytest.raises(ValueError, match="no faces"):
        NonRigidICP(pot.V, pot.F, pot.V, np.zeros((0, 3), dtype=int))


def test_validated_meshes_register_as_if_validated_again(pot):
    # The pot comes out of validation unchanged, so skipping it must not change the result.
    source, _ = swell(pot, 0.008)
    checked = NonRigidICP(source, pot.F, pot.V, pot.F).run(stiffness=(2.0, 1.0))
    trusted = NonRigidICP(source, pot.F, pot.V, pot.F, validated=True).run(stiffness=(2.0, 1.0))
    np.testing.assert_array_equal(trusted, checked)


def test_outlier_test_keeps_a_patch_on_a_wall_that_falls_away():
    """A worn edge: the target's flat wall curves away past x = 0.6, with no crease.

    The patch lies exactly on the wall, so its matches past the bend are far
    outliers; with the outlier test they pull nothing and the patch stays flat.
    """
    x, y = np.meshgrid(np.linspace(0.0, 1.0, 41), np.linspace(0.0, 1.0, 41), indexing="ij")
    V = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    F = Delaunay(V[:, :2]).simplices
    tx, ty = np.meshgrid(np.linspace(-0.2, 1.2, 71), np.linspace(-0.2, 1.2, 71), indexing="ij")
    tz = -2.0 * np.clip(tx - 0.6, 0.0, None) ** 2
    TV = np.c_[tx.ravel(), ty.ravel(), tz.ravel()]
    TF = Delaunay(TV[:, :2]).simplices
    flat = V[:, 0] < 0.5
    sag, flat_moved = {}, {}
    for factor in (5.0, None):
        registration = NonRigidICP(V, F, TV, TF, max_distance=0.05, outlier_factor=factor)
        out = registration.run()
        sag[factor], flat_moved[factor] = -out[:, 2].min(), np.abs(out[flat, 2]).max()
    edge = igl.avg_edge_length(V, F)
    assert sag[5.0] < 0.05 * edge and flat_moved[5.0] < 0.005 * edge
    # Without it, the patch is pulled down after the curve, and drags the flat part along.
    assert sag[None] > 0.5 * edge and flat_moved[None] > 0.05 * edge
    with pytest.raises(ValueError, match="outlier_factor"):
        NonRigidICP(V, F, TV, TF, outlier_factor=0.0)
