# SCRATCH (not committed): stands in until the descriptor branch lands.
import igl
import numpy as np
import scipy.sparse as sp

DESCRIPTORS = ("curvature",)
DEFAULT_DESCRIPTOR = "curvature"
PAPER_DESCRIPTOR = "curvature"


def compute_descriptor(V, F, name, *, rng=None, progress=None, **options):
    out = []
    A = igl.adjacency_matrix(F).astype(float)
    deg = np.asarray(A.sum(1)).ravel()
    S = sp.diags(1 / deg) @ A
    for rad in (3, 6, 12):
        pd1, pd2, pv1, pv2, *_ = igl.principal_curvature(V, F, rad)
        H = (pv1 + pv2) / 2
        K = pv1 * pv2
        for _ in range(rad):
            H = 0.5 * H + 0.5 * S @ H
            K = 0.5 * K + 0.5 * S @ K
        out += [H, np.sign(K) * np.sqrt(np.abs(K))]
    D = np.column_stack(out)
    D = (D - D.mean(0)) / (D.std(0) + 1e-12)
    return D
