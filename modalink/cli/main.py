"""The ``modalink`` command line (INTERFACE §2): parses arguments, calls the library, prints.

Bad input gives a one-line error naming file, key and value on stderr and exit status 2; a
numerical failure (no convergence, singular system) a clear message and exit status 3.
Set ``MODALINK_DEBUG=1`` to see the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from modalink.exceptions import InputError, ModalinkError, NumericalError
from modalink.reports.files import json_default
from modalink.vocabulary import DEFAULT_SOLVER, PATHS, SOLVERS

__all__ = ["main"]

EXIT_INPUT = 2
EXIT_NUMERICAL = 3


@dataclass(frozen=True)
class Outcome:
    """What a command produced: a JSON document and its human summary."""

    document: dict[str, Any]
    text: str


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def _cmd_check(args: argparse.Namespace) -> Outcome:
    from modalink.analyses.summary import summarize
    from modalink.assembly import load_scene

    summary = summarize(load_scene(args.scene))
    return Outcome(summary.to_json(), summary.to_text())


def _cmd_modes(args: argparse.Namespace) -> Outcome:
    from modalink.analyses.modes import modal_analysis
    from modalink.assembly import load_scene

    scene = load_scene(args.scene)
    result = modal_analysis(
        scene,
        count=args.count,
        solver=args.solver,
        theta=None if args.angle_deg is None else math.radians(args.angle_deg),
        tolerance=args.tolerance,
        seed=args.seed,
    )
    return Outcome(result.to_json(include_shapes=args.shapes), result.to_text())


def _progress(label: str) -> Callable[[int, int], None] | None:
    """A one-line progress bar on stderr when it is a terminal, else ``None``."""
    if not sys.stderr.isatty():
        return None

    def show(done: int, total: int) -> None:
        width = 30
        filled = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _cmd_kinematics(args: argparse.Namespace) -> Outcome:
    from modalink.assembly import load_scene
    from modalink.kinematics import kinematics

    scene = load_scene(args.scene)
    if scene.mechanism is None:
        raise InputError(f"{args.scene}: kinematics needs a [mechanism]")
    theta = scene.mechanism.drive.theta0 if args.angle_deg is None else math.radians(args.angle_deg)
    state = kinematics(scene, theta)
    doc = state.to_json()
    lines = [
        f"rigid-body kinematics at crank angle {math.degrees(theta):g} deg "
        f"(omega {state.omega:g} rad/s, epsilon {state.epsilon:g} rad/s^2; "
        f"Jacobian condition {state.condition:.3g})",
        f"  {'node':>4}  {'position (m)':>36}  {'|v| (m/s)':>10}  {'|a| (m/s^2)':>12}",
    ]
    for k, nid in enumerate(state.node_ids):
        x = state.positions[k]
        lines.append(
            f"  {nid:>4}  [{x[0]:>10.6f} {x[1]:>10.6f} {x[2]:>10.6f}]  "
            f"{float((state.velocities[k] ** 2).sum() ** 0.5):>10.5g}  "
            f"{float((state.accelerations[k] ** 2).sum() ** 0.5):>12.5g}"
        )
    return Outcome(doc, "\n".join(lines))


def _cmd_simulate(args: argparse.Namespace) -> Outcome:
    from modalink.analyses.transient import simulate
    from modalink.assembly import load_scene
    from modalink.reports.transient import write_simulation

    scene = load_scene(args.scene)
    result = simulate(scene, path=args.path, initial=args.initial)
    text = result.to_text()
    if args.output is not None:
        omega = scene.mechanism.drive.omega if scene.mechanism is not None else None
        files = write_simulation(result, args.output, title=scene.title, omega=omega)
        text += "\n  wrote " + ", ".join(str(p) for p in files.values())
    return Outcome(result.to_json(), text)


def _cmd_sweep(args: argparse.Namespace) -> Outcome:
    from modalink.analyses.sweep import sweep
    from modalink.assembly import load_scene
    from modalink.reports.sweep import write_sweep

    scene = load_scene(args.scene)
    result = sweep(
        scene,
        start_deg=args.start_deg,
        stop_deg=args.stop_deg,
        step_deg=args.step_deg,
        count=args.count,
        solver=args.solver,
        warm_start=not args.cold,
        seed=args.seed,
        progress=_progress("sweep"),
    )
    text = result.to_text()
    if args.output is not None:
        files = write_sweep(result, args.output, title=scene.title)
        text += "\n  wrote " + ", ".join(str(p) for p in files.values())
    return Outcome(result.to_json(), text)


def _cmd_run(args: argparse.Namespace) -> Outcome:
    from modalink.analyses.run import run_analyses
    from modalink.assembly import load_scene
    from modalink.reports import write_report

    scene = load_scene(args.scene)
    say = None
    if sys.stderr.isatty():

        def say(stage: str) -> None:
            sys.stderr.write(f"modalink run: {stage}\n")
            sys.stderr.flush()

    result = run_analyses(scene, progress=say)
    if say is not None:
        say("report")
    result = write_report(result, args.output)
    lines = [f"{scene.file}: {', '.join(f'{k} {v:.1f} s' for k, v in result.seconds.items())}"]
    if result.modes is not None:
        f = ", ".join(f"{x:.3f}" for x in result.modes.modes.frequencies_hz)
        lines.append(f"  frequencies at theta0 (Hz): {f}")
    lines.append(f"  report: {result.files['report']}")
    return Outcome(result.to_json(), "\n".join(lines))


def _mode_count(text: str) -> int | str:
    if text == "all":
        return "all"
    return _positive_int(text)


def _cmd_compare(args: argparse.Namespace) -> Outcome:
    import dataclasses

    from modalink.analyses.compare import CompareGrid, compare
    from modalink.assembly import load_scene
    from modalink.reports.compare import write_compare

    scene = load_scene(args.scene)
    changes: dict[str, Any] = {}
    if args.duration is not None:
        changes["duration"] = args.duration
    if args.revolutions is not None:
        changes["revolutions"] = args.revolutions
    if args.modes is not None:
        changes["modal_counts"] = tuple(args.modes)
    if args.dt_factors is not None:
        changes["dt_factors"] = tuple(args.dt_factors)
    grid = dataclasses.replace(CompareGrid(), **changes)
    result = compare(scene, grid=grid, progress=_progress("compare"))
    text = result.to_text()
    if args.output is not None:
        files = write_compare(result, args.output, title=scene.title)
        text += "\n  wrote " + ", ".join(str(p) for p in files.values())
    return Outcome(result.to_json(), text)


def _parser() -> argparse.ArgumentParser:
    from modalink import __version__

    parser = argparse.ArgumentParser(
        prog="modalink",
        description="Elastic dynamics of linkage mechanisms: frequencies, modes and transients.",
    )
    parser.add_argument("--version", action="version", version=f"modalink {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_text: str, run: Callable[[argparse.Namespace], Outcome]) -> Any:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("scene", help="scene file (TOML, INTERFACE §1)")
        p.add_argument("--json", action="store_true", help="print one JSON document instead")
        p.set_defaults(run=run)
        return p

    command("check", "parse and validate a scene; summarize its model", _cmd_check)
    p = command("modes", "natural frequencies and mode shapes, with their certificate", _cmd_modes)
    p.add_argument("--count", type=_positive_int, default=None, help="number of modes")
    p.add_argument(
        "--solver",
        choices=SOLVERS,
        default=None,
        help="eigen-solver backend (default: the scene's, else subspace)",
    )
    p.add_argument("--tolerance", type=_finite_float, default=None, help="relative tolerance")
    p.add_argument("--angle-deg", type=_finite_float, default=None, help="crank angle (deg)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random start vectors")
    p.add_argument("--shapes", action="store_true", help="include mode shapes in the JSON")

    p = command("kinematics", "rigid-body positions, velocities, accelerations", _cmd_kinematics)
    p.add_argument("--angle-deg", type=_finite_float, default=None, help="crank angle (deg)")

    p = command("simulate", "transient response by the direct or modal path", _cmd_simulate)
    p.add_argument("--path", choices=PATHS, default=None, help="solution path")
    p.add_argument(
        "--initial", choices=("rest", "static"), default=None,
        help="initial state (default: rest for a structure, static for a mechanism)",
    )  # fmt: skip
    p.add_argument("-o", "--output", default=None, help="folder for CSV, NPZ, JSON, PNG")

    p = command("sweep", "natural frequencies per crank position (tracked by MAC)", _cmd_sweep)
    p.add_argument("--start-deg", type=_finite_float, default=None, help="first crank angle")
    p.add_argument("--stop-deg", type=_finite_float, default=None, help="last crank angle")
    p.add_argument("--step-deg", type=_finite_float, default=None, help="angle step")
    p.add_argument("--count", type=_positive_int, default=None, help="number of tracked modes")
    p.add_argument("--solver", choices=SOLVERS, default=DEFAULT_SOLVER)
    p.add_argument("--cold", action="store_true", help="no warm start from the previous angle")
    p.add_argument("--seed", type=int, default=0, help="seed of the random start vectors")
    p.add_argument("-o", "--output", default=None, help="folder for CSV, JSON, PNG, markdown")
    p = command("compare", "modal vs direct path: error norms against run time", _cmd_compare)
    p.add_argument(
        "--duration", type=_finite_float, default=None,
        help="time span compared in s (default: the scene's; a mechanism: --revolutions)",
    )  # fmt: skip
    p.add_argument(
        "--revolutions", type=_finite_float, default=None,
        help="crank revolutions compared on a mechanism (default 0.25)",
    )  # fmt: skip
    p.add_argument(
        "--modes", type=_mode_count, nargs="+", default=None, metavar="K",
        help="mode counts of the modal runs, e.g. 5 10 20 all (default)",
    )  # fmt: skip
    p.add_argument(
        "--dt-factors", type=_finite_float, nargs="+", default=None, metavar="F",
        help="direct time steps as fractions of the scene's dt (default 1 0.5 2)",
    )  # fmt: skip
    p.add_argument("-o", "--output", default=None, help="folder for CSV, JSON, PNG, markdown")
    p = command("run", "every analysis the scene asks for, and the HTML report", _cmd_run)
    p.add_argument("-o", "--output", default="modalink-report", help="report folder")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv
        Arguments without the program name (default: ``sys.argv[1:]``).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        outcome = args.run(args)
    except InputError as exc:
        print(f"modalink: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except NumericalError as exc:
        print(f"modalink: numerical failure: {exc}", file=sys.stderr)
        return EXIT_NUMERICAL
    except ModalinkError as exc:
        print(f"modalink: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except Exception as exc:  # noqa: BLE001 - never a traceback for users
        if os.environ.get("MODALINK_DEBUG"):
            raise
        print(
            f"modalink: internal error ({type(exc).__name__}: {exc}); "
            "rerun with MODALINK_DEBUG=1 for the traceback and report it",
            file=sys.stderr,
        )
        return 1
    if args.json:
        sys.stdout.write(json.dumps(outcome.document, default=json_default) + "\n")
    else:
        sys.stdout.write(outcome.text + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
