"""Highest natural frequency of a model, for the stability limits of explicit integrators.

The critical step of a conditionally stable integrator is ``Omega_cr / omega_max``, with
``omega_max`` the highest circular frequency of the pencil ``(K, M)``. When ``M`` is
singular (massless DOFs: rows of ``M`` entirely zero) the pencil has infinite
eigenvalues; those belong to the algebraic (quasi-static) equations of the massless
DOFs, which an implicit integrator satisfies at every step and which do not limit its
step. The relevant ``omega_max`` is then the highest frequency of the *condensed*
problem over the massive DOFs ``m`` (massless DOFs ``z`` eliminated statically)::

    K~ = K_mm - K_mz K_zz^-1 K_zm,      K~ x = omega^2 M_mm x.

Small models use dense :func:`scipy.linalg.eigh` (exact). Large ones use the Lanczos
method on ``M_mm^-1 K~`` in the ``M_mm`` inner product (``K~`` applied as an operator with
``K_zz`` factored once; ``M_mm`` inverted by division when diagonal, else factored once).
ARPACK (``eigsh``) is not used there: its residual-based stopping test needs thousands
of restarts when the top of the spectrum is densely clustered, as it is in large FE
models, while the top Ritz value itself converges fast. The Lanczos iteration stops on
an error estimate of that Ritz value and returns it plus the estimate (an estimate on
the safe side for a stability limit, relative accuracy ``rtol``). Where this matters
(``Delta t`` within ``rtol`` of the limit) pass a known ``omega_max`` to
:class:`~modalink.solvers.time.LinearSystem`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray

from modalink.exceptions import ConvergenceError, InputError, SingularSystemError
from modalink.solvers.time._linalg import (
    Factorized,
    as_positive_float,
    as_sparse_matrix,
    massless_rows,
)

__all__ = ["highest_frequency"]


def highest_frequency(
    K: object,
    M: object,
    *,
    dense_limit: int = 400,
    rtol: float = 1e-6,
    max_iter: int = 5000,
) -> float:
    """Highest circular frequency ``omega_max`` [rad/s] of ``K x = omega^2 M x``.

    Massless DOFs (rows of ``M`` entirely zero) are condensed out statically (module
    docstring), so the result is the highest *finite* frequency.

    Parameters
    ----------
    K, M
        Symmetric stiffness and mass matrices (sparse or dense), ``K`` positive
        semi-definite, ``M`` positive definite on the massive DOFs.
    dense_limit
        Up to this many massive DOFs the dense symmetric eigensolver is used (exact);
        above it the Lanczos iteration (module docstring).
    rtol
        Relative accuracy of ``lambda_max = omega_max^2`` sought by Lanczos.
    max_iter
        Maximum number of Lanczos steps.

    Returns
    -------
    float
        ``omega_max = sqrt(max(lambda_max, 0))``.

    Raises
    ------
    InputError
        Mismatched shapes or an all-zero ``M``.
    SingularSystemError
        ``K_zz`` singular (a massless DOF without stiffness) or ``M_mm`` not positive
        definite.
    ConvergenceError
        If Lanczos has not reached even ``1e-3`` relative accuracy in ``max_iter`` steps.
    """
    rtol = as_positive_float(rtol, "rtol")
    for name, value in (("dense_limit", dense_limit), ("max_iter", max_iter)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(f"{name} must be an integer >= 0, got {value!r}")
    Kc = as_sparse_matrix(K, "K")
    Mc = as_sparse_matrix(M, "M")
    if Kc.shape != Mc.shape:
        raise InputError(f"K {Kc.shape} and M {Mc.shape} must have the same shape")
    n = Kc.shape[0]
    z = massless_rows(Mc)
    mask = np.ones(n, dtype=bool)
    mask[z] = False
    m = np.flatnonzero(mask)
    if m.size == 0:
        raise InputError("M is entirely zero: no DOF has mass")
    Kmm = sp.csr_array(Kc[m][:, m])
    Mmm = sp.csr_array(Mc[m][:, m])
    kzz: Factorized | None = None
    Kzm = Kmz = None
    if z.size:
        kzz = Factorized(
            sp.csr_array(Kc[z][:, z]),
            "K restricted to the massless DOFs (a massless DOF without stiffness?)",
        )
        Kzm = sp.csr_array(Kc[z][:, m])
        Kmz = sp.csr_array(Kc[m][:, z])

    if m.size <= dense_limit:
        Kt = Kmm.toarray()
        if kzz is not None and Kzm is not None and Kmz is not None:
            Kt = Kt - Kmz @ kzz.solve(Kzm.toarray())
        Kt = 0.5 * (Kt + Kt.T)
        try:
            lam = sla.eigh(
                Kt, Mmm.toarray(), eigvals_only=True, subset_by_index=[m.size - 1, m.size - 1]
            )
        except np.linalg.LinAlgError as exc:
            raise SingularSystemError(
                f"M restricted to the massive DOFs is not positive definite ({exc})"
            ) from exc
        return math.sqrt(max(float(lam[-1]), 0.0))

    minv: Callable[[NDArray[np.float64]], NDArray[np.float64]]
    if _is_diagonal(Mmm):
        mdiag = Mmm.diagonal()
        if np.any(mdiag <= 0.0):
            raise SingularSystemError(
                "M restricted to the massive DOFs is not positive definite "
                f"(diagonal entry {float(mdiag.min())!r})"
            )

        def minv_diag(x: NDArray[np.float64]) -> NDArray[np.float64]:
            out: NDArray[np.float64] = x / mdiag
            return out

        minv = minv_diag

    else:
        mfac = Factorized(Mmm, "M restricted to the massive DOFs")
        minv = mfac.solve

    def kt_matvec(x: NDArray[np.float64]) -> NDArray[np.float64]:
        y = Kmm @ x
        if kzz is not None and Kzm is not None and Kmz is not None:
            y = y - Kmz @ kzz.solve(Kzm @ x)
        out: NDArray[np.float64] = np.asarray(y)
        return out

    def m_matvec(x: NDArray[np.float64]) -> NDArray[np.float64]:
        out: NDArray[np.float64] = np.asarray(Mmm @ x)
        return out

    lam = _lanczos_largest(kt_matvec, minv, m_matvec, m.size, rtol=rtol, max_iter=max_iter)
    return math.sqrt(max(lam, 0.0))


def _is_diagonal(mat: sp.csr_array) -> bool:
    coo = mat.tocoo()
    return bool(np.all(coo.row == coo.col))


def _lanczos_largest(
    apply_k: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    apply_minv: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    apply_m: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    n: int,
    *,
    rtol: float,
    max_iter: int,
) -> float:
    """Largest eigenvalue of ``K x = lambda M x`` by Lanczos on ``M^-1 K`` in the M-inner product.

    No reorthogonalisation: the largest Ritz value of the tridiagonal matrix converges
    to ``lambda_max`` from below regardless (loss of orthogonality only duplicates
    converged Ritz values; Paige 1976). Every 10 steps the top Ritz value ``theta_j`` is
    computed; with a dense top spectrum (no gap) ``theta_j ~ lambda_max - c/j^2``, so
    ``(theta_j - theta_{j/2}) / 3`` estimates the remaining error. The iteration stops
    when that estimate is below ``rtol theta_j`` and returns ``theta_j`` *plus* the
    estimate (the safe side for a stability limit).
    """
    rng = np.random.default_rng(20240611)
    q = rng.standard_normal(n)
    q = q / math.sqrt(float(q @ apply_m(q)))
    q_prev = np.zeros(n)
    beta = 0.0
    alphas: list[float] = []
    betas: list[float] = []
    history: dict[int, float] = {}
    theta = 0.0
    err = math.inf
    for j in range(1, max_iter + 1):
        kq = apply_k(q)
        alpha = float(q @ kq)
        r = apply_minv(kq) - alpha * q - beta * q_prev
        beta_next = math.sqrt(max(float(r @ apply_m(r)), 0.0))
        alphas.append(alpha)
        exhausted = beta_next <= 1e-13 * max(abs(alpha), 1e-300) or j == n
        if j % 10 == 0 or exhausted or j == max_iter:
            theta = float(
                sla.eigvalsh_tridiagonal(
                    np.array(alphas), np.array(betas), select="i", select_range=(j - 1, j - 1)
                )[0]
            )
            history[j] = theta
            if exhausted:
                return theta
            half = 10 * ((j // 2) // 10)
            if half >= 10 and half in history:
                err = max(theta - history[half], 0.0) / 3.0
                if err <= rtol * abs(theta):
                    return theta + err
        betas.append(beta_next)
        q_prev, q = q, r / beta_next
        beta = beta_next
    if err <= 1e-3 * abs(theta):
        return theta + err
    raise ConvergenceError(
        f"Lanczos did not converge to the highest eigenvalue in {max_iter} steps "
        f"(estimate {theta!r}, estimated error {err!r}); pass omega_max explicitly",
        partial=theta,
    )
