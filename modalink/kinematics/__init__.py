"""Rigid-body kinematics of closed-loop spatial mechanisms (positions, velocities, accelerations).

A scene's ``[mechanism]`` (docs/scene-format.md §1.1) becomes rigid bodies joined by revolute and
prismatic joints and driven at one revolute joint; :class:`MechanismSolver` solves the joint
constraint equations by Newton–Raphson with continuation in the crank angle (so every position
stays on the scene's assembly branch), and the velocity and acceleration equations by
least squares (planar loops written in 3-D are over-constrained). :func:`check_assembly` is run
by ``modalink.load_scene``: the coordinates must satisfy every joint at θ0 and leave one degree of
freedom, the drive's.

>>> from modalink import load_scene                           # doctest: +SKIP
>>> solver = MechanismSolver(load_scene("tests/scenes/kinematics/fourbar.toml"))  # doctest: +SKIP
>>> states = list(solver.sweep(np.radians(np.arange(0, 360, 3))))  # doctest: +SKIP
"""

import inspect
import sys
import types
from typing import Any

from modalink.kinematics.check import ASSEMBLY_TOLERANCE, RANK_TOLERANCE, check_assembly
from modalink.kinematics.solver import (
    MechanismSolver,
    NearSingularWarning,
    SolverOptions,
    kinematics,
)
from modalink.kinematics.state import KinematicState, MechanismLayout, NodeBodyMotion

__all__ = [
    "ASSEMBLY_TOLERANCE",
    "RANK_TOLERANCE",
    "KinematicState",
    "MechanismLayout",
    "MechanismSolver",
    "NearSingularWarning",
    "NodeBodyMotion",
    "SolverOptions",
    "check_assembly",
    "kinematics",
]


class _CallablePackage(types.ModuleType):
    """The package, callable: ``modalink.kinematics(scene, theta)`` is :func:`kinematics`.

    docs/cli.md §3 names the verb ``kinematics(scene, theta)``; making the package itself
    callable keeps that call and ``modalink.kinematics.MechanismSolver`` both working, with no
    function shadowing the subpackage.
    """

    def __call__(self, *args: Any, **kwargs: Any) -> KinematicState:
        return kinematics(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
__signature__ = inspect.signature(kinematics)
