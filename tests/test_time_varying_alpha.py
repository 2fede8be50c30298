"""The time-varying stepper (moving linkage) with the generalized-alpha family: HHT, Chung–Hulbert.

References used below:

* the fixed-structure integrators :class:`~modalink.solvers.time.HHT` and
  :class:`~modalink.solvers.time.GeneralizedAlpha` (``modalink/solvers/time/newmark.py``, an
  independent implementation of the same recurrence over constant matrices);
* the closed-form SDOF amplitude decay per cycle of
  :func:`modalink.validation.integrators.amplitude_decay_per_cycle` (eigenvalues of the
  amplification matrix, Hughes 1987 §9.1 / Chung & Hulbert 1993);
* the direct path as reference for the modal path with every mode (same discrete equations).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from test_time_support import chain, modes, sdof
from test_transient import rel_error, round_off, with_transient

from modalink import load_scene
from modalink.analyses.transient import simulate
from modalink.exceptions import InputError
from modalink.solvers.time import (
    HHT,
    GeneralizedAlpha,
    LinearSystem,
    Newmark,
    NewmarkFamily,
    initial_acceleration,
    rayleigh,
)
from modalink.solvers.time.varying import (
    ModalBasis,
    StepMatrices,
    direct_varying,
    modal_varying,
)
from modalink.validation.integrators import amplitude_decay_per_cycle, fit_principal_root

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"

N = 3
DT = 2.0e-3
STEPS = 120
SCHEMES = [Newmark(), HHT(alpha=-0.1), GeneralizedAlpha(rho_inf=0.5)]


def _scheme(integrator: NewmarkFamily) -> dict[str, float]:
    return {
        "beta": integrator.beta,
        "gamma": integrator.gamma,
        "alpha_m": integrator.alpha_m,
        "alpha_f": integrator.alpha_f,
    }


def _constant_chain() -> tuple[LinearSystem, np.ndarray, np.ndarray]:
    """3-DOF clamped spring-mass chain, Rayleigh damping, a time-varying load; modes."""
    K, M = chain(N)
    C = rayleigh(M, K, alpha=0.5, beta=2.0e-4)
    r = np.array([3.0, -1.0, 10.0])

    def load(t: float) -> np.ndarray:
        # varies in time, so that the alpha_f R(t) term of the midpoint balance matters
        return r * (1.0 + math.sin(40.0 * t)) + np.array([0.0, 5.0 * t, 0.0])

    phi, w = modes(K, M)
    return LinearSystem(K=K, M=M, C=C, load=load), phi, w


def _system_at(system: LinearSystem):
    def system_at(t: float) -> StepMatrices:
        return StepMatrices(K=system.K, M=system.M, C=system.C, R=system.load_at(t))

    return system_at


def _start(system: LinearSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u0 = np.array([1.0e-3, -2.0e-3, 5.0e-4])
    v0 = np.array([0.1, 0.0, -0.05])
    return u0, v0, initial_acceleration(system, u0, v0)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


# ------------------------------------------------------------------ (a) constant matrices


@pytest.mark.parametrize("integrator", SCHEMES, ids=lambda s: s.name)
def test_direct_varying_with_constant_matrices_is_the_fixed_integrator(integrator) -> None:
    # reference: the fixed-structure NewmarkFamily.solve (modalink/solvers/time/newmark.py)
    system, _, _ = _constant_chain()
    u0, v0, a0 = _start(system)
    ref = integrator.solve(system, u0, v0, DT, STEPS)
    got = direct_varying(
        _system_at(system), u0, v0, a0, DT, STEPS, sp.eye(N), **_scheme(integrator)
    )
    np.testing.assert_array_equal(got.t, ref.t)
    assert _rel(got.u, ref.u) < 1e-12
    if integrator.alpha_f:
        # the midpoint balance is in force: Newmark on the same model is visibly different
        newmark = Newmark(integrator.beta, integrator.gamma).solve(system, u0, v0, DT, STEPS)
        assert _rel(newmark.u, ref.u) > 1e-6


@pytest.mark.parametrize("integrator", SCHEMES, ids=lambda s: s.name)
def test_modal_varying_all_modes_with_constant_matrices_is_the_fixed_integrator(
    integrator,
) -> None:
    # reference: the fixed-structure NewmarkFamily.solve; Rayleigh damping is diagonal in the
    # modes, so with all three modes the modal balance is the direct one (to round-off)
    system, phi, w = _constant_chain()
    u0, v0, a0 = _start(system)
    ref = integrator.solve(system, u0, v0, DT, STEPS)
    xi = 0.5 / (2.0 * w) + 2.0e-4 * w / 2.0  # Rayleigh ratios of C = 0.5 M + 2e-4 K
    basis = ModalBasis(shapes=phi, omegas=w, xi=xi)
    r0 = system.load_at(0.0)
    got = modal_varying(
        _system_at(system), lambda m, prev: basis, u0, v0, a0, DT, STEPS, sp.eye(N),
        **_scheme(integrator), r0=r0,
    )  # fmt: skip
    assert got.modes_used == N
    assert _rel(got.u, ref.u) < 1e-10


def test_r0_is_the_load_of_step_zero() -> None:
    # the default r0 is system_at(0).R: passing it explicitly gives the same numbers, while a
    # wrong R0 changes the first step (the alpha_f R0 term is used)
    system, _, _ = _constant_chain()
    u0, v0, a0 = _start(system)
    args = (_system_at(system), u0, v0, a0, DT, 5, sp.eye(N))
    hht = _scheme(HHT(alpha=-0.1))
    default = direct_varying(*args, **hht)
    explicit = direct_varying(*args, **hht, r0=system.load_at(0.0))
    wrong = direct_varying(*args, **hht, r0=np.zeros(N))
    np.testing.assert_array_equal(default.u, explicit.u)
    assert np.abs(wrong.u[1] - default.u[1]).max() > 0.0


def test_unstable_alphas_are_refused_naming_the_values() -> None:
    system, _, _ = _constant_chain()
    u0, v0, a0 = _start(system)
    args = (_system_at(system), u0, v0, a0, DT, 5, sp.eye(N))
    with pytest.raises(InputError, match=r"alpha_m = 0\.3, alpha_f = 0\.1"):
        direct_varying(*args, beta=0.36, gamma=0.7, alpha_m=0.3, alpha_f=0.1)
    with pytest.raises(InputError, match=r"alpha_f = 0\.6"):
        modal_varying(
            args[0], lambda m, prev: None, *args[1:], beta=0.36, gamma=0.7,  # type: ignore
            alpha_m=0.0, alpha_f=0.6,
        )  # fmt: skip


# ------------------------------------------------------------------ (c) SDOF decay


@pytest.mark.parametrize("Omega", [0.3, 0.8])
def test_hht_sdof_amplitude_decay_per_cycle_is_the_closed_form(Omega: float) -> None:
    # reference: modalink.validation.integrators.amplitude_decay_per_cycle (closed form from
    # the amplification matrix, Hilber-Hughes-Taylor 1977 / Hughes 1987 §9.1)
    hht = HHT(alpha=-0.1)
    omega, dt, n = 10.0, Omega / 10.0, 300
    K, M, C = sdof(omega)
    m = StepMatrices(K=K, M=M, C=None, R=np.zeros(1))
    u0, v0, a0 = np.ones(1), np.zeros(1), -(omega**2) * np.ones(1)
    expected = amplitude_decay_per_cycle(hht, Omega)
    assert expected > 1e-4  # HHT does dissipate at this Omega (else the test could not fail)
    basis = ModalBasis(shapes=np.ones((1, 1)), omegas=np.array([omega]), xi=np.zeros(1))
    runs = [
        direct_varying(lambda t: m, u0, v0, a0, dt, n, np.eye(1), **_scheme(hht)),
        modal_varying(lambda t: m, lambda s, p: basis, u0, v0, a0, dt, n, np.eye(1),
                      **_scheme(hht)),
    ]  # fmt: skip
    for run in runs:
        lam = fit_principal_root(run.u[:, 0], order=3)
        decay = 1.0 - abs(lam) ** (2.0 * math.pi / math.atan2(lam.imag, lam.real))
        assert decay == pytest.approx(expected, rel=1e-6)


# ------------------------------------------------------------------ (b), (d) the paper linkage


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def paper_newmark(paper):
    return simulate(paper, "direct", request=with_transient(paper, revolutions=0.1))


@pytest.mark.parametrize(
    ("kind", "extra", "expected"),
    [
        ("hht", {"alpha": -0.1}, {"alpha": -0.1}),
        ("generalized-alpha", {"rho_inf": 0.5}, {"rho_inf": 0.5}),
    ],
)
def test_moving_linkage_modal_all_modes_equals_direct_with_alpha_methods(
    paper, paper_newmark, kind, extra, expected
) -> None:
    # reference: the direct path (both solve the same discrete equations with every mode,
    # Rayleigh damping and a nonsingular lumped mass with rotary inertia)
    req = with_transient(paper, revolutions=0.1, integrator=kind, modal={"count": "all"}, **extra)
    direct = simulate(paper, "direct", request=req)
    modal = simulate(paper, "modal", request=req)
    assert len(direct.time) == 13  # 0.1 rev = 36 deg = 12 steps of 3 deg
    # rounding only: measured 2.3e-9 (Haswell) to 5.4e-9 (Nehalem kernel), up to 0.45 of the
    # floor eps * lambda_max / lambda_1 = 1.2e-8 (test_transient.round_off; the old 1e-8 was
    # below it): 8x the floor leaves 18x
    assert rel_error(modal, direct) < 8 * round_off(paper)
    for result in (direct, modal):
        assert result.integrator == kind
        for key, value in expected.items():
            assert result.parameters[key] == pytest.approx(value)
    # the chosen method is really used: it differs from Newmark at the paper's dt
    assert rel_error(direct, paper_newmark) > 1e-6


def test_simulate_paper_hht_no_longer_refused(paper) -> None:
    result = simulate(paper, "direct", request=with_transient(paper, integrator="hht",
                                                             revolutions=0.025))  # fmt: skip
    assert result.integrator == "hht"
    assert len(result.time) == 4  # 9 deg = 3 steps of 3 deg
    assert all(np.all(np.isfinite(v)) for v in result.series.values())


@pytest.mark.parametrize("path", ["direct", "modal"])
def test_central_difference_for_a_moving_mechanism_is_refused_clearly(paper, path) -> None:
    req = with_transient(paper, integrator="central-difference", revolutions=0.025)
    with pytest.raises(InputError) as err:
        simulate(paper, path, request=req)
    msg = str(err.value)
    assert "analysis.transient.integrator" in msg
    assert "'central-difference'" in msg
    assert "conditionally stable" in msg
