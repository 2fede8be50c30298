"""Derivatives of K(θ), M(θ) and the frequency slopes df/dθ (issue 10, item 4).

References: central differences of the parametrised matrices (themselves equal to a fresh
assembly, ``tests/test_parametric.py``) and of the frequencies, each at θ ± h.

Tolerances: the matrices' central difference with h = 1e-4 rad has a truncation error of
h²/6 of the third derivative (the entries are harmonics of the body angles, so about 2e-9 of the
largest entry) and a round-off of 1e-16 / h: the analytic derivatives agreed to 8e-9 (measured),
well inside the issue's 1e-6. For the frequencies (h = 0.01°, the issue's step) the central
difference carries the rounding of the eigenvalues (a perturbation of 1e-13 relative to the
largest entry of K moves λ₁ by about 1e-11 relative): measured 1e-9 f per degree of noise; the
slopes must agree to 1e-5 relative plus 1e-8 f per degree (ten times that noise, which matters
only where the slope nearly vanishes, at the extremes of a curve).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from threadpoolctl import threadpool_limits

from modalink.analyses import sweep as sweep_module
from modalink.analyses.modes import modal_analysis
from modalink.analyses.slopes import CLUSTER_GAP, eigenvalue_slopes, frequency_slopes
from modalink.analyses.sweep import sweep
from modalink.assembly import load_scene, parse_scene
from modalink.assembly.parametric import ParametricModel, _fallback, parametric_model
from modalink.cli.main import main
from modalink.exceptions import InputError
from modalink.kinematics import MechanismSolver
from modalink.kinematics.solver import SolverOptions
from modalink.reports.sweep import sweep_csv, sweep_markdown
from modalink.scene.types import Scene

ROOT = Path(__file__).resolve().parents[1]
KIN = ROOT / "tests" / "scenes" / "kinematics"
PAPER = ROOT / "examples" / "paper_linkage.toml"

#: analytic against central-difference derivatives of K and M (the issue's acceptance)
DERIV_TOL = 1e-6
#: kinematic closure (scaled by L) of the compared states: the differences divide by h
CLOSURE = 1e-15


def _scenes() -> dict[str, Scene]:
    from test_parametric import _fourbar_links

    return {
        "paper": load_scene(PAPER),
        "fourbar": load_scene(KIN / "fourbar.toml"),
        "fourbar-links": _fourbar_links(),
        "slider-crank": load_scene(KIN / "slider_crank.toml"),
    }


def _worst(got: np.ndarray, plus: np.ndarray, minus: np.ndarray, h: float) -> float:
    fd = (plus - minus) / (2.0 * h)
    return float(np.max(np.abs(got - fd)) / np.max(np.abs(fd)))


@pytest.mark.parametrize("name", ["paper", "fourbar", "fourbar-links", "slider-crank"])
def test_derivatives_equal_central_differences(name: str) -> None:
    scene = _scenes()[name]
    model = parametric_model(scene)
    assert model.exact, model.reason
    kin = MechanismSolver(scene, SolverOptions(tolerance=CLOSURE))
    rng = np.random.default_rng(11)
    h = 1e-4
    for theta in rng.uniform(0.0, 2.0 * math.pi, 16):
        state = kin.solve(theta, omega=1.0, epsilon=0.0)
        d = model.derivatives(state)
        plus, minus = model.at(kin.solve(theta + h, state)), model.at(kin.solve(theta - h, state))
        assert _worst(d.k_data, plus.k_data, minus.k_data, h) < DERIV_TOL
        assert _worst(d.m_data, plus.m_data, minus.m_data, h) < DERIV_TOL
        assert d.pattern is plus.pattern  # the same pattern as the matrices


def test_derivatives_do_not_depend_on_the_crank_rate() -> None:
    """ω_b / θ̇ is dR_b/dθ's axis for any θ̇ (the rates are linear in θ̇); reference: θ̇ = 1."""
    scene = _scenes()["fourbar-links"]
    model = parametric_model(scene)
    kin = MechanismSolver(scene)
    one = model.derivatives(kin.solve(1.1, omega=1.0, epsilon=0.0))
    fast = model.derivatives(kin.solve(1.1, omega=-37.0, epsilon=5.0))
    # the same sums with rates scaled by 37 and back: a few ulps of the largest entry
    assert np.max(np.abs(fast.k_data - one.k_data)) < 1e-12 * np.max(np.abs(one.k_data))


def test_derivatives_need_a_nonzero_crank_rate() -> None:
    scene = _scenes()["fourbar"]
    state = MechanismSolver(scene).solve(0.3, omega=0.0, epsilon=0.0)
    with pytest.raises(InputError, match="nonzero crank rate"):
        parametric_model(scene).derivatives(state)


def test_fallback_derivatives_by_differences_match_the_analytic_ones() -> None:
    """The per-position fallback differentiates the assembly (h = 1e-4 rad): the measured
    agreement is 1e-8 (kinematic closure 1e-13 L over h); the bound is the issue's 1e-6."""
    scene = _scenes()["fourbar-links"]
    exact = parametric_model(scene)
    fallback = _fallback(scene, exact.dofmap, "forced for the test")
    state = MechanismSolver(scene).solve(2.0, omega=1.0, epsilon=0.0)
    a, b = exact.derivatives(state), fallback.derivatives(state)
    for x, y in ((a.K, b.K), (a.M, b.M)):
        diff = abs(x - y).max()
        assert diff < DERIV_TOL * abs(x).max()


# ----------------------------------------------------------------------------- slopes


def _low_modes(K: np.ndarray, M: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``p`` modes to the precision of the low eigenvalues themselves: the largest
    eigenvalues 1/λ of L⁻¹ M L⁻ᵀ (K = L Lᵀ), whose rounding is relative to 1/λ₁ (a direct
    dense solve of (K, M) rounds relative to the largest λ, 1e8 times λ₁ here)."""
    L = np.linalg.cholesky(K)
    A = scipy.linalg.solve_triangular(L, scipy.linalg.solve_triangular(L, M, lower=True).T,
                                      lower=True)  # fmt: skip
    mu, y = np.linalg.eigh(0.5 * (A + A.T))
    lam = 1.0 / mu[::-1][:p]
    phi = scipy.linalg.solve_triangular(L.T, y[:, ::-1][:, :p], lower=False)
    phi /= np.sqrt(np.einsum("ij,ij->j", phi, M @ phi))
    return lam, phi


@pytest.mark.parametrize("name", ["paper", "fourbar"])
def test_slopes_equal_central_differences_of_the_frequencies(name: str) -> None:
    """At 24 positions, every mode separated from its neighbours by 1 % (the issue's
    acceptance: 1e-5 relative, see the module docstring for the small absolute term)."""
    with threadpool_limits(limits=1, user_api="blas"):  # small dense solves: one thread
        _check_slopes(name)


def _check_slopes(name: str) -> None:
    scene = _scenes()[name]
    model = parametric_model(scene)
    kin = MechanismSolver(scene, SolverOptions(tolerance=CLOSURE))
    p = 8
    h_deg = 0.01
    h = math.radians(h_deg)
    checked = 0
    for theta in np.radians(np.arange(0.0, 360.0, 15.0)):
        state = kin.solve(theta, omega=1.0, epsilon=0.0)
        mats = model.at(state)
        lam, phi = _low_modes(mats.K.toarray(), mats.M.toarray(), p + 1)
        d = model.derivatives(state)
        slopes = frequency_slopes(lam, phi, d.K, d.M)[:p]
        f = {}
        for sign in (1.0, -1.0):
            near = model.at(kin.solve(theta + sign * h, state))
            f[sign] = np.sqrt(_low_modes(near.K.toarray(), near.M.toarray(), p)[0]) / (2 * math.pi)
        fd = (f[1.0] - f[-1.0]) / (2.0 * h_deg)
        gap = np.minimum(np.r_[np.inf, np.diff(lam)][:p], np.diff(lam)) / lam[:p]
        ok = gap > 1e-2
        f0 = np.sqrt(lam[:p]) / (2 * math.pi)
        err = np.abs(slopes - fd)
        assert np.all((err <= 1e-5 * np.abs(fd) + 1e-8 * f0)[ok]), (theta, err / np.abs(fd))
        checked += int(ok.sum())
    assert checked >= 24 * p * 0.9  # the well-separated modes are nearly all of them


def test_a_cluster_gets_the_eigenvalues_of_the_projected_derivative() -> None:
    """A double eigenvalue: the slopes do not depend on the basis of the cluster (reference:
    the 2 x 2 problem by hand, slopes 1 and 3 for D = [[2, 1], [1, 2]])."""
    lam = np.array([1.0, 2.0, 2.0])
    dk = np.diag([0.5, 0.0, 0.0])
    dk[1:, 1:] = [[2.0, 1.0], [1.0, 2.0]]
    dm = np.zeros((3, 3))
    for angle in (0.0, 0.3, 1.2):
        c, s = math.cos(angle), math.sin(angle)
        phi = np.eye(3)
        phi[1:, 1:] = [[c, -s], [s, c]]  # another orthonormal basis of the cluster
        got = eigenvalue_slopes(lam, phi, dk, dm)
        assert got[0] == pytest.approx(0.5, abs=1e-15)
        assert sorted(got[1:]) == pytest.approx([1.0, 3.0], abs=1e-14)
    # separated by more than CLUSTER_GAP: the diagonal terms, each mode its own slope
    lam2 = np.array([1.0, 2.0, 2.0 * (1.0 + 10.0 * CLUSTER_GAP)])
    assert eigenvalue_slopes(lam2, np.eye(3), dk, dm)[1:] == pytest.approx([2.0, 2.0])


def test_frequency_slope_from_the_eigenvalue_slope() -> None:
    """f = √λ / 2π: df/dθ = dλ/dθ / (8π² f), per degree (λ = 4π² so f = 1 Hz, dλ/dθ = 8π²
    gives 1 Hz/rad = π/180 Hz/deg)."""
    lam = np.array([4.0 * math.pi**2])
    got = frequency_slopes(lam, np.ones((1, 1)), np.array([[8.0 * math.pi**2]]), np.zeros((1, 1)))
    assert got[0] == pytest.approx(math.pi / 180.0, rel=1e-15)


# ----------------------------------------------------------------------------- sweep, modes


@pytest.fixture(scope="module")
def paper_sweep():
    return sweep(load_scene(PAPER), start_deg=0.0, stop_deg=345.0, step_deg=15.0, count=6)


def test_sweep_slopes_are_those_of_the_tracked_modes(paper_sweep) -> None:
    """Reference: an independent modes solve at each of 6 positions (the same derivative
    formula, other start vectors): 1e-7 relative, the eigenvector accuracy of the certified
    solutions (residual 1e-9) times the model's conditioning."""
    scene = load_scene(PAPER)
    res = paper_sweep
    assert res.slopes_hz_per_deg.shape == res.frequencies_hz.shape
    for k in range(0, 24, 4):
        # the sweep solves count + 4 guard modes; track_order indexes them
        ma = modal_analysis(scene, count=10, theta=math.radians(float(res.angles_deg[k])))
        assert ma.slopes_hz_per_deg is not None
        tracked = ma.slopes_hz_per_deg[res.track_order[k]]
        scale = np.abs(res.slopes_hz_per_deg).max()
        assert np.max(np.abs(tracked - res.slopes_hz_per_deg[k])) < 1e-7 * scale


def test_sweep_on_the_parametric_model_equals_the_per_position_assembly(
    paper_sweep, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The fallback model assembles K, M at each position (the former sweep): the tracked
    frequencies agree to 1e-9 relative (both certified to 1e-10, the matrices equal to
    round-off; the iterations differ in their last steps)."""
    scene = load_scene(PAPER)

    def forced(s: Scene) -> ParametricModel:
        return _fallback(s, parametric_model(s).dofmap, "forced for the test")

    monkeypatch.setattr(sweep_module, "parametric_model", forced)
    ref = sweep(scene, start_deg=0.0, stop_deg=345.0, step_deg=15.0, count=6)
    rel = np.abs(paper_sweep.frequencies_hz - ref.frequencies_hz) / ref.frequencies_hz
    assert rel.max() < 1e-9
    assert np.array_equal(paper_sweep.track_order, ref.track_order)
    # the fallback's slopes come from differences of the assembled K, M (h = 1e-4 rad)
    scale = np.abs(ref.slopes_hz_per_deg).max()
    assert np.max(np.abs(paper_sweep.slopes_hz_per_deg - ref.slopes_hz_per_deg)) < 1e-6 * scale


def test_sweep_outputs_carry_the_slopes(paper_sweep) -> None:
    doc = paper_sweep.to_json()
    assert np.asarray(doc["slopes_hz_per_deg"]).shape == (24, 6)
    assert len(doc["model_seconds"]) == len(doc["kinematics_seconds"]) == 24
    csv = sweep_csv(paper_sweep).splitlines()
    header = csv[1].split(",")
    assert header[7:] == [f"mode{j}_slope_hz_per_deg" for j in range(1, 7)]
    row = [float(x) for x in csv[2].split(",")]
    assert row[7:] == pytest.approx(paper_sweep.slopes_hz_per_deg[0].tolist(), rel=1e-9)
    md = sweep_markdown(paper_sweep)
    assert "steepest (Hz/°)" in md
    ex = paper_sweep.extremes()[0]
    col = paper_sweep.slopes_hz_per_deg[:, 0]
    assert abs(ex["steepest_hz_per_deg"]) == np.abs(col).max()


def test_cli_modes_on_a_mechanism_adds_slopes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["modes", str(PAPER), "--angle-deg", "40", "--count", "4", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["slopes_hz_per_deg"]) == 4
    assert all(math.isfinite(s) for s in doc["slopes_hz_per_deg"])


def test_modes_of_a_fixed_structure_have_no_slopes() -> None:
    ma = modal_analysis(load_scene(ROOT / "tests" / "scenes" / "frame.toml"), count=3)
    assert ma.slopes_hz_per_deg is None
    assert "slopes_hz_per_deg" not in ma.to_json()


def test_sweep_of_a_drive_at_rest() -> None:
    """A drive with ω = ε = 0 still has slopes: the sweep solves its states at θ̇ = 1."""
    text = (KIN / "fourbar.toml").read_text()
    scene = parse_scene(text, "fourbar.toml")
    assert scene.mechanism is not None
    drive = dataclasses.replace(scene.mechanism.drive, omega=0.0, epsilon=0.0)
    scene = dataclasses.replace(scene, mechanism=dataclasses.replace(scene.mechanism, drive=drive))
    res = sweep(scene, start_deg=0.0, stop_deg=60.0, step_deg=30.0, count=3)
    assert np.isfinite(res.slopes_hz_per_deg).all()
