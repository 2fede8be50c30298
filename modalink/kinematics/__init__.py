"""Rigid-body kinematics of closed-loop spatial mechanisms (positions, velocities, accelerations).

A scene's ``[mechanism]`` (docs/scene-format.md §1.1) becomes rigid bodies joined by revolute and
prismatic joints and driven at one revolute joint; :class:`MechanismSolver` solves the joint
constraint equations by Newton–Raphson with continuation in the crank angle (so every position
stays on the scene's assembly branch), and the velocity and acceleration equations by
least squares (planar loops written in 3-D are over-constrained). :func:`check_assembly` is run
by the scene loader: the coordinates must satisfy every joint at θ0 and leave one degree of
freedom, the drive's.

>>> from modalink.scene import load_scene                     # doctest: +SKIP
>>> solver = MechanismSolver(load_scene("tests/scenes/kinematics/fourbar.toml"))  # doctest: +SKIP
>>> states = list(solver.sweep(np.radians(np.arange(0, 360, 3))))  # doctest: +SKIP
"""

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
