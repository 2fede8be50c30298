"""Damping helpers: Rayleigh, Rayleigh from two ratios, classical modal damping matrix."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_time_support import chain, modes

from modalink.exceptions import InputError
from modalink.solvers.time import modal_damping_matrix, rayleigh, rayleigh_from_ratios


def test_rayleigh_is_alpha_m_plus_beta_k() -> None:
    K, M = chain(6)
    C = rayleigh(M, K, 0.3, 2e-4)
    np.testing.assert_allclose(C.toarray(), 0.3 * M.toarray() + 2e-4 * K.toarray(), rtol=1e-15)
    assert C.format == "csr"


@pytest.mark.parametrize(("alpha", "beta", "value"), [(-0.1, 0.0, "-0.1"), (0.0, math.nan, "nan")])
def test_rayleigh_refuses_negative_or_non_finite(alpha: float, beta: float, value: str) -> None:
    K, M = chain(3)
    with pytest.raises(InputError, match=value):
        rayleigh(M, K, alpha, beta)


def test_rayleigh_from_equal_ratios_matches_chopra_closed_form() -> None:
    # Chopra, Dynamics of Structures, §11.4 (equal ratios xi at omega_i and omega_j):
    # alpha = 2 xi omega_i omega_j / (omega_i + omega_j), beta = 2 xi / (omega_i + omega_j)
    wi, wj, xi = 10.0, 40.0, 0.05
    a, b = rayleigh_from_ratios(wi, wj, xi, xi)
    assert a == pytest.approx(2 * xi * wi * wj / (wi + wj), rel=1e-14)
    assert b == pytest.approx(2 * xi / (wi + wj), rel=1e-14)


def test_rayleigh_from_ratios_reproduces_both_ratios() -> None:
    wi, wj, xi_i, xi_j = 3.0, 27.0, 0.02, 0.07
    a, b = rayleigh_from_ratios(wi, wj, xi_i, xi_j)
    for w, xi in ((wi, xi_i), (wj, xi_j)):
        assert a / (2 * w) + b * w / 2 == pytest.approx(xi, rel=1e-13)
    # and through the matrices: modal ratios of C = alpha M + beta K on a chain
    K, M = chain(8)
    phi, w = modes(K, M)
    a, b = rayleigh_from_ratios(w[0], w[3], 0.02, 0.03)
    C = rayleigh(M, K, a, b)
    ratios = np.diag(phi.T @ (C @ phi)) / (2 * w)
    assert ratios[0] == pytest.approx(0.02, rel=1e-10)
    assert ratios[3] == pytest.approx(0.03, rel=1e-10)


@pytest.mark.parametrize(
    ("args", "value"),
    [
        ((0.0, 1.0, 0.05, 0.05), "0.0"),
        ((5.0, 5.0, 0.05, 0.05), "5.0"),
        ((1.0, 2.0, -0.01, 0.05), "-0.01"),
        ((1.0, math.inf, 0.05, 0.05), "inf"),
    ],
)
def test_rayleigh_from_ratios_refuses_bad_input(args: tuple, value: str) -> None:
    with pytest.raises(InputError, match=value):
        rayleigh_from_ratios(*args)


def test_modal_damping_matrix_diagonalises_to_2_xi_omega() -> None:
    K, M = chain(10)
    phi, w = modes(K, M)
    xi = np.linspace(0.01, 0.1, 10)
    C = modal_damping_matrix(M, phi, w, xi)
    np.testing.assert_allclose(C.toarray(), C.toarray().T, rtol=0, atol=1e-15 * np.abs(C).max())
    np.testing.assert_allclose(
        phi.T @ (C @ phi), np.diag(2 * xi * w), atol=1e-10 * np.max(2 * xi * w)
    )


def test_modal_damping_matrix_truncated_leaves_other_modes_undamped() -> None:
    K, M = chain(10)
    phi, w = modes(K, M)
    C = modal_damping_matrix(M, phi[:, :3], w[:3], 0.05)
    D = phi.T @ (C @ phi)
    np.testing.assert_allclose(np.diag(D)[:3], 2 * 0.05 * w[:3], rtol=1e-10)
    assert np.max(np.abs(D[3:, :])) <= 1e-10 * np.max(np.abs(D))


@pytest.mark.parametrize(
    ("shapes_cols", "omegas", "xi", "fragment"),
    [
        (3, [1.0, 2.0], 0.05, r"\(3,\)"),
        (2, [1.0, -2.0], 0.05, "-2"),
        (2, [1.0, 2.0], [0.05, math.nan], "finite"),
    ],
)
def test_modal_damping_matrix_refuses_bad_input(
    shapes_cols: int, omegas: list, xi: object, fragment: str
) -> None:
    K, M = chain(4)
    phi, _ = modes(K, M)
    with pytest.raises(InputError, match=fragment):
        modal_damping_matrix(M, phi[:, :shapes_cols], omegas, xi)
