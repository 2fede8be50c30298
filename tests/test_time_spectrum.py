"""Highest frequency of (K, M), massless DOFs condensed; dense and Lanczos paths."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from test_time_support import chain, modes

from modalink.exceptions import InputError, SingularSystemError
from modalink.solvers.time import LinearSystem, highest_frequency


@pytest.mark.parametrize("massless", [(), (1, 4, 9, 20, 33)])
@pytest.mark.parametrize("dense_limit", [400, 0])
def test_highest_frequency_matches_dense_condensed_eigh(
    massless: tuple[int, ...], dense_limit: int
) -> None:
    K, M = chain(40, massless=massless)
    _, w = modes(K, M)  # reference: dense eigh of the condensed pencil (test_time_support)
    got = highest_frequency(K, M, dense_limit=dense_limit)
    assert got == pytest.approx(w[-1], rel=1e-10)


def test_highest_frequency_with_consistent_style_mass() -> None:
    # non-diagonal SPD mass: reference dense generalized eigenvalues
    K, _ = chain(30)
    Md = np.diag(np.full(30, 4.0)) + np.diag(np.ones(29), 1) + np.diag(np.ones(29), -1)
    M = sp.csr_array(Md)
    lam = np.linalg.eigvals(np.linalg.solve(Md, K.toarray())).real
    ref = float(np.sqrt(lam.max()))
    assert highest_frequency(K, M, dense_limit=0) == pytest.approx(ref, rel=1e-9)
    assert highest_frequency(K, M) == pytest.approx(ref, rel=1e-12)


def test_linear_system_caches_or_uses_the_hint() -> None:
    K, M = chain(10)
    _, w = modes(K, M)
    s = LinearSystem(K, M)
    assert s.highest_frequency == pytest.approx(w[-1], rel=1e-12)
    assert LinearSystem(K, M, omega_max=123.0).highest_frequency == 123.0


def test_highest_frequency_errors() -> None:
    K, M = chain(4)
    with pytest.raises(InputError, match="no DOF has mass"):
        highest_frequency(K, sp.csr_array((4, 4)))
    with pytest.raises(InputError, match="same shape"):
        highest_frequency(K, sp.eye(3))
    Kz = sp.csr_array(np.diag([1.0, 1.0, 0.0]))
    with pytest.raises(SingularSystemError, match="massless"):
        highest_frequency(Kz, sp.csr_array(np.diag([1.0, 1.0, 0.0])))


@pytest.mark.parametrize("massless", [(), tuple(range(0, 900, 3))])
def test_lanczos_path_on_a_dense_top_spectrum(massless: tuple[int, ...]) -> None:
    # 900-DOF chain: the top of the spectrum is densely clustered. Reference: dense eigh
    # of the condensed pencil (test_time_support.modes); Lanczos is asked for 1e-6 on
    # lambda = omega^2, i.e. ~5e-7 on omega.
    K, M = chain(900, massless=massless)
    ref = highest_frequency(K, M, dense_limit=10_000)
    got = highest_frequency(K, M, dense_limit=0, rtol=1e-6)
    assert got == pytest.approx(ref, rel=1e-6)
    tight = highest_frequency(K, M, dense_limit=0, rtol=1e-9)
    assert tight == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize(("kwargs", "value"), [({"rtol": 0.0}, "0.0"), ({"max_iter": -1}, "-1")])
def test_highest_frequency_bad_options(kwargs: dict, value: str) -> None:
    K, M = chain(4)
    with pytest.raises(InputError, match=value):
        highest_frequency(K, M, **kwargs)
