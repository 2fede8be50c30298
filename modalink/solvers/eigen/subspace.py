"""Subspace iteration of Bathe and Wilson, with one factorization reused every iteration.

Bathe, *Finite Element Procedures*, 2nd ed. (2014), §11.6 "The subspace iteration method":

1. ``q = min(2p, p + 8)`` iteration vectors (capped by the finite spectrum size); Bathe's
   starting vectors: the first is ``diag(M)``, then unit vectors at the DOFs with the
   smallest ``k_ii / m_ii`` and a random vector (from ``rng``); a warm-start basis (e.g.
   the modes at the previous crank position) takes the first columns.
2. Per iteration ``k``: solve ``(K - sigma M) Xbar = M X_k`` with the factorization computed
   once; M-orthonormalize ``Xbar`` (dropping directions of negligible M-norm, which appear
   when a start vector lies in the null space of a singular ``M``, and refilling with
   ``(K - sigma M)^{-1} M r`` for random ``r``); solve the projected pair
   ``(Kq, Mq) = (Xbar^T K Xbar, Xbar^T M Xbar)`` with ``scipy.linalg.eigh``;
   ``X_{k+1} = Xbar Q``.
3. Converged when the relative change of all ``p`` wanted Ritz values is below
   ``tolerance`` (Bathe's criterion) *and* their relative residuals are below
   ``residual_tolerance`` (default 1e-9, a tenth of the certificate's threshold; an
   eigenvalue converges quadratically faster than its vector, so Bathe's criterion alone
   leaves residuals near ``sqrt(tolerance)``). If the residuals stagnate above it (rounding
   limit of ill-conditioned models) the iteration stops and the certificate decides.

With ``sigma = 0`` (no shift) the lowest modes are found; with a negative shift also the
rigid-body modes; with a positive shift the modes nearest it (an interior window: then the
Rayleigh-Ritz step is done on ``T = (K - sigma M)^{-1} M`` in the M-inner product, whose
wanted eigenvalues ``1 / (lambda - sigma)`` are extreme, instead of on ``K``, where mixtures
of modes on both sides of ``sigma`` give spurious Ritz values near it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sla

from modalink.exceptions import ConvergenceError, InputError
from modalink.solvers.eigen._linalg import factorize, m_orthonormalize, shifted
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution
from modalink.solvers.eigen.certificate import relative_residuals

__all__ = ["DEFAULT_MAX_ITERATIONS", "OPTIONS", "iteration_vectors"]

#: Accepted ``backend_options`` keys.
OPTIONS: frozenset[str] = frozenset({"vectors", "residual_tolerance"})
#: Iteration limit when ``max_iterations`` is None.
DEFAULT_MAX_ITERATIONS = 500
_DEFAULT_RESIDUAL_TOLERANCE = 1e-9
_STAGNATION_ITERATIONS = 5


def iteration_vectors(count: int, finite_size: int) -> int:
    """Bathe's number of iteration vectors ``q = min(2p, p + 8)``, capped by the spectrum.

    Parameters
    ----------
    count
        Wanted modes ``p``.
    finite_size
        Size of the finite spectrum.

    Returns
    -------
    int
        ``q``.
    """
    return min(2 * count, count + 8, finite_size)


def _start_vectors(
    K: Any,
    M: Any,
    q: int,
    start: FloatArray | None,
    rng: np.random.Generator,
    info: ProblemInfo,
) -> FloatArray:
    """Bathe's starting vectors, after the warm-start columns."""
    n = info.n
    cols: list[FloatArray] = []
    if start is not None:
        cols.extend(start[:, j] for j in range(start.shape[1]))
    slots = q - len(cols)
    if slots <= 0:
        return np.column_stack(cols)
    m_diag = np.asarray(M.diagonal(), dtype=float)
    k_diag = np.asarray(K.diagonal(), dtype=float)
    if start is None or slots >= 2:
        cols.append(m_diag.copy())
        slots -= 1
    n_unit = max(slots - 1, 0)
    if n_unit:
        candidates = np.flatnonzero(m_diag > 0)
        ratio = k_diag[candidates] / m_diag[candidates]
        chosen = candidates[np.argsort(ratio, kind="stable")[:n_unit]]
        for i in chosen:
            e = np.zeros(n)
            e[i] = 1.0
            cols.append(e)
        slots -= chosen.size
    for _ in range(slots):
        cols.append(rng.standard_normal(n))
    return np.column_stack(cols)


def _solve(
    K: Any,
    M: Any,
    count: int,
    tolerance: float,
    shift: float | None,
    start: FloatArray | None,
    rng: np.random.Generator,
    *,
    info: ProblemInfo,
    max_iterations: int | None,
    options: dict[str, Any],
    deflate: FloatArray | None = None,
) -> RawSolution:
    """Bathe-Wilson subspace iteration; see the module notes.

    ``deflate`` (M-orthonormal ``(n, d)``): iterate in the M-orthogonal complement of these
    vectors (a repair pass of the interface when the Sturm check found missed modes).

    Raises
    ------
    ConvergenceError
        After ``max_iterations`` (default 500), with the current Ritz pairs as ``partial``
        (a :class:`RawSolution`; the interface turns it into a partial ``Modes``).
    SingularSystemError
        If ``K - sigma M`` is singular.
    """
    n = info.n
    nf = info.finite_size - (0 if deflate is None else deflate.shape[1])
    q_opt = options.get("vectors")
    if q_opt is None:
        q = iteration_vectors(count, nf)
    else:
        if isinstance(q_opt, bool) or not isinstance(q_opt, int | np.integer):
            raise InputError(f"backend_options['vectors'] must be an integer, got {q_opt!r}")
        q = int(q_opt)
        q = min(q, nf)
        if not count <= q:
            raise InputError(
                f"backend_options['vectors'] = {q_opt} must be between count = {count} and "
                f"the finite spectrum size {info.finite_size}"
            )
    res_tol = float(options.get("residual_tolerance", _DEFAULT_RESIDUAL_TOLERANCE))
    if not res_tol > 0.0:
        raise InputError(f"backend_options['residual_tolerance'] must be positive, got {res_tol!r}")
    if start is not None and start.shape[1] > q:
        raise InputError(
            f"start has {start.shape[1]} columns, more than the q = {q} iteration vectors "
            f"(count = {count})"
        )
    limit = DEFAULT_MAX_ITERATIONS if max_iterations is None else max_iterations
    sigma = 0.0 if shift is None else float(shift)
    lu = factorize(shifted(K, M, sigma), sigma=sigma, suggested_shift=info.suggested_shift)
    DtM = None if deflate is None else np.asarray(M @ deflate).T

    def solve(B: FloatArray) -> FloatArray:
        """``(K - sigma M)^{-1} B``, M-orthogonal to the deflation space."""
        Y = np.asarray(lu.solve(B))
        if deflate is not None and DtM is not None:
            for _ in range(2):
                Y = Y - deflate @ (DtM @ Y)
        return Y

    def refill(Z: FloatArray, want: int) -> FloatArray:
        """Complete the M-orthonormal Z to ``want`` columns with random directions."""
        for _ in range(5):
            missing = want - Z.shape[1]
            if missing <= 0:
                break
            R = solve(M @ rng.standard_normal((n, missing)))
            for _ in range(2):
                R = R - Z @ (Z.T @ (M @ R))
            Z = np.column_stack([Z, m_orthonormalize(R, M)])
            Z = m_orthonormalize(Z, M)
        return Z

    window = shift is not None and shift > 0.0
    k_norm = float(abs(K).sum(axis=0).max())
    X = _start_vectors(K, M, q, start, rng, info)
    if window:
        X = refill(m_orthonormalize(solve(M @ X), M), q)
    lam_prev: FloatArray | None = None
    best_res = np.inf
    stagnant = 0
    lam = np.zeros(count)
    V = X[:, :count]
    for it in range(1, limit + 1):
        if not window:
            # Bathe: Xbar = (K - sigma M)^{-1} M X, Ritz pairs of (Xbar^T K Xbar, Xbar^T M Xbar)
            Z = refill(m_orthonormalize(solve(M @ X), M), q)
            Kq = Z.T @ (K @ Z)
            Mq = Z.T @ (M @ Z)
            rho, Qv = sla.eigh(0.5 * (Kq + Kq.T), 0.5 * (Mq + Mq.T))
            X = Z @ Qv
            V = X[:, :count]
            lam = rho[:count]
        else:
            # interior window: Rayleigh-Ritz of T = (K - sigma M)^{-1} M in the M-inner
            # product, whose wanted eigenvalues nu = 1/(lambda - sigma) are its extreme ones
            # (a K-projection would give spurious Ritz values between the two sides of sigma)
            MX = M @ X
            W = solve(MX)
            Tq = MX.T @ W
            nu, Qv = np.linalg.eigh(0.5 * (Tq + Tq.T))
            order = np.argsort(-np.abs(nu), kind="stable")
            Qv = Qv[:, order]
            V = X @ Qv[:, :count]
            lam = np.einsum("ij,ij->j", V, K @ V) / np.einsum("ij,ij->j", V, M @ V)
            X = refill(m_orthonormalize(W @ Qv, M), q)
        lam_sorted = np.sort(lam)
        converged = False
        if lam_prev is not None:
            step = np.abs(lam_sorted - lam_prev)
            scale = np.maximum(np.abs(lam_sorted), np.abs(lam_sorted - sigma))
            # Bathe's relative criterion; a zero (rigid-body) eigenvalue has only rounding
            # noise, so changes below 1e-2 of the zero tolerance count as converged too
            if np.all((step <= tolerance * scale) | (step <= 1e-2 * info.zero_tolerance)):
                res = float(np.max(relative_residuals(K, M, lam, V, k_norm=k_norm)))
                if res <= res_tol:
                    converged = True
                elif res < 0.5 * best_res:
                    best_res = res
                    stagnant = 0
                else:
                    stagnant += 1
                    converged = stagnant >= _STAGNATION_ITERATIONS
        if converged:
            return RawSolution(lam.copy(), V.copy(), it, f"q={q}", shift)
        lam_prev = lam_sorted
    raise ConvergenceError(
        f"subspace iteration did not converge in {limit} iterations (q = {q}, count = "
        f"{count}, tolerance = {tolerance:g}); raise max_iterations or the number of "
        "iteration vectors (backend_options={'vectors': ...})",
        partial=RawSolution(lam.copy(), V.copy(), limit, f"q={q}", shift),
    )
