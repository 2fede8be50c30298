"""Participation factors, effective modal masses and the MAC."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.sparse as sp

from modalink.exceptions import InputError
from modalink.solvers.eigen import mac, participation, solve_modes


def planar_frame_masses(
    n: int = 12, seed: int = 2
) -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray, np.ndarray]:
    """Point masses at positions (x_i, y_i), DOFs (u_x, u_y) each, springs to ground and
    between neighbours; returns K, M, positions and the (2n, 3) influence matrix of the
    in-plane rigid motions (x, y, rotation about the origin)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1.0, 1.0, (n, 2))
    m = rng.uniform(1.0, 3.0, n)
    ndof = 2 * n
    K = np.zeros((ndof, ndof))
    for i in range(n):
        for d in range(2):
            K[2 * i + d, 2 * i + d] += rng.uniform(1.0, 2.0)  # ground spring
    for i in range(n - 1):
        k = rng.uniform(1.0, 5.0)
        for d in range(2):
            a, b = 2 * i + d, 2 * (i + 1) + d
            K[a, a] += k
            K[b, b] += k
            K[a, b] -= k
            K[b, a] -= k
    M = np.repeat(m, 2)
    r = np.zeros((ndof, 3))
    r[0::2, 0] = 1.0
    r[1::2, 1] = 1.0
    r[0::2, 2] = -pos[:, 1]  # small rotation about the origin: u = theta * (-y, x)
    r[1::2, 2] = pos[:, 0]
    return sp.csr_matrix(K), sp.csr_matrix(sp.diags(M)), pos, r


def test_effective_masses_sum_to_total_mass() -> None:
    K, M, pos, r = planar_frame_masses()
    n = K.shape[0]
    modes = solve_modes(K, M, n, solver="dense")  # complete set of modes
    part = participation(modes, M, r, directions=["x", "y", "rz"])
    m = M.diagonal()[0::2]
    # total rigid masses: sum m (translations), sum m (x^2 + y^2) (polar moment)
    np.testing.assert_allclose(part.total_masses[:2], m.sum(), rtol=1e-14)
    np.testing.assert_allclose(part.total_masses[2], np.sum(m * (pos**2).sum(axis=1)), rtol=1e-13)
    # complete modal basis: effective masses add up to the total (Chopra, Dynamics of
    # Structures, 4th ed., §13.2.5)
    np.testing.assert_allclose(part.effective_masses.sum(axis=0), part.total_masses, rtol=1e-10)
    np.testing.assert_allclose(part.cumulative_fractions[-1], 1.0, rtol=1e-10)
    assert np.all(np.diff(part.cumulative_fractions, axis=0) >= -1e-15)
    np.testing.assert_allclose(part.effective_masses, part.factors**2)
    np.testing.assert_allclose(part.factors, modes.shapes.T @ (M @ r), rtol=1e-12)


def test_participation_partial_set_and_json() -> None:
    K, M, _, r = planar_frame_masses()
    modes = solve_modes(K, M, 4, solver="subspace")
    r6 = np.zeros((K.shape[0], 6))
    r6[:, [0, 1, 5]] = r  # z, rx, ry columns are zero motions: total 0, fractions nan
    part = participation(modes, M, r6)
    assert part.directions == ("x", "y", "z", "rx", "ry", "rz")
    assert part.factors.shape == (4, 6)
    assert np.all(part.cumulative_fractions[:, [0, 1, 5]] < 1.0)
    assert np.all(np.isnan(part.cumulative_fractions[:, 2]))
    data = part.to_json()
    assert data["cumulative_fractions"][0][2] is None
    json.dumps(data)
    with pytest.raises(ValueError, match="read-only"):
        part.factors[0, 0] = 1.0
    with pytest.raises(InputError, match=r"wrong influence dimensions \(5, 6\)"):
        participation(modes, M, np.ones((5, 6)))
    with pytest.raises(InputError, match="2 direction names"):
        participation(modes, M, r, directions=["x", "y"])


def test_mac_plain_and_mass_weighted() -> None:
    K, M, _, _ = planar_frame_masses()
    modes = solve_modes(K, M, 6, solver="dense")
    Phi = np.array(modes.shapes)
    weighted = mac(Phi, Phi, M)
    np.testing.assert_allclose(weighted, np.eye(6), atol=1e-12)  # M-orthogonal modes
    plain = mac(Phi, Phi)
    np.testing.assert_allclose(np.diag(plain), 1.0, rtol=1e-14)
    assert np.all((plain >= 0.0) & (plain <= 1.0 + 1e-14))
    assert np.max(plain - np.eye(6)) > 1e-6  # non-uniform masses: not orthogonal plainly
    # invariant under scaling and sign
    np.testing.assert_allclose(mac(-3.0 * Phi[:, 0], Phi[:, :2], M), [[1.0, 0.0]], atol=1e-12)
    # hand value: a = (1, 0), b = (1, 1): (a.b)^2 / (|a|^2 |b|^2) = 1/2
    np.testing.assert_allclose(mac(np.array([1.0, 0.0]), np.array([1.0, 1.0])), [[0.5]])
    assert mac(np.zeros(3), np.ones(3))[0, 0] == 0.0
    with pytest.raises(InputError, match="different lengths 3 and 4"):
        mac(np.ones(3), np.ones(4))
