"""Eigen backends on beam models: repeated frequencies of a symmetric star, massless DOFs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from builders import element, header, nodes_table, support

from modalink import parse_scene
from modalink.solvers.eigen import solve_modes
from modalink.validation import beams
from modalink.validation.enclosure import eigenvalues_enclosed

BACKENDS = ["subspace", "arpack", "dense", pytest.param("slepc", marks=pytest.mark.slepc)]
E, RHO = 2.0e11, 7850.0
A, IY, IZ = 2e-4, 0.01 * 0.02**3 / 12, 0.02 * 0.01**3 / 12


def star(arms: int, length: float = 0.3, n: int = 6, **kw) -> str:
    """``arms`` identical arms radiating in the x-y plane from a clamped hub (node 1)."""
    coords = {1: (0.0, 0.0, 0.0)}
    text = ""
    for k in range(arms):
        phi = 2 * math.pi * k / arms
        coords[k + 2] = (length * math.cos(phi), length * math.sin(phi), 0.0)
        text += element(k + 1, 1, k + 2, vecxz=(0.0, 0.0, 1.0), subdivide=n)
    return header(**kw) + nodes_table(coords) + text + support(1)


@pytest.fixture(scope="module")
def star_matrices():
    return parse_scene(star(3)).at().matrices()


@pytest.mark.parametrize("backend", BACKENDS)
def test_symmetric_star_repeated_frequencies(backend, star_matrices):
    # Three identical cantilevers meeting only at the clamped hub vibrate independently: every
    # frequency has multiplicity exactly 3. The lowest is the weak-axis (Iz) bending of a
    # cantilever, beta L = 1.8751... (Euler-Bernoulli roots, modalink.validation.beams).
    K, M = star_matrices.K, star_matrices.M
    modes = solve_modes(K, M, 9, solver=backend, seed=1)
    f = np.asarray(modes.frequencies_hz)
    # Reference: the exact eigenvalues, enclosed by Sturm counts in 50-digit arithmetic
    # (modalink.validation.enclosure), repeated ones included. A dense eigh was 1.1e-10 off on
    # lambda_1 (its error is ~eps * lambda_max / lambda_i) and rounds differently per BLAS kernel.
    # The backends' Rayleigh-Ritz polished eigenvalues were within 3e-12 of it on the Haswell,
    # Prescott and Sandybridge kernels: 1e-9 leaves 300x and still catches a wrong or missed
    # mode (relative gaps here >= 0.7).
    assert eigenvalues_enclosed(K, M, modes.eigenvalues, rtol=1e-9).all()
    for group in (slice(0, 3), slice(3, 6), slice(6, 9)):
        assert np.ptp(f[group]) <= 1e-9 * f[group].mean()
    w1 = beams.euler_bernoulli_frequencies("clamped-free", 1, E, IZ, RHO, A, 0.3)[0]
    assert f[0] == pytest.approx(w1 / (2 * math.pi), rel=1e-4)  # 6 elements: h^4 error
    # each eigenspace is the reference eigenspace (principal angles ~ 0)
    _, vecs = scipy.linalg.eigh(K.toarray(), M.toarray(), subset_by_index=[0, 8])
    for group in (slice(0, 3), slice(3, 6), slice(6, 9)):
        angles = scipy.linalg.subspace_angles(np.asarray(modes.shapes)[:, group], vecs[:, group])
        assert angles.max() < 1e-6
    gram = np.asarray(modes.shapes).T @ (M @ np.asarray(modes.shapes))
    assert np.abs(gram - np.eye(9)).max() <= 1e-10
    assert modes.certificate.sturm_ok


@pytest.mark.parametrize("backend", BACKENDS)
def test_lumped_without_rotary_inertia_equals_condensed_dense(backend):
    # Lumped mass without rotary inertia: every rotation is massless (M singular). The finite
    # frequencies are those of the statically condensed problem
    # (K_mm - K_m0 K_00^-1 K_0m) x = w^2 M_mm x (Guyan condensation is exact for massless DOFs).
    mats = parse_scene(star(3, n=4, mass="lumped", rotary_inertia=False)).at().matrices()
    K, M = mats.K.toarray(), mats.M.toarray()
    massless = np.flatnonzero(np.abs(M).sum(axis=1) == 0.0)
    massive = np.setdiff1d(np.arange(K.shape[0]), massless)
    assert mats.massless_dofs == len(massless) > 0
    kc = K[np.ix_(massive, massive)] - K[np.ix_(massive, massless)] @ np.linalg.solve(
        K[np.ix_(massless, massless)], K[np.ix_(massless, massive)]
    )
    ref = scipy.linalg.eigh(kc, M[np.ix_(massive, massive)], eigvals_only=True)[:9]
    modes = solve_modes(mats.K, mats.M, 9, solver=backend, seed=2)
    np.testing.assert_allclose(modes.eigenvalues, ref, rtol=1e-9)
    assert modes.massless_dofs == len(massless)
    assert modes.certificate.sturm_ok
