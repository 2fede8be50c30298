"""Modal superposition behind the :class:`~modalink.solvers.time.TimeIntegrator` interface.

With ``k`` M-orthonormal shapes ``Phi`` (``Phi^T M Phi = I``, ``Phi^T K Phi = diag(omega^2)``)
and classical modal damping ratios ``xi``, ``U ~= Phi q`` and each modal coordinate obeys

    q_i'' + 2 xi_i omega_i q_i' + omega_i^2 q_i = p_i(t) = phi_i^T R(t),
    q(0) = Phi^T M U0,   q'(0) = Phi^T M V0.

The ``k`` equations are integrated together (vectorised over modes), either

* ``integration="newmark"``: with the very recurrence of the direct integrator
  (:class:`~modalink.solvers.time.Newmark` or any Newmark-family integrator) over the
  diagonal modal operators: with all the modes and ``C`` equal to
  :func:`~modalink.solvers.time.damping.modal_damping_matrix` the result equals the
  direct integration to round-off; or
* ``integration="exact"``: exactly, for a load varying linearly between the steps
  (Nigam & Jennings 1969; Chopra, *Dynamics of Structures*, §5.2, Table 5.2.1):
  :func:`linear_load_recurrence`.

Truncation keeps the ``k`` given (or the ``n_modes`` lowest) modes. The *static
correction* (mode-acceleration method; Chopra, ch. 12) adds the
quasi-static response of the omitted modes,

    U = Phi q + (K^-1 R(t) - sum_i phi_i phi_i^T R(t) / omega_i^2),

with ``K`` factored once; it also gives the quasi-static response of massless DOFs
(with all the finite modes and the correction, the result equals the direct path for
undamped massless DOFs). Velocities and accelerations are the truncated sums
``Phi q'`` and ``Phi q''`` (not corrected).

``system.C`` is not used: damping is the modal ``xi``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError, NumericalError
from modalink.solvers.eigen.certificate import relative_residuals
from modalink.solvers.time._linalg import Factorized, as_positive_float, read_only
from modalink.solvers.time.interface import (
    FloatArray,
    LinearSystem,
    RawStates,
    TimeIntegrator,
    _guarded,
    _OutputSelector,
)
from modalink.solvers.time.newmark import Newmark, NewmarkFamily, _Operators
from modalink.vocabulary import ModalIntegration

__all__ = ["ModalSuperposition", "linear_load_recurrence"]

#: below this omega*dt (or above this xi) the closed form loses accuracy to cancellation
#: and the matrix exponential is used instead
_CLOSED_FORM_MIN_OMEGA_DT = 0.2
_CLOSED_FORM_MAX_XI = 0.9

#: tolerances of the checks of the given modes
_ORTHONORMALITY_TOL = 1e-6
_EIGEN_RESIDUAL_TOL = 1e-6


def _closed_form(w: FloatArray, z: FloatArray, dt: float) -> NDArray[np.float64]:
    """Chopra Table 5.2.1 with ``m = 1``, ``k = omega^2`` (underdamped, ``omega > 0``)."""
    sq = np.sqrt(1.0 - z * z)
    wd = w * sq
    e = np.exp(-z * w * dt)
    s = np.sin(wd * dt)
    c = np.cos(wd * dt)
    r = z / sq
    kk = w * w
    wdt = w * dt
    A = e * (r * s + c)
    B = e * (s / wd)
    C = (
        2.0 * z / wdt + e * (((1.0 - 2.0 * z * z) / (wd * dt) - r) * s - (1.0 + 2.0 * z / wdt) * c)
    ) / kk
    D = (1.0 - 2.0 * z / wdt + e * ((2.0 * z * z - 1.0) / (wd * dt) * s + 2.0 * z / wdt * c)) / kk
    Ap = -e * (w / sq) * s
    Bp = e * (c - r * s)
    Cp = (-1.0 / dt + e * ((w / sq + z / (dt * sq)) * s + c / dt)) / kk
    Dp = (1.0 - e * (r * s + c)) / (kk * dt)
    out = np.empty((w.size, 2, 4))
    out[:, 0] = np.stack([A, B, C, D], axis=1)
    out[:, 1] = np.stack([Ap, Bp, Cp, Dp], axis=1)
    return out


def _by_expm(w: FloatArray, z: FloatArray, dt: float) -> NDArray[np.float64]:
    """Same coefficients from the exponential of the augmented state matrix (any xi, omega >= 0).

    State ``y = [s q, q', p, p']`` with ``s = omega`` (1 if ``omega = 0``) so that the
    matrix is well scaled; ``p`` linear in time (``p'' = 0``).
    """
    k = w.size
    s = np.where(w > 0.0, w, 1.0)
    X = np.zeros((k, 4, 4))
    X[:, 0, 1] = s
    X[:, 1, 0] = -(w * w) / s
    X[:, 1, 1] = -2.0 * z * w
    X[:, 1, 2] = 1.0
    X[:, 2, 3] = 1.0
    E = sla.expm(X * dt)
    out = np.empty((k, 2, 4))
    out[:, 0, 0] = E[:, 0, 0]
    out[:, 0, 1] = E[:, 0, 1] / s
    out[:, 0, 2] = (E[:, 0, 2] - E[:, 0, 3] / dt) / s
    out[:, 0, 3] = E[:, 0, 3] / (s * dt)
    out[:, 1, 0] = E[:, 1, 0] * s
    out[:, 1, 1] = E[:, 1, 1]
    out[:, 1, 2] = E[:, 1, 2] - E[:, 1, 3] / dt
    out[:, 1, 3] = E[:, 1, 3] / dt
    return out


def linear_load_recurrence(omegas: ArrayLike, xi: ArrayLike, dt: float) -> NDArray[np.float64]:
    """Exact one-step recurrence of damped SDOFs under a load linear over the step.

    For ``q'' + 2 xi omega q' + omega^2 q = p(t)`` with ``p`` varying linearly from ``p0``
    at ``t`` to ``p1`` at ``t + dt``::

        [q(t+dt), q'(t+dt)] = coef @ [q(t), q'(t), p0, p1]

    i.e. Chopra's ``A, B, C, D`` (first row) and ``A', B', C', D'`` (second row)
    (Nigam & Jennings 1969; Chopra, *Dynamics of Structures*, Table 5.2.1, with unit
    modal mass and ``k = omega^2``). The closed form is used for underdamped modes with
    ``omega dt >= 0.2`` and ``xi <= 0.9``; other modes (slow, critically or over-damped,
    rigid ``omega = 0``) use the exponential of the augmented state matrix (Van Loan
    1978), which is exact to round-off as well and free of the closed form's
    cancellation.

    Parameters
    ----------
    omegas
        Circular frequencies [rad/s], shape ``(k,)``, >= 0.
    xi
        Damping ratios, shape ``(k,)`` or scalar, >= 0.
    dt
        Step [s], > 0.

    Returns
    -------
    numpy.ndarray
        ``coef``, shape ``(k, 2, 4)``.
    """
    w, z = _frequencies_and_ratios(omegas, xi)
    dt = as_positive_float(dt, "dt")
    use_closed = (w * dt >= _CLOSED_FORM_MIN_OMEGA_DT) & (z <= _CLOSED_FORM_MAX_XI)
    out = np.empty((w.size, 2, 4))
    if np.any(use_closed):
        out[use_closed] = _closed_form(w[use_closed], z[use_closed], dt)
    if np.any(~use_closed):
        out[~use_closed] = _by_expm(w[~use_closed], z[~use_closed], dt)
    return out


def _frequencies_and_ratios(omegas: ArrayLike, xi: ArrayLike) -> tuple[FloatArray, FloatArray]:
    try:
        w = np.array(omegas, dtype=float).reshape(-1)
        z_in = np.array(xi, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"omegas and xi must be real arrays, got {omegas!r}, {xi!r}") from exc
    if w.size == 0:
        raise InputError("at least one mode is needed (omegas is empty)")
    z = np.full(w.size, float(z_in)) if z_in.ndim == 0 else z_in.reshape(-1)
    if z.shape != w.shape:
        raise InputError(f"xi must be a scalar or have shape {w.shape}, got {z_in.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        bad = w[~(np.isfinite(w) & (w >= 0.0))][0]
        raise InputError(f"omegas must be finite and >= 0, got {bad!r}")
    if not np.all(np.isfinite(z)) or np.any(z < 0.0):
        bad = z[~(np.isfinite(z) & (z >= 0.0))][0]
        raise InputError(f"xi must be finite and >= 0, got {bad!r}")
    return w, z


class _LastLoad:
    """``system.load_at`` remembering its last evaluation (projection and correction share it)."""

    def __init__(self, system: LinearSystem) -> None:
        self._system = system
        self._t: float | None = None
        self._r: FloatArray | None = None

    def __call__(self, t: float) -> FloatArray:
        if self._r is None or t != self._t:
            self._r = self._system.load_at(t)
            self._t = t
        return self._r


class ModalSuperposition(TimeIntegrator):
    """Modal superposition (module docstring), a :class:`TimeIntegrator`.

    Parameters
    ----------
    shapes
        M-orthonormal mode shapes ``Phi``, shape ``(n, k)``.
    omegas
        Their circular frequencies [rad/s], shape ``(k,)``.
    xi
        Modal damping ratios, shape ``(k,)`` or a scalar (default 0).
    integration
        ``"newmark"`` (the ``newmark`` integrator's recurrence, per mode) or ``"exact"``
        (exact for a piecewise-linear load between the steps).
    static_correction
        Add the quasi-static contribution of the omitted modes (mode-acceleration
        method); factors ``K`` once (``K`` must be nonsingular and every kept
        ``omega > 0``).
    newmark
        The Newmark-family integrator for ``integration="newmark"`` (default
        ``Newmark()``, average acceleration).
    n_modes
        Keep only the ``n_modes`` lowest-frequency modes (default: all given).
    check_modes
        Check at each run that ``Phi^T M Phi = I`` and ``K Phi = M Phi diag(omega^2)`` to
        ``1e-6`` (relative); costs a few products with ``K`` and ``M``.

    Raises
    ------
    InputError
        Bad shapes or values (quoted), unknown ``integration``.
    """

    def __init__(
        self,
        shapes: ArrayLike,
        omegas: ArrayLike,
        xi: ArrayLike = 0.0,
        integration: ModalIntegration = "newmark",
        static_correction: bool = False,
        newmark: NewmarkFamily | None = None,
        *,
        n_modes: int | None = None,
        check_modes: bool = True,
    ) -> None:
        try:
            phi = np.array(shapes, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"shapes must be a real (n, k) array, got {shapes!r}") from exc
        if phi.ndim == 1:
            phi = phi[:, None]
        if phi.ndim != 2 or phi.shape[1] == 0:
            raise InputError(f"shapes must have shape (n, k) with k >= 1, got {phi.shape}")
        if not np.all(np.isfinite(phi)):
            raise InputError("shapes must be finite")
        w, z = _frequencies_and_ratios(omegas, xi)
        if w.size != phi.shape[1]:
            raise InputError(f"omegas has {w.size} entries but shapes has {phi.shape[1]} columns")
        if integration not in ("newmark", "exact"):
            raise InputError(f"integration must be 'newmark' or 'exact', got {integration!r}")
        if newmark is None:
            newmark = Newmark()
        if not isinstance(newmark, NewmarkFamily):
            raise InputError(f"newmark must be a Newmark-family integrator, got {newmark!r}")
        if n_modes is not None:
            if isinstance(n_modes, bool) or not isinstance(n_modes, int | np.integer):
                raise InputError(f"n_modes must be an integer, got {n_modes!r}")
            if not 1 <= n_modes <= w.size:
                raise InputError(f"n_modes must be in [1, {w.size}], got {n_modes!r}")
            keep = np.sort(np.argsort(w, kind="stable")[: int(n_modes)])
            phi, w, z = phi[:, keep], w[keep], z[keep]
        if static_correction and np.any(w <= 0.0):
            raise InputError(
                "static_correction needs omega > 0 for every kept mode, got omega = "
                f"{float(w.min())!r}"
            )
        self._phi = read_only(np.ascontiguousarray(phi))
        self._omegas = read_only(w)
        self._xi = read_only(z)
        self._integration: ModalIntegration = integration
        self._static_correction = bool(static_correction)
        self._newmark = newmark
        self._check_modes = bool(check_modes)

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        """``"modal"``."""
        return "modal"

    @property
    def shapes(self) -> FloatArray:
        """Kept mode shapes ``Phi`` (read-only), shape ``(n, k)``."""
        return self._phi

    @property
    def omegas(self) -> FloatArray:
        """Kept circular frequencies (read-only)."""
        return self._omegas

    @property
    def xi(self) -> FloatArray:
        """Kept modal damping ratios (read-only)."""
        return self._xi

    @property
    def n_modes(self) -> int:
        """Number of kept modes ``k``."""
        return int(self._omegas.size)

    @property
    def integration(self) -> str:
        """``"newmark"`` or ``"exact"``."""
        return self._integration

    @property
    def static_correction(self) -> bool:
        """Whether the mode-acceleration static correction is added."""
        return self._static_correction

    @property
    def newmark(self) -> NewmarkFamily:
        """The integrator whose recurrence is used for ``integration="newmark"``."""
        return self._newmark

    def parameters(self) -> dict[str, Any]:
        """Modes count, integration, correction, the Newmark parameters, the ratio range."""
        out: dict[str, Any] = {
            "n_modes": self.n_modes,
            "integration": self._integration,
            "static_correction": self._static_correction,
            "omega_min": float(self._omegas.min()),
            "omega_max": float(self._omegas.max()),
            "xi_min": float(self._xi.min()),
            "xi_max": float(self._xi.max()),
        }
        if self._integration == "newmark":
            out["newmark"] = self._newmark.name
            out.update({f"newmark.{k}": v for k, v in self._newmark.parameters().items()})
        return out

    def __repr__(self) -> str:
        return (
            f"ModalSuperposition(n_modes={self.n_modes}, integration={self._integration!r}, "
            f"static_correction={self._static_correction}, newmark={self._newmark!r})"
        )

    # ------------------------------------------------------------------ stability
    def critical_time_step(self, system: LinearSystem) -> float:
        """``min_i Omega_cr(xi_i) / omega_i`` for a conditionally stable Newmark recurrence.

        ``inf`` for ``integration="exact"`` and for unconditionally stable recurrences.
        """
        if self._integration == "exact" or self._newmark.unconditionally_stable:
            return float("inf")
        limits = [
            self._newmark.critical_omega_dt(float(zi)) / wi
            for wi, zi in zip(self._omegas, self._xi, strict=True)
            if wi > 0.0
        ]
        return float(min(limits)) if limits else float("inf")

    def _governing_frequency(self, system: LinearSystem) -> float:
        return float(self._omegas.max())

    # ------------------------------------------------------------------ marching
    def _check_against(self, system: LinearSystem) -> FloatArray:
        """Validate the modes against ``system``; return ``M Phi``."""
        n, k = self._phi.shape
        if system.n != n:
            raise InputError(f"shapes have {n} rows but the system has {system.n} DOFs")
        MPhi = np.asarray(system.M @ self._phi)
        if self._check_modes:
            G = self._phi.T @ MPhi
            dev = float(np.max(np.abs(G - np.eye(k))))
            if dev > _ORTHONORMALITY_TOL:
                raise InputError(f"shapes are not M-orthonormal: max |Phi^T M Phi - I| = {dev!r}")
            # the eigen certificate's measure: relative residual, with the rounding floor that
            # makes it a normwise backward error for low modes of ill-conditioned models
            rel = relative_residuals(system.K, system.M, self._omegas**2, self._phi)
            worst = int(np.argmax(rel))
            if rel[worst] > _EIGEN_RESIDUAL_TOL:
                raise InputError(
                    f"mode {worst} is not an eigenpair of (K, M): relative residual "
                    f"|K phi - omega^2 M phi| = {float(rel[worst])!r} with omega = "
                    f"{float(self._omegas[worst])!r} (omegas must be circular frequencies "
                    "[rad/s], not their squares)"
                )
        return MPhi

    def _modal_march(
        self,
        system: LinearSystem,
        u0: FloatArray,
        v0: FloatArray,
        dt: float,
        n_steps: int,
        load: Callable[[float], FloatArray],
    ) -> RawStates:
        """Check the modes, project, and return the iterator of ``(q, q', q'')``."""
        MPhi = self._check_against(system)
        phi = self._phi
        w2 = self._omegas**2
        c = 2.0 * self._xi * self._omegas
        q0 = MPhi.T @ u0
        qd0 = MPhi.T @ v0

        def modal_load(t: float) -> FloatArray:
            out: FloatArray = phi.T @ load(t)
            return out

        p0 = modal_load(0.0)
        qdd0 = p0 - c * qd0 - w2 * q0
        if self._integration == "exact":
            coef = linear_load_recurrence(self._omegas, self._xi, dt)
            raw = self._exact(coef, w2, c, modal_load, q0, qd0, qdd0, p0, dt, n_steps)
        else:
            nm = self._newmark
            wk, wm, wc = nm.effective_weights(dt)
            keff = wk * w2 + wm + wc * c
            ops = _Operators(
                K=lambda x: w2 * x,
                M=lambda x: x,
                C=(lambda x: c * x) if np.any(c) else None,
            )
            raw = nm._recurrence(ops, lambda b: b / keff, modal_load, q0, qd0, qdd0, dt, n_steps)
        return raw

    def _corrector(
        self, system: LinearSystem, load: Callable[[float], FloatArray]
    ) -> Callable[[float], FloatArray] | None:
        if not self._static_correction:
            return None
        kfac = Factorized(system.K, "the stiffness K (for the static correction)")
        phi = self._phi
        w2 = self._omegas**2

        def correction(t: float) -> FloatArray:
            r = load(t)
            out: FloatArray = kfac.solve(r) - phi @ ((phi.T @ r) / w2)
            return out

        return correction

    @staticmethod
    def _exact(
        coef: NDArray[np.float64],
        w2: FloatArray,
        c: FloatArray,
        load: Callable[[float], FloatArray],
        q: FloatArray,
        qd: FloatArray,
        qdd: FloatArray,
        p0: FloatArray,
        dt: float,
        n_steps: int,
    ) -> RawStates:
        A, B, C, D = (coef[:, 0, j] for j in range(4))
        Ap, Bp, Cp, Dp = (coef[:, 1, j] for j in range(4))
        yield q, qd, qdd
        p = p0
        for k in range(1, n_steps + 1):
            p1 = load(k * dt)
            q1 = A * q + B * qd + C * p + D * p1
            qd1 = Ap * q + Bp * qd + Cp * p + Dp * p1
            q, qd, p = q1, qd1, p1
            qdd = p1 - c * qd - w2 * q
            yield q, qd, qdd

    def _march(
        self, system: LinearSystem, u0: FloatArray, v0: FloatArray, dt: float, n_steps: int
    ) -> RawStates:
        load = _LastLoad(system)
        raw = self._modal_march(system, u0, v0, dt, n_steps, load)
        correction = self._corrector(system, load)
        phi = self._phi

        def expand() -> RawStates:
            for k, (q, qd, qdd) in enumerate(raw):
                u = phi @ q
                if correction is not None:
                    u = u + correction(k * dt)
                yield u, phi @ qd, phi @ qdd

        return expand()

    def _collect(
        self,
        system: LinearSystem,
        u0: ArrayLike | None,
        v0: ArrayLike | None,
        dt: float,
        n_steps: int,
        selector: _OutputSelector,
        velocities: bool,
        accelerations: bool,
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """Integrate the modal coordinates and expand only the requested outputs."""
        u, v, dt, n_steps = self._checked_arguments(system, u0, v0, dt, n_steps)
        load = _LastLoad(system)
        raw = self._modal_march(system, u, v, dt, n_steps, load)
        correction = self._corrector(system, load)
        k = self.n_modes
        Q = np.empty((n_steps + 1, k))
        Qd = np.empty_like(Q) if velocities else None
        Qdd = np.empty_like(Q) if accelerations else None
        corr = np.zeros((n_steps + 1, selector.size)) if correction is not None else None
        for step, (q, qd, qdd) in enumerate(_guarded(raw)):
            Q[step] = q
            if Qd is not None:
                Qd[step] = qd
            if Qdd is not None:
                Qdd[step] = qdd
            if corr is not None and correction is not None:
                corr[step] = selector.apply(correction(step * dt))
        for name, arr in (("q", Q), ("q'", Qd), ("q''", Qdd)):
            if arr is not None and not np.all(np.isfinite(arr)):
                step = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
                raise NumericalError(
                    f"{self!r}: modal coordinates {name} became non-finite at step {step}"
                )
        SPhi = np.asarray(selector.apply(self._phi))
        U = Q @ SPhi.T
        if corr is not None:
            U = U + corr
        V = None if Qd is None else Qd @ SPhi.T
        A = None if Qdd is None else Qdd @ SPhi.T
        return U, V, A
