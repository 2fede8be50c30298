"""Newmark family: constants, parameter checks, stability classification and limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from test_time_support import chain, modes

from modalink.exceptions import InputError, StabilityError
from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    Newmark,
    NewmarkConstants,
    critical_omega_dt,
)
from modalink.validation.integrators import spectral_radius


def test_constants_are_bathes_table_9_3() -> None:
    # Hand evaluation of Bathe FEP Table 9.3 for beta = 1/4, gamma = 1/2, dt = 0.1:
    # a0 = 1/(0.25*0.01) = 400, a1 = 0.5/(0.025) = 20, a2 = 1/0.025 = 40, a3 = 2 - 1 = 1,
    # a4 = 2 - 1 = 1, a5 = 0.05*(2 - 2) = 0, a6 = 0.1*0.5 = 0.05, a7 = 0.05.
    c = Newmark().constants(0.1)
    assert isinstance(c, NewmarkConstants)
    got = (c.a0, c.a1, c.a2, c.a3, c.a4, c.a5, c.a6, c.a7)
    np.testing.assert_allclose(got, (400.0, 20.0, 40.0, 1.0, 1.0, 0.0, 0.05, 0.05), atol=1e-12)
    # beta = 0.3025, gamma = 0.6, dt = 0.2 (hand values): a5 = 0.1*(0.6/0.3025 - 2)
    c = Newmark(0.3025, 0.6).constants(0.2)
    assert c.a5 == pytest.approx(0.1 * (0.6 / 0.3025 - 2.0), rel=1e-15)
    assert c.a4 == pytest.approx(0.6 / 0.3025 - 1.0, rel=1e-15)


def test_one_step_matches_the_paper_recurrence_by_hand() -> None:
    # 2-DOF system, one Newmark step written out with the paper's formulas (step B).
    K = np.array([[6.0, -2.0], [-2.0, 4.0]])
    M = np.diag([2.0, 1.0])
    C = 0.1 * K + 0.2 * M
    r = np.array([1.0, -0.5])
    u0, v0 = np.array([0.01, -0.02]), np.array([0.3, 0.1])
    dt, beta, gamma = 0.05, 0.3, 0.55
    a0c, a1c, a2c = 1 / (beta * dt**2), gamma / (beta * dt), 1 / (beta * dt)
    a3c, a4c, a5c = 1 / (2 * beta) - 1, gamma / beta - 1, dt / 2 * (gamma / beta - 2)
    a6c, a7c = dt * (1 - gamma), gamma * dt
    acc0 = np.linalg.solve(M, r - C @ v0 - K @ u0)
    Khat = K + a0c * M + a1c * C
    Rhat = r + M @ (a0c * u0 + a2c * v0 + a3c * acc0) + C @ (a1c * u0 + a4c * v0 + a5c * acc0)
    u1 = np.linalg.solve(Khat, Rhat)
    acc1 = a0c * (u1 - u0) - a2c * v0 - a3c * acc0
    v1 = v0 + a6c * acc0 + a7c * acc1
    s = LinearSystem(K, M, C, load=lambda t: r)
    st = list(Newmark(beta, gamma).iterate(s, u0, v0, dt, 1))[1]
    np.testing.assert_allclose(st.u, u1, rtol=1e-13)
    np.testing.assert_allclose(st.v, v1, rtol=1e-13)
    np.testing.assert_allclose(st.a, acc1, rtol=1e-12)


@pytest.mark.parametrize(
    ("factory", "value"),
    [
        (lambda: Newmark(gamma=0.49), "0.49"),
        (lambda: Newmark(beta=-0.1), "-0.1"),
        (lambda: Newmark(beta=math.nan), "nan"),
        (lambda: Newmark(gamma=math.inf), "inf"),
        (lambda: Newmark(beta="0.25"), "'0.25'"),
        (lambda: HHT(-0.34), "-0.34"),
        (lambda: HHT(0.01), "0.01"),
        (lambda: HHT(math.nan), "nan"),
        (lambda: GeneralizedAlpha(-0.1), "-0.1"),
        (lambda: GeneralizedAlpha(1.1), "1.1"),
        (lambda: GeneralizedAlpha(math.inf), "inf"),
    ],
)
def test_bad_parameters_refused_quoting_value(factory: object, value: str) -> None:
    with pytest.raises(InputError) as info:
        factory()  # type: ignore[operator]
    assert value in str(info.value)


def test_hht_and_generalized_alpha_parameters() -> None:
    # Hilber, Hughes & Taylor 1977: gamma = (1 - 2 alpha)/2, beta = (1 - alpha)^2/4
    h = HHT(-1.0 / 3.0)
    assert (h.gamma, h.beta, h.alpha_m, h.alpha_f) == pytest.approx((5 / 6, 4 / 9, 0.0, 1 / 3))
    # Chung & Hulbert 1993 (alpha_m, alpha_f in terms of rho_inf) at rho_inf = 0.5:
    # alpha_m = (2*0.5 - 1)/1.5 = 0, alpha_f = 0.5/1.5 = 1/3 (hand evaluation)
    g = GeneralizedAlpha(0.5)
    assert (g.alpha_m, g.alpha_f) == pytest.approx((0.0, 1.0 / 3.0))
    assert (g.gamma, g.beta) == pytest.approx((5 / 6, 4 / 9))
    # rho_inf = 1: alpha_m = alpha_f = 1/2, gamma = 1/2, beta = 1/4
    g1 = GeneralizedAlpha(1.0)
    assert (g1.alpha_m, g1.alpha_f, g1.gamma, g1.beta) == pytest.approx((0.5, 0.5, 0.5, 0.25))
    for integ in (h, g, g1, HHT(0.0), GeneralizedAlpha(0.0)):
        assert integ.unconditionally_stable
        assert integ.satisfies_strict_condition


@pytest.mark.parametrize(
    ("beta", "gamma", "uncond", "strict"),
    [
        (0.25, 0.5, True, True),  # average acceleration
        (0.26, 0.52, True, False),  # 2 beta >= gamma but beta < (gamma + 1/2)^2/4 = 0.2601
        (0.3025, 0.6, True, True),  # beta = (0.6 + 0.5)^2 / 4
        (1.0 / 6.0, 0.5, False, False),  # linear acceleration
        (0.0, 0.5, False, False),  # central difference
    ],
)
def test_stability_classification(beta: float, gamma: float, uncond: bool, strict: bool) -> None:
    nm = Newmark(beta, gamma)
    assert nm.unconditionally_stable is uncond
    assert nm.satisfies_strict_condition is strict
    assert math.isinf(nm.critical_omega_dt()) is uncond


def test_critical_omega_known_values() -> None:
    # Hughes, The Finite Element Method, §9.1, Omega_cr = 1/sqrt(gamma/2 - beta) by hand:
    # central difference 2,
    # Fox-Goodwin (beta = 1/12) sqrt(6), linear acceleration (beta = 1/6) sqrt(12)
    assert critical_omega_dt(0.0, 0.5) == pytest.approx(2.0, rel=1e-15)
    assert critical_omega_dt(1.0 / 12.0, 0.5) == pytest.approx(math.sqrt(6.0), rel=1e-14)
    assert critical_omega_dt(1.0 / 6.0, 0.5) == pytest.approx(math.sqrt(12.0), rel=1e-14)
    # gamma = 1/2: xi does not enter (Hughes §9.1 formula)
    assert critical_omega_dt(0.0, 0.5, xi=0.3) == pytest.approx(2.0, rel=1e-15)
    assert math.isinf(critical_omega_dt(0.25, 0.5))


@pytest.mark.parametrize(
    ("beta", "gamma", "xi"),
    [
        (0.0, 0.5, 0.0),
        (1 / 12, 0.5, 0.0),
        (1 / 6, 0.5, 0.0),
        (0.1, 0.6, 0.0),
        (0.1, 0.6, 0.2),
        (0.0, 0.7, 0.1),
    ],
)
def test_critical_omega_is_the_spectral_radius_boundary(
    beta: float, gamma: float, xi: float
) -> None:
    # Independent check of Hughes's formula: the amplification matrix's spectral radius
    # (modalink.validation.integrators) crosses 1 at Omega_cr.
    nm = Newmark(beta, gamma)
    oc = nm.critical_omega_dt(xi)
    assert spectral_radius(nm, oc * (1.0 - 1e-4), xi) <= 1.0 + 1e-9
    assert spectral_radius(nm, oc * (1.0 + 1e-3), xi) > 1.0 + 1e-6


def _chain_system() -> tuple[LinearSystem, float]:
    K, M = chain(20)
    _, w = modes(K, M)
    return LinearSystem(K, M), float(w[-1])


@pytest.mark.parametrize(
    "integrator",
    [CentralDifference(), Newmark(beta=0.0), Newmark(1.0 / 12.0, 0.5), Newmark(0.0, 0.6)],
    ids=repr,
)
def test_step_above_limit_refused_quoting_both_numbers(integrator: Newmark) -> None:
    s, wmax = _chain_system()
    dt_cr = integrator.critical_omega_dt(0.0) / wmax
    assert integrator.critical_time_step(s) == pytest.approx(dt_cr, rel=1e-10)
    dt = 1.01 * dt_cr
    with pytest.raises(StabilityError) as info:
        integrator.iterate(s, None, None, dt, 10)
    msg = str(info.value)
    assert repr(dt) in msg
    assert repr(integrator.critical_time_step(s)) in msg
    assert isinstance(info.value, InputError)


@pytest.mark.parametrize("integrator", [CentralDifference(), Newmark(1.0 / 12.0, 0.5)], ids=repr)
def test_just_below_limit_stays_bounded_and_above_it_grows(integrator: Newmark) -> None:
    K, M = chain(20)
    phi, w = modes(K, M)
    rng = np.random.default_rng(7)
    u0 = 1e-3 * (phi[:, -1] / np.max(np.abs(phi[:, -1]))) + 1e-4 * rng.standard_normal(20)
    omega_cr = integrator.critical_omega_dt(0.0)
    dt = 0.99 * omega_cr / w[-1]
    h = integrator.solve(LinearSystem(K, M), u0, None, dt, 4000, velocities=False)
    assert np.max(np.abs(h.u)) <= 10.0 * np.max(np.abs(u0))
    # Negative control: 1 % above the limit (check bypassed with a wrong omega_max hint)
    # the highest mode grows without bound.
    fooled = LinearSystem(K, M, omega_max=0.5 * w[-1])
    h2 = integrator.solve(fooled, u0, None, 1.01 * omega_cr / w[-1], 1000, velocities=False)
    assert np.max(np.abs(h2.u)) > 1e3 * np.max(np.abs(u0))


def test_explicit_refuses_massless_dofs() -> None:
    K, M = chain(6, massless=(2,))
    s = LinearSystem(K, M)
    for integ in (CentralDifference(), Newmark(beta=0.0, gamma=0.5)):
        with pytest.raises(InputError, match="rotary inertia") as info:
            integ.iterate(s, None, None, 1e-6, 1)
        assert "implicit" in str(info.value)
        assert not isinstance(info.value, StabilityError)


def test_implicit_methods_accept_massless_dofs_with_any_step() -> None:
    K, M = chain(6, massless=(2, 5))
    s = LinearSystem(K, M, load=lambda t: np.ones(6))
    for integ in (Newmark(), HHT(-0.1), GeneralizedAlpha(0.5)):
        h = integ.solve(s, None, None, 10.0, 5)
        assert np.all(np.isfinite(h.u))


def test_central_difference_equals_bathe_table_9_1_form() -> None:
    # Bathe FEP Table 9.1: (M/dt^2 + C/(2dt)) U+ = R - (K - 2M/dt^2) U - (M/dt^2 - C/(2dt)) U-,
    # started with U(-dt) = U0 - dt V0 + dt^2/2 A0.
    K, M = chain(5)
    C = sp.csr_array(0.002 * K + 0.5 * M)
    Kd, Md, Cd = K.toarray(), M.toarray(), C.toarray()
    rng = np.random.default_rng(3)
    u0, v0 = 1e-3 * rng.standard_normal(5), 1e-2 * rng.standard_normal(5)
    r = np.linspace(1.0, 2.0, 5)
    dt = 1e-3
    a0 = np.linalg.solve(Md, r - Cd @ v0 - Kd @ u0)
    um, uc = u0 - dt * v0 + dt**2 / 2 * a0, u0
    lhs = Md / dt**2 + Cd / (2 * dt)
    ref = [u0]
    for _ in range(50):
        up = np.linalg.solve(
            lhs, r - (Kd - 2 * Md / dt**2) @ uc - (Md / dt**2 - Cd / (2 * dt)) @ um
        )
        um, uc = uc, up
        ref.append(up)
    h = CentralDifference().solve(LinearSystem(K, M, C, load=lambda t: r), u0, v0, dt, 50)
    np.testing.assert_allclose(h.u, np.array(ref), rtol=1e-9, atol=1e-14)


def test_repr_and_parameters() -> None:
    assert repr(Newmark()) == "Newmark(beta=0.25, gamma=0.5)"
    assert repr(CentralDifference()) == "CentralDifference()"
    assert GeneralizedAlpha(0.8).parameters()["rho_inf"] == 0.8
    assert HHT(-0.05).name == "hht"
