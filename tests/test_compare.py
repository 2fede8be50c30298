"""``modalink compare``: every path against a certified reference over the scene's whole span."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import modalink.analyses.compare as compare_module
from modalink import load_scene, parse_scene
from modalink.analyses.compare import (
    ERROR_LEVELS,
    REDUCED_RUNS,
    CompareGrid,
    CompareRun,
    Comparison,
    compare,
    error_norms,
    richardson,
)
from modalink.analyses.transient import simulate
from modalink.exceptions import InputError
from modalink.reports.compare import compare_markdown, write_compare
from modalink.scene.types import ReducedOptions
from modalink.vocabulary import frozen as frozen_array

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
    # direct, refused central difference, the conservative reference, JSON, files).
    return compare(frame_scene)


@pytest.fixture(scope="module")
def frozen() -> Comparison:
    # The paper's linkage frozen at theta = 0 (a fixed structure) under a slow harmonic load:
    # smooth response, so the Richardson reference converges and the error orders are clean.
    return compare(load_scene(FROZEN))


@pytest.fixture(scope="module")
def paper() -> Comparison:
    # The moving linkage over 0.1 crank revolution (12 steps of 3 degrees) with the direct runs
    # at Δt and 2Δt: short, to keep the default suite fast (the whole 5 revolutions: the slow
    # test below).
    grid = CompareGrid(revolutions=0.1, dt_factors=(1.0, 2.0))
    return compare(load_scene(PAPER), grid=grid)


def _ramp_scene(duration: float):
    # The frozen linkage without gravity, loaded by a ramp f = t from rest: the modal
    # superposition of every mode with exact integration is exact for a load linear in time
    # (docs/theory.md §5.1), the closed-form solution of the semi-discrete equations.
    text = FROZEN.read_text().replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]")
    text = text.replace(
        "time = { harmonic = { frequency_hz = 5.0, phase_deg = 0.0 } }", 'time = "ramp"'
    )
    text = text.replace("duration = 0.2", f"duration = {duration}")
    assert 'time = "ramp"' in text
    assert f"duration = {duration}" in text
    return parse_scene(text, file=str(FROZEN))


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


# ----------------------------------------------------------------------------- reference


def test_richardson_removes_the_second_order_term(frame_scene):
    # Two synthetic runs U_h = u + a h^2 and U_{h/2} = u + a h^2/4 (a per time point): the
    # extrapolation U_{h/2} + (U_{h/2} - U_h)/3 returns u exactly, at the coarse run's times.
    req = frame_scene.analysis.transient
    coarse = simulate(frame_scene, "direct", request=req)
    fine = simulate(frame_scene, "direct", request=dataclasses.replace(req, dt=req.dt / 2))
    t_c, t_f = coarse.time, fine.time
    h = coarse.dt
    truth = {k: np.sin(40.0 * t_c) for k in coarse.series}
    a_c, a_f = np.cos(7.0 * t_c), np.cos(7.0 * t_f)
    c = dataclasses.replace(
        coarse, series={k: frozen_array(v + a_c * h**2) for k, v in truth.items()}
    )
    f = dataclasses.replace(
        fine, series={k: frozen_array(np.sin(40.0 * t_f) + a_f * h**2 / 4) for k in truth}
    )
    r = richardson(c, f)
    np.testing.assert_array_equal(r.time, t_c)
    for k, v in truth.items():
        np.testing.assert_allclose(r.series[k], v, rtol=0, atol=1e-15)  # round-off of h^2 ~ 2e-7
    with pytest.raises(InputError, match="half the coarse"):
        richardson(c, c)


@pytest.mark.parametrize("divisor", [8, 16])
def test_reference_estimate_is_honest(divisor):
    # Closed form: the exact all-mode modal solution of the ramp-loaded frozen linkage (exact
    # for a load linear in time). The Richardson reference's true error (its distance to the
    # exact solution) is below its own estimate, and the estimate is not pessimistic:
    # measured 4.352e-5 estimated / 4.346e-5 true (Δt/8) and 2.738e-6 / 2.723e-6 (Δt/16): the
    # two extrapolations differ by 15 times the finer one's error (fourth order). The ratio
    # 2 below leaves room for the asymptotic assumption, not for rounding (1e-13 of the peak).
    c = compare(
        _ramp_scene(0.05),
        grid=CompareGrid(
            modal_counts=(), integrators=("newmark",), dt_factors=(1.0,), certify=1e-9,
            max_reference_divisor=divisor,
        ),
    )  # fmt: skip
    ref = c.reference
    assert ref.estimate_method == "richardson"
    assert ref.dt == pytest.approx(c.base_dt / (divisor // 2))
    assert ref.check_dt == pytest.approx(c.base_dt / divisor)
    assert abs(ref.observed_order - 2.0) < 0.05  # second order: Hughes, The FEM, §9.1
    assert ref.extrapolation_ratio is not None
    assert 14.0 < ref.extrapolation_ratio < 17.0  # 2^4 for a fourth-order extrapolation
    true_error = ref.exact_vs_reference
    assert true_error is not None
    assert true_error < ref.error_estimate < 2.0 * true_error
    # the finer run alone is far less accurate: the extrapolation is worth it
    assert ref.convergence_rel > 10 * ref.error_estimate


def test_reference_stops_when_certified():
    # certify = 1e-3 is met by the first extrapolation (Δt/2 and Δt/4; ~7e-4 on this scene):
    # no Δt/8 run is made; certify = 1e-9 is not met before the divisor limit, and says so.
    scene = _ramp_scene(0.05)
    lean = dict(modal_counts=(), integrators=("newmark",), dt_factors=(1.0,))
    c = compare(scene, grid=CompareGrid(certify=1e-3, **lean))
    assert len(c.reference.run_dts) == 3
    assert c.reference.error_estimate <= 1e-3
    assert not any("above the level" in n for n in c.notes)
    c = compare(scene, grid=CompareGrid(certify=1e-9, max_reference_divisor=4, **lean))
    assert len(c.reference.run_dts) == 3
    assert any("above the level 1e-09" in n for n in c.notes)


def test_conservative_reference_when_order_is_off(frame):
    # The frame's step load is not resolved by any of the steps (observed order far from 2):
    # the reference is the finest run and its estimate the distance to the next coarser run,
    # still above the true error (exact all-mode solution, exact for a constant load), and no
    # level of the table is certified.
    ref = frame.reference
    assert ref.estimate_method == "conservative"
    assert abs(ref.observed_order - 2.0) > 0.5
    assert ref.dt == pytest.approx(frame.base_dt / 8)
    assert ref.exact_vs_reference is not None
    assert ref.exact_vs_reference < ref.error_estimate
    assert any("observed order" in n for n in frame.notes)
    assert not any(frame.certified(lvl) for lvl in ERROR_LEVELS)
    assert all(frame.cheapest(lvl) is None for lvl in ERROR_LEVELS)
    assert frame.to_json()["reference"]["method"] == "finest-run"


def test_reference_converged(frozen, paper):
    for c in (frozen, paper):
        ref = c.reference
        assert ref.estimate_method == "richardson"
        # the reference is far more accurate than the scene's Δt run
        assert ref.error_estimate < _direct(c, "newmark")[1.0] / 100
    # Second reference (fixed structure): the exact all-mode modal solution, whose own error is
    # the linear interpolation of the 5 Hz load between steps, (2π 5 Δt)^2/8 ~ 1e-5: it agrees
    # with the reference within a few times that.
    ref = frozen.reference
    assert ref.exact_modes == 68  # finite modes of the frozen scene (77 massless of 145 DOFs)
    assert ref.exact_vs_reference is not None
    assert ref.exact_vs_reference < 1e-4
    assert paper.reference.exact_dt is None  # no exact modal integration on a mechanism


# ----------------------------------------------------------------------------- two causes


@pytest.mark.parametrize("name", ["frame", "paper"])
def test_all_modes_reduction_error_is_round_off(name, request):
    # Modal superposition of every finite mode with the same Newmark constants solves the same
    # discrete equations as the direct path (Bathe, Finite Element Procedures, §9.3): its
    # reduction error (against the direct run at the same Δt) is round-off, and its time-step
    # error is that direct run's.
    c: Comparison = request.getfixturevalue(name)
    full = [r for r in c.runs if r.requested_modes == "all" and r.integration == "newmark"]
    assert len(full) == 1
    run = full[0]
    assert run.modes == (63 if name == "frame" else 145)  # finite modes: tests/test_transient.py
    assert run.reduction_error is not None
    assert run.reduction_error < 1e-8  # measured 2e-9 (paper, 5 revolutions)
    direct = next(
        r for r in c.runs if r.path == "direct" and r.integrator == "newmark" and r.dt_factor == 1
    )
    assert run.time_step_error == direct.max_rel_error
    if c.reference.estimate_method == "richardson":
        assert run.max_rel_error == pytest.approx(direct.max_rel_error, rel=1e-6)


def test_reduction_error_recomputed(frame_scene):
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


def test_reduction_error_falls_with_modes(frozen, paper):
    # Frozen scene, exact modal integration: no time-step error in the modal equations, so the
    # error against the reference is the truncation error: monotone in k.
    for sc in (False, True):
        err = _modal(frozen, "exact", sc)
        assert err[5] > err[10] > err[20], (sc, err)
    # Moving linkage: at the scene's Δt the time-step error (~5e-2) hides the truncation
    # beyond k = 10 in the total error; the reduction error separates it: monotone in k.
    for sc in (False, True):
        trunc = {
            r.requested_modes: r.reduction_error
            for r in paper.runs
            if r.path == "modal" and r.static_correction == sc and r.requested_modes != "all"
        }
        assert trunc[5] > trunc[10] > trunc[20], (sc, trunc)
        assert all(
            r.time_step_error == _direct(paper, "newmark")[1.0]
            for r in paper.runs
            if r.path == "modal"
        )


def test_static_correction_helps(frozen, paper):
    # The static correction adds the quasi-static response of the truncated modes (Craig &
    # Kurdila, Fundamentals of Structural Dynamics, §14.4): smaller error for the same k.
    for integ in ("newmark", "exact"):
        with_sc, without = _modal(frozen, integ, True), _modal(frozen, integ, False)
        for k in (5, 10):
            assert with_sc[k] < without[k], (integ, k)
    trunc = {
        (r.requested_modes, r.static_correction): r.reduction_error
        for r in paper.runs
        if r.path == "modal"
    }
    for k in (5, 10, 20):
        assert trunc[(k, True)] < trunc[(k, False)], k


# ----------------------------------------------------------------------------- time step


@pytest.mark.parametrize("integrator", ["newmark", "hht", "generalized-alpha"])
def test_direct_error_order_two_frozen(frozen, integrator):
    # Newmark (average acceleration), HHT and generalized-alpha are second-order accurate
    # (Hughes, The Finite Element Method, §9.3; Chung & Hulbert 1993): doubling Δt multiplies
    # the error by ~4.
    err = _direct(frozen, integrator)
    slope = math.log(err[2.0] / err[1.0]) / math.log(2.0)
    assert 1.7 < slope < 2.4, slope
    assert err[4.0] > err[2.0] > err[1.0]


def test_direct_newmark_includes_the_reference_runs(frozen):
    # The Newmark runs the reference made (Δt/2 .. Δt/8) are runs of the grid: their errors
    # keep the second order down to the reference's pair (Richardson estimates there).
    err = _direct(frozen, "newmark")
    assert set(err) == {4.0, 2.0, 1.0, 0.5, 0.25, 0.125}
    for coarse, fine in ((1.0, 0.5), (0.5, 0.25), (0.25, 0.125)):
        slope = math.log(err[coarse] / err[fine]) / math.log(2.0)
        assert 1.8 < slope < 2.2, (coarse, slope)
    in_ref = {r.dt_factor for r in frozen.runs if r.in_reference}
    assert in_ref == {0.25, 0.125}


@pytest.mark.parametrize("integrator", ["newmark", "hht", "generalized-alpha"])
def test_direct_error_order_two_paper(paper, integrator):
    # KED on the moving linkage: the same second order (Hughes, The Finite Element Method,
    # ch. 9; the matrices vary smoothly in t). The alpha-weighted part of the balance takes each
    # state with its own configuration's K, C, M; with the new configuration's matrices for
    # both it was first order (slope 0.9 to 1.4).
    err = _direct(paper, integrator)
    slope = math.log(err[2.0] / err[1.0]) / math.log(2.0)
    assert 1.7 < slope < 2.4, slope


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
    asked = {(i, f) for i in ("newmark", "hht", "generalized-alpha") for f in (1.0, 2.0)}
    assert asked <= direct
    assert direct - asked <= {("newmark", f) for f in (0.5, 0.25, 0.125)}  # the reference's
    assert not any(r.integrator == "central-difference" for r in paper.runs)
    assert all(r.integrator == "newmark" for r in paper.runs if r.path == "modal")
    assert not any(r.integration == "exact" for r in paper.runs)
    skipped = [n for n in paper.notes if "skipped" in n]
    assert len(skipped) == 2, paper.notes
    assert "skipped direct integrator central-difference (" in skipped[0]  # only that one
    assert "conditionally stable" in skipped[0]  # and why
    assert "skipped modal integration 'exact' (" in skipped[1]
    assert "fixed structure" in skipped[1]
    # a fixed structure skips only the default grid's reduced runs (a mechanism's path), and
    # says so
    frame_skipped = [n for n in frame.notes if "skipped" in n]
    assert len(frame_skipped) == 1
    assert "fixed structure: skipped the reduced runs" in frame_skipped[0]
    assert paper.revolutions == pytest.approx(0.1, rel=1e-3)


def test_whole_span_by_default():
    # No shortening: the default grid compares the scene's own span (5 revolutions on the
    # paper scene, 0.2 s on the frozen one); checked on the plan, without running it.
    scene = load_scene(PAPER)
    span = compare_module._span(scene, scene.analysis.transient, CompareGrid())
    assert span.revolutions == 5
    assert span.duration is None
    assert CompareGrid().revolutions is None
    assert CompareGrid().duration is None


def test_moving_requested_integrators():
    # A grid asking the moving paper scene for HHT, generalized-alpha and central difference
    # only (no modal runs; 0.02 revolution, reference to Δt/4: bookkeeping, not accuracy): the
    # two implicit integrators run, central difference is skipped with a note.
    grid = CompareGrid(
        integrators=("hht", "generalized-alpha", "central-difference"),
        dt_factors=(1.0,),
        modal_counts=(),
        revolutions=0.02,
        max_reference_divisor=4,
    )
    c = compare(load_scene(PAPER), grid=grid)
    # (the reference's own Newmark runs are listed too)
    assert [r.integrator for r in c.runs if r.integrator != "newmark"] == [
        "hht", "generalized-alpha"
    ]  # fmt: skip
    assert {r.dt_factor for r in c.runs if r.integrator == "newmark"} == {1.0, 0.5, 0.25}
    assert all(r.refused is None and math.isfinite(r.max_rel_error) for r in c.runs)
    assert sum("central-difference" in n for n in c.notes) == 1


def test_reduced_skipped_on_a_fixed_structure(frame_scene):
    grid = CompareGrid(
        reduced=REDUCED_RUNS[:1], modal_counts=(), integrators=("newmark",), dt_factors=(1.0,),
        max_reference_divisor=4,
    )  # fmt: skip
    c = compare(frame_scene, grid=grid)
    assert not any(r.path == "reduced" for r in c.runs)
    assert any("skipped the reduced runs" in n for n in c.notes)


def test_grid_validation():
    with pytest.raises(InputError, match="positive"):
        CompareGrid(dt_factors=(1.0, -0.5))
    with pytest.raises(InputError, match="positive"):
        CompareGrid(reduced_dt_factors=(0.0,))
    with pytest.raises(InputError, match="max_reference_divisor"):
        CompareGrid(max_reference_divisor=6)
    with pytest.raises(InputError, match="max_reference_divisor"):
        CompareGrid(max_reference_divisor=2)
    with pytest.raises(InputError, match="certify"):
        CompareGrid(certify=0.0)


def test_error_norms_common_times(frame_scene):
    # A shifted copy gives the shift; a run at 2Δt against Δt and a run at Δt/2 against Δt are
    # both taken at the coarser grid's times (exact samples, no interpolation).
    req = frame_scene.analysis.transient
    fine = simulate(frame_scene, "direct", request=req)
    coarse = simulate(frame_scene, "direct", request=dataclasses.replace(req, dt=2 * req.dt))
    shifted = dataclasses.replace(fine, series={k: v + 1e-3 for k, v in fine.series.items()})
    overall, _ = error_norms(shifted, fine)
    assert overall.max_abs == pytest.approx(1e-3)
    assert overall.rms == pytest.approx(1e-3)
    a, _ = error_norms(coarse, fine)
    b, _ = error_norms(fine, coarse)
    i, j, t = compare_module._common(fine, coarse)
    assert j is not None
    assert len(t) == len(coarse.time)
    np.testing.assert_allclose(fine.time[i], coarse.time[j], rtol=0, atol=1e-15)
    # the same points and the same differences, relative to a different peak
    assert a.max_abs == pytest.approx(b.max_abs, rel=1e-12)


# ----------------------------------------------------------------------------- levels


def _run(label: float, seconds: float, error: float, **kw: object) -> CompareRun:
    return CompareRun(
        path="direct", integrator="newmark", dt=1e-3 * label, dt_factor=label, seconds=seconds,
        max_abs_error=error, rms_error=error, max_rel_error=error, **kw,  # type: ignore[arg-type]
    )  # fmt: skip


def test_certified_levels(frozen):
    # Hand-made runs against a reference whose estimate is 2e-4: a run meets a level when its
    # error plus 2e-4 is at most the level; 1e-4 and 1e-6 are not certified at all.
    ref = dataclasses.replace(frozen.reference, error_estimate=2e-4)
    runs = (
        _run(1.0, 1.0, 5e-2),
        _run(0.5, 2.0, 9.9e-3),
        _run(0.25, 3.0, 9.5e-4),
        _run(0.125, 4.0, 5e-5),
        _run(0.0625, 0.5, math.nan, refused="above the stability limit"),
    )
    c = dataclasses.replace(frozen, reference=ref, runs=runs)
    assert [c.certified(lvl) for lvl in ERROR_LEVELS] == [True, True, True, False, False]
    labels = {
        lvl: (None if (r := c.cheapest(lvl)) is None else r.dt_factor) for lvl in ERROR_LEVELS
    }
    # 1e-2: 9.9e-3 + 2e-4 > 1e-2, so the 3-second run; 1e-3: 9.5e-4 + 2e-4 > 1e-3, so 4 s
    assert labels == {1e-1: 1.0, 1e-2: 0.25, 1e-3: 0.125, 1e-4: None, 1e-6: None}
    doc = json.loads(json.dumps(c.to_json(), allow_nan=False))
    rows = {row["level"]: row for row in doc["levels"]}
    assert rows[1e-4] == {"level": 1e-4, "certified": False, "run": None}
    assert rows[1e-3]["certified"]
    assert rows[1e-3]["seconds"] == 4.0
    assert doc["cheapest"]["0.001"] == "direct newmark dt×0.125"
    assert "not certified" in c.to_text()
    with pytest.raises(ValueError, match="unknown error measure"):
        c.cheapest(0.1, measure="nonsense")


def test_cheapest_respects_the_estimate(frozen, frame):
    for c in (frozen, frame):
        est = c.reference.error_estimate
        for level in (*ERROR_LEVELS, 10.0):
            best = c.cheapest(level)
            meeting = [r for r in c.runs if r.refused is None and r.max_rel_error + est <= level]
            if best is None:
                assert not meeting
            else:
                assert best.seconds == min(r.seconds for r in meeting)
    assert frozen.cheapest(10.0) is not None


def test_break_even():
    # offline 2 s, online 0.5 s against a direct run of 4.5 s over 5 revolutions: 0.8 s saved
    # per revolution, repaid after 2.5 revolutions; online slower than direct: never.
    assert compare_module._break_even(2.0, 0.5, 4.5, 5.0) == pytest.approx(2.5)
    assert compare_module._break_even(2.0, 5.0, 4.5, 5.0) == math.inf
    assert compare_module._break_even(2.0, 0.5, 4.5, None) is None


# ----------------------------------------------------------------------------- reduced runs


def test_reduced_runs_fields(monkeypatch):
    # The reduced path is built elsewhere; here a stand-in returns the direct run at the same
    # Δt plus a perturbation of 1e-3 of each output's peak, with a basis, online seconds and
    # an indicator, so that the grid's bookkeeping can be checked against known values.
    real = compare_module.simulate

    def fake(scene, path, request=None):
        if path != "reduced":
            return real(scene, path, request=request)
        res = real(scene, "direct", request=request)
        opts = request.reduced
        size = opts.size if opts.method == "cycle-basis" else 7
        series = {k: frozen_array(v + 1e-3 * np.abs(v).max()) for k, v in res.series.items()}
        basis = {"method": opts.method, "size": size, "offline_seconds": 0.25}
        return dataclasses.replace(
            res, path="reduced", series=series, basis=basis, online_seconds=0.01,
            error_indicator=2e-3, warnings=("indicator above tolerance",),
        )  # fmt: skip

    monkeypatch.setattr(compare_module, "simulate", fake)
    grid = CompareGrid(
        revolutions=0.05, modal_counts=(), integrators=("newmark",), dt_factors=(1.0,),
        reduced=(ReducedOptions(size=12), ReducedOptions(method="craig-bampton",
                 interior_modes=4)), reduced_dt_factors=(1.0, 0.03125), max_reference_divisor=4,
    )  # fmt: skip
    c = compare(load_scene(PAPER), grid=grid)
    red = [r for r in c.runs if r.path == "reduced"]
    assert [(r.method, r.size, r.dt_factor) for r in red] == [
        ("cycle-basis", 12, 1.0), ("cycle-basis", 12, 0.03125),
        ("craig-bampton", 7, 1.0), ("craig-bampton", 7, 0.03125),
    ]  # fmt: skip
    direct = {r.dt_factor: r for r in c.runs if r.path == "direct"}
    for r in red:
        assert r.seconds == pytest.approx(0.26)  # offline + online
        assert r.error_indicator == 2e-3
        if r.dt_factor == 1.0:
            # the perturbation is 1e-3 of the direct run's own peak: the reduction error
            assert r.reduction_error == pytest.approx(1e-3, rel=1e-9)
            assert r.time_step_error == direct[1.0].max_rel_error
            d = direct[1.0].seconds
            assert r.break_even_revolutions == pytest.approx(
                0.25 / ((d - 0.01) / c.revolutions) if d > 0.01 else math.inf
            )
        else:  # no direct run at Δt/32: neither part, and a note says why
            assert r.reduction_error is None
            assert r.time_step_error is None
    assert any("no reduction error" in n for n in c.notes)
    doc = json.loads(json.dumps(c.to_json(), allow_nan=False))
    for run in (d for d in doc["runs"] if d["path"] == "reduced"):
        assert {"method", "size", "offline_seconds", "online_seconds", "seconds",
                "error_indicator", "reduction_error", "time_step_error",
                "break_even_revolutions", "max_rel_error"} <= set(run)  # fmt: skip
        assert run["seconds"] == pytest.approx(run["offline_seconds"] + run["online_seconds"])
        assert run["warnings"] == ["indicator above tolerance"]
    assert "reduced cycle-basis r=12 dt×1" in c.to_text()
    assert "craig-bampton k=4 r=7" in c.to_text()


def test_reduced_path_not_built_is_refused():
    # Until the reduced path exists, asking for it gives refused runs, not a failed comparison.
    grid = CompareGrid(
        revolutions=0.02, modal_counts=(), integrators=("newmark",), dt_factors=(1.0,),
        reduced=REDUCED_RUNS[:1], reduced_dt_factors=(1.0,), max_reference_divisor=4,
    )  # fmt: skip
    c = compare(load_scene(PAPER), grid=grid)
    red = [r for r in c.runs if r.path == "reduced"]
    assert len(red) == 1
    if red[0].refused is not None:  # before the reduced path is merged
        assert math.isnan(red[0].max_rel_error)
        assert red[0].method == "cycle-basis"
        assert red[0].size == 10
    else:
        assert math.isfinite(red[0].max_rel_error)


# ----------------------------------------------------------------------------- outputs


def test_json_interface_keys(frame, paper):
    for c in (frame, paper):
        doc = json.loads(json.dumps(c.to_json(), allow_nan=False))  # strict JSON
        ref = doc["reference"]
        assert {"path", "integrator", "dt", "error_estimate"} <= set(ref)  # INTERFACE §2.5
        assert ref["path"] == "direct"
        assert ref["integrator"] == "newmark"
        assert ref["error_estimate"] == c.reference.error_estimate
        assert len(ref["runs"]) >= 3
        assert "max_rel_difference" in ref["convergence"]
        modal_keys = {"path", "modes", "static_correction", "integration", "dt", "seconds",
                      "max_abs_error", "rms_error", "max_rel_error", "reduction_error",
                      "time_step_error"}  # fmt: skip
        direct_keys = {"path", "integrator", "dt", "seconds", "max_abs_error", "rms_error",
                       "max_rel_error", "time_step_error"}  # fmt: skip
        reduced_keys = {"path", "integrator", "method", "size", "offline_seconds",
                        "online_seconds", "error_indicator", "dt", "seconds", "max_rel_error",
                        "reduction_error", "time_step_error"}  # fmt: skip
        keys = {"modal": modal_keys, "direct": direct_keys, "reduced": reduced_keys}
        for run in doc["runs"]:
            assert keys[run["path"]] <= set(run)
            if run["refused"] is None:
                assert set(run["per_dof"]) == set(doc["outputs"])
        assert any(r["path"] == "modal" and r["modes"] == 10 for r in doc["runs"])
        assert [row["level"] for row in doc["levels"]] == list(ERROR_LEVELS)


def test_write_compare(frame, frozen, tmp_path):
    for c in (frame, frozen):
        out = tmp_path / c.title[:5]
        files = write_compare(c, out, title="t")
        assert set(files) == {"csv", "json", "png", "md"}
        for path in files.values():
            assert path.exists()
            assert path.stat().st_size > 0
        assert files["png"].name == "compare_pareto.png"
        assert files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        csv = files["csv"].read_text().splitlines()
        assert len(csv) == 2 + len(c.runs)  # comment, header, one row per run
        md = files["md"].read_text()
        for heading in ("Cheapest method", "Reference", "Estimated error of the reference"):
            assert heading in md
        doc = json.loads(files["json"].read_text())
        assert doc["reference"]["error_estimate"] == c.reference.error_estimate
        assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries


@pytest.mark.slow
def test_paper_whole_span_certifies_1e4():
    # The paper scene over its 5 revolutions: the Richardson reference of Δt/4 and Δt/8
    # certifies 1e-4 (measured estimate 9.68e-5; true error 9.5e-5 against the extrapolation
    # of Δt/8 and Δt/16, whose own error is 16 times smaller), the runs are second order.
    grid = CompareGrid(modal_counts=(20, "all"), static_correction=(True,),
                       integrators=("newmark",))  # fmt: skip
    c = compare(load_scene(PAPER), grid=grid)
    assert c.revolutions == pytest.approx(5.0, rel=1e-3)
    ref = c.reference
    assert ref.estimate_method == "richardson"
    assert ref.check_dt == pytest.approx(c.base_dt / 8)
    assert ref.error_estimate < 1e-4
    assert c.certified(1e-4)
    assert abs(ref.observed_order - 2.0) < 0.1
    full = next(r for r in c.runs if r.requested_modes == "all")
    assert full.reduction_error is not None
    assert full.reduction_error < 1e-8


def test_force_errors(monkeypatch):
    # issue 15 item 4: the drive torque and peak stresses of every run against the reference.
    # A stand-in adds forces that are known functions of the displacements: torque = 100 u
    # (u = output 15.ux) and one element's peak stress 1e9 max|u|. The torque's error is then
    # exactly the displacement error of 15.ux relative to its peak, and with every mode the
    # reduction errors of both are round-off, as the displacements' are.
    real = compare_module.simulate

    def fake(scene, path, request=None):
        res = real(scene, path, request=request)
        u = np.asarray(res.series["15.ux"])
        return dataclasses.replace(
            res, drive_torque=frozen_array(100.0 * u), peak_stress_pa={7: 1e9 * np.abs(u).max()}
        )

    monkeypatch.setattr(compare_module, "simulate", fake)
    grid = CompareGrid(
        revolutions=0.05, modal_counts=(5, "all"), static_correction=(False,),
        integrators=("newmark",), dt_factors=(1.0,), max_reference_divisor=4,
    )  # fmt: skip
    c = compare(load_scene(PAPER), grid=grid)
    ref = c.reference
    assert ref.torque_error_estimate is not None
    assert ref.stress_error_estimate is not None
    for r in c.runs:
        assert r.torque_error == pytest.approx(r.per_dof["15.ux"].max_rel, rel=1e-9)
        assert r.peak_stress_error is not None
    full = next(r for r in c.runs if r.requested_modes == "all")
    five = next(r for r in c.runs if r.requested_modes == 5)
    assert full.torque_reduction_error < 1e-8
    assert full.peak_stress_reduction_error < 1e-8
    assert five.torque_reduction_error > 1e-3
    doc = json.loads(json.dumps(c.to_json(), allow_nan=False))
    assert "torque_error_estimate" in doc["reference"]
    assert all("torque_error" in r for r in doc["runs"])
    assert "## Forces: drive torque and peak stress" in compare_markdown(c)


def test_cli_certify_and_divisor(capsys, tmp_path):
    # modalink compare --certify / --reference-divisor reach the grid; bad values are refused
    # by name with exit status 2 (docs/cli.md §2).
    from modalink.cli.main import main

    scene = tmp_path / "ramp.toml"
    text = FROZEN.read_text().replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]")
    scene.write_text(text.replace("duration = 0.2", "duration = 0.05"))
    args = ["compare", str(scene), "--json", "--modes", "5", "--dt-factors", "1"]
    assert main([*args, "--certify", "1e-3", "--reference-divisor", "4"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reference"]["dt_divisor"] == 2  # runs at Δt, Δt/2, Δt/4: the pair Δt/2, Δt/4
    assert len(doc["reference"]["runs"]) == 3
    for bad in (["--certify", "1"], ["--reference-divisor", "6"]):
        with pytest.raises(SystemExit) as info:
            main([*args, *bad])
        assert info.value.code == 2
        assert f"argument {bad[0]}" in capsys.readouterr().err
