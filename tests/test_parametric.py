"""The parametrised moving model equals a fresh assembly at every position (issue 10).

Reference values: ``scene.at(theta).matrices()`` and ``Configuration.load_vector`` (the
per-position assembly of the same scene and kinematic state). The parametrisation sums the same
element entries in another order, so the two agree to round-off: the tolerance 1e-13 relative to
the largest entry is about 500 ulps (the sums have up to a few dozen terms of mixed sign).

The kinematics is solved here to a closure residual of 1e-15 L instead of the default 1e-13 L:
the fresh assembly places a node shared by two bodies by the motion of its first body, so it
carries the closure residual, which turns the element frames of the other body by up to
~7e-13 (measured on the paper scene at the default tolerance: K differs by 2.7e-13 there, by
2.5e-15 at 3e-16); the parametrised model turns every element rigidly with its own body.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from builders import fourbar_links_text

from modalink.analyses.transient import simulate
from modalink.assembly import load_scene, parse_scene
from modalink.assembly.parametric import parametric_model
from modalink.elements import beam
from modalink.kinematics import MechanismSolver
from modalink.kinematics.solver import SolverOptions
from modalink.scene.types import Damping, OutputRequest, Scene, TransientAnalysis

ROOT = Path(__file__).resolve().parents[1]
KIN = ROOT / "tests" / "scenes" / "kinematics"

#: round-off of sums reordered (see the module docstring)
TOL = 1e-13
#: kinematic closure residual (scaled by L) of the compared states (see the module docstring)
CLOSURE = 1e-15


def _rel(a: object, b: object) -> float:
    """Largest entry of ``a − b`` over the largest entry of ``b`` (sparse or dense)."""
    A = a.toarray() if hasattr(a, "toarray") else np.asarray(a)  # type: ignore[union-attr]
    B = b.toarray() if hasattr(b, "toarray") else np.asarray(b)  # type: ignore[union-attr]
    return float(np.max(np.abs(A - B)) / np.max(np.abs(B)))


def _fro(a: object, b: object) -> float:
    A = a.toarray() if hasattr(a, "toarray") else np.asarray(a)  # type: ignore[union-attr]
    B = b.toarray() if hasattr(b, "toarray") else np.asarray(b)  # type: ignore[union-attr]
    return float(np.linalg.norm(A - B) / np.linalg.norm(B))


def _fourbar_loaded() -> Scene:
    """The four-bar with Rayleigh damping, a point mass and a harmonic nodal load."""
    text = (KIN / "fourbar.toml").read_text()
    text += """
[[masses]]
node = 3
mass = 0.4
inertia = [1e-4, 2e-4, 3e-4]

[[loads]]
node = 4
force = [3.0, -1.0, 2.0]
moment = [0.1, 0.0, -0.2]
time = { harmonic = { frequency_hz = 5.0, phase_deg = 30.0 } }
"""
    scene = parse_scene(text, "fourbar_loaded.toml")
    return dataclasses.replace(scene, damping=Damping(kind="rayleigh", alpha=3.0, beta=2e-5))


def _fourbar_links() -> Scene:
    """The four-bar with moving constraint entries T (``builders.fourbar_links_text``)."""
    return parse_scene(fourbar_links_text(), "fourbar_links.toml")


SCENES = {
    "paper": lambda: load_scene(ROOT / "examples" / "paper_linkage.toml"),
    "fourbar": lambda: load_scene(KIN / "fourbar.toml"),
    "fourbar-loaded": _fourbar_loaded,
    "fourbar-links": _fourbar_links,
    "slider-crank": lambda: load_scene(KIN / "slider_crank.toml"),
}


@pytest.mark.parametrize("name", list(SCENES))
def test_parametrised_model_equals_fresh_assembly(name: str) -> None:
    scene = SCENES[name]()
    model = parametric_model(scene)
    assert model.exact, model.reason
    assert scene.mechanism is not None
    if name == "fourbar-links":
        assert len(scene.at().constraints.rigid_links) == 2
    kin = MechanismSolver(scene, SolverOptions(tolerance=CLOSURE))
    rng = np.random.default_rng(10)
    thetas = np.sort(rng.uniform(0.0, 2.0 * math.pi, 50))
    for state in kin.sweep(thetas):
        t = float(rng.uniform(0.0, 1.0))
        fast = model.at(state, t)
        config = scene.at(state.theta, kinematic_state=state)
        ref = config.matrices(check=False)
        r_ref = config.load_vector(ref, t)
        assert [label for label in model.dofmap.labels] == list(ref.dofmap.labels)
        for got, want in ((fast.K, ref.K), (fast.M, ref.M), (fast.R, r_ref)):
            assert _rel(got, want) < TOL
            assert _fro(got, want) < TOL
        if ref.C is None:
            assert fast.C is None
        elif ref.C.nnz:
            assert _rel(fast.C, ref.C) < TOL
        else:
            assert fast.C is not None
            assert fast.C.count_nonzero() == 0


def _beam_block(phi: float) -> np.ndarray:
    """Global stiffness of one 3-D beam turned by ``phi`` about the global z axis."""
    c, s = math.cos(phi), math.sin(phi)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    xi = np.zeros(3)
    xj = rz @ np.array([0.3, 0.1, 0.2])  # inclined to the axis: axial-in-plane couplings
    vecxz = rz @ np.array([0.0, 0.0, 1.0])
    length, frame = beam.element_frames(xi, xj, vecxz)
    k_loc = beam.stiffness_local(
        length, 2e11, 8e10, 2e-4, 1e-8, 3e-8, 2e-8, 1.6e-4, 1.6e-4, "euler-bernoulli"
    )
    return beam.to_global(k_loc, frame)[0]


def test_harmonic_form_of_a_beam_turning_about_a_fixed_axis() -> None:
    """``A + B₁ cos φ + C₁ sin φ + B₂ cos 2φ + C₂ sin 2φ`` is exact; without B₁, C₁ it is not.

    Least-squares fits over 24 angles: the five-term form reproduces every entry to round-off
    (1e-12 of the largest entry: the fit's conditioning is ~1, the entries ~1e8), the
    three-term form ``A + B cos 2φ + C sin 2φ`` misses by a sizeable fraction of the
    entries (the first harmonics of an element inclined to the axis are O(1) of the block).
    """
    phis = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    blocks = np.array([_beam_block(p).ravel() for p in phis])
    scale = float(np.max(np.abs(blocks)))
    five = np.column_stack(
        [np.ones_like(phis), np.cos(phis), np.sin(phis), np.cos(2 * phis), np.sin(2 * phis)]
    )
    three = five[:, [0, 3, 4]]
    for basis, ok in ((five, True), (three, False)):
        coef = np.linalg.lstsq(basis, blocks, rcond=None)[0]
        miss = float(np.max(np.abs(basis @ coef - blocks))) / scale
        if ok:
            assert miss < 1e-12
        else:
            assert miss > 1e-2


@pytest.mark.parametrize("name", ["paper", "fourbar-links", "slider-crank"])
def test_element_matrices_and_raw_displacements_equal_fresh_assembly(name: str) -> None:
    """The per-element global blocks and ``T(θ) U`` that force recovery reads, at 8 angles."""
    from modalink.assembly.assemble import element_matrices

    scene = SCENES[name]()
    model = parametric_model(scene)
    kin = MechanismSolver(scene, SolverOptions(tolerance=CLOSURE))
    rng = np.random.default_rng(11)
    for state in kin.sweep(np.sort(rng.uniform(0.0, 2.0 * math.pi, 8))):
        config = scene.at(state.theta, kinematic_state=state)
        u = rng.standard_normal(model.n)
        assert _rel(model.raw_displacements(state, u), config.transformation.T @ u) < TOL
        k, m, dofs = model.element_matrices(state)
        k_ref, m_ref, _ = element_matrices(config.mesh, scene.model)
        assert np.array_equal(dofs, config.transformation.element_dofs)
        assert _rel(k, k_ref) < TOL
        assert _rel(m, m_ref) < TOL


def test_uncovered_mechanism_falls_back_with_a_reason() -> None:
    """A guide listed with its moving body first turns with that body: not affine, fallback."""
    text = (KIN / "slider_crank.toml").read_text()
    swapped = text.replace('bodies = ["ground", "slider"]', 'bodies = ["slider", "ground"]')
    assert swapped != text
    scene = parse_scene(swapped, "slider_swapped.toml")
    model = parametric_model(scene)
    assert not model.exact
    assert "guide" in model.reason
    assert "slider" in model.reason
    state = MechanismSolver(scene).solve(0.7)
    fast = model.at(state)
    config = scene.at(state.theta, kinematic_state=state)
    ref = config.matrices(check=False)
    assert _rel(fast.K, ref.K) == 0.0
    assert _rel(fast.R, config.load_vector(ref)) == 0.0


# ----------------------------------------------------------------------------- KED stepper


def _paper_transient(**changes: object) -> tuple[Scene, TransientAnalysis]:
    scene = load_scene(ROOT / "examples" / "paper_linkage.toml")
    req = scene.analysis.transient
    assert req is not None
    return scene, dataclasses.replace(req, **changes)  # type: ignore[arg-type]


def _same_history(scene: Scene, req: TransientAnalysis) -> float:
    """Largest difference, parametric vs per-step assembly, over the peak of each series.

    Both solve the same discrete equations; the parametrised matrices equal the assembled
    ones to ~3e-13 (the kinematic closure, module docstring) and K̂ is factored by Cholesky
    instead of SuperLU, so the histories agree to round-off amplified by the conditioning of
    K̂ (~1e7 here): measured 1e-10 of the peak; the acceptance bound is 1e-9.
    """
    new = simulate(scene, "direct", request=req)
    old = simulate(scene, "direct", request=req, assembly="per-step")
    assert new.series.keys() == old.series.keys()
    return max(
        float(np.max(np.abs(new.series[k] - old.series[k])) / np.max(np.abs(old.series[k])))
        for k in old.series
    )


@pytest.mark.parametrize("integrator", ["newmark", "hht"])
def test_direct_ked_path_equals_per_step_assembly_half_revolution(integrator: str) -> None:
    scene, req = _paper_transient(revolutions=0.5, integrator=integrator)
    assert _same_history(scene, req) < 1e-9


@pytest.mark.slow
def test_direct_ked_path_equals_per_step_assembly_five_revolutions() -> None:
    """The issue's acceptance: the paper scene's 5 revolutions (600 steps), every step."""
    scene, req = _paper_transient()
    assert req.revolutions == 5
    assert _same_history(scene, req) < 1e-9


def test_direct_ked_path_with_rayleigh_damping_and_nodal_load() -> None:
    """The four-bar with damping, a point mass and a harmonic load: C and R(t) per step too."""
    scene = _fourbar_loaded()
    req = TransientAnalysis(
        dt=2e-3,
        duration=0.2,
        integrator="hht",
        alpha=-0.1,
        outputs=(OutputRequest(node=4, dofs=("ux", "uz")),),
    )
    assert _same_history(scene, req) < 1e-9


# ----------------------------------------------------------------------------- kinematics


def test_kinematics_step_by_step_from_the_previous_state_is_unchanged() -> None:
    """Continuing from this solver's own state skips re-converging it; nothing else changes.

    Reference: the same steps continued from copies of the previous states (not known to the
    solver, so each is converged again first, as before). Bound 1e-12 of each field's
    largest value (the issue's); measured: identical.
    """
    scene = load_scene(ROOT / "examples" / "paper_linkage.toml")
    kin = MechanismSolver(scene)
    dt = math.radians(3.0) / 100.0
    fast = old = None
    for step in range(1, 31):
        fast = kin.at_time(step * dt, fast)
        old = kin.at_time(step * dt, None if old is None else dataclasses.replace(old))
        for name in ("positions", "velocities", "accelerations"):
            a, b = getattr(fast, name), getattr(old, name)
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_modal_ked_path_equals_per_step_assembly() -> None:
    """The modal path (20 modes and the static correction) on the parametric model too.

    Its modes are recomputed from matrices equal to ~3e-13, so the histories agree to the
    eigen solver's round-off amplified by the conditioning: measured 3e-10 of the peak over a
    quarter revolution; bound 1e-8.
    """
    scene, req = _paper_transient(revolutions=0.25)
    new = simulate(scene, "modal", request=req)
    old = simulate(scene, "modal", request=req, assembly="per-step")
    for key, ref in old.series.items():
        assert np.max(np.abs(new.series[key] - ref)) < 1e-8 * np.max(np.abs(ref))


def test_simulate_runs_through_the_fallback_model(monkeypatch: pytest.MonkeyPatch) -> None:
    """A model that falls back (forced here) runs the KED path with the per-step results.

    The fallback assembles at each position, as ``assembly="per-step"``, but factors K̂ by
    Cholesky: the same discrete equations, so the histories agree to round-off (1e-9 of the
    peak, as the acceptance bound above).
    """
    import modalink.analyses.transient as transient
    from modalink.assembly import parametric

    def forced(scene: Scene) -> parametric.ParametricModel:
        return parametric._fallback(scene, scene.at().dofmap, "forced by the test")

    monkeypatch.setattr(transient, "parametric_model", forced)
    scene, req = _paper_transient(revolutions=0.25)
    assert _same_history(scene, req) < 1e-9
