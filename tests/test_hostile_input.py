"""Hostile input and faults (issue 13 item 5): one clear line and an exit status, never a hang.

Each test is one member of a class of bad input: crank angles far away or non-finite, requests
too large to start, unusable output paths, signals during a run, numbers the solvers cannot
represent, and wrong types at the Python API. The CLI is run in-process through ``main`` except
where a real process is needed (signals, file descriptor 1).
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from modalink import run
from modalink.analyses.modes import modal_analysis
from modalink.analyses.run import RunResult
from modalink.analyses.summary import summarize
from modalink.analyses.sweep import sweep
from modalink.analyses.transient import simulate
from modalink.assembly import load_scene, parse_scene
from modalink.cli.main import main
from modalink.exceptions import (
    InputError,
    KinematicsError,
    LimitError,
    NumericalError,
    SceneError,
)
from modalink.kinematics import MechanismSolver, NearSingularWarning, SolverOptions, kinematics
from modalink.reports.html import write_report
from modalink.solvers.eigen import solve_modes

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
FRAME = ROOT / "tests" / "scenes" / "frame.toml"
KIN = ROOT / "tests" / "scenes" / "kinematics"
FOURBAR = KIN / "fourbar.toml"  # Grashof crank-rocker: the crank turns fully
ROCKER = KIN / "triple_rocker.toml"  # toggle positions at +-92.29 deg: the crank cannot turn

TRANSIENT = """
[analysis.transient]
dt = 0.001
duration = 0.01
outputs = [ { node = 4, dofs = ["ux", "ry"] } ]
"""

# Scaled coordinates converge to 1e-13 (SolverOptions.tolerance); two continuations to the same
# position differ by a few of those times the mechanism size (0.4 m for the four-bar).
POSITION_ATOL = 1e-10


def frame_text(*edits: tuple[str, str], extra: str = "") -> str:
    """The frame scene with regex substitutions applied and ``extra`` appended."""
    text = FRAME.read_text()
    for pattern, repl in edits:
        text, n = re.subn(pattern, repl, text, flags=re.MULTILINE)
        assert n >= 1, pattern
    return text + extra


def scene_file(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# --------------------------------------------------------------------------- crank angle


@pytest.mark.parametrize("theta", [math.nan, math.inf, -math.inf])
def test_kinematics_refuses_non_finite_angle(theta):
    scene = load_scene(FOURBAR)
    with pytest.raises(InputError, match=re.escape(f"got {theta!r}")):
        kinematics(scene, theta)


def test_scene_at_refuses_non_finite_angle():
    with pytest.raises(InputError, match="nan"):
        load_scene(FOURBAR).at(math.nan)


def test_whole_turns_give_the_same_state():
    # Reference: the continuation along the whole path in sub-turn steps (a sweep, never
    # reduced), against the reduced solve of the same angle five turns on.
    scene = load_scene(FOURBAR)
    solver = MechanismSolver(scene)
    target = scene.mechanism.drive.theta0 + 0.7 + 5 * 2 * math.pi
    path = np.linspace(scene.mechanism.drive.theta0, target, 60)  # steps of 0.55 rad < 2 pi
    walked = list(solver.sweep(path))[-1]
    reduced = solver.solve(target)
    assert reduced.theta == target
    np.testing.assert_allclose(reduced.positions, walked.positions, rtol=0, atol=POSITION_ATOL)
    np.testing.assert_allclose(reduced.velocities, walked.velocities, rtol=1e-9, atol=1e-9)


def test_huge_angle_is_reduced_not_walked():
    # Reference: the crank (nodes 1-3) is one rigid body turning about the ground joint's axis
    # +y at node 1, so node 3 is its theta0 position rotated by theta - theta0 about y.
    scene = load_scene(FOURBAR)
    theta = 1e300
    state = kinematics(scene, theta)
    dth = theta - scene.mechanism.drive.theta0
    c, s = math.cos(dth), math.sin(dth)
    x0, _, z0 = scene.nodes[3]
    expected = np.array([c * x0 + s * z0, 0.0, -s * x0 + c * z0])
    row = list(state.node_ids).index(3)
    np.testing.assert_allclose(state.positions[row], expected, rtol=0, atol=POSITION_ATOL)


@pytest.mark.parametrize("turns", [3, 1e6])
def test_crank_that_cannot_turn_stops_with_kinematics_error(turns):
    scene = load_scene(ROCKER)
    with pytest.raises(KinematicsError, match=str(scene.file)):
        kinematics(scene, turns * 2 * math.pi)


def test_continuation_steps_are_bounded():
    solver = MechanismSolver(load_scene(FOURBAR), SolverOptions(max_steps=3))
    with pytest.raises(KinematicsError, match="more than 3 steps"):
        solver.solve(solver.drive.theta0 + 3.0)


def test_cli_kinematics_far_angle(capsys):
    code, out, _ = cli(capsys, "kinematics", str(PAPER), "--angle-deg", "1e6", "--json")
    assert code == 0
    assert json.loads(out)["angle_deg"] == pytest.approx(1e6, rel=1e-12)


def test_cli_modes_at_1e300_deg(capsys):
    code, out, _ = cli(
        capsys, "modes", str(PAPER), "--angle-deg", "1e300", "--count", "2", "--json"
    )
    assert code == 0
    assert all(np.isfinite(json.loads(out)["frequencies_hz"]))


# --------------------------------------------------------------------------- huge requests


def test_subdivide_huge_refused(capsys, tmp_path):
    path = scene_file(tmp_path, frame_text((r"^subdivide = 4$", "subdivide = 1000000000")))
    code, _, err = cli(capsys, "check", str(path))
    line = one_line(err)
    assert code == 2
    for part in (str(path), "elements[0].subdivide", "1e+09 elements", "MODALINK_MAX_ELEMENTS"):
        assert part in line


def test_tiny_dt_refused(capsys, tmp_path):
    text = frame_text(extra=TRANSIENT.replace("dt = 0.001", "dt = 1e-7").replace("0.01", "1.0"))
    code, _, err = cli(capsys, "simulate", str(scene_file(tmp_path, text)))
    line = one_line(err)
    assert code == 2
    assert "analysis.transient.dt" in line
    assert "1e+07 time steps" in line
    assert "MODALINK_MAX_STEPS" in line


def test_fine_sweep_refused(capsys):
    code, _, err = cli(capsys, "sweep", str(PAPER), "--step-deg", "0.01")
    line = one_line(err)
    assert code == 2
    assert "step_deg" in line
    assert "3.57e+04 crank positions" in line
    assert "MODALINK_MAX_POSITIONS" in line


def test_dense_solver_on_12000_dofs_refused_before_allocating():
    n = 12_000  # 4 n^2 x 8 B = 4.3 GiB > the default 4 GiB
    eye = sp.identity(n, format="csr")
    with pytest.raises(LimitError, match=r"12000 DOFs .* 4\.29 GiB") as info:
        solve_modes(eye, eye, 3, solver="dense")
    assert info.value.variable == "MODALINK_MAX_MEMORY_GB"


def test_dense_limit_names_scene_key_and_can_be_raised(capsys, monkeypatch):
    monkeypatch.setenv("MODALINK_MAX_MEMORY_GB", "1e-6")  # 1074 B: below the 63-DOF frame's
    code, _, err = cli(capsys, "modes", str(FRAME), "--solver", "dense")
    assert code == 2
    assert f"{FRAME}: solver:" in one_line(err)
    monkeypatch.setenv("MODALINK_MAX_MEMORY_GB", "1")
    assert cli(capsys, "modes", str(FRAME), "--solver", "dense")[0] == 0


def test_dev_zero_as_scene_refused(capsys):
    code, _, err = cli(capsys, "check", "/dev/zero")
    line = one_line(err)
    assert code == 2
    assert "/dev/zero: <file>:" in line
    assert "MODALINK_MAX_SCENE_MB" in line


def test_scene_size_limit_is_the_documented_variable(capsys, monkeypatch):
    monkeypatch.setenv("MODALINK_MAX_SCENE_MB", "0.0001")  # 105 B; the frame has ~900
    code, _, err = cli(capsys, "check", str(FRAME))
    assert code == 2
    assert "larger than" in one_line(err)


def test_bad_limit_variable_named(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("MODALINK_MAX_STEPS", "many")
    code, _, err = cli(capsys, "simulate", str(scene_file(tmp_path, frame_text(extra=TRANSIENT))))
    assert code == 2
    assert one_line(err) == (
        "modalink: error: environment: MODALINK_MAX_STEPS: expected a number > 0, got 'many'"
    )


def test_huge_mode_count_names_key(capsys):
    code, _, err = cli(capsys, "modes", str(FRAME), "--count", "100000")
    line = one_line(err)
    assert code == 2
    assert f"{FRAME}: count: count = 100000 exceeds the 63 finite modes" in line


def test_sweep_bounds_name_file_and_key():
    with pytest.raises(SceneError, match="stop_deg: 5.0 is below start_deg 10.0") as info:
        sweep(load_scene(FOURBAR), start_deg=10.0, stop_deg=5.0)
    assert info.value.file == str(FOURBAR)


@pytest.mark.parametrize("count", [100, 10**15])
def test_huge_sweep_count_names_file_and_key(count):
    # the four-bar has fewer than 100 DOFs; 10**15 would ask for petabytes of result arrays
    with pytest.raises(SceneError, match=f"count = {count} exceeds the") as info:
        sweep(load_scene(FOURBAR), stop_deg=3.0, count=count)
    assert (info.value.file, info.value.key) == (str(FOURBAR), "count")


def test_dense_limit_inside_an_analysis_names_the_scene(monkeypatch):
    # the modal damping of the direct path solves every mode densely (analyses/transient.py)
    monkeypatch.setenv("MODALINK_MAX_MEMORY_GB", "1e-5")  # 10.7 kB < 4 x 63^2 x 8 B = 127 kB
    text = frame_text((r"^rayleigh = .*$", "modal = { xi = 0.02 }"), extra=TRANSIENT)
    with pytest.raises(LimitError, match="the dense solver on 63 DOFs") as info:
        simulate(parse_scene(text, file="f.toml"), "direct")
    assert (info.value.file, info.value.key) == ("f.toml", "analysis.transient")


def test_transient_modal_count_names_key(tmp_path):
    text = frame_text(extra=TRANSIENT + "modal = { count = 100000 }\n")
    with pytest.raises(SceneError, match="modes asked, the model has 63 finite modes") as info:
        simulate(parse_scene(text, file="f.toml"), "modal")
    assert (info.value.file, info.value.key) == ("f.toml", "analysis.transient.modal.count")


def test_huge_outputs_refused(monkeypatch):
    monkeypatch.setenv("MODALINK_MAX_MEMORY_GB", "1e-7")  # 107 B < 11 steps x 3 columns x 8 B
    with pytest.raises(LimitError, match="analysis.transient.outputs: 11 steps x 2 series"):
        simulate(parse_scene(frame_text(extra=TRANSIENT), file="f.toml"))


# --------------------------------------------------------------------------- output paths


def _no_computation(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("the scene was loaded before the output path was checked")

    monkeypatch.setattr("modalink.assembly.load_scene", fail)


@pytest.mark.parametrize("command", ["simulate", "sweep", "compare", "run"])
@pytest.mark.parametrize("kind", ["file", "symlink", "unwritable", "empty"])
def test_bad_output_refused_before_computing(capsys, monkeypatch, tmp_path, command, kind):
    target = tmp_path / "file.txt"
    target.write_text("keep")
    if kind == "symlink":
        (tmp_path / "link").symlink_to(target)
        out = str(tmp_path / "link")
    elif kind == "unwritable":
        out = "/proc/modalink-test/out"  # procfs: not even root can create folders there
    elif kind == "empty":
        out = ""
    else:
        out = str(target)
    _no_computation(monkeypatch)
    code, out_text, err = cli(capsys, command, str(PAPER), "-o", out)
    assert code == 2
    assert one_line(err).startswith("modalink: error: -o/--output:")
    assert out_text == ""
    assert target.read_text() == "keep"


def test_run_refuses_a_foreign_folder(capsys, monkeypatch, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    _no_computation(monkeypatch)
    code, _, err = cli(capsys, "run", str(PAPER), "-o", str(tmp_path))
    assert code == 2
    assert "holds no report.html" in one_line(err)
    assert (tmp_path / "notes.txt").read_text() == "mine"


# --------------------------------------------------------------------------- report as a unit


def _frame_run(tmp_path: Path) -> tuple[object, RunResult]:
    scene = parse_scene(frame_text(extra=TRANSIENT), file="frame+transient.toml")
    result = RunResult(
        scene=scene,
        summary=summarize(scene),
        modes=None,
        sweep=None,
        transients=(simulate(scene, "direct"),),
        comparison=None,
        stability=None,
    )
    return scene, result


def test_report_folder_replaced_whole(tmp_path):
    scene, result = _frame_run(tmp_path)
    out = tmp_path / "report"
    out.mkdir()
    (out / "report.html").write_text("old report")
    (out / "sweep.csv").write_text("old sweep of another scene")
    files = write_report(result, out).files
    assert files["report"] == out / "report.html"
    assert all(p.is_file() and p.parent == out for p in files.values())
    assert not (out / "sweep.csv").exists()  # nothing of the old run is mixed in
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_interrupted_report_leaves_old_folder(tmp_path, monkeypatch):
    scene, result = _frame_run(tmp_path)
    out = tmp_path / "report"
    out.mkdir()
    (out / "report.html").write_text("old report")

    def interrupt(path, text):
        raise KeyboardInterrupt  # after the simulation files, before report.html

    monkeypatch.setattr("modalink.reports.html.write_text", interrupt)
    with pytest.raises(KeyboardInterrupt):
        write_report(result, out)
    assert sorted(p.name for p in out.iterdir()) == ["report.html"]
    assert (out / "report.html").read_text() == "old report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # no staging, no .tmp


# --------------------------------------------------------------------------- signals


@pytest.mark.parametrize(("signum", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_run_is_one_line(tmp_path, signum, status):
    out = tmp_path / "report"
    driver = (
        "import sys\n"
        "from modalink.cli.main import main\n"
        "sys.stderr.write('ready\\n'); sys.stderr.flush()\n"
        f"sys.exit(main(['run', {str(PAPER)!r}, '-o', {str(out)!r}]))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MODALINK_DEBUG"}
    proc = subprocess.Popen(
        [sys.executable, "-c", driver],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stderr is not None
    assert proc.stderr.readline() == "ready\n"  # imports done: main is about to start
    time.sleep(1.0)  # inside the run (the paper scene's run takes over 30 s)
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == status
    assert one_line(stderr) == f"modalink: interrupted ({signal.Signals(signum).name})"
    assert stdout == ""
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no staging folder, no .tmp file


def test_keyboard_interrupt_anywhere_is_one_line(capsys, monkeypatch):
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("modalink.analyses.summary.summarize", interrupt)
    code, out, err = cli(capsys, "check", str(FRAME), "--json")
    assert code == 130
    assert one_line(err) == "modalink: interrupted (SIGINT)"
    assert json.loads(out)["exit"] == 130


# --------------------------------------------------------------------------- exit codes, channels


def test_omega_zero_without_duration(capsys, tmp_path):
    text = PAPER.read_text().replace("omega = 100.0", "omega = 0.0")
    text = text.replace("revolutions = 5\n", "")
    code, _, err = cli(capsys, "check", str(scene_file(tmp_path, text)))
    assert code == 2
    assert "analysis.transient.duration: is required when" in one_line(err)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        ((r"^E = .*$", "E = 1e300"), "materials.steel.E"),
        ((r"^rho = .*$", "rho = 1e300"), "materials.steel.rho"),
        ((r"^width = .*$", "width = 1e-200"), "sections.bar"),  # A underflows to 0.0
        ((r"^rayleigh = .*$", "rayleigh = { alpha = 0.0, beta = 1e300 }"), "damping.rayleigh"),
    ],
)
def test_unrepresentable_numbers_name_file_and_key(capsys, tmp_path, edit, key):
    path = scene_file(tmp_path, frame_text(edit, extra=TRANSIENT))
    code, out, err = cli(capsys, "simulate", str(path), "--json")
    assert code == 2
    assert f"{path}: {key}:" in one_line(err)
    doc = json.loads(out)  # exactly one JSON document, nothing else on stdout
    assert doc == {"error": doc["error"], "file": str(path), "key": key, "exit": 2}


def test_negative_seed_is_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["modes", str(FRAME), "--seed", "-1", "--json"])
    assert info.value.code == 2
    cap = capsys.readouterr()
    assert one_line(cap.err) == (
        "modalink modes: error: argument --seed: expected an integer >= 0, got '-1' "
        "(see modalink modes --help)"
    )
    assert json.loads(cap.out)["exit"] == 2


@pytest.mark.parametrize(
    ("command", "option"),
    [
        ("compare", "--dt-factors"),
        ("compare", "--duration"),
        ("compare", "--revolutions"),
        ("sweep", "--step-deg"),
        ("modes", "--tolerance"),
    ],
)
def test_non_positive_option_is_refused_by_name(capsys, command, option):
    with pytest.raises(SystemExit) as info:
        main([command, str(PAPER), option, "-1"])
    assert info.value.code == 2
    assert f"argument {option}: expected a number > 0, got '-1'" in one_line(
        capsys.readouterr().err
    )


def test_scene_without_supports_names_file(capsys, tmp_path):
    text = re.sub(r"\[\[supports\]\]\nnode = \d+\nfixed = [^\n]+\n", "", FRAME.read_text())
    path = scene_file(tmp_path, text)
    code, out, err = cli(capsys, "modes", str(path), "--json")
    assert code == 3
    assert one_line(err).startswith(f"modalink: numerical failure: {path}: the stiffness matrix")
    assert json.loads(out)["exit"] == 3


def test_warnings_one_line_numpy_floating_dropped(capsys, monkeypatch):
    real = summarize

    def noisy(scene):
        with np.errstate(over="warn"):
            np.float64(1e308) * 10.0  # RuntimeWarning: overflow encountered
        warnings.warn(NearSingularWarning("nearly singular position"), stacklevel=1)
        return real(scene)

    monkeypatch.setattr("modalink.analyses.summary.summarize", noisy)
    code, _, err = cli(capsys, "check", str(FRAME))
    assert code == 0
    assert one_line(err) == "modalink: warning: nearly singular position"


def test_library_stdout_goes_to_stderr():
    # A LAPACK argument error writes to file descriptor 1 from Fortran; here os.write stands in.
    code = (
        "import os, sys\n"
        "import modalink.analyses.summary as s\n"
        "real = s.summarize\n"
        "def noisy(scene):\n"
        "    os.write(1, b' ** On entry to DLASCL parameter number 4 had an illegal value\\n')\n"
        "    return real(scene)\n"
        "s.summarize = noisy\n"
        "from modalink.cli.main import main\n"
        f"sys.exit(main(['check', {str(FRAME)!r}, '--json']))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["dofs"] == 63  # stdout is exactly the JSON document
    assert "On entry to DLASCL" in proc.stderr


# --------------------------------------------------------------------------- API types


def test_load_scene_wrong_type():
    with pytest.raises(InputError, match="got 123 \\(int\\)"):
        load_scene(123)  # type: ignore[arg-type]


def test_load_scene_folder():
    with pytest.raises(SceneError, match="is a folder"):
        load_scene(ROOT)


def test_simulate_path_instead_of_scene():
    with pytest.raises(InputError, match="'file.toml' \\(str\\).*load_scene"):
        simulate("file.toml")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "quoted"),
    [({"step_deg": "3"}, "'3'"), ({"count": 2.5}, "2.5"), ({"solver": "lapack"}, "'lapack'")],
)
def test_sweep_wrong_types(kwargs, quoted):
    with pytest.raises(InputError, match=re.escape(quoted)):
        sweep(load_scene(FOURBAR), **kwargs)


def test_modal_analysis_wrong_types():
    scene = load_scene(FRAME)
    with pytest.raises(InputError, match="count: expected an integer, got '3'"):
        modal_analysis(scene, count="3")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="seed: must be >= 0, got -1"):
        modal_analysis(scene, seed=-1)
    with pytest.raises(InputError, match="theta: expected a finite number, got nan"):
        modal_analysis(load_scene(FOURBAR), theta=math.nan)


def test_simulate_bogus_initial():
    scene = parse_scene(frame_text(extra=TRANSIENT))
    with pytest.raises(InputError, match="initial: expected one of 'rest', 'static', got 'bogus'"):
        simulate(scene, "direct", initial="bogus")  # type: ignore[arg-type]


def test_run_wrong_types(tmp_path):
    with pytest.raises(InputError, match="run: scene: expected a Scene"):
        run(str(FRAME), tmp_path)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="out_dir: expected a folder path, got ''"):
        run(load_scene(FRAME), "")


def test_kinematics_wrong_types():
    with pytest.raises(InputError, match="expected a Scene"):
        kinematics("fourbar.toml", 0.0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="theta: expected a number, got '1'"):
        kinematics(load_scene(FOURBAR), "1")  # type: ignore[arg-type]


def test_complex_stiffness_refused():
    K = sp.diags([2.0 + 1e-3j, 3.0, 4.0]).tocsr()
    M = sp.identity(3, format="csr")
    with pytest.raises(InputError, match="K must be a real matrix.*complex128"):
        solve_modes(K, M, 2, solver="dense")


def test_numerical_errors_stay_numerical():
    # the wrapper that names the scene in input errors must not turn failures into input errors
    text = re.sub(r"\[\[supports\]\]\nnode = \d+\nfixed = [^\n]+\n", "", FRAME.read_text())
    with pytest.raises(NumericalError):
        modal_analysis(parse_scene(text))
