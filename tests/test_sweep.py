"""Frequencies per crank position: tracking, warm starts, outputs (issue 4, item 5)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from modalink import load_scene
from modalink.analyses.sweep import sweep, sweep_angles
from modalink.cli.main import main
from modalink.exceptions import InputError
from modalink.reports.sweep import write_sweep
from modalink.validation.enclosure import eigenvalues_enclosed

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def coarse(paper):
    """Every 12 degrees, 6 modes, warm-started subspace iteration."""
    return sweep(paper, start_deg=0.0, stop_deg=348.0, step_deg=12.0, count=6)


def test_grid_includes_stop_when_on_grid():
    np.testing.assert_allclose(sweep_angles(0, 357, 3), np.arange(0, 358, 3))
    np.testing.assert_allclose(sweep_angles(0, 10, 3), [0, 3, 6, 9])
    with pytest.raises(InputError, match="step_deg"):
        sweep_angles(0, 10, 0)


def test_every_position_matches_an_independent_dense_solve(paper, coarse):
    # Reference: the exact eigenvalues of the assembled pair at a few angles, enclosed by Sturm
    # counts in 50-digit arithmetic (modalink.validation.enclosure), independent of the solver.
    # A dense eigh is no reference at 1e-9: its error, ~eps * lambda_max / lambda_i (1.0e-8 to
    # 1.9e-8 at these angles, lambda_max / lambda_1 = 4.5e7..8.5e7), was measured at up to
    # 7e-10 and moves with the BLAS kernel; the sweep itself is within 1.4e-11 (Haswell).
    # Frequencies within 1e-9 = eigenvalues within 2e-9.
    for k in (0, 7, 19):
        mats = paper.at(math.radians(coarse.angles_deg[k])).matrices()
        lam = (2 * math.pi * np.asarray(coarse.sorted_frequencies_hz[k])) ** 2
        assert eigenvalues_enclosed(mats.K, mats.M, lam, rtol=2e-9).all(), k
    assert coarse.sturm_ok.all()
    assert coarse.max_residual.max() <= 1e-8


def test_tracked_curves_do_not_swap_where_well_separated(coarse):
    f = coarse.sorted_frequencies_hz
    rel_gap = np.diff(f, axis=1) / f[:, 1:]
    for k in range(1, len(coarse.angles_deg)):
        # the top curve's upper neighbour is not among the sorted frequencies: skip it
        for j in range(coarse.count - 1):
            neighbours = [g for g in (j - 1, j) if 0 <= g < coarse.count - 1]
            separated = all(rel_gap[k - 1, g] > 0.1 and rel_gap[k, g] > 0.1 for g in neighbours)
            if separated:
                # a curve that was j-th lowest stays j-th lowest
                before = coarse.track_order[k - 1]
                now = coarse.track_order[k]
                curve = int(np.flatnonzero(before == j)[0]) if j in before else None
                if curve is not None:
                    assert now[curve] == j, (coarse.angles_deg[k], j)


def test_full_revolution_returns_to_start(paper, coarse):
    # theta = 360 is theta = 0: the frequencies of the last grid point continue smoothly to
    # the first; check the period with one more position at 360 deg.
    again = sweep(paper, start_deg=360.0, stop_deg=360.0, step_deg=3.0, count=6)
    np.testing.assert_allclose(again.sorted_frequencies_hz[0], coarse.sorted_frequencies_hz[0],
                               rtol=1e-9)  # fmt: skip


def test_warm_start_needs_fewer_iterations_than_cold(paper):
    kw = {"start_deg": 0.0, "stop_deg": 45.0, "step_deg": 3.0, "count": 10}
    warm = sweep(paper, warm_start=True, **kw)
    cold = sweep(paper, warm_start=False, **kw)
    assert warm.iterations.sum() < cold.iterations.sum()
    np.testing.assert_allclose(warm.sorted_frequencies_hz, cold.sorted_frequencies_hz, rtol=1e-9)


@pytest.mark.slow
def test_paper_sweep_at_three_degrees(paper):
    # Issue 4 acceptance: 120 positions, 10 modes; warm start beats cold starts in iterations.
    warm = sweep(paper, count=10)
    cold = sweep(paper, count=10, warm_start=False)
    assert len(warm.angles_deg) == 120
    assert warm.iterations.sum() < cold.iterations.sum()
    np.testing.assert_allclose(warm.sorted_frequencies_hz, cold.sorted_frequencies_hz, rtol=1e-9)


def test_outputs_are_written(tmp_path, coarse):
    files = write_sweep(coarse, tmp_path / "out", title="paper")
    for path in files.values():
        assert path.exists()
        assert path.stat().st_size > 0
    doc = json.loads(files["json"].read_text())
    assert doc["tracked"] is True
    assert len(doc["frequencies_hz"]) == len(doc["angles_deg"]) == 30
    assert all(len(row) == 6 for row in doc["frequencies_hz"])
    md = files["markdown"].read_text()
    assert "lumped mass with rotary inertia" in md  # assumptions stated
    assert "| 6 |" in md
    csv = files["csv"].read_text().splitlines()
    assert csv[0].startswith("# Euler-Bernoulli")
    assert len(csv) == 2 + 30
    assert not list((tmp_path / "out").glob(".*.tmp"))  # no temporary files left behind


def test_cli_sweep_json(capsys):
    code = main(["sweep", str(PAPER), "--start-deg", "0", "--stop-deg", "30", "--step-deg", "15",
                 "--count", "3", "--json"])  # fmt: skip
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["angles_deg"] == [0.0, 15.0, 30.0]
    assert doc["tracked"] is True
    assert doc["seconds"] > 0


def test_sweep_needs_a_mechanism(capsys):
    assert main(["sweep", str(ROOT / "tests" / "scenes" / "frame.toml")]) == 2
    assert "mechanism" in capsys.readouterr().err


def test_sweep_matrices_are_symmetric_so_its_skipped_check_cannot_fail(paper):
    """The sweep calls solve_modes(check_symmetry=False) on the parametric model's K and M.

    They are sums of symmetric pieces (and the fallback's per-position assembly is symmetrised),
    so they are symmetric to rounding; the skipped check refuses |A - Aᵀ| > 1e-10 max |A|
    (solvers.eigen.interface.SYMMETRY_RTOL). Measured: ~1e-35 relative for the exact model, 0 for
    the fallback; 1e-14 leaves any BLAS's rounding room and is still 1e4x inside the check.
    """
    from modalink.assembly import parametric
    from modalink.kinematics import MechanismSolver
    from modalink.solvers.eigen.interface import SYMMETRY_RTOL

    solver = MechanismSolver(paper)
    models = (
        parametric.parametric_model(paper),
        parametric._fallback(paper, paper.at().dofmap, "forced by the test"),
    )
    assert models[0].exact
    assert not models[1].exact
    for model in models:
        for theta in np.radians([0.0, 37.0, 141.0, 263.0]):
            mats = model.at(solver.solve(float(theta)))
            for A in (mats.K, mats.M):
                scale = abs(A).max()
                assert abs(A - A.T).max() <= 1e-14 * scale
    assert 1e-14 < SYMMETRY_RTOL
