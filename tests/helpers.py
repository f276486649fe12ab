"""Test meshes with known answers (shapes with and without axial symmetry) and small helpers.

Test files import these directly; `conftest.py` holds the pytest fixtures.
"""

import importlib
import importlib.util
import signal
import sys
from pathlib import Path

import igl
import numpy as np

from core.meshutil import bounding_box_diagonal, submesh
from devtools import synthetic

EXTENSION_PACKAGE = "axisym_extension"


def extension_module(name):
    """A module of the extension, imported as Blender and the worker process import it.

    The repository root is loaded as a package (under `EXTENSION_PACKAGE`), so
    that the add-on's relative imports of core resolve.

    Parameters
    ----------
    name : str
        Dotted name inside the extension, e.g. "axisym_addon.helpers".
    """
    if EXTENSION_PACKAGE not in sys.modules:
        root = Path(__file__).resolve().parents[1]
        spec = importlib.util.spec_from_file_location(
            EXTENSION_PACKAGE, root / "__init__.py", submodule_search_locations=[str(root)])
        package = importlib.util.module_from_spec(spec)
        sys.modules[EXTENSION_PACKAGE] = package
        spec.loader.exec_module(package)
    return importlib.import_module(f"{EXTENSION_PACKAGE}.{name}")


def interruptible():
    """Reset SIGINT to its default in a child process (a `preexec_fn`).

    A shell starting a job in the background without job control sets SIGINT
    to ignored, and Python then installs no KeyboardInterrupt handler; tests
    that press Ctrl+C on a child must give it the disposition a terminal gives.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def box_mesh(size=(1.0, 1.0, 1.0), subdivisions=4):
    """A closed box, each face split into a regular triangle grid."""
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    for _ in range(subdivisions):
        V, F = igl.upsample(V, F)
    return (V - 0.5) * np.asarray(size), F


def sphere_mesh(subdivisions=4, radius=1.0):
    """Icosahedron subdivided `subdivisions` times, projected to a sphere."""
    V, F = igl.icosahedron()
    for _ in range(subdivisions):
        V, F = igl.upsample(V, F)
    return radius * V / np.linalg.norm(V, axis=1)[:, None], F


icosphere = sphere_mesh


def blob_mesh(seed=0):
    """A lumpy, anisotropic closed surface with no axial symmetry."""
    V, F = sphere_mesh(4)
    k = np.random.default_rng(seed).normal(size=(6, 3))
    r = 1 + 0.25 * np.tanh(np.sin(V @ k.T * 2).sum(axis=1) / 2)
    return V * r[:, None] * np.array([1.0, 0.7, 1.3]), F


def broken_pot(keep, seed, *, kind="vase", n_vertices=12000, handles=1, bumps=0, noise=0.1):
    """A posed pot with handles, a break and (keep < 1) a cut: its truth is `pot.axis`."""
    rng = np.random.default_rng(seed)
    pot = synthetic.make_pot(kind, rng=rng, n_vertices=n_vertices, handles=handles, bumps=bumps)
    if keep < 1:
        pot = synthetic.cut_pot(pot, keep=keep, rng=rng)
    pot = synthetic.break_pot(pot, fragments=1, size=0.12, rng=rng)
    if noise:
        pot = synthetic.add_noise(pot, noise, rng=rng)
    return synthetic.random_pose(pot, rng=rng)


diagonal = bounding_box_diagonal


def revolved(profile, n_theta):
    """Profile (m, 2) of (radius, height) revolved about +Y on a regular grid.

    Returns V (m * n_theta, 3), F, ring (m * n_theta,) profile index per vertex.
    """
    m = len(profile)
    theta = np.arange(n_theta) * 2 * np.pi / n_theta
    r, y = profile[:, 0], profile[:, 1]
    V = np.stack(
        [np.outer(r, np.cos(theta)), np.repeat(y[:, None], n_theta, 1), np.outer(r, np.sin(theta))],
        axis=-1,
    ).reshape(-1, 3)
    i, j = np.arange(m - 1)[:, None], np.arange(n_theta)[None, :]
    a, b = i * n_theta + j, i * n_theta + (j + 1) % n_theta
    c, d = a + n_theta, b + n_theta
    F = np.concatenate(
        [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)]
    )
    return V, F, np.repeat(np.arange(m), n_theta)


def vase_profile(m):
    y = np.linspace(0.0, 1.0, m)
    return np.column_stack([0.25 + 0.12 * np.sin(2.5 * np.pi * y + 0.6) + 0.08 * y, y])


def keep_faces(V, F, keep):
    """Sub-mesh of the faces where `keep` (m,) is True: V', F', index of each kept vertex."""
    return submesh(V, F, keep)


def random_rotation(rng):
    """A uniformly random proper rotation (3, 3) drawn from `rng`."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def similarity_moved(V, scale, rng):
    """`V` (n, 3) rotated at random, scaled by `scale` and shifted: for invariance tests."""
    return scale * V @ random_rotation(rng).T + rng.normal(size=3)


def closed_polygon(points, step):
    """The closed polygon through `points` (k, 2), its edges split to at most `step` long."""
    P = np.asarray(points, dtype=float)
    out = []
    for a, b in zip(P, np.roll(P, -1, axis=0), strict=True):
        pieces = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.arange(pieces)[:, None] / pieces * (b - a))
    return np.concatenate(out)
