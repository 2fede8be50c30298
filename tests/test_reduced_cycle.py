"""The cycle-wide reduced basis and the reduced path (docs/theory.md §9.1, §9.3).

References: the parametrised model's own evaluation (``ParametricModel.at``, itself tested
against fresh assembly in tests/test_parametric.py) for the affine decomposition; the direct
path at the same dt for the reduced path (the reduction error is the difference of two
solutions of the Galerkin-related discrete equations; with V = I they are the same equations).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from modalink.analyses.transient import simulate
from modalink.assembly.parametric import parametric_model
from modalink.kinematics import MechanismSolver
from modalink.reduction.affine import project_affine

ROOT = Path(__file__).resolve().parents[1]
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
