"""Heat Kernel Signature (Sun, Ovsjanikov and Guibas 2009).

``HKS(x, t) = sum_i exp(-lambda_i t) phi_i(x)^2`` is the heat that stays at
``x`` after time ``t``. Times are log-spaced between ``4 ln 10 / lambda_max``
and ``4 ln 10 / lambda_1`` (the choice of Sun et al.: the first and the last
eigenpair each matter at one end), so they follow the size of the object.
Each time sample is divided by the heat trace ``sum_i exp(-lambda_i t)`` and
multiplied by the surface area, which makes the signature invariant to a
uniform scale of the mesh; the logarithm makes the channels comparable.
"""

from __future__ import annotations

import numpy as np


def heat_times(evals, n_times=16):
    """Log-spaced diffusion times covering the spectrum.

    Parameters
    ----------
    evals : (k,) float, ascending eigenvalues (zeros allowed)
    n_times : int

    Returns
    -------
    (n_times,) float
    """
    positive = evals[evals > 1e-9 * evals[-1]]
    if len(positive) < 2:
        raise ValueError("need at least two non-zero eigenvalues for heat times")
    t_min = 4 * np.log(10) / positive[-1]
    t_max = 4 * np.log(10) / positive[0]
    return np.geomspace(t_min, t_max, int(n_times))


def heat_kernel_signature(evals, evecs, area, times=None, n_times=16):
    """Scale-normalised log HKS from eigenpairs.

    Parameters
    ----------
    evals : (k,) float, ascending
    evecs : (n, k) float, M-orthonormal eigenvectors
    area : float, total surface area
    times : (T,) float, optional; default `heat_times(evals, n_times)`
    n_times : int

    Returns
    -------
    (n, T) float
    """
    evals = np.asarray(evals, dtype=float)
    if times is None:
        times = heat_times(evals, n_times)
    weights = np.exp(-np.outer(evals, times))  # (k, T)
    hks = (evecs**2) @ weights
    hks *= area / weights.sum(axis=0)
    return np.log(np.maximum(hks, 1e-300))
