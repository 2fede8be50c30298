"""Scene definition: the frozen data types of a scene and the TOML reader (docs/scene-format.md §1).

This is the bottom layer: plain validated data. :func:`modalink.load_scene` adds the check
that the mechanism assembles and returns a :class:`~modalink.assembly.CheckedScene`.
"""

from modalink.scene.load import FORMAT, read_scene, read_scene_text
from modalink.scene.types import (
    DOF_NAMES,
    AnalysisRequests,
    Body,
    Damping,
    Drive,
    Element,
    Guide,
    Hinge,
    Joint,
    Load,
    Material,
    Mechanism,
    ModalOptions,
    ModelOptions,
    ModesAnalysis,
    OutputRequest,
    PointMass,
    RigidLink,
    Scene,
    Section,
    Support,
    SweepAnalysis,
    TimeFunction,
    TransientAnalysis,
)

__all__ = [
    "DOF_NAMES",
    "FORMAT",
    "AnalysisRequests",
    "Body",
    "Damping",
    "Drive",
    "Element",
    "Guide",
    "Hinge",
    "Joint",
    "Load",
    "Material",
    "Mechanism",
    "ModalOptions",
    "ModelOptions",
    "ModesAnalysis",
    "OutputRequest",
    "PointMass",
    "RigidLink",
    "Scene",
    "Section",
    "Support",
    "SweepAnalysis",
    "TimeFunction",
    "TransientAnalysis",
    "read_scene",
    "read_scene_text",
]
