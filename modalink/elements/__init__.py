"""Finite elements of modalink: the two-node 3-D beam (12 DOFs) and its kernels.

All kernels are vectorised over elements; see :mod:`modalink.elements.beam` for the DOF order,
the local frame and the section convention.
"""

from modalink.elements.beam import (
    BeamTheory,
    MassType,
    deformation_modes,
    element_frames,
    mass_local,
    stiffness_local,
    to_global,
)

__all__ = [
    "BeamTheory",
    "MassType",
    "deformation_modes",
    "element_frames",
    "mass_local",
    "stiffness_local",
    "to_global",
]
