"""Reading and writing triangle meshes (OBJ, PLY, OFF, STL) through libigl."""

from __future__ import annotations

from pathlib import Path

import igl
import numpy as np

READABLE = (".obj", ".ply", ".off", ".stl")


def read_mesh(path):
    """Read a triangle mesh.

    Parameters
    ----------
    path : str or Path
        An OBJ, PLY, OFF or STL file.

    Returns
    -------
    V : (n, 3) float
    F : (m, 3) int

    Raises
    ------
    ValueError
        The file is missing, of another format, or could not be parsed.
    """
    path = Path(path)
    if path.suffix.lower() not in READABLE:
        raise ValueError(f"{path.name}: unsupported format (use one of {', '.join(READABLE)})")
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        V, F = igl.read_triangle_mesh(str(path))
    except Exception as err:  # libigl raises bare RuntimeErrors for parse failures
        raise ValueError(f"{path.name}: could not be read as a triangle mesh ({err})") from err
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=np.int64)
    if V.size == 0:
        raise ValueError(f"{path.name}: the file holds no vertices")
    return V.reshape(-1, 3), F.reshape(-1, 3) if F.size else np.zeros((0, 3), dtype=np.int64)


def write_mesh(path, V, F):
    """Write a triangle mesh; the format follows the file's extension."""
    path = Path(path)
    if path.suffix.lower() not in READABLE:
        raise ValueError(f"{path.name}: unsupported format (use one of {', '.join(READABLE)})")
    path.parent.mkdir(parents=True, exist_ok=True)
    ok = igl.write_triangle_mesh(
        str(path), np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64))
    if ok is False:
        raise ValueError(f"{path}: could not be written")
