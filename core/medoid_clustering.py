"""Medoid clustering with an unknown number of clusters (the paper's Algorithm 1).

A medoid-based variant of histogram clustering: each element either joins
the nearest cluster (distance to its medoid <= alpha), starts a new cluster
(distance >= beta), or stays unassigned (in between). Clusters with too few
members are dropped and the pass repeats until the clustering is stable.
"""

from __future__ import annotations

import numpy as np


def medoid_clustering(D, alpha, beta, min_size, *, max_passes=20, order=None):
    """Cluster elements given their pairwise distances.

    Parameters
    ----------
    D : (s, s) float
        Symmetric pairwise distances.
    alpha : float
        Largest distance to a medoid at which an element joins its cluster
        (the spread of a cluster).
    beta : float
        Smallest distance to every medoid at which an element starts a new
        cluster (the separation of clusters); beta >= alpha.
    min_size : int
        Clusters with `min_size` members or fewer are dropped after each pass
        ("keep clusters with size greater than K").
    max_passes : int
        Upper bound on passes if the clustering keeps changing.
    order : (s,) int, optional
        Order in which elements are visited (default: index order).

    Returns
    -------
    labels : (s,) int
        Cluster of each element, -1 for unassigned; clusters are numbered by
        decreasing size.
    medoids : (c,) int
        Index of each cluster's medoid.
    """
    D = np.asarray(D, dtype=float)
    s = len(D)
    if D.shape != (s, s):
        raise ValueError("D must be a square distance matrix")
    if beta < alpha:
        raise ValueError("beta must be at least alpha")
    order = np.arange(s) if order is None else np.asarray(order)
    medoids: list[int] = []
    labels = np.full(s, -1)
    for _ in range(max_passes):
        # Per cluster: its members and each member's summed distance to the
        # others, updated as members join, so a medoid costs O(size) per step.
        members = [[m] for m in medoids]
        sums = [np.zeros(1) for _ in medoids]
        new_labels = np.full(s, -1)
        for c, m in enumerate(medoids):
            new_labels[m] = c
        for i in order:
            if new_labels[i] >= 0 and medoids[new_labels[i]] == i:
                continue  # a medoid stays in its own cluster
            if medoids:
                dist = D[i, medoids]
                c = int(np.argmin(dist))
                min_dist = dist[c]
            else:
                min_dist = np.inf
            if min_dist >= beta:
                medoids.append(int(i))
                members.append([int(i)])
                sums.append(np.zeros(1))
                new_labels[i] = len(medoids) - 1
            elif min_dist <= alpha:
                to_new = D[i, members[c]]
                sums[c] = np.append(sums[c] + to_new, to_new.sum())
                members[c].append(int(i))
                new_labels[i] = c
                medoids[c] = members[c][int(np.argmin(sums[c]))]
        sizes = np.array([len(m) for m in members], dtype=int)
        keep = np.flatnonzero(sizes > min_size)
        keep = keep[np.argsort(-sizes[keep], kind="stable")]
        remap = np.full(len(members), -1)
        remap[keep] = np.arange(len(keep))
        new_labels = np.where(new_labels >= 0, remap[np.maximum(new_labels, 0)], -1)
        medoids = [medoids[c] for c in keep]
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
    return labels, np.array(medoids, dtype=np.int64)
