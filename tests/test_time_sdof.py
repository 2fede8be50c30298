"""SDOF behaviour of the direct integrators, measured from simulations.

The measured period elongation and amplitude decay per cycle (simulated free vibration
through the public solvers) must equal the closed forms of
:mod:`modalink.validation.integrators` (eigenvalues of the amplification matrix, Hughes
ch. 9) to 1e-6; the displacement error must converge at order 2 for the second-order
members.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_time_support import sdof

from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    Newmark,
    NewmarkFamily,
)
from modalink.validation.integrators import (
    average_acceleration_period_elongation,
    fit_principal_root,
    sdof_characteristics,
)

OMEGA = 2.0 * math.pi  # T = 1 s

INTEGRATORS = [
    Newmark(),
    Newmark(0.3025, 0.6),
    Newmark(1.0 / 6.0, 0.5),
    HHT(-0.1),
    HHT(-1.0 / 3.0),
    GeneralizedAlpha(0.0),
    GeneralizedAlpha(0.8),
    CentralDifference(),
]


def _free_vibration(integ: NewmarkFamily, dt: float, n_steps: int, xi: float) -> np.ndarray:
    K, M, C = sdof(OMEGA, xi)
    s = LinearSystem(K, M, C if xi else None)
    return integ.solve(s, [1.0], [0.3], dt, n_steps).u[:, 0]


@pytest.mark.parametrize("integ", INTEGRATORS, ids=repr)
@pytest.mark.parametrize("dt_over_T", [0.05, 0.1, 0.2])
@pytest.mark.parametrize("xi", [0.0, 0.05])
def test_measured_period_elongation_and_decay_equal_closed_forms(
    integ: NewmarkFamily, dt_over_T: float, xi: float
) -> None:
    dt = dt_over_T  # T = 1
    u = _free_vibration(integ, dt, 400, xi)
    lam = fit_principal_root(u, order=3)
    theta = math.atan2(lam.imag, lam.real)
    measured_pe = OMEGA * dt * math.sqrt(1 - xi**2) / theta - 1.0
    measured_decay = 1.0 - abs(lam) ** (2.0 * math.pi / theta)
    ref = sdof_characteristics(integ, OMEGA * dt, xi)
    assert measured_pe == pytest.approx(ref.period_elongation, abs=1e-6)
    assert measured_decay == pytest.approx(ref.amplitude_decay, abs=1e-6)
    # the methods differ: an unrelated scheme's closed form would not match
    other = sdof_characteristics(
        Newmark(0.3025, 0.6) if integ.gamma == 0.5 else Newmark(), OMEGA * dt, xi
    )
    assert (
        abs(other.period_elongation - measured_pe) + abs(other.amplitude_decay - measured_decay)
        > 1e-4
    )


def test_average_acceleration_elongation_3_2075_percent_from_zero_crossings() -> None:
    # Closed form T_bar/T = Omega / (2 arctan(Omega/2)) (Hughes §9.1): 3.2075 % at dt/T = 0.1;
    # the reference is printed to 10 decimals (+-5e-11, measured 2.3e-11 off): abs 1e-10 is
    # that rounding with 2x margin, scalar arctan adds ~1e-17 (no BLAS involved)
    assert average_acceleration_period_elongation(0.1) == pytest.approx(0.0320749106, abs=1e-10)
    dt = 0.1
    n_cycles = 400
    n = int(n_cycles * 1.04 / dt) + 10
    u = _free_vibration(Newmark(), dt, n, 0.0)
    # upward zero crossings located by the cubic through the 4 surrounding samples
    idx = np.flatnonzero((u[:-1] < 0.0) & (u[1:] >= 0.0))
    idx = idx[(idx >= 1) & (idx + 2 < u.size)]
    tc = []
    for i in idx:
        coef = np.polyfit([-1.0, 0.0, 1.0, 2.0], u[i - 1 : i + 3], 3)
        roots = np.roots(coef)
        s = [r.real for r in roots if abs(r.imag) < 1e-12 and -1e-12 <= r.real <= 1 + 1e-12]
        tc.append(dt * (i + s[0]))
    period = (tc[-1] - tc[0]) / (len(tc) - 1)
    assert len(tc) - 1 >= n_cycles - 5
    assert period - 1.0 == pytest.approx(0.0320749106, abs=1e-6)
    # no amplitude decay: the trapezoidal rule conserves the energy of a linear undamped
    # system exactly (Hughes §9.1), so the discrete amplitude is constant
    K, M, _ = sdof(OMEGA)
    h = Newmark().solve(LinearSystem(K, M), [1.0], [0.3], dt, n)
    energy = 0.5 * (OMEGA**2 * h.u[:, 0] ** 2 + h.v[:, 0] ** 2)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-10)


def _exact_free(t: np.ndarray, xi: float, u0: float, v0: float) -> np.ndarray:
    # Chopra, Dynamics of Structures, §2.2: damped free vibration
    wd = OMEGA * math.sqrt(1 - xi**2)
    return np.exp(-xi * OMEGA * t) * (
        u0 * np.cos(wd * t) + (v0 + xi * OMEGA * u0) / wd * np.sin(wd * t)
    )


def _observed_order(integ: NewmarkFamily, xi: float) -> float:
    dts = np.array([1 / 20, 1 / 40, 1 / 80, 1 / 160])
    errs = []
    for dt in dts:
        n = int(round(2.0 / dt))
        u = _free_vibration(integ, dt, n, xi)
        t = dt * np.arange(n + 1)
        errs.append(np.max(np.abs(u - _exact_free(t, xi, 1.0, 0.3))))
    slope, _ = np.polyfit(np.log(dts), np.log(errs), 1)
    return float(slope)


@pytest.mark.parametrize(
    "integ",
    [Newmark(), HHT(-0.1), HHT(-0.3), GeneralizedAlpha(0.8), GeneralizedAlpha(0.3)],
    ids=repr,
)
@pytest.mark.parametrize("xi", [0.0, 0.05])
def test_displacement_error_is_second_order(integ: NewmarkFamily, xi: float) -> None:
    assert _observed_order(integ, xi) == pytest.approx(2.0, abs=0.2)


def test_order_test_detects_a_first_order_scheme() -> None:
    # Negative control: gamma > 1/2 is first order (Hughes §9.1)
    assert _observed_order(Newmark(0.3025, 0.6), 0.05) == pytest.approx(1.0, abs=0.2)
