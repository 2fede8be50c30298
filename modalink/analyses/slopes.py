"""Frequency slopes df/dθ of a mechanism's modes, from the derivatives of K(θ) and M(θ).

For an M-normalised mode ``φ`` of ``K φ = λ M φ`` with a simple eigenvalue,
``dλ/dθ = φᵀ (K′ − λ M′) φ`` (differentiate ``K φ = λ M φ``, multiply by ``φᵀ`` and use
``φᵀ M φ = 1``), with ``K′ = dK/dθ``, ``M′ = dM/dθ``
(:meth:`~modalink.assembly.parametric.ParametricModel.derivatives`). Inside a cluster of close
eigenvalues the computed vectors are only determined up to a rotation within the cluster (of
angle about residual / gap), so there the slopes are the eigenvalues of the projected
derivative ``D = Φ_cᵀ K′ Φ_c − (Λ_c Φ_cᵀ M′ Φ_c + Φ_cᵀ M′ Φ_c Λ_c) / 2``, which do not depend
on that rotation and are the exact derivatives of a degenerate eigenvalue's branches; each
is given to the mode of the cluster its eigenvector overlaps most. Frequencies
``f = √λ / 2π`` have ``df/dθ = (dλ/dθ) / (8 π² f)``; they are reported per degree.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.optimize

from modalink.vocabulary import FloatArray

__all__ = ["CLUSTER_GAP", "eigenvalue_slopes", "frequency_slopes"]

#: relative eigenvalue gap below which modes form a cluster: with certified relative residuals
#: of about 1e-9 the computed vectors of two modes closer than 1e-6 may be mixed by an angle of
#: 1e-3, which would spoil their individual slopes; well-separated modes (the diagonal terms)
#: are exact to the residual over the gap
CLUSTER_GAP = 1e-6


def eigenvalue_slopes(eigenvalues: FloatArray, shapes: FloatArray, dK: Any, dM: Any) -> FloatArray:
    """dλ/dθ of M-normalised modes (module docstring; clusters by :data:`CLUSTER_GAP`).

    Parameters
    ----------
    eigenvalues
        ``λ``, ascending, shape ``(p,)``.
    shapes
        M-orthonormal mode shapes, shape ``(n, p)``.
    dK, dM
        ``dK/dθ`` and ``dM/dθ``, ``(n, n)`` (sparse or dense, symmetric).

    Returns
    -------
    numpy.ndarray
        ``dλ/dθ`` per mode, shape ``(p,)``, per radian of crank angle.
    """
    lam = np.asarray(eigenvalues, dtype=float)
    phi = np.asarray(shapes, dtype=float)
    kp = phi.T @ np.asarray(dK @ phi)
    mp = phi.T @ np.asarray(dM @ phi)
    kp = 0.5 * (kp + kp.T)
    mp = 0.5 * (mp + mp.T)
    d = kp - 0.5 * (lam[:, None] * mp + mp * lam[None, :])
    out = np.diag(d).copy()
    p = lam.size
    start = 0
    while start < p:
        stop = start + 1
        while stop < p and lam[stop] - lam[stop - 1] <= CLUSTER_GAP * abs(lam[stop]):
            stop += 1
        if stop - start > 1:
            block = d[start:stop, start:stop]
            mu, q = np.linalg.eigh(block)
            rows, cols = scipy.optimize.linear_sum_assignment(-(q**2))
            out[start + rows] = mu[cols]
        start = stop
    return out


def frequency_slopes(eigenvalues: FloatArray, shapes: FloatArray, dK: Any, dM: Any) -> FloatArray:
    """df/dθ in Hz per degree of crank angle (``nan`` for a zero frequency).

    Parameters
    ----------
    eigenvalues, shapes, dK, dM
        As :func:`eigenvalue_slopes`.

    Returns
    -------
    numpy.ndarray
        Shape ``(p,)``.
    """
    dlam = eigenvalue_slopes(eigenvalues, shapes, dK, dM)
    f = np.sqrt(np.maximum(np.asarray(eigenvalues, dtype=float), 0.0)) / (2.0 * math.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        per_rad = np.where(f > 0.0, dlam / (8.0 * math.pi**2 * f), np.nan)
    out: FloatArray = per_rad * (math.pi / 180.0)
    return out
