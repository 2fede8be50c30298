"""Property suite of solve_modes over every backend, and the hard cases.

Reference eigenvalues are certified in this file, independently of every backend: a dense
``scipy.linalg.eigh`` of the (statically condensed, where M is singular) pencil seeds them, and
bisection on Sturm counts computed in 50-digit arithmetic (:mod:`modalink.validation.inertia`)
brackets each one to 1e-13 relative. ``eigh`` alone is not accurate enough for that role: its
absolute error is about eps * lambda_max, i.e. 1.4e-9 relative on the lowest mode of the
40-element lumped cantilever (lambda_max / lambda_1 ~ 1e7), and it rounds differently on
different BLAS kernels. Reference vectors are ``eigh``'s. A comment names any other source.

Tolerances: against the certified values, the backends' eigenvalues must agree to
:data:`BACKEND_RTOL`. They converge to a relative eigenvalue tolerance of 1e-10 (the default
``tolerance``) and their rounding error on these pencils was measured at 3e-11 at most (the
subspace backend on the lumped cantilever; ARPACK 1.5e-12); 1e-9 leaves a factor of 30 for
other BLAS kernels while still catching a wrong or missed mode (relative gaps here >= 1e-3).
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Callable
from dataclasses import FrozenInstanceError
from typing import Any

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp

from modalink.exceptions import (
    BackendMissingError,
    CertificateError,
    ConvergenceError,
    InputError,
    SingularSystemError,
)
from modalink.solvers import Certificate, Modes, solve_modes
from modalink.solvers.eigen import certify, mac, normalize
from modalink.solvers.eigen import subspace as subspace_backend
from modalink.solvers.eigen._linalg import inertia_below
from modalink.validation.inertia import certified_eigenvalues
from modalink.validation.mikota import mikota_eigenvalues, mikota_pair

BACKENDS = [
    "subspace",
    "arpack",
    "dense",
    pytest.param("slepc", marks=pytest.mark.slepc),
]

#: Half-width of the certified reference brackets, relative (see the module docstring).
REFERENCE_RTOL = 1e-13
#: What the backends must deliver against the certified reference (see the module docstring).
BACKEND_RTOL = 1e-9


# --------------------------------------------------------------------------- problems


def chain(n: int = 120, seed: int = 3) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Fixed-free spring-mass chain with random springs and masses (simple eigenvalues)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(1.0, 3.0, n)  # spring i joins mass i-1 (ground for i = 0) and mass i
    main = k + np.r_[k[1:], 0.0]
    K = sp.diags([-k[1:], main, -k[1:]], [-1, 0, 1], format="csr")
    M = sp.diags(rng.uniform(0.5, 2.0, n), format="csr")
    return sp.csr_matrix(K), sp.csr_matrix(M)


def grid(nx: int = 14) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Dirichlet Laplacian on a square nx-by-nx grid: symmetric, double eigenvalues.

    Eigenvalues 4 - 2 cos(i pi/(nx+1)) - 2 cos(j pi/(nx+1)): (i, j) and (j, i) coincide.
    """
    T = sp.diags([-np.ones(nx - 1), 2.0 * np.ones(nx), -np.ones(nx - 1)], [-1, 0, 1])
    eye = sp.identity(nx)
    K = sp.kron(T, eye) + sp.kron(eye, T)
    return sp.csr_matrix(K), sp.csr_matrix(sp.identity(nx * nx))


def lumped_cantilever(elements: int = 40) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Euler-Bernoulli cantilever, DOFs (w, theta) per node, lumped mass on w only.

    Unit EI, rho A, length 1. The rotations are massless: M is singular, the finite
    spectrum has ``elements`` eigenvalues.
    """
    h = 1.0 / elements
    ke = (
        np.array(
            [
                [12.0, 6 * h, -12.0, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12.0, -6 * h, 12.0, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
        / h**3
    )
    ndof = 2 * (elements + 1)
    Kf = np.zeros((ndof, ndof))
    mf = np.zeros(ndof)
    for e in range(elements):
        idx = np.arange(2 * e, 2 * e + 4)
        Kf[np.ix_(idx, idx)] += ke
        mf[2 * e] += 0.5 * h
        mf[2 * e + 2] += 0.5 * h
    free = np.arange(2, ndof)  # node 0 clamped
    return sp.csr_matrix(Kf[np.ix_(free, free)]), sp.csr_matrix(sp.diags(mf[free]))


def free_chain(n: int = 60, seed: int = 5) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Free-free spring-mass chain: K singular, one rigid-body mode (the translation)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(1.0, 2.0, n - 1)
    main = np.r_[k, 0.0] + np.r_[0.0, k]
    K = sp.diags([-k, main, -k], [-1, 0, 1], format="csr")
    M = sp.diags(rng.uniform(1.0, 2.0, n), format="csr")
    return sp.csr_matrix(K), sp.csr_matrix(M)


def reference(K: Any, M: Any, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Lowest finite eigenpairs: certified eigenvalues, ``eigh`` vectors (module docstring)."""
    Kd, Md = np.asarray(sp.csr_matrix(K).toarray()), np.asarray(sp.csr_matrix(M).toarray())
    key = hashlib.sha256(Kd.tobytes() + Md.tobytes() + str((Kd.shape, count)).encode()).hexdigest()
    if key not in _REFERENCES:
        _REFERENCES[key] = _certified_reference(Kd, Md, count)
    lam, vec = _REFERENCES[key]
    return lam.copy(), vec.copy()


_REFERENCES: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # certification costs ~1 s: once each


def _certified_reference(
    Kd: np.ndarray, Md: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray]:
    zero = np.all(Md == 0.0, axis=1)
    mass = ~zero
    if zero.any():
        T = np.linalg.solve(Kd[np.ix_(zero, zero)], Kd[np.ix_(zero, mass)])
        S = Kd[np.ix_(mass, mass)] - Kd[np.ix_(mass, zero)] @ T
        lam, vm = scipy.linalg.eigh(S, Md[np.ix_(mass, mass)], subset_by_index=[0, count - 1])
        vec = np.zeros((Kd.shape[0], count))
        vec[mass] = vm
        vec[zero] = -T @ vm
    else:
        lam, vec = scipy.linalg.eigh(Kd, Md, subset_by_index=[0, count - 1])
    # brackets on the original pencil (the massless DOFs' infinite eigenvalues never count);
    # a zero (rigid-body) eigenvalue gets an absolute half-width relative to the largest one
    floor = 1e-3 * REFERENCE_RTOL * float(np.max(np.abs(lam)))
    certified, half = certified_eigenvalues(Kd, Md, lam, rtol=REFERENCE_RTOL, atol=floor)
    assert np.all(half <= REFERENCE_RTOL * np.abs(certified) + floor)
    return certified, vec


Pencil = tuple[sp.csr_matrix, sp.csr_matrix]
PROBLEMS: dict[str, tuple[Callable[[], Pencil], int]] = {
    "chain": (chain, 10),
    "grid": (grid, 12),
    "lumped": (lumped_cantilever, 8),
}


def clusters(lam: np.ndarray, rtol: float = 1e-8) -> list[np.ndarray]:
    """Index groups of (numerically) equal eigenvalues."""
    groups: list[list[int]] = [[0]]
    for i in range(1, lam.size):
        if abs(lam[i] - lam[i - 1]) <= rtol * abs(lam[i]):
            groups[-1].append(i)
        else:
            groups.append([i])
    return [np.array(g) for g in groups]


# --------------------------------------------------------------------------- properties


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("problem", sorted(PROBLEMS))
def test_properties_against_dense_reference(backend: Any, problem: str) -> None:
    build, count = PROBLEMS[problem]
    K, M = build()
    modes = solve_modes(K, M, count, solver=backend, seed=1)
    cert = modes.certificate
    assert cert.passed, cert.failures
    assert cert.max_relative_residual <= 1e-8
    assert cert.max_orthogonality_error <= 1e-10
    assert cert.sturm_ok
    assert modes.shapes.shape == (K.shape[0], count)
    assert np.all(np.diff(modes.frequencies_hz) >= 0.0)
    # two more reference pairs: a cluster cut by ``count`` is compared as a whole eigenspace
    lam_ext, vec_ext = reference(K, M, count + 2)
    lam_ref = lam_ext[:count]
    np.testing.assert_allclose(modes.eigenvalues, lam_ref, rtol=BACKEND_RTOL, atol=0.0)
    np.testing.assert_allclose(
        modes.frequencies_hz, np.sqrt(lam_ref) / (2 * np.pi), rtol=BACKEND_RTOL, atol=0.0
    )
    groups = [g for g in clusters(lam_ext) if g[0] < count]
    M_mac = mac(modes.shapes, vec_ext, M)
    for g in groups:
        mine = g[g < count]
        if g.size == 1:
            assert M_mac[g[0], g[0]] >= 0.9999
        else:  # principal angles between the returned vectors and the reference eigenspace
            angles = scipy.linalg.subspace_angles(modes.shapes[:, mine], vec_ext[:, g])
            assert np.max(angles) <= 1e-6
    if problem == "grid":
        assert any(g.size > 1 for g in groups)  # the case really has multiplicities
    if problem == "lumped":
        assert modes.massless_dofs == K.shape[0] // 2
        assert cert.sturm_count == count


@pytest.mark.parametrize("backend", BACKENDS)
def test_mikota_pair_exact_eigenvalues(backend: Any) -> None:
    # exact eigenvalues 1, 4, 9, ... (Mikota, ZAMM 81 (2001) S201; scipy MikotaPair docs)
    K, M = mikota_pair(100)
    modes = solve_modes(K, M, 12, solver=backend)
    np.testing.assert_allclose(modes.eigenvalues, mikota_eigenvalues(100)[:12], rtol=1e-10)
    np.testing.assert_allclose(modes.frequencies_hz * 2 * np.pi, np.arange(1, 13), rtol=1e-10)


def test_mikota_pair_matches_scipy_definition() -> None:
    from scipy.sparse.linalg._special_sparse_arrays import MikotaPair

    K, M = mikota_pair(9)
    ref = MikotaPair(9)  # scipy >= 1.12 reference implementation
    np.testing.assert_array_equal(K.toarray(), ref.k.toarray())
    np.testing.assert_array_equal(M.toarray(), ref.m.toarray())
    np.testing.assert_array_equal(mikota_eigenvalues(9), np.asarray(ref.eigenvalues(), dtype=float))


@pytest.mark.parametrize("backend", BACKENDS)
def test_repeated_eigenvalue_split_by_count(backend: Any) -> None:
    # grid eigenvalues 2..3 are a double pair (i, j) = (1, 2), (2, 1); count = 2 splits it
    K, M = grid(10)
    modes = solve_modes(K, M, 2, solver=backend)
    lam_ref, _ = reference(K, M, 3)
    assert lam_ref[1] == pytest.approx(lam_ref[2], rel=1e-12)
    np.testing.assert_allclose(modes.eigenvalues, lam_ref[:2], rtol=BACKEND_RTOL)
    cert = modes.certificate
    assert cert.sturm_ok
    assert "splits a repeated eigenvalue" in cert.sturm_note
    assert cert.sturm_count == 1  # bound moved below the double eigenvalue


@pytest.mark.parametrize("backend", BACKENDS)
def test_rigid_body_modes_with_negative_shift(backend: Any) -> None:
    K, M = free_chain()
    modes = solve_modes(K, M, 4, solver=backend, shift=-0.01)
    assert modes.certificate.passed, modes.certificate.failures
    assert abs(modes.eigenvalues[0]) <= 1e-10
    # the rigid-body mode is the uniform translation, M-normalized: 1/sqrt(total mass)
    total = M.sum()
    np.testing.assert_allclose(modes.shapes[:, 0], 1.0 / np.sqrt(total), rtol=1e-6)
    lam_ref = reference(K, M, 4)[0]
    np.testing.assert_allclose(modes.eigenvalues[1:], lam_ref[1:], rtol=BACKEND_RTOL)
    # the Sturm count includes the ~0 eigenvalue
    assert modes.certificate.sturm_count == 4


@pytest.mark.parametrize("backend", BACKENDS)
def test_rigid_body_modes_without_shift_raise(backend: Any) -> None:
    K, M = free_chain()
    with pytest.raises(SingularSystemError, match="negative shift"):
        solve_modes(K, M, 3, solver=backend)


@pytest.mark.parametrize("backend", BACKENDS)
def test_positive_shift_window(backend: Any) -> None:
    K, M = chain(80)
    lam_all = reference(K, M, 16)[0]  # the window and its neighbours
    sigma = 0.5 * (lam_all[10] + lam_all[11])
    modes = solve_modes(K, M, 4, solver=backend, shift=sigma)
    nearest = np.sort(lam_all[np.argsort(np.abs(lam_all - sigma))[:4]])
    np.testing.assert_allclose(modes.eigenvalues, nearest, rtol=BACKEND_RTOL)
    assert modes.certificate.passed
    assert modes.certificate.skipped_below == 9  # lam_all[9..12] are the window
    # the rounding check needs every mode above the shift; here it says why it did not run
    assert "interior window" in modes.certificate.rounding_note
    assert modes.certificate.max_rounding_gap == 0.0


def test_lumped_statically_condensed_frequencies() -> None:
    # finite frequencies = those of (K_mm - K_m0 K_00^-1 K_0m, M_mm): certified reference
    K, M = lumped_cantilever(30)
    th = np.arange(1, K.shape[0], 2)
    lam_ref = reference(K, M, 30)[0]
    modes = solve_modes(K, M, 30, solver="subspace")  # the whole finite spectrum
    # With the whole spectrum in the basis, mode i is only good to ~eps * lambda_max / lambda_i
    # (the Rayleigh-Ritz step is then a dense solve of the condensed pencil; lam_ref[-1] is
    # lambda_max): 6.9e-10 on lambda_1 here, close to BACKEND_RTOL. Measured on lambda_1:
    # 1.9e-10 (Haswell), 5.7e-10 (Prescott kernel; 0.8 of the floor): 10x that floor per mode
    # (6.9e-9 on lambda_1, far below the relative gaps here, >= 0.029), >= BACKEND_RTOL.
    rtol = np.maximum(BACKEND_RTOL, 10 * np.finfo(float).eps * lam_ref[-1] / lam_ref)
    assert np.all(np.abs(modes.eigenvalues - lam_ref) <= rtol * lam_ref)
    assert modes.massless_dofs == 30
    np.testing.assert_array_equal(modes.massless_index, th)
    # Euler-Bernoulli cantilever: omega_1 = 1.875104^2 sqrt(EI / rho A L^4)
    # (Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1); lumped FE, 30 el.
    assert np.sqrt(modes.eigenvalues[0]) == pytest.approx(1.875104068711961**2, rel=2e-3)


def test_start_vector_in_mass_null_space_is_dropped() -> None:
    K, M = lumped_cantilever(20)
    n = K.shape[0]
    start = np.zeros((n, 2))
    start[1, 0] = 1.0  # a rotation: massless, M @ start = 0
    start[3, 1] = 1.0
    modes = solve_modes(K, M, 4, solver="subspace", start=start)
    lam_ref, _ = reference(K, M, 4)
    np.testing.assert_allclose(modes.eigenvalues, lam_ref, rtol=BACKEND_RTOL)


# --------------------------------------------------------------------------- Sturm check


def test_inertia_matches_dense_eigenvalues() -> None:
    rng = np.random.default_rng(11)
    for n in (30, 150, 400):  # dense LDL^T path (n <= 64) and sparse splu pivots
        A = sp.random(n, n, density=0.05, random_state=rng)
        A = sp.csr_matrix(A + A.T + sp.diags(rng.normal(size=n) * 3.0))
        zero = sp.csr_matrix((n, n))
        result = inertia_below(A, zero, 0.0)
        expected = int(np.count_nonzero(np.linalg.eigvalsh(A.toarray()) < 0))
        assert result.negative == expected
        assert result.method == ("ldl" if n <= 64 else "splu")


def test_inertia_counts_finite_eigenvalues_with_singular_mass() -> None:
    K, M = lumped_cantilever(40)  # n = 80 > 64: sparse pivots
    lam = reference(K, M, 40)[0]
    for sigma in (0.5 * lam[0], 0.5 * (lam[4] + lam[5]), 2.0 * lam[-1]):
        res = inertia_below(K, M, sigma)
        assert res.method == "splu"
        assert res.negative == np.count_nonzero(lam < sigma)


@pytest.mark.parametrize("dropped", [0, 3, 6])
def test_sturm_check_catches_a_dropped_mode(dropped: int) -> None:
    K, M = chain()
    good = solve_modes(K, M, 8, solver="dense")
    keep = np.delete(np.arange(8), dropped)
    cert = certify(
        K,
        M,
        good.eigenvalues[keep],
        good.shapes[:, keep],
        zero_tolerance=1e-12 * float(np.max(K.diagonal() / M.diagonal())),
    )
    assert cert.max_relative_residual <= 1e-8  # the remaining pairs are all correct
    assert not cert.sturm_ok
    assert not cert.passed
    assert cert.sturm_count == cert.sturm_expected + 1


def test_dropped_mode_raises_certificate_error(monkeypatch: pytest.MonkeyPatch) -> None:
    K, M = chain()
    lam3 = reference(K, M, 3)[0][2]
    real = subspace_backend._solve

    def dropping(*args: Any, **kwargs: Any) -> Any:
        # a backend that never returns the third mode, not even in the deflated repair passes
        raw = real(*args, **kwargs)
        keep = np.abs(raw.eigenvalues - lam3) > 1e-6 * lam3
        return raw._replace(eigenvalues=raw.eigenvalues[keep], vectors=raw.vectors[:, keep])

    monkeypatch.setattr(subspace_backend, "_solve", dropping)
    with pytest.raises(CertificateError, match="Sturm check failed") as info:
        solve_modes(K, M, 6, solver="subspace")
    result = info.value.result
    assert isinstance(result, Modes)
    assert result.certificate.deflation_passes == 2
    assert lam3 not in result.eigenvalues
    with pytest.warns(RuntimeWarning, match="Sturm"):
        warned = solve_modes(K, M, 6, solver="subspace", on_failure="warn")
    assert not warned.certificate.passed


def test_missed_mode_is_repaired_by_a_deflated_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    K, M = chain()
    lam_ref = reference(K, M, 6)[0]
    real = subspace_backend._solve
    calls: list[bool] = []

    def first_call_drops(*args: Any, **kwargs: Any) -> Any:
        # e.g. a Krylov method that missed a copy of a repeated eigenvalue: only the first run
        raw = real(*args, **kwargs)
        calls.append(kwargs.get("deflate") is not None)
        if len(calls) > 1:
            return raw
        order = np.argsort(raw.eigenvalues)
        keep = order[np.arange(order.size) != 2]
        return raw._replace(eigenvalues=raw.eigenvalues[keep], vectors=raw.vectors[:, keep])

    monkeypatch.setattr(subspace_backend, "_solve", first_call_drops)
    modes = solve_modes(K, M, 6, solver="subspace")
    assert calls == [False, True]  # the repair pass was deflated against the found modes
    assert modes.certificate.passed
    assert modes.certificate.deflation_passes == 1
    np.testing.assert_allclose(modes.eigenvalues, lam_ref, rtol=BACKEND_RTOL)


def test_residual_failure_detected() -> None:
    K, M = chain()
    good = solve_modes(K, M, 4, solver="dense")
    bad_shapes = np.array(good.shapes)
    bad_shapes[:, 1] += 1e-4 * good.shapes[:, 3]
    cert = certify(K, M, good.eigenvalues, bad_shapes, zero_tolerance=1e-12)
    assert cert.max_relative_residual > 1e-8
    assert cert.max_orthogonality_error > 1e-10
    assert len(cert.failures) == 2


# --------------------------------------------------------------------------- subspace


def test_warm_start_needs_fewer_iterations() -> None:
    K, M = chain(300)
    cold = solve_modes(K, M, 8, solver="subspace", seed=4)
    # the previous crank position: a slightly perturbed pair
    scale = sp.diags(1.0 + 1e-4 * np.sin(np.arange(300.0)))  # 1e-4 relative change
    K2 = sp.csr_matrix(scale @ K @ scale)
    previous = solve_modes(K2, M, 8, solver="subspace", seed=4)
    warm = solve_modes(K, M, 8, solver="subspace", seed=4, start=previous.shapes)
    assert warm.certificate.passed
    np.testing.assert_allclose(warm.eigenvalues, cold.eigenvalues, rtol=1e-10)
    assert warm.certificate.iterations < cold.certificate.iterations
    assert warm.certificate.iterations <= 0.75 * cold.certificate.iterations


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_subspace_reaches_its_residual_target_on_slow_convergence(seed: int) -> None:
    # the grid's double eigenvalues converge slowly but steadily; the iteration must not take
    # that for rounding-level stagnation: its residual target is 1e-9 (subspace.py), and the
    # grid's rounding floor (eps * lambda_max / lambda_1 ~ 1e-14) is far below it. With a
    # 5-iteration stagnation rule seeds 1 and 3 stopped at 4.6e-9 and 9.3e-9 (Sandybridge kernel).
    # The iteration measures the target through its product identity; the certificate's direct
    # residual of the returned vectors was up to 1.3x that (seed 5, Sandybridge): bound 2e-9.
    K, M = grid()
    modes = solve_modes(K, M, 12, solver="subspace", seed=seed)
    assert modes.certificate.max_relative_residual <= 2e-9


def test_subspace_iteration_vectors() -> None:
    # Bathe, Finite Element Procedures (2014) §11.6: q = min(2p, p + 8)
    assert subspace_backend.iteration_vectors(3, 1000) == 6
    assert subspace_backend.iteration_vectors(20, 1000) == 28
    assert subspace_backend.iteration_vectors(20, 24) == 24
    K, M = chain(50)
    modes = solve_modes(K, M, 5, solver="subspace")
    assert modes.certificate.backend == "subspace:q=10"


def test_convergence_error_carries_partial_modes() -> None:
    K, M = chain(200)
    with pytest.raises(ConvergenceError, match="did not converge in 3") as info:
        solve_modes(K, M, 6, solver="subspace", max_iterations=3)
    partial = info.value.partial
    assert isinstance(partial, Modes)
    assert partial.count == 6
    assert partial.certificate.iterations == 3


# --------------------------------------------------------------------------- results


@pytest.mark.parametrize(
    "backend", ["subspace", "arpack", pytest.param("slepc", marks=pytest.mark.slepc)]
)
def test_reproducible_with_same_seed(backend: Any) -> None:
    K, M = chain(150)
    a = solve_modes(K, M, 6, solver=backend, seed=123)
    b = solve_modes(K, M, 6, solver=backend, seed=123)
    c = solve_modes(K, M, 6, solver=backend, seed=np.random.default_rng(123))
    np.testing.assert_array_equal(a.eigenvalues, b.eigenvalues)
    np.testing.assert_array_equal(a.shapes, b.shapes)
    np.testing.assert_array_equal(a.shapes, c.shapes)
    assert a.certificate.seed == 123
    assert c.certificate.seed is None


def test_default_rng_is_reproducible() -> None:
    K, M = chain(100)
    a = solve_modes(K, M, 4)
    b = solve_modes(K, M, 4)
    np.testing.assert_array_equal(a.shapes, b.shapes)
    assert a.certificate.seed == 0


def test_sign_convention_and_frozen_results() -> None:
    K, M = chain(60)
    modes = solve_modes(K, M, 5)
    for j in range(5):
        col = modes.shapes[:, j]
        assert col[np.argmax(np.abs(col))] > 0
    with pytest.raises(ValueError, match="read-only"):
        modes.shapes[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        modes.certificate.relative_residuals[0] = 1.0
    with pytest.raises(FrozenInstanceError):
        modes.solver = "x"  # type: ignore[misc]
    assert isinstance(modes.certificate, Certificate)
    with pytest.raises(FrozenInstanceError):
        modes.certificate.sturm_ok = False  # type: ignore[misc]


def test_to_json_interface_format() -> None:
    K, M = lumped_cantilever(10)
    modes = solve_modes(K, M, 3, solver="arpack")
    data = modes.to_json()
    assert set(data) == {
        "solver",
        "count",
        "frequencies_hz",
        "eigenvalues",
        "certificate",
        "massless_dofs",
        "dofs",
    }
    assert data["solver"] == "arpack"
    assert data["count"] == 3
    assert data["massless_dofs"] == 10
    assert data["dofs"] == 20
    assert data["frequencies_hz"] == pytest.approx(list(modes.frequencies_hz))
    required = {
        "max_relative_residual",
        "max_orthogonality_error",
        "sturm_count",
        "sturm_ok",
        "iterations",
        "seconds",
    }
    assert required <= set(data["certificate"])
    assert data["certificate"]["sturm_ok"] is True
    assert len(data["certificate"]["relative_residuals"]) == 3
    json.dumps(data)
    with_shapes = modes.to_json(include_shapes=True)
    assert np.array(with_shapes["shapes"]).shape == (3, 20)
    json.dumps(with_shapes)


# --------------------------------------------------------------------------- bad inputs


def test_bad_inputs_quote_the_value() -> None:
    K, M = chain(4)
    with pytest.raises(InputError, match=r"wrong M dimensions \(3, 4\), should be \(4, 4\)"):
        solve_modes(K, sp.csr_matrix(np.ones((3, 4))), 2)
    with pytest.raises(InputError, match=r"K must be square, got shape \(4, 3\)"):
        solve_modes(sp.csr_matrix(np.ones((4, 3))), M, 2)
    Kn = K.toarray()
    Kn[0, 1] += 0.5
    with pytest.raises(InputError, match=r"K is not symmetric: max \|K - K\^T\| = 5\.000e-01"):
        solve_modes(Kn, M, 2)
    with pytest.raises(InputError, match=r"count = 5 exceeds the finite spectrum size 4"):
        solve_modes(K, M, 5)
    with pytest.raises(InputError, match="unknown solver 'lanczos'"):
        solve_modes(K, M, 2, solver="lanczos")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="count must be an integer, got 2.0"):
        solve_modes(K, M, 2.0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="count must be >= 1, got 0"):
        solve_modes(K, M, 0)
    with pytest.raises(InputError, match=r"wrong start dimensions \(3, 1\)"):
        solve_modes(K, M, 2, start=np.ones((3, 1)))
    with pytest.raises(InputError, match="tolerance must be a number in"):
        solve_modes(K, M, 2, tolerance=0.0)
    with pytest.raises(InputError, match="on_failure must be 'raise' or 'warn', got 'ignore'"):
        solve_modes(K, M, 2, on_failure="ignore")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"unknown backend_options \['nvc'\]"):
        solve_modes(K, M, 2, solver="arpack", backend_options={"nvc": 5})
    Kinf = K.toarray()
    Kinf[2, 2] = np.inf
    with pytest.raises(InputError, match="non-finite"):
        solve_modes(Kinf, M, 2)


def test_count_too_large_with_massless_dofs() -> None:
    K, M = lumped_cantilever(6)
    with pytest.raises(
        InputError,
        match=r"count = 7 exceeds the finite spectrum size 6 "
        r"\(n = 12 DOFs, 6 massless\)",
    ):
        solve_modes(K, M, 7)


def test_start_with_too_many_columns() -> None:
    K, M = chain(40)
    with pytest.raises(InputError, match="start has 7 columns, more than the q = 6"):
        solve_modes(K, M, 3, start=np.ones((40, 7)))


@pytest.mark.skipif(
    __import__("importlib").util.find_spec("slepc4py") is not None, reason="slepc installed"
)
def test_slepc_missing_names_the_extra() -> None:
    K, M = chain(20)
    with pytest.raises(BackendMissingError, match=r"pip install modalink\[slepc\]"):
        solve_modes(K, M, 2, solver="slepc")


@pytest.mark.slepc
@pytest.mark.parametrize("method", ["krylovschur", "subspace"])
def test_slepc_methods(method: str) -> None:
    K, M = lumped_cantilever(40)
    modes = solve_modes(K, M, 6, solver="slepc", backend_options={"method": method})
    assert modes.certificate.backend == f"slepc:{method}"
    np.testing.assert_allclose(modes.eigenvalues, reference(K, M, 6)[0], rtol=BACKEND_RTOL)


@pytest.mark.slepc
def test_slepc_leaves_no_options_behind() -> None:
    from petsc4py import PETSc

    K, M = chain(50)
    solve_modes(K, M, 3, solver="slepc", backend_options={"factorization": "cholesky"})
    assert not [k for k in PETSc.Options().getAll() if k.startswith("modalink_")]


def test_no_warnings_leak() -> None:
    K, M = lumped_cantilever(12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for backend in ("subspace", "arpack", "dense"):
            solve_modes(K, M, 3, solver=backend)


def test_sturm_bound_moves_off_a_cluster_just_above() -> None:
    # diagonal pencil, eigenvalues read off the diagonal: 3 and 3 (1 + 1e-7) form a cluster
    lam = np.array([1.0, 2.0, 3.0, 3.0 * (1 + 1e-7), 5.0, 6.0, 7.0] + list(range(8, 80)))
    K = sp.csr_matrix(sp.diags(lam))
    M = sp.csr_matrix(sp.identity(lam.size))
    modes = solve_modes(K, M, 3, solver="arpack")
    cert = modes.certificate
    assert cert.sturm_ok
    assert cert.sturm_count == 3
    assert cert.sturm_bound < 3.0 * (1 + 1e-7)
    assert "cluster" in cert.sturm_note


def test_sturm_check_catches_a_duplicated_mode() -> None:
    K, M = chain()
    good = solve_modes(K, M, 5, solver="dense")
    idx = [0, 1, 2, 3, 3]  # mode 4 twice, mode 5 missing: still 5 "modes"
    cert = certify(K, M, good.eigenvalues[idx], good.shapes[:, idx], zero_tolerance=1e-12)
    assert not cert.sturm_ok
    assert cert.sturm_count == 4
    assert cert.sturm_expected == 5
    assert "spurious or duplicated" in cert.sturm_note


@pytest.mark.parametrize("backend", BACKENDS)
def test_whole_finite_spectrum(backend: Any) -> None:
    K, M = lumped_cantilever(6)  # 12 DOFs, 6 finite eigenvalues
    modes = solve_modes(K, M, 6, solver=backend)
    np.testing.assert_allclose(modes.eigenvalues, reference(K, M, 6)[0], rtol=BACKEND_RTOL)
    assert modes.certificate.sturm_count == 6
    if backend in ("arpack", "slepc"):  # no room for a Krylov basis: dense fallback
        assert modes.certificate.backend == f"{backend}:dense-fallback"


@pytest.mark.slow
@pytest.mark.parametrize(
    "backend", ["subspace", "arpack", pytest.param("slepc", marks=pytest.mark.slepc)]
)
def test_large_grid_certified(backend: Any) -> None:
    # 62 500 DOFs: sparse Sturm count (splu pivots), exact eigenvalues of the grid Laplacian
    # 4 - 2 cos(i pi/(nx+1)) - 2 cos(j pi/(nx+1)) (separation of variables)
    nx = 250
    K, M = grid(nx)
    modes = solve_modes(K, M, 10, solver=backend)
    f = 2.0 - 2.0 * np.cos(np.arange(1, 8) * np.pi / (nx + 1))
    exact = np.sort((f[:, None] + f[None, :]).ravel())[:10]
    np.testing.assert_allclose(modes.eigenvalues, exact, rtol=1e-8)
    assert modes.certificate.passed
    assert modes.certificate.sturm_method == "splu"


def test_certificate_records_the_backend_shift() -> None:
    K, M = chain(60)
    arp = solve_modes(K, M, 3, solver="arpack")
    # ARPACK default sigma = 0: Lanczos on K^-1 M (module notes of eigen.arpack)
    assert arp.certificate.shift == 0.0
    assert solve_modes(K, M, 3, solver="subspace").certificate.shift is None
    assert solve_modes(K, M, 3, solver="subspace", shift=-0.5).certificate.shift == -0.5


def test_normalize_polishes_badly_scaled_non_orthogonal_vectors() -> None:
    K, M = grid(8)
    lam, vec = reference(K, M, 3)  # lam[1] == lam[2]: a double eigenvalue
    raw = np.column_stack([vec[:, 0] * 1e6, vec[:, 1] * 1e-9, (vec[:, 1] + vec[:, 2]) * 1e-9])
    lam_n, shapes = normalize(K, M, np.array([0.0, 0.0, 0.0]), raw)
    np.testing.assert_allclose(lam_n, lam, rtol=1e-12)
    np.testing.assert_allclose(shapes.T @ (M @ shapes), np.eye(3), atol=1e-13)
    cert = certify(K, M, lam_n, shapes, zero_tolerance=1e-12)
    assert cert.passed, cert.failures


def test_m_orthonormalize_keeps_small_columns_drops_massless_ones() -> None:
    from modalink.solvers.eigen._linalg import m_orthonormalize

    K, M = lumped_cantilever(10)  # odd DOFs (rotations) are massless
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal(20), rng.standard_normal(20)
    massless = np.zeros(20)
    massless[1::2] = 1.0
    Z = m_orthonormalize(np.column_stack([a, 1e-12 * b, massless, a + 1e-12 * b]), M)
    assert Z.shape == (20, 2)  # the tiny column is kept, the massless and dependent dropped
    np.testing.assert_allclose(Z.T @ (M @ Z), np.eye(2), atol=1e-14)


# Clamped Euler-Bernoulli cantilever, first eigenvalue (EI = rho A = L = 1): beta_1^4 with
# beta_1 = 1.8751040687119611 the first root of cos(b) cosh(b) = -1 (Blevins, Formulas for
# Natural Frequency and Mode Shape, table 8-1).
_CANTILEVER_LAMBDA1 = 1.8751040687119611**4


@pytest.mark.parametrize("solver", ["arpack", "subspace", "dense"])
def test_rounding_check_flags_a_mesh_too_fine_for_double_precision(solver: str) -> None:
    # 100 elements: the eigenvalue error is discretization only, and the check is silent.
    K, M = lumped_cantilever(100)
    coarse = solve_modes(K, M, 3, solver=solver)
    assert coarse.certificate.max_rounding_gap < 1e-7
    err_100 = float(coarse.eigenvalues[0]) / _CANTILEVER_LAMBDA1 - 1.0
    # 1600 elements: the residuals still pass, but rounding dominates the eigenvalue. The
    # discretization part is err_100 / 16**2 (lumped mass converges like h^2: the measured
    # ratio 100 -> 200 elements is 3.99); the rest is rounding, and the check must see it.
    K, M = lumped_cantilever(1600)
    with pytest.warns(RuntimeWarning, match="not resolved in double precision"):
        fine = solve_modes(K, M, 3, solver=solver, on_failure="warn")
    cert = fine.certificate
    assert cert.max_relative_residual <= 1e-8  # the residual check alone would pass
    rounding = abs(float(fine.eigenvalues[0]) / _CANTILEVER_LAMBDA1 - 1.0 - err_100 / 256.0)
    assert cert.max_rounding_gap > 1e-5  # ROUNDING_THRESHOLD
    # the gap bounds the rounding error seen (measured: 20x to 200x above it, by backend)
    assert cert.max_rounding_gap >= rounding
    assert cert.to_json()["max_rounding_gap"] == pytest.approx(cert.max_rounding_gap)
