"""Tests of the analytic beam references (modalink.validation.beams)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from numpy.typing import NDArray
from scipy.integrate import quad

from modalink.elements import BeamTheory, mass_local, stiffness_local
from modalink.validation import beams
from modalink.validation.beams import BoundaryCondition

# steel, square 0.05 m section, κ = 5/6 (rectangle)
E = 210e9
NU = 0.3
G = E / (2 * (1 + NU))
RHO = 7850.0
H = 0.05
A = H * H
INERTIA = H**4 / 12.0
KAPPA_A = 5.0 / 6.0 * A

# Blevins, "Formulas for Natural Frequency and Mode Shape" (1979), Table 8-1: λ_i = β_i L.
BLEVINS_TABLE_8_1: dict[BoundaryCondition, list[float]] = {
    "clamped-free": [1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839],
    "clamped-clamped": [4.73004074, 7.85320462, 10.9956078, 14.1371655, 17.2787597],
    "free-free": [4.73004074, 7.85320462, 10.9956078, 14.1371655, 17.2787597],
    "pinned-pinned": [math.pi, 2 * math.pi, 3 * math.pi, 4 * math.pi, 5 * math.pi],
    "clamped-pinned": [3.92660231, 7.06858275, 10.21017612, 13.35176878, 16.49336143],
}


# --------------------------------------------------------------------------------------------
# Euler–Bernoulli roots and frequencies
# --------------------------------------------------------------------------------------------


def test_cantilever_roots_to_ten_digits() -> None:
    # Blevins Table 8-1 to 11 significant figures (also Leissa, "Vibration of Plates", 1969)
    roots = beams.euler_bernoulli_roots("clamped-free", 3)
    np.testing.assert_allclose(roots, [1.8751040687, 4.6940911330, 7.8547574382], rtol=1e-10)


@pytest.mark.parametrize("bc", list(BLEVINS_TABLE_8_1))
def test_roots_match_blevins_table(bc: BoundaryCondition) -> None:
    roots = beams.euler_bernoulli_roots(bc, 5)
    # Blevins prints 9 significant figures: half a unit in the 7th decimal at most
    np.testing.assert_allclose(roots, BLEVINS_TABLE_8_1[bc], rtol=0, atol=5e-8)
    assert np.all(np.diff(roots) > 0)


@pytest.mark.parametrize(
    ("bc", "asymptote"),
    [
        # Blevins Table 8-1, footnote: λ_i ≈ (2i − 1)π/2 (clamped-free),
        # (2i + 1)π/2 (clamped-clamped, free-free), (4i + 1)π/4 (clamped-pinned), iπ (pinned)
        ("clamped-free", lambda i: (2 * i - 1) * math.pi / 2),
        ("clamped-clamped", lambda i: (2 * i + 1) * math.pi / 2),
        ("free-free", lambda i: (2 * i + 1) * math.pi / 2),
        ("clamped-pinned", lambda i: (4 * i + 1) * math.pi / 4),
        ("pinned-pinned", lambda i: i * math.pi),
    ],
)
def test_large_roots_follow_the_asymptote(bc: BoundaryCondition, asymptote: object) -> None:
    n = 400  # βL ≈ 1250: cosh would overflow, the scaled equation must not
    roots = beams.euler_bernoulli_roots(bc, n)
    i = np.arange(1, n + 1)
    expected = np.array([asymptote(k) for k in i])  # type: ignore[operator]
    # the deviation decays like e^{-βL}: below 1e-6 from the 8th root on
    np.testing.assert_allclose(roots[7:], expected[7:], rtol=0, atol=1e-6)
    assert abs(roots[-1] - expected[-1]) <= 1e-11 * expected[-1]


@pytest.mark.parametrize("bc", list(BLEVINS_TABLE_8_1))
def test_roots_satisfy_the_unscaled_equation(bc: BoundaryCondition) -> None:
    # Blevins Table 8-1 frequency equations, unscaled, at moderate roots
    x = beams.euler_bernoulli_roots(bc, 6)
    residual = {
        "clamped-free": np.cos(x) * np.cosh(x) + 1,
        "clamped-clamped": np.cos(x) * np.cosh(x) - 1,
        "free-free": np.cos(x) * np.cosh(x) - 1,
        "pinned-pinned": np.sin(x) * np.sinh(x),
        "clamped-pinned": np.tan(x) - np.tanh(x),
    }[bc]
    scale = np.cosh(x) if bc != "clamped-pinned" else 1 / np.cos(x) ** 2
    assert np.all(np.abs(residual) <= 1e-13 * np.abs(scale) * x)


def test_euler_bernoulli_frequencies() -> None:
    L = 1.3
    c = math.sqrt(E * INERTIA / (RHO * A))
    w = beams.euler_bernoulli_frequencies("clamped-free", 2, E, INERTIA, RHO, A, L)
    # Blevins Table 8-1: ω1 = λ1²/L² sqrt(EI/m), λ1² = 3.51601527
    assert w[0] == pytest.approx(3.51601527 * c / L**2, rel=1e-8)
    # pinned-pinned: ω_i = (iπ/L)² sqrt(EI/m) exactly (Blevins Table 8-1, case 5)
    wp = beams.euler_bernoulli_frequencies("pinned-pinned", 3, E, INERTIA, RHO, A, L)
    np.testing.assert_allclose(wp, (np.arange(1, 4) * math.pi / L) ** 2 * c, rtol=1e-14)


def test_bar_frequencies() -> None:
    L, J, Ip = 0.9, 1.4e-6, 1.7e-6
    # fixed-free bar, ω_k = (2k−1)π/(2L) c; in Hz f_k = (2k−1)/(4L) c (wave equation)
    wt = beams.torsion_frequencies_clamped_free(3, G, J, RHO, Ip, L)
    c_t = math.sqrt(G * J / (RHO * Ip))
    np.testing.assert_allclose(
        wt / (2 * math.pi), [c_t / (4 * L), 3 * c_t / (4 * L), 5 * c_t / (4 * L)], rtol=1e-14
    )
    wa = beams.axial_frequencies_clamped_free(2, E, RHO, L)
    np.testing.assert_allclose(
        wa,
        [math.pi / (2 * L) * math.sqrt(E / RHO), 3 * math.pi / (2 * L) * math.sqrt(E / RHO)],
        rtol=1e-14,
    )


def test_bad_arguments_are_rejected() -> None:
    with pytest.raises(ValueError, match="'hinged-free'"):
        beams.euler_bernoulli_roots("hinged-free", 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n must be a positive integer, got 0"):
        beams.euler_bernoulli_roots("clamped-free", 0)
    with pytest.raises(ValueError, match="L must be finite and > 0, got -1.0"):
        beams.euler_bernoulli_frequencies("clamped-free", 1, E, INERTIA, RHO, A, -1.0)
    with pytest.raises(ValueError, match="both G and kappa_A"):
        beams.cantilever_tip_force(1.0, E, INERTIA, 1.0, G=G)


# --------------------------------------------------------------------------------------------
# Timoshenko cantilever
# --------------------------------------------------------------------------------------------


def _huang_residual(w: NDArray[np.float64], L: float) -> NDArray[np.float64]:
    """Huang's (1961) clamped-free frequency equation, relative residual at ω = w.

    2 + [b²(r² − s²)² + 2] cosh bα cos bβ − b(r² + s²)/sqrt(1 − b²r²s²) sinh bα sin bβ = 0,
    b² = ρAL⁴ω²/EI, r² = I/(AL²), s² = EI/(κAGL²),
    α, β = (1/√2) [∓(r² + s²) + sqrt((r² − s²)² + 4/b²)]^{1/2}
    (Huang, J. Appl. Mech. 28 (1961) 579; Han, Benaroya & Wei, J. Sound Vib. 225 (1999) 935).
    Complex arithmetic continues it above the cut-off, where α becomes imaginary.
    """
    b = np.sqrt(RHO * A * L**4 * w**2 / (E * INERTIA)).astype(complex)
    r2 = INERTIA / (A * L**2)
    s2 = E * INERTIA / (KAPPA_A * G * L**2)
    root = np.sqrt((r2 - s2) ** 2 + 4 / b**2)
    al = np.sqrt((-(r2 + s2) + root) / 2)
    be = np.sqrt(((r2 + s2) + root) / 2)
    t1 = (b**2 * (r2 - s2) ** 2 + 2) * np.cosh(b * al) * np.cos(b * be)
    t2 = b * (r2 + s2) / np.sqrt(1 - b**2 * r2 * s2) * np.sinh(b * al) * np.sin(b * be)
    res = 2 + t1 - t2
    out: NDArray[np.float64] = np.abs(res) / (2 + np.abs(t1) + np.abs(t2))
    return out


@pytest.mark.parametrize("L", [5.0, 0.5, 0.15])
def test_timoshenko_roots_satisfy_huangs_equation(L: float) -> None:
    w = beams.timoshenko_frequencies_clamped_free(8, E, G, RHO, A, INERTIA, KAPPA_A, L)
    assert np.all(_huang_residual(w, L) < 1e-11)
    assert np.all(np.diff(w) > 0)


def test_timoshenko_below_euler_bernoulli_and_tends_to_it_for_slender_beams() -> None:
    for L in (5.0, 0.5, 0.15):
        wt = beams.timoshenko_frequencies_clamped_free(6, E, G, RHO, A, INERTIA, KAPPA_A, L)
        we = beams.euler_bernoulli_frequencies("clamped-free", 6, E, INERTIA, RHO, A, L)
        # Rayleigh: shear flexibility and rotary inertia lower every frequency
        assert np.all(wt < we)
    L = 100 * H  # L/h = 100
    wt = beams.timoshenko_frequencies_clamped_free(2, E, G, RHO, A, INERTIA, KAPPA_A, L)
    we = beams.euler_bernoulli_frequencies("clamped-free", 2, E, INERTIA, RHO, A, L)
    assert np.all(np.abs(wt / we - 1) < 1e-3)
    # first-order slenderness correction: 1 − ω_T/ω_EB = O((h/L)²), ~1e-4 for mode 1
    assert 1e-5 < 1 - wt[0] / we[0] < 1e-3


def test_timoshenko_characteristic_is_continuous_through_the_cutoff() -> None:
    L = 0.15
    wc = beams.timoshenko_cutoff_frequency(G, RHO, INERTIA, KAPPA_A)
    # sqrt(κGA/(ρI)) (Han, Benaroya & Wei 1999, §6)
    assert wc == pytest.approx(math.sqrt(G * KAPPA_A / (RHO * INERTIA)), rel=1e-15)
    eps = np.array([-1e-7, -1e-9, 0.0, 1e-9, 1e-7])
    f = beams.timoshenko_characteristic_clamped_free(
        wc * (1 + eps), E, G, RHO, A, INERTIA, KAPPA_A, L
    )
    assert np.all(np.isfinite(f))
    assert np.ptp(f) < 1e-5 * max(1.0, np.abs(f).max())


def _cantilever_fe(L: float, n_el: int, theory: BeamTheory) -> NDArray[np.float64]:
    """Bending (x–y plane) frequencies of an n_el-element consistent-mass cantilever."""
    Le = np.full(n_el, L / n_el)
    k = stiffness_local(Le, E, G, A, INERTIA, INERTIA, 0.141 * H**4, KAPPA_A, KAPPA_A, theory)
    m = mass_local(
        Le,
        RHO,
        A,
        INERTIA,
        INERTIA,
        2 * INERTIA,
        E,
        G,
        KAPPA_A,
        KAPPA_A,
        theory,
        "consistent",
        True,
    )
    planar = [1, 5, 7, 11]  # v1, r1z, v2, r2z
    n = 2 * (n_el + 1)
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    for e in range(n_el):  # assembly of a straight chain: element e spans planar DOFs 2e..2e+3
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += k[e][np.ix_(planar, planar)]
        M[s, s] += m[e][np.ix_(planar, planar)]
    w2 = scipy.linalg.eigh(K[2:, 2:], M[2:, 2:], eigvals_only=True)  # node 0 clamped
    return np.sqrt(w2)


def test_timoshenko_roots_agree_with_a_fine_mesh_in_both_spectra() -> None:
    # Consistent-mass Ritz models bound every eigenvalue from above and converge to it;
    # the stubby beam (L/h = 3) puts modes above the cut-off, so a missed or spurious
    # analytic root would shift the mode count and fail this check.
    L = 3 * H
    n_modes = 8
    exact = beams.timoshenko_frequencies_clamped_free(n_modes, E, G, RHO, A, INERTIA, KAPPA_A, L)
    wc = beams.timoshenko_cutoff_frequency(G, RHO, INERTIA, KAPPA_A)
    assert np.count_nonzero(exact > wc) >= 2
    coarse = _cantilever_fe(L, 10, "timoshenko")[:n_modes]
    fine = _cantilever_fe(L, 40, "timoshenko")[:n_modes]
    assert np.all(fine >= exact * (1 - 1e-12))
    assert np.all(fine / exact - 1 < 6e-3)
    assert np.all(fine - exact < (coarse - exact) / 8)  # O(h²) or better


def test_euler_bernoulli_roots_agree_with_a_fine_mesh() -> None:
    L = 1.0
    exact = beams.euler_bernoulli_frequencies("clamped-free", 5, E, INERTIA, RHO, A, L)
    fe = _cantilever_fe(L, 20, "euler-bernoulli")[:5]
    assert np.all(fe >= exact * (1 - 1e-12))
    assert np.all(fe / exact - 1 < 1e-3)


# --------------------------------------------------------------------------------------------
# statics
# --------------------------------------------------------------------------------------------


def test_tip_formulas_by_the_unit_load_method() -> None:
    # Castigliano / unit load (Roark's Formulas, 7th ed., §4.5): δ = ∫ M m/EI dx + ∫ V v/κGA dx,
    # with M, V of the load and m, v of a unit load at the tip, integrated numerically.
    L, P, M0, T0 = 0.8, 1.5e3, 2.0e2, 50.0
    EI, kGA = E * INERTIA, G * KAPPA_A
    bend = quad(lambda x: (P * (L - x)) * (L - x) / EI, 0, L)[0]
    shear = quad(lambda x: P * 1.0 / kGA, 0, L)[0]
    slope = quad(lambda x: (P * (L - x)) * 1.0 / EI, 0, L)[0]
    eb = beams.cantilever_tip_force(P, E, INERTIA, L)
    assert eb.deflection == pytest.approx(bend, rel=1e-12)
    assert eb.rotation == pytest.approx(slope, rel=1e-12)
    tim = beams.cantilever_tip_force(P, E, INERTIA, L, G=G, kappa_A=KAPPA_A)
    assert tim.deflection == pytest.approx(bend + shear, rel=1e-12)
    assert tim.rotation == pytest.approx(slope, rel=1e-12)
    mom = beams.cantilever_tip_moment(M0, E, INERTIA, L)
    assert mom.deflection == pytest.approx(quad(lambda x: M0 * (L - x) / EI, 0, L)[0], rel=1e-12)
    assert mom.rotation == pytest.approx(quad(lambda x: M0 / EI, 0, L)[0], rel=1e-12)
    J = 1.1e-6
    twist = quad(lambda x: T0 / (G * J), 0, L)[0]  # ∫ T t/GJ dx
    assert beams.cantilever_tip_torque(T0, G, J, L) == pytest.approx(twist, rel=1e-12)
    stretch = quad(lambda x: P / (E * A), 0, L)[0]  # ∫ N n/EA dx
    assert beams.cantilever_tip_axial(P, E, A, L) == pytest.approx(stretch, rel=1e-12)
