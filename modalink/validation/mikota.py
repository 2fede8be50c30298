"""The Mikota pair: a spring-mass chain whose eigenvalues are exactly 1, 4, 9, ..., n**2.

``K`` is tridiagonal with ``K[i, i] = 2 n - 2 i - 1`` and ``K[i, i + 1] = K[i + 1, i] =
-(n - i - 1)`` (0-based ``i``), ``M = diag(1, 1/2, ..., 1/n)``; the generalized eigenvalues
of ``K x = lambda M x`` are ``lambda_k = k**2``, ``k = 1..n``, so the natural angular
frequencies are the integers 1..n.

References
----------
J. Mikota, "Frequency tuning of chain structure multibody oscillators to place the
natural frequencies at omega_1 and N-1 integer multiples omega_2, ..., omega_N",
Z. Angew. Math. Mech. 81 (2001), S2, S201-S202.
P. C. Mueller and M. Guergoeze, "Natural frequencies of a multi-degree-of-freedom
vibration system", Proc. Appl. Math. Mech. 6 (2006) 319-320.
The same definition as ``scipy.sparse.linalg._special_sparse_arrays.MikotaPair``
(scipy >= 1.12), used by A. Knyazev's LOBPCG tests; written here independently.
"""

from __future__ import annotations

import numbers

import numpy as np
import scipy.sparse as sp

from modalink.exceptions import InputError

__all__ = ["mikota_eigenvalues", "mikota_pair"]


def _check_n(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or int(n) < 1:
        raise InputError(f"Mikota pair size must be a positive integer, got {n!r}")
    return int(n)


def mikota_pair(n: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Stiffness and mass matrices of the Mikota pair of size ``n``.

    Parameters
    ----------
    n
        Number of masses (DOFs), ``n >= 1``.

    Returns
    -------
    K, M
        ``(n, n)`` CSR matrices (float64); ``K`` symmetric positive definite tridiagonal,
        ``M`` diagonal.

    Raises
    ------
    InputError
        If ``n`` is not a positive integer.
    """
    n = _check_n(n)
    i = np.arange(n, dtype=float)
    main = 2.0 * n - 2.0 * i - 1.0
    off = -(n - 1.0 - i[:-1])
    K = sp.diags([off, main, off], [-1, 0, 1], shape=(n, n), format="csr", dtype=float)
    M = sp.diags([1.0 / (i + 1.0)], [0], shape=(n, n), format="csr", dtype=float)
    return sp.csr_matrix(K), sp.csr_matrix(M)


def mikota_eigenvalues(n: int) -> np.ndarray:
    """Exact eigenvalues ``1, 4, 9, ..., n**2`` of the Mikota pair of size ``n``.

    Parameters
    ----------
    n
        Size of the pair.

    Returns
    -------
    numpy.ndarray
        Ascending eigenvalues (float64), shape ``(n,)``.
    """
    n = _check_n(n)
    return np.arange(1, n + 1, dtype=float) ** 2
