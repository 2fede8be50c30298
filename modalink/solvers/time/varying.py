"""Generalized-alpha time stepping with matrices that change every step (the moving linkage, KED).

At each step ``t -> t + dt`` the equations are balanced at the generalized midpoint, each
state with the matrices of its own configuration (index 1: ``t + dt``, index 0: ``t``)::

    (1 − αm) M₁ Ü₁ + αm M₀ Ü₀ + (1 − αf) (C₁ U̇₁ + K₁ U₁) + αf (C₀ U̇₀ + K₀ U₀)
        = (1 − αf) R₁ + αf R₀,

i.e. the inertia, damping and elastic forces of each state are weighted, as in the
generalized-α method for nonlinear problems (Erlicher, Bonaventura & Bursi, Comput. Mech. 28,
2002). Weighting the *states* with the new configuration's matrices instead
(``K₁ [(1 − αf) U₁ + αf U₀]``) leaves an error ``αf (K₁ − K₀) U₀ = O(Δt)`` in every balance,
and the method drops to first order on a moving linkage (measured: slopes 0.9 to 1.4; now 2,
``tests/test_compare.py``). Newmark's kinematic relations are in Bathe's form (constants
``a0 .. a7``, the paper's form, docs/paper-model.md §1.2), the very formulas of the
fixed-structure integrators (:class:`~modalink.solvers.time.newmark.NewmarkConstants`:
``inertia_terms``, ``damping_terms``, ``advance``, ``effective_weights``). The sign
convention is that of :class:`~modalink.solvers.time.newmark.NewmarkFamily`: Newmark is
``αm = αf = 0``, where the balance is exactly ``M₁ Ü₁ + C₁ U̇₁ + K₁ U₁ = R₁``; HHT-α is
``αm = 0, αf = −α``; Chung–Hulbert's generalized-α has both. With constant matrices it
*is* the fixed-structure method. Only the unconditionally stable parameters
(``2β ≥ γ ≥ 1/2``, ``αm ≤ αf ≤ 1/2``) are accepted.

The **direct** path factors ``K̂ = (1 − αf) K₁ + (1 − αm) a0 M₁ + (1 − αf) a1 C₁`` every step:
a dense Cholesky up to :data:`DENSE_MAX_DOFS` DOFs, else SuperLU (K, M and C may be dense
arrays for small models; on one CSR pattern, as the parametric model gives them, K̂ is one sum
of their data).
The **modal** path takes the modes ``Φ₁`` of the new configuration (M₁-orthonormal), projects the
state onto them (``x = Φ₁ᵀ M₁ U``) and the previous state's share of the balance (formed in
the modal model of its own configuration), advances the decoupled modal equations with the
same balance, and returns ``U₁ = Φ₁ x₁`` — plus, with the static
correction, the quasi-static response of the truncated modes ``K₁⁻¹ R₁ − Φ₁ Ω⁻² Φ₁ᵀ R₁``
(mode-acceleration method). With every mode, a nonsingular M and damping that the modes
diagonalise (Rayleigh or modal), both paths solve the same discrete equations, so they agree
to round-off.

Nothing here knows about scenes: the caller provides the matrices at each time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from modalink.exceptions import InputError, NumericalError
from modalink.solvers.eigen.certificate import (
    ORTHOGONALITY_THRESHOLD,
    RESIDUAL_THRESHOLD,
    normalize,
    residuals_from_products,
)
from modalink.solvers.time.newmark import NewmarkConstants
from modalink.vocabulary import FloatArray

__all__ = [
    "DENSE_MAX_DOFS",
    "ModalBasis",
    "Observer",
    "StepMatrices",
    "VaryingHistory",
    "dense_step_modes",
    "direct_varying",
    "modal_varying",
]

#: Up to this many DOFs the direct path factors K̂ with a dense Cholesky (LAPACK ``potrf``),
#: above it with SuperLU. Measured (``benchmarks/ked.py --scan --clock cpu``, one BLAS thread,
#: K̂ of the paper linkage refined), factor + solve: 0.13 against 0.19 ms at 145 DOFs, 0.24
#: against 0.37 ms at 205, 0.53 against 0.50 ms at 301, 14.5 against 1.5 ms at 997: the beam
#: models' K̂ is banded, so SuperLU wins early.
DENSE_MAX_DOFS = 250


@dataclass(frozen=True)
class StepMatrices:
    """The equations at one time: K, M, C (``None`` = no damping) and the load R.

    K, M and C are sparse (CSR) or, for small models, dense ``(n, n)`` arrays: the stepper
    only adds them and multiplies vectors by them.
    """

    K: sp.csr_matrix | FloatArray
    M: sp.csr_matrix | FloatArray
    C: sp.csr_matrix | FloatArray | None
    R: FloatArray


@dataclass(frozen=True)
class ModalBasis:
    """Modes of one configuration: M-orthonormal shapes ``(n, k)``, ω (rad/s), ξ per mode."""

    shapes: FloatArray
    omegas: FloatArray
    xi: FloatArray


@dataclass(frozen=True)
class VaryingHistory:
    """Outputs of a time-varying run.

    Attributes
    ----------
    t
        ``(n_steps + 1,)`` times from 0.
    u
        ``(n_steps + 1, k)`` the selected outputs ``S U``.
    seconds
        Wall time.
    timings
        Seconds spent per phase (``matrices``, ``factor``/``modes``, ``solve``).
    modes_used
        Number of modes of the modal path (0 for the direct path).
    """

    t: FloatArray
    u: FloatArray
    seconds: float
    timings: dict[str, float]
    modes_used: int = 0


#: ``(step, t, U, U̇, Ü)`` after each step (and with step 0 for the initial state): a hook for
#: what a caller derives from the whole state (a reduced path's outputs, forces, indicators)
Observer = Callable[[int, float, FloatArray, FloatArray, FloatArray], None]

#: slack of the comparisons of the generalized-alpha stability conditions
_EPS = 1e-12


def _check(
    beta: float, gamma: float, alpha_m: float, alpha_f: float, dt: float, n_steps: int
) -> None:
    if not (np.isfinite(dt) and dt > 0.0):
        raise InputError(f"dt must be a finite number > 0, got {dt!r}")
    if n_steps < 1:
        raise InputError(f"n_steps must be >= 1, got {n_steps!r}")
    if gamma < 0.5:
        raise InputError(f"gamma must be >= 1/2 (gamma < 1/2 is unstable), got {gamma!r}")
    if 2.0 * beta < gamma:
        raise InputError(
            f"beta = {beta!r} < gamma/2 is only conditionally stable; the moving-linkage "
            "stepper accepts unconditionally stable Newmark parameters (2 beta >= gamma)"
        )
    if not (np.isfinite(alpha_m) and np.isfinite(alpha_f)):
        raise InputError(
            f"alpha_m and alpha_f must be finite, got alpha_m = {alpha_m!r}, alpha_f = {alpha_f!r}"
        )
    if not (alpha_m <= alpha_f + _EPS and alpha_f <= 0.5 + _EPS):
        raise InputError(
            f"alpha_m = {alpha_m!r}, alpha_f = {alpha_f!r}: the moving-linkage stepper accepts "
            "the unconditionally stable generalized-alpha parameters alpha_m <= alpha_f <= 1/2 "
            "(Chung & Hulbert 1993)"
        )


def _selector(outputs: Any, n: int) -> sp.csr_matrix:
    S = sp.csr_matrix(outputs)
    if S.shape[1] != n:
        raise InputError(f"the output selector has {S.shape[1]} columns, the system {n} DOFs")
    return S


@dataclass(frozen=True)
class _Scheme:
    """Constants of one run: Bathe's ``a0 .. a7``, the alphas and the effective weights."""

    c: NewmarkConstants
    alpha_m: float
    alpha_f: float
    wk: float
    wm: float
    wc: float

    @classmethod
    def of(cls, beta: float, gamma: float, alpha_m: float, alpha_f: float, dt: float) -> _Scheme:
        c = NewmarkConstants.of(beta, gamma, dt)
        am, af = float(alpha_m), float(alpha_f)
        # as NewmarkFamily.effective_weights; exactly (1, a0, a1) for Newmark
        return cls(c, am, af, *c.effective_weights(am, af))


def _start(
    u0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    dt: float,
    n_steps: int,
    outputs: Any,
    beta: float,
    gamma: float,
    alpha_m: float,
    alpha_f: float,
) -> tuple[_Scheme, sp.csr_matrix, tuple[FloatArray, ...], FloatArray]:
    """Check the arguments; return the scheme, selector, state and the first output row."""
    _check(beta, gamma, alpha_m, alpha_f, dt, n_steps)
    S = _selector(outputs, len(u0))
    state = tuple(np.array(x, dtype=float) for x in (u0, v0, a0))
    out = np.empty((n_steps + 1, S.shape[0]))
    out[0] = S @ state[0]
    return _Scheme.of(beta, gamma, alpha_m, alpha_f, dt), S, state, out


def _start_matrices(
    system_at: Callable[[float], StepMatrices], r0: FloatArray | None, sc: _Scheme
) -> StepMatrices | None:
    """The equations at ``t = 0`` when the balance needs them (an alpha != 0), else ``None``.

    ``r0``, if given, replaces the load of ``system_at(0.0)``.
    """
    if not (sc.alpha_f or sc.alpha_m):
        return None
    m0 = system_at(0.0)
    if r0 is not None:
        m0 = StepMatrices(K=m0.K, M=m0.M, C=m0.C, R=np.array(r0, dtype=float))
    return m0


def _old_forces(
    sc: _Scheme, m: StepMatrices, u: FloatArray, v: FloatArray, a: FloatArray
) -> FloatArray:
    """The previous step's share of the balance, ``αf (K₀ U₀ + C₀ U̇₀ − R₀) + αm M₀ Ü₀``."""
    g = m.K @ u - m.R
    if m.C is not None:
        g = g + m.C @ v
    return np.asarray(sc.alpha_f * g + sc.alpha_m * (m.M @ a))


def _modal_old_forces(
    sc: _Scheme, m: StepMatrices, basis: ModalBasis, x: FloatArray, xd: FloatArray, xdd: FloatArray
) -> FloatArray:
    """:func:`_old_forces` of the modal model from the modal coordinates of the state.

    ``K Φ x = M Φ ω² x`` and the damping is ``2ξω`` per mode.
    """
    phi, w = basis.shapes, basis.omegas
    inner = sc.alpha_f * (w**2 * x + 2.0 * basis.xi * w * xd) + sc.alpha_m * xdd
    return np.asarray(m.M @ (phi @ inner) - sc.alpha_f * m.R)


def _same_pattern(a: Any, b: Any) -> bool:
    """Both CSR with the same sorted pattern (the parametric model's K, M and C)."""
    if not (sp.isspmatrix_csr(a) and sp.isspmatrix_csr(b)) or a.shape != b.shape:
        return False
    if not (a.has_sorted_indices and b.has_sorted_indices and a.nnz == b.nnz):
        return False
    return all(
        x is y or np.array_equal(x, y) for x, y in ((a.indptr, b.indptr), (a.indices, b.indices))
    )


def _effective(m: StepMatrices, wk: float, wm: float, wc: float) -> Any:
    """``K̂ = wk K + wm M + wc C``; one sum of the data when the three share a CSR pattern."""
    K: Any = m.K
    M: Any = m.M
    C: Any = m.C
    if _same_pattern(K, M) and (C is None or _same_pattern(K, C)):
        data = wk * K.data + wm * M.data
        if C is not None:
            data += wc * C.data
        return sp.csr_matrix((data, K.indices, K.indptr), shape=K.shape)
    k_hat = wk * K + wm * M
    return k_hat if C is None else k_hat + wc * C


def _factor(k_hat: Any, dense_below: int) -> Callable[[FloatArray], FloatArray]:
    """A solver of ``K̂ x = b``: dense Cholesky up to ``dense_below`` DOFs, else SuperLU.

    A K̂ that is not positive definite (it is, for a positive definite K or M and the accepted
    parameters) falls back to the sparse LU.
    """
    n = k_hat.shape[0]
    if n <= dense_below:
        dense = k_hat if isinstance(k_hat, np.ndarray) else k_hat.toarray()
        try:
            factor = sla.cho_factor(dense, lower=False, overwrite_a=True, check_finite=False)
        except np.linalg.LinAlgError:
            pass
        else:
            return lambda b: np.asarray(sla.cho_solve(factor, b, check_finite=False))
    csc = sp.csc_matrix(k_hat)  # new index arrays: K's pattern is left alone
    # explicit zeros (a fixed pattern's entries that vanish here) mislead SuperLU's pivoting:
    # measured 10x the fill and 13x the time on the paper linkage refined to 1e4 DOFs
    csc.eliminate_zeros()
    lu = spla.splu(csc, permc_spec="MMD_AT_PLUS_A")
    return lambda b: np.asarray(lu.solve(b))


def dense_step_modes(
    K: FloatArray, M: FloatArray, count: int
) -> tuple[FloatArray, FloatArray] | None:
    """The lowest ``count`` modes of a small dense pencil, checked, or ``None``.

    LAPACK's generalized ``eigh`` (Cholesky of M, tridiagonal reduction, the wanted index
    range only): a full, backward-stable decomposition, so no mode below the wanted ones can
    be missed and no Sturm count is needed. Checked per call, with the thresholds of the
    eigen certificate (:mod:`modalink.solvers.eigen.certificate`): every returned mode's
    relative residual (``RESIDUAL_THRESHOLD``, the certificate's measure), the
    M-orthonormality of the block (``ORTHOGONALITY_THRESHOLD``), positive eigenvalues.
    ``None`` (the caller then uses the certified :func:`~modalink.solvers.eigen.solve_modes`)
    for an M that is not positive definite (massless DOFs) or a failed check.

    Parameters
    ----------
    K, M
        Dense symmetric ``(n, n)`` stiffness and mass.
    count
        Number of modes, ``1 <= count <= n``.

    Returns
    -------
    tuple of numpy.ndarray or None
        M-orthonormal shapes ``(n, count)`` and circular frequencies ω (rad/s).
    """
    try:
        lam, phi = sla.eigh(K, M, subset_by_index=[0, count - 1], check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not (np.all(np.isfinite(lam)) and lam[0] > 0.0):
        return None
    lam, phi = normalize(K, M, lam, phi)
    m_phi = M @ phi
    k_norm = float(np.abs(K).sum(axis=0).max())
    residual = residuals_from_products(K @ phi, m_phi, lam, phi, k_norm=k_norm)
    gram = phi.T @ m_phi
    gram[np.diag_indices_from(gram)] -= 1.0
    if not (
        float(residual.max()) <= RESIDUAL_THRESHOLD
        and float(np.abs(gram).max()) <= ORTHOGONALITY_THRESHOLD
    ):
        return None
    return np.asarray(phi), np.sqrt(lam)


def _observer(observe: Observer | None, timings: dict[str, float]) -> Observer:
    """``observe`` timed into ``timings["observe"]``, or a no-op."""
    if observe is None:
        return lambda step, t, u, v, a: None
    timings["observe"] = 0.0
    hook = observe

    def timed(step: int, t: float, u: FloatArray, v: FloatArray, a: FloatArray) -> None:
        t0 = time.perf_counter()
        hook(step, t, u, v, a)
        timings["observe"] += time.perf_counter() - t0

    return timed


def _finite(u: FloatArray, t: float) -> None:
    if not np.all(np.isfinite(u)):
        raise NumericalError(f"the response became non-finite at t = {t:.6g} s")


def direct_varying(
    system_at: Callable[[float], StepMatrices],
    u0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    dt: float,
    n_steps: int,
    outputs: Any,
    beta: float = 0.25,
    gamma: float = 0.5,
    alpha_m: float = 0.0,
    alpha_f: float = 0.0,
    r0: FloatArray | None = None,
    dense_below: int = DENSE_MAX_DOFS,
    observe: Observer | None = None,
    transfer: Callable[[int, float], FloatArray | None] | None = None,
) -> VaryingHistory:
    """Direct generalized-alpha over time-varying matrices (K̂ refactored every step).

    Each step solves the balance at the generalized midpoint (module docstring),
    ``K̂ U₁ = R̂`` with ``K̂ = (1 − αf) K₁ + (1 − αm) a0 M₁ + (1 − αf) a1 C₁`` and
    ``R̂ = (1 − αf) R₁ − G₀ + (1 − αm) M₁ (a0 U₀ + a2 U̇₀ + a3 Ü₀)
    + (1 − αf) C₁ (a1 U₀ + a4 U̇₀ + a5 Ü₀)``, ``G₀ = αf (K₀ U₀ + C₀ U̇₀ − R₀) + αm M₀ Ü₀``
    from the previous step's matrices. With constant matrices
    this is :class:`~modalink.solvers.time.newmark.NewmarkFamily`'s recurrence.

    Parameters
    ----------
    system_at
        ``t -> StepMatrices`` of the configuration at ``t``.
    u0, v0, a0
        Initial displacement, velocity and acceleration (free DOFs).
    dt, n_steps
        Time step and number of steps.
    outputs
        ``(k, n)`` selector of the stored outputs.
    beta, gamma
        Newmark parameters (the paper's α and δ); ``2 beta >= gamma >= 1/2``.
    alpha_m, alpha_f
        Generalized-alpha weights, as in :class:`~modalink.solvers.time.newmark.NewmarkFamily`
        (0 and 0: Newmark; HHT: ``0, -alpha``); ``alpha_m <= alpha_f <= 1/2``.
    r0
        Load at ``t = 0``, used when ``alpha_f != 0`` (default: ``system_at(0.0).R``).
    dense_below
        Models up to this many DOFs factor K̂ with a dense Cholesky (default
        :data:`DENSE_MAX_DOFS`; 0: always SuperLU).
    observe
        Called with ``(step, t, U, U̇, Ü)`` for the initial state (step 0) and after every
        step (:data:`Observer`); its time counts in ``timings["observe"]``.
    transfer
        For coordinates whose basis changes with the configuration (a reduced basis that turns
        with the bodies): ``(step, t) -> P`` (or ``None``: unchanged), called after
        ``system_at(t)``; the previous state's coordinates are carried into the new basis as
        ``P U₀``, ``P U̇₀``, ``P Ü₀`` before the step. Newmark only (``alpha_m = alpha_f =
        0``): the α-methods' share of the previous balance would need its own transfer.

    Returns
    -------
    VaryingHistory

    Raises
    ------
    InputError
        Invalid ``dt`` or ``n_steps``, or parameters that are not unconditionally stable.
    NumericalError
        The response became non-finite.
    """
    sc, S, (u, v, a), out = _start(u0, v0, a0, dt, n_steps, outputs, beta, gamma, alpha_m, alpha_f)
    c, am, af = sc.c, sc.alpha_m, sc.alpha_f
    if transfer is not None and (am or af):
        raise InputError(
            "a basis that changes with the configuration is carried by Newmark only "
            f"(alpha_m = alpha_f = 0), got alpha_m = {am!r}, alpha_f = {af!r}"
        )
    timings = {"matrices": 0.0, "factor": 0.0, "solve": 0.0}
    start = time.perf_counter()
    m0 = _start_matrices(system_at, r0, sc)
    g_old = None if m0 is None else _old_forces(sc, m0, u, v, a)
    observed = _observer(observe, timings)
    observed(0, 0.0, u, v, a)
    for step in range(1, n_steps + 1):
        t = step * dt
        t0 = time.perf_counter()
        m = system_at(t)
        if transfer is not None:
            P = transfer(step, t)
            if P is not None:
                u, v, a = P @ u, P @ v, P @ a
        t1 = time.perf_counter()
        k_hat = _effective(m, sc.wk if af else 1.0, sc.wm, sc.wc)
        wm = c.inertia_terms(u, v, a)
        if g_old is None:
            r_hat = m.R + m.M @ wm
        else:
            r_hat = (1.0 - af) * m.R - g_old + (1.0 - am) * (m.M @ wm)
        if m.C is not None:
            wc = c.damping_terms(u, v, a)
            r_hat = r_hat + (m.C @ wc if g_old is None else (1.0 - af) * (m.C @ wc))
        solve = _factor(k_hat, dense_below)
        t2 = time.perf_counter()
        u_new = solve(r_hat)
        v, a = c.advance(u, v, a, u_new)
        u = u_new
        if g_old is not None:
            g_old = _old_forces(sc, m, u, v, a)
        _finite(u, t)
        out[step] = S @ u
        t3 = time.perf_counter()
        timings["matrices"] += t1 - t0
        timings["factor"] += t2 - t1
        timings["solve"] += t3 - t2
        observed(step, t, u, v, a)
    return VaryingHistory(
        t=np.arange(n_steps + 1, dtype=np.float64) * dt,
        u=out,
        seconds=time.perf_counter() - start,
        timings=timings,
    )


def modal_varying(
    system_at: Callable[[float], StepMatrices],
    modes_at: Callable[[StepMatrices, ModalBasis | None], ModalBasis],
    u0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    dt: float,
    n_steps: int,
    outputs: Any,
    beta: float = 0.25,
    gamma: float = 0.5,
    static_correction: bool = False,
    alpha_m: float = 0.0,
    alpha_f: float = 0.0,
    r0: FloatArray | None = None,
    dense_below: int = 0,
    observe: Observer | None = None,
) -> VaryingHistory:
    """Modal superposition over time-varying matrices, the basis following the configuration.

    Each step projects the state ``(U₀, U̇₀, Ü₀)`` on the modes ``Φ₁`` of the new
    configuration (``x = Φ₁ᵀ M₁ U``), then solves the balance of :func:`direct_varying` per
    mode: ``(1 − αm) ẍ₁ + (1 − αf) (2ξω ẋ₁ + ω² x₁) = Φ₁ᵀ [(1 − αf) R₁ − G₀]``, with the
    previous state's share ``G₀ = αf (M₀ Φ₀ (ω₀² x₀ + 2ξω₀ ẋ₀) − R₀) + αm M₀ Φ₀ ẍ₀`` formed
    in the modal model of its own configuration (the modes at ``t = 0`` are computed once
    for it when an alpha is not zero).

    Parameters
    ----------
    system_at
        ``t -> StepMatrices`` of the configuration at ``t``.
    modes_at
        ``(matrices, previous basis or None) -> ModalBasis`` of that configuration (the previous
        basis allows a warm start).
    u0, v0, a0, dt, n_steps, outputs, beta, gamma
        As in :func:`direct_varying`.
    static_correction
        Add the quasi-static response of the truncated modes under ``R₁`` (needs one
        factorization of K per step).
    alpha_m, alpha_f, r0
        As in :func:`direct_varying`.
    dense_below
        The static correction factors K with a dense Cholesky up to this many DOFs, else
        SuperLU (default 0: always SuperLU).
    observe
        As in :func:`direct_varying` (the full-space state ``U = Φ x`` + correction).

    Returns
    -------
    VaryingHistory

    Raises
    ------
    InputError
        Invalid ``dt`` or ``n_steps``, or parameters that are not unconditionally stable.
    NumericalError
        The response became non-finite.
    """
    sc, S, (u, v, a), out = _start(u0, v0, a0, dt, n_steps, outputs, beta, gamma, alpha_m, alpha_f)
    c, am, af = sc.c, sc.alpha_m, sc.alpha_f
    timings = {"matrices": 0.0, "modes": 0.0, "solve": 0.0}
    basis: ModalBasis | None = None
    start = time.perf_counter()
    m0 = _start_matrices(system_at, r0, sc)
    g_old: FloatArray | None = None
    if m0 is not None:
        # the t = 0 share in the modal model's own terms (its damping is modal)
        basis = modes_at(m0, None)
        x0, xd0, xdd0 = (basis.shapes.T @ (m0.M @ y) for y in (u, v, a))
        g_old = _modal_old_forces(sc, m0, basis, x0, xd0, xdd0)
    observed = _observer(observe, timings)
    observed(0, 0.0, u, v, a)
    k = 0
    for step in range(1, n_steps + 1):
        t = step * dt
        t0 = time.perf_counter()
        m = system_at(t)
        t1 = time.perf_counter()
        basis = modes_at(m, basis)
        t2 = time.perf_counter()
        phi, w, z = basis.shapes, basis.omegas, basis.xi
        k = phi.shape[1]
        # project the state on the new basis (exact with every mode and nonsingular M)
        x = phi.T @ (m.M @ u)
        xd = phi.T @ (m.M @ v)
        xdd = phi.T @ (m.M @ a)
        f = phi.T @ m.R
        two_xi_w = 2.0 * z * w
        w2 = w**2
        k_hat = (sc.wk * w2 if af else w2) + sc.wm + sc.wc * two_xi_w
        mx = c.inertia_terms(x, xd, xdd)
        cx = c.damping_terms(x, xd, xdd)
        if g_old is None:
            r_hat = f + mx + two_xi_w * cx
        else:
            r_hat = (1.0 - af) * f - phi.T @ g_old + (1.0 - am) * mx + (1.0 - af) * two_xi_w * cx
        x_new = r_hat / k_hat
        xd_new, xdd_new = c.advance(x, xd, xdd, x_new)
        u = phi @ x_new
        v = phi @ xd_new
        a = phi @ xdd_new
        if static_correction:
            u = u + _factor(m.K, dense_below)(m.R) - phi @ (f / w**2)
        if g_old is not None:
            # the new state's coordinates in this basis are x_new etc. (the static correction
            # is M-orthogonal to the modes: Φᵀ M (K⁻¹ R − Φ Ω⁻² Φᵀ R) = 0)
            g_old = _modal_old_forces(sc, m, basis, x_new, xd_new, xdd_new)
        _finite(u, t)
        out[step] = S @ u
        t3 = time.perf_counter()
        timings["matrices"] += t1 - t0
        timings["modes"] += t2 - t1
        timings["solve"] += t3 - t2
        observed(step, t, u, v, a)
    return VaryingHistory(
        t=np.arange(n_steps + 1, dtype=np.float64) * dt,
        u=out,
        seconds=time.perf_counter() - start,
        timings=timings,
        modes_used=k,
    )
