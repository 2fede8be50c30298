"""Closed-form SDOF characteristics of the integrators (modalink.validation.integrators)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modalink.exceptions import InputError
from modalink.solvers.time import HHT, CentralDifference, GeneralizedAlpha, Newmark
from modalink.validation.integrators import (
    algorithmic_damping_ratio,
    amplification_matrix,
    amplitude_decay_per_cycle,
    average_acceleration_period_elongation,
    average_acceleration_period_ratio,
    central_difference_period_ratio,
    fit_principal_root,
    hht_spectral_radius_at_infinity,
    omega_dt,
    period_elongation,
    sdof_characteristics,
    spectral_radius,
)


def test_average_acceleration_period_elongation_3_2075_percent() -> None:
    # Brief / Hughes §9.1: Omega_bar = 2 arctan(Omega/2), 3.2075 % at dt/T = 0.1
    assert average_acceleration_period_elongation(0.1) == pytest.approx(
        0.032074910622597, abs=1e-12
    )
    wdt = omega_dt(0.1)
    assert period_elongation(Newmark(), wdt) == pytest.approx(0.032074910622597, abs=1e-12)


def test_average_acceleration_closed_form_over_a_range() -> None:
    wdt = np.linspace(0.01, 3.0, 40)
    ref = average_acceleration_period_ratio(wdt) - 1.0
    # The principal roots exp(+-i Omega_bar) of the amplification matrix are only ~2 Omega
    # apart, so LAPACK's eigvals resolves Omega_bar to ~eps / Omega and the elongation to
    # ~eps / Omega^2 (2.2e-12 at Omega = 0.01; measured 1.6e-12 there): 50 eps / Omega^2 bounds
    # that rounding with margin (still 1.3e-5 of the value at Omega = 0.01), plus 1e-10 relative
    err = np.abs(period_elongation(Newmark(), wdt) - ref)
    assert np.all(err <= 50 * np.finfo(float).eps / wdt**2 + 1e-10 * np.abs(ref)), err.max()
    np.testing.assert_allclose(spectral_radius(Newmark(), wdt), 1.0, rtol=1e-12)
    np.testing.assert_allclose(amplitude_decay_per_cycle(Newmark(), wdt), 0.0, atol=1e-11)
    # generalized-alpha with rho_inf = 1 is the trapezoidal rule on the same roots
    np.testing.assert_allclose(
        period_elongation(GeneralizedAlpha(1.0), wdt),
        average_acceleration_period_ratio(wdt) - 1.0,
        rtol=1e-9,
    )


def test_central_difference_closed_form_and_limit() -> None:
    # Hughes §9.1: Omega_bar = 2 arcsin(Omega/2) for Omega < 2, unstable beyond
    wdt = np.linspace(0.05, 1.95, 30)
    np.testing.assert_allclose(
        period_elongation(CentralDifference(), wdt),
        central_difference_period_ratio(wdt) - 1.0,
        rtol=1e-8,
    )
    np.testing.assert_allclose(spectral_radius(CentralDifference(), wdt), 1.0, rtol=1e-10)
    assert spectral_radius(CentralDifference(), 2.05) > 1.2
    assert math.isnan(central_difference_period_ratio(2.5))


@pytest.mark.parametrize("alpha", [-0.05, -0.1, -0.2, -1.0 / 3.0])
def test_hht_spectral_radius_at_infinity(alpha: float) -> None:
    # Hilber, Hughes & Taylor 1977: rho_inf = (1 + alpha)/(1 - alpha); -1/3 gives 1/2
    # (the approach to the limit is slow, ~Omega^(-2/3), hence the huge Omega)
    assert spectral_radius(HHT(alpha), 1e9) == pytest.approx(
        hht_spectral_radius_at_infinity(alpha), abs=5e-6
    )
    assert hht_spectral_radius_at_infinity(-1.0 / 3.0) == pytest.approx(0.5)


@pytest.mark.parametrize("rho", [0.0, 0.3, 0.8, 1.0])
def test_generalized_alpha_spectral_radius_at_infinity_is_rho_inf(rho: float) -> None:
    # Chung & Hulbert 1993: the parameter is the spectral radius at Omega -> infinity
    # (the approach to the limit is slow, ~Omega^(-2/3), hence the huge Omega)
    assert spectral_radius(GeneralizedAlpha(rho), 1e9) == pytest.approx(rho, abs=5e-6)
    # and the method is dissipative but stable everywhere
    wdt = np.logspace(-2, 4, 30)
    assert np.all(spectral_radius(GeneralizedAlpha(rho), wdt) <= 1.0 + 1e-12)


def test_newmark_gamma_above_half_damps_like_hughes_estimate() -> None:
    # Hughes §9.1: xi_bar ~ (gamma - 1/2) Omega / 2 as Omega -> 0
    nm = Newmark(0.3025, 0.6)
    for wdt in (1e-3, 1e-2):
        assert algorithmic_damping_ratio(nm, wdt) == pytest.approx(0.05 * wdt, rel=2e-2)


def test_hht_low_frequency_dissipation_is_third_order() -> None:
    # HHT is second-order accurate: xi_bar = wdt(Omega^3) (Hilber et al. 1977); Newmark with
    # gamma > 1/2 is wdt(Omega). Doubling Omega multiplies xi_bar by ~8 vs ~2.
    r_hht = algorithmic_damping_ratio(HHT(-0.1), 0.02) / algorithmic_damping_ratio(HHT(-0.1), 0.01)
    r_nm = algorithmic_damping_ratio(Newmark(0.3025, 0.6), 0.02) / algorithmic_damping_ratio(
        Newmark(0.3025, 0.6), 0.01
    )
    assert r_hht == pytest.approx(8.0, rel=0.02)
    assert r_nm == pytest.approx(2.0, rel=0.02)


def test_physical_damping_exact_limit() -> None:
    # For Omega -> 0 the discrete roots tend to the exact exp(-xi Omega +- i Omega_d):
    # Hughes's xi_bar -> xi / sqrt(1 - xi^2), period elongation -> 0.
    xi = 0.1
    c = sdof_characteristics(Newmark(), 1e-3, xi)
    assert c.algorithmic_damping == pytest.approx(xi / math.sqrt(1 - xi**2), rel=1e-6)
    assert abs(c.period_elongation) < 1e-6
    assert c.amplitude_decay == pytest.approx(
        1 - math.exp(-2 * math.pi * xi / math.sqrt(1 - xi**2))
    )


def test_amplification_matrix_reproduces_one_newmark_step() -> None:
    # A applied to (u, dt v, dt^2 a) equals one step of the paper's recurrence (beta=0.3, gamma=0.6)
    beta, gamma, w, xi, dt = 0.3, 0.6, 3.0, 0.04, 0.2
    wdt = w * dt
    u0, v0 = 1.0, -0.5
    a0 = -2 * xi * w * v0 - w**2 * u0
    a0c, a2c, a3c = 1 / (beta * dt**2), 1 / (beta * dt), 1 / (2 * beta) - 1
    a1c, a4c, a5c = gamma / (beta * dt), gamma / beta - 1, dt / 2 * (gamma / beta - 2)
    c = 2 * xi * w
    khat = w**2 + a0c + a1c * c
    u1 = ((a0c * u0 + a2c * v0 + a3c * a0) + c * (a1c * u0 + a4c * v0 + a5c * a0)) / khat
    acc1 = a0c * (u1 - u0) - a2c * v0 - a3c * a0
    v1 = v0 + dt * (1 - gamma) * a0 + gamma * dt * acc1
    A = amplification_matrix(Newmark(beta, gamma), wdt, xi)
    np.testing.assert_allclose(
        A @ [u0, dt * v0, dt**2 * a0], [u1, dt * v1, dt**2 * acc1], rtol=1e-12
    )


def test_fit_principal_root_recovers_a_known_root() -> None:
    lam = 0.999 * np.exp(0.4j)
    n = np.arange(200)
    u = np.real(2.0 * lam**n * np.exp(0.3j)) + 0.5 * 0.2**n  # plus a decaying spurious root
    got = fit_principal_root(u, order=3)
    assert got == pytest.approx(lam, abs=1e-10)
    with pytest.raises(InputError):
        fit_principal_root(u[:5])


def test_real_principal_roots_give_nan_and_bad_inputs_refused() -> None:
    # gamma > 1/2 with beta below (gamma + 1/2)^2/4 bifurcates at large Omega (Hughes §9.1)
    c = sdof_characteristics(Newmark(0.26, 0.52), 1e4)
    assert math.isnan(c.period_elongation)
    assert c.spectral_radius <= 1.0
    with pytest.raises(InputError, match="-1"):
        spectral_radius(Newmark(), -1.0)
    with pytest.raises(InputError, match="1.5"):
        spectral_radius(Newmark(), 1.0, xi=1.5)
