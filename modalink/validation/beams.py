"""Analytic reference solutions for uniform beams, used to validate the finite elements.

Natural frequencies (Euler–Bernoulli for five end conditions, Timoshenko cantilever, torsion
and axial bars), static tip responses of cantilevers, and internal forces and extreme-fibre
stresses of a cantilever, a fixed–fixed beam and a three-hinged portal frame. Every root is
computed here, by a sign-change sweep of the characteristic function followed by
:func:`scipy.optimize.brentq`; no root is typed in.

References
----------
.. [1] R. D. Blevins, *Formulas for Natural Frequency and Mode Shape*, Van Nostrand Reinhold,
   1979, Table 8-1 (single-span Euler–Bernoulli beams).
.. [2] T. C. Huang, "The effect of rotatory inertia and of shear deformation on the frequency
   and normal mode equations of uniform beams with simple end conditions", *J. Appl. Mech.*
   28 (1961) 579–584.
.. [3] S. M. Han, H. Benaroya, T. Wei, "Dynamics of transversely vibrating beams using four
   engineering theories", *J. Sound Vib.* 225(5) (1999) 935–988.
.. [4] W. C. Young, R. G. Budynas, *Roark's Formulas for Stress and Strain*, 7th ed.,
   McGraw-Hill, 2002, Table 8.1 (cantilever end load and end moment). The shear deflection
   ``PL/(κGA)`` is the shear strain ``V/(κGA)`` integrated over the length.
.. [5] S. S. Rao, *Vibration of Continuous Systems*, Wiley, 2007, chapters on the
   longitudinal vibration of bars and the torsional vibration of shafts (fixed-free:
   ``ω_k = (2k − 1)πc/(2L)``, ``c = sqrt(E/ρ)`` or ``sqrt(GJ/(ρIp))``).
.. [6] J. M. Gere, B. J. Goodno, *Mechanics of Materials*, 8th ed., Cengage, 2013: shear
   force and bending moment of a cantilever by statics (ch. 4), normal stress
   ``σ = N/A + M_y z/I_y − M_z y/I_z`` of a doubly symmetric section under axial force and
   bending about both axes (ch. 6, inclined loads; ch. 8, combined loadings), and the
   bending of a circular section about the resultant moment.
.. [7] R. C. Hibbeler, *Structural Analysis*, 8th ed., Pearson, 2012, ch. 2 and 4: the
   three-hinged portal frame is statically determinate; its reactions follow from the three
   equilibrium equations and the zero moment at the crown hinge.
.. [8] A. Kleinlogel, *Rigid Frame Formulas*, F. Ungar, 1958 (translated from *Rahmenformeln*):
   the single-bay portal with fixed column bases under a horizontal load at the girder, with
   ``k = (I_girder / I_column)(h / span)``; members axially rigid (the same result follows from
   the slope-deflection equations of the antisymmetric sway).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, NamedTuple, get_args

import numpy as np
from scipy.optimize import brentq

from modalink.exceptions import ConvergenceError, InputError
from modalink.vocabulary import FloatArray

__all__ = [
    "BoundaryCondition",
    "FixedFixedPointLoad",
    "PortalMoments",
    "PortalReactions",
    "SectionResultant",
    "TipResponse",
    "axial_frequencies_clamped_free",
    "cantilever_tip_axial",
    "cantilever_tip_force",
    "cantilever_tip_moment",
    "cantilever_section_forces",
    "cantilever_tip_torque",
    "euler_bernoulli_characteristic",
    "euler_bernoulli_frequencies",
    "euler_bernoulli_roots",
    "fixed_base_portal_lateral",
    "fixed_fixed_point_load",
    "rectangle_extreme_stress",
    "round_extreme_stress",
    "timoshenko_characteristic_clamped_free",
    "timoshenko_cutoff_frequency",
    "timoshenko_frequencies_clamped_free",
    "three_hinged_portal_lateral",
    "torsion_frequencies_clamped_free",
]

BoundaryCondition = Literal[
    "clamped-free", "clamped-clamped", "pinned-pinned", "free-free", "clamped-pinned"
]


#: Sweep step of the root search, in radians of the (dominant) wave phase βL.
_SWEEP_STEP = math.pi / 32.0


class TipResponse(NamedTuple):
    """Tip response of a cantilever loaded in one bending plane.

    Attributes
    ----------
    deflection
        Tip deflection along the load (m).
    rotation
        Tip slope ``dw/dx`` of the cross-section in the same plane (rad), positive when the
        deflection grows along the beam.
    """

    deflection: float
    rotation: float


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _check_count(n: int) -> None:
    """Raise :class:`InputError` unless ``n`` is a positive integer."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InputError(f"n must be a positive integer, got {n!r}")


def _check_positive(**values: float) -> None:
    """Raise :class:`InputError` for the first value that is not finite and > 0."""
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise InputError(f"{name} must be finite and > 0, got {value!r}")


def _sech(x: FloatArray) -> FloatArray:
    """``1/cosh(x)`` without overflow for large ``|x|``."""
    e = np.exp(-np.abs(x))
    out: FloatArray = 2.0 * e / (1.0 + e * e)
    return out


def _sweep_roots(
    func: Callable[[FloatArray], FloatArray],
    grid: FloatArray,
    n: int,
    what: str,
) -> FloatArray:
    """First ``n`` roots of ``func`` located by sign changes on ``grid``, refined by brentq.

    Parameters
    ----------
    func
        Vectorised real function.
    grid
        Increasing sample points, fine enough that no interval holds two roots.
    n
        Number of roots wanted.
    what
        Description for the error message.

    Returns
    -------
    ndarray, shape (n,)
        The roots in increasing order.

    Raises
    ------
    ConvergenceError
        If fewer than ``n`` sign changes are found on the grid.
    """
    values = func(grid)
    roots: list[float] = []
    exact = values == 0.0
    change = np.signbit(values[:-1]) != np.signbit(values[1:])
    for k in range(grid.size - 1):
        if len(roots) == n:
            break
        if exact[k]:
            roots.append(float(grid[k]))
        elif change[k] and not exact[k + 1]:
            root = brentq(
                lambda t: float(func(np.array([t]))[0]),
                float(grid[k]),
                float(grid[k + 1]),
                xtol=1e-300,
                rtol=4.0 * np.finfo(float).eps,
                maxiter=200,
            )
            roots.append(float(root))
    if len(roots) < n:
        raise ConvergenceError(
            f"found only {len(roots)} of {n} roots of {what} up to {grid[-1]:.6g}",
            partial=np.array(roots),
        )
    return np.array(roots)


# --------------------------------------------------------------------------------------------
# Euler–Bernoulli beams
# --------------------------------------------------------------------------------------------


def euler_bernoulli_characteristic(bc: BoundaryCondition, x: FloatArray) -> FloatArray:
    """Characteristic function of a uniform Euler–Bernoulli beam, overflow-safe.

    The frequency equations of Blevins [1]_ Table 8-1 in the variable ``x = βL``, divided by
    ``cosh x`` (or ``sinh x``) so that they stay bounded for large roots:

    * clamped-free: ``cos x cosh x + 1 = 0`` → ``cos x + sech x``;
    * clamped-clamped and free-free: ``cos x cosh x − 1 = 0`` → ``cos x − sech x``;
    * pinned-pinned: ``sin x sinh x = 0`` → ``sin x``;
    * clamped-pinned: ``tan x = tanh x`` → ``sin x − cos x tanh x``.

    Parameters
    ----------
    bc
        End conditions, node at ``x = 0`` first.
    x
        Values of ``βL`` (>= 0).

    Returns
    -------
    ndarray
        The function values, shape of ``x``.
    """
    xs = np.asarray(x, dtype=np.float64)
    if bc == "clamped-free":
        out: FloatArray = np.cos(xs) + _sech(xs)
    elif bc in ("clamped-clamped", "free-free"):
        out = np.cos(xs) - _sech(xs)
    elif bc == "pinned-pinned":
        out = np.sin(xs)
    elif bc == "clamped-pinned":
        out = np.sin(xs) - np.cos(xs) * np.tanh(xs)
    else:
        raise InputError(f"bc must be one of {get_args(BoundaryCondition)}, got {bc!r}")
    return out


def euler_bernoulli_roots(bc: BoundaryCondition, n: int) -> FloatArray:
    """First ``n`` positive roots ``βL`` of an Euler–Bernoulli beam's frequency equation.

    Computed by sampling :func:`euler_bernoulli_characteristic` with step π/32 on
    ``(0, (n + 1) π]`` and refining each sign change with :func:`scipy.optimize.brentq`
    (relative accuracy ~1e-15). The zero roots (rigid-body modes of the free-free beam, the
    trivial root of the others) are excluded. For every listed end condition the k-th
    root lies below ``(k + 1) π`` (Blevins [1]_ Table 8-1), so the sweep range suffices.

    Parameters
    ----------
    bc
        ``"clamped-free"``, ``"clamped-clamped"``, ``"pinned-pinned"``, ``"free-free"`` or
        ``"clamped-pinned"``.
    n
        Number of roots (>= 1).

    Returns
    -------
    ndarray, shape (n,)
        ``β_k L`` for k = 1..n, increasing.

    Raises
    ------
    InputError
        For an unknown ``bc`` or ``n < 1``.
    """
    if bc not in get_args(BoundaryCondition):
        raise InputError(f"bc must be one of {get_args(BoundaryCondition)}, got {bc!r}")
    _check_count(n)
    count = int(math.ceil((n + 1) * math.pi / _SWEEP_STEP)) + 1
    # offset by half a step so that no sample falls on an exact multiple of π/32
    grid = (np.arange(count, dtype=np.float64) + 0.5) * _SWEEP_STEP
    return _sweep_roots(
        lambda x: euler_bernoulli_characteristic(bc, x), grid, n, f"the {bc} beam equation"
    )


def euler_bernoulli_frequencies(
    bc: BoundaryCondition,
    n: int,
    E: float,
    I: float,  # noqa: E741
    rho: float,
    A: float,
    L: float,
) -> FloatArray:
    """First ``n`` natural circular frequencies of a uniform Euler–Bernoulli beam.

    ``ω_k = (β_k L)² / L² · sqrt(E I / (ρ A))`` (Blevins [1]_ Table 8-1).

    Parameters
    ----------
    bc
        End conditions, see :func:`euler_bernoulli_roots`.
    n
        Number of frequencies.
    E, I, rho, A, L
        Young's modulus, second moment of area, density, area and length (all > 0).

    Returns
    -------
    ndarray, shape (n,)
        ω_k in rad/s.
    """
    _check_positive(E=E, I=I, rho=rho, A=A, L=L)
    roots = euler_bernoulli_roots(bc, n)
    out: FloatArray = roots**2 / L**2 * math.sqrt(E * I / (rho * A))
    return out


# --------------------------------------------------------------------------------------------
# bars
# --------------------------------------------------------------------------------------------


def torsion_frequencies_clamped_free(
    n: int, G: float, J: float, rho: float, Ip: float, L: float
) -> FloatArray:
    """Torsional natural frequencies of a uniform clamped-free shaft.

    ``ω_k = (2k − 1) π / (2L) · sqrt(G J / (ρ Ip))`` rad/s, i.e.
    ``f_k = (2k − 1)/(4L) · sqrt(G J / (ρ Ip))`` Hz (Rao [5]_).

    Parameters
    ----------
    n
        Number of frequencies.
    G, J, rho, Ip, L
        Shear modulus, torsion constant, density, polar moment and length (all > 0).

    Returns
    -------
    ndarray, shape (n,)
        ω_k in rad/s.
    """
    _check_count(n)
    _check_positive(G=G, J=J, rho=rho, Ip=Ip, L=L)
    k = np.arange(1, n + 1, dtype=np.float64)
    out: FloatArray = (2.0 * k - 1.0) * math.pi / (2.0 * L) * math.sqrt(G * J / (rho * Ip))
    return out


def axial_frequencies_clamped_free(n: int, E: float, rho: float, L: float) -> FloatArray:
    """Axial natural frequencies of a uniform clamped-free bar.

    ``ω_k = (2k − 1) π / (2L) · sqrt(E / ρ)`` rad/s (Rao [5]_).

    Parameters
    ----------
    n
        Number of frequencies.
    E, rho, L
        Young's modulus, density and length (all > 0).

    Returns
    -------
    ndarray, shape (n,)
        ω_k in rad/s.
    """
    _check_count(n)
    _check_positive(E=E, rho=rho, L=L)
    k = np.arange(1, n + 1, dtype=np.float64)
    out: FloatArray = (2.0 * k - 1.0) * math.pi / (2.0 * L) * math.sqrt(E / rho)
    return out


# --------------------------------------------------------------------------------------------
# Timoshenko cantilever
# --------------------------------------------------------------------------------------------


def timoshenko_cutoff_frequency(
    G: float,
    rho: float,
    I: float,  # noqa: E741
    kappa_A: float,
) -> float:
    """Cut-off circular frequency of the Timoshenko second spectrum, ``sqrt(κGA/(ρI))``.

    Parameters
    ----------
    G, rho, I, kappa_A
        Shear modulus, density, second moment and shear area ``κA`` (all > 0).

    Returns
    -------
    float
        ω_c in rad/s.
    """
    _check_positive(G=G, rho=rho, I=I, kappa_A=kappa_A)
    return math.sqrt(G * kappa_A / (rho * I))


def _timoshenko_wavenumbers(
    omega: FloatArray,
    E: float,
    G: float,
    rho: float,
    A: float,
    I: float,  # noqa: E741
    kappa_A: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed ``α²``, ``β²`` and ``σ`` of the Timoshenko beam at frequencies ``omega``.

    The solutions ``e^{λx}`` of ``κGA(w'' − θ') + ρAω² w = 0``,
    ``EIθ'' + κGA(w' − θ) + ρIω² θ = 0`` have ``λ⁴ + P λ² − Q = 0`` with
    ``P = ω²(ρ/E + ρA/(κGA))``, ``Q = (ρAω²/EI)(1 − ρIω²/(κGA))``. The roots are
    ``λ² = α²`` (signed: > 0 below the cut-off, < 0 above) and ``λ² = −β²`` (β² > 0).
    ``σ = ρAω²/(κGA)``.
    """
    w2 = omega * omega
    P = w2 * (rho / E + rho * A / (G * kappa_A))
    Q = rho * A * w2 / (E * I) * (1.0 - rho * I * w2 / (G * kappa_A))
    beta2 = 0.5 * (P + np.sqrt(P * P + 4.0 * Q))
    alpha2 = Q / beta2  # product of the roots, free of cancellation
    sigma = rho * A * w2 / (G * kappa_A)
    return alpha2, beta2, sigma


def timoshenko_characteristic_clamped_free(
    omega: FloatArray,
    E: float,
    G: float,
    rho: float,
    A: float,
    I: float,  # noqa: E741
    kappa_A: float,
    L: float,
) -> FloatArray:
    """Frequency function of a uniform Timoshenko cantilever, bounded and continuous.

    With ``w = C₁ ch(αx) + C₂ sh(αx) + C₃ cos βx + C₄ sin βx`` and the section rotation
    ``θ`` that goes with it, the clamped (``w = θ = 0``) and free (``EIθ' = 0``,
    ``κGA(w' − θ) = 0``) end conditions give the determinant (derived as in Huang [2]_ and
    Han et al. [3]_, written here with ``X = α² + σ``, ``Y = β² − σ``)::

        F = 2XY + C_α cos βL (X² + Y²) − XY (β² − α²) S_α sin(βL)/β,

    where ``C_α = cosh αL``, ``S_α = sinh(αL)/α`` below the cut-off (``α² > 0``) and their
    analytic continuations ``cos``, ``sin(|α| L)/|α|`` above it. It reduces to
    ``2α⁴ (1 + cos βL cosh βL)`` in the Euler–Bernoulli limit. The value returned is
    ``F / ((X² + Y²) max(C_α, 1))``: the sign is unchanged and it stays bounded.

    Parameters
    ----------
    omega
        Circular frequencies (> 0).
    E, G, rho, A, I, kappa_A, L
        Young's and shear moduli, density, area, second moment, shear area ``κA``, length.

    Returns
    -------
    ndarray
        The scaled determinant, shape of ``omega``.
    """
    om = np.asarray(omega, dtype=np.float64)
    alpha2, beta2, sigma = _timoshenko_wavenumbers(om, E, G, rho, A, I, kappa_A)
    beta = np.sqrt(beta2)
    X = alpha2 + sigma
    Y = beta2 - sigma
    norm = X * X + Y * Y
    a = np.sqrt(np.abs(alpha2))
    aL = a * L
    below = alpha2 >= 0.0
    # below the cut-off: divide by cosh αL;  1/cosh, and tanh(αL)/α (→ L as α → 0)
    safe_aL = np.where(aL > 0.0, aL, 1.0)
    inv_c = _sech(aL)
    t_over_a = np.where(aL > 0.0, np.tanh(aL) / safe_aL, 1.0) * L
    # above the cut-off: cos |α|L and sin(|α|L)/|α|, no scaling needed
    c_above = np.cos(aL)
    s_above = L * np.sinc(aL / math.pi)
    scale_c = np.where(below, 1.0, c_above)  # C_α / max(C_α, 1)
    scale_s = np.where(below, t_over_a, s_above)  # S_α / max(C_α, 1)
    scale_1 = np.where(below, inv_c, 1.0)  # 1 / max(C_α, 1)
    F = (
        2.0 * X * Y * scale_1
        + scale_c * np.cos(beta * L) * norm
        - X * Y * (beta2 - alpha2) * scale_s * np.sin(beta * L) / beta
    )
    out: FloatArray = F / norm
    return out


def timoshenko_frequencies_clamped_free(
    n: int,
    E: float,
    G: float,
    rho: float,
    A: float,
    I: float,  # noqa: E741
    kappa_A: float,
    L: float,
) -> FloatArray:
    """First ``n`` bending natural frequencies of a uniform Timoshenko cantilever.

    Roots of :func:`timoshenko_characteristic_clamped_free` (Huang [2]_, Han et al. [3]_),
    found by a sign-change sweep over ω followed by :func:`scipy.optimize.brentq`.

    Regimes covered: both. Below the cut-off ``ω_c = sqrt(κGA/(ρI))`` the equation has the
    ``cosh``/``cos`` form; above it (the "second spectrum") both wave numbers are real and
    the continuation ``cos``/``cos`` form is used; the function is continuous through
    ``ω_c``. The sweep samples ω so that neither ``βL`` nor ``|α|L`` advances by more than
    π/32 between samples; above the cut-off, two roots (one from each branch) closer than
    that resolution would be missed — this does not happen for ordinary sections, and the
    tests cross-check the count against a fine finite-element model. Only frequencies up to
    the n-th Euler–Bernoulli frequency are searched, which bounds the n-th Timoshenko
    frequency (Rayleigh's principle: the Euler–Bernoulli beam is the Timoshenko beam with
    shear strain constrained to zero and rotary inertia removed).

    Parameters
    ----------
    n
        Number of frequencies (>= 1).
    E, G, rho, A, I
        Young's and shear moduli, density, area, second moment (all > 0).
    kappa_A
        Shear area ``κA`` (> 0).
    L
        Length (> 0).

    Returns
    -------
    ndarray, shape (n,)
        ω_k in rad/s, increasing.

    Raises
    ------
    ConvergenceError
        If fewer than ``n`` roots are found below the Euler–Bernoulli bound.
    """
    _check_count(n)
    _check_positive(E=E, G=G, rho=rho, A=A, I=I, kappa_A=kappa_A, L=L)
    omega_max = float(euler_bernoulli_frequencies("clamped-free", n, E, I, rho, A, L)[-1])
    omega_max *= 1.0 + 1e-9
    # Phases βL and |α|L are monotone in ω; sampling uniformly in sqrt(ω) keeps their
    # increments within a factor 2 of the mean (β ∝ sqrt ω low down, ∝ ω high up).
    alpha2, beta2, _ = _timoshenko_wavenumbers(np.array([omega_max]), E, G, rho, A, I, kappa_A)
    phase_max = L * (math.sqrt(float(beta2[0])) + math.sqrt(abs(float(alpha2[0]))))
    count = 2 * int(math.ceil(phase_max / _SWEEP_STEP)) + 64
    grid = np.sqrt(omega_max) * (np.arange(1, count + 1, dtype=np.float64) / count)
    grid = grid * grid
    return _sweep_roots(
        lambda om: timoshenko_characteristic_clamped_free(om, E, G, rho, A, I, kappa_A, L),
        grid,
        n,
        "the Timoshenko cantilever equation",
    )


# --------------------------------------------------------------------------------------------
# statics
# --------------------------------------------------------------------------------------------


def cantilever_tip_force(
    P: float,
    E: float,
    I: float,  # noqa: E741
    L: float,
    G: float | None = None,
    kappa_A: float | None = None,
) -> TipResponse:
    """Tip response of a cantilever under a transverse end force.

    Euler–Bernoulli: deflection ``PL³/(3EI)``, slope ``PL²/(2EI)`` (Roark [4]_).
    With ``G`` and ``kappa_A`` given (Timoshenko beam) the shear deflection ``PL/(κGA)`` is
    added; the section rotation is unchanged, since it follows from the bending moment alone.

    Parameters
    ----------
    P
        End force (N), any sign.
    E, I, L
        Young's modulus, second moment, length (> 0).
    G, kappa_A
        Shear modulus and shear area ``κA`` for the Timoshenko beam; both or neither.

    Returns
    -------
    TipResponse
        ``(deflection, rotation)``.

    Raises
    ------
    InputError
        For a non-positive property, or only one of ``G`` and ``kappa_A``.
    """
    _check_positive(E=E, I=I, L=L)
    deflection = P * L**3 / (3.0 * E * I)
    if (G is None) != (kappa_A is None):
        raise InputError(f"give both G and kappa_A or neither, got G={G!r}, kappa_A={kappa_A!r}")
    if G is not None and kappa_A is not None:
        _check_positive(G=G, kappa_A=kappa_A)
        deflection += P * L / (G * kappa_A)
    return TipResponse(deflection, P * L**2 / (2.0 * E * I))


def cantilever_tip_moment(
    M: float,
    E: float,
    I: float,  # noqa: E741
    L: float,
) -> TipResponse:
    """Tip response of a cantilever under an end bending moment.

    Deflection ``ML²/(2EI)``, slope ``ML/(EI)`` (Roark [4]_); the same for the
    Timoshenko beam (no shear force). ``M`` is positive when it bends the beam towards the
    positive deflection.

    Parameters
    ----------
    M
        End moment (N m).
    E, I, L
        Young's modulus, second moment, length (> 0).

    Returns
    -------
    TipResponse
        ``(deflection, rotation)``.
    """
    _check_positive(E=E, I=I, L=L)
    return TipResponse(M * L**2 / (2.0 * E * I), M * L / (E * I))


def cantilever_tip_torque(T: float, G: float, J: float, L: float) -> float:
    """Tip twist ``TL/(GJ)`` (rad) of a shaft clamped at one end under an end torque."""
    _check_positive(G=G, J=J, L=L)
    return T * L / (G * J)


def cantilever_tip_axial(P: float, E: float, A: float, L: float) -> float:
    """Tip elongation ``PL/(EA)`` (m) of a bar clamped at one end under an end axial force."""
    _check_positive(E=E, A=A, L=L)
    return P * L / (E * A)


# --------------------------------------------------------------------------------------------
# internal forces and extreme-fibre stresses
# --------------------------------------------------------------------------------------------


class SectionResultant(NamedTuple):
    """Internal forces at a cut of a straight member along local ``x``.

    The resultant that the part beyond the cut (larger ``x``) applies to the part before it,
    components along the local axes: ``N`` (tension positive), shears ``Vy``, ``Vz``, twisting
    moment ``T`` and bending moments ``My``, ``Mz`` as right-handed vector components.
    """

    N: float
    Vy: float
    Vz: float
    T: float
    My: float
    Mz: float


def cantilever_section_forces(
    force: tuple[float, float, float],
    moment: tuple[float, float, float],
    L: float,
    x: float,
) -> SectionResultant:
    """Internal forces at ``x`` of a cantilever clamped at ``x = 0``, loaded at its tip ``x = L``.

    By statics of the part beyond the cut (Gere & Goodno [6]_, ch. 4): the resultant is the
    tip force ``F`` and the tip moment ``C`` plus the moment of ``F`` about the cut,
    ``(L − x) e_x × F = (L − x) (0, −F_z, F_y)``. So ``N = F_x``, ``V = (F_y, F_z)``,
    ``T = C_x``, ``M_y = C_y − (L − x) F_z`` and ``M_z = C_z + (L − x) F_y``; at the root
    ``|M| = L |F_⊥|`` and at the tip only ``C``.

    Parameters
    ----------
    force, moment
        Tip force (N) and moment (N m), local axes of the beam.
    L
        Length (> 0).
    x
        Position of the cut, ``0 <= x <= L``.

    Returns
    -------
    SectionResultant
    """
    _check_positive(L=L)
    if not 0.0 <= x <= L:
        raise InputError(f"x must lie in [0, L] = [0, {L!r}], got {x!r}")
    fx, fy, fz = (float(v) for v in force)
    cx, cy, cz = (float(v) for v in moment)
    arm = L - x
    return SectionResultant(fx, fy, fz, cx, cy - arm * fz, cz + arm * fy)


def rectangle_extreme_stress(
    N: float,
    My: float,
    Mz: float,
    width: float,
    height: float,
) -> float:
    """Largest ``|σ|`` over a ``width × height`` rectangle: ``|N|/A + |M_y|/W_y + |M_z|/W_z``.

    ``σ = N/A + M_y z/I_y − M_z y/I_z`` (Gere & Goodno [6]_) is linear over the section, so its
    largest magnitude is at a corner, the one where the three terms share a sign;
    ``W_y = width height²/6`` (bending about y, width along y), ``W_z = height width²/6``.
    """
    _check_positive(width=width, height=height)
    area = width * height
    wy = width * height**2 / 6.0
    wz = height * width**2 / 6.0
    return abs(N) / area + abs(My) / wy + abs(Mz) / wz


def round_extreme_stress(
    N: float,
    My: float,
    Mz: float,
    outer_diameter: float,
    thickness: float | None = None,
) -> float:
    """Largest ``|σ|`` over a circle or tube: ``|N|/A + sqrt(M_y² + M_z²)/W``.

    A round section bends about the resultant moment (every axis is a principal axis), so the
    extreme fibre is the point of the outer circle furthest from that axis (Gere & Goodno
    [6]_); ``W = I / r_o`` with ``I = π (r_o⁴ − r_i⁴)/4``. ``thickness`` ``None``: solid.
    """
    _check_positive(outer_diameter=outer_diameter)
    ro = outer_diameter / 2.0
    ri = 0.0 if thickness is None else ro - thickness
    if not 0.0 <= ri < ro:
        raise InputError(f"thickness must lie in (0, {ro!r}], got {thickness!r}")
    area = math.pi * (ro**2 - ri**2)
    inertia = math.pi * (ro**4 - ri**4) / 4.0
    return abs(N) / area + math.hypot(My, Mz) * ro / inertia


class FixedFixedPointLoad(NamedTuple):
    """Reactions of a beam fixed at both ends under a transverse point load.

    Attributes
    ----------
    R_left, R_right
        Support reactions (N), opposite to the load, summing to ``P``.
    M_left, M_right
        Fixed-end moments (N m, magnitudes; hogging).
    M_load
        Bending moment under the load (N m, magnitude; sagging).
    """

    R_left: float
    R_right: float
    M_left: float
    M_right: float
    M_load: float


def fixed_fixed_point_load(P: float, L: float, a: float) -> FixedFixedPointLoad:
    """Reactions and moments of a fixed–fixed beam with a point load ``P`` at ``a`` from the left.

    With ``b = L − a`` (Roark [4]_, Table 8.1, concentrated intermediate load with both ends
    fixed; Gere & Goodno [6]_, statically indeterminate beams): ``M_left = P a b²/L²``,
    ``M_right = P a² b/L²``, ``R_left = P b² (3a + b)/L³``, ``R_right = P a² (a + 3b)/L³``, and
    under the load ``M = R_left a − M_left``. At mid-span every moment is ``PL/8`` and each
    reaction ``P/2``. Euler–Bernoulli; shear deformation changes the moments unless
    ``a = L/2`` (by symmetry the slope under the load is zero either way).

    Parameters
    ----------
    P
        Load magnitude (N, >= 0 by convention; the results scale with it).
    L
        Span (> 0).
    a
        Distance of the load from the left end, ``0 < a < L``.

    Returns
    -------
    FixedFixedPointLoad
    """
    _check_positive(L=L)
    if not 0.0 < a < L:
        raise InputError(f"a must lie in (0, L) = (0, {L!r}), got {a!r}")
    b = L - a
    m_left = P * a * b**2 / L**2
    m_right = P * a**2 * b / L**2
    r_left = P * b**2 * (3.0 * a + b) / L**3
    r_right = P * a**2 * (a + 3.0 * b) / L**3
    return FixedFixedPointLoad(r_left, r_right, m_left, m_right, r_left * a - m_left)


class PortalReactions(NamedTuple):
    """Support reactions of a portal frame in its plane (x horizontal, y up).

    Attributes
    ----------
    Hx_left, Vy_left, Hx_right, Vy_right
        Horizontal and vertical reaction forces at the left and right column bases (N).
    M_knee
        Bending moment magnitude at both knees (column tops) (N m).
    """

    Hx_left: float
    Vy_left: float
    Hx_right: float
    Vy_right: float
    M_knee: float


def three_hinged_portal_lateral(H: float, h: float, span: float) -> PortalReactions:
    """Three-hinged portal (pinned bases, crown hinge at mid-span) under a lateral load.

    Columns of height ``h`` at ``x = 0`` and ``x = span``, the beam at ``y = h`` with a hinge at
    ``x = span/2``, a horizontal load ``H`` (along ``+x``) at the top of the left column. The
    frame is statically determinate (Hibbeler [7]_): moments about the left base give
    ``V_right = H h / span = −V_left``; the zero moment at the crown hinge of the right half
    gives ``H_right = −V_right span / (2h) = −H/2``, so ``H_left = −H/2``; the knee moments are
    ``H h / 2``. The results do not depend on the members' stiffness.

    Parameters
    ----------
    H
        Lateral load (N).
    h, span
        Column height and beam span (> 0).

    Returns
    -------
    PortalReactions
    """
    _check_positive(h=h, span=span)
    v = H * h / span
    return PortalReactions(-H / 2.0, -v, -H / 2.0, v, abs(H) * h / 2.0)


class PortalMoments(NamedTuple):
    """Bending moments and member forces of a fixed-base portal under a lateral load.

    Attributes
    ----------
    M_base
        Moment magnitude at each column base (N m).
    M_top
        Moment magnitude at each column top, equal to the girder's end moments (N m).
    V_column
        Shear in each column, ``H/2`` (N).
    N_column
        Axial force magnitude in each column (tension in the loaded one), ``2 M_top / span``.
    """

    M_base: float
    M_top: float
    V_column: float
    N_column: float


def fixed_base_portal_lateral(
    H: float, h: float, span: float, I_column: float, I_girder: float
) -> PortalMoments:
    """Fixed-base single-bay portal, horizontal load ``H`` at the girder (Kleinlogel [8]_).

    With ``k = (I_girder / I_column)(h / span)``: ``M_base = (H h / 2)(3k + 1)/(6k + 1)``,
    ``M_top = (H h / 2) 3k/(6k + 1)``; each column carries ``H/2`` of shear, so
    ``M_base + M_top = H h / 2``, and the overturning moment is taken by the column axial
    forces ``± 2 M_top / span``. Members are axially rigid (and without shear deformation):
    a finite-element model with axial stiffness ``EA`` differs by ``O(I / (A h²))``.

    Parameters
    ----------
    H
        Lateral load (N).
    h, span
        Column height and girder span (> 0).
    I_column, I_girder
        Second moments of the columns and the girder for in-plane bending (> 0).

    Returns
    -------
    PortalMoments
    """
    _check_positive(h=h, span=span, I_column=I_column, I_girder=I_girder)
    k = I_girder / I_column * h / span
    half = abs(H) * h / 2.0
    m_top = half * 3.0 * k / (6.0 * k + 1.0)
    return PortalMoments(
        half * (3.0 * k + 1.0) / (6.0 * k + 1.0), m_top, abs(H) / 2.0, 2.0 * m_top / span
    )
