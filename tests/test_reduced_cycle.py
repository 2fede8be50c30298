"""The cycle-wide reduced basis and the reduced path (docs/theory.md §9.1, §9.3).

References: the parametrised model's own evaluation (``ParametricModel.at``, itself tested
against fresh assembly in tests/test_parametric.py) for the affine decomposition; the direct
path at the same dt for the reduced path (the reduction error is the difference of two
solutions of the Galerkin-related discrete equations; with V = I they are the same equations).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from modalink.analyses.transient import simulate
from modalink.assembly import load_scene
from modalink.assembly.parametric import parametric_model
from modalink.cli.main import main
from modalink.kinematics import MechanismSolver
from modalink.reduction.affine import project_affine
from modalink.scene.types import OutputRequest, ReducedOptions, TransientAnalysis

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
FRAME = ROOT / "tests" / "scenes" / "frame.toml"
sys.path.insert(0, str(ROOT / "tests"))
from test_parametric import SCENES  # noqa: E402

#: the affine sum against ParametricModel.at: both are sums of the same products in another
#: order (measured 7e-16 relative at worst over the five scenes); 1e-13 leaves 100x for BLAS
AFFINE_TOL = 1e-13


def _reduced_request(scene, **reduced):
    req = scene.analysis.transient
    return dataclasses.replace(req, reduced=dataclasses.replace(req.reduced, **reduced))


def _rel_error(a, b):
    """The compare's max_rel_error: per output, max |a − b| over the peak of b; the largest."""
    return max(
        np.abs(a.series[k] - b.series[k]).max() / np.abs(b.series[k]).max() for k in b.series
    )


@pytest.mark.parametrize("name", ["paper", "fourbar-loaded", "fourbar-links", "slider-crank"])
def test_affine_sum_equals_the_parametrised_model(name):
    """Σ c_j (Vᵀ A_j V) with V = I equals K, M and R of ``model.at`` at 50 random angles.

    V = I on the small scenes; on the paper scene (145 DOFs) a random orthonormal V of 40
    columns (the identity's 810 projected terms cost 10 s there): a wrong term shows in Vᵀ K V
    unless it is orthogonal to 40 random directions.
    """
    scene = SCENES[name]()
    model = parametric_model(scene)
    assert model.exact, model.reason
    rng = np.random.default_rng(11)
    if model.n > 60:
        V = np.linalg.qr(rng.standard_normal((model.n, 40)))[0]
    else:
        V = np.eye(model.n)
    proj = project_affine(model, V)
    solver = MechanismSolver(scene)
    state = None
    worst = {"K": 0.0, "M": 0.0, "R": 0.0}
    for theta in rng.uniform(0.0, 2.0 * np.pi, 50):
        # nonzero crank acceleration so that every rigid-inertia term is exercised
        state = solver.solve(float(theta), state, omega=37.0, epsilon=5.0e3)
        t = float(rng.uniform(0.0, 1.0))
        ref = model.at(state, t)
        K, M, R = proj.at(state, t)
        for key, got, want in (
            ("K", K, V.T @ (ref.K @ V)),
            ("M", M, V.T @ (ref.M @ V)),
            ("R", R, V.T @ ref.R),
        ):
            worst[key] = max(worst[key], float(np.abs(got - want).max() / np.abs(want).max()))
    assert max(worst.values()) < AFFINE_TOL, worst


# ------------------------------------------------------------------ the reduced path


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def paper_direct(paper):
    return simulate(paper, "direct")


#: size = "all" is the direct path's discrete equations (V = I; the same dense Cholesky of the
#: same K̂): measured 9.4e-12 of the peak over 5 revolutions; 1e-9 is the acceptance bound of
#: issue 11 (100x the measurement; the round-off floor eps λmax/λ1 of the paper linkage is
#: 1.2e-8, but both paths here do the same operations on the same matrices)
ALL_TOL = 1e-9


def test_size_all_is_the_direct_path_newmark(paper, paper_direct):
    red = simulate(paper, "reduced", request=_reduced_request(paper, size="all"))
    assert _rel_error(red, paper_direct) < ALL_TOL
    assert red.basis is not None
    assert red.basis["size"] == parametric_model(paper).n
    assert red.error_indicator is not None
    assert red.error_indicator < 1e-6
    assert not red.warnings


@pytest.mark.slow
@pytest.mark.parametrize(
    "integrator", [{"integrator": "hht", "alpha": -0.05}, {"integrator": "generalized-alpha"}]
)
def test_size_all_is_the_direct_path_alpha_methods(paper, integrator):
    req = dataclasses.replace(paper.analysis.transient, **integrator)
    direct = simulate(paper, "direct", request=req)
    red_req = dataclasses.replace(req, reduced=ReducedOptions(size="all"))
    red = simulate(paper, "reduced", request=red_req)
    assert _rel_error(red, direct) < ALL_TOL


def _fourbar_request(**reduced):
    """The loaded four-bar (point mass, harmonic nodal load, Rayleigh damping), ½ revolution."""
    return TransientAnalysis(
        dt=2e-3,
        revolutions=0.5,
        paths=("direct", "reduced"),
        outputs=(
            OutputRequest(node=4, dofs=("ux", "uz")),
            OutputRequest(node=3, dofs=("uz", "ry")),
        ),
        reduced=ReducedOptions(**reduced),
    )


@pytest.fixture(scope="module")
def fourbar_study():
    scene = SCENES["fourbar-loaded"]()
    direct = simulate(scene, "direct", request=_fourbar_request())
    runs = {
        size: simulate(scene, "reduced", request=_fourbar_request(size=size))
        for size in (1, 4, 8, 16)
    }
    return direct, runs


#: the indicator against the true reduction error: issue 11 asks for a factor 10; measured
#: on the four-bar err / indicator 0.99 to 1.13 (sizes 4 to 16), on the paper scene 2.2 to 3.0
#: (sizes 10, 30, 50; 9.3 at size 20, docs/theory.md §9.3)
INDICATOR_FACTOR = 10.0


def test_fourbar_error_falls_with_size_and_the_indicator_tracks_it(fourbar_study):
    direct, runs = fourbar_study
    errors = {size: _rel_error(r, direct) for size, r in runs.items() if size > 1}
    sizes = sorted(errors)
    # measured 0.45, 0.32 and 7.9e-3 for sizes 4, 8 and 16 over half a revolution
    assert all(errors[a] > errors[b] for a, b in zip(sizes, sizes[1:], strict=False))
    assert errors[16] < 1e-2
    for size in sizes:
        ind = runs[size].error_indicator
        assert ind is not None
        assert ind / INDICATOR_FACTOR < errors[size] < ind * INDICATOR_FACTOR, (size, ind)


def test_size_one_is_flagged(fourbar_study):
    """A basis of one vector cannot carry the load: its indicator says so, with a warning."""
    direct, runs = fourbar_study
    one = runs[1]
    assert _rel_error(one, direct) > 0.5  # measured 0.99: the run is wrong
    assert one.error_indicator is not None
    assert one.error_indicator > ReducedOptions().indicator_tolerance  # measured 97
    assert one.warnings
    assert "indicator" in one.warnings[0]


@pytest.mark.slow
def test_paper_error_falls_with_size_and_the_indicator_tracks_it(paper, paper_direct):
    errors, indicators = {}, {}
    for size in (10, 30, 50):
        red = simulate(paper, "reduced", request=_reduced_request(paper, size=size))
        errors[size] = _rel_error(red, paper_direct)
        indicators[size] = red.error_indicator
    # measured 2.1, 7.9e-2 and 6.1e-4 (5 revolutions, same dt)
    assert errors[10] > errors[30] > errors[50]
    assert errors[50] < 1e-2
    for size, err in errors.items():
        assert indicators[size] / INDICATOR_FACTOR < err < indicators[size] * INDICATOR_FACTOR


# ------------------------------------------------------------------ scene keys and the CLI


def _scene_file(tmp_path, source, old, new):
    text = source.read_text()
    assert old in text
    path = tmp_path / "scene.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("source", "old", "new", "key"),
    [
        (
            PAPER,
            'paths = ["direct", "modal"]',
            'paths = ["reduced"]\nreduced = { size = 0 }',
            "size",
        ),
        (
            PAPER,
            'paths = ["direct", "modal"]',
            'paths = ["reduced"]\nreduced = { method = "pod" }',
            "method",
        ),
    ],
)
def test_bad_reduced_keys_exit_2(tmp_path, capsys, source, old, new, key):
    path = _scene_file(tmp_path, source, old, new)
    assert main(["simulate", str(path), "--path", "reduced"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err
    assert key in err
    assert "Traceback" not in err


def test_reduced_path_on_a_fixed_structure_exits_2(tmp_path, capsys):
    path = tmp_path / "frame.toml"
    path.write_text(
        FRAME.read_text() + "[analysis.transient]\ndt = 0.001\nduration = 0.01\n"
        'paths = ["reduced"]\noutputs = [ { node = 2, dofs = ["ux"] } ]\n'
    )
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err
    assert "paths" in err
    assert "mechanism" in err


def test_cli_simulate_reduced_json(tmp_path, capsys):
    path = _scene_file(
        tmp_path,
        PAPER,
        "revolutions = 5",
        "revolutions = 0.25\nreduced = { size = 20, indicator_tolerance = 1e-12 }",
    )
    assert main(["simulate", str(path), "--path", "reduced", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["path"] == "reduced"
    assert doc["basis"]["method"] == "cycle-basis"
    assert doc["basis"]["size"] == 20
    assert doc["basis"]["offline_seconds"] > 0.0
    assert 0.0 < doc["online_seconds"] <= doc["seconds"]
    assert doc["error_indicator"] > 0.0
    # the tolerance no basis of 20 meets: the run says so
    assert doc["warnings"]
    assert "indicator" in doc["warnings"][0]
    assert len(doc["series"]["15.ux"]) == len(doc["time"])
    assert main(["simulate", str(path), "--path", "reduced"]) == 0
    text = capsys.readouterr().out
    assert "reduced path" in text
    assert "basis: cycle-basis, size 20" in text
    assert "warning:" in text


def test_compressed_coefficients_change_nothing(paper):
    """The sums over the span of the sampled coefficients equal the full sums (planar: used)."""
    from modalink.reduction.cycle import _cycle_states

    model = parametric_model(paper)
    rng = np.random.default_rng(5)
    V = np.linalg.qr(rng.standard_normal((model.n, 30)))[0]
    full = project_affine(model, V)
    small = full.compressed(_cycle_states(paper))
    # the paper linkage is planar (5 moving bodies turning about y): R_b ⊗ R_b spans at most
    # 5 functions per body and the constant, and the hinge-correction values (fixed axes) are
    # linear in them, so the span has at most 26 dimensions (measured 14)
    assert small._d.get("c_basis") is not None
    assert small._d["c_basis"].shape[1] <= 5 * 5 + 1
    solver = MechanismSolver(paper)
    state = None
    for theta in rng.uniform(0.0, 2.0 * np.pi, 20):
        state = solver.solve(float(theta), state)
        for a, b in zip(small.at(state), full.at(state), strict=True):
            assert np.abs(a - b).max() <= AFFINE_TOL * np.abs(b).max()
