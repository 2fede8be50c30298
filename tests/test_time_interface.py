"""The integrator interface: LinearSystem, iterate/solve, outputs, TimeHistory, initial state."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.sparse as sp
from test_time_support import chain, sdof

from modalink.exceptions import InputError, NumericalError, SingularSystemError
from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    Load,
    ModalSuperposition,
    Newmark,
    State,
    TimeHistory,
    initial_acceleration,
)
from modalink.solvers.time._linalg import Factorized


class StepLoad:
    """A Load-protocol object: force f on DOF j from t = 0."""

    def __init__(self, n: int, j: int, f: float) -> None:
        self.r = np.zeros(n)
        self.r[j] = f

    def at(self, t: float) -> np.ndarray:
        return self.r.copy()


def test_load_protocol_and_callable_give_the_same_history() -> None:
    K, M = chain(6)
    obj = StepLoad(6, 5, 10.0)
    assert isinstance(obj, Load)
    h1 = Newmark().solve(LinearSystem(K, M, load=obj), None, None, 1e-3, 50)
    h2 = Newmark().solve(LinearSystem(K, M, load=obj.at), None, None, 1e-3, 50)
    np.testing.assert_array_equal(h1.u, h2.u)
    assert np.max(np.abs(h1.u)) > 0.0


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"K": np.ones((2, 3)), "M": np.eye(2)}, "square"),
        ({"K": np.eye(2), "M": np.eye(3)}, "shape"),
        ({"K": np.array([[2.0, -1.0], [-1.5, 2.0]]), "M": np.eye(2)}, "symmetric"),
        ({"K": np.array([[np.nan, 0.0], [0.0, 1.0]]), "M": np.eye(2)}, "non-finite"),
        ({"K": np.eye(2), "M": np.eye(2), "load": 3.0}, "3.0"),
        ({"K": np.eye(2), "M": np.eye(2), "omega_max": -1.0}, "-1.0"),
    ],
)
def test_linear_system_refuses_bad_input(kwargs: dict, fragment: str) -> None:
    with pytest.raises(InputError, match=fragment):
        LinearSystem(**kwargs)


def test_linear_system_stores_csr_copies_and_finds_massless_dofs() -> None:
    Kd = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    Md = np.diag([1.0, 0.0, 3.0])
    s = LinearSystem(Kd, Md)
    Kd[0, 0] = 99.0  # the system keeps its own copy
    assert s.K[0, 0] == 2.0
    assert sp.issparse(s.K)
    assert s.K.format == "csr"
    assert s.massless_dofs.tolist() == [1]
    assert s.massive_dofs.tolist() == [0, 2]
    assert s.C is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.K = Kd  # type: ignore[misc]


def test_load_with_wrong_shape_or_nan_is_refused_quoting_time() -> None:
    K, M = chain(3)
    s = LinearSystem(K, M, load=lambda t: np.ones(2))
    with pytest.raises(InputError, match=r"shape \(3,\)"):
        Newmark().solve(s, None, None, 0.1, 2)
    s = LinearSystem(K, M, load=lambda t: np.array([0.0, 0.0, np.nan if t > 0.15 else 0.0]))
    with pytest.raises(InputError, match="0.2"):
        Newmark().solve(s, None, None, 0.1, 3)


@pytest.mark.parametrize("dt", [0.0, -1e-3, math.nan, math.inf, "0.1", True])
def test_bad_dt_refused_at_call_quoting_value(dt: object) -> None:
    K, M = chain(3)
    s = LinearSystem(K, M)
    with pytest.raises(InputError) as info:
        Newmark().iterate(s, None, None, dt, 10)  # type: ignore[arg-type]
    assert repr(dt) in str(info.value)


@pytest.mark.parametrize("n_steps", [-1, 2.5, True, "3"])
def test_bad_n_steps_refused_quoting_value(n_steps: object) -> None:
    K, M = chain(3)
    with pytest.raises(InputError) as info:
        Newmark().solve(LinearSystem(K, M), None, None, 0.01, n_steps)  # type: ignore[arg-type]
    assert repr(n_steps) in str(info.value)


def test_bad_initial_vectors_refused() -> None:
    K, M = chain(3)
    s = LinearSystem(K, M)
    with pytest.raises(InputError, match=r"shape \(3,\)"):
        Newmark().iterate(s, np.zeros(4), None, 0.01, 1)
    with pytest.raises(InputError, match="nan"):
        Newmark().iterate(s, None, [0.0, math.nan, 0.0], 0.01, 1)


@pytest.mark.parametrize(
    "integrator",
    [Newmark(), HHT(-0.1), GeneralizedAlpha(0.7), CentralDifference()],
    ids=lambda i: i.name,
)
def test_iterate_yields_read_only_states_from_t0(integrator: object) -> None:
    K, M = chain(4)
    u0 = np.array([0.0, 0.0, 0.0, 1e-3])
    s = LinearSystem(K, M)
    states = list(integrator.iterate(s, u0, None, 1e-4, 5))  # type: ignore[attr-defined]
    assert [st.step for st in states] == list(range(6))
    np.testing.assert_allclose([st.t for st in states], 1e-4 * np.arange(6), rtol=0, atol=0)
    assert isinstance(states[0], State)
    np.testing.assert_array_equal(states[0].u, u0)
    np.testing.assert_array_equal(states[0].v, 0.0)
    # initial acceleration from equilibrium: M a0 = -K u0
    np.testing.assert_allclose(M @ states[0].a, -(K @ u0), rtol=1e-12)
    for st in states:
        for arr in (st.u, st.v, st.a):
            assert not arr.flags.writeable
    assert not np.allclose(states[-1].u, u0)


def test_iterate_is_a_lazy_generator_but_checks_eagerly() -> None:
    calls: list[float] = []
    K, M = chain(3)

    def load(t: float) -> np.ndarray:
        calls.append(t)
        return np.zeros(3)

    it = Newmark().iterate(LinearSystem(K, M, load=load), None, None, 0.5, 3)
    n_before = len(calls)  # the initial acceleration needs R(0)
    next(it)
    next(it)
    assert len(calls) == n_before + 1
    assert calls[-1] == 0.5


def test_solve_outputs_indices_mask_and_matrix() -> None:
    K, M = chain(8)
    s = LinearSystem(K, M, load=StepLoad(8, 7, 50.0))
    full = Newmark().solve(s, None, None, 2e-3, 40)
    assert full.u.shape == (41, 8)
    assert full.outputs == "all"
    assert full.dofs is None
    idx = Newmark().solve(s, None, None, 2e-3, 40, outputs=[7, 2])
    np.testing.assert_array_equal(idx.u, full.u[:, [7, 2]])
    np.testing.assert_array_equal(idx.a, full.a[:, [7, 2]])
    assert idx.dofs.tolist() == [7, 2]
    assert idx.outputs == "indices"
    mask = np.zeros(8, dtype=bool)
    mask[[1, 3]] = True
    hm = Newmark().solve(s, None, None, 2e-3, 40, outputs=mask, velocities=False)
    np.testing.assert_array_equal(hm.u, full.u[:, [1, 3]])
    assert hm.v is None
    S = sp.csr_array(np.array([[0.0] * 7 + [1.0], [-1.0] + [0.0] * 6 + [1.0]]))
    hs = Newmark().solve(s, None, None, 2e-3, 40, outputs=S, accelerations=False)
    np.testing.assert_allclose(hs.u, full.u @ S.toarray().T, rtol=1e-14, atol=0)
    assert hs.a is None
    assert hs.outputs == "matrix"
    hd = Newmark().solve(s, None, None, 2e-3, 40, outputs=S.toarray())
    np.testing.assert_allclose(hd.u, hs.u, rtol=1e-14, atol=0)


@pytest.mark.parametrize(
    ("outputs", "fragment"),
    [
        ([0, 8], "8"),
        ([-1], "-1"),
        (np.ones((2, 5)), r"\(k, 8\)"),
        ("abc", "abc"),
        (np.ones(3, dtype=bool), r"\(8,\)"),
    ],
)
def test_bad_outputs_refused(outputs: object, fragment: str) -> None:
    K, M = chain(8)
    with pytest.raises(InputError, match=fragment):
        Newmark().solve(LinearSystem(K, M), None, None, 1e-3, 2, outputs=outputs)


def test_time_history_is_frozen_read_only_and_json_friendly() -> None:
    K, M = chain(3)
    h = HHT(-0.2).solve(LinearSystem(K, M), [0.0, 0.0, 1e-3], None, 1e-3, 4, outputs=[2])
    assert isinstance(h, TimeHistory)
    with pytest.raises(dataclasses.FrozenInstanceError):
        h.u = h.u  # type: ignore[misc]
    assert not h.u.flags.writeable
    assert not h.t.flags.writeable
    with pytest.raises(TypeError):
        h.parameters["alpha"] = 0.0  # type: ignore[index]
    d = json.loads(h.to_json())
    assert d["integrator"] == "hht"
    assert d["parameters"] == {"alpha": -0.2, "beta": 0.36, "gamma": 0.7}
    assert d["dofs"] == [2]
    assert d["n_steps"] == 4
    assert len(d["u"]) == 5
    assert d["u"][0] == [1e-3]
    assert d["seconds"] >= 0.0
    assert h.n_steps == 4


def test_initial_acceleration_without_massless_dofs_solves_equilibrium() -> None:
    K, M = chain(5)
    C = sp.csr_array(0.01 * K)
    u0 = np.linspace(0.0, 1e-3, 5)
    v0 = np.linspace(0.1, -0.1, 5)
    r = np.arange(5.0)
    s = LinearSystem(K, M, C, load=lambda t: r)
    a0 = initial_acceleration(s, u0, v0)
    np.testing.assert_allclose(M @ a0, r - C @ v0 - K @ u0, rtol=1e-12, atol=1e-12)


def test_initial_acceleration_condenses_massless_dofs() -> None:
    K, M = chain(6, massless=(2, 4))
    z, m = [2, 4], [0, 1, 3, 5]
    Kd = K.toarray()
    r = np.array([1.0, -2.0, 3.0, 0.5, -1.0, 2.0])
    s = LinearSystem(K, M, load=lambda t: r)
    u0 = np.array([1e-4, 2e-4, 0.0, -1e-4, 0.0, 3e-4])
    a0 = initial_acceleration(s, u0, None)
    # Guyan-condensed equations of motion (the documented choice)
    Kzz, Kzm = Kd[np.ix_(z, z)], Kd[np.ix_(z, m)]
    Kt = Kd[np.ix_(m, m)] - Kzm.T @ np.linalg.solve(Kzz, Kzm)
    rt = r[m] - Kzm.T @ np.linalg.solve(Kzz, r[z])
    Mmm = M.toarray()[np.ix_(m, m)]
    np.testing.assert_allclose(Mmm @ a0[m], rt - Kt @ u0[m], rtol=1e-12)
    np.testing.assert_allclose(a0[z], -np.linalg.solve(Kzz, Kzm @ a0[m]), rtol=1e-12)


def test_initial_acceleration_refuses_massless_dof_without_stiffness() -> None:
    K = sp.csr_array(np.diag([1.0, 0.0]))
    M = sp.csr_array(np.diag([1.0, 0.0]))
    with pytest.raises(SingularSystemError, match="massless"):
        initial_acceleration(LinearSystem(K, M), None, None)


def test_newmark_keeps_undamped_massless_dofs_in_static_equilibrium() -> None:
    K, M = chain(7, massless=(1, 4, 6))
    r = np.array([0.0, 5.0, 0.0, 0.0, -3.0, 0.0, 2.0])
    s = LinearSystem(K, M, load=lambda t: r * min(t / 0.01, 1.0))
    z = s.massless_dofs
    for st in Newmark().iterate(s, None, None, 1e-3, 30):
        resid = (K @ st.u)[z] - r[z] * min(st.t / 0.01, 1.0)
        assert np.max(np.abs(resid)) <= 1e-9 * np.max(np.abs(r))


def test_factorized_falls_back_to_pivoting_and_reports_singular() -> None:
    A = sp.csr_array(np.array([[0.0, 1.0], [1.0, 0.0]]))  # symmetric, zero diagonal
    np.testing.assert_allclose(Factorized(A, "A").solve(np.array([2.0, 3.0])), [3.0, 2.0])
    with pytest.raises(SingularSystemError, match="singular"):
        Factorized(sp.csr_array(np.array([[1.0, 1.0], [1.0, 1.0]])), "the test matrix")


def test_solve_with_non_system_refused() -> None:
    with pytest.raises(InputError, match="LinearSystem"):
        Newmark().solve("not a system", None, None, 0.1, 1)  # type: ignore[arg-type]


def test_non_finite_state_raises_numerical_error() -> None:
    K, M, _ = sdof(1.0)
    s = LinearSystem(K, M, load=lambda t: np.array([1e308 if t > 0 else 0.0]))
    with pytest.raises(NumericalError, match="non-finite"):
        Newmark().solve(s, None, None, 1e-3, 3)


def test_modal_superposition_is_a_time_integrator_too() -> None:
    K, M = chain(4)
    from test_time_support import modes

    phi, w = modes(K, M)
    states = list(ModalSuperposition(phi, w).iterate(LinearSystem(K, M), phi[:, 0], None, 1e-3, 3))
    assert len(states) == 4
    assert states[0].t == 0.0
    np.testing.assert_allclose(states[0].u, phi[:, 0], rtol=1e-12)
