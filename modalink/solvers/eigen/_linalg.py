"""Sparse linear algebra shared by the eigen backends (private).

Factorizations of ``K - sigma M``, the inertia (Sturm count) of a symmetric matrix, and the
M-orthonormalization of a block of vectors.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from modalink.exceptions import SingularSystemError
from modalink.solvers.eigen._types import FloatArray

__all__ = [
    "DENSE_INERTIA_LIMIT",
    "Inertia",
    "factorize",
    "inertia_below",
    "m_orthonormalize",
    "shifted",
    "singular_k_advice",
]

#: Below this size the inertia is taken from a dense LDL^T directly; up to
#: ``DENSE_FALLBACK_LIMIT`` it is the fallback when the sparse pivots look unreliable.
DENSE_INERTIA_LIMIT = 64
DENSE_FALLBACK_LIMIT = 4000
#: ``K`` is numerically singular when its smallest/largest pivot ratio is below this. For
#: a symmetric positive definite ``K`` every pivot is >= its smallest eigenvalue, so the
#: ratio is >= 1 / cond(K): only a condition number > 1e15 (at the limit of double precision)
#: or a true null space (rigid-body modes, rounding-level pivot ~1e-16) trips it. Fine meshes
#: (cond ~ n^4) and stiff parts reach 1e13, so the bound sits just above rounding.
SINGULAR_PIVOT_RATIO = 1e-15


def shifted(K: Any, M: Any, sigma: float) -> sp.csc_matrix:
    """Return ``K - sigma M`` in CSC format (what SuperLU wants, no conversion warning)."""
    if sigma == 0.0:
        return sp.csc_matrix(K)
    return sp.csc_matrix(K - sigma * M)


def singular_k_advice(suggested_shift: float) -> str:
    """What to do about a singular ``K`` (shared by the backends' messages)."""
    return (
        "the structure has rigid-body modes or is a mechanism; to compute the rigid-body "
        f"modes pass a negative shift, e.g. shift={suggested_shift:.3e}, or add supports"
    )


def factorize(A: sp.csc_matrix, *, sigma: float, suggested_shift: float) -> Any:
    """Sparse LU factorization of the symmetric matrix ``A = K - sigma M`` for solves.

    SuperLU in symmetric mode (minimum degree on ``A^T + A``, preference for diagonal pivots
    with threshold 0.1, so still stable for indefinite ``A``).

    Parameters
    ----------
    A
        The matrix, CSC.
    sigma
        The shift it was formed with (for the message).
    suggested_shift
        A negative shift to suggest when ``A`` is singular.

    Returns
    -------
    scipy.sparse.linalg.SuperLU
        The factorization; ``.solve`` accepts ``(n,)`` and ``(n, k)`` right-hand sides.

    Raises
    ------
    SingularSystemError
        When SuperLU finds ``A`` exactly singular, or for ``sigma = 0`` when the pivot
        ratio is below ``SINGULAR_PIVOT_RATIO``.
    """
    k_singular = singular_k_advice(suggested_shift)
    try:
        lu = spla.splu(
            A,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.1,
            options={"SymmetricMode": True},
        )
    except RuntimeError as exc:
        if "singular" not in str(exc).lower():
            raise
        if sigma == 0.0:
            msg = f"K is singular (the factorization found a zero pivot): {k_singular}"
        else:
            msg = (
                f"K - sigma M is singular at shift sigma={sigma!r} (sigma is an eigenvalue); "
                "move the shift slightly"
            )
        raise SingularSystemError(msg) from exc
    if sigma == 0.0:
        d = np.abs(lu.U.diagonal())
        ratio = float(d.min() / d.max()) if d.size and d.max() > 0 else 0.0
        if ratio < SINGULAR_PIVOT_RATIO:
            raise SingularSystemError(
                f"K is numerically singular or too ill-conditioned for double precision "
                f"(smallest/largest pivot {ratio:.2e} < {SINGULAR_PIVOT_RATIO:g}): {k_singular}"
            )
    return lu


class Inertia(NamedTuple):
    """Number of negative eigenvalues of a symmetric matrix and how it was obtained.

    Attributes
    ----------
    negative
        Number of negative pivots of ``LDL^T`` (= negative eigenvalues, Sylvester).
    method
        ``"splu"`` (sparse, no pivoting), ``"ldl"`` (dense Bunch-Kaufman) or
        ``"unreliable"``.
    reliable
        False when the sparse pivots looked unreliable and no dense fallback was possible.
    """

    negative: int
    method: str
    reliable: bool


def _dense_inertia(A: FloatArray) -> int:
    """Negative eigenvalues of symmetric ``A`` from the D of ``scipy.linalg.ldl``."""
    _, d, _ = sla.ldl(A, lower=True)
    n = d.shape[0]
    negative = 0
    i = 0
    while i < n:
        if i + 1 < n and d[i + 1, i] != 0.0:
            negative += int(np.count_nonzero(np.linalg.eigvalsh(d[i : i + 2, i : i + 2]) < 0))
            i += 2
        else:
            negative += int(d[i, i] < 0)
            i += 1
    return negative


def _sparse_inertia(A: sp.csc_matrix) -> int | None:
    """Negative pivots of a symmetric LDL^T from SuperLU, or None if unreliable.

    ``splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0, SymmetricMode)`` factors
    ``P A P^T = L U`` with diagonal pivots only, so ``U = D L^T`` and the signs of
    ``diag(U)`` are the inertia of ``A`` (Sylvester's law). It is trusted only if the row
    and column permutations agree (no off-diagonal pivot was taken), all pivots are finite
    and nonzero, and a solve with the factors has a small backward error (no pivot growth).
    """
    try:
        lu = spla.splu(
            A,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError:
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    d = lu.U.diagonal()
    if not np.all(np.isfinite(d)) or np.any(d == 0.0):
        return None
    n = A.shape[0]
    b = np.cos(np.arange(n, dtype=float) * 0.7) + 1.5
    x = lu.solve(b)
    if not np.all(np.isfinite(x)):
        return None
    a_norm = float(abs(A).sum(axis=1).max())
    backward = float(np.abs(A @ x - b).max()) / (a_norm * float(np.abs(x).max()) + 1.0)
    if backward > 1e-10:
        return None
    return int(np.count_nonzero(d < 0))


def inertia_below(K: Any, M: Any, sigma: float) -> Inertia:
    """Number of negative eigenvalues of ``K - sigma M`` (the Sturm count at ``sigma``).

    For ``K`` positive semi-definite on the null space of ``M`` (true for the massless DOFs
    of a supported structure: the condensed block ``K_00`` is positive definite) this is
    the number of finite eigenvalues of the pencil below ``sigma``.

    Parameters
    ----------
    K, M
        The pencil, sparse.
    sigma
        The bound.

    Returns
    -------
    Inertia
        The count, the method, and whether it is reliable.
    """
    A = shifted(K, M, sigma)
    n = A.shape[0]
    if n <= DENSE_INERTIA_LIMIT:
        return Inertia(_dense_inertia(A.toarray()), "ldl", True)
    count = _sparse_inertia(A)
    if count is not None:
        return Inertia(count, "splu", True)
    if n <= DENSE_FALLBACK_LIMIT:
        return Inertia(_dense_inertia(A.toarray()), "ldl", True)
    return Inertia(-1, "unreliable", False)


def m_orthonormalize(X: FloatArray, M: Any, *, drop: float = 1e-12) -> FloatArray:
    """M-orthonormal basis of the columns of ``X`` (columns of negligible M-norm dropped).

    The columns are first scaled to unit M-norm (those with ``x^T M x <= drop * x^T x *
    max|m_ij|``, in or near the null space of ``M``, are dropped), so that very different
    column scales (e.g. after ``(K - sigma M)^{-1} M``) do not count as linear dependence.
    Then the Gram matrix ``G = X^T M X`` is diagonalized, directions with
    ``g < drop * max(g)`` (linear dependence) dropped, and a second Cholesky pass restores
    orthonormality to rounding.

    Parameters
    ----------
    X
        Vectors, shape ``(n, k)``.
    M
        Mass matrix (positive semi-definite).
    drop
        Relative threshold on the M-norms and on the Gram eigenvalues.

    Returns
    -------
    numpy.ndarray
        ``Z`` of shape ``(n, r)``, ``r <= k``, with ``Z^T M Z = I``.
    """
    if X.shape[1] == 0:
        return X
    MX = M @ X
    mnorm2 = np.einsum("ij,ij->j", X, MX)
    m_max = float(abs(M).max()) if sp.issparse(M) else float(np.abs(M).max())
    enorm2 = np.einsum("ij,ij->j", X, X)
    ok = mnorm2 > drop * enorm2 * m_max
    if not ok.any():
        return X[:, :0]
    scale = 1.0 / np.sqrt(mnorm2[ok])
    Xs = X[:, ok] * scale
    G = Xs.T @ (MX[:, ok] * scale)
    G = 0.5 * (G + G.T)
    g, V = np.linalg.eigh(G)
    keep = g > drop * float(g[-1])
    Z = Xs @ (V[:, keep] / np.sqrt(g[keep]))
    G2 = Z.T @ (M @ Z)
    G2 = 0.5 * (G2 + G2.T)
    try:
        L = np.linalg.cholesky(G2)
    except np.linalg.LinAlgError:
        return Z
    return np.asarray(sla.solve_triangular(L, Z.T, lower=True).T)
