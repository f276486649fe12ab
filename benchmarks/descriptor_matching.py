"""Matching accuracy of the surface functions on partial objects (the paper's sec. 4.2, Fig. 2).

A profile curve revolved around +Y on a regular grid gives the ground truth:
the symmetric correspondences G_q of a vertex q are the vertices of its
profile ring. The object is cut by a cube to keep about 100 / 75 / 50 / 25 %
of its surface. For 100 farthest-point samples q (the first one random),
K_q holds the |G_q| nearest vertices to q in descriptor space, and the
overlap

    O_t(K_q, G_q) = |{g in G_q : some k in K_q has d_geod(g, k) <= t}| / |G_q|

(paper eq. 4-5) is averaged over the samples, for t from 0 to 10 eps (eps the
median edge length). Geodesic distances are shortest paths along mesh edges
(on this grid they overestimate the surface distance by a few per cent).

A second table times each descriptor at 10k / 50k / 200k vertices, a third
compares decimators for the proxy mesh.

Run from the repository root:  python -m benchmarks.descriptor_matching [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import fast_simplification
import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import core.laplace as laplace
from benchmarks.common import RESULTS, machine, markdown_table, write_result
from core.descriptors import compute_descriptor
from core.fps import farthest_point_sampling
from core.meshutil import submesh
from devtools.synthetic import revolved_grid

KEEP = (1.0, 0.75, 0.5, 0.25)
T_STEPS = (0, 1, 2, 5, 10)
N_SAMPLES = 100
NOISE = 0.3

# (label, descriptor name, options): the paper-faithful settings and the
# interactive ones.
CONFIGS = (
    ("curvature (50k proxy above 100k)", "curvature", {}),
    ("curvature, always full mesh", "curvature", {"proxy_vertices": None}),
    ("curvature r=(0.005, 0.01, 0.02)", "curvature", {"radii": (0.005, 0.01, 0.02)}),
    ("curvature r=(0.01, 0.02, 0.04)", "curvature", {"radii": (0.01, 0.02, 0.04)}),
    ("iks (5k proxy)", "iks", {}),
    ("iks (full mesh)", "iks", {"proxy_vertices": None}),
    ("hks k=300 (paper)", "hks", {"eigenpairs": 300}),
    ("wks k=300 (paper)", "wks", {"eigenpairs": 300}),
    ("hks k=100, 5k proxy", "hks", {"eigenpairs": 100, "proxy_vertices": 5000}),
)
# The interactive candidates again on a noisy copy (scan-like roughness).
NOISY_CONFIGS = tuple(c for c in CONFIGS if "paper" not in c[0] and "full" not in c[0])


def vase_profile(m):
    """(m, 2) profile (radius, height) of a vase with a belly, a neck and a lip."""
    y = np.linspace(0.0, 1.0, m)
    r = 0.25 + 0.12 * np.sin(2.5 * np.pi * y + 0.6) + 0.08 * y + 0.03 * np.cos(9 * y)
    return np.column_stack([r, y])


def vase(n_vertices):
    """A revolved vase grid of about `n_vertices` with near-square cells."""
    n_theta = int(np.sqrt(n_vertices * 2.2))
    return revolved_grid(vase_profile(n_vertices // n_theta), n_theta)


def cut_by_cube(V, F, keep):
    """Remove the faces inside a cube grown from one corner until `keep` of the area is left.

    Returns V, F of the kept part and, for each kept vertex, its input index.
    """
    if keep >= 1.0:
        return V, F, np.arange(len(V))
    centroids = V[F].mean(axis=1)
    area = 0.5 * igl.doublearea(V, F)
    # Chebyshev distance from the top corner of the bounding box: the faces
    # below a distance s lie inside a cube of half-side s around it.
    dist = np.abs(centroids - V.max(axis=0)).max(axis=1)
    order = np.argsort(dist)
    removed_area = np.cumsum(area[order])
    cut = np.searchsorted(removed_area, (1 - keep) * area.sum())
    inside = np.zeros(len(F), dtype=bool)
    inside[order[:cut]] = True
    return submesh(V, F, ~inside)


def edge_graph(V, F):
    E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    w = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    G = sp.coo_matrix((w, (E[:, 0], E[:, 1])), shape=(len(V), len(V))).tocsr()
    return G + G.T, float(np.median(w))


def overlaps(V, F, ring, X, samples):
    """Mean O_t over the samples for t = T_STEPS x eps: (len(T_STEPS),)."""
    graph, eps = edge_graph(V, F)
    tree = cKDTree(X)
    thresholds = np.array(T_STEPS) * eps
    scores = np.zeros((len(samples), len(T_STEPS)))
    for s, q in enumerate(samples):
        G_q = np.flatnonzero(ring == ring[q])
        _, K_q = tree.query(X[q], k=len(G_q))
        K_q = np.atleast_1d(K_q)
        d = dijkstra(graph, indices=K_q, min_only=True, limit=thresholds[-1] * 1.0001)
        scores[s] = [(d[G_q] <= t + 1e-12 * eps).mean() for t in thresholds]
    return scores.mean(axis=0)


def matching_study(n_vertices, seed, configs, noise=0.0):
    """Overlaps per config and partiality; `noise` displaces vertices along
    their normals by a Gaussian of this many median edge lengths."""
    V0, F0, ring0 = vase(n_vertices)
    if noise > 0:
        eps = edge_graph(V0, F0)[1]
        normals = igl.per_vertex_normals(V0, F0)
        offset = np.random.default_rng(seed + 1).normal(scale=noise * eps, size=len(V0))
        V0 = V0 + offset[:, None] * normals
    rows = []
    for label, name, options in configs:
        row = [label]
        seconds = []
        for keep in KEEP:
            V, F, kept = cut_by_cube(V0, F0, keep)
            ring = ring0[kept]
            t0 = time.perf_counter()
            X = compute_descriptor(V, F, name, **options)
            seconds.append(time.perf_counter() - t0)
            samples = farthest_point_sampling(V, N_SAMPLES, rng=seed)
            row.append(overlaps(V, F, ring, X, samples))
        rows.append((row, float(np.median(seconds))))
        print(f"  {label}: done ({np.median(seconds):.2f} s per object)", flush=True)
    return len(V0), rows


def timing_study(sizes):
    rows = []
    for label, name, options in CONFIGS:
        times = []
        for n in sizes:
            full_mesh = options.get("proxy_vertices", "auto") is None or name in ("hks", "wks")
            if name != "curvature" and full_mesh and "5k proxy" not in label and n > 60000:
                times.append(None)
                continue
            V, F, _ = vase(n)
            t0 = time.perf_counter()
            compute_descriptor(V, F, name, **options)
            times.append(time.perf_counter() - t0)
        rows.append((label, times))
        print(f"  {label}: {times}", flush=True)
    return rows


def study_table(study):
    header = ["descriptor", "s per object"] + [
        f"{int(k * 100)} % O_0 / O_eps / O_2eps / O_5eps / O_10eps" for k in KEEP]
    return markdown_table(header, [
        [row[0], f"{seconds:.2f}"] + [" / ".join(f"{v:.2f}" for v in o) for o in row[1:]]
        for row, seconds in study])


def fast_simplification_decimator(agg):
    """Quadric edge collapse at aggressiveness `agg`: (V, F, faces) -> (U, G)."""
    def decimate(V, F, faces):
        return fast_simplification.simplify(V, F.astype(np.int32), target_count=faces, agg=agg)
    return decimate


def libigl_decimate(V, F, faces):
    """libigl's shortest-edge-first collapse: (V, F, faces) -> (U, G)."""
    U, G, _, _ = igl.decimate(V, F.astype(np.int32), faces)
    return U, G


def decimated_proxy(V, F, target, decimate):
    """A proxy of about `target` vertices made by `decimate`, as `laplace.ProxyMesh` makes one.

    Decimates to the same face count, drops unreferenced vertices, locates
    every input vertex on the proxy and counts folded proxy faces (those
    whose located input vertices mostly have opposite normals).

    Returns
    -------
    U : (k, 3) float
    G : (l, 3) int
    folded : int
    """
    faces = max(4, round(target * len(F) / len(V)))
    U, G = decimate(V, F, faces)
    used, G = np.unique(np.asarray(G, dtype=np.int64), return_inverse=True)
    U, G = np.asarray(U, dtype=float)[used], G.reshape(-1, 3)
    _, face, _ = igl.point_mesh_squared_distance(V, U, G)
    T = U[G]
    face_normals = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    agreement = np.einsum("ij,ij->i", igl.per_vertex_normals(V, F), face_normals[face])
    votes = np.bincount(face, weights=np.sign(agreement), minlength=len(G))
    return U, G, int(np.count_nonzero(votes < 0))


def proxy_study(n_vertices, target=5000, k=40):
    """Decimators for the proxy: time, folded faces, median error of k eigenvalues."""
    V, F, _ = vase(n_vertices)
    reference = laplace.LaplaceBeltrami(V, F).eigenpairs(k)[0][1:]
    shipped = laplace.SIMPLIFICATION_AGGRESSIVENESS
    choices = [(f"fast-simplification agg={agg}" + (" (the proxy's)" if agg == shipped else ""),
                fast_simplification_decimator(agg)) for agg in sorted({shipped, 7})]
    choices.append(("libigl decimate", libigl_decimate))
    rows = []
    for label, decimate in choices:
        t0 = time.perf_counter()
        U, G, folded = decimated_proxy(V, F, target, decimate)
        seconds = time.perf_counter() - t0
        evals = laplace.LaplaceBeltrami(U, G).eigenpairs(k)[0][1:]
        error = float(np.median(np.abs(evals / reference - 1)))
        rows.append((label, seconds, len(U), folded, error))
        print(f"  {label}: {seconds:.2f} s, error {error:.4f}", flush=True)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vertices", type=int, default=20000, help="study mesh size")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="small meshes, no timing sizes")
    args = parser.parse_args()
    n_vertices = 6000 if args.quick else args.vertices
    sizes = (10000,) if args.quick else (10000, 50000, 200000)

    print(f"matching study on a {n_vertices}-vertex revolved vase grid")
    n_actual, study = matching_study(n_vertices, args.seed, CONFIGS)
    print(f"the same with normal noise of {NOISE} median edge lengths")
    _, noisy = matching_study(n_vertices, args.seed, NOISY_CONFIGS, noise=NOISE)
    print("timings")
    timings = timing_study(sizes)
    print("proxy decimation")
    proxies = proxy_study(sizes[-1])

    lines = [
        "# Descriptor matching accuracy on partial objects",
        "",
        f"Machine: {machine()} (at the end; shared machine: read ratios).",
        "",
        f"Revolved vase grid, {n_actual} vertices, cut by a cube to keep the given share "
        f"of the surface; {N_SAMPLES} farthest-point samples (seed {args.seed}); "
        "mean overlap O_t (paper eq. 5) with |K_q| = |G_q|; eps = median edge length; "
        "geodesics are shortest edge paths.",
        "",
    ]
    lines += study_table(study)
    lines += [
        "",
        f"## The same with noise: vertices moved along their normals by N(0, {NOISE} eps)",
        "",
    ]
    lines += study_table(noisy)
    lines += ["", "## Time per descriptor (revolved vase grids)", ""]
    lines += markdown_table(
        ["descriptor"] + [f"{n // 1000}k" for n in sizes],
        [[label] + ["skipped (minutes)" if t is None else f"{t:.2f} s" for t in times]
         for label, times in timings])
    lines += [
        "",
        f"## Proxy decimation, {sizes[-1] // 1000}k vertices to 5k "
        "(time includes locating every input vertex on the proxy)",
        "",
    ]
    lines += markdown_table(
        ["decimator", "time", "proxy vertices", "folded faces", "median error, 39 eigenvalues"],
        [[label, f"{seconds:.2f} s", n, folded, f"{100 * error:.2f} %"]
         for label, seconds, n, folded, error in proxies])
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.quick:
        write_result(RESULTS / "descriptor_matching.md", text)


if __name__ == "__main__":
    main()
