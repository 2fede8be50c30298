"""Transients of scenes: the modal and direct paths agree (the paper's claim), outputs, CLI."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from modalink import load_scene
from modalink.analyses.transient import simulate
from modalink.cli.main import main
from modalink.exceptions import InputError
from modalink.reports.transient import write_simulation

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
FRAME = ROOT / "tests" / "scenes" / "frame.toml"


def with_transient(scene, **kw):
    req = scene.analysis.transient
    modal = kw.pop("modal", {})
    req = dataclasses.replace(req, modal=dataclasses.replace(req.modal, **modal), **kw)
    return req


def rel_error(a, b):
    """max |a - b| over the series, relative to the peak of b."""
    return max(
        np.abs(a.series[k] - b.series[k]).max() / np.abs(b.series[k]).max() for k in b.series
    )


def round_off(scene):
    """``eps * lambda_max / lambda_1`` of the scene's pencil at its start: the rounding floor.

    Two backward-stable solutions of the same discrete equations (the modal path with every
    mode and the direct path) differ by up to about eps times the condition of the problem,
    ``lambda_max / lambda_1`` (Higham, *Accuracy and Stability of Numerical Algorithms*, §7.1),
    by an amount that depends on the BLAS kernel: 5e5 on the frame (1.1e-10), 5e7 on the paper
    linkage at theta = 0 (1.2e-8; 1.1e-8 at 12, 24 and 36 degrees).
    """
    mats = scene.at().matrices()
    lam = scipy.linalg.eigh(mats.K.toarray(), mats.M.toarray(), eigvals_only=True)
    return float(np.finfo(float).eps * lam[-1] / lam[0])


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def frame():
    from modalink import parse_scene

    text = FRAME.read_text() + (
        "[analysis.transient]\ndt = 0.0005\nduration = 0.05\n"
        'outputs = [ { node = 3, dofs = ["ux", "uy", "uz", "rx"] } ]\n'
    )
    return parse_scene(text, file=str(FRAME))


def test_fixed_frame_modal_all_modes_equals_direct(frame):
    # Modal superposition with every mode and the same Newmark constants solves the same
    # discrete equations as the direct path (Rayleigh damping is diagonal in the modes):
    # they agree to round-off (Bathe, FEP §9.3).
    direct = simulate(frame, "direct")
    req = with_transient(frame, modal={"count": "all", "static_correction": False})
    modal = simulate(frame, "modal", request=req)
    assert modal.modes == 63
    # rounding only: measured 1.8e-11..3.1e-11 over the Haswell, Sandybridge, Nehalem and
    # Prescott kernels, <= 0.3 of the floor eps * lambda_max / lambda_1 (round_off); 8x the
    # floor (8.9e-10) leaves 29x, and a basis truncated to 10 modes misses by 0.13 (measured,
    # paper scene below)
    assert rel_error(modal, direct) < 8 * round_off(frame)
    assert np.abs(direct.series["3.uz"]).max() > 0  # the step load moves the frame


@pytest.mark.parametrize(
    ("integrator", "extra"), [("hht", {"alpha": -0.1}), ("generalized-alpha", {"rho_inf": 0.5})]
)
def test_fixed_frame_modal_follows_the_chosen_integrator(frame, integrator, extra):
    # The modal equations step with the integrator the scene asks for, so with every mode the
    # two paths again solve the same discrete equations (the recurrence is linear and the
    # Rayleigh damping diagonal in the modes; Bathe, FEP §9.3).
    req = with_transient(frame, integrator=integrator, **extra)
    direct = simulate(frame, "direct", request=req)
    req_all = with_transient(
        frame, integrator=integrator, modal={"count": "all", "static_correction": False}, **extra
    )
    modal = simulate(frame, "modal", request=req_all)
    assert modal.integrator == integrator
    assert modal.parameters == direct.parameters
    # rounding only: measured 2.1e-11..3.4e-11 over the four kernels, 8x the floor as above
    assert rel_error(modal, direct) < 8 * round_off(frame)
    newmark = simulate(frame, "direct")
    assert rel_error(newmark, direct) > 1e-6  # and the integrator does matter here


def test_moving_linkage_modal_all_modes_equals_direct(paper):
    # KED: the matrices change every step; the modal path follows the basis of the current
    # configuration. With every mode both paths solve the same equations.
    req = with_transient(paper, revolutions=0.1, modal={"count": "all"})
    direct = simulate(paper, "direct", request=req)
    modal = simulate(paper, "modal", request=req)
    assert len(direct.time) == 13  # 0.1 rev = 36 deg = 12 steps of 3 deg
    # rounding only: measured 2.3e-9 (Haswell) to 5.4e-9 (Nehalem kernel), up to 0.45 of the
    # floor eps * lambda_max / lambda_1 = 1.2e-8 (round_off; the old 1e-8 was below it): 8x
    # the floor leaves 18x
    assert rel_error(modal, direct) < 8 * round_off(paper)


@pytest.mark.slow
def test_moving_linkage_two_revolutions(paper):
    req = with_transient(paper, revolutions=2.0, modal={"count": "all"})
    direct = simulate(paper, "direct", request=req)
    modal = simulate(paper, "modal", request=req)
    # rounding only: measured 3.7e-9 (Haswell); lambda_max / lambda_1 ranges over 4.1e7..1.0e8
    # in the revolution (every 6 degrees), 0.8x..1.9x its theta = 0 value, so 8x round_off
    # (9.5e-8) is >= 4x the floor at every angle and leaves 25x on the measured error
    assert rel_error(modal, direct) < 8 * round_off(paper)


def test_static_correction_beats_plain_truncation_tenfold():
    # The paper linkage frozen at theta = 0 with lumped mass without rotary inertia (77
    # massless rotations) under a 5 Hz load, far below its first mode: truncated to 10 modes,
    # the mode-acceleration correction K^-1 R - sum phi phi^T R / w^2 restores the
    # quasi-static response of the truncated modes and of the massless DOFs.
    scene = load_scene(ROOT / "tests" / "scenes" / "paper_theta0_lumped.toml")
    assert scene.at().matrices().massless_dofs == 77
    direct = simulate(scene, "direct")
    plain = simulate(scene, "modal", request=with_transient(
        scene, modal={"count": 10, "static_correction": False}))  # fmt: skip
    corrected = simulate(scene, "modal", request=with_transient(
        scene, modal={"count": 10, "static_correction": True}))  # fmt: skip
    assert rel_error(corrected, direct) * 10 < rel_error(plain, direct)


def test_static_correction_helps_on_the_moving_linkage(paper):
    req = with_transient(paper, revolutions=0.1)
    direct = simulate(paper, "direct", request=req)
    errors = [
        rel_error(simulate(paper, "modal", request=with_transient(
            paper, revolutions=0.1, modal={"count": 5, "static_correction": sc})), direct)
        for sc in (False, True)
    ]  # fmt: skip
    assert errors[1] < errors[0]


def test_outputs_written(tmp_path, frame):
    result = simulate(frame, "direct")
    files = write_simulation(result, tmp_path, title="frame")
    for p in files.values():
        assert p.stat().st_size > 0
    data = np.load(files["npz"])
    np.testing.assert_array_equal(data["3_uz"], result.series["3.uz"])
    doc = json.loads(files["json"].read_text())
    assert doc["path"] == "direct"
    assert len(doc["time"]) == len(doc["series"]["3.ux"]) == 101


def test_cli_simulate_json(capsys, tmp_path):
    scene = tmp_path / "frame.toml"
    scene.write_text(FRAME.read_text() + (
        "[analysis.transient]\ndt = 0.001\nduration = 0.01\n"
        'outputs = [ { node = 3, dofs = ["uz"] } ]\n'
    ))  # fmt: skip
    assert main(["simulate", str(scene), "--path", "modal", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("path", "integrator", "dt", "time", "series", "seconds"):
        assert key in doc
    assert doc["path"] == "modal"
    assert doc["time"][0] == 0.0
    assert list(doc["series"]) == ["3.uz"]


def test_simulate_needs_a_transient(capsys):
    assert main(["simulate", str(FRAME)]) == 2
    assert "analysis.transient" in capsys.readouterr().err


def test_too_many_modes_is_refused(frame):
    req = with_transient(frame, modal={"count": 500})
    with pytest.raises(InputError, match="500"):
        simulate(frame, "modal", request=req)
