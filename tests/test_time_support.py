"""Builders shared by the time-integration tests (plus sanity tests of the builders).

The models are clamped spring-mass chains: node 0 clamped, springs ``k_i`` between
nodes ``i-1`` and ``i``, lumped masses ``m_i`` (zero for massless DOFs). Exact
eigen-solutions come from dense ``scipy.linalg.eigh`` (massless DOFs condensed).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def chain(
    n: int, massless: Sequence[int] = (), k0: float = 1.0e4, m0: float = 2.0
) -> tuple[sp.csr_array, sp.csr_array]:
    """Clamped chain of ``n`` DOFs with slightly graded springs and masses (no degenerate modes)."""
    i = np.arange(n)
    k = k0 * (1.0 + 0.3 * np.sin(1.7 * i) ** 2)
    m = m0 * (1.0 + 0.25 * np.cos(0.9 * i) ** 2)
    m[list(massless)] = 0.0
    main = k.copy()
    main[:-1] += k[1:]
    K = sp.diags([main, -k[1:], -k[1:]], [0, 1, -1], format="csr")
    return sp.csr_array(K), sp.csr_array(sp.diags(m, format="csr"))


def modes(K: sp.csr_array, M: sp.csr_array) -> tuple[FloatArray, FloatArray]:
    """All finite modes ``(Phi, omega)``, M-orthonormal, massless DOFs statically condensed.

    ``Phi`` has one column per massive DOF; its massless rows are
    ``-K_zz^-1 K_zm phi_m`` (so that ``K Phi = M Phi diag(omega^2)`` holds exactly).
    """
    Kd, Md = K.toarray(), M.toarray()
    n = Kd.shape[0]
    z = np.flatnonzero(~np.any(Md != 0.0, axis=1))
    m = np.setdiff1d(np.arange(n), z)
    if z.size:
        T = -np.linalg.solve(Kd[np.ix_(z, z)], Kd[np.ix_(z, m)])
        Kt = Kd[np.ix_(m, m)] + Kd[np.ix_(m, z)] @ T
    else:
        T = np.zeros((0, m.size))
        Kt = Kd
    lam, psi = sla.eigh(0.5 * (Kt + Kt.T), Md[np.ix_(m, m)])
    phi = np.zeros((n, m.size))
    phi[m] = psi
    phi[z] = T @ psi
    return phi, np.sqrt(lam)


def sdof(omega: float, xi: float = 0.0, mass: float = 1.0) -> tuple[sp.csr_array, ...]:
    """``(K, M, C)`` of a single-DOF oscillator."""
    K = sp.csr_array(np.array([[mass * omega**2]]))
    M = sp.csr_array(np.array([[mass]]))
    C = sp.csr_array(np.array([[2.0 * xi * omega * mass]]))
    return K, M, C


def test_chain_modes_are_m_orthonormal_eigenpairs() -> None:
    K, M = chain(12, massless=(3, 7))
    phi, w = modes(K, M)
    assert phi.shape == (12, 10)
    np.testing.assert_allclose(phi.T @ (M @ phi), np.eye(10), atol=1e-12)
    np.testing.assert_allclose(K @ phi, (M @ phi) * w**2, atol=1e-8 * np.max(w**2))
    assert np.all(np.diff(w) > 0.0)
