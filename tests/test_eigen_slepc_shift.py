"""SLEPc backend: the default spectral shift sigma = 0 and the refusal of a singular K.

Reference values: the analytic Euler-Bernoulli frequencies of
:mod:`modalink.validation.beams` (Blevins, Table 8-1), the ``dense`` backend (LAPACK on the
same matrices), the rigid-body motions of a straight beam written down from its node
coordinates, and the ARPACK backend's verdict (``modalink.solvers.eigen._linalg.factorize``)
where a comment says so.
"""

from __future__ import annotations

import re
from typing import Any, Literal

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp
from builders import STEEL, cantilever, element, header, nodes_table

from modalink import parse_scene
from modalink.exceptions import SingularSystemError
from modalink.solvers.eigen import solve_modes
from modalink.solvers.eigen.interface import problem_info
from modalink.validation import beams

pytestmark = pytest.mark.slepc

L = 0.5
WIDTH, HEIGHT = 0.01, 0.02  # builders.header's default rectangle
AREA = WIDTH * HEIGHT
I_STRONG = WIDTH * HEIGHT**3 / 12
I_WEAK = HEIGHT * WIDTH**3 / 12


def leftover_options() -> list[str]:
    """PETSc options of the backend still in the global database (should be none)."""
    from petsc4py import PETSc

    return [k for k in PETSc.Options().getAll() if k.startswith("modalink_")]


def free_beam(elements: int = 30) -> Any:
    """A straight beam along x with no support at all: six rigid-body modes."""
    text = (
        header()
        + nodes_table({1: (0.0, 0.0, 0.0), 2: (L, 0.0, 0.0)})
        + element(1, 1, 2, vecxz=(0.0, 0.0, 1.0), subdivide=elements)
    )
    configuration = parse_scene(text).at()
    return configuration, configuration.matrices(check=False)  # check=False: K is singular


def rigid_body_basis(configuration: Any, matrices: Any) -> np.ndarray:
    """The six rigid motions u = t + theta x r of the beam, over its DOFs (labels, coords)."""
    coords = dict(zip(configuration.mesh.node_ids, configuration.mesh.coords, strict=True))
    labels = matrices.dofmap.labels
    basis = np.zeros((len(labels), 6))
    axes = np.eye(3)
    for row, (node, label) in enumerate(labels):
        r = np.asarray(coords[node], dtype=float)
        for j in range(3):
            translation = axes[j]
            displacement_of_rotation = np.cross(axes[j], r)
            if label[0] == "u":
                c = "xyz".index(label[1])
                basis[row, j] = translation[c]
                basis[row, 3 + j] = displacement_of_rotation[c]
            else:  # "r": the rotation field of a rigid rotation about axis j is axes[j]
                basis[row, 3 + j] = axes[j]["xyz".index(label[1])]
    return basis


@pytest.fixture(scope="module")
def clamped() -> Any:
    return parse_scene(cantilever(L, 40, vecxz=(0.0, 0.0, 1.0))).at().matrices()


def test_default_shift_matches_euler_bernoulli_and_dense(clamped: Any) -> None:
    K, M = clamped.K, clamped.M
    modes = solve_modes(K, M, 5, solver="slepc")
    # source: the dense backend (scipy.linalg.eigh / LAPACK) on the same matrices
    dense = solve_modes(K, M, 5, solver="dense")
    np.testing.assert_allclose(modes.eigenvalues, dense.eigenvalues, rtol=1e-9)
    # source: modalink.validation.beams (clamped-free roots of cos(bL) cosh(bL) = -1,
    # Blevins Table 8-1); the five lowest modes of the 3-D cantilever are bending about the
    # weak and the strong axis (torsion and axial modes lie far above). 40 consistent-mass
    # elements: h^4 discretization error, observed <= 1.1e-6 on these five.
    exact = np.sort(
        np.r_[
            beams.euler_bernoulli_frequencies(
                "clamped-free", 3, STEEL["E"], I_WEAK, STEEL["rho"], AREA, L
            ),
            beams.euler_bernoulli_frequencies(
                "clamped-free", 3, STEEL["E"], I_STRONG, STEEL["rho"], AREA, L
            ),
        ]
    )[:5]
    np.testing.assert_allclose(2 * np.pi * np.asarray(modes.frequencies_hz), exact, rtol=5e-6)
    assert modes.certificate.passed
    assert modes.certificate.backend == "slepc:krylovschur"


@pytest.mark.parametrize("method", ["krylovschur", "subspace"])
def test_default_shift_is_recorded_as_zero(clamped: Any, method: str) -> None:
    modes = solve_modes(clamped.K, clamped.M, 4, solver="slepc", backend_options={"method": method})
    assert modes.certificate.backend == f"slepc:{method}"  # not the dense fallback
    assert modes.certificate.shift == 0.0
    # the certificate records the sigma the backend used, not a constant: an explicit one shows
    sigma = problem_info(sp.csr_matrix(clamped.K), sp.csr_matrix(clamped.M)).suggested_shift
    shifted = solve_modes(
        clamped.K, clamped.M, 4, solver="slepc", shift=sigma, backend_options={"method": method}
    )
    assert sigma < 0.0
    assert shifted.certificate.shift == sigma
    # source: the dense backend, as above
    np.testing.assert_allclose(shifted.eigenvalues, modes.eigenvalues, rtol=1e-9)


@pytest.mark.parametrize("factorization", ["lu", "cholesky"])
def test_free_structure_is_refused_then_solved_with_the_suggested_shift(
    factorization: str,
) -> None:
    configuration, mats = free_beam()
    K, M = mats.K, mats.M
    options = {"factorization": factorization}
    with pytest.raises(SingularSystemError, match="pass a negative shift") as excinfo:
        solve_modes(K, M, 8, solver="slepc", backend_options=options)
    message = str(excinfo.value)
    assert "rigid-body modes" in message
    # refused by the factorization's pivots (as ARPACK), before any iteration: not the
    # interface's later zero-eigenvalue check, which returns the null vectors it computed
    assert "pivot" in message
    assert excinfo.value.null_vectors is None
    assert "PETSc" not in message  # translated, not a raw PETSc error
    assert leftover_options() == []
    found = re.search(r"shift=(-\d\.\d+e[+-]\d+)", message)
    assert found is not None, message
    suggested = float(found.group(1))
    info = problem_info(sp.csr_matrix(K), sp.csr_matrix(M))
    assert suggested == pytest.approx(info.suggested_shift, rel=1e-3)  # printed with 4 digits

    modes = solve_modes(K, M, 8, solver="slepc", shift=suggested, backend_options=options)
    assert modes.certificate.shift == suggested
    lam = np.asarray(modes.eigenvalues)
    # six rigid-body modes, eigenvalue 0 up to rounding (~1e-12 of the first elastic one)
    assert np.all(np.abs(lam[:6]) <= 1e-10 * lam[6])
    assert lam[6] > 0.0
    # source: the rigid motions t + theta x r of the straight beam (node coordinates): the
    # six returned shapes span exactly that space
    rigid = rigid_body_basis(configuration, mats)
    angles = scipy.linalg.subspace_angles(np.asarray(modes.shapes)[:, :6], rigid)
    assert angles.max() < 1e-6
    # source: modalink.validation.beams, free-free roots of cos(bL) cosh(bL) = 1 (Blevins):
    # the first elastic modes are the weak- and strong-axis first free-free bending modes
    exact = np.sort(
        np.r_[
            beams.euler_bernoulli_frequencies(
                "free-free", 1, STEEL["E"], I_WEAK, STEEL["rho"], AREA, L
            ),
            beams.euler_bernoulli_frequencies(
                "free-free", 1, STEEL["E"], I_STRONG, STEEL["rho"], AREA, L
            ),
        ]
    )
    np.testing.assert_allclose(np.sqrt(lam[6:]), exact, rtol=1e-5)  # 30 elements, h^4
    # source: the dense backend, elastic modes (the rigid ones are rounding either way)
    dense = solve_modes(K, M, 8, solver="dense", shift=suggested)
    np.testing.assert_allclose(lam[6:], np.asarray(dense.eigenvalues)[6:], rtol=1e-9)
    assert leftover_options() == []


@pytest.mark.parametrize("factorization", ["lu", "cholesky"])
def test_explicit_zero_shift_is_refused_too(factorization: str) -> None:
    # with shift=0.0 the interface's zero-eigenvalue check does not apply: the backend's own
    # pivot test must refuse (before it the rigid-body modes came back as eigenvalues ~1e-7).
    # PETSc's pivots of the free beam are rounding-level (ratio ~1e-21), exactly 0 or not
    # depending on the mesh.
    _, mats = free_beam()
    with pytest.raises(SingularSystemError, match="pivot") as excinfo:
        solve_modes(
            mats.K, mats.M, 8, solver="slepc", shift=0.0,
            backend_options={"factorization": factorization},
        )  # fmt: skip
    assert "pass a negative shift" in str(excinfo.value)
    assert leftover_options() == []


@pytest.mark.parametrize("factorization", ["lu", "cholesky"])
def test_exact_zero_pivot_is_translated(factorization: str) -> None:
    # A fixed-free spring chain plus one mass attached to nothing: K has an exactly zero
    # row, so every elimination order meets an exact zero pivot and PETSc raises
    # PETSC_ERR_MAT_LU_ZRPVT. source of the expected message: the ARPACK backend (SuperLU
    # reports it as singular, _linalg.factorize), run here on the same pencil.
    n = 40
    k = np.linspace(1.0, 2.0, n)
    main = np.r_[k[:-1] + k[1:], k[-1], 0.0]
    off = np.r_[-k[1:], 0.0]
    K = sp.diags([off, main, off], [-1, 0, 1], format="csr")
    M = sp.identity(n + 1, format="csr")
    with pytest.raises(SingularSystemError) as arpack_error:
        solve_modes(K, M, 4, solver="arpack")
    with pytest.raises(SingularSystemError) as slepc_error:
        solve_modes(K, M, 4, solver="slepc", backend_options={"factorization": factorization})
    assert "found a zero pivot" in str(arpack_error.value)
    assert str(slepc_error.value) == str(arpack_error.value)
    assert leftover_options() == []


@pytest.mark.parametrize(
    ("spring", "refused"),
    [(1e-18, True), (1e-8, False)],
)
def test_rounding_level_singularity_same_verdict_as_arpack(spring: float, refused: bool) -> None:
    # A free beam held at node 1 by six grounded springs of stiffness spring * max(k_ii):
    # the smallest/largest pivot ratio is ~spring (1e-18: below SINGULAR_PIVOT_RATIO = 1e-15,
    # rounding level; 1e-8: a stiff-but-fine contrast). source of the expected verdict: the
    # ARPACK backend (SuperLU pivots, modalink.solvers.eigen._linalg.factorize), run here.
    _, mats = free_beam()
    K = sp.csr_matrix(mats.K)
    scale = float(K.diagonal().max())
    K = sp.csr_matrix(K + sp.diags(np.r_[np.full(6, spring * scale), np.zeros(K.shape[0] - 6)]))
    solvers: tuple[Literal["arpack", "slepc"], ...] = ("arpack", "slepc")
    messages: list[str] = []
    for solver in solvers:
        try:
            solve_modes(K, mats.M, 8, solver=solver, shift=0.0)
        except SingularSystemError as exc:
            messages.append(str(exc))
        else:
            messages.append("")
    assert [bool(m) for m in messages] == [refused, refused], messages
    assert all("numerically singular" in m for m in messages if m)
    assert leftover_options() == []


def test_no_options_left_after_success(clamped: Any) -> None:
    solve_modes(clamped.K, clamped.M, 3, solver="slepc")
    solve_modes(clamped.K, clamped.M, 3, solver="slepc", backend_options={"method": "subspace"})
    assert leftover_options() == []


def _sprung_free_beam(spring: float) -> tuple[sp.csr_matrix, Any]:
    """The free beam held at node 1 by six grounded springs of ``spring * max(k_ii)``."""
    _, mats = free_beam()
    K = sp.csr_matrix(mats.K)
    scale = float(K.diagonal().max())
    springs = np.r_[np.full(6, spring * scale), np.zeros(K.shape[0] - 6)]
    return sp.csr_matrix(K + sp.diags(springs)), mats.M


def test_default_factorization_is_cholesky_near_singular() -> None:
    # Springs of 1e-10: pivot ratio ~1e-10 passes the singularity test, lambda_8 / lambda_1
    # ~1e7. PETSc's LU at sigma = 0 left residuals of 8e-9 to 5e-6 on the upper modes over 8
    # seeds (measured when the default was LU); Cholesky of the positive definite K ~1e-11.
    K, M = _sprung_free_beam(1e-10)
    for seed in range(4):
        modes = solve_modes(K, M, 8, solver="slepc", seed=seed)
        assert modes.certificate.passed, modes.certificate.failures
        assert modes.certificate.max_relative_residual < 1e-9
