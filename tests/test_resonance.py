"""The resonance map of a sweep: tracked curves against the crank-order lines (issue 12, item 4).

References: closed forms of synthetic curves (a line f = a + bθ meets k·f₀ at θ = (k·f₀ − a)/b;
a parabola's extremum and its two roots; a sinusoid's crossings), which the cubic Hermite
interpolant of the values and slopes reproduces exactly for polynomials up to degree 3 (so only
rounding separates them, except for the sinusoid, whose tolerance is the interpolation bound);
the paper scene's mode 1 near twice the crank frequency is the example of issue 12 (item 4),
checked against an independent eigen-solution at the reported angle.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from modalink import load_scene
from modalink.analyses.modes import modal_analysis
from modalink.analyses.resonance import (
    DEFAULT_RESONANCE_MARGIN,
    MAX_CAMPBELL_ORDERS,
    Resonance,
    campbell,
    crank_frequency_hz,
    resonance_map,
)
from modalink.analyses.sweep import sweep
from modalink.cli.main import main
from modalink.exceptions import InputError, SceneError
from modalink.reports.html import _resonances
from modalink.reports.sweep import _draw_resonance, write_sweep

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
F0 = 7.5  # crank frequency of the synthetic curves, Hz


def _map(angles, f, s, crank_hz=F0, margin=DEFAULT_RESONANCE_MARGIN):
    return resonance_map(
        np.asarray(angles, float),
        np.asarray(f, float).reshape(len(angles), -1),
        np.asarray(s, float).reshape(len(angles), -1),
        crank_hz,
        margin,
    )


# ----------------------------------------------------------------------------- synthetic curves


def test_a_line_crosses_the_orders_at_their_closed_form_angles():
    a, b = 12.3, 0.21  # f = a + bθ: 12.3 .. 31.2 Hz over 0..90°
    angles = np.linspace(0.0, 90.0, 14)  # a grid that no crossing falls on
    r = _map(angles, a + b * angles, np.full(angles.shape, b))
    assert r.max_order == 4  # floor(31.2 / (7.5 · 0.95))
    assert [(x.mode, x.order, x.margin) for x in r.resonances] == [(1, 2, 0.0), (1, 3, 0.0),
                                                                    (1, 4, 0.0)]  # fmt: skip
    for x in r.resonances:
        exact = (x.order * F0 - a) / b
        # the interpolant is the line itself: only rounding (1e-15) separates the root from it
        assert x.angle_deg == pytest.approx(exact, rel=1e-12)
        assert x.frequency_hz == x.order * F0
        assert x.kind == "crossing"


def test_a_line_without_slopes_uses_the_differences():
    a, b = 12.3, 0.21
    angles = np.linspace(0.0, 90.0, 14)
    r = _map(angles, a + b * angles, np.full(angles.shape, np.nan))
    # differences of a line are its slope up to rounding
    assert [x.angle_deg for x in r.resonances] == pytest.approx(
        [(k * F0 - a) / b for k in (2, 3, 4)], rel=1e-12
    )


def test_two_crossings_between_two_positions_are_found_with_the_slopes():
    # a parabola dipping 0.2 Hz below 3·f0 between the positions 40° and 50°: both positions
    # lie above the line, so interpolating the values alone would miss both crossings
    q, c, d = 0.01, 3 * F0, 0.2
    angles = np.arange(0.0, 91.0, 10.0)
    f = c - d + q * (angles - 45.0) ** 2
    s = 2 * q * (angles - 45.0)
    assert f[4] > c
    assert f[5] > c
    r = _map(angles, f, s)
    got = sorted(x.angle_deg for x in r.resonances if x.order == 3)
    half = math.sqrt(d / q)
    # the Hermite cubic of a parabola is the parabola: rounding only
    assert got == pytest.approx([45.0 - half, 45.0 + half], rel=1e-12)


@pytest.mark.parametrize(("side", "order"), [(+1, 4), (-1, 2)])
def test_an_approach_within_the_margin_is_listed_with_its_margin(side, order):
    # a minimum 3 % above 4·f0 (side +1), or a maximum 3 % below 2·f0 (side -1), at 41.3°,
    # between the positions of a 5° grid
    m0, q, at = 0.03, 2e-4, 41.3
    angles = np.arange(0.0, 91.0, 5.0)
    f = order * F0 * (1 + side * m0) + side * q * (angles - at) ** 2
    s = side * 2 * q * (angles - at)
    r = _map(angles, f, s)
    near = [x for x in r.resonances if x.order == order]
    assert len(near) == 1
    x = near[0]
    assert x.kind == "approach"
    # the interpolant is the parabola, its stationary point exact up to rounding
    assert x.angle_deg == pytest.approx(at, rel=1e-10)
    assert x.margin == pytest.approx(m0, rel=1e-10)
    assert x.frequency_hz == pytest.approx(order * F0 * (1 + side * m0), rel=1e-12)
    assert all(y.margin > 0 for y in r.resonances)  # the curve never meets a line
    # the same approach is outside a 2 % margin
    assert not [y for y in _map(angles, f, s, margin=0.02).resonances if y.order == order]


def test_no_risk_outside_the_margin():
    # a minimum 8 % above 4·f0, its range (32.4 .. 32.9 Hz) 13 % below 5·f0
    angles = np.arange(0.0, 91.0, 5.0)
    f = 4 * F0 * 1.08 + 1e-4 * (angles - 41.3) ** 2
    r = _map(angles, f, 2e-4 * (angles - 41.3))
    assert r.resonances == ()
    assert r.max_order == 4


def test_the_ends_of_a_partial_sweep_count_as_approaches():
    # a rising line stopping 2 % below 3·f0 at 90°: closest at the end of the range
    angles = np.arange(0.0, 91.0, 9.0)
    top = 3 * F0 * 0.98
    f = top - 0.05 * (90.0 - angles)
    r = _map(angles, f, np.full(angles.shape, 0.05))
    assert [(x.order, x.angle_deg) for x in r.resonances] == [(3, 90.0)]
    assert r.resonances[0].margin == pytest.approx(0.02, rel=1e-12)  # 1 - top/(3 f0), rounding


def test_a_whole_revolution_closes_the_curve_once():
    # f = 3·f0 + B sin(θ − 355°) meets 3·f0 at 175° and 355°; on a 0..350° grid the crossing
    # at 355° lies in the step from the last angle back to the first
    b, step = 2.0, 10.0
    angles = np.arange(0.0, 351.0, step)
    rad = np.radians(angles - 355.0)
    f = 3 * F0 + b * np.sin(rad)
    s = b * np.cos(rad) * math.pi / 180.0
    r = _map(angles, f, s)
    got = sorted(x.angle_deg for x in r.resonances if x.margin == 0.0)
    # cubic Hermite error ≤ h⁴ max|f''''| / 384 = B (h π/180)⁴ / 384 Hz; divided by the slope
    # B π/180 at the crossing it bounds the angle error: 1.4e-4° for h = 10°
    bound = (step * math.pi / 180.0) ** 4 / 384.0 / (math.pi / 180.0)
    assert got == pytest.approx([175.0, 355.0], abs=bound)
    # the closed grid 0..360 (360 is 0 again) counts a crossing on the first position once
    closed = np.arange(0.0, 361.0, step)
    f = 3 * F0 + b * np.sin(np.radians(closed))
    s = b * np.cos(np.radians(closed)) * math.pi / 180.0
    r = _map(closed, f, s)
    zeros = [x for x in r.resonances if x.margin == 0.0]
    assert len(zeros) == 2
    assert zeros[0].angle_deg == 0.0  # sin(0) = 0: on the position itself
    assert zeros[1].angle_deg == pytest.approx(180.0, abs=bound)


def test_omega_zero_has_no_order_lines():
    angles = np.arange(0.0, 91.0, 9.0)
    r = _map(angles, 20.0 + angles, np.ones(angles.shape), crank_hz=0.0)
    assert r.resonances == ()
    assert r.max_order == 0
    assert r.orders == ()
    assert "omega = 0" in r.note
    assert crank_frequency_hz(0.0) == 0.0
    assert crank_frequency_hz(-100.0) == 100.0 / (2 * math.pi)


def test_sorted_by_margin_and_json_fields():
    angles = np.arange(0.0, 91.0, 5.0)
    f = np.column_stack([12.3 + 0.21 * angles, 4 * F0 * 1.03 + 2e-4 * (angles - 41.3) ** 2])
    s = np.column_stack([np.full(angles.shape, 0.21), 4e-4 * (angles - 41.3)])
    r = _map(angles, f, s)
    margins = [x.margin for x in r.resonances]
    assert margins == sorted(margins)
    assert margins[0] == 0.0
    assert margins[-1] == pytest.approx(0.03, rel=1e-10)
    doc = r.to_json()
    assert set(doc[0]) == {"mode", "order", "angle_deg", "frequency_hz", "margin", "kind"}
    assert doc[-1]["mode"] == 2
    assert doc[-1]["kind"] == "approach"
    json.dumps(doc)  # plain JSON types


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"margin": 1.0}, "margin"),
        ({"margin": -0.1}, "margin"),
        ({"margin": True}, "margin"),
        ({"crank_hz": -1.0}, "crank_hz"),
        ({"crank_hz": math.nan}, "crank_hz"),
        ({"angles": [0.0, 0.0]}, "increasing"),
        ({"slopes": [[0.0]]}, "slopes"),
    ],
)
def test_bad_arguments_are_refused(kwargs, match):
    args = {"angles": [0.0, 5.0], "f": [[20.0], [21.0]], "slopes": [[0.2], [0.2]],
            "crank_hz": F0, "margin": 0.05}  # fmt: skip
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        resonance_map(args["angles"], args["f"], args["slopes"], args["crank_hz"], args["margin"])


def test_order_lines_are_drawn_dashed_and_labelled():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    angles = np.arange(0.0, 91.0, 7.0)
    r = _map(angles, 12.3 + 0.21 * angles, np.full(angles.shape, 0.21))
    fig, ax = plt.subplots()
    try:
        ax.plot(angles, 12.3 + 0.21 * angles)
        ax.set_ylim(0.0, 35.0)
        _draw_resonance(ax, r)
        dashed = [ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == "--"]
        assert dashed == pytest.approx([F0 * k for k in r.orders])  # 1x..4x inside 0..35 Hz
        assert {t.get_text() for t in ax.texts} == {"1×", "2×", "3×", "4×"}
    finally:
        plt.close(fig)


# ----------------------------------------------------------------------------- the paper scene


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def paper_sweep(paper):
    """The scene's own sweep: every 3° of the revolution, 10 modes."""
    return sweep(paper)


def test_paper_mode_1_crosses_twice_the_crank_frequency(paper, paper_sweep):
    # issue 12 (item 4): the paper scene's mode 1 lies near 2x the crank frequency; the scene
    # drives the crank at omega = 100 rad/s (f0 = 15.92 Hz) and mode 1 runs from 23.9 to
    # 37.4 Hz over the revolution (modalink sweep examples/paper_linkage.toml --json), so it
    # crosses 2·f0 = 31.83 Hz twice
    r = paper_sweep.resonance
    assert r is not None
    f0 = 100.0 / (2 * math.pi)
    assert r.crank_hz == pytest.approx(f0, rel=1e-15)
    ones = [x for x in r.resonances if x.mode == 1 and x.order == 2]
    assert len(ones) == 2
    assert all(x.margin == 0.0 for x in ones)
    assert [x.angle_deg for x in ones] == pytest.approx([177.9, 354.3], abs=0.1)
    assert r.resonances[0].margin == 0.0  # crossings lead the list
    assert not [x for x in r.resonances if x.mode == 1 and x.order != 2]
    for x in ones:
        # an independent eigen-solution at the reported angle: mode 1 is 2·f0 there up to the
        # interpolation error of the 3° grid (measured 1.3e-8 and 3.9e-9 relative; linear
        # interpolation between the positions gives 8.7e-6 and 3.7e-5)
        at = modal_analysis(paper, count=1, theta=math.radians(x.angle_deg))
        assert at.modes.frequencies_hz[0] == pytest.approx(2 * f0, rel=2e-6)
        k = int(np.searchsorted(paper_sweep.angles_deg, x.angle_deg))
        below, above = sorted(paper_sweep.frequencies_hz[[k - 1, k % 120], 0])
        assert below < 2 * f0 < above  # the positions either side bracket the line


def test_paper_outputs_carry_the_resonances(tmp_path, paper_sweep):
    files = write_sweep(paper_sweep, tmp_path / "out", title="paper")
    doc = json.loads(files["json"].read_text())
    r = paper_sweep.resonance
    assert r is not None
    assert doc["crank_hz"] == r.crank_hz
    assert doc["resonance_margin"] == DEFAULT_RESONANCE_MARGIN
    assert doc["resonances"] == r.to_json()
    assert doc["resonances"][0].keys() >= {"mode", "order", "angle_deg", "frequency_hz", "margin"}
    lines = files["resonances"].read_text().splitlines()
    assert lines[0].startswith("# Euler-Bernoulli")  # the model assumptions
    assert lines[1].startswith("# crank frequency 15.9154943")
    rows = list(csv.DictReader(lines[2:]))
    assert len(rows) == len(r.resonances)
    for row, x in zip(rows, r.resonances, strict=True):
        assert (int(row["mode"]), int(row["order"]), row["kind"]) == (x.mode, x.order, x.kind)
        assert float(row["angle_deg"]) == pytest.approx(x.angle_deg, rel=1e-9)  # 10 digits
        assert float(row["margin"]) == pytest.approx(x.margin, rel=1e-5, abs=0)  # 6 digits
    png = files["png"].read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    md = files["markdown"].read_text()
    assert "## Resonance risks" in md
    assert "| 1 | 2× | crossing | 177.9 |" in md
    assert "resonances (crank 15.92 Hz" in paper_sweep.to_text()
    page = _resonances(paper_sweep, {f"sweep_{k}": p for k, p in files.items()})
    assert "<h3>Resonance risks</h3>" in page
    assert "<td>2×</td><td>crossing</td><td>177.9</td>" in page
    assert "resonances.csv" in page  # more than the ten shown


# ----------------------------------------------------------------------------- scenes and CLI


def _scene_with(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    text = PAPER.read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new, 1)
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_scene_margin_is_used(tmp_path):
    path = _scene_with(tmp_path, ("count = 10\n\n[analysis.transient]",
                       "count = 3\nresonance_margin = 0\n\n[analysis.transient]"))  # fmt: skip
    scene = load_scene(path)
    assert scene.analysis.sweep is not None
    assert scene.analysis.sweep.resonance_margin == 0.0
    r = sweep(scene, start_deg=170.0, stop_deg=185.0, step_deg=5.0).resonance
    assert r is not None
    assert r.margin == 0.0
    assert r.resonances
    assert all(x.margin == 0.0 for x in r.resonances)  # margin 0: crossings only


@pytest.mark.parametrize("value", ["1.0", "-0.01", '"5 %"'])
def test_bad_scene_margin_is_one_line_exit_2(tmp_path, capsys, value):
    key = f"count = 10\nresonance_margin = {value}\n\n[analysis.transient]"
    path = _scene_with(tmp_path, ("count = 10\n\n[analysis.transient]", key))
    with pytest.raises(SceneError, match="resonance_margin"):
        load_scene(path)
    assert main(["sweep", str(path), "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert "resonance_margin" in err
    assert str(path) in err
    assert len(err.splitlines()) == 1


def test_cli_sweep_of_a_standing_crank(tmp_path, capsys):
    path = _scene_with(tmp_path, ("omega = 100.0 ", "omega = 0.0 "),
                       ("revolutions = 5", "duration = 0.01"))  # fmt: skip
    code = main(["sweep", str(path), "--start-deg", "0", "--stop-deg", "30", "--step-deg", "15",
                 "--count", "3", "--json"])  # fmt: skip
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["resonances"] == []
    assert doc["crank_hz"] == 0.0
    assert "omega = 0" in doc["resonance_note"]


def test_an_accelerating_crank_says_which_speed_it_uses(tmp_path):
    path = _scene_with(tmp_path, ("epsilon = 0.0", "epsilon = 50.0"))
    r = sweep(load_scene(path), start_deg=0.0, stop_deg=24.0, step_deg=12.0, count=2).resonance
    assert r is not None
    assert r.crank_hz == 100.0 / (2 * math.pi)  # the initial omega of the drive
    assert "epsilon = 50" in r.note


# ----------------------------------------------------------------------------- Campbell diagram


def test_campbell_speeds_are_the_band_over_the_order():
    # one curve between 20 and 30 Hz over the revolution: order k meets it for
    # 60·20/k <= n <= 60·30/k rpm (closed form), within 5 % for 60·20/(1.05 k) .. 60·30/(0.95 k)
    f = np.array([[20.0], [30.0], [25.0]])
    c = campbell(f, (500.0, 1000.0), margin=0.05)
    assert c.bands_hz == ((20.0, 30.0),)
    assert c.max_order == math.floor(60 * 30 / (500 * 0.95))  # 3: the line at 500 rpm
    by_order = {x.order: x for x in c.critical}
    assert sorted(by_order) == [2, 3]  # 1x stays below 20/1.05 Hz up to 1000 rpm
    assert by_order[2].rpm == pytest.approx((600.0, 900.0), rel=1e-15)
    assert by_order[3].rpm == pytest.approx((500.0, 600.0), rel=1e-15)  # clipped at 500
    assert by_order[2].rpm_margin == pytest.approx((1200 / 2.1, 1800 / 1.9), rel=1e-15)
    assert c.to_json()["critical"][0] == {"mode": 1, "order": 2, "rpm": [600.0, 900.0],
                                          "rpm_margin": list(by_order[2].rpm_margin)}  # fmt: skip
    # only within the margin: the line 1x reaches 20/1.05 Hz at 1142.9 rpm
    near = campbell(f, (1000.0, 1150.0), margin=0.05).critical
    assert [(x.order, x.rpm) for x in near] == [(1, None)]


def test_campbell_caps_the_orders_at_low_speeds():
    c = campbell(np.array([[200.0], [300.0]]), (1.0, 10.0), margin=0.0)
    assert c.max_order == MAX_CAMPBELL_ORDERS
    assert "only 1.." in c.note


@pytest.mark.parametrize("speeds", [(0.0, 10.0), (10.0, 10.0), (20.0, 10.0), (1.0,), "fast"])
def test_campbell_refuses_bad_speeds(speeds):
    with pytest.raises(InputError, match="speeds_rpm"):
        campbell(np.array([[20.0]]), speeds)


def test_scene_speed_range_gives_the_campbell_outputs(tmp_path):
    path = _scene_with(tmp_path, ("count = 10\n\n[analysis.transient]",
                       "count = 3\nspeeds_rpm = [600, 1200]\n\n[analysis.transient]"))  # fmt: skip
    scene = load_scene(path)
    result = sweep(scene, start_deg=0.0, stop_deg=348.0, step_deg=12.0)
    assert result.resonance is not None
    c = result.resonance.campbell
    assert c is not None
    assert c.speeds_rpm == (600.0, 1200.0)
    lo, hi = c.bands_hz[0]
    assert (lo, hi) == (result.frequencies_hz[:, 0].min(), result.frequencies_hz[:, 0].max())
    files = write_sweep(result, tmp_path / "out")
    assert files["campbell"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads(files["json"].read_text())
    assert doc["campbell"]["speeds_rpm"] == [600.0, 1200.0]
    # mode 1 (about 24 .. 37 Hz) meets 2x between 60·lo/2 and 60·hi/2 rpm
    two = [x for x in doc["campbell"]["critical"] if x["mode"] == 1 and x["order"] == 2]
    assert two[0]["rpm"] == pytest.approx([max(600.0, 30 * lo), min(1200.0, 30 * hi)])
    assert "## Campbell diagram" in files["markdown"].read_text()


@pytest.mark.parametrize("value", ["[0, 100]", "[100]", "[200, 100]", '"fast"', "[1, true]"])
def test_bad_speed_range_is_a_scene_error(tmp_path, value):
    key = f"count = 10\nspeeds_rpm = {value}\n\n[analysis.transient]"
    path = _scene_with(tmp_path, ("count = 10\n\n[analysis.transient]", key))
    with pytest.raises(SceneError, match="speeds_rpm"):
        load_scene(path)


def test_resonance_is_frozen():
    x = Resonance(1, 2, 3.0, 4.0, 0.0)
    with pytest.raises(AttributeError):
        x.margin = 1.0  # type: ignore[misc]
