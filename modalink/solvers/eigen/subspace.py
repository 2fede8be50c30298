"""Subspace iteration of Bathe and Wilson, with one factorization reused every iteration.

Bathe, *Finite Element Procedures*, 2nd ed. (2014), §11.6 "The subspace iteration method":

1. ``q = min(2p, p + 8)`` iteration vectors (capped by the finite spectrum size); Bathe's
   starting vectors: the first is ``diag(M)``, then unit vectors at the DOFs with the
   smallest ``k_ii / m_ii`` and a random vector (from ``rng``); a warm-start basis (e.g.
   the modes at the previous crank position) takes the first columns.
2. Per iteration ``k``: solve ``(K - sigma M) Xbar = M X_k`` with the factorization computed
   once, and solve the projected pair ``(Kq, Mq) = (Xbar^T K Xbar, Xbar^T M Xbar)``;
   ``X_{k+1} = Xbar Q``. As in Bathe's algorithm, ``Kq`` is formed as ``Xbar^T (M X_k)``
   (``+ sigma Mq``): no product with ``K``, whose products lose digits to cancellation on
   fine meshes, and one sparse product fewer. The Ritz pairs come from a ``q x q``
   diagonalization of ``Mq`` (columns scaled to unit M-norm); only when ``Xbar`` has lost
   rank (a start vector in the null space of a singular ``M``, or directions merging when
   the wanted spectrum is very wide) is it M-orthonormalized in ``n`` dimensions and
   refilled with ``(K - sigma M)^{-1} M r`` for random ``r``.
3. Converged when the relative change of a wanted Ritz value is below ``tolerance``
   (Bathe's criterion) *and* its relative residual is below ``residual_tolerance`` (default
   1e-9, a tenth of the certificate's threshold; an eigenvalue converges quadratically faster
   than its vector, so Bathe's criterion alone leaves residuals near ``sqrt(tolerance)``).
   The residuals come from the same identity, ``K X = (M X_k + sigma M Xbar) Q``. Converged
   pairs are **locked**: removed from the iteration (the active block is kept M-orthogonal to
   them), so later iterations solve fewer columns: on the paper linkage at 1e5 DOFs and 50
   modes, 450 column solves in 15 iterations instead of 58 x 15 = 870. If the residuals
   stagnate above the tolerance (rounding limit of ill-conditioned models) the iteration
   stops and the certificate decides.

With ``sigma = 0`` (no shift) the lowest modes are found; with a negative shift also the
rigid-body modes; with a positive shift the modes nearest it (an interior window: then the
Rayleigh-Ritz step is done on ``T = (K - sigma M)^{-1} M`` in the M-inner product, whose
wanted eigenvalues ``1 / (lambda - sigma)`` are extreme, instead of on ``K``, where mixtures
of modes on both sides of ``sigma`` give spurious Ritz values near it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from modalink.exceptions import ConvergenceError, InputError
from modalink.solvers.eigen._linalg import factorize, m_orthonormalize, shifted
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution
from modalink.solvers.eigen.certificate import relative_residuals, residuals_from_products

__all__ = ["DEFAULT_MAX_ITERATIONS", "OPTIONS", "iteration_vectors"]

#: Accepted ``backend_options`` keys.
OPTIONS: frozenset[str] = frozenset({"vectors", "residual_tolerance"})
#: Iteration limit when ``max_iterations`` is None.
DEFAULT_MAX_ITERATIONS = 500
_DEFAULT_RESIDUAL_TOLERANCE = 1e-9
#: Residuals that have not halved in this many iterations count as stagnant (the rounding
#: limit). 5 was too few: on the 14 x 14 grid Laplacian (double eigenvalues, 12 modes) slow but
#: steady convergence was cut off at residuals of 4.6e-9 and 9.3e-9 (Sandybridge kernel, seeds
#: 1 and 3), just under the certificate's 1e-8; with 10 it reaches the 1e-9 target one
#: iteration later.
_STAGNATION_ITERATIONS = 10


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


def _rayleigh_ritz(
    Z: FloatArray, MZ: FloatArray, KZ: FloatArray, *, drop: float = 1e-12
) -> tuple[FloatArray, FloatArray]:
    """Ritz pairs of ``(K, M)`` on ``span(Z)``: ascending ``rho``, ``Q`` with ``(ZQ)^T M ZQ = I``.

    Bathe's projected pair ``(Z^T K Z, Z^T M Z)`` is solved directly (no orthonormalization
    of ``Z`` in ``n`` dimensions): the columns are scaled to unit M-norm and ``Z^T M Z`` is
    diagonalized; directions with a Gram eigenvalue below ``drop`` (linear dependence, or no
    mass: a start vector in the null space of a singular ``M``) are left out, so ``Q`` may have
    fewer columns than ``Z``. All of it is ``q x q`` work.
    """
    d = np.einsum("ij,ij->j", Z, MZ)
    ok = d > drop * max(float(d.max(initial=0.0)), np.finfo(float).tiny)
    s = np.zeros_like(d)
    s[ok] = 1.0 / np.sqrt(d[ok])
    S = np.outer(s, s)
    Mq = (Z.T @ MZ) * S
    Kq = (Z.T @ KZ) * S
    g, U = np.linalg.eigh(0.5 * (Mq + Mq.T))
    keep = g > drop * max(float(g[-1]), np.finfo(float).tiny)
    B = U[:, keep] / np.sqrt(g[keep])
    C = B.T @ Kq @ B
    rho, W = np.linalg.eigh(0.5 * (C + C.T))
    return rho, (B @ W) * s[:, None]


def _window(
    K: Any,
    M: Any,
    count: int,
    q: int,
    X: FloatArray,
    solve: Callable[[FloatArray], FloatArray],
    refill: Callable[[FloatArray, int], FloatArray],
    tolerance: float,
    sigma: float,
    k_norm: float,
    limit: int,
    info: ProblemInfo,
    res_tol: float,
) -> RawSolution:
    """Subspace iteration for an interior window (positive shift); see the module notes.

    The Rayleigh-Ritz step is done on ``T = (K - sigma M)^{-1} M`` in the M-inner product,
    whose wanted eigenvalues ``nu = 1/(lambda - sigma)`` are its extreme ones (a K-projection
    would give spurious Ritz values between the two sides of sigma).
    """
    X = refill(m_orthonormalize(solve(M @ X), M), q)
    lam_prev: FloatArray | None = None
    best_res = np.inf
    stagnant = 0
    lam = np.zeros(count)
    V = X[:, :count]
    for it in range(1, limit + 1):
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
        if lam_prev is not None:
            step = np.abs(lam_sorted - lam_prev)
            scale = np.maximum(np.abs(lam_sorted), np.abs(lam_sorted - sigma))
            if np.all((step <= tolerance * scale) | (step <= 1e-2 * info.zero_tolerance)):
                res = float(np.max(relative_residuals(K, M, lam, V, k_norm=k_norm)))
                converged = res <= res_tol
                if not converged and res < 0.5 * best_res:
                    best_res, stagnant = res, 0
                elif not converged:
                    stagnant += 1
                    converged = stagnant >= _STAGNATION_ITERATIONS
                if converged:
                    return RawSolution(lam.copy(), V.copy(), it, f"q={q}", sigma)
        lam_prev = lam_sorted
    raise ConvergenceError(
        f"subspace iteration did not converge in {limit} iterations (q = {q}, count = "
        f"{count}, tolerance = {tolerance:g}); raise max_iterations or the number of "
        "iteration vectors (backend_options={'vectors': ...})",
        partial=RawSolution(lam.copy(), V.copy(), limit, f"q={q}", sigma),
    )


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

    def refill(Z: FloatArray, want: int, against: FloatArray | None = None) -> FloatArray:
        """Complete the M-orthonormal Z to ``want`` columns with random directions.

        ``against`` (M-orthonormal, optional): the new directions are also M-orthogonal to it.
        """
        for _ in range(5):
            missing = want - Z.shape[1]
            if missing <= 0:
                break
            R = solve(M @ rng.standard_normal((n, missing)))
            for _ in range(2):
                if against is not None and against.shape[1]:
                    R = R - against @ (against.T @ (M @ R))
                R = R - Z @ (Z.T @ (M @ R))
            Z = np.column_stack([Z, m_orthonormalize(R, M)])
            Z = m_orthonormalize(Z, M)
        return Z

    k_norm = float(abs(K).sum(axis=0).max())
    X = _start_vectors(K, M, q, start, rng, info)
    if shift is not None and shift > 0.0:
        return _window(
            K, M, count, q, X, solve, refill, tolerance, shift, k_norm, limit, info, res_tol
        )
    # Locked (converged) pairs: columns [:nl] of `locked`, taken out of the iteration; the
    # active block is kept M-orthogonal to them (so each iteration solves fewer columns).
    locked = np.empty((n, count))
    locked_m = np.empty((n, count))  # M @ locked
    locked_lam = np.empty(count)
    nl = 0
    MX = M @ X
    lam_prev: FloatArray | None = None
    best_res = np.inf
    stagnant = 0
    lam = np.zeros(0)
    X_act = X[:, :0]

    def result(iterations: int) -> RawSolution:
        need = min(count - nl, lam.size)
        return RawSolution(
            np.concatenate([locked_lam[:nl], lam[:need]]),
            np.column_stack([locked[:, :nl], X_act[:, :need]]),
            iterations,
            f"q={q}",
            shift,
            lu.solve,
        )

    for it in range(1, limit + 1):
        need = count - nl
        # Bathe: Xbar = (K - sigma M)^{-1} M X, Ritz pairs of (Xbar^T K Xbar, Xbar^T M Xbar)
        Z = solve(MX)
        KZ = MX  # (K - sigma M) Z = M X: Bathe's projection needs no product with K
        if nl:
            # one classical Gram-Schmidt pass suffices: the locked vectors are converged
            # eigenvectors, so Z has only small components along them; K locked = M locked
            # diag(lam) up to their residual, which keeps K Z = M X - M locked lam C
            Cl = locked_m[:, :nl].T @ Z
            Z -= locked[:, :nl] @ Cl
            KZ = MX - locked_m[:, :nl] @ ((locked_lam[:nl] - sigma)[:, None] * Cl)
        MZ = M @ Z
        if sigma != 0.0:
            KZ = KZ + sigma * MZ
        # Z^T K Z from Z^T M X: no cancellation (on fine meshes K z loses most of its digits
        # to rounding, which would spoil the Ritz values; Bathe, FEP §11.6)
        lam, Qv = _rayleigh_ritz(Z, MZ, KZ)
        if lam.size < Z.shape[1]:
            # rank-deficient block (a start vector in the null space of a singular M, or
            # directions merging when the wanted spectrum is very wide): M-orthonormalize in
            # n dimensions, refill with (K - sigma M)^{-1} M r for random r, project with K
            Z = refill(m_orthonormalize(Z, M), q - nl, against=locked[:, :nl])
            MZ = M @ Z
            KZ = K @ Z
            lam, Qv = _rayleigh_ritz(Z, MZ, KZ)
        X_act = Z @ Qv
        MX = MZ @ Qv
        if lam.size < q - nl:
            # still short after the refill (rare): fresh random directions, M-orthogonal to
            # the block and to the locked vectors
            R = rng.standard_normal((n, q - nl - lam.size))
            for _ in range(2):
                R -= X_act @ (MX.T @ R)
                if nl:
                    R -= locked[:, :nl] @ (locked_m[:, :nl].T @ R)
            X_act = np.column_stack([X_act, R])
            MX = np.column_stack([MX, M @ R])
        if lam.size < need:
            lam_prev = None  # too few Ritz values for the convergence test
            continue
        if lam_prev is not None:
            step = np.abs(lam[:need] - lam_prev[:need])
            scale = np.maximum(np.abs(lam[:need]), np.abs(lam[:need] - sigma))
            # Bathe's relative criterion; a zero (rigid-body) eigenvalue has only rounding
            # noise, so changes below 1e-2 of the zero tolerance count as converged too
            settled = (step <= tolerance * scale) | (step <= 1e-2 * info.zero_tolerance)
            run = need if settled.all() else int(np.argmin(settled))  # leading settled run
            res = residuals_from_products(
                KZ @ Qv[:, :run], MX[:, :run], lam[:run], X_act[:, :run], k_norm=k_norm
            )
            done = res <= res_tol
            if run == need and not done.all():
                # residuals stagnating above the tolerance (the rounding limit of an
                # ill-conditioned model): stop after a few iterations; the certificate decides
                worst = float(np.max(res))
                if worst < 0.5 * best_res:
                    best_res, stagnant = worst, 0
                else:
                    stagnant += 1
                    if stagnant >= _STAGNATION_ITERATIONS:
                        done[:] = True
            lock = run if done.all() else int(np.argmin(done))
            if lock == need:
                return result(it)
            if lock:
                locked[:, nl : nl + lock] = X_act[:, :lock]
                locked_m[:, nl : nl + lock] = MX[:, :lock]
                locked_lam[nl : nl + lock] = lam[:lock]
                nl += lock
                X_act, MX, lam = X_act[:, lock:], MX[:, lock:], lam[lock:]
        lam_prev = lam
    raise ConvergenceError(
        f"subspace iteration did not converge in {limit} iterations (q = {q}, count = "
        f"{count}, tolerance = {tolerance:g}); raise max_iterations or the number of "
        "iteration vectors (backend_options={'vectors': ...})",
        partial=result(limit),
    )
