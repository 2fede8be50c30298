"""``modalink check``: what a scene's model is, after validation and the stiffness check."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from modalink.assembly.configuration import configure
from modalink.scene.types import Scene

__all__ = ["ModelSummary", "summarize"]


@dataclass(frozen=True)
class ModelSummary:
    """Size, mass, constraints and requested analyses of a scene's elastic model at θ0."""

    file: str
    title: str
    scene_nodes: int
    nodes: int
    scene_elements: int
    elements: int
    dofs: int
    massless_dofs: int
    mass_kg: float
    constraints: tuple[str, ...]
    assumptions: str
    damping: str
    mechanism: bool
    analyses: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        """The ``modalink check --json`` document."""
        return {
            "file": self.file,
            "title": self.title,
            "nodes": self.nodes,
            "elements": self.elements,
            "scene_nodes": self.scene_nodes,
            "scene_elements": self.scene_elements,
            "dofs": self.dofs,
            "massless_dofs": self.massless_dofs,
            "mass_kg": self.mass_kg,
            "constraints": list(self.constraints),
            "assumptions": self.assumptions,
            "damping": self.damping,
            "mechanism": self.mechanism,
            "analyses": list(self.analyses),
        }

    def to_text(self) -> str:
        """A short human summary."""
        lines = [
            f"{self.file}: {self.title}" if self.title else self.file,
            f"  nodes {self.nodes} ({self.scene_nodes} in the scene), elements {self.elements} "
            f"({self.scene_elements} in the scene)",
            f"  free DOFs {self.dofs} after constraints ({self.massless_dofs} massless)",
            f"  total mass {self.mass_kg:.6g} kg",
            f"  model: {self.assumptions}",
            f"  damping: {self.damping}",
            f"  constraints ({len(self.constraints)}):",
            *(f"    {c}" for c in self.constraints),
            f"  analyses requested: {', '.join(self.analyses) or 'none'}",
            "  stiffness: nonsingular (no free motion)",
        ]
        return "\n".join(lines)


def summarize(scene: Scene) -> ModelSummary:
    """Build the elastic model at θ0, check its stiffness, and summarize it.

    Raises
    ------
    SingularSystemError
        If the reduced stiffness is singular (the message describes the free motion).
    """
    config = configure(scene, None)
    mats = config.matrices(check=True)
    a = scene.analysis
    requested = tuple(
        name for name in ("modes", "sweep", "transient") if getattr(a, name) is not None
    )
    return ModelSummary(
        file=scene.file,
        title=scene.title,
        scene_nodes=len(scene.nodes),
        nodes=config.mesh.n_nodes,
        scene_elements=len(scene.elements),
        elements=config.mesh.n_elements,
        dofs=mats.n,
        massless_dofs=mats.massless_dofs,
        mass_kg=mats.total_mass(),
        constraints=tuple(config.constraints.describe()),
        assumptions=scene.model.describe(),
        damping=scene.damping.describe(),
        mechanism=scene.mechanism is not None,
        analyses=requested,
    )
