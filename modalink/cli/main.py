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

__all__ = ["main"]

EXIT_INPUT = 2
EXIT_NUMERICAL = 3


@dataclass(frozen=True)
class Outcome:
    """What a command produced: a JSON document and its human summary."""

    document: dict[str, Any]
    text: str


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot serialise {type(obj).__name__}")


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
    from modalink.scene import load_scene

    summary = summarize(load_scene(args.scene))
    return Outcome(summary.to_json(), summary.to_text())


def _cmd_modes(args: argparse.Namespace) -> Outcome:
    from modalink.analyses.modes import modal_analysis
    from modalink.scene import load_scene

    scene = load_scene(args.scene)
    result = modal_analysis(
        scene,
        count=args.count,
        solver=args.solver,
        angle=None if args.angle_deg is None else math.radians(args.angle_deg),
        tolerance=args.tolerance,
        seed=args.seed,
    )
    return Outcome(result.to_json(include_shapes=args.shapes), result.to_text())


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
        choices=("subspace", "arpack", "slepc", "dense"),
        default=None,
        help="eigen-solver backend (default: the scene's, else subspace)",
    )
    p.add_argument("--tolerance", type=_finite_float, default=None, help="relative tolerance")
    p.add_argument("--angle-deg", type=_finite_float, default=None, help="crank angle (deg)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random start vectors")
    p.add_argument("--shapes", action="store_true", help="include mode shapes in the JSON")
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
        sys.stdout.write(json.dumps(outcome.document, default=_json_default) + "\n")
    else:
        sys.stdout.write(outcome.text + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
