"""The CLI contract (docs/cli.md §2) on the bundled paper scene, and the README's numbers."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from modalink import load_scene
from modalink.cli.main import main
from modalink.validation.enclosure import eigenvalues_enclosed

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"


def run_json(capsys, *args):
    code = main([*args, "--json"])
    out = capsys.readouterr().out
    assert code == 0
    assert out.count("\n") == 1  # exactly one JSON document
    return json.loads(out)


def dense_frequencies(count):
    """Reference: scipy.linalg.eigh on the dense pair, independent of solve_modes."""
    mats = load_scene(PAPER).at().matrices()
    w = scipy.linalg.eigh(mats.K.toarray(), mats.M.toarray(), eigvals_only=True)
    return np.sqrt(w[:count]) / (2 * np.pi)


def test_check_json_paper(capsys):
    doc = run_json(capsys, "check", str(PAPER))
    # docs/paper-model.md §1.4: 25 nodes, 26 elements. DOFs: 150 - 6 (clamp at node 1) - 2 x 2
    # (guides at 24, 25 keep ux only) + 5 (hinge rotations at 3, 8, 9, 17, 18) = 145.
    assert (doc["nodes"], doc["elements"], doc["dofs"]) == (25, 26, 145)
    # rho A sum(L): 7850 * 0.01 * 0.02 * (0.17 + 0.628 + 0.89 + 0.30 + 5 * 0.02) m
    total_length = 0.17 + (0.17 + 0.20 + 0.258) + (0.39 + 0.50) + 0.30 + 5 * 0.02
    assert doc["mass_kg"] == pytest.approx(7850 * 2e-4 * total_length, rel=1e-9)
    assert any("hinge at node 3" in c for c in doc["constraints"])


@pytest.mark.parametrize("solver", ["dense", "subspace", "arpack"])
def test_modes_json_contract(capsys, solver):
    doc = run_json(capsys, "modes", str(PAPER), "--solver", solver, "--count", "6")
    for key in ("solver", "count", "frequencies_hz", "eigenvalues", "certificate", "dofs"):
        assert key in doc
    cert = doc["certificate"]
    for key in (
        "max_relative_residual",
        "max_orthogonality_error",
        "sturm_count",
        "sturm_ok",
        "iterations",
        "seconds",
    ):
        assert key in cert
    assert doc["solver"] == solver
    assert doc["count"] == 6
    assert doc["dofs"] == 145
    assert doc["massless_dofs"] == 0
    assert cert["sturm_ok"] is True
    assert cert["sturm_count"] == 6
    assert cert["max_relative_residual"] <= 1e-8
    # Reference: the exact eigenvalues of the pair, enclosed by Sturm counts in 50-digit
    # arithmetic (modalink.validation.enclosure). A dense eigh is no reference at this size: its
    # error, ~eps * lambda_max / lambda_i (1.2e-8 here), was measured at 2.5e-10 and moves with
    # the BLAS kernel. The solvers' Rayleigh-Ritz polished eigenvalues were within 3e-11
    # (Haswell, Prescott) and 1e-10 (Sandybridge kernel): 2e-9 (1e-9 in frequency) leaves 20x
    # and still catches a wrong or missed mode (relative gaps >= 0.06).
    mats = load_scene(PAPER).at().matrices()
    lam = (2 * np.pi * np.asarray(doc["frequencies_hz"])) ** 2
    assert eigenvalues_enclosed(mats.K, mats.M, lam, rtol=2e-9).all()


def test_modes_shapes_per_node(capsys):
    doc = run_json(capsys, "modes", str(PAPER), "--count", "2", "--shapes")
    shapes = doc["shapes"]
    assert set(shapes) == {str(n) for n in range(1, 26)}
    assert shapes["1"]["ux"] == [0.0, 0.0]  # the clamped crank pivot does not move
    # guides at 24, 25 along x: uy = uz = 0 there
    assert shapes["24"]["uz"] == [0.0, 0.0]
    assert max(abs(v) for n in shapes.values() for d in n.values() for v in d) > 0


def test_readme_frequency_table_is_true():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    row = re.search(r"^\| f \(Hz\) \|(.*)\|\s*$", text, flags=re.M)
    assert row is not None
    printed = np.array([float(v) for v in row.group(1).split("|")])
    assert len(printed) == 10
    # printed to 3 decimals: rounding is at most 5e-4 Hz; 1e-4 more covers the dense eigh
    # reference, whose error bound here, eps * lambda_max / lambda_i, is below 2e-7 Hz
    np.testing.assert_allclose(printed, dense_frequencies(10), atol=6e-4)


def test_bad_options_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["modes", str(PAPER), "--count", "0"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["modes", str(PAPER), "--solver", "lapack"])
    assert info.value.code == 2
    # a crank angle on a scene without [mechanism]
    fixed = ROOT / "tests" / "scenes" / "frame.toml"
    assert main(["modes", str(fixed), "--angle-deg", "30"]) == 2
    assert "no [mechanism]" in capsys.readouterr().err


def test_modes_at_a_crank_angle(capsys):
    doc = run_json(capsys, "modes", str(PAPER), "--angle-deg", "90", "--count", "3")
    assert doc["angle_deg"] == pytest.approx(90.0)
    assert doc["certificate"]["sturm_ok"] is True
    # the configuration changed: the frequencies differ from theta = 0
    assert abs(doc["frequencies_hz"][0] - dense_frequencies(1)[0]) > 1.0


def test_kinematics_json_contract(capsys):
    doc = run_json(capsys, "kinematics", str(PAPER), "--angle-deg", "90")
    assert doc["angle_deg"] == pytest.approx(90.0)
    node3 = doc["nodes"]["3"]
    # crank tip at theta = 90 deg: (0.17 cos t, 0, -0.17 sin t) (docs/paper-model.md §2.3), speed
    # 0.17 * 100, centripetal acceleration 0.17 * 100^2 towards the pivot
    np.testing.assert_allclose(node3["position"], [0.0, 0.0, -0.17], atol=1e-12)
    np.testing.assert_allclose(node3["velocity"], [-17.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(node3["acceleration"], [0.0, 0.0, 1700.0], atol=1e-7)
    assert set(doc["nodes"]) == {str(n) for n in range(1, 26)}


def test_too_many_modes_exit_2(capsys):
    assert main(["modes", str(PAPER), "--count", "500", "--solver", "dense"]) == 2
    assert "500" in capsys.readouterr().err
