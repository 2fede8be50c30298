"""Dense backend: LAPACK ``eigh`` on the full matrices, the reference for small models.

``scipy.linalg.eigh`` needs ``M`` positive definite, so massless DOFs (zero rows of ``M``)
are condensed statically first: with ``0`` the massless and ``m`` the massive DOFs,
``K_0m`` and ``M_0* = 0`` give ``phi_0 = -K_00^{-1} K_0m phi_m`` and the finite spectrum is
that of ``(K_mm - K_m0 K_00^{-1} K_0m, M_mm)``. If ``M_mm`` is still singular (a consistent
mass with other rank defects) the reversed problem ``(M, K - s M)`` with ``s`` a safe negative
shift is solved instead and ``lambda = s + 1/mu`` for its largest ``mu``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sla

from modalink.exceptions import SingularSystemError
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution

__all__ = ["OPTIONS"]

#: Accepted ``backend_options`` keys (none).
OPTIONS: frozenset[str] = frozenset()


def _select(lam_all: FloatArray, count: int, shift: float | None) -> np.ndarray:
    """Indices of the wanted eigenvalues: lowest, or nearest a positive shift."""
    if shift is None or shift <= 0.0:
        return np.arange(count)
    order = np.argsort(np.abs(lam_all - shift), kind="stable")[:count]
    return np.sort(order)


def _eigh_lowest(
    Kd: FloatArray, Md: FloatArray, count: int, shift: float | None, info: ProblemInfo
) -> tuple[FloatArray, FloatArray]:
    """Eigenpairs of a dense pencil with (hopefully) positive definite ``Md``."""
    n = Kd.shape[0]
    try:
        if shift is None or shift <= 0.0:
            lam, vec = sla.eigh(Kd, Md, subset_by_index=[0, count - 1])
        else:
            lam_all, vec_all = sla.eigh(Kd, Md)
            idx = _select(lam_all, count, shift)
            lam, vec = lam_all[idx], vec_all[:, idx]
        return np.asarray(lam), np.asarray(vec)
    except np.linalg.LinAlgError:
        pass
    # M singular: reversed problem M x = mu (K - s M) x, lambda = s + 1/mu, mu > 0 finite
    s = info.suggested_shift if shift is None or shift >= 0.0 else shift
    A = Kd - s * Md
    try:
        mu, vec = sla.eigh(Md, A)
    except np.linalg.LinAlgError as exc:
        raise SingularSystemError(
            f"K - ({s:.3e}) M is not positive definite: K is not positive semi-definite "
            "on the massless subspace or has a null space shared with M"
        ) from exc
    finite = mu > 1e-14 * float(np.abs(mu).max())
    lam_all = s + 1.0 / mu[finite]
    vec_all = vec[:, finite]
    order = np.argsort(lam_all, kind="stable")
    lam_all, vec_all = lam_all[order], vec_all[:, order]
    if lam_all.size < count:
        raise SingularSystemError(
            f"only {lam_all.size} finite eigenvalues found in a pencil of size {n}, "
            f"{count} requested: M is more rank deficient than its zero rows show"
        )
    idx = _select(lam_all, count, shift)
    return lam_all[idx], vec_all[:, idx]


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
    """Dense eigen-solution of the (condensed) pencil with LAPACK.

    ``tolerance``, ``start``, ``rng``, ``max_iterations`` and ``deflate`` are unused (LAPACK
    never misses a copy of a repeated eigenvalue). With a positive ``shift`` the ``count``
    eigenvalues nearest it are returned, otherwise the lowest ``count``.
    """
    del tolerance, start, rng, max_iterations, options, deflate
    n = info.n
    mass = ~info.massless
    Kd = K.toarray()
    Md = M.toarray()
    if not info.massless.any():
        lam, vec = _eigh_lowest(Kd, Md, count, shift, info)
        return RawSolution(lam, vec, 1, "", shift)
    zero = info.massless
    K00 = Kd[np.ix_(zero, zero)]
    K0m = Kd[np.ix_(zero, mass)]
    try:
        c, low = sla.cho_factor(K00)
        T = sla.cho_solve((c, low), K0m)
    except np.linalg.LinAlgError as exc:
        raise SingularSystemError(
            "the stiffness block of the massless DOFs (K_00) is not positive definite: "
            "a massless DOF without stiffness (unsupported massless node or rotation)"
        ) from exc
    S = Kd[np.ix_(mass, mass)] - K0m.T @ T
    S = 0.5 * (S + S.T)
    lam, vec_m = _eigh_lowest(S, Md[np.ix_(mass, mass)], count, shift, info)
    vec = np.zeros((n, vec_m.shape[1]))
    vec[mass] = vec_m
    vec[zero] = -T @ vec_m
    return RawSolution(lam, vec, 1, "", shift)
