"""Assembly: the mesh of a configuration, global K and M, and constraints as ``u = T q``."""

from modalink.assembly.assemble import assemble, element_matrices
from modalink.assembly.configuration import Configuration, SystemMatrices, configure
from modalink.assembly.constraints import ConstraintSet, DofMap, Transformation
from modalink.assembly.mesh import Mesh, build_mesh
from modalink.assembly.singular import check_stiffness

__all__ = [
    "ConstraintSet",
    "Configuration",
    "DofMap",
    "Mesh",
    "SystemMatrices",
    "Transformation",
    "assemble",
    "build_mesh",
    "check_stiffness",
    "configure",
    "element_matrices",
]
