"""modalink: kineto-elastodynamics of linkage mechanisms.

One beam finite-element model of a mechanism feeds a modal path (certified eigen-solutions,
modal superposition) and a direct path (Newmark integration). The public API mirrors the CLI
(docs/cli.md §3); every verb returns an immutable result with ``to_json()``:

>>> import modalink
>>> scene = modalink.load_scene("examples/paper_linkage.toml")  # doctest: +SKIP
>>> mats = scene.at(0.5).matrices()                              # doctest: +SKIP
>>> modes = modalink.solve_modes(mats.K, mats.M, 10)             # doctest: +SKIP
>>> modalink.sweep(scene), modalink.simulate(scene, "modal")     # doctest: +SKIP
"""

from modalink.analyses import ModalAnalysis, ModelSummary, modal_analysis, summarize
from modalink.analyses.run import RunResult, run
from modalink.analyses.sweep import SweepResult, sweep
from modalink.analyses.transient import SimulationResult, simulate
from modalink.exceptions import (
    BackendMissingError,
    CertificateError,
    ConvergenceError,
    InputError,
    KinematicsError,
    SceneError,
    SingularSystemError,
)
from modalink.kinematics import KinematicState, kinematics
from modalink.scene import Scene, load_scene, parse_scene
from modalink.solvers.eigen import Modes, solve_modes
from modalink.validation.compare import Comparison, compare

__version__ = "0.1.0"

__all__ = [
    "BackendMissingError",
    "CertificateError",
    "Comparison",
    "ConvergenceError",
    "InputError",
    "KinematicState",
    "KinematicsError",
    "ModalAnalysis",
    "ModelSummary",
    "Modes",
    "RunResult",
    "Scene",
    "SceneError",
    "SimulationResult",
    "SingularSystemError",
    "SweepResult",
    "compare",
    "kinematics",
    "load_scene",
    "modal_analysis",
    "parse_scene",
    "run",
    "simulate",
    "solve_modes",
    "summarize",
    "sweep",
]
