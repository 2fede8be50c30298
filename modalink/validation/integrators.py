"""Closed-form single-DOF behaviour of the Newmark-family time integrators.

For the damped SDOF ``u'' + 2 xi omega u' + omega^2 u = 0`` one step of a
generalized-alpha-form integrator (:class:`~modalink.solvers.time.Newmark`,
:class:`~modalink.solvers.time.HHT`, :class:`~modalink.solvers.time.GeneralizedAlpha`,
:class:`~modalink.solvers.time.CentralDifference`) maps ``x_n = (u, dt v, dt^2 a)_n`` to
``x_{n+1} = A(Omega, xi) x_n`` with ``Omega = omega dt`` (Hughes, *The Finite Element
Method*, 1987/2000, §9.1 and §9.3; Bathe, *Finite Element Procedures*, 1996, §9.4;
Chung & Hulbert 1993). ``A = L^-1 R`` from::

    u1 - beta a1 = u0 + v0 + (1/2 - beta) a0                    (scaled variables)
    v1 - gamma a1 = v0 + (1 - gamma) a0
    (1 - alpha_m) a1 + 2 xi Omega (1 - alpha_f) v1 + Omega^2 (1 - alpha_f) u1
        = -alpha_m a0 - 2 xi Omega alpha_f v0 - Omega^2 alpha_f u0

Its eigenvalues give (Hughes §9.1):

* the spectral radius ``rho = max |lambda|``;
* the principal roots ``lambda = exp(Omega_bar (-xi_bar +- i))`` when complex: the
  algorithmic phase per step ``Omega_bar = arg(lambda)``, the *algorithmic damping ratio*
  ``xi_bar = -ln|lambda| / Omega_bar`` (Hughes's definition; for ``xi > 0`` it includes the
  physical damping, whose exact value is ``xi / sqrt(1 - xi^2)``), the *period elongation*
  ``(T_bar - T)/T = Omega_d / Omega_bar - 1`` with ``Omega_d = Omega sqrt(1 - xi^2)`` (the exact
  damped phase per step) and the *amplitude decay per cycle*
  ``1 - |lambda|^(2 pi / Omega_bar) = 1 - exp(-2 pi xi_bar)`` (relative loss of amplitude
  over one numerical period).

Closed forms for two members (undamped, Hughes §9.1): average acceleration
(trapezoidal) ``Omega_bar = 2 arctan(Omega/2)``, hence
``T_bar/T = Omega / (2 arctan(Omega/2))`` (3.2075 % elongation at ``dt/T = 0.1``), no
decay; central difference ``Omega_bar = 2 arcsin(Omega/2)`` for ``Omega < 2``. HHT's
spectral radius at infinity is ``(1 + alpha)/(1 - alpha)`` (Hilber, Hughes & Taylor
1977); the generalized-alpha one is ``rho_inf`` (Chung & Hulbert 1993).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError
from modalink.vocabulary import FloatArray

__all__ = [
    "NewmarkFamilyScheme",
    "SdofCharacteristics",
    "algorithmic_damping_ratio",
    "amplification_matrix",
    "amplitude_decay_per_cycle",
    "average_acceleration_period_elongation",
    "average_acceleration_period_ratio",
    "central_difference_period_ratio",
    "fit_principal_root",
    "hht_spectral_radius_at_infinity",
    "omega_dt",
    "period_elongation",
    "sdof_characteristics",
    "spectral_radius",
]


#: imaginary part (relative to the modulus) below which a root is taken as real
_REAL_ROOT_TOL = 1e-12


class NewmarkFamilyScheme(Protocol):
    """What the functions need of an integrator: its four generalized-alpha parameters."""

    @property
    def beta(self) -> float:
        """Newmark beta."""
        ...

    @property
    def gamma(self) -> float:
        """Newmark gamma."""
        ...

    @property
    def alpha_m(self) -> float:
        """Inertia weight (0 for Newmark and HHT)."""
        ...

    @property
    def alpha_f(self) -> float:
        """Stiffness/damping/load weight (HHT: ``-alpha``)."""
        ...


def omega_dt(dt_over_period: ArrayLike) -> FloatArray:
    """``Omega = omega dt = 2 pi dt / T`` from the step-to-period ratio ``dt/T``."""
    out: FloatArray = 2.0 * np.pi * np.asarray(dt_over_period, dtype=float)
    return out


def _omega_array(Omega: ArrayLike) -> FloatArray:
    arr = np.asarray(Omega, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise InputError(f"Omega = omega dt must be finite and >= 0, got {Omega!r}")
    return arr


def _xi_value(xi: float) -> float:
    x = float(xi)
    if not math.isfinite(x) or not 0.0 <= x < 1.0:
        raise InputError(f"xi must be in [0, 1) (underdamped), got {xi!r}")
    return x


def amplification_matrix(
    scheme: NewmarkFamilyScheme, Omega: ArrayLike, xi: float = 0.0
) -> FloatArray:
    """Amplification matrix ``A`` of ``(u, dt v, dt^2 a)`` (module docstring).

    Parameters
    ----------
    scheme
        A Newmark-family integrator (anything with ``beta, gamma, alpha_m, alpha_f``).
    Omega
        ``omega dt``, scalar or array.
    xi
        Physical damping ratio, in ``[0, 1)``.

    Returns
    -------
    numpy.ndarray
        Shape ``Omega.shape + (3, 3)``.
    """
    w_dt = _omega_array(Omega)
    z = _xi_value(xi)
    b, g, am, af = (
        float(scheme.beta),
        float(scheme.gamma),
        float(scheme.alpha_m),
        float(scheme.alpha_f),
    )
    shape = w_dt.shape
    L = np.zeros((*shape, 3, 3))
    R = np.zeros((*shape, 3, 3))
    L[..., 0, 0] = 1.0
    L[..., 0, 2] = -b
    L[..., 1, 1] = 1.0
    L[..., 1, 2] = -g
    L[..., 2, 0] = w_dt**2 * (1.0 - af)
    L[..., 2, 1] = 2.0 * z * w_dt * (1.0 - af)
    L[..., 2, 2] = 1.0 - am
    R[..., 0, 0] = 1.0
    R[..., 0, 1] = 1.0
    R[..., 0, 2] = 0.5 - b
    R[..., 1, 1] = 1.0
    R[..., 1, 2] = 1.0 - g
    R[..., 2, 0] = -(w_dt**2) * af
    R[..., 2, 1] = -2.0 * z * w_dt * af
    R[..., 2, 2] = -am
    out: FloatArray = np.linalg.solve(L, R)
    return out


@dataclass(frozen=True)
class SdofCharacteristics:
    """SDOF characteristics of an integrator at one ``(Omega, xi)`` (module docstring).

    Attributes
    ----------
    Omega, xi
        ``omega dt`` and the physical damping ratio.
    spectral_radius
        ``max |lambda|`` over the three eigenvalues of ``A``.
    principal_root
        The principal root with positive imaginary part (``nan`` if the principal roots
        are real: bifurcation or overdamping).
    Omega_bar
        ``arg(principal_root)``, the numerical phase per step.
    period_elongation
        ``(T_bar - T)/T = Omega sqrt(1 - xi^2) / Omega_bar - 1``.
    algorithmic_damping
        ``xi_bar = -ln|lambda| / Omega_bar`` (Hughes).
    amplitude_decay
        Relative amplitude loss per numerical cycle, ``1 - exp(-2 pi xi_bar)``.
    """

    Omega: float
    xi: float
    spectral_radius: float
    principal_root: complex
    Omega_bar: float
    period_elongation: float
    algorithmic_damping: float
    amplitude_decay: float


def _principal(eigs: NDArray[np.complex128]) -> complex:
    """Root with the largest positive imaginary part, ``nan`` if all roots are real."""
    mod = np.abs(eigs)
    cand = [
        lam for lam, m in zip(eigs, mod, strict=True) if lam.imag > _REAL_ROOT_TOL * max(m, 1e-300)
    ]
    if not cand:
        return complex(math.nan, math.nan)
    return complex(max(cand, key=lambda lam: lam.imag))


def _from_root(lam: complex, Omega: float, xi: float) -> tuple[float, float, float, float]:
    if math.isnan(lam.real):
        return math.nan, math.nan, math.nan, math.nan
    theta = math.atan2(lam.imag, lam.real)
    xi_bar = -math.log(abs(lam)) / theta
    pe = Omega * math.sqrt(1.0 - xi * xi) / theta - 1.0
    decay = -math.expm1(-2.0 * math.pi * xi_bar)
    return theta, pe, xi_bar, decay


def sdof_characteristics(
    scheme: NewmarkFamilyScheme, Omega: float, xi: float = 0.0
) -> SdofCharacteristics:
    """All SDOF characteristics at one ``Omega = omega dt`` (module docstring).

    Parameters
    ----------
    scheme
        A Newmark-family integrator.
    Omega
        ``omega dt`` (> 0 for a meaningful phase).
    xi
        Physical damping ratio, in ``[0, 1)``.

    Returns
    -------
    SdofCharacteristics
        The characteristics.
    """
    w_dt = float(_omega_array(Omega))
    z = _xi_value(xi)
    eigs = np.linalg.eigvals(amplification_matrix(scheme, w_dt, z)).astype(complex)
    lam = _principal(eigs)
    theta, pe, xi_bar, decay = _from_root(lam, w_dt, z)
    return SdofCharacteristics(
        Omega=w_dt,
        xi=z,
        spectral_radius=float(np.max(np.abs(eigs))),
        principal_root=lam,
        Omega_bar=theta,
        period_elongation=pe,
        algorithmic_damping=xi_bar,
        amplitude_decay=decay,
    )


def _vectorised(
    scheme: NewmarkFamilyScheme, Omega: ArrayLike, xi: float, field: str
) -> float | FloatArray:
    w_dt = _omega_array(Omega)
    flat = [getattr(sdof_characteristics(scheme, float(o), xi), field) for o in w_dt.reshape(-1)]
    if w_dt.ndim == 0:
        return float(flat[0])
    return np.asarray(flat, dtype=float).reshape(w_dt.shape)


def spectral_radius(
    scheme: NewmarkFamilyScheme, Omega: ArrayLike, xi: float = 0.0
) -> float | FloatArray:
    """Spectral radius ``rho(Omega, xi)`` of the amplification matrix (vectorised)."""
    return _vectorised(scheme, Omega, xi, "spectral_radius")


def period_elongation(
    scheme: NewmarkFamilyScheme, Omega: ArrayLike, xi: float = 0.0
) -> float | FloatArray:
    """Relative period elongation ``(T_bar - T)/T`` (vectorised; ``nan`` where roots are real)."""
    return _vectorised(scheme, Omega, xi, "period_elongation")


def algorithmic_damping_ratio(
    scheme: NewmarkFamilyScheme, Omega: ArrayLike, xi: float = 0.0
) -> float | FloatArray:
    """Algorithmic damping ratio ``xi_bar = -ln|lambda| / Omega_bar`` (vectorised)."""
    return _vectorised(scheme, Omega, xi, "algorithmic_damping")


def amplitude_decay_per_cycle(
    scheme: NewmarkFamilyScheme, Omega: ArrayLike, xi: float = 0.0
) -> float | FloatArray:
    """Relative amplitude loss per numerical cycle ``1 - exp(-2 pi xi_bar)`` (vectorised)."""
    return _vectorised(scheme, Omega, xi, "amplitude_decay")


def average_acceleration_period_ratio(Omega: ArrayLike) -> float | FloatArray:
    """``T_bar/T = Omega / (2 arctan(Omega/2))`` of the average-acceleration rule (Hughes §9.1).

    Equals 1 at ``Omega = 0`` (limit).
    """
    w_dt = _omega_array(Omega)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(w_dt > 0.0, w_dt / (2.0 * np.arctan(w_dt / 2.0)), 1.0)
    return float(out) if out.ndim == 0 else out


def average_acceleration_period_elongation(dt_over_period: ArrayLike) -> float | FloatArray:
    """``(T_bar - T)/T`` of the average-acceleration rule at ``dt/T`` (0.032075 at 0.1)."""
    ratio = average_acceleration_period_ratio(omega_dt(dt_over_period))
    return ratio - 1.0


def central_difference_period_ratio(Omega: ArrayLike) -> float | FloatArray:
    """``T_bar/T = Omega / (2 arcsin(Omega/2))`` of the central difference method, ``Omega < 2``.

    (Hughes §9.1; a period *shortening*.) ``nan`` for ``Omega >= 2`` (unstable).
    """
    w_dt = _omega_array(Omega)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(
            w_dt >= 2.0,
            np.nan,
            np.where(w_dt > 0.0, w_dt / (2.0 * np.arcsin(np.minimum(w_dt, 2.0) / 2.0)), 1.0),
        )
    return float(out) if out.ndim == 0 else out


def hht_spectral_radius_at_infinity(alpha: float) -> float:
    """``rho_inf = (1 + alpha)/(1 - alpha)`` of HHT-alpha (Hilber, Hughes & Taylor 1977)."""
    a = float(alpha)
    return (1.0 + a) / (1.0 - a)


def fit_principal_root(u: ArrayLike, order: int = 3, skip: int = 0) -> complex:
    """Principal root measured from a simulated free-vibration displacement history.

    A free vibration of a 3-state one-step method satisfies the linear recurrence given
    by the characteristic polynomial of its amplification matrix (Cayley–Hamilton):
    ``u_{n+1} = c_1 u_n + ... + c_order u_{n-order+1}``. The coefficients are fitted by
    least squares over the history and the root with the largest positive imaginary
    part of ``x^order - c_1 x^(order-1) - ... - c_order`` is returned.

    Parameters
    ----------
    u
        Displacements ``u_0 .. u_N`` at equal steps (``N`` well above ``order``).
    order
        Recurrence order (3 for the Newmark family; 2 suffices for Newmark and the
        central difference method, whose third root is 0).
    skip
        Leading samples to ignore.

    Returns
    -------
    complex
        The principal root (``nan`` if all roots are real).
    """
    x = np.asarray(u, dtype=float)[skip:]
    if x.ndim != 1 or x.size < 3 * order + 1:
        raise InputError(f"need a 1-D history of at least {3 * order + 1} samples, got {x.shape}")
    rows = np.stack([x[order - 1 - j : x.size - 1 - j] for j in range(order)], axis=1)
    rhs = x[order:]
    coef, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    roots = np.roots(np.concatenate([[1.0], -coef]))
    return _principal(roots.astype(complex))
