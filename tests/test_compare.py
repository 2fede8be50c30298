"""``modalink compare``: modal against direct path, errors against a converged reference."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from modalink import load_scene, parse_scene
from modalink.analyses.compare import (
    ERROR_LEVELS,
    CompareGrid,
    Comparison,
    compare,
    error_norms,
)
from modalink.analyses.transient import simulate
from modalink.exceptions import InputError
from modalink.reports.compare import write_compare

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
FROZEN = ROOT / "tests" / "scenes" / "paper_theta0_lumped.toml"
FRAME = ROOT / "tests" / "scenes" / "frame.toml"


@pytest.fixture(scope="module")
def frame_scene():
    text = FRAME.read_text() + (
        "[analysis.transient]\ndt = 0.0005\nduration = 0.05\n"
        'outputs = [ { node = 3, dofs = ["ux", "uy", "uz", "rx"] } ]\n'
    )
    return parse_scene(text, file=str(FRAME))


@pytest.fixture(scope="module")
def frame(frame_scene) -> Comparison:
    # The step load on the frame excites its highest modes (omega_max ~ 1e5 rad/s), which no
    # affordable Newmark step resolves: the frame serves the bookkeeping tests (all modes ==
    # direct, refused central difference, JSON, files), not the convergence tests.
    return compare(frame_scene)


@pytest.fixture(scope="module")
def frozen() -> Comparison:
    # The paper's linkage frozen at theta = 0 (a fixed structure) under a slow harmonic load:
    # smooth response, so the Δt/8 reference converges and the error orders are clean.
    return compare(load_scene(FROZEN))


@pytest.fixture(scope="module")
def paper() -> Comparison:
    # The moving linkage over 0.1 crank revolution (12 steps of 3 degrees): short, so the
    # kinematics + assembly + factorization of every step stays within the test budget.
    grid = CompareGrid(revolutions=0.1, dt_factors=(1.0, 0.5))
    return compare(load_scene(PAPER), grid=grid)


def _modal(c: Comparison, integration: str, sc: bool) -> dict[object, float]:
    return {
        r.requested_modes: r.max_rel_error
        for r in c.runs
        if r.path == "modal" and r.integration == integration and r.static_correction == sc
    }


def _direct(c: Comparison, integrator: str) -> dict[float, float]:
    return {
        r.dt_factor: r.max_rel_error
        for r in c.runs
        if r.path == "direct" and r.integrator == integrator and r.refused is None
    }


# ----------------------------------------------------------------------------- all modes


@pytest.mark.parametrize("name", ["frame", "paper"])
def test_all_modes_equals_direct_at_same_dt(name, request):
    # Modal superposition of every finite mode with the same Newmark constants solves the same
    # discrete equations as the direct path (Bathe, Finite Element Procedures, §9.3): the two
    # agree to round-off at the same Δt (measured against that direct run, not the reference).
    c: Comparison = request.getfixturevalue(name)
    full = [r for r in c.runs if r.requested_modes == "all" and r.integration == "newmark"]
    assert len(full) == 1
    run = full[0]
    assert run.modes == (63 if name == "frame" else 145)  # finite modes: tests/test_transient.py
    assert run.vs_direct_same_dt is not None
    assert run.vs_direct_same_dt < 1e-8
    direct = next(
        r for r in c.runs if r.path == "direct" and r.integrator == "newmark" and r.dt_factor == 1
    )
    assert run.max_rel_error == pytest.approx(direct.max_rel_error, rel=1e-6)


def test_vs_direct_same_dt_recomputed(frame_scene):
    # Independent check of the measure: the two simulations made by hand.
    req = frame_scene.analysis.transient
    direct = simulate(frame_scene, "direct", request=req)
    modal_req = dataclasses.replace(
        req, modal=dataclasses.replace(req.modal, count="all", static_correction=False)
    )
    modal = simulate(frame_scene, "modal", request=modal_req)
    overall, per = error_norms(modal, direct)
    assert overall.max_rel < 1e-8
    assert set(per) == set(direct.series)


# ----------------------------------------------------------------------------- truncation


def test_error_falls_with_modes_frozen(frozen):
    # Frozen scene (fixed structure), exact modal integration: no time-step error in the modal
    # equations, so the error against the reference is the truncation error until it meets
    # the reference's own error (~1e-3 here, from the Δt/8-Δt/16 check): monotone in k.
    for sc in (False, True):
        err = _modal(frozen, "exact", sc)
        assert err[5] > err[10] > err[20], (sc, err)
    # Newmark modal integration: the error falls to the direct path's Δt error floor.
    err = _modal(frozen, "newmark", False)
    assert err[5] > err[10] >= err[20] * (1 - 1e-9)


def test_error_falls_with_modes_paper(paper):
    # Moving linkage: at the scene's Δt both paths carry the same ~5e-2 time-step error, which
    # hides the truncation beyond k = 10 against the reference. The truncation error itself is
    # the difference to the direct run at the same Δt (vs_direct_same_dt): monotone in k.
    for sc in (False, True):
        trunc = {
            r.requested_modes: r.vs_direct_same_dt
            for r in paper.runs
            if r.path == "modal" and r.static_correction == sc and r.requested_modes != "all"
        }
        assert trunc[5] > trunc[10] > trunc[20], (sc, trunc)


def test_static_correction_helps(frozen, paper):
    # The static correction adds the quasi-static response of the truncated modes (Craig &
    # Kurdila, Fundamentals of Structural Dynamics, §14.4): smaller error for the same k.
    for integ in ("newmark", "exact"):
        with_sc, without = _modal(frozen, integ, True), _modal(frozen, integ, False)
        for k in (5, 10):
            assert with_sc[k] < without[k], (integ, k)
    trunc = {
        (r.requested_modes, r.static_correction): r.vs_direct_same_dt
        for r in paper.runs
        if r.path == "modal"
    }
    for k in (5, 10, 20):
        assert trunc[(k, True)] < trunc[(k, False)], k


# ----------------------------------------------------------------------------- time step


@pytest.mark.parametrize("integrator", ["newmark", "hht", "generalized-alpha"])
def test_direct_error_order_two_frozen(frozen, integrator):
    # Newmark (average acceleration), HHT and generalized-alpha are second-order accurate
    # (Hughes, The Finite Element Method, §9.3; Chung & Hulbert 1993): halving Δt divides the
    # error by ~4.
    err = _direct(frozen, integrator)
    slope = math.log(err[1.0] / err[0.5]) / math.log(2.0)
    assert 1.7 < slope < 2.4, slope
    assert err[2.0] > err[1.0] > err[0.5]


@pytest.mark.parametrize("integrator", ["newmark", "hht", "generalized-alpha"])
def test_direct_error_order_two_paper(paper, integrator):
    # KED on the moving linkage: the same second order (Hughes, The Finite Element Method,
    # ch. 9: Newmark average acceleration, HHT-alpha and generalized-alpha are all
    # second-order accurate; the matrices vary smoothly in t). The alpha-weighted part of the
    # balance takes each state with its own configuration's K, C, M; with the new
    # configuration's matrices for both it was first order (slope 0.9 to 1.4).
    err = _direct(paper, integrator)
    slope = math.log(err[1.0] / err[0.5]) / math.log(2.0)
    assert 1.7 < slope < 2.4, slope


def test_reference_converged(frozen, paper):
    ref = frozen.reference
    assert ref.dt == pytest.approx(frozen.base_dt / 8)
    assert ref.check_dt == pytest.approx(frozen.base_dt / 16)
    # The Δt/8 reference is far more accurate than the scene's Δt run (order 2: ~64 times).
    finest = min(_direct(frozen, "newmark").values())
    assert ref.convergence_rel < finest / 4
    # Second reference: the exact all-mode modal solution agrees within the reference's error.
    assert ref.exact_modes == 68  # finite modes of the frozen scene (77 massless of 145 DOFs)
    assert ref.exact_vs_reference is not None
    assert ref.exact_vs_reference < 5 * ref.convergence_rel
    assert paper.reference.exact_dt is None  # no exact modal integration on a mechanism
    assert paper.reference.convergence_rel < min(_direct(paper, "newmark").values()) / 4


# ----------------------------------------------------------------------------- grid rules


def test_refused_and_skipped(frame, paper):
    cd = [r for r in frame.runs if r.integrator == "central-difference"]
    assert cd
    assert all(r.refused is not None and "stability limit" in r.refused for r in cd)
    assert all(math.isnan(r.max_rel_error) for r in cd)
    # The moving-mechanism stepper runs the implicit direct integrators (newmark, hht,
    # generalized-alpha: modalink/solvers/time/varying.py) and refuses central difference
    # (modalink/analyses/transient.py::_moving): the default grid's four integrators become
    # three on the moving paper scene, each at both requested dt factors, none refused.
    direct = {(r.integrator, r.dt_factor) for r in paper.runs if r.path == "direct"}
    assert direct == {(i, f) for i in ("newmark", "hht", "generalized-alpha") for f in (1.0, 0.5)}
    for integrator in ("hht", "generalized-alpha"):
        err = _direct(paper, integrator)
        assert set(err) == {1.0, 0.5}, integrator
        assert all(math.isfinite(e) for e in err.values()), (integrator, err)
        assert err[0.5] < err[1.0], (integrator, err)  # a consistent integrator converges
    assert not any(r.integrator == "central-difference" for r in paper.runs)
    assert all(r.integrator == "newmark" for r in paper.runs if r.path == "modal")
    assert not any(r.integration == "exact" for r in paper.runs)
    skipped = [n for n in paper.notes if "skipped" in n]
    assert len(skipped) == 2, paper.notes
    assert "skipped direct integrator central-difference (" in skipped[0]  # only that one
    assert "conditionally stable" in skipped[0]  # and why
    assert "skipped modal integration 'exact' (" in skipped[1]
    assert "fixed structure" in skipped[1]
    assert not any("skipped" in n for n in frame.notes)  # a fixed structure skips nothing
    assert any("crank revolutions" in n for n in paper.notes)
    assert paper.revolutions == pytest.approx(0.1, rel=1e-3)


def test_moving_requested_integrators():
    # A grid asking the moving paper scene for HHT, generalized-alpha and central difference
    # only (no modal runs; 0.02 revolution, reference at Δt/2: bookkeeping, not accuracy):
    # the two implicit integrators run, central difference is skipped with a note.
    grid = CompareGrid(
        integrators=("hht", "generalized-alpha", "central-difference"),
        dt_factors=(1.0,),
        modal_counts=(),
        revolutions=0.02,
        reference_factor=2,
    )
    c = compare(load_scene(PAPER), grid=grid)
    assert [r.integrator for r in c.runs] == ["hht", "generalized-alpha"]
    assert all(r.refused is None and math.isfinite(r.max_rel_error) for r in c.runs)
    assert [n for n in c.notes if "skipped" in n] == [
        n for n in c.notes if n.startswith("moving mechanism: skipped direct integrator")
    ]
    assert sum("central-difference" in n for n in c.notes) == 1


def test_grid_validation():
    with pytest.raises(InputError, match="positive"):
        CompareGrid(dt_factors=(1.0, -0.5))
    with pytest.raises(InputError, match="reference_factor"):
        CompareGrid(reference_factor=0)


def test_error_norms_sampling(frame_scene):
    # A run at 2Δt sampled on a Δt reference: exact samples; a shifted copy gives the shift.
    req = frame_scene.analysis.transient
    fine = simulate(frame_scene, "direct", request=req)
    coarse = simulate(frame_scene, "direct", request=dataclasses.replace(req, dt=2 * req.dt))
    shifted = dataclasses.replace(fine, series={k: v + 1e-3 for k, v in fine.series.items()})
    overall, per = error_norms(shifted, fine)
    assert overall.max_abs == pytest.approx(1e-3)
    assert overall.rms == pytest.approx(1e-3)
    overall, _ = error_norms(coarse, fine)
    assert np.isfinite(overall.max_rel)
    assert overall.max_rel > 0


# ----------------------------------------------------------------------------- outputs


def test_cheapest(frozen, frame):
    for c in (frozen, frame):
        ok = [r for r in c.runs if r.refused is None]
        for level in (*ERROR_LEVELS, 10.0):
            best = c.cheapest(level)
            meeting = [r for r in ok if r.max_rel_error <= level]
            if best is None:
                assert not meeting
            else:
                assert best.max_rel_error <= level
                assert best.seconds == min(r.seconds for r in meeting)
        assert c.cheapest(10.0) is not None
    with pytest.raises(ValueError, match="unknown error measure"):
        frozen.cheapest(0.1, measure="nonsense")


def test_json_interface_keys(frame, paper):
    for c in (frame, paper):
        doc = json.loads(json.dumps(c.to_json(), allow_nan=False))  # strict JSON
        assert {"path", "integrator", "dt"} <= set(doc["reference"])  # docs/cli.md §2.5
        assert doc["reference"]["path"] == "direct"
        assert doc["reference"]["integrator"] == "newmark"
        assert "max_rel_difference" in doc["reference"]["convergence"]
        modal_keys = {"path", "modes", "static_correction", "integration", "dt", "seconds",
                      "max_abs_error", "rms_error", "max_rel_error"}  # fmt: skip
        direct_keys = {"path", "integrator", "dt", "seconds", "max_abs_error", "rms_error",
                       "max_rel_error"}  # fmt: skip
        for run in doc["runs"]:
            assert (modal_keys if run["path"] == "modal" else direct_keys) <= set(run)
            if run["refused"] is None:
                assert set(run["per_dof"]) == set(doc["outputs"])
        assert any(r["path"] == "modal" and r["modes"] == 10 for r in doc["runs"])


def test_write_compare(frame, tmp_path):
    files = write_compare(frame, tmp_path / "out", title="frame")
    assert set(files) == {"csv", "json", "png", "md"}
    for path in files.values():
        assert path.exists()
        assert path.stat().st_size > 0
    assert files["png"].name == "compare_pareto.png"
    assert files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv = files["csv"].read_text().splitlines()
    assert len(csv) == 2 + len(frame.runs)  # comment, header, one row per run
    md = files["md"].read_text()
    for heading in ("Cheapest method", "Reference", "Model assumptions"):
        assert heading in md
    assert json.loads(files["json"].read_text())["reference"]["dt"] == frame.reference.dt
    assert not list((tmp_path / "out").glob(".*.tmp"))  # atomic writes leave no temporaries
