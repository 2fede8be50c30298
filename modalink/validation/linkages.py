"""Closed-form kinematics of the planar four-bar and the offset slider-crank.

Reference solutions for :mod:`modalink.kinematics`. Planar conventions: points are complex
numbers ``X + iY``, angles are counter-clockwise from +X, so a link of length ``l`` at angle
``θ`` is the vector ``l e^{iθ}``. In a modalink scene drawn in the plane y = 0 with revolute
axes along +y, take ``X = x``, ``Y = −z``: then a counter-clockwise planar angle is a
right-handed rotation about +y (a crank at angle θ puts its pin at ``(a cos θ, 0, −a sin θ)``).

Every function is vectorised over the crank angle.

Four-bar (``a`` crank O2A, ``b`` coupler AB, ``c`` rocker O4B, ``d`` ground O2O4, O2 at the
origin, O4 at ``(d, 0)``): the vector loop ``a e^{iθ2} + b e^{iθ3} − c e^{iθ4} − d = 0``
(Norton [1]_ ch. 4), solved here by intersecting the circle of radius ``b`` about A with the
circle of radius ``c`` about O4 (the geometric closed form of Uicker, Pennock & Shigley [2]_
ch. 2, equivalent to Norton's half-angle solution). Its time derivatives give the velocity
(Norton ch. 6) and acceleration (Norton ch. 7) solutions; written out:

    ω3 = a ω2 sin(θ4 − θ2) / (b sin(θ3 − θ4)),   ω4 = a ω2 sin(θ2 − θ3) / (c sin(θ4 − θ3)),
    α3 = [c ω4² − a α2 sin(θ2 − θ4) − a ω2² cos(θ2 − θ4) − b ω3² cos(θ3 − θ4)] / (b sin(θ3 − θ4)),
    α4 = [a α2 sin(θ2 − θ3) + a ω2² cos(θ2 − θ3) + b ω3² − c ω4² cos(θ4 − θ3)] / (c sin(θ4 − θ3)),

obtained by multiplying the differentiated loop by ``e^{−iθ4}`` and ``e^{−iθ3}`` and taking
imaginary parts.

Offset slider-crank (``a`` crank O2A, ``b`` coupler AB, slider pin B on the line Y = ``offset``,
parallel to X): the loop ``a e^{iθ2} + b e^{iθ3} − x_B − i offset = 0`` (Norton [1]_ chs. 4,
6 and 7, the offset slider-crank). Here the coupler angle θ3 is the direction from A to B
(Norton's θ3 points from B to A and differs by π; ω3 and α3 are the same). The real and
imaginary parts of the loop and of its first two time derivatives give:

    sin θ3 = (offset − a sin θ2) / b,   x_B = a cos θ2 + b cos θ3,
    ω3 = −a ω2 cos θ2 / (b cos θ3),     v_B = −a ω2 sin θ2 − b ω3 sin θ3,
    α3 = [a ω2² sin θ2 − a α2 cos θ2 + b ω3² sin θ3] / (b cos θ3),
    a_B = −a (α2 sin θ2 + ω2² cos θ2) − b (α3 sin θ3 + ω3² cos θ3).

References
----------
.. [1] R. L. Norton, *Design of Machinery*, 5th ed., McGraw-Hill, 2012, ch. 4 (position
   analysis), ch. 6 (velocity analysis), ch. 7 (acceleration analysis).
.. [2] J. J. Uicker, G. R. Pennock, J. E. Shigley, *Theory of Machines and Mechanisms*, 4th ed.,
   Oxford University Press, 2011, ch. 2 (position), ch. 3 (velocity), ch. 4 (acceleration).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError
from modalink.vocabulary import FloatArray

__all__ = [
    "FourBar",
    "SliderCrank",
    "fourbar",
    "fourbar_toggle_angles",
    "grashof",
    "planar_point",
    "slider_crank",
]

ComplexArray = NDArray[np.complex128]
Branch = Literal[1, -1]


@dataclass(frozen=True)
class FourBar:
    """Four-bar kinematics at the given crank angles (arrays of the crank angles' shape).

    Attributes
    ----------
    theta2, omega2, alpha2
        Crank angle (rad), angular velocity, angular acceleration.
    theta3, omega3, alpha3
        Coupler angle (direction A → B) and its rates.
    theta4, omega4, alpha4
        Rocker angle (direction O4 → B) and its rates.
    A, vA, aA, B, vB, aB
        Crank pin A and coupler-rocker pin B: position, velocity, acceleration (complex).
    """

    theta2: FloatArray
    omega2: FloatArray
    alpha2: FloatArray
    theta3: FloatArray
    omega3: FloatArray
    alpha3: FloatArray
    theta4: FloatArray
    omega4: FloatArray
    alpha4: FloatArray
    A: ComplexArray
    vA: ComplexArray
    aA: ComplexArray
    B: ComplexArray
    vB: ComplexArray
    aB: ComplexArray


@dataclass(frozen=True)
class SliderCrank:
    """Offset slider-crank kinematics at the given crank angles.

    Attributes
    ----------
    theta2, omega2, alpha2
        Crank angle (rad) and its rates.
    theta3, omega3, alpha3
        Coupler angle (direction A → B) and its rates.
    x, v, acceleration
        Slider pin position along X, its velocity and acceleration.
    A, vA, aA, B, vB, aB
        Crank pin A and slider pin B: position, velocity, acceleration (complex).
    """

    theta2: FloatArray
    omega2: FloatArray
    alpha2: FloatArray
    theta3: FloatArray
    omega3: FloatArray
    alpha3: FloatArray
    x: FloatArray
    v: FloatArray
    acceleration: FloatArray
    A: ComplexArray
    vA: ComplexArray
    aA: ComplexArray
    B: ComplexArray
    vB: ComplexArray
    aB: ComplexArray


def planar_point(
    base: ArrayLike,
    base_velocity: ArrayLike,
    base_acceleration: ArrayLike,
    length: float,
    angle: ArrayLike,
    omega: ArrayLike,
    alpha: ArrayLike,
) -> tuple[ComplexArray, ComplexArray, ComplexArray]:
    """Motion of a point at ``length e^{i angle}`` from a base point of the same rigid link.

    ``z = z0 + l e^{iφ}``, ``ż = ż0 + i ω l e^{iφ}``, ``z̈ = z̈0 + (i α − ω²) l e^{iφ}``
    (relative velocity and acceleration of two points of one rigid link, Norton [1]_ chs. 6
    and 7).

    Parameters
    ----------
    base, base_velocity, base_acceleration
        Motion of the base point (complex).
    length
        Distance from the base point.
    angle, omega, alpha
        Direction of the vector base → point (rad) and the link's ω, α.

    Returns
    -------
    tuple of numpy.ndarray
        Position, velocity, acceleration (complex).
    """
    e = length * np.exp(1j * np.asarray(angle, dtype=float))
    w = np.asarray(omega, dtype=float)
    al = np.asarray(alpha, dtype=float)
    z: ComplexArray = np.asarray(np.asarray(base, dtype=complex) + e, dtype=complex)
    v: ComplexArray = np.asarray(base_velocity, dtype=complex) + 1j * w * e
    acc: ComplexArray = np.asarray(base_acceleration, dtype=complex) + (1j * al - w * w) * e
    return z, v, acc


def _crank(
    a: float, theta2: ArrayLike, omega2: ArrayLike, alpha2: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, ComplexArray, ComplexArray, ComplexArray]:
    t2 = np.asarray(theta2, dtype=float)
    w2 = np.broadcast_to(np.asarray(omega2, dtype=float), t2.shape).copy()
    a2 = np.broadcast_to(np.asarray(alpha2, dtype=float), t2.shape).copy()
    zero = np.zeros(t2.shape, dtype=complex)
    A, vA, aA = planar_point(zero, zero, zero, a, t2, w2, a2)
    return t2, w2, a2, A, vA, aA


def _positive(**lengths: float) -> None:
    for name, value in lengths.items():
        if not np.isfinite(value) or value <= 0.0:
            raise InputError(f"link length {name} must be finite and > 0, got {value!r}")


def grashof(a: float, b: float, c: float, d: float) -> bool:
    """Whether a four-bar satisfies Grashof's condition ``s + l ≤ p + q`` (Norton [1]_ ch. 2).

    Parameters
    ----------
    a, b, c, d
        Crank, coupler, rocker and ground lengths.

    Returns
    -------
    bool
        True if at least one link can turn fully relative to the others.
    """
    s = sorted((a, b, c, d))
    return s[0] + s[3] <= s[1] + s[2]


def fourbar_toggle_angles(a: float, b: float, c: float, d: float) -> FloatArray:
    """Crank angles in (−π, π] at which the crank of a four-bar toggles (cannot turn further).

    The crank pin A is at distance ``f² = a² + d² − 2 a d cos θ2`` from O4; the loop closes
    only for ``|b − c| ≤ f ≤ b + c``, and the limits (coupler and rocker collinear) are
    ``cos θ2 = (a² + d² − (b ± c)²) / (2 a d)`` (toggle positions, Norton [1]_ ch. 4).

    Parameters
    ----------
    a, b, c, d
        Crank, coupler, rocker and ground lengths.

    Returns
    -------
    numpy.ndarray
        Sorted toggle angles (rad); empty if the crank turns fully.
    """
    _positive(a=a, b=b, c=c, d=d)
    out: list[float] = []
    for f in (b + c, abs(b - c)):
        cos_t = (a * a + d * d - f * f) / (2.0 * a * d)
        if -1.0 < cos_t < 1.0:
            t = float(np.arccos(cos_t))
            out += [t, -t]
    return np.array(sorted(out))


def fourbar(
    a: float,
    b: float,
    c: float,
    d: float,
    theta2: ArrayLike,
    omega2: ArrayLike = 0.0,
    alpha2: ArrayLike = 0.0,
    branch: Branch = 1,
) -> FourBar:
    """Positions, velocities and accelerations of a planar four-bar driven by its crank.

    Parameters
    ----------
    a, b, c, d
        Crank O2A, coupler AB, rocker O4B and ground O2O4 lengths (O2 = 0, O4 = d).
    theta2, omega2, alpha2
        Crank angle (rad), angular velocity and acceleration (scalars or arrays).
    branch
        Assembly branch: ``+1`` puts B to the left of the directed line A → O4 (the open,
        non-crossed circuit when A is above the ground line), ``−1`` to its right.

    Returns
    -------
    FourBar

    Raises
    ------
    InputError
        If a length is not positive or the loop cannot close at some crank angle.
    """
    _positive(a=a, b=b, c=c, d=d)
    if branch not in (1, -1):
        raise InputError(f"branch must be +1 or -1, got {branch!r}")
    t2, w2, a2, A, vA, aA = _crank(a, theta2, omega2, alpha2)
    f = d - A  # A -> O4
    r = np.abs(f)
    cos_beta = (b * b + r * r - c * c) / (2.0 * b * r)
    if np.any(np.abs(cos_beta) > 1.0):
        bad = np.degrees(np.atleast_1d(t2)[np.atleast_1d(np.abs(cos_beta) > 1.0)])
        raise InputError(
            f"the four-bar ({a}, {b}, {c}, {d}) cannot be assembled at crank angles "
            f"{bad[:5].tolist()} deg"
        )
    t3 = np.angle(f) + branch * np.arccos(cos_beta)
    B = A + b * np.exp(1j * t3)
    t4 = np.angle(B - d)
    w3 = a * w2 * np.sin(t4 - t2) / (b * np.sin(t3 - t4))
    w4 = a * w2 * np.sin(t2 - t3) / (c * np.sin(t4 - t3))
    al3 = (
        c * w4**2
        - a * a2 * np.sin(t2 - t4)
        - a * w2**2 * np.cos(t2 - t4)
        - b * w3**2 * np.cos(t3 - t4)
    ) / (b * np.sin(t3 - t4))
    al4 = (
        a * a2 * np.sin(t2 - t3)
        + a * w2**2 * np.cos(t2 - t3)
        + b * w3**2
        - c * w4**2 * np.cos(t4 - t3)
    ) / (c * np.sin(t4 - t3))
    _, vB, aB = planar_point(A, vA, aA, b, t3, w3, al3)
    return FourBar(
        theta2=t2,
        omega2=w2,
        alpha2=a2,
        theta3=t3,
        omega3=w3,
        alpha3=al3,
        theta4=t4,
        omega4=w4,
        alpha4=al4,
        A=A,
        vA=vA,
        aA=aA,
        B=B,
        vB=vB,
        aB=aB,
    )


def slider_crank(
    a: float,
    b: float,
    offset: float,
    theta2: ArrayLike,
    omega2: ArrayLike = 0.0,
    alpha2: ArrayLike = 0.0,
    branch: Branch = 1,
) -> SliderCrank:
    """Positions, velocities and accelerations of an offset slider-crank.

    Parameters
    ----------
    a, b
        Crank O2A and coupler AB lengths (O2 at the origin).
    offset
        Y of the slider line (parallel to X).
    theta2, omega2, alpha2
        Crank angle (rad), angular velocity and acceleration.
    branch
        ``+1``: the slider is on the +X side of the crank pin (cos θ3 > 0); ``−1``: on the
        −X side.

    Returns
    -------
    SliderCrank

    Raises
    ------
    InputError
        If a length is not positive or the coupler cannot reach the slider line.
    """
    _positive(a=a, b=b)
    if branch not in (1, -1):
        raise InputError(f"branch must be +1 or -1, got {branch!r}")
    t2, w2, a2, A, vA, aA = _crank(a, theta2, omega2, alpha2)
    sin3 = (offset - a * np.sin(t2)) / b
    if np.any(np.abs(sin3) > 1.0):
        raise InputError(
            f"the coupler b = {b} cannot reach the slider line Y = {offset} from the crank "
            f"a = {a} at every crank angle"
        )
    cos3 = branch * np.sqrt(1.0 - sin3 * sin3)
    t3 = np.arctan2(sin3, cos3)
    x = a * np.cos(t2) + b * cos3
    w3 = -a * w2 * np.cos(t2) / (b * cos3)
    v = -a * w2 * np.sin(t2) - b * w3 * sin3
    al3 = (a * w2**2 * np.sin(t2) - a * a2 * np.cos(t2) + b * w3**2 * sin3) / (b * cos3)
    acc = -a * (a2 * np.sin(t2) + w2**2 * np.cos(t2)) - b * (al3 * sin3 + w3**2 * cos3)
    B: ComplexArray = np.asarray(x + 1j * offset, dtype=complex)
    return SliderCrank(
        theta2=t2,
        omega2=w2,
        alpha2=a2,
        theta3=t3,
        omega3=w3,
        alpha3=al3,
        x=x,
        v=v,
        acceleration=acc,
        A=A,
        vA=vA,
        aA=aA,
        B=B,
        vB=np.asarray(v, dtype=complex),
        aB=np.asarray(acc, dtype=complex),
    )
