"""A scene checked to assemble, that gives its elastic model at any crank angle.

The scene layer (:mod:`modalink.scene`) reads and validates a scene file into plain frozen data
(:class:`~modalink.scene.Scene`); it sits at the bottom of the layer order and cannot solve a
mechanism or build a model. This module, one layer up, completes what ``modalink.load_scene``
promises (docs/cli.md §3):

* the mechanism's assembly and mobility check at θ0 (:func:`modalink.kinematics.check_assembly`)
  is run when the scene is loaded, so a scene whose mechanism does not assemble is refused with
  :class:`~modalink.exceptions.SceneError` naming the file;
* the loaded scene is a :class:`CheckedScene` — the same frozen data, a subclass of
  :class:`~modalink.scene.Scene` accepted wherever a scene is — with :meth:`CheckedScene.at`,
  the elastic model at a crank angle (:func:`~modalink.assembly.configuration.configure`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from modalink.assembly.configuration import Configuration, configure
from modalink.kinematics.check import check_assembly
from modalink.kinematics.state import KinematicState
from modalink.scene.load import read_scene, read_scene_text
from modalink.scene.types import Scene

__all__ = ["CheckedScene", "checked", "load_scene", "parse_scene"]


@dataclasses.dataclass(frozen=True, slots=True)
class CheckedScene(Scene):
    """A validated scene whose mechanism (if any) assembles at θ0; see :func:`load_scene`.

    The fields are those of :class:`~modalink.scene.Scene`; ``dataclasses.replace`` keeps the
    type. Never mutate it: :meth:`at` gives the elastic model as a new object.
    """

    def at(
        self, theta: float | None = None, *, kinematic_state: KinematicState | None = None
    ) -> Configuration:
        """The elastic model at crank angle ``theta`` (rad; default θ0 or the fixed structure).

        Parameters
        ----------
        theta
            Crank angle in radians. ``None`` means the scene's own coordinates (θ0). A scene
            without ``[mechanism]`` accepts only ``None``.
        kinematic_state
            The rigid-body kinematics at ``theta`` if already solved (e.g. by a
            :class:`~modalink.kinematics.MechanismSolver` sweep, which keeps the assembly
            branch by continuation); solved here otherwise.

        Returns
        -------
        Configuration
            A new frozen object; the scene is not changed.
        """
        return configure(self, theta, kinematic_state)


def checked(scene: Scene) -> CheckedScene:
    """Check that ``scene``'s mechanism assembles at θ0 and return it as a :class:`CheckedScene`.

    Parameters
    ----------
    scene
        A validated scene (e.g. from :func:`modalink.scene.read_scene`).

    Returns
    -------
    CheckedScene
        The same data; ``scene`` itself is returned when it is already a :class:`CheckedScene`.

    Raises
    ------
    SceneError
        If the mechanism does not assemble or does not leave exactly one degree of freedom.
    """
    if isinstance(scene, CheckedScene):
        return scene
    if scene.mechanism is not None:
        check_assembly(scene)
    return CheckedScene(**{f.name: getattr(scene, f.name) for f in dataclasses.fields(scene)})


def load_scene(path: str | Path) -> CheckedScene:
    """Read, parse and validate a scene file, and check that its mechanism assembles.

    Parameters
    ----------
    path
        Path of a TOML scene file (docs/scene-format.md §1).

    Returns
    -------
    CheckedScene
        The validated, frozen scene.

    Raises
    ------
    SceneError
        If the file cannot be read, any key is missing, unknown or invalid, or the mechanism
        does not assemble at θ0.
    """
    return checked(read_scene(path))


def parse_scene(text: str, file: str = "<scene>") -> CheckedScene:
    """Parse and validate scene text (TOML), and check that its mechanism assembles.

    Parameters
    ----------
    text
        The scene in TOML.
    file
        Name used in error messages.

    Returns
    -------
    CheckedScene
        The validated, frozen scene.

    Raises
    ------
    SceneError
        As :func:`load_scene`.
    """
    return checked(read_scene_text(text, file=file))
