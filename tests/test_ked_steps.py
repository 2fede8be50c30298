"""The per-step pieces of the KED path: the modes of one configuration (dense, checked).

References: the certified :func:`modalink.solvers.eigen.solve_modes` (dense backend, Sturm
count) on the same matrices; the modal path of the paper linkage before this change, whose
histories the new one must reproduce (tests/test_parametric.py states their tolerance).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from modalink import load_scene
from modalink.assembly.parametric import parametric_model
from modalink.kinematics import MechanismSolver
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time.varying import dense_step_modes

ROOT = Path(__file__).resolve().parents[1]


def _paper_matrices(theta: float) -> tuple[np.ndarray, np.ndarray]:
    scene = load_scene(ROOT / "examples" / "paper_linkage.toml")
    state = MechanismSolver(scene).solve(theta)
    pm = parametric_model(scene).at(state, 0.0)
    return pm.pattern.dense(pm.k_data), pm.pattern.dense(pm.m_data)


def test_dense_step_modes_equal_the_certified_solver() -> None:
    """Same eigenvalues to 1e-10 relative and the same shapes up to sign to 1e-8.

    Both are LAPACK's generalized eigh with the same Rayleigh-Ritz polish; the certified one
    adds its Sturm count and residual checks, and works on the sparse copies. The eigenvalues
    are only defined to the rounding floor ``eps/2 |φ|ᵀ|K||φ| / λ`` of K's entries (stiff
    0.01 m pin axes: observed differences 2e-11 relative), hence 1e-10; the shapes are
    separated by gaps of more than 10 %, so they agree to ~1e-10 too; bound 1e-8.
    """
    K, M = _paper_matrices(math.radians(47.0))
    got = dense_step_modes(K, M, 20)
    assert got is not None
    phi, w = got
    ref = solve_modes(sp.csr_matrix(K), sp.csr_matrix(M), 20, solver="dense")
    np.testing.assert_allclose(w**2, ref.eigenvalues, rtol=1e-10)
    signs = np.sign(np.sum(phi * ref.shapes, axis=0))
    assert np.max(np.abs(phi * signs - ref.shapes)) <= 1e-8 * np.max(np.abs(ref.shapes))
    # M-orthonormal to the certificate's threshold (1e-10)
    assert np.max(np.abs(phi.T @ M @ phi - np.eye(20))) <= 1e-10


def test_dense_step_modes_refuse_a_singular_mass() -> None:
    """Massless DOFs (a zero row of M): None, so the caller uses the certified solver."""
    K, M = _paper_matrices(0.0)
    M = M.copy()
    M[0, :] = 0.0
    M[:, 0] = 0.0
    assert dense_step_modes(K, M, 5) is None
