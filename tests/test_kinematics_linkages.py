"""The closed-form references of modalink.validation.linkages checked against themselves.

Loop closure (the vector loops of Norton, *Design of Machinery*, chs. 4, 6, 7, quoted in the
module docstring) and central differences of the closed-form positions: a reference that is
used to validate the solver must first be right on its own.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from modalink.exceptions import InputError
from modalink.validation import linkages as lk

THETA = np.radians(np.arange(0.0, 360.0, 7.5))


@pytest.mark.parametrize("branch", [1, -1])
def test_fourbar_closes_its_loop(branch):
    a, b, c, d = 0.1, 0.35, 0.3, 0.4  # crank-rocker: s + l = 0.5 <= p + q = 0.65
    fb = lk.fourbar(a, b, c, d, THETA, 3.0, -2.0, branch=branch)
    # vector loop a e^{iθ2} + b e^{iθ3} − c e^{iθ4} − d = 0 (module docstring)
    loop = a * np.exp(1j * fb.theta2) + b * np.exp(1j * fb.theta3) - c * np.exp(1j * fb.theta4) - d
    # rounding only: each term carries its angle's error (~eps * 2 pi from acos/atan2), exp's
    # (an ulp or two, libm- and SIMD-dependent) and the product's and sum's, so the closure is
    # good to a few eps per unit of loop length; measured 1.6e-16 (0.6 eps x 1.15 m), 16 eps x
    # 1.15 m = 4.1e-15 leaves 25x, and a wrong angle (a wrong branch or formula) misses by ~0.1
    tol = 16 * np.finfo(float).eps * (a + b + c + d)
    assert np.max(np.abs(loop)) < tol
    assert np.allclose(np.abs(fb.B - fb.A), b, atol=tol, rtol=0)
    assert np.allclose(np.abs(fb.B - d), c, atol=tol, rtol=0)
    # branch +1: B on the left of A -> O4 (cross product > 0)
    side = np.imag(np.conj(d - fb.A) * (fb.B - fb.A))
    assert np.all(np.sign(side) == branch)


def central(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h), (f(x + h) - 2 * f(x) + f(x - h)) / h**2


@pytest.mark.parametrize("branch", [1, -1])
def test_fourbar_rates_are_derivatives_of_positions(branch):
    a, b, c, d = 0.1, 0.35, 0.3, 0.4
    h = 1e-4
    # unit crank speed, zero crank acceleration: ω = dθ/dθ2, α = d²θ/dθ2²
    fb = lk.fourbar(a, b, c, d, THETA, 1.0, 0.0, branch=branch)
    for angle, rate, acc in (("theta3", "omega3", "alpha3"), ("theta4", "omega4", "alpha4")):
        d1, d2 = central(
            lambda t, angle=angle: np.unwrap(
                getattr(lk.fourbar(a, b, c, d, t, branch=branch), angle)
            ),
            THETA,
            h,
        )
        np.testing.assert_allclose(getattr(fb, rate), d1, atol=1e-7)
        np.testing.assert_allclose(getattr(fb, acc), d2, atol=2e-5)
    d1, d2 = central(lambda t: lk.fourbar(a, b, c, d, t, branch=branch).B, THETA, h)
    np.testing.assert_allclose(fb.vB, d1, atol=1e-8)
    np.testing.assert_allclose(fb.aB, d2, atol=1e-5)


def test_fourbar_crank_acceleration_enters_linearly():
    a, b, c, d = 0.1, 0.35, 0.3, 0.4
    w, al = 5.0, 40.0
    unit = lk.fourbar(a, b, c, d, THETA, 1.0, 0.0)
    tang = lk.fourbar(a, b, c, d, THETA, 0.0, 1.0)
    full = lk.fourbar(a, b, c, d, THETA, w, al)
    # θ̈4 = θ4'' ω² + θ4' α (chain rule)
    np.testing.assert_allclose(full.alpha4, unit.alpha4 * w**2 + tang.alpha4 * al, atol=1e-10)
    np.testing.assert_allclose(tang.alpha4, unit.omega4, atol=1e-13)


@pytest.mark.parametrize("branch", [1, -1])
def test_slider_crank_closes_and_differentiates(branch):
    a, b, e = 0.1, 0.3, 0.04
    sc = lk.slider_crank(a, b, e, THETA, 1.0, 0.0, branch=branch)
    np.testing.assert_allclose(np.abs(sc.B - sc.A), b, atol=1e-15)
    np.testing.assert_allclose(sc.B.imag, e, atol=0)
    assert np.all(np.sign(np.cos(sc.theta3)) == branch)
    h = 1e-4
    d1, d2 = central(lambda t: lk.slider_crank(a, b, e, t, branch=branch).x, THETA, h)
    np.testing.assert_allclose(sc.v, d1, atol=1e-9)
    np.testing.assert_allclose(sc.acceleration, d2, atol=1e-6)
    d1, d2 = central(
        lambda t: np.unwrap(lk.slider_crank(a, b, e, t, branch=branch).theta3), THETA, h
    )
    np.testing.assert_allclose(sc.omega3, d1, atol=1e-8)
    np.testing.assert_allclose(sc.alpha3, d2, atol=1e-5)


def test_centred_slider_crank_stroke_is_twice_the_crank():
    # zero offset: the slider travels between b - a and b + a (Norton ch. 4)
    sc = lk.slider_crank(0.1, 0.3, 0.0, np.array([0.0, math.pi]))
    np.testing.assert_allclose(sc.x, [0.4, 0.2], atol=1e-15)


def test_toggle_angles_bound_the_assembly():
    a, b, c, d = 0.3, 0.22, 0.25, 0.35  # s + l = 0.57 > p + q = 0.55: non-Grashof
    assert not lk.grashof(a, b, c, d)
    assert lk.grashof(0.1, 0.35, 0.3, 0.4)
    t = lk.fourbar_toggle_angles(a, b, c, d)
    assert t.shape == (2,)
    # at the toggle the crank pin is b + c from O4: coupler and rocker collinear
    A = a * np.exp(1j * t[1])
    assert abs(abs(A - d) - (b + c)) < 1e-14
    lk.fourbar(a, b, c, d, t[1] - 1e-6)
    with pytest.raises(InputError, match="cannot be assembled"):
        lk.fourbar(a, b, c, d, t[1] + 1e-6)
    assert lk.fourbar_toggle_angles(0.1, 0.35, 0.3, 0.4).size == 0


def test_bad_input_is_rejected():
    with pytest.raises(InputError, match="must be finite and > 0"):
        lk.fourbar(-0.1, 0.35, 0.3, 0.4, 0.0)
    with pytest.raises(InputError, match="branch"):
        lk.slider_crank(0.1, 0.3, 0.0, 0.0, branch=2)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="cannot reach"):
        lk.slider_crank(0.1, 0.05, 0.0, 0.0 + np.pi / 2)
