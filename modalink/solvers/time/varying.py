"""Generalized-alpha time stepping with matrices that change every step (the moving linkage, KED).

At each step ``t -> t + dt`` the equations are balanced at the generalized midpoint with the
matrices of the **new** configuration (the one at ``t + dt``, index 1; index 0 is ``t``)::

    M₁ [(1 − αm) Ü₁ + αm Ü₀] + C₁ [(1 − αf) U̇₁ + αf U̇₀] + K₁ [(1 − αf) U₁ + αf U₀]
        = (1 − αf) R₁ + αf R₀,

with Newmark's kinematic relations in Bathe's form (constants ``a0 .. a7``, the paper's form,
NOTES §1) and ``R₀`` the load of the previous step. This is the recurrence of
:class:`~modalink.solvers.time.newmark.NewmarkFamily` (same sign convention: Newmark is
``αm = αf = 0``, where it is exactly ``M₁ Ü₁ + C₁ U̇₁ + K₁ U₁ = R₁``; HHT-α is ``αm = 0,
αf = −α``; Chung–Hulbert's generalized-α has both) with ``K, M, C`` taken at ``t + dt``; with
constant matrices it *is* the fixed-structure method. Only the unconditionally stable
parameters (``2β ≥ γ ≥ 1/2``, ``αm ≤ αf ≤ 1/2``) are accepted.

The **direct** path factors ``K̂ = (1 − αf) K₁ + (1 − αm) a0 M₁ + (1 − αf) a1 C₁`` every step.
The **modal** path takes the modes ``Φ₁`` of the new configuration (M₁-orthonormal), projects the
state onto them (``x = Φ₁ᵀ M₁ U``) and the previous load as ``Φ₁ᵀ R₀``, advances the decoupled
modal equations with the same balance, and returns ``U₁ = Φ₁ x₁`` — plus, with the static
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
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from modalink.exceptions import InputError, NumericalError
from modalink.solvers.time.newmark import NewmarkConstants

__all__ = [
    "ModalBasis",
    "StepMatrices",
    "VaryingHistory",
    "direct_varying",
    "modal_varying",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StepMatrices:
    """The equations at one time: K, M, C (``None`` = no damping) and the load R."""

    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix | None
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
        return cls(c, am, af, 1.0 - af, (1.0 - am) * c.a0, (1.0 - af) * c.a1)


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


def _first_load(
    system_at: Callable[[float], StepMatrices], r0: FloatArray | None, alpha_f: float
) -> FloatArray | None:
    """The load at ``t = 0`` when the balance needs it (``alpha_f != 0``), else ``None``."""
    if not alpha_f:
        return None
    if r0 is not None:
        return np.array(r0, dtype=float)
    return np.asarray(system_at(0.0).R, dtype=float)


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
) -> VaryingHistory:
    """Direct generalized-alpha over time-varying matrices (K̂ refactored every step).

    Each step solves the balance at the generalized midpoint with the matrices of the new
    configuration (module docstring), ``K̂ U₁ = R̂`` with
    ``K̂ = (1 − αf) K₁ + (1 − αm) a0 M₁ + (1 − αf) a1 C₁`` and
    ``R̂ = (1 − αf) R₁ + αf R₀ + M₁ [(1 − αm)(a0 U₀ + a2 U̇₀ + a3 Ü₀) − αm Ü₀]
    + C₁ [(1 − αf)(a1 U₀ + a4 U̇₀ + a5 Ü₀) − αf U̇₀] − αf K₁ U₀``. With constant matrices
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
    timings = {"matrices": 0.0, "factor": 0.0, "solve": 0.0}
    start = time.perf_counter()
    r_prev = _first_load(system_at, r0, af)
    for step in range(1, n_steps + 1):
        t = step * dt
        t0 = time.perf_counter()
        m = system_at(t)
        t1 = time.perf_counter()
        k_hat = (sc.wk * m.K if af else m.K) + sc.wm * m.M
        r = m.R if r_prev is None else (1.0 - af) * m.R + af * r_prev
        wm = c.a0 * u + c.a2 * v + c.a3 * a
        if am:
            wm = (1.0 - am) * wm - am * a
        r_hat = r + m.M @ wm
        if m.C is not None:
            k_hat = k_hat + sc.wc * m.C
            wc = c.a1 * u + c.a4 * v + c.a5 * a
            if af:
                wc = (1.0 - af) * wc - af * v
            r_hat = r_hat + m.C @ wc
        if af:
            r_hat = r_hat - af * (m.K @ u)
        lu = spla.splu(sp.csc_matrix(k_hat), permc_spec="MMD_AT_PLUS_A")
        t2 = time.perf_counter()
        u_new = lu.solve(r_hat)
        a_new = c.a0 * (u_new - u) - c.a2 * v - c.a3 * a
        v = v + c.a6 * a + c.a7 * a_new
        u, a = u_new, a_new
        if r_prev is not None:
            r_prev = m.R
        _finite(u, t)
        out[step] = S @ u
        t3 = time.perf_counter()
        timings["matrices"] += t1 - t0
        timings["factor"] += t2 - t1
        timings["solve"] += t3 - t2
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
) -> VaryingHistory:
    """Modal superposition over time-varying matrices, the basis following the configuration.

    Each step projects the state ``(U₀, U̇₀, Ü₀)`` on the modes ``Φ₁`` of the new
    configuration (``x = Φ₁ᵀ M₁ U``) and the loads as ``Φ₁ᵀ R₁``, ``Φ₁ᵀ R₀``, then solves
    the balance of :func:`direct_varying` per mode:
    ``(1 − αm) ẍ₁ + αm ẍ₀ + 2ξω [(1 − αf) ẋ₁ + αf ẋ₀] + ω² [(1 − αf) x₁ + αf x₀]
    = Φ₁ᵀ [(1 − αf) R₁ + αf R₀]``.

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
    r_prev = _first_load(system_at, r0, af)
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
        fr = f if r_prev is None else (1.0 - af) * f + af * (phi.T @ r_prev)
        mx = c.a0 * x + c.a2 * xd + c.a3 * xdd
        if am:
            mx = (1.0 - am) * mx - am * xdd
        cx = c.a1 * x + c.a4 * xd + c.a5 * xdd
        if af:
            cx = (1.0 - af) * cx - af * xd
        r_hat = fr + mx + two_xi_w * cx
        if af:
            r_hat = r_hat - af * (w2 * x)
        x_new = r_hat / k_hat
        xdd_new = c.a0 * (x_new - x) - c.a2 * xd - c.a3 * xdd
        xd_new = xd + c.a6 * xdd + c.a7 * xdd_new
        u = phi @ x_new
        v = phi @ xd_new
        a = phi @ xdd_new
        if static_correction:
            lu = spla.splu(sp.csc_matrix(m.K), permc_spec="MMD_AT_PLUS_A")
            u = u + lu.solve(m.R) - phi @ (f / w**2)
        if r_prev is not None:
            r_prev = m.R
        _finite(u, t)
        out[step] = S @ u
        t3 = time.perf_counter()
        timings["matrices"] += t1 - t0
        timings["modes"] += t2 - t1
        timings["solve"] += t3 - t2
    return VaryingHistory(
        t=np.arange(n_steps + 1, dtype=np.float64) * dt,
        u=out,
        seconds=time.perf_counter() - start,
        timings=timings,
        modes_used=k,
    )
