"""modalink: kineto-elastodynamics of linkage mechanisms.

One beam finite-element model of a mechanism feeds a modal path (certified eigen-solutions,
modal superposition) and a direct path (Newmark integration). The public API mirrors the CLI
(docs/cli.md §3); every verb returns an immutable result with ``to_json()``. This package is
the facade, the top of the layer order (``tests/test_layers.py``): it composes every layer.

>>> import modalink
>>> scene = modalink.load_scene("examples/paper_linkage.toml")  # doctest: +SKIP
>>> mats = scene.at(0.5).matrices()                              # doctest: +SKIP
>>> modes = modalink.solve_modes(mats.K, mats.M, 10)             # doctest: +SKIP
>>> modalink.sweep(scene), modalink.simulate(scene, "modal")     # doctest: +SKIP
"""

import os
from collections.abc import Callable
from pathlib import Path

# ``modalink.kinematics`` is the subpackage, itself callable: ``modalink.kinematics(scene,
# theta)`` is :func:`modalink.kinematics.kinematics` (docs/cli.md §3), and
# ``modalink.kinematics.MechanismSolver`` is the solver class. No function shadows it here.
import modalink.kinematics as kinematics
from modalink.analyses import ModalAnalysis, ModelSummary, modal_analysis, summarize
from modalink.analyses.compare import Comparison, compare
from modalink.analyses.run import RunResult, run_analyses
from modalink.analyses.sweep import SweepResult, sweep
from modalink.analyses.transient import SimulationResult, simulate
from modalink.assembly import CheckedScene, load_scene, parse_scene
from modalink.exceptions import (
    BackendMissingError,
    CertificateError,
    ConvergenceError,
    InputError,
    Interrupted,
    KinematicsError,
    LimitError,
    ModalinkError,
    NumericalError,
    SceneError,
    SingularSystemError,
    StabilityError,
)
from modalink.kinematics import KinematicState
from modalink.reports import write_report
from modalink.reports.files import check_report_folder
from modalink.scene import Scene
from modalink.solvers.eigen import Modes, solve_modes

__version__ = "0.1.0"

Progress = Callable[[str], None]


def run(scene: Scene, out_dir: str | Path, *, progress: Progress | None = None) -> RunResult:
    """Run the scene's analyses and write the report ``out_dir/report.html`` with its figures.

    The composition of :func:`modalink.analyses.run.run_analyses` (computes, writes nothing)
    and :func:`modalink.reports.write_report` (writes).

    Parameters
    ----------
    scene
        The scene.
    out_dir
        Output folder (created if missing).
    progress
        Called with a short message as each stage starts (the last is ``"report"``).

    Returns
    -------
    RunResult
        The results, with ``files``: the written files by name (``report`` is the HTML page).
    """
    if not isinstance(out_dir, str | os.PathLike):
        raise InputError(f"run: out_dir: expected a folder path, got {out_dir!r}")
    check_report_folder(out_dir, "out_dir")  # before the computation, not after it
    result = run_analyses(scene, progress=progress)
    if progress is not None:
        progress("report")
    return write_report(result, out_dir)


__all__ = [
    "BackendMissingError",
    "CertificateError",
    "CheckedScene",
    "Comparison",
    "ConvergenceError",
    "InputError",
    "Interrupted",
    "KinematicState",
    "KinematicsError",
    "LimitError",
    "ModalAnalysis",
    "ModalinkError",
    "ModelSummary",
    "Modes",
    "NumericalError",
    "RunResult",
    "Scene",
    "SceneError",
    "SimulationResult",
    "SingularSystemError",
    "StabilityError",
    "SweepResult",
    "compare",
    "kinematics",
    "load_scene",
    "modal_analysis",
    "parse_scene",
    "run",
    "run_analyses",
    "simulate",
    "solve_modes",
    "summarize",
    "sweep",
    "write_report",
]
