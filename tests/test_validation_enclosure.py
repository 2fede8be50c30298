"""Eigenvalue enclosures by two Sturm counts (modalink.validation.enclosure) on exact spectra."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from modalink.exceptions import InputError
from modalink.validation.enclosure import banded, eigenvalues_enclosed
from modalink.validation.mikota import mikota_eigenvalues, mikota_pair


def test_mikota_squares_are_enclosed_and_a_shifted_claim_is_not() -> None:
    # Mikota pair: eigenvalues exactly 1, 4, 9, ... (modalink.validation.mikota, cited there);
    # the stored M is rounded to double (<= 1.1e-16 relative per entry), so 1e-14 covers it
    K, M = mikota_pair(30)
    exact = mikota_eigenvalues(30)[:8]
    assert eigenvalues_enclosed(K, M, exact, rtol=1e-14).all()
    # a claim 1e-9 off fails a 1e-10 tolerance but passes a 1e-8 one, mode by mode
    off = exact.copy()
    off[3] *= 1.0 + 1e-9
    np.testing.assert_array_equal(
        eigenvalues_enclosed(K, M, off, rtol=1e-10), [True] * 3 + [False] + [True] * 4
    )
    assert eigenvalues_enclosed(K, M, off, rtol=1e-8).all()
    # a claim of the wrong index (eigenvalue 4 listed as number 0) is refused
    assert not eigenvalues_enclosed(K, M, [4.0], rtol=1e-3)[0]


def test_repeated_eigenvalues_and_a_singular_mass() -> None:
    # diagonal pencil: finite eigenvalues k_ii / m_ii = 1, 3, 3, 6 (m_ii = 0 -> infinite)
    K = sp.diags([1.0, 2.0, 3.0, 4.0, 3.0, 6.0])
    M = sp.diags([1.0, 0.0, 1.0, 0.0, 1.0, 1.0])
    assert eigenvalues_enclosed(K, M, [1.0, 3.0, 3.0, 6.0], rtol=1e-15).all()
    np.testing.assert_array_equal(
        eigenvalues_enclosed(K, M, [1.0, 3.0, 6.0], rtol=1e-15), [True, True, False]
    )


def test_reordering_keeps_the_entries_and_narrows_the_band() -> None:
    # a path graph numbered out of order: RCM recovers a tridiagonal band, the same entries
    n = 12
    order = np.random.default_rng(0).permutation(n)
    T = sp.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    K = T[order][:, order]
    Kb, Mb = banded(K, sp.identity(n))
    rows, cols = Kb.nonzero()
    assert np.abs(rows - cols).max() == 1
    np.testing.assert_array_equal(np.sort(Kb.data), np.sort(K.tocsr().data))
    assert (Mb != sp.identity(n)).nnz == 0


def test_bad_input_is_refused() -> None:
    K, M = mikota_pair(4)
    with pytest.raises(InputError, match="finite"):
        eigenvalues_enclosed(K, M, [np.nan], rtol=1e-9)
    with pytest.raises(InputError, match="rtol"):
        eigenvalues_enclosed(K, M, [1.0], rtol=0.0)
    with pytest.raises(InputError, match="square"):
        banded(K, sp.identity(3))
