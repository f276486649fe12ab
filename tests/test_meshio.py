import numpy as np
import pytest
from conftest import sphere_mesh

from core.meshio import read_mesh, write_mesh


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".off", ".stl"])
def test_round_trip(tmp_path, suffix):
    V, F = sphere_mesh(2)
    path = tmp_path / f"mesh{suffix}"
    write_mesh(path, V, F)
    V2, F2 = read_mesh(path)
    assert len(F2) == len(F)
    # STL stores triangle soups: compare the surfaces, not the indexing.
    assert np.allclose(np.sort(V2[F2].reshape(-1, 3), axis=0), np.sort(V[F].reshape(-1, 3), axis=0),
                       atol=1e-5)


def test_errors(tmp_path):
    with pytest.raises(ValueError, match="unsupported"):
        read_mesh(tmp_path / "mesh.xyz")
    with pytest.raises(ValueError, match="no such file"):
        read_mesh(tmp_path / "missing.obj")
    bad = tmp_path / "bad.off"
    bad.write_text("this is not a mesh\n")
    with pytest.raises(ValueError):
        read_mesh(bad)
