"""modalink: kineto-elastodynamics of linkage mechanisms.

One beam finite-element model of a mechanism feeds a modal path (certified eigen-solutions,
modal superposition) and a direct path (Newmark integration). The public API mirrors the CLI:

>>> import modalink
>>> scene = modalink.load_scene("examples/paper_linkage.toml")  # doctest: +SKIP
>>> result = modalink.modal_analysis(scene, count=10)           # doctest: +SKIP
>>> result.modes.frequencies_hz                                  # doctest: +SKIP
"""

from modalink.analyses import ModalAnalysis, ModelSummary, modal_analysis, summarize
from modalink.exceptions import (
    BackendMissingError,
    CertificateError,
    ConvergenceError,
    InputError,
    KinematicsError,
    SceneError,
    SingularSystemError,
)
from modalink.scene import Scene, load_scene, parse_scene
from modalink.solvers.eigen import Modes, solve_modes

__version__ = "0.1.0"

__all__ = [
    "BackendMissingError",
    "CertificateError",
    "ConvergenceError",
    "InputError",
    "KinematicsError",
    "ModalAnalysis",
    "ModelSummary",
    "Modes",
    "Scene",
    "SceneError",
    "SingularSystemError",
    "load_scene",
    "modal_analysis",
    "parse_scene",
    "solve_modes",
    "summarize",
]
