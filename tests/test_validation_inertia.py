"""The certified eigenvalue reference (Sturm bisection, 50 digits) against exact spectra."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from modalink.exceptions import InputError
from modalink.validation.inertia import certified_eigenvalues, sturm_count
from modalink.validation.mikota import mikota_eigenvalues, mikota_pair


def test_mikota_brackets_hold_the_exact_squares() -> None:
    # Mikota pair: eigenvalues exactly 1, 4, 9, ... (modalink.validation.mikota, cited there);
    # seeds 1e-6 off on purpose: the brackets must come from the counts, not from the seeds
    K, M = mikota_pair(40)
    exact = mikota_eigenvalues(40)[:10]
    values, half = certified_eigenvalues(K, M, exact * (1.0 + 1e-6), rtol=1e-13)
    assert np.all(half <= 1e-13 * values)
    # M = diag(1, 1/2, ...) is rounded to double (<= 1.1e-16 relative per entry), which moves
    # each eigenvalue of the stored pencil off k**2 by as much: 1e-15 relative covers it
    assert np.all(np.abs(values - exact) <= half + 1e-15 * exact)


def test_counts_skip_the_infinite_eigenvalues_of_a_singular_mass() -> None:
    # diagonal pencil: the finite eigenvalues are k_ii / m_ii = 1, 3, 5, 6 (m_ii = 0 -> infinite)
    K = sp.diags([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    M = sp.diags([1.0, 0.0, 1.0, 0.0, 1.0, 1.0])
    assert [sturm_count(K, M, s) for s in (0.5, 2.0, 4.0, 5.5, 7.0)] == [0, 1, 2, 3, 4]
    values, half = certified_eigenvalues(K, M, [1.1, 2.9, 5.2, 5.9], rtol=1e-14)
    assert np.all(np.abs(values - [1.0, 3.0, 5.0, 6.0]) <= half)


def test_double_eigenvalues_of_the_grid_laplacian() -> None:
    # Dirichlet Laplacian on an 8 x 8 grid: 4 - 2 cos(i pi/9) - 2 cos(j pi/9) (separation of
    # variables); (i, j) and (j, i) coincide, so index 1 and 2 bracket the same value
    nx = 8
    T = sp.diags([-np.ones(nx - 1), 2.0 * np.ones(nx), -np.ones(nx - 1)], [-1, 0, 1])
    K = sp.kron(T, sp.identity(nx)) + sp.kron(sp.identity(nx), T)
    f = 2.0 - 2.0 * np.cos(np.arange(1, nx + 1) * np.pi / (nx + 1))
    exact = np.sort((f[:, None] + f[None, :]).ravel())[:6]
    values, half = certified_eigenvalues(K, sp.identity(nx * nx), exact, rtol=1e-13)
    # the closed form itself is good to a few ulps: 1e-15 relative covers its rounding
    assert np.all(np.abs(values - exact) <= half + 1e-15 * exact)
    assert values[1] == pytest.approx(values[2], rel=1e-12)


def test_bad_estimates_are_refused() -> None:
    K, M = mikota_pair(5)
    with pytest.raises(InputError, match="finite"):
        certified_eigenvalues(K, M, [1.0, np.nan])
