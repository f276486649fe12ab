"""Wave Kernel Signature (Aubry, Schlickewei and Cremers 2011).

``WKS(x, e) = sum_i phi_i(x)^2 g_e(log lambda_i) / sum_i g_e(log lambda_i)``
with Gaussian band-pass filters ``g_e`` on the log-eigenvalue axis: the
probability of finding a quantum particle of energy ``e`` at ``x``. Energies
are evenly spaced on ``[log lambda_1, log lambda_max]`` and the filter width
is ``sigma = 0.06 (log lambda_max - log lambda_1)``, the original setting
(6 energy steps of 100), here sampled at fewer energies because the channels
of neighbouring energies are nearly equal. Zero eigenvalues (one per
connected component) carry no shape and are left out. Multiplying by the
surface area removes the dependence on scale.
"""

from __future__ import annotations

import numpy as np


def wave_kernel_signature(evals, evecs, area, n_energies=32, width=0.06):
    """Scale-normalised log WKS from eigenpairs.

    Parameters
    ----------
    evals : (k,) float, ascending
    evecs : (n, k) float, M-orthonormal eigenvectors
    area : float, total surface area
    n_energies : int
    width : float
        Width of the filters as a fraction of the log-eigenvalue range.

    Returns
    -------
    (n, n_energies) float
    """
    evals = np.asarray(evals, dtype=float)
    keep = evals > 1e-9 * evals[-1]
    if keep.sum() < 2:
        raise ValueError("need at least two non-zero eigenvalues for the WKS")
    log_e = np.log(evals[keep])
    phi2 = evecs[:, keep] ** 2
    sigma = width * (log_e[-1] - log_e[0])
    energies = np.linspace(log_e[0], log_e[-1], int(n_energies))
    filters = np.exp(-((energies[None, :] - log_e[:, None]) ** 2) / (2 * sigma**2))  # (k, E)
    wks = phi2 @ filters
    wks *= area / filters.sum(axis=0)
    return np.log(np.maximum(wks, 1e-300))
