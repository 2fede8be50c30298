"""ARPACK backend: implicitly restarted Lanczos in shift-and-invert mode (scipy ``eigsh``).

``eigsh(K, k=count, M=M, sigma=sigma, which="LM", mode="normal", OPinv=...)`` iterates with
``(K - sigma M)^{-1} M`` in the M-(semi-)inner product; ``OPinv`` is a ``LinearOperator``
over our own SuperLU factorization so scipy does not refactor. The eigenvalues nearest
``sigma`` are found; ``M`` may be singular (the infinite eigenvalues map to 0).

Default shift (``shift=None``): ``sigma = 0``, i.e. Lanczos on ``K^{-1} M``, which separates
the lowest modes best. A negative default of ``-1e-6 mean(k_ii) / mean(m_ii)`` was used
first: on refined models that lies far below the wanted eigenvalues (-8.5e9 against
lambda_10 = 4.2e6 on a 1e4-DOF linkage) and ARPACK needed ~25x more operator applications.
A singular ``K`` (rigid-body modes, a mechanism) is refused by the factorization with a
``SingularSystemError`` that suggests a negative ``shift`` (which then finds them as modes).

The start vector ``v0`` is drawn from ``rng`` (or is the sum of the ``start`` columns) and
purified, ``v0 <- (K - sigma M)^{-1} M v0``, so it has no component in the null space of
``M``; the returned vectors get one more such step (Nour-Omid, Parlett, Ericsson & Jensen,
"How to implement the spectral transformation", Math. Comp. 48 (1987) 663-673).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from modalink.exceptions import ConvergenceError, InputError
from modalink.solvers.eigen import dense
from modalink.solvers.eigen._linalg import factorize, shifted
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution

__all__ = ["OPTIONS"]

#: Accepted ``backend_options`` keys.
OPTIONS: frozenset[str] = frozenset({"ncv"})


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
    """ARPACK shift-and-invert Lanczos; see the module notes.

    When ``count`` is too close to the finite spectrum size for a Lanczos basis
    (``count >= finite_size - 1``) the dense backend is used instead (detail
    ``"dense-fallback"``).

    ``iterations`` counts the applications of ``(K - sigma M)^{-1}`` (Lanczos steps).
    ``deflate`` (M-orthonormal ``(n, d)``): Lanczos on ``P (K - sigma M)^{-1} M`` with the
    M-orthogonal projector ``P = I - D D^T M`` (found eigenvalues map to 0), the interface's
    repair pass when a single-vector Krylov method missed a copy of a repeated eigenvalue.

    Raises
    ------
    ConvergenceError
        If ARPACK stops after ``max_iterations`` restarts; ``partial`` holds the converged
        pairs.
    """
    n = info.n
    nf = info.finite_size - (0 if deflate is None else deflate.shape[1])
    if count >= nf - 1:
        raw = dense._solve(
            K,
            M,
            count,
            tolerance,
            shift,
            start,
            rng,
            info=info,
            max_iterations=max_iterations,
            options={},
        )
        return RawSolution(raw.eigenvalues, raw.vectors, 1, "dense-fallback", shift)
    ncv_opt = options.get("ncv")
    if ncv_opt is None:
        ncv = min(max(2 * count + 1, 20), nf)
    else:
        if isinstance(ncv_opt, bool) or not isinstance(ncv_opt, int | np.integer):
            raise InputError(f"backend_options['ncv'] must be an integer, got {ncv_opt!r}")
        ncv = int(ncv_opt)
        if not count < ncv <= nf:
            raise InputError(
                f"backend_options['ncv'] = {ncv} must be > count = {count} and <= the finite "
                f"spectrum size {nf}"
            )
    sigma = 0.0 if shift is None else float(shift)
    lu = factorize(shifted(K, M, sigma), sigma=sigma, suggested_shift=info.suggested_shift)
    applications = [0]

    DtM = None if deflate is None else np.asarray(M @ deflate).T

    def apply(x: FloatArray) -> FloatArray:
        applications[0] += 1 if x.ndim == 1 else x.shape[1]
        y = np.asarray(lu.solve(x))
        if deflate is not None and DtM is not None:  # M-orthogonal projector P
            for _ in range(2):
                y = y - deflate @ (DtM @ y)
        return y

    op = spla.LinearOperator((n, n), matvec=apply, matmat=apply, dtype=float)
    v = start.sum(axis=1) if start is not None else rng.standard_normal(n)
    v0 = apply(M @ v)
    v0 = v0 / np.linalg.norm(v0)
    try:
        lam, vec = spla.eigsh(
            K,
            k=count,
            M=M,
            sigma=sigma,
            which="LM",
            mode="normal",
            OPinv=op,
            v0=v0,
            ncv=ncv,
            tol=tolerance,
            maxiter=max_iterations,
        )
    except spla.ArpackNoConvergence as exc:
        lam_p = np.asarray(exc.eigenvalues, dtype=float)
        vec_p = np.asarray(exc.eigenvectors, dtype=float).reshape(n, -1)
        raise ConvergenceError(
            f"ARPACK did not converge: {lam_p.size} of {count} eigenvalues after "
            f"maxiter = {max_iterations} (ncv = {ncv}, sigma = {sigma:.3e})",
            partial=RawSolution(lam_p, vec_p, applications[0], f"ncv={ncv}", sigma),
        ) from exc
    vec = apply(M @ vec)
    return RawSolution(
        np.asarray(lam, dtype=float),
        np.asarray(vec, dtype=float),
        applications[0],
        f"ncv={ncv}",
        sigma,
        lu.solve,
    )
