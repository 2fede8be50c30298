"""Newmark time stepping with matrices that change every step (the moving linkage, KED).

At each step ``t -> t + dt`` the equations are those of the configuration at ``t + dt``:

    M₁ Ü₁ + C₁ U̇₁ + K₁ U₁ = R₁,

advanced with Bathe's Newmark constants (the paper's form, NOTES §1). The **direct** path
factors ``K̂ = K₁ + a0 M₁ + a1 C₁`` every step. The **modal** path takes the modes ``Φ₁`` of the
new configuration (M₁-orthonormal), projects the state onto them (``x = Φ₁ᵀ M₁ U``), advances
the decoupled modal equations with the same constants, and returns ``U₁ = Φ₁ x₁`` — plus, with
the static correction, the quasi-static response of the truncated modes
``K₁⁻¹ R₁ − Φ₁ Ω⁻² Φ₁ᵀ R₁`` (mode-acceleration method). With every mode, a nonsingular M and
damping that the modes diagonalise (Rayleigh or modal), both paths solve the same discrete
equations, so they agree to round-off.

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


def _check(beta: float, gamma: float, dt: float, n_steps: int) -> None:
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


def _selector(outputs: Any, n: int) -> sp.csr_matrix:
    S = sp.csr_matrix(outputs)
    if S.shape[1] != n:
        raise InputError(f"the output selector has {S.shape[1]} columns, the system {n} DOFs")
    return S


def _start(
    u0: FloatArray,
    v0: FloatArray,
    a0: FloatArray,
    dt: float,
    n_steps: int,
    outputs: Any,
    beta: float,
    gamma: float,
) -> tuple[NewmarkConstants, sp.csr_matrix, tuple[FloatArray, ...], FloatArray]:
    """Check the arguments; return the constants, selector, state and the first output row."""
    _check(beta, gamma, dt, n_steps)
    S = _selector(outputs, len(u0))
    state = tuple(np.array(x, dtype=float) for x in (u0, v0, a0))
    out = np.empty((n_steps + 1, S.shape[0]))
    out[0] = S @ state[0]
    return NewmarkConstants.of(beta, gamma, dt), S, state, out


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
) -> VaryingHistory:
    """Direct Newmark over time-varying matrices (K̂ refactored every step).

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
        Newmark parameters (the paper's α and δ).

    Returns
    -------
    VaryingHistory
    """
    c, S, (u, v, a), out = _start(u0, v0, a0, dt, n_steps, outputs, beta, gamma)
    timings = {"matrices": 0.0, "factor": 0.0, "solve": 0.0}
    start = time.perf_counter()
    for step in range(1, n_steps + 1):
        t = step * dt
        t0 = time.perf_counter()
        m = system_at(t)
        t1 = time.perf_counter()
        k_hat = m.K + c.a0 * m.M
        r_hat = m.R + m.M @ (c.a0 * u + c.a2 * v + c.a3 * a)
        if m.C is not None:
            k_hat = k_hat + c.a1 * m.C
            r_hat = r_hat + m.C @ (c.a1 * u + c.a4 * v + c.a5 * a)
        lu = spla.splu(sp.csc_matrix(k_hat), permc_spec="MMD_AT_PLUS_A")
        t2 = time.perf_counter()
        u_new = lu.solve(r_hat)
        a_new = c.a0 * (u_new - u) - c.a2 * v - c.a3 * a
        v = v + c.a6 * a + c.a7 * a_new
        u, a = u_new, a_new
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
) -> VaryingHistory:
    """Modal superposition over time-varying matrices, the basis following the configuration.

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
        Add the quasi-static response of the truncated modes (needs one factorization of K
        per step).

    Returns
    -------
    VaryingHistory
    """
    c, S, (u, v, a), out = _start(u0, v0, a0, dt, n_steps, outputs, beta, gamma)
    timings = {"matrices": 0.0, "modes": 0.0, "solve": 0.0}
    basis: ModalBasis | None = None
    start = time.perf_counter()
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
        k_hat = w**2 + c.a0 + c.a1 * two_xi_w
        r_hat = (
            f + (c.a0 * x + c.a2 * xd + c.a3 * xdd) + two_xi_w * (c.a1 * x + c.a4 * xd + c.a5 * xdd)
        )
        x_new = r_hat / k_hat
        xdd_new = c.a0 * (x_new - x) - c.a2 * xd - c.a3 * xdd
        xd_new = xd + c.a6 * xdd + c.a7 * xdd_new
        u = phi @ x_new
        v = phi @ xd_new
        a = phi @ xdd_new
        if static_correction:
            lu = spla.splu(sp.csc_matrix(m.K), permc_spec="MMD_AT_PLUS_A")
            u = u + lu.solve(m.R) - phi @ (f / w**2)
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
