"""Craig–Bampton component mode synthesis per body (issue 11, item 2; docs/theory.md §9.2).

References, each independent of the reduced model:

* the full parametrised model at the same kinematic state (``ParametricModel.at``), whose
  projection ``Vᵀ K V``, ``Vᵀ M V``, ``Vᵀ R`` the reduced matrices must equal (they are the
  same sums in another order);
* the full model's lowest frequencies, by the certified subspace iteration and, at one
  position, proven by Sturm counts (``modalink.validation.eigenvalues_enclosed``): with every
  interior mode the basis is square and invertible, so the reduced pencil is congruent to the
  full one and has its eigenvalues;
* the Rayleigh–Ritz bound: a Galerkin basis never lowers an eigenvalue (Courant–Fischer), so
  every truncated Craig–Bampton frequency lies on or above the full model's;
* the direct path's Newmark run over the same kinematics (``direct_varying`` on the full
  matrices): with every interior mode the reduced run solves the same discrete equations.

BLAS runs on one thread (as ``simulate`` runs small models), so the round-off here is that of
one ordering of the sums.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp
from builders import fourbar_links_text

from modalink import solve_modes
from modalink.analyses.transient import damping_model
from modalink.assembly import load_scene, parse_scene
from modalink.assembly.parametric import ParametricModel, parametric_model
from modalink.exceptions import InputError, LimitError
from modalink.kinematics import KinematicState, MechanismSolver, kinematics
from modalink.reduction import ReducedModel
from modalink.reduction.craig_bampton import CraigBamptonModel, craig_bampton_model
from modalink.scene.types import Damping, ReducedOptions, Scene
from modalink.solvers.threads import blas_threads
from modalink.solvers.time.varying import StepMatrices, direct_varying
from modalink.validation.enclosure import eigenvalues_enclosed

ROOT = Path(__file__).resolve().parents[1]
KIN = ROOT / "tests" / "scenes" / "kinematics"
PAPER = ROOT / "examples" / "paper_linkage.toml"

#: frequencies compared per position (the issue's study: the first ten)
COUNT = 10
#: the issue's acceptance bound on the frequencies with every interior mode (relative); the
#: certified subspace iteration on the two congruent pencils agrees to 2.5e-11 in λ
#: (1.3e-11 in f) on the paper scene, 7e-13 on the refined four-bar: 80x below it
ALL_MODES_TOL = 1e-9


@pytest.fixture(autouse=True)
def _one_blas_thread() -> Iterator[None]:
    with blas_threads(1):
        yield


def _fourbar_refined() -> Scene:
    """The four-bar of ``fourbar.toml`` with every element split in four (42-60 interior DOFs
    per body, so that 2, 4, 8 and 16 interior modes are all truncations)."""
    text = (KIN / "fourbar.toml").read_text()
    old = 'material = "steel"\n'
    assert text.count(old) == 7
    return parse_scene(text.replace(old, old + "subdivide = 4\n"), "fourbar_refined.toml")


def _fourbar_loaded() -> Scene:
    """The refined four-bar with Rayleigh damping, point masses (one at a joint, one on a
    link, anisotropic) and nodal loads at a joint and at an interior node."""
    text = (KIN / "fourbar.toml").read_text()
    old = 'material = "steel"\n'
    text = text.replace(old, old + "subdivide = 2\n")
    text += """
[[masses]]
node = 3
mass = 0.4
inertia = [1e-4, 2e-4, 3e-4]

[[masses]]
node = 6
mass = 0.2
inertia = [3e-5, 1e-5, 2e-5]

[[loads]]
node = 4
force = [3.0, -1.0, 2.0]
moment = [0.1, 0.0, -0.2]
time = { harmonic = { frequency_hz = 5.0, phase_deg = 30.0 } }

[[loads]]
node = 2
force = [-1.0, 0.5, 4.0]
moment = [0.0, 0.3, 0.1]
time = { harmonic = { frequency_hz = 3.0, phase_deg = 10.0 } }
"""
    scene = parse_scene(text, "fourbar_loaded.toml")
    return dataclasses.replace(scene, damping=Damping(kind="rayleigh", alpha=3.0, beta=2e-5))


def _fourbar_links() -> Scene:
    """The four-bar with moving constraint entries T (``builders.fourbar_links_text``)."""
    return parse_scene(fourbar_links_text(), "fourbar_links.toml")


SCENES: dict[str, Callable[[], Scene]] = {
    "paper": lambda: load_scene(PAPER),
    "fourbar": _fourbar_refined,
    "fourbar-loaded": _fourbar_loaded,
    "slider-crank": lambda: load_scene(KIN / "slider_crank.toml"),
    "fourbar-links": _fourbar_links,
}


@cache
def _setup(name: str) -> tuple[Scene, ParametricModel]:
    scene = SCENES[name]()
    return scene, parametric_model(scene)


@cache
def _cb(name: str, interior: int | str) -> CraigBamptonModel:
    scene, model = _setup(name)
    d = damping_model(scene)
    rayleigh = (d.alpha, d.beta) if d.kind == "rayleigh" else None
    options = ReducedOptions(method="craig-bampton", interior_modes=interior)  # type: ignore[arg-type]
    return craig_bampton_model(scene, options, model, rayleigh=rayleigh)


def _states(scene: Scene, count: int) -> list[KinematicState]:
    """``count`` positions evenly over the crank cycle, off θ0 by a fifth of a step."""
    assert scene.mechanism is not None
    theta0 = scene.mechanism.drive.theta0
    step = 2.0 * np.pi / count
    return [kinematics(scene, theta0 + (j + 0.2) * step) for j in range(count)]


def _lowest(K: Any, M: Any) -> np.ndarray:
    """The COUNT lowest eigenvalues, certified subspace iteration."""
    modes = solve_modes(sp.csr_matrix(K), sp.csr_matrix(M), COUNT, solver="subspace")
    return np.asarray((2.0 * np.pi * modes.frequencies_hz) ** 2)


def _full_lowest(model: ParametricModel, state: KinematicState) -> np.ndarray:
    pm = model.at(state)
    return _lowest(pm.K, pm.M)


# ----------------------------------------------------------------------------- the model


def test_is_a_reduced_model() -> None:
    cb = _cb("paper", 4)
    assert isinstance(cb, ReducedModel)
    doc = cb.describe()
    assert doc["method"] == "craig-bampton"
    assert doc["size"] == cb.size == cb.boundary.size + sum(doc["interior_modes"].values())
    # the paper's bodies have 6 to 30 interior DOFs: 4 modes each, all of the crank's 6
    assert doc["interior_modes"] == {
        "crank": 4, "coupler": 4, "rod_a": 4, "rod_b": 4, "slider": 4
    }  # fmt: skip
    assert doc["interior_dofs"]["coupler"] == 30


@pytest.mark.parametrize("name", list(SCENES))
def test_reduced_matrices_are_the_projection_of_the_full_model(name: str) -> None:
    """``cb.at`` equals ``Vᵀ (K, M, C, R) V`` of the full model at 5 positions.

    Same sums in another order: measured 1.8e-14 of the largest entry (K), 8e-16 (M, R);
    bound 2e-12 (100x). The boundary and interior blocks, the turned couplings, the
    affine KED field, the point masses, both kinds of nodal load and moving T entries at the
    boundary (turning rigid-link offsets) all enter.
    """
    scene, model = _setup(name)
    cb = _cb(name, 3)
    for j, state in enumerate(_states(scene, 5)):
        t = 0.013 * j
        full = model.at(state, t)
        red = cb.at(state, t)
        V = cb.basis(state)
        for a, b in ((red.K, V.T @ full.K @ V), (red.M, V.T @ full.M @ V), (red.R, V.T @ full.R)):
            assert np.max(np.abs(a - b)) <= 2e-12 * np.max(np.abs(b))
        d = damping_model(scene)  # the transient's Rayleigh coefficients ("ratios" fitted)
        if d.kind != "rayleigh":
            assert red.C is None
        else:
            c_ref = V.T @ ((d.alpha * full.M + d.beta * full.K) @ V)
            assert red.C is not None
            assert np.max(np.abs(red.C - c_ref)) <= 2e-12 * np.max(np.abs(c_ref))


def test_boundary_coordinates_are_the_full_models_dofs() -> None:
    """``V`` is the identity on the boundary rows: the boundary is the direct path's DOFs."""
    scene, _ = _setup("paper")
    cb = _cb("paper", 2)
    V = cb.basis(_states(scene, 3)[1])
    nx = cb.boundary.size
    np.testing.assert_array_equal(V[cb.boundary, :nx], np.eye(nx))
    np.testing.assert_array_equal(V[cb.boundary, nx:], 0.0)
    rows = np.array([0, 7, 50, cb.n - 1])
    # the same products on fewer rows: measured 6e-17 apart (entries up to ~1e3)
    got = cb.basis_rows(_states(scene, 3)[1], rows)
    np.testing.assert_allclose(got, V[rows], rtol=0.0, atol=1e-12 * np.max(np.abs(V)))


@pytest.mark.parametrize("name", ["paper", "fourbar-loaded", "fourbar-links"])
def test_transfer_carries_the_full_state(name: str) -> None:
    """With every interior mode ``V(new) P = V(old)`` (the direct path carries U unchanged).

    ``P = V(new)⁻¹ V(old)`` built from the nine ΔR pieces per body: measured 1.2e-15 of the
    largest entry of V (~2e3: the rotations' constraint modes, per metre); bound 1e-13.
    Truncated, ``P`` keeps the boundary and is the identity for one position.
    """
    scene, _ = _setup(name)
    old, new = _states(scene, 12)[3:5]
    cb = _cb(name, "all")
    assert cb.size == cb.n
    V_old = cb.basis(old)
    P = cb.transfer(old, new)
    assert np.max(np.abs(cb.basis(new) @ P - V_old)) <= 1e-13 * np.max(np.abs(V_old))
    u = np.random.default_rng(7).standard_normal(cb.n)
    assert np.max(np.abs(V_old @ cb.coordinates(old, u) - u)) <= 1e-11 * np.max(np.abs(V_old))
    small = _cb(name, 2)
    P = small.transfer(old, new)
    nx = small.boundary.size
    np.testing.assert_array_equal(P[:nx], np.eye(small.size)[:nx])
    # ΔR = I: the fitted interior is the interior itself, to round-off of Φᵀ M_ii Φ = I
    # (measured 1.1e-15)
    np.testing.assert_allclose(small.transfer(new, new), np.eye(small.size), atol=1e-12)


# ----------------------------------------------------------------------------- frequencies


@pytest.mark.parametrize("name", ["paper", "fourbar"])
def test_all_interior_modes_give_the_full_models_frequencies(name: str) -> None:
    """At 12 crank positions the first ten frequencies agree to 1e-9 (the acceptance bound).

    Both pencils by the certified subspace iteration (a dense ``eigh`` errs by
    ``eps λ_max / λ``, 1e-9 here, see ``modalink.validation.enclosure``): measured 2.5e-11
    relative in λ on the paper scene, 7e-13 on the refined four-bar.
    """
    scene, model = _setup(name)
    cb = _cb(name, "all")
    for state in _states(scene, 12):
        red = cb.at(state)
        f_red = np.sqrt(_lowest(red.K, red.M))
        f_full = np.sqrt(_full_lowest(model, state))
        assert np.max(np.abs(f_red / f_full - 1.0)) <= ALL_MODES_TOL


def test_all_interior_modes_frequencies_are_proven_by_sturm_counts() -> None:
    """The reduced model's lowest ten eigenvalues lie within 2e-9 (1e-9 in f) of the full
    model's exact ones, proven by Sturm counts of the full pencil (no eigen solver in the
    reference); they hold to 1e-11 as measured."""
    scene, model = _setup("paper")
    state = _states(scene, 12)[7]
    red = _cb("paper", "all").at(state)
    full = model.at(state)
    assert eigenvalues_enclosed(full.K, full.M, _lowest(red.K, red.M), rtol=2e-9).all()


def _frequency_errors(name: str, positions: int) -> dict[int, float]:
    """Max relative error of the first ten frequencies over the cycle, per k (and checks the
    Rayleigh–Ritz bound on the way)."""
    scene, model = _setup(name)
    states = _states(scene, positions)
    full = [np.sqrt(_full_lowest(model, s)) for s in states]
    errors = {}
    for k in (2, 4, 8, 16):
        cb = _cb(name, k)
        worst = 0.0
        for state, f_full in zip(states, full, strict=True):
            red = cb.at(state)
            rel = np.sqrt(_lowest(red.K, red.M)) / f_full - 1.0
            # never below the full model's (Courant–Fischer); the slack is the solvers'
            # agreement measured with every mode (1.3e-11 in f), times 100
            assert rel.min() >= -1e-9
            worst = max(worst, float(rel.max()))
        errors[k] = worst
    return errors


@pytest.mark.parametrize("name", ["paper", "fourbar"])
def test_frequency_error_falls_with_the_interior_modes(name: str) -> None:
    """k = 2, 4, 8, 16 interior modes per body: the worst error over 12 positions falls.

    Measured (24 positions, ``benchmarks/craig_bampton.py``): paper 3.8e-2, 2.1e-3, 2.6e-4,
    2.3e-5; four-bar (refined) 0.58, 0.33, 3.1e-3, 1.2e-3. Each k must beat the previous one,
    and k = 16 must be a usable model (below 1 %).
    """
    errors = _frequency_errors(name, 12)
    values = [errors[k] for k in (2, 4, 8, 16)]
    assert all(b < a for a, b in zip(values, values[1:], strict=False)), errors
    assert values[-1] < 1e-2, errors


# ----------------------------------------------------------------------------- transient


def _direct(name: str, dt: float, n_steps: int) -> np.ndarray:
    """Every free DOF at every step of the direct Newmark run on the full model."""
    scene, model = _setup(name)
    d = damping_model(scene)
    kin = MechanismSolver(scene)
    prev = [kin.at_time(0.0)]

    def system_at(t: float) -> StepMatrices:
        state = kin.at_time(t, prev[-1])
        prev[-1] = state
        pm = model.at(state, t)
        K, M = pm.pattern.dense(pm.k_data), pm.pattern.dense(pm.m_data)
        C = d.alpha * M + d.beta * K if d.kind == "rayleigh" else None
        return StepMatrices(K=K, M=M, C=C, R=pm.R)

    m0 = system_at(0.0)
    u0 = np.linalg.solve(m0.K, m0.R)  # the static start, as ``start = "static"``
    v0 = np.zeros_like(u0)
    a0 = np.linalg.solve(m0.M, m0.R - m0.K @ u0)
    out: list[np.ndarray] = []
    direct_varying(
        system_at, u0, v0, a0, dt, n_steps, np.zeros((1, model.n)),
        observe=lambda step, t, u, v, a: out.append(u.copy()),
    )  # fmt: skip
    return np.array(out)


def _reduced(name: str, interior: int | str, dt: float, n_steps: int) -> np.ndarray:
    """The Craig–Bampton run, as the reduced path runs it: ``V(θ) z`` at every step.

    The start is the reduced model's own static state (``K_r z = R_r``, ``M_r z̈ = R_r − K_r
    z``): with every interior mode, the full model's.
    """
    scene, _ = _setup(name)
    cb = _cb(name, interior)
    kin = MechanismSolver(scene)
    states = [kin.at_time(0.0)]

    def system_at(t: float) -> StepMatrices:
        states.append(kin.at_time(t, states[-1]))
        del states[:-2]
        return cb.at(states[-1], t)

    def transfer(step: int, t: float) -> np.ndarray:
        return cb.transfer(states[-2], states[-1])

    m0 = cb.at(states[-1], 0.0)
    z0 = np.linalg.solve(m0.K, m0.R)
    a0 = np.linalg.solve(m0.M, m0.R - m0.K @ z0)
    out: list[np.ndarray] = []
    direct_varying(
        system_at, z0, np.zeros_like(z0), a0, dt, n_steps, np.zeros((1, cb.size)),
        observe=lambda step, t, z, v, a: out.append(cb.basis(states[-1]) @ z),
        transfer=transfer,
    )  # fmt: skip
    return np.array(out)


#: one revolution of the paper scene at its own step (3 degrees)
PAPER_RUN = (0.0005235, 120)
#: one revolution of the four-bar (10 rad/s) in 3 degree steps
FOURBAR_RUN = (2.0 * np.pi / 10.0 / 120, 120)


@cache
def _paper_direct() -> np.ndarray:
    return _direct("paper", *PAPER_RUN)


def test_all_interior_modes_transient_equals_the_direct_path() -> None:
    """Paper scene, one revolution, Newmark, every DOF at every step: 1e-9 of the peak.

    The same discrete equations in congruent coordinates; they differ by the round-off of
    the two factorizations amplified by the conditioning of K̂ (~1e7), measured 2.1e-10 of the
    peak: the bound is the issue's acceptance value (as ``tests/test_parametric.py`` bounds
    the direct path against the per-step assembly, measured 1e-10 there).
    """
    ref = _paper_direct()
    got = _reduced("paper", "all", *PAPER_RUN)
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_all_interior_modes_transient_equals_the_direct_path_loaded() -> None:
    """The loaded four-bar (Rayleigh damping, point masses, nodal loads), 60 steps.

    Measured 2.4e-13 of the peak (a smaller, better conditioned model); bound 1e-9 as above.
    """
    run = (FOURBAR_RUN[0], 60)
    ref = _direct("fourbar-loaded", *run)
    got = _reduced("fourbar-loaded", "all", *run)
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))


@pytest.mark.parametrize(
    ("name", "usable"),
    [
        # measured 9.7e-3, 6.2e-3, 1.7e-3, 4.8e-4 of the peak; k = 16 within 4x of that
        ("paper", 2e-3),
        # measured 6.8e-2, 2.1e-2, 7.1e-3, 4.2e-3; k = 16 within 4x of that
        ("fourbar", 2e-2),
    ],
)
def test_transient_error_falls_with_the_interior_modes(name: str, usable: float) -> None:
    """One revolution: the reduction error against the direct run at the same Δt falls with
    k = 2, 4, 8, 16 (every DOF, every step, relative to the peak)."""
    ref = _paper_direct() if name == "paper" else _direct(name, *FOURBAR_RUN)
    run = PAPER_RUN if name == "paper" else FOURBAR_RUN
    peak = np.max(np.abs(ref))
    errors = [float(np.max(np.abs(_reduced(name, k, *run) - ref)) / peak) for k in (2, 4, 8, 16)]
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False)), errors
    assert errors[-1] < usable, errors


# ----------------------------------------------------------------------------- refusals


def _with_transient(integrator: str) -> Scene:
    text = PAPER.read_text()
    head, _, _ = text.partition("[analysis.transient]")
    text = head + (
        "[analysis.transient]\ndt = 0.0005235\nrevolutions = 1\n"
        f'integrator = "{integrator}"\npaths = ["direct", "reduced"]\n'
        'reduced = { method = "craig-bampton", interior_modes = 4 }\n'
    )
    return parse_scene(text, "cb_hht.toml")


def test_refuses_the_alpha_methods() -> None:
    scene = _with_transient("hht")
    with pytest.raises(InputError, match=r"cb_hht\.toml: analysis\.transient\.integrator: 'hht'"):
        craig_bampton_model(scene, ReducedOptions(method="craig-bampton"), parametric_model(scene))
    newmark = _with_transient("newmark")
    cb = craig_bampton_model(
        newmark, ReducedOptions(method="craig-bampton"), parametric_model(newmark)
    )
    assert cb.size > 0


def test_refuses_the_fallback_model() -> None:
    scene, model = _setup("paper")
    fallback = dataclasses.replace(model, exact=False, reason="a prismatic guide turns")
    with pytest.raises(InputError, match="needs the parametrised model.*a prismatic guide turns"):
        craig_bampton_model(scene, ReducedOptions(method="craig-bampton"), fallback)


def test_refuses_a_model_too_large_for_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every interior mode of the paper scene: r = 145, six dense r x r arrays ~1 MiB."""
    monkeypatch.setenv("MODALINK_MAX_MEMORY_GB", "0.0005")  # 0.5 MiB
    scene, model = _setup("paper")
    options = ReducedOptions(method="craig-bampton", interior_modes="all")
    with pytest.raises(LimitError, match="interior_modes.*size 145.*MODALINK_MAX_MEMORY_GB"):
        craig_bampton_model(scene, options, model)
    craig_bampton_model(scene, ReducedOptions(method="craig-bampton", interior_modes=2), model)


def test_sparse_body_reduction_equals_the_dense_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """Large bodies are reduced by SuperLU and the certified subspace iteration instead of
    dense factorizations: the same Craig–Bampton space, so the same reduced frequencies.

    The fixed-interface modes agree to the eigen tolerance (1e-10 in λ), the constraint modes
    to round-off; the reduced frequencies measured 6e-12 apart: bound 1e-9.
    """
    from modalink.reduction import craig_bampton as cb_module

    scene, model = _setup("fourbar")
    options = ReducedOptions(method="craig-bampton", interior_modes=4)
    dense = craig_bampton_model(scene, options, model)
    monkeypatch.setattr(cb_module, "_DENSE_BODY_DOFS", 0)
    sparse = craig_bampton_model(scene, options, model)
    for state in _states(scene, 3):
        a, b = dense.at(state), sparse.at(state)
        f_a, f_b = np.sqrt(_lowest(a.K, a.M)), np.sqrt(_lowest(b.K, b.M))
        assert np.max(np.abs(f_b / f_a - 1.0)) <= 1e-9
        V = sparse.basis(state)
        full = model.at(state)
        assert np.max(np.abs(b.K - V.T @ full.K @ V)) <= 2e-12 * np.max(np.abs(b.K))


# ----------------------------------------------------------------------------- the reduced path


def test_simulate_reduced_path_runs_craig_bampton_and_equals_direct_with_every_mode() -> None:
    """``simulate(scene, "reduced")`` with ``method = "craig-bampton"``: the wiring of the path.

    A quarter revolution of the paper scene, every output at every step, against the direct
    path of the same request: with every interior mode the same discrete equations (the
    bound and its reason as in the transient test above); ``basis`` names the method and the
    size (every free DOF), the indicator is at round-off and raises no warning.
    """
    from modalink.analyses.transient import simulate

    scene = _with_transient("newmark")
    req = scene.analysis.transient
    assert req is not None
    req = dataclasses.replace(
        req, revolutions=0.25, outputs=load_scene(PAPER).analysis.transient.outputs
    )  # type: ignore[union-attr]
    every = dataclasses.replace(
        req, reduced=ReducedOptions(method="craig-bampton", interior_modes="all")
    )
    direct = simulate(scene, "direct", request=req)
    reduced = simulate(scene, "reduced", request=every)
    assert reduced.basis is not None
    assert reduced.basis["method"] == "craig-bampton"
    assert reduced.basis["size"] == parametric_model(scene).n
    for key, values in direct.series.items():
        peak = np.max(np.abs(values))
        assert np.max(np.abs(reduced.series[key] - values)) <= 1e-9 * peak
    assert reduced.error_indicator is not None
    assert reduced.error_indicator < 1e-6
    assert not reduced.warnings
    # HHT asked by the request (not the scene) is refused by the stepper, naming the file
    hht = dataclasses.replace(every, integrator="hht")
    with pytest.raises(InputError, match=r"cb_hht\.toml: analysis\.transient: .*Newmark only"):
        simulate(scene, "reduced", request=hht)


@pytest.mark.parametrize("k", [4, 16])
def test_indicator_tracks_the_craig_bampton_error(k: int) -> None:
    """The indicator against the true reduction error, paper scene, one revolution.

    The issue's acceptance: within a factor 10 of the true error. Measured error / indicator
    0.23 (k = 4) and 0.13 (k = 16): the indicator, which sees the transfer's defect through
    the Newmark relations from the previous full state (docs/theory.md §9.3), errs on the
    safe side. Without that term it was 2e-11 for an error of 1e-4 at k = 16.
    """
    from modalink.analyses.transient import simulate

    scene = load_scene(PAPER)
    req = scene.analysis.transient
    assert req is not None
    req = dataclasses.replace(req, revolutions=1.0)
    direct = simulate(scene, "direct", request=req)
    opts = ReducedOptions(method="craig-bampton", interior_modes=k)
    reduced = simulate(scene, "reduced", request=dataclasses.replace(req, reduced=opts))
    error = max(
        float(np.max(np.abs(reduced.series[key] - v)) / np.max(np.abs(v)))
        for key, v in direct.series.items()
    )
    assert reduced.error_indicator is not None
    assert 0.1 <= error / reduced.error_indicator <= 10.0, (error, reduced.error_indicator)
