"""Independent peer check: modalink's frequencies of the paper linkage against OpenSeesPy.

Reference: OpenSeesPy ``eigen`` on an identical model (same nodes, Euler-Bernoulli
``elasticBeamColumn`` elements with the same sections and ``vecxz`` orientations, hinges as
duplicate nodes tied by ``equalDOF``, the guides and the clamp as ``fix``, and modalink's
lumped nodal masses including the full rotary-inertia blocks; the builder is
``benchmarks/common.py``, see its module notes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import modalink

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("eigen_solver", ["-genBandArpack", "-fullGenLapack"])
def test_paper_linkage_first_10_frequencies_match_opensees(ops, common, eigen_solver):
    """First 10 frequencies equal OpenSeesPy eigen on an identical model to 1e-6 relative."""
    scene = modalink.load_scene(REPO / "examples" / "paper_linkage.toml")
    config = scene.at()
    mats = config.matrices()
    ours = modalink.solve_modes(mats.K, mats.M, 10, solver="dense")

    model = common.build_opensees_model(config, mats, rotary="exact", ops=ops)
    assert model.free_dofs == mats.n == 145
    assert model.hinge_nodes == 5
    lam, _ = common.opensees_eigen(10, eigen_solver, ops=ops)
    theirs = np.sqrt(lam) / (2.0 * np.pi)

    np.testing.assert_allclose(ours.frequencies_hz, theirs, rtol=1e-6, atol=0.0)


def test_diagonal_rotary_inertia_is_a_different_model(ops, common):
    """Dropping the off-diagonal rotary inertia changes the frequencies (a real difference).

    This is why the peer model carries the full rotary blocks: a diagonal-only nodal mass is
    not modalink's model, and the test above would not have caught a wrong rotation of the
    element inertia if both sides had used the diagonal only.
    """
    scene = modalink.load_scene(REPO / "examples" / "paper_linkage.toml")
    config = scene.at()
    mats = config.matrices()
    ours = modalink.solve_modes(mats.K, mats.M, 10, solver="dense")

    model = common.build_opensees_model(config, mats, rotary="diagonal", ops=ops)
    assert model.dumbbell_nodes == 0
    assert model.dropped_offdiagonal > 0.1
    lam, _ = common.opensees_eigen(10, ops=ops)
    theirs = np.sqrt(lam) / (2.0 * np.pi)
    assert np.max(np.abs(theirs / ours.frequencies_hz - 1.0)) > 1e-4
