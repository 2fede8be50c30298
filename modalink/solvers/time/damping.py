"""Damping matrices: Rayleigh (proportional) and classical modal damping.

* :func:`rayleigh`: ``C = alpha M + beta K``, modal damping ratios
  ``xi(omega) = alpha/(2 omega) + beta omega/2`` (Chopra, *Dynamics of Structures*,
  §11.4; Bathe, *Finite Element Procedures*, §9.3);
* :func:`rayleigh_from_ratios`: ``(alpha, beta)`` matching two given ratios;
* :func:`modal_damping_matrix`: the full ``C = M Phi diag(2 xi omega) Phi^T M`` of classical
  modal damping (Chopra §11.4), for ``Phi`` M-orthonormal. With ``Phi`` all the modes,
  ``Phi^T C Phi = diag(2 xi omega)`` exactly, so a direct integration with this ``C``
  solves the same equations as a modal superposition with ratios ``xi``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from modalink.exceptions import InputError
from modalink.solvers.time._linalg import as_finite_float, as_positive_float, as_sparse_matrix

__all__ = ["modal_damping_matrix", "rayleigh", "rayleigh_from_ratios"]


def rayleigh(M: object, K: object, alpha: float, beta: float) -> sp.csr_array:
    """Rayleigh damping ``C = alpha M + beta K``.

    Parameters
    ----------
    M, K
        Symmetric mass and stiffness matrices (sparse or dense) of the same shape.
    alpha
        Mass-proportional coefficient [1/s], >= 0.
    beta
        Stiffness-proportional coefficient [s], >= 0.

    Returns
    -------
    scipy.sparse.csr_array
        ``C``.

    Raises
    ------
    InputError
        Negative or non-finite coefficients (a negative one makes ``C`` indefinite),
        mismatched shapes.
    """
    a = as_finite_float(alpha, "alpha")
    b = as_finite_float(beta, "beta")
    if a < 0.0 or b < 0.0:
        raise InputError(
            f"Rayleigh coefficients must be >= 0 (else C is not dissipative), "
            f"got alpha = {alpha!r}, beta = {beta!r}"
        )
    Mc = as_sparse_matrix(M, "M")
    Kc = as_sparse_matrix(K, "K")
    if Mc.shape != Kc.shape:
        raise InputError(f"M {Mc.shape} and K {Kc.shape} must have the same shape")
    return sp.csr_array(a * Mc + b * Kc)


def rayleigh_from_ratios(
    omega_i: float, omega_j: float, xi_i: float, xi_j: float
) -> tuple[float, float]:
    """Rayleigh coefficients giving ratio ``xi_i`` at ``omega_i`` and ``xi_j`` at ``omega_j``.

    Solves ``xi = alpha/(2 omega) + beta omega/2`` at both frequencies (Chopra §11.4)::

        alpha = 2 omega_i omega_j (xi_i omega_j - xi_j omega_i) / (omega_j^2 - omega_i^2)
        beta  = 2 (xi_j omega_j - xi_i omega_i) / (omega_j^2 - omega_i^2)

    Parameters
    ----------
    omega_i, omega_j
        Two distinct circular frequencies [rad/s], > 0.
    xi_i, xi_j
        Damping ratios at those frequencies, >= 0.

    Returns
    -------
    tuple of float
        ``(alpha, beta)``. One of them can be negative for unusual ratio pairs (e.g.
        ``xi_j/xi_i > omega_j/omega_i``); :func:`rayleigh` then refuses it.

    Raises
    ------
    InputError
        Non-positive, equal or non-finite frequencies, negative ratios.
    """
    wi = as_positive_float(omega_i, "omega_i")
    wj = as_positive_float(omega_j, "omega_j")
    zi = as_finite_float(xi_i, "xi_i")
    zj = as_finite_float(xi_j, "xi_j")
    if zi < 0.0 or zj < 0.0:
        raise InputError(f"damping ratios must be >= 0, got xi_i = {xi_i!r}, xi_j = {xi_j!r}")
    den = wj * wj - wi * wi
    if abs(den) <= 1e-12 * max(wi, wj) ** 2:
        raise InputError(
            f"omega_i and omega_j must be distinct, got omega_i = {omega_i!r}, "
            f"omega_j = {omega_j!r}"
        )
    alpha = 2.0 * wi * wj * (zi * wj - zj * wi) / den
    beta = 2.0 * (zj * wj - zi * wi) / den
    return alpha, beta


def modal_damping_matrix(
    M: object, mode_shapes: ArrayLike, omegas: ArrayLike, xi: ArrayLike
) -> sp.csr_array:
    """Full damping matrix of classical modal damping, ``C = M Phi diag(2 xi omega) Phi^T M``.

    Parameters
    ----------
    M
        Mass matrix, shape ``(n, n)``.
    mode_shapes
        ``Phi``, M-orthonormal mode shapes, shape ``(n, k)``.
    omegas
        Circular frequencies [rad/s], shape ``(k,)``, >= 0.
    xi
        Damping ratio per mode, shape ``(k,)`` or a scalar, >= 0.

    Returns
    -------
    scipy.sparse.csr_array
        ``C`` (in general a *dense* matrix stored in CSR: ``n^2`` memory; meant for small
        and medium models and for cross-checking modal superposition).

    Notes
    -----
    ``Phi^T C Phi = diag(2 xi omega)`` when ``Phi^T M Phi = I``; the modes not in ``Phi``
    are undamped. With all the modes this is the exact equivalent of modal damping.

    Raises
    ------
    InputError
        Mismatched shapes, negative or non-finite values.
    """
    Mc = as_sparse_matrix(M, "M")
    phi = np.array(mode_shapes, dtype=float, ndmin=2)
    n = Mc.shape[0]
    if phi.ndim != 2 or phi.shape[0] != n:
        raise InputError(f"mode_shapes must have shape ({n}, k), got {phi.shape}")
    k = phi.shape[1]
    w = np.array(omegas, dtype=float).reshape(-1)
    z = (
        np.broadcast_to(np.asarray(xi, dtype=float), (k,))
        if np.ndim(xi) == 0
        else np.array(xi, dtype=float).reshape(-1)
    )
    if w.shape != (k,) or z.shape != (k,):
        raise InputError(f"omegas and xi must have shape ({k},), got {w.shape} and {z.shape}")
    for name, arr in (("mode_shapes", phi), ("omegas", w), ("xi", z)):
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite")
    if np.any(w < 0.0) or np.any(z < 0.0):
        raise InputError(f"omegas and xi must be >= 0, got omegas = {w!r}, xi = {z!r}")
    B = np.asarray(Mc @ phi)
    C = (B * (2.0 * z * w)) @ B.T
    C = 0.5 * (C + C.T)
    return sp.csr_array(C)
