"""Newmark-family direct integrators: Newmark, HHT-alpha, generalized-alpha, central difference.

All four share one recurrence, the generalized-alpha form (Chung & Hulbert 1993) of
Newmark's method in Bathe's displacement form. With the integration constants
(Bathe, *Finite Element Procedures*, 1996, Table 9.3; the paper's ``alpha`` is ``beta``
and its ``delta`` is ``gamma``)::

    a0 = 1/(beta dt^2)   a1 = gamma/(beta dt)   a2 = 1/(beta dt)   a3 = 1/(2 beta) - 1
    a4 = gamma/beta - 1  a5 = (dt/2)(gamma/beta - 2)  a6 = dt (1 - gamma)  a7 = gamma dt

the effective stiffness ``K^ = (1 - alpha_f) K + (1 - alpha_m) a0 M + (1 - alpha_f) a1 C`` is
factored once and each step solves ``K^ U(t+dt) = R^`` with::

    R^ = (1 - alpha_f) R(t+dt) + alpha_f R(t)
         + M [(1 - alpha_m)(a0 U + a2 V + a3 A) - alpha_m A]
         + C [(1 - alpha_f)(a1 U + a4 V + a5 A) - alpha_f V]  -  alpha_f K U

    A(t+dt) = a0 (U(t+dt) - U) - a2 V - a3 A
    V(t+dt) = V + a6 A + a7 A(t+dt)

(``U, V, A`` at ``t``). For ``alpha_m = alpha_f = 0`` (:class:`Newmark`) the extra terms are
skipped and this is *exactly* Bathe's Table 9.3 (the paper's ``a6 U'_t`` is a misprint for
``a6 U''_t``). :class:`HHT` is ``alpha_m = 0, alpha_f = -alpha`` (Hilber, Hughes & Taylor
1977, load at ``(1 + alpha) R(t+dt) - alpha R(t)``).

For ``beta = 0`` (explicit: :class:`CentralDifference`, ``Newmark(beta=0)``) the constants
divide by zero; the acceleration form is used instead (Hughes, *The Finite Element
Method*, 1987/2000, §9.1): predictors ``U~ = U + dt V + dt^2/2 A``, ``V~ = V + (1-gamma) dt A``,
``(M + gamma dt C) A(t+dt) = R(t+dt) - K U~ - C V~``, ``U(t+dt) = U~``,
``V(t+dt) = V~ + gamma dt A(t+dt)``. With ``gamma = 1/2`` it is algebraically identical to
the classical central difference method (Bathe Table 9.1), without the start-up
vector ``U(-dt)``.

Stability (Hughes ch. 9): ``gamma >= 1/2`` is required (refused otherwise);
``2 beta >= gamma >= 1/2`` is unconditionally stable; ``beta < gamma/2`` is conditionally
stable with ``dt_cr = Omega_cr / omega_max``,
``Omega_cr = [xi (gamma - 1/2) + sqrt(gamma/2 - beta + xi^2 (gamma - 1/2)^2)] / (gamma/2 - beta)``.
The direct-path check uses ``xi = 0``, which is the smallest (conservative) value for
``gamma >= 1/2``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from modalink.exceptions import InputError
from modalink.solvers.time._linalg import Factorized, as_finite_float
from modalink.solvers.time.interface import (
    FloatArray,
    LinearSystem,
    RawStates,
    TimeIntegrator,
    initial_acceleration,
)

__all__ = [
    "HHT",
    "CentralDifference",
    "GeneralizedAlpha",
    "Newmark",
    "NewmarkConstants",
    "NewmarkFamily",
    "critical_omega_dt",
]

#: slack for the floating-point comparisons of the stability classification
_EPS = 1e-12

Operator = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True)
class NewmarkConstants:
    """Integration constants ``a0 .. a7`` of Bathe's Table 9.3 for one ``dt`` (``beta > 0``)."""

    dt: float
    a0: float
    a1: float
    a2: float
    a3: float
    a4: float
    a5: float
    a6: float
    a7: float

    @classmethod
    def of(cls, beta: float, gamma: float, dt: float) -> NewmarkConstants:
        """Constants for ``beta > 0``, ``gamma`` and step ``dt``."""
        if beta <= 0.0:
            raise InputError(f"the Newmark constants need beta > 0, got beta = {beta!r}")
        return cls(
            dt=dt,
            a0=1.0 / (beta * dt * dt),
            a1=gamma / (beta * dt),
            a2=1.0 / (beta * dt),
            a3=1.0 / (2.0 * beta) - 1.0,
            a4=gamma / beta - 1.0,
            a5=(dt / 2.0) * (gamma / beta - 2.0),
            a6=dt * (1.0 - gamma),
            a7=gamma * dt,
        )

    # The recurrence's kinematic relations, shared by every implicit stepper (the
    # fixed-structure NewmarkFamily and the moving-linkage steppers of solvers.time.varying):
    # one set of formulas, evaluated in one order.

    def effective_weights(self, alpha_m: float, alpha_f: float) -> tuple[float, float, float]:
        """``(1 − αf, (1 − αm) a0, (1 − αf) a1)``: ``K̂ = wk K + wm M + wc C``."""
        return 1.0 - alpha_f, (1.0 - alpha_m) * self.a0, (1.0 - alpha_f) * self.a1

    def inertia_terms(self, u: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """``a0 U + a2 U̇ + a3 Ü`` of the step's start state: what multiplies M in the RHS.

        Any array shape (e.g. modal coordinates).
        """
        out: FloatArray = self.a0 * u + self.a2 * v + self.a3 * a
        return out

    def damping_terms(self, u: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """``a1 U + a4 U̇ + a5 Ü``: what multiplies C on the right-hand side."""
        out: FloatArray = self.a1 * u + self.a4 * v + self.a5 * a
        return out

    def advance(
        self, u: FloatArray, v: FloatArray, a: FloatArray, u1: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``(U̇₁, Ü₁)`` of the step's new displacement ``u1`` (Bathe's Table 9.3).

        ``Ü₁ = a0 (U₁ − U) − a2 U̇ − a3 Ü``, ``U̇₁ = U̇ + a6 Ü + a7 Ü₁``.
        """
        a1 = self.a0 * (u1 - u) - self.a2 * v - self.a3 * a
        v1 = v + self.a6 * a + self.a7 * a1
        return v1, a1


def critical_omega_dt(beta: float, gamma: float, xi: float = 0.0) -> float:
    """Critical ``Omega_cr = omega dt`` of the Newmark method (Hughes 1987, §9.1).

    Parameters
    ----------
    beta, gamma
        Newmark parameters, ``gamma >= 1/2``.
    xi
        Damping ratio of the mode (>= 0).

    Returns
    -------
    float
        ``inf`` when ``2 beta >= gamma`` (unconditionally stable), else
        ``[xi (gamma - 1/2) + sqrt(gamma/2 - beta + xi^2 (gamma - 1/2)^2)] / (gamma/2 - beta)``
        (``1/sqrt(gamma/2 - beta)`` undamped; ``2`` for the central difference method).
    """
    d = gamma / 2.0 - beta
    if d <= _EPS:
        return math.inf
    g = gamma - 0.5
    return (xi * g + math.sqrt(d + (xi * g) ** 2)) / d


@dataclass(frozen=True)
class _Operators:
    """The model seen by the recurrence: products with K, M, C (C may be None)."""

    K: Operator
    M: Operator
    C: Operator | None


class NewmarkFamily(TimeIntegrator):
    """Common base of the Newmark-family integrators (module docstring for the algorithm).

    Parameters
    ----------
    beta, gamma
        Newmark parameters (``gamma >= 1/2``, ``beta >= 0``).
    alpha_m, alpha_f
        Generalized-alpha weights (0 for Newmark).
    """

    def __init__(
        self, beta: float, gamma: float, alpha_m: float = 0.0, alpha_f: float = 0.0
    ) -> None:
        beta = as_finite_float(beta, "beta")
        gamma = as_finite_float(gamma, "gamma")
        if gamma < 0.5:
            raise InputError(
                f"gamma = {gamma!r} < 1/2 is refused: the method would be unstable "
                "(negative numerical damping)"
            )
        if beta < 0.0:
            raise InputError(f"beta must be >= 0, got beta = {beta!r}")
        if beta == 0.0 and (alpha_m != 0.0 or alpha_f != 0.0):
            raise InputError("beta = 0 (explicit) is only supported with alpha_m = alpha_f = 0")
        self._beta = beta
        self._gamma = gamma
        self._alpha_m = float(alpha_m)
        self._alpha_f = float(alpha_f)

    # ------------------------------------------------------------------ parameters
    @property
    def beta(self) -> float:
        """Newmark ``beta`` (the paper's ``alpha``)."""
        return self._beta

    @property
    def gamma(self) -> float:
        """Newmark ``gamma`` (the paper's ``delta``)."""
        return self._gamma

    @property
    def alpha_m(self) -> float:
        """Generalized-alpha inertia weight ``alpha_m`` (0 for Newmark and HHT)."""
        return self._alpha_m

    @property
    def alpha_f(self) -> float:
        """Generalized-alpha weight ``alpha_f`` of stiffness, damping and load (HHT: ``-alpha``)."""
        return self._alpha_f

    @property
    def is_explicit(self) -> bool:
        """``beta == 0``: the acceleration form with effective matrix ``M + gamma dt C``."""
        return self._beta == 0.0

    @property
    def unconditionally_stable(self) -> bool:
        """``2 beta >= gamma >= 1/2`` (Hughes 1987, §9.1)."""
        return 2.0 * self._beta >= self._gamma - _EPS

    @property
    def satisfies_strict_condition(self) -> bool:
        """The paper's (Bathe's) stricter condition ``beta >= (gamma + 1/2)^2 / 4``.

        It guarantees complex principal roots at every ``Omega`` (no bifurcation) and
        hence the largest high-frequency dissipation for the given ``gamma``.
        """
        return self._beta >= (self._gamma + 0.5) ** 2 / 4.0 - _EPS

    def critical_omega_dt(self, xi: float = 0.0) -> float:
        """``Omega_cr`` (:func:`critical_omega_dt`; ``inf`` if unconditionally stable)."""
        if self.unconditionally_stable:
            return math.inf
        return critical_omega_dt(self._beta, self._gamma, xi)

    def critical_time_step(self, system: LinearSystem) -> float:
        """``Omega_cr(xi=0) / omega_max`` of ``system`` [s] (``inf`` if unconditionally stable).

        ``omega_max`` is :attr:`LinearSystem.highest_frequency` (massless DOFs condensed).
        """
        omega_cr = self.critical_omega_dt(0.0)
        if math.isinf(omega_cr):
            return math.inf
        return omega_cr / system.highest_frequency

    def check_time_step(self, system: LinearSystem, dt: float) -> None:
        """Refuse massless DOFs for the explicit form, then check ``dt`` (base class).

        Raises
        ------
        InputError
            Explicit (``beta = 0``) with massless DOFs (singular ``M``).
        StabilityError
            ``dt`` not below :meth:`critical_time_step`.
        """
        if self.is_explicit and system.massless_dofs.size:
            z = system.massless_dofs
            raise InputError(
                f"{self!r} is explicit and needs a nonsingular mass matrix, but "
                f"{z.size} DOF(s) are massless (rows of M entirely zero, first: {int(z[0])}); "
                "use a lumped mass with rotary inertia, or an implicit method "
                "(Newmark average acceleration, HHT, GeneralizedAlpha)"
            )
        super().check_time_step(system, dt)

    def constants(self, dt: float) -> NewmarkConstants:
        """Bathe's constants ``a0 .. a7`` for step ``dt`` (``beta > 0`` only)."""
        return NewmarkConstants.of(self._beta, self._gamma, dt)

    def effective_weights(self, dt: float) -> tuple[float, float, float]:
        """Weights ``(wK, wM, wC)`` of the effective matrix ``wK K + wM M + wC C``.

        Implicit: ``((1 - alpha_f), (1 - alpha_m) a0, (1 - alpha_f) a1)``, the matrix that
        multiplies ``U(t+dt)``; explicit: ``(0, 1, gamma dt)``, multiplying ``A(t+dt)``.
        """
        if self.is_explicit:
            return 0.0, 1.0, self._gamma * dt
        c = self.constants(dt)
        return c.effective_weights(self._alpha_m, self._alpha_f)

    # ------------------------------------------------------------------ marching
    def _march(
        self, system: LinearSystem, u0: FloatArray, v0: FloatArray, dt: float, n_steps: int
    ) -> RawStates:
        wk, wm, wc = self.effective_weights(dt)
        keff = wm * system.M
        if wk:
            keff = keff + wk * system.K
        if system.C is not None and wc:
            keff = keff + wc * system.C
        what = (
            "the effective matrix M + gamma dt C"
            if self.is_explicit
            else "the effective stiffness K + a0 M + a1 C"
        )
        fac = Factorized(keff, what)
        a0 = initial_acceleration(system, u0, v0)
        C = system.C
        ops = _Operators(
            K=system.K.__matmul__,
            M=system.M.__matmul__,
            C=None if C is None else C.__matmul__,
        )
        return self._recurrence(ops, fac.solve, system.load_at, u0, v0, a0, dt, n_steps)

    def _recurrence(
        self,
        ops: _Operators,
        solve: Operator,
        load: Callable[[float], FloatArray],
        u: FloatArray,
        v: FloatArray,
        a: FloatArray,
        dt: float,
        n_steps: int,
    ) -> RawStates:
        """The recurrence over generic operators (sparse matrices or modal diagonals).

        ``solve`` applies the inverse of the effective matrix of :meth:`effective_weights`.
        Yields fresh ``(u, v, a)`` for steps ``0 .. n_steps``.
        """
        if self.is_explicit:
            yield from self._explicit(ops, solve, load, u, v, a, dt, n_steps)
            return
        c = self.constants(dt)
        am, af = self._alpha_m, self._alpha_f
        yield u, v, a
        r_prev = load(0.0) if af else None
        for k in range(1, n_steps + 1):
            r1 = load(k * dt)
            rhs = r1 if r_prev is None else (1.0 - af) * r1 + af * r_prev
            wm = c.inertia_terms(u, v, a)
            if am:
                wm = (1.0 - am) * wm - am * a
            rhs = rhs + ops.M(wm)
            if ops.C is not None:
                wc = c.damping_terms(u, v, a)
                if af:
                    wc = (1.0 - af) * wc - af * v
                rhs = rhs + ops.C(wc)
            if af:
                rhs = rhs - af * ops.K(u)
            u1 = solve(rhs)
            v1, a1 = c.advance(u, v, a, u1)
            if r_prev is not None:
                r_prev = r1
            u, v, a = u1, v1, a1
            yield u, v, a

    def _explicit(
        self,
        ops: _Operators,
        solve: Operator,
        load: Callable[[float], FloatArray],
        u: FloatArray,
        v: FloatArray,
        a: FloatArray,
        dt: float,
        n_steps: int,
    ) -> RawStates:
        g = self._gamma
        yield u, v, a
        for k in range(1, n_steps + 1):
            ut = u + dt * v + (0.5 * dt * dt) * a
            vt = v + ((1.0 - g) * dt) * a
            rhs = load(k * dt) - ops.K(ut)
            if ops.C is not None:
                rhs = rhs - ops.C(vt)
            a1 = solve(rhs)
            u, v, a = ut, vt + (g * dt) * a1, a1
            yield u, v, a


class Newmark(NewmarkFamily):
    """Newmark's method in Bathe's form (module docstring).

    Parameters
    ----------
    beta
        ``beta`` (the paper's ``alpha``), >= 0; 0 gives the explicit acceleration form.
    gamma
        ``gamma`` (the paper's ``delta``), >= 1/2.

    Notes
    -----
    ``Newmark()`` (``beta = 1/4, gamma = 1/2``) is the average-acceleration (trapezoidal)
    rule: unconditionally stable, second order, no numerical damping, period
    elongation ``Omega / (2 arctan(Omega/2)) - 1``. ``gamma > 1/2`` adds numerical damping
    but is only first order. See :attr:`unconditionally_stable`,
    :attr:`satisfies_strict_condition`, :meth:`critical_time_step`.

    Raises
    ------
    InputError
        ``gamma < 1/2``, ``beta < 0`` or non-finite values (quoted).
    """

    def __init__(self, beta: float = 0.25, gamma: float = 0.5) -> None:
        super().__init__(beta, gamma)

    @property
    def name(self) -> str:
        """``"newmark"``."""
        return "newmark"

    def parameters(self) -> dict[str, Any]:
        """``{"beta": ..., "gamma": ...}``."""
        return {"beta": self.beta, "gamma": self.gamma}


class HHT(NewmarkFamily):
    """Hilber–Hughes–Taylor alpha method (Hilber, Hughes & Taylor 1977).

    ``M A(t+dt) + (1+alpha) C V(t+dt) - alpha C V(t) + (1+alpha) K U(t+dt) - alpha K U(t)
    = (1+alpha) R(t+dt) - alpha R(t)`` with ``gamma = (1 - 2 alpha)/2`` and
    ``beta = (1 - alpha)^2 / 4``: unconditionally stable, second order, numerical
    damping of the high modes growing as ``alpha`` decreases (spectral radius at
    infinity ``(1 + alpha)/(1 - alpha)``).

    Parameters
    ----------
    alpha
        In ``[-1/3, 0]`` (0 is the average-acceleration rule).

    Raises
    ------
    InputError
        ``alpha`` outside ``[-1/3, 0]`` or non-finite (quoted).
    """

    def __init__(self, alpha: float) -> None:
        alpha = as_finite_float(alpha, "alpha")
        if not (-1.0 / 3.0 - _EPS <= alpha <= 0.0):
            raise InputError(f"HHT alpha must be in [-1/3, 0], got alpha = {alpha!r}")
        self._alpha = alpha
        super().__init__(
            beta=(1.0 - alpha) ** 2 / 4.0,
            gamma=(1.0 - 2.0 * alpha) / 2.0,
            alpha_m=0.0,
            alpha_f=-alpha,
        )

    @property
    def alpha(self) -> float:
        """HHT ``alpha`` (``<= 0``)."""
        return self._alpha

    @property
    def name(self) -> str:
        """``"hht"``."""
        return "hht"

    def parameters(self) -> dict[str, Any]:
        """``{"alpha": ..., "beta": ..., "gamma": ...}``."""
        return {"alpha": self._alpha, "beta": self.beta, "gamma": self.gamma}


class GeneralizedAlpha(NewmarkFamily):
    """Generalized-alpha method (Chung & Hulbert 1993), parametrised by ``rho_inf``.

    ``M A(t+dt-alpha_m) + C V(t+dt-alpha_f) + K U(t+dt-alpha_f) = R(t+dt-alpha_f)`` with
    ``x(t+dt-alpha) = (1-alpha) x(t+dt) + alpha x(t)``,
    ``alpha_m = (2 rho_inf - 1)/(rho_inf + 1)``, ``alpha_f = rho_inf/(rho_inf + 1)``,
    ``gamma = 1/2 - alpha_m + alpha_f``, ``beta = (1 - alpha_m + alpha_f)^2 / 4``:
    unconditionally stable, second order, spectral radius ``rho_inf`` at infinity with
    minimal low-frequency dissipation.

    Parameters
    ----------
    rho_inf
        Spectral radius at infinite ``Omega``, in ``[0, 1]`` (1: no dissipation).

    Raises
    ------
    InputError
        ``rho_inf`` outside ``[0, 1]`` or non-finite (quoted).
    """

    def __init__(self, rho_inf: float) -> None:
        rho = as_finite_float(rho_inf, "rho_inf")
        if not (0.0 <= rho <= 1.0):
            raise InputError(f"rho_inf must be in [0, 1], got rho_inf = {rho_inf!r}")
        self._rho_inf = rho
        am = (2.0 * rho - 1.0) / (rho + 1.0)
        af = rho / (rho + 1.0)
        super().__init__(
            beta=(1.0 - am + af) ** 2 / 4.0,
            gamma=0.5 - am + af,
            alpha_m=am,
            alpha_f=af,
        )

    @property
    def rho_inf(self) -> float:
        """Spectral radius at infinity."""
        return self._rho_inf

    @property
    def name(self) -> str:
        """``"generalized_alpha"``."""
        return "generalized_alpha"

    def parameters(self) -> dict[str, Any]:
        """``{"rho_inf", "alpha_m", "alpha_f", "beta", "gamma"}``."""
        return {
            "rho_inf": self._rho_inf,
            "alpha_m": self.alpha_m,
            "alpha_f": self.alpha_f,
            "beta": self.beta,
            "gamma": self.gamma,
        }


class CentralDifference(NewmarkFamily):
    """Central difference method: explicit Newmark ``beta = 0, gamma = 1/2``.

    Conditionally stable, ``dt_cr = 2 / omega_max`` (refused at or above it); the
    effective matrix ``M + (dt/2) C`` is factored once (diagonal for a lumped mass and
    no or mass-proportional damping). Needs a nonsingular ``M``: massless DOFs are
    refused with :class:`~modalink.exceptions.InputError`.
    """

    def __init__(self) -> None:
        super().__init__(beta=0.0, gamma=0.5)

    @property
    def name(self) -> str:
        """``"central_difference"``."""
        return "central_difference"

    def parameters(self) -> dict[str, Any]:
        """``{"beta": 0.0, "gamma": 0.5}``."""
        return {"beta": self.beta, "gamma": self.gamma}

    def __repr__(self) -> str:
        return "CentralDifference()"
