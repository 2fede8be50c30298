"""The ``modalink`` command line (docs/cli.md §2): parses arguments, calls the library, prints.

Bad input gives a one-line error naming file, key and value on stderr and exit status 2; a
numerical failure (no convergence, singular system) a clear message and exit status 3.
SIGINT and SIGTERM end a command with one line and exit status 130 / 143; with ``--json``
every failure also prints one JSON document ``{"error", "file", "key", "exit"}`` on stdout.
Output folders are checked before any computation. Set ``MODALINK_DEBUG=1`` to see the
traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from modalink.analyses import parallel
from modalink.exceptions import InputError, Interrupted, ModalinkError, NumericalError
from modalink.reports.files import check_report_folder, json_default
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


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def _power_of_two(text: str) -> int:
    value = _positive_int(text)
    if value < 4 or value & (value - 1):
        raise argparse.ArgumentTypeError(f"expected a power of two >= 4, got {text!r}")
    return value


def _level(text: str) -> float:
    value = _positive_float(text)
    if value >= 1:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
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
        stresses=args.stresses,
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
    from modalink.reports.loads import loads_text, write_loads
    from modalink.reports.transient import write_simulation

    scene = load_scene(args.scene)
    result = simulate(scene, path=args.path, initial=args.initial)
    text = result.to_text()
    drive = scene.mechanism.drive if scene.mechanism is not None else None
    if drive is not None and result.joint_forces is not None:  # forces = true
        text += "\n" + loads_text(result, drive)
    if args.output is not None:
        omega = drive.omega if drive is not None else None
        files = write_simulation(result, args.output, title=scene.title, omega=omega)
        if drive is not None:
            files.update(write_loads(result, args.output, drive))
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
        # one process writes (atomically); every process learns whether it succeeded
        comm = parallel.world()
        first = comm is None or comm.Get_rank() == 0

        def write() -> dict[str, Path]:
            return write_sweep(result, args.output, title=scene.title) if first else {}

        files = parallel.collectively(comm, write)
        if comm is not None:
            files = comm.bcast(files, root=0)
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
    if args.certify is not None:
        changes["certify"] = args.certify
    if args.reference_divisor is not None:
        changes["max_reference_divisor"] = args.reference_divisor
    grid = dataclasses.replace(CompareGrid(), **changes)
    result = compare(scene, grid=grid, progress=_progress("compare"))
    text = result.to_text()
    if args.output is not None:
        files = write_compare(result, args.output, title=scene.title)
        text += "\n  wrote " + ", ".join(str(p) for p in files.values())
    return Outcome(result.to_json(), text)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), and the JSON error document after ``--json``."""

    json_errors = False  # set by main() when the arguments ask for --json
    quiet = False  # set by main() on the ranks > 0 of ``mpiexec -n P modalink sweep``

    def error(self, message: str) -> NoReturn:
        """Print one line (and with ``--json`` one JSON document) and exit with status 2."""
        if _Parser.quiet:
            raise SystemExit(EXIT_INPUT)
        line = f"{self.prog}: error: {message} (see {self.prog} --help)"
        print(line, file=sys.stderr)
        if _Parser.json_errors:
            doc = {"error": message, "file": None, "key": None, "exit": EXIT_INPUT}
            sys.stdout.write(json.dumps(doc) + "\n")
        raise SystemExit(EXIT_INPUT)


def _parser() -> argparse.ArgumentParser:
    from modalink import __version__

    parser = _Parser(
        prog="modalink",
        description="Elastic dynamics of linkage mechanisms: frequencies, modes and transients.",
    )
    parser.add_argument("--version", action="version", version=f"modalink {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_text: str, run: Callable[[argparse.Namespace], Outcome]) -> Any:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("scene", help="scene file (TOML, docs/scene-format.md §1)")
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
    p.add_argument("--tolerance", type=_positive_float, default=None, help="relative tolerance")
    p.add_argument("--angle-deg", type=_finite_float, default=None, help="crank angle (deg)")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the random start vectors")
    p.add_argument("--shapes", action="store_true", help="include mode shapes in the JSON")
    p.add_argument(
        "--stresses",
        action="store_true",
        help="extreme-fibre stress of each element in each M-normalized mode",
    )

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
    p.add_argument("--step-deg", type=_positive_float, default=None, help="angle step")
    p.add_argument("--count", type=_positive_int, default=None, help="number of tracked modes")
    p.add_argument("--solver", choices=SOLVERS, default=DEFAULT_SOLVER)
    p.add_argument("--cold", action="store_true", help="no warm start from the previous angle")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the random start vectors")
    p.add_argument("-o", "--output", default=None, help="folder for CSV, JSON, PNG, markdown")
    p = command("compare", "the paths against a certified reference: error against run time",
                _cmd_compare)  # fmt: skip
    p.add_argument(
        "--duration", type=_positive_float, default=None,
        help="time span compared in s (default: the scene's)",
    )  # fmt: skip
    p.add_argument(
        "--revolutions", type=_positive_float, default=None,
        help="crank revolutions compared on a mechanism (default: the scene's span)",
    )  # fmt: skip
    p.add_argument(
        "--modes", type=_mode_count, nargs="+", default=None, metavar="K",
        help="mode counts of the modal runs, e.g. 5 10 20 all (default)",
    )  # fmt: skip
    p.add_argument(
        "--dt-factors", type=_positive_float, nargs="+", default=None, metavar="F",
        help="direct time steps as multiples of the scene's dt (default 1 2 4)",
    )  # fmt: skip
    p.add_argument(
        "--certify", type=_level, default=None, metavar="LEVEL",
        help="refine the reference until its estimated error is at most LEVEL (default 1e-4)",
    )  # fmt: skip
    p.add_argument(
        "--reference-divisor", type=_power_of_two, default=None, metavar="D",
        help="finest reference step dt/D, a power of two >= 4 (default 8)",
    )  # fmt: skip
    p.add_argument("-o", "--output", default=None, help="folder for CSV, JSON, PNG, markdown")
    p = command("run", "every analysis the scene asks for, and the HTML report", _cmd_run)
    p.add_argument("-o", "--output", default="modalink-report", help="report folder")
    return parser


@dataclass(frozen=True)
class _Failure:
    """A failure to report: the exit status, the one-line message, the file and the key."""

    status: int
    message: str
    file: str | None
    key: str | None


_SIGNAL_EXIT: dict[int, int] = {signal.SIGINT: 130, signal.SIGTERM: 143}
_received: list[int] = []  # signals received during this run (see _on_signal)


def _on_signal(signum: int, frame: Any) -> None:
    _received.append(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Interrupted(signum)


@contextlib.contextmanager
def _signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise in the main thread while a command runs (then restored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _on_signal) for s in _SIGNAL_EXIT}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Point file descriptor 1 at stderr while computing.

    Library messages (LAPACK's ``** On entry to ...``) then never mix with the command's
    output (one JSON document).
    """
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    try:
        os.dup2(2, 1)
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


_FLOATING = ("overflow encountered", "invalid value encountered", "divide by zero encountered")


def _report_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Print modalink's own warnings, one line each; drop numpy's floating-point ones.

    Every result is checked for finiteness (a non-finite one is an error), so numpy's
    overflow and invalid-value warnings only repeat what the error says.
    """
    seen: set[str] = set()
    for w in caught:
        text = " ".join(str(w.message).split())
        if w.category is RuntimeWarning and text.startswith(_FLOATING):
            continue
        if text not in seen:
            seen.add(text)
            print(f"modalink: warning: {text}", file=sys.stderr)


def _check_output(args: argparse.Namespace) -> None:
    """Refuse an output folder that cannot be written, before any computation (exit 2)."""
    out = getattr(args, "output", None)
    if out is None:
        return
    option = "-o/--output"
    if not out.strip():
        raise InputError(f"{option}: expected a folder path, got {out!r}")
    path = Path(out)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            what = "a symlink to a file" if path.is_symlink() else "not a folder"
            raise InputError(f"{option}: {out!r} is {what}; give a folder")
        if not _writable(path):
            raise InputError(f"{option}: folder {out!r} is not writable")
        if args.command == "run":
            check_report_folder(path, option)
        return
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not _writable(parent):
        raise InputError(f"{option}: cannot create {out!r}: {str(parent)!r} is not writable")


def _writable(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (tried: ``os.access`` says yes to root)."""
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".modalink-probe-"):
            pass
    except OSError:
        return False
    return True


def _failure(exc: BaseException, scene: str) -> _Failure:
    """The exit status, message, file and key of an exception raised by a command."""
    if isinstance(exc, KeyboardInterrupt | Interrupted):
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        name = signal.Signals(signum).name
        return _Failure(_SIGNAL_EXIT[signum], f"interrupted ({name})", scene, None)
    file = getattr(exc, "file", None)
    key = getattr(exc, "key", None)
    if isinstance(exc, NumericalError):
        text = str(exc)
        if scene not in text:
            text = f"{scene}: {text}"
        return _Failure(EXIT_NUMERICAL, f"numerical failure: {text}", file or scene, key)
    if isinstance(exc, ModalinkError):  # InputError and the rest: bad input
        return _Failure(EXIT_INPUT, f"error: {exc}", file or scene, key)
    if _received:  # a signal turned into another error inside a library (e.g. Pillow)
        return _failure(Interrupted(_received[-1]), scene)
    if isinstance(exc, MemoryError):
        return _Failure(
            EXIT_INPUT,
            f"error: {scene}: out of memory ({exc}); the request is too large for this machine",
            scene,
            None,
        )
    return _Failure(
        1,
        f"internal error ({type(exc).__name__}: {exc}); "
        "rerun with MODALINK_DEBUG=1 for the traceback and report it",
        scene,
        None,
    )


def _quiet_rank() -> bool:
    """Whether this process is one of ``mpiexec -n P``'s ranks other than 0 (it prints nothing)."""
    try:
        return parallel.rank() != 0
    except ModalinkError:  # launched with P > 1 but without mpi4py: every process reports it
        return False


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Bad input exits 2, a numerical failure 3, SIGINT 130 and SIGTERM 143, each with one line
    on stderr (and, with ``--json``, one JSON document ``{"error", "file", "key", "exit"}``
    on stdout); nothing is written before the output folder has been checked.

    Parameters
    ----------
    argv
        Arguments without the program name (default: ``sys.argv[1:]``).
    """
    parser = _parser()
    arguments = list(sys.argv[1:] if argv is None else argv)
    _Parser.json_errors = "--json" in arguments
    _Parser.quiet = arguments[:1] == ["sweep"] and parallel.launched_rank() != 0
    args = parser.parse_args(arguments)
    del _received[:]
    outcome: Outcome | None = None
    failure: _Failure | None = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _signals():
                try:
                    with _stdout_to_stderr():
                        _check_output(args)
                        outcome = args.run(args)
                except (Exception, KeyboardInterrupt, Interrupted) as exc:
                    if os.environ.get("MODALINK_DEBUG") and not isinstance(exc, ModalinkError):
                        raise
                    failure = _failure(exc, args.scene)
        except (KeyboardInterrupt, Interrupted) as exc:  # between the handlers' install/restore
            failure = _failure(exc, args.scene)
    if args.command == "sweep" and _quiet_rank():
        # mpiexec -n P: the processes end alike (same status); only rank 0 prints
        return 0 if failure is None else failure.status
    _report_warnings(caught)
    if failure is not None:
        print(f"modalink: {failure.message}", file=sys.stderr)
        if args.json:
            doc = {
                "error": failure.message.removeprefix("error: "),
                "file": failure.file,
                "key": failure.key,
                "exit": failure.status,
            }
            sys.stdout.write(json.dumps(doc) + "\n")
        return failure.status
    assert outcome is not None
    if args.json:
        sys.stdout.write(json.dumps(outcome.document, default=json_default) + "\n")
    else:
        sys.stdout.write(outcome.text + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
