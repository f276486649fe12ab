import numpy as np
import pytest
from helpers import sphere_mesh

from core.validate import validate_mesh


@pytest.fixture
def sphere():
    return sphere_mesh(3)


def test_clean_mesh_passes_unchanged(sphere):
    V, F = sphere
    m = validate_mesh(V, F)
    assert m.notes == [] and m.n_components == 1
    assert np.array_equal(m.V, V) and np.array_equal(m.vertex_map, np.arange(len(V)))


@pytest.mark.parametrize(
    "V, F, message",
    [
        (np.zeros((0, 3)), np.zeros((0, 3), int), "empty"),
        (np.zeros((10, 2)), np.zeros((1, 3), int), "shape"),
        (np.random.default_rng(0).random((200, 3)), None, "no faces"),
        (np.random.default_rng(0).random((200, 3)), np.zeros((0, 3), int), "point clouds"),
        (np.random.default_rng(0).random((5, 3)), np.array([[0, 1, 7]]), "face indices"),
        (np.random.default_rng(0).random((5, 3)), np.array([[0, 1]]), "triangles"),
    ],
)
def test_bad_input_is_a_clear_value_error(V, F, message):
    with pytest.raises(ValueError, match=message):
        validate_mesh(V, F)


def test_nan_coordinates(sphere):
    V, F = sphere
    V = V.copy()
    V[5] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        validate_mesh(V, F)


def test_too_small():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    with pytest.raises(ValueError, match="too small"):
        validate_mesh(V, np.array([[0, 1, 2]]))


def test_all_faces_degenerate():
    V = np.random.default_rng(1).random((300, 3))
    F = np.column_stack([np.arange(100), np.arange(100), np.arange(100) + 1])
    with pytest.raises(ValueError, match="zero area"):
        validate_mesh(V, F)


def test_repairs_are_made_and_reported(sphere):
    V, F = sphere
    n = len(V)
    # A duplicate of vertex 0 used by one face, an unreferenced vertex, a
    # degenerate face and a duplicate face.
    V2 = np.vstack([V, V[0], [9.0, 9.0, 9.0]])
    F2 = F.copy()
    F2[0] = np.where(F2[0] == 0, n, F2[0])
    F2 = np.vstack([F2, [1, 1, 2], F[3]])
    m = validate_mesh(V2, F2)
    text = " ".join(m.notes)
    for word in ("duplicate vertices", "degenerate", "duplicate faces", "no face uses"):
        assert word in text
    assert len(m.V) == n and len(m.F) == len(F)
    assert m.vertex_map[n] == m.vertex_map[0] and m.vertex_map[n + 1] == -1
    values = m.to_input(np.arange(len(m.V), dtype=float), fill=-5)
    assert values[n + 1] == -5 and values[n] == values[0]
    # The input arrays are untouched.
    assert V2.shape == (n + 2, 3) and F2.shape == (len(F) + 2, 3)


def test_several_components_are_kept_and_reported(sphere):
    V, F = sphere
    m = validate_mesh(np.vstack([V, V + 3]), np.vstack([F, F + len(V)]))
    assert m.n_components == 2 and len(m.V) == 2 * len(V)
    assert any("2 separate parts" in note for note in m.notes)


def test_coincident_vertex_check_agrees_with_libigl():
    import igl

    from core.validate import _may_have_coincident_vertices

    rng = np.random.default_rng(4)
    tol = 1e-3

    def merged_by_libigl(V):
        F = np.arange(len(V) - len(V) % 3).reshape(-1, 3)
        return len(igl.remove_duplicate_vertices(V, F, tol)[0]) < len(V)

    # Points nudged off a grid of the tolerance: crowded (some share a grid
    # point) or one per grid point; rounding decides what merges.
    crowded = rng.integers(-6, 6, size=(2000, 3)) * tol
    lone = np.stack(np.meshgrid(*[np.arange(-6, 7)] * 3), axis=-1).reshape(-1, 3) * tol
    for nudge in (0.3, 0.49):
        for V, expected in ((crowded, True), (lone, False)):
            V = V + rng.uniform(-nudge, nudge, size=V.shape) * tol
            assert merged_by_libigl(V) == expected
            assert _may_have_coincident_vertices(V, tol) == expected
    # 0.4 and 0.6 of the spacing apart from a grid point round apart; 0.2 and 0.4 together.
    assert not _may_have_coincident_vertices(np.array([[0.4, 0, 0], [0.6, 0, 0]]) * tol, tol)
    assert _may_have_coincident_vertices(np.array([[0.2, 0, 0], [0.4, 0, 0]]) * tol, tol)
    assert _may_have_coincident_vertices(np.array([[-0.2, 5, 0], [-0.4, 5, 0]]) * tol, tol)


def test_directed_edges_find_conflicts_and_components(sphere):
    from core.validate import count_components, directed_edge_counts, orient_consistently

    V, F = sphere
    assert directed_edge_counts(F, len(V)).data.max() == 1
    flipped = F.copy()
    flipped[:5] = flipped[:5, ::-1]
    assert directed_edge_counts(flipped, len(V)).data.max() == 2
    G, n_flipped = orient_consistently(V, flipped)
    assert n_flipped == 5 and directed_edge_counts(G, len(V)).data.max() == 1
    assert count_components(F, len(V)) == 1
    assert count_components(np.vstack([F, F + len(V)]), 2 * len(V)) == 2
