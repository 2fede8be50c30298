"""Modal superposition vs the direct path; exact integration; static correction."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from test_time_support import chain, modes, sdof

from modalink.exceptions import InputError, StabilityError
from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    ModalSuperposition,
    Newmark,
    linear_load_recurrence,
    modal_damping_matrix,
)
from modalink.solvers.time.modal import _by_expm, _closed_form

N = 12


def _step_loaded_chain(
    xi: np.ndarray | float, massless: tuple[int, ...] = ()
) -> tuple[LinearSystem, LinearSystem, np.ndarray, np.ndarray, np.ndarray]:
    """Direct system with the consistent modal C, undamped system, modes, step load."""
    K, M = chain(N, massless=massless)
    phi, w = modes(K, M)
    xi_arr = np.broadcast_to(np.asarray(xi, dtype=float), w.shape)
    C = modal_damping_matrix(M, phi, w, xi_arr) if np.any(xi_arr) else None
    r = np.zeros(N)
    r[-1], r[N // 2] = 100.0, -40.0
    load = lambda t: r  # noqa: E731  (step load applied at t = 0)
    return LinearSystem(K, M, C, load=load), LinearSystem(K, M, load=load), phi, w, xi_arr


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize(
    "integ",
    [Newmark(), Newmark(0.3025, 0.6), HHT(-0.2), GeneralizedAlpha(0.6), CentralDifference()],
    ids=repr,
)
def test_all_modes_with_consistent_modal_damping_equal_direct_to_round_off(integ: Newmark) -> None:
    xi = np.linspace(0.01, 0.08, N)
    direct_sys, plain_sys, phi, w, xi = _step_loaded_chain(xi)
    rng = np.random.default_rng(11)
    u0, v0 = 1e-3 * rng.standard_normal(N), 1e-2 * rng.standard_normal(N)
    dt = 0.9 * 2.0 / w[-1]  # below the central-difference limit too
    d = integ.solve(direct_sys, u0, v0, dt, 200)
    m = ModalSuperposition(phi, w, xi, newmark=integ).solve(plain_sys, u0, v0, dt, 200)
    assert _rel(m.u, d.u) <= 1e-10
    assert _rel(m.v, d.v) <= 1e-10
    assert _rel(m.a, d.a) <= 1e-10
    # the iterate path (full reconstruction) gives the same
    it = list(ModalSuperposition(phi, w, xi, newmark=integ).iterate(plain_sys, u0, v0, dt, 200))
    assert _rel(np.array([s.u for s in it]), d.u) <= 1e-10


def test_consistency_check_can_fail_with_the_wrong_damping() -> None:
    direct_sys, plain_sys, phi, w, xi = _step_loaded_chain(0.05)
    dt = 0.01 * 2 * math.pi / w[0]
    d = Newmark().solve(direct_sys, None, None, dt, 200)
    m = ModalSuperposition(phi, w, 0.04).solve(plain_sys, None, None, dt, 200)
    assert _rel(m.u, d.u) > 1e-4


def test_massless_dofs_all_finite_modes_and_static_correction_equal_direct() -> None:
    massless = (1, 4, 7, 10)
    _, plain, phi, w, _ = _step_loaded_chain(0.0, massless)
    K, M = plain.K, plain.M
    r = np.linspace(-20.0, 50.0, N)  # loads on massless DOFs too
    s = LinearSystem(K, M, load=lambda t: r * min(1.0, t / 0.02))
    dt = 0.05 * 2 * math.pi / w[0]
    d = Newmark().solve(s, None, None, dt, 300)
    mod = ModalSuperposition(phi, w, static_correction=True)
    h = mod.solve(s, None, None, dt, 300, velocities=False, accelerations=False)
    assert phi.shape[1] == N - len(massless)
    assert _rel(h.u, d.u) <= 1e-10
    # without the correction the massless DOFs miss their own quasi-static load response
    h0 = ModalSuperposition(phi, w).solve(s, None, None, dt, 300)
    assert _rel(h0.u, d.u) > 1e-3


def _exact_step_response(t: np.ndarray, omega: float, xi: float, f_over_k: float) -> np.ndarray:
    # Chopra, Dynamics of Structures, §4.3: damped SDOF under a step force from rest
    wd = omega * math.sqrt(1 - xi**2)
    return f_over_k * (
        1 - np.exp(-xi * omega * t) * (np.cos(wd * t) + xi / math.sqrt(1 - xi**2) * np.sin(wd * t))
    )


@pytest.mark.parametrize("xi", [0.0, 0.05, 0.95])
def test_exact_integration_of_a_step_load_is_exact(xi: float) -> None:
    omega, f = 7.0, 3.0
    K, M, _ = sdof(omega)
    s = LinearSystem(K, M, load=lambda t: np.array([f]))
    for dt in (0.37, 0.05, 0.001):  # closed form, closed form, exponential branch
        n = int(round(1.0 / dt))
        h = ModalSuperposition([[1.0]], [omega], xi, integration="exact").solve(
            s, None, None, dt, n
        )
        ref = _exact_step_response(h.t, omega, xi, f / omega**2)
        np.testing.assert_allclose(h.u[:, 0], ref, rtol=0, atol=1e-11 * f / omega**2)


def test_exact_integration_of_a_ramp_is_exact() -> None:
    # Chopra, Dynamics of Structures, §4.4: ramp f(t) = F t / t_r from rest, undamped:
    # u = (F/k)(t/t_r - sin(omega t)/(omega t_r))
    omega, F, tr = 5.0, 2.0, 1.0
    K, M, _ = sdof(omega)
    s = LinearSystem(K, M, load=lambda t: np.array([F * t / tr]))
    h = ModalSuperposition([[1.0]], [omega], integration="exact").solve(s, None, None, 0.3, 20)
    ref = F / omega**2 * (h.t / tr - np.sin(omega * h.t) / (omega * tr))
    np.testing.assert_allclose(h.u[:, 0], ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h.v[:, 0], F / omega**2 * (1 - np.cos(omega * h.t)) / tr, atol=1e-12)


@pytest.mark.parametrize("omega_dt", [0.3, 1.0, 5.0, 40.0])
@pytest.mark.parametrize("xi", [0.0, 0.02, 0.5, 0.85])
def test_chopra_closed_form_equals_matrix_exponential(omega_dt: float, xi: float) -> None:
    w, z = np.array([omega_dt]), np.array([xi])
    np.testing.assert_allclose(_closed_form(w, z, 1.0), _by_expm(w, z, 1.0), rtol=1e-11, atol=1e-14)


def test_linear_load_recurrence_handles_rigid_and_overdamped_modes() -> None:
    coef = linear_load_recurrence([0.0, 3.0], [0.0, 2.0], 0.1)
    # rigid mode: q1 = q0 + dt q0' + dt^2 (2 p0 + p1)/6, q1' = q0' + dt (p0 + p1)/2
    np.testing.assert_allclose(coef[0, 0], [1.0, 0.1, 0.01 / 3, 0.01 / 6], rtol=1e-12)
    np.testing.assert_allclose(coef[0, 1], [0.0, 1.0, 0.05, 0.05], rtol=1e-12, atol=1e-15)
    assert np.all(np.isfinite(coef[1]))


def test_exact_and_newmark_converge_to_each_other_at_order_2() -> None:
    xi = 0.03
    direct_sys, plain, phi, w, xi_arr = _step_loaded_chain(xi)
    T1 = 2 * math.pi / w[0]
    t_end = T1
    errs, dts = [], []
    exact_at_end = []
    for div in (80, 160, 320, 640):  # asymptotic range: omega_max dt <= 1.3
        dt = T1 / div
        n = div
        ex = ModalSuperposition(phi, w, xi_arr, integration="exact").solve(
            plain, None, None, dt, n, outputs=[N - 1]
        )
        nm = Newmark().solve(direct_sys, None, None, dt, n, outputs=[N - 1])
        exact_at_end.append(ex.u[-1, 0])
        coarse = slice(None, None, div // 80)  # compare at the coarse grid's times
        errs.append(np.max(np.abs(nm.u[coarse, 0] - ex.u[coarse, 0])))
        dts.append(dt)
        assert ex.t[-1] == pytest.approx(t_end, rel=1e-12)
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.2)
    # the exact integration does not depend on dt for a step load
    np.testing.assert_allclose(exact_at_end, exact_at_end[0], rtol=1e-10)


@dataclass(frozen=True)
class QuasiStaticCase:
    system: LinearSystem
    phi: np.ndarray
    w: np.ndarray
    dt: float
    n_steps: int
    ref: np.ndarray
    massless: tuple[int, ...]


@pytest.fixture(scope="module", params=[(), (2, 5, 8, 11, 14, 17)], ids=["massive", "massless"])
def quasi_static_case(request: pytest.FixtureRequest) -> QuasiStaticCase:
    """20-DOF chain under a slow smooth ramp (5 T1) of a spatially rough load shape."""
    n = 20
    massless = request.param
    K, M = chain(n, massless=massless)
    phi, w = modes(K, M)
    T1 = 2 * math.pi / w[0]
    tr = 5.0 * T1
    shape = np.sin(np.linspace(0.3, 9.0, n)) * 100.0  # loads the higher modes too

    def load(t: float) -> np.ndarray:
        return shape * 0.5 * (1 - math.cos(math.pi * min(t, tr) / tr))

    s = LinearSystem(K, M, load=load)
    dt = T1 / 100
    n_steps = int(round(1.2 * tr / dt))
    # reference: direct Newmark (all DOFs, no truncation) at dt/2
    ref = Newmark().solve(s, None, None, dt / 2, 2 * n_steps).u[::2]
    return QuasiStaticCase(s, phi, w, dt, n_steps, ref, massless)


@pytest.mark.parametrize("integration", ["newmark", "exact"])
def test_static_correction_beats_plain_truncation_ten_times(
    quasi_static_case: QuasiStaticCase, integration: str
) -> None:
    c = quasi_static_case
    k = 3
    plain = ModalSuperposition(c.phi, c.w, integration=integration, n_modes=k).solve(
        c.system, None, None, c.dt, c.n_steps
    )
    corr = ModalSuperposition(
        c.phi, c.w, integration=integration, n_modes=k, static_correction=True
    ).solve(c.system, None, None, c.dt, c.n_steps)
    e_plain = np.max(np.abs(plain.u - c.ref))
    e_corr = np.max(np.abs(corr.u - c.ref))
    assert e_corr * 10.0 <= e_plain
    if c.massless:
        z = list(c.massless)
        assert np.max(np.abs(corr.u[:, z] - c.ref[:, z])) * 10 <= np.max(
            np.abs(plain.u[:, z] - c.ref[:, z])
        )


def test_n_modes_keeps_the_lowest_and_outputs_work() -> None:
    _, plain, phi, w, _ = _step_loaded_chain(0.0)
    perm = np.random.default_rng(1).permutation(N)
    mod = ModalSuperposition(phi[:, perm], w[perm], n_modes=4)
    assert sorted(mod.omegas.tolist()) == sorted(w[:4].tolist())
    full = mod.solve(plain, None, None, 1e-3, 20)
    sel = mod.solve(plain, None, None, 1e-3, 20, outputs=[0, N - 1])
    np.testing.assert_allclose(sel.u, full.u[:, [0, N - 1]], rtol=1e-13, atol=1e-16)
    S = np.zeros((1, N))
    S[0, -1], S[0, 0] = 1.0, -1.0
    mat = mod.solve(plain, None, None, 1e-3, 20, outputs=S)
    np.testing.assert_allclose(mat.u[:, 0], full.u[:, -1] - full.u[:, 0], rtol=1e-12, atol=1e-16)
    assert mat.parameters["n_modes"] == 4
    assert mat.integrator == "modal"


def test_modal_conditionally_stable_recurrence_is_checked() -> None:
    _, plain, phi, w, _ = _step_loaded_chain(0.0)
    mod = ModalSuperposition(phi, w, newmark=CentralDifference())
    dt_cr = 2.0 / float(w[-1])
    assert mod.critical_time_step(plain) == pytest.approx(dt_cr, rel=1e-12)
    with pytest.raises(StabilityError) as info:
        mod.solve(plain, None, None, 1.001 * dt_cr, 5)
    assert repr(1.001 * dt_cr) in str(info.value)
    assert repr(mod.critical_time_step(plain)) in str(info.value)
    # truncation removes the high modes and with them the limit
    ModalSuperposition(phi, w, newmark=CentralDifference(), n_modes=3).solve(
        plain, None, None, 1.001 * dt_cr, 5
    )


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"integration": "rk4"}, "rk4"),
        ({"xi": -0.1}, "-0.1"),
        ({"n_modes": 0}, "0"),
        ({"n_modes": 99}, "99"),
        ({"newmark": "newmark"}, "newmark"),
    ],
)
def test_bad_modal_arguments_refused(kwargs: dict, fragment: str) -> None:
    _, _, phi, w, _ = _step_loaded_chain(0.0)
    with pytest.raises(InputError, match=fragment):
        ModalSuperposition(phi, w, **kwargs)


def test_modes_are_checked_against_the_system() -> None:
    _, plain, phi, w, _ = _step_loaded_chain(0.0)
    with pytest.raises(InputError, match="M-orthonormal"):
        ModalSuperposition(2.0 * phi, w).solve(plain, None, None, 1e-3, 2)
    with pytest.raises(InputError, match="squares"):
        ModalSuperposition(phi, w**2).solve(plain, None, None, 1e-3, 2)
    with pytest.raises(InputError, match="rows"):
        ModalSuperposition(phi[:-1], w).solve(plain, None, None, 1e-3, 2)
    with pytest.raises(InputError, match="omega > 0"):
        ModalSuperposition(phi, np.r_[0.0, w[1:]], static_correction=True)
