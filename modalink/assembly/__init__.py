"""Assembly: the mesh of a configuration, global K and M, and constraints as ``u = T q``.

Also the checked scene (:class:`CheckedScene`, :func:`load_scene`): the scene data with the
mechanism's assembly check done and ``at(theta)``, the elastic model at a crank angle. This
layer imports :mod:`modalink.kinematics` (a configuration places the mesh by the rigid-body
motion), never the reverse. :mod:`modalink.assembly.parametric` is the moving model built once
per scene and evaluated per position from constant sparse pieces (docs/theory.md §2.3).
"""

from modalink.assembly.assemble import assemble, element_matrices
from modalink.assembly.checked import CheckedScene, checked, load_scene, parse_scene
from modalink.assembly.configuration import Configuration, SystemMatrices, configure
from modalink.assembly.constraints import ConstraintSet, DofMap, Transformation
from modalink.assembly.mesh import Mesh, build_mesh
from modalink.assembly.singular import check_stiffness

__all__ = [
    "CheckedScene",
    "ConstraintSet",
    "Configuration",
    "DofMap",
    "Mesh",
    "SystemMatrices",
    "Transformation",
    "assemble",
    "build_mesh",
    "check_stiffness",
    "checked",
    "configure",
    "element_matrices",
    "load_scene",
    "parse_scene",
]
