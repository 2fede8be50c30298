"""Frozen data types of a scene: structure, mechanism and requested analyses.

Everything here is plain validated data, built by :func:`modalink.scene.read_scene_text` (or
:func:`modalink.scene.read_scene`) from a TOML file following docs/scene-format.md §1. Nothing
here assembles or solves: :func:`modalink.load_scene` returns a
:class:`~modalink.assembly.CheckedScene`, whose ``at`` builds the elastic model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from modalink.vocabulary import (
    DEFAULT_INTEGRATOR,
    DEFAULT_MODAL_COUNT,
    DEFAULT_MODE_COUNT,
    DEFAULT_PATHS,
    DEFAULT_SOLVER,
    BeamTheory,
    IntegratorName,
    MassType,
    ModalIntegration,
    PathName,
    ReductionMethod,
    SolverName,
)

__all__ = [
    "DOF_NAMES",
    "AnalysisRequests",
    "BeamTheory",
    "Body",
    "Damping",
    "DofName",
    "Drive",
    "Element",
    "Guide",
    "Hinge",
    "Joint",
    "Load",
    "MassType",
    "Material",
    "Mechanism",
    "ModalOptions",
    "ReducedOptions",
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
]

DofName = Literal["ux", "uy", "uz", "rx", "ry", "rz"]
DOF_NAMES: tuple[DofName, ...] = ("ux", "uy", "uz", "rx", "ry", "rz")
Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class ModelOptions:
    """Modelling assumptions of the whole scene (``[model]``, docs/scene-format.md §1.5)."""

    beam_theory: BeamTheory = "euler-bernoulli"
    mass: MassType = "consistent"
    rotary_inertia: bool = True
    gravity: Vec3 = (0.0, 0.0, 0.0)

    def describe(self) -> str:
        """One line stating the assumptions, for every output and report."""
        beam = "Euler-Bernoulli" if self.beam_theory == "euler-bernoulli" else "Timoshenko"
        if self.mass == "lumped":
            mass = "lumped mass " + (
                "with rotary inertia" if self.rotary_inertia else "without rotary inertia"
            )
        else:
            mass = "consistent mass"
        return f"{beam} beams, {mass}, gravity {list(self.gravity)} m/s^2"


@dataclass(frozen=True, slots=True)
class Material:
    """An isotropic linear-elastic material."""

    name: str
    E: float
    G: float
    rho: float
    nu: float | None = None


@dataclass(frozen=True, slots=True)
class Section:
    """Cross-section properties in the element's local axes (y: width, z: height).

    ``Iy`` is the second moment about local y (bending in the local x-z plane), ``Iz`` about
    local z; ``shear_area_y`` goes with shear along local y (bending about z).
    """

    name: str
    shape: str
    A: float
    Iy: float
    Iz: float
    J: float
    Ip: float
    shear_area_y: float
    shear_area_z: float


@dataclass(frozen=True, slots=True)
class Element:
    """A two-node beam element as written in the scene (before subdivision)."""

    id: int
    nodes: tuple[int, int]
    section: str
    material: str
    vecxz: Vec3 | None = None
    subdivide: int = 1


@dataclass(frozen=True, slots=True)
class Support:
    """Fixed global DOFs at a node."""

    node: int
    fixed: tuple[DofName, ...]


@dataclass(frozen=True, slots=True)
class Guide:
    """The node may translate only along ``direction`` (unit vector); rotations stay free."""

    node: int
    direction: Vec3


@dataclass(frozen=True, slots=True)
class Hinge:
    """A revolute release: the listed element ends at ``node`` rotate freely about ``axis``."""

    node: int
    axis: Vec3
    elements: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class RigidLink:
    """``slave`` follows ``master`` as a rigid body (all six DOFs)."""

    master: int
    slave: int


@dataclass(frozen=True, slots=True)
class PointMass:
    """A point mass with optional rotary inertia (global axes) at a node."""

    node: int
    mass: float
    inertia: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class TimeFunction:
    """Time dependence of a load: constant, step, ramp, piecewise-linear table or harmonic."""

    kind: Literal["constant", "step", "ramp", "table", "harmonic"] = "constant"
    table: tuple[tuple[float, float], ...] = ()
    frequency_hz: float = 0.0
    phase_deg: float = 0.0

    def __call__(self, t: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """Evaluate the factor at time(s) ``t``."""
        tt = np.asarray(t, dtype=float)
        if self.kind == "constant":
            return np.ones_like(tt)
        if self.kind == "step":
            return (tt >= 0.0).astype(float)
        if self.kind == "ramp":
            return np.maximum(tt, 0.0)
        if self.kind == "table":
            ts = np.array([p[0] for p in self.table])
            fs = np.array([p[1] for p in self.table])
            return np.interp(tt, ts, fs)
        phase = math.radians(self.phase_deg)
        return np.sin(2.0 * math.pi * self.frequency_hz * tt + phase)

    @property
    def piecewise_linear(self) -> bool:
        """Whether the factor is linear between any two time steps (exact modal integration)."""
        return self.kind in ("constant", "ramp")


@dataclass(frozen=True, slots=True)
class Load:
    """A nodal force and moment (global axes) scaled by a time function."""

    node: int
    force: Vec3 = (0.0, 0.0, 0.0)
    moment: Vec3 = (0.0, 0.0, 0.0)
    time: TimeFunction = field(default_factory=TimeFunction)


@dataclass(frozen=True, slots=True)
class Damping:
    """Damping model: none, Rayleigh, Rayleigh fitted to two modes' ratios, or modal."""

    kind: Literal["none", "rayleigh", "ratios", "modal"] = "none"
    alpha: float = 0.0
    beta: float = 0.0
    xi: tuple[float, ...] = ()
    modes: tuple[int, ...] = ()

    def describe(self) -> str:
        """One line stating the damping assumption, for every output and report."""
        if self.kind == "none":
            return "no damping (C = 0)"
        if self.kind == "rayleigh":
            return f"Rayleigh damping C = {self.alpha:g} M + {self.beta:g} K"
        if self.kind == "ratios":
            pairs = ", ".join(
                f"xi={x:g} on mode {m}" for x, m in zip(self.xi, self.modes, strict=True)
            )
            return f"Rayleigh damping fitted to {pairs}"
        return f"classical modal damping, xi = {self.xi[0]:g} for every mode"


# ----------------------------------------------------------------------------- mechanism


@dataclass(frozen=True, slots=True)
class Body:
    """A rigid body of the mechanism: the elements that move with it."""

    name: str
    elements: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Joint:
    """A revolute or prismatic joint between two bodies (``"ground"`` is the fixed frame).

    Revolute joints use ``axis`` and either ``node`` (one node touched by both bodies) or
    ``nodes = (a, b)``: two coincident nodes, ``a`` on the first body and ``b`` on the second
    (then the coordinates can violate the joint, which the loader reports). Prismatic joints
    use ``nodes`` (the contact nodes of the second body on the guide) and ``direction``.
    """

    name: str
    type: Literal["revolute", "prismatic"]
    bodies: tuple[str, str]
    node: int | None = None
    axis: Vec3 | None = None
    nodes: tuple[int, ...] = ()
    direction: Vec3 | None = None


@dataclass(frozen=True, slots=True)
class Drive:
    """The driven joint: θ(t) = θ0 + ω t + ε t²/2."""

    joint: str
    omega: float
    epsilon: float = 0.0
    theta0: float = 0.0
    locked: bool = True

    def theta(self, t: float) -> float:
        """Crank angle at time ``t``."""
        return self.theta0 + self.omega * t + 0.5 * self.epsilon * t * t


@dataclass(frozen=True, slots=True)
class Mechanism:
    """Bodies, joints and the drive of a mechanism (docs/scene-format.md §1.1)."""

    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    drive: Drive

    def body_of_element(self) -> dict[int, str]:
        """Map element id -> body name."""
        return {e: b.name for b in self.bodies for e in b.elements}

    def joint(self, name: str) -> Joint:
        """The joint called ``name``."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)


# ----------------------------------------------------------------------------- analyses


@dataclass(frozen=True, slots=True)
class ModesAnalysis:
    """``[analysis.modes]``."""

    count: int = DEFAULT_MODE_COUNT
    solver: SolverName = DEFAULT_SOLVER
    tolerance: float = 1e-10


@dataclass(frozen=True, slots=True)
class SweepAnalysis:
    """``[analysis.sweep]``: frequencies per crank position (angles in degrees).

    ``resonance_margin`` is the relative distance from a crank-order line within which a
    tracked curve's closest approach is listed as a resonance risk (docs/theory.md §7.1);
    ``speeds_rpm`` a range of crank speeds ``(low, high)`` for a Campbell diagram (§7.2).
    """

    start_deg: float = 0.0
    stop_deg: float = 357.0
    step_deg: float = 3.0
    count: int = DEFAULT_MODE_COUNT
    resonance_margin: float = 0.05
    speeds_rpm: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class ModalOptions:
    """Options of the modal path of a transient."""

    count: int | Literal["all"] = DEFAULT_MODAL_COUNT
    static_correction: bool = True
    integration: ModalIntegration = "newmark"


@dataclass(frozen=True, slots=True)
class ReducedOptions:
    """Options of the reduced-order path of a transient (``[analysis.transient] reduced``).

    Attributes
    ----------
    method
        ``"cycle-basis"`` (one basis for the whole crank cycle) or ``"craig-bampton"``
        (component modes per body).
    size
        Cycle basis: the number of basis vectors, or ``"all"`` (every free DOF: the reduced
        path then solves the direct path's equations); ``None`` chooses it by ``tolerance``.
    tolerance
        Cycle basis: the relative POD singular-value cut that chooses the size when ``size``
        is ``None``.
    samples
        Cycle basis: crank positions per revolution at which modes and load responses are
        sampled.
    interior_modes
        Craig–Bampton: fixed-interface modes kept per body, or ``"all"``.
    indicator_tolerance
        A run whose error indicator exceeds this says so (a warning in its result).
    """

    method: ReductionMethod = "cycle-basis"
    size: int | Literal["all"] | None = 50
    tolerance: float = 1e-6
    samples: int = 24
    interior_modes: int | Literal["all"] = 8
    indicator_tolerance: float = 1e-2


@dataclass(frozen=True, slots=True)
class OutputRequest:
    """Node DOFs whose time histories are written."""

    node: int
    dofs: tuple[DofName, ...]


@dataclass(frozen=True, slots=True)
class TransientAnalysis:
    """``[analysis.transient]``."""

    dt: float
    duration: float | None = None
    revolutions: float | None = None
    integrator: IntegratorName = DEFAULT_INTEGRATOR
    gamma: float = 0.5
    beta: float = 0.25
    alpha: float = -0.05
    rho_inf: float = 0.8
    paths: tuple[PathName, ...] = DEFAULT_PATHS
    modal: ModalOptions = field(default_factory=ModalOptions)
    outputs: tuple[OutputRequest, ...] = ()
    reduced: ReducedOptions = field(default_factory=ReducedOptions)
    forces: bool = False


@dataclass(frozen=True, slots=True)
class AnalysisRequests:
    """The analyses a scene asks for; ``None`` means not requested (not run)."""

    modes: ModesAnalysis | None = None
    sweep: SweepAnalysis | None = None
    transient: TransientAnalysis | None = None
    extra: Mapping[str, object] = field(default_factory=dict)


# ----------------------------------------------------------------------------- scene


@dataclass(frozen=True, slots=True)
class Scene:
    """A validated scene: the structure at θ0, optionally its mechanism, and the analyses.

    Build it with :func:`modalink.load_scene` (a :class:`~modalink.assembly.CheckedScene`,
    whose ``at`` gives the elastic model at a crank angle as a new object); never mutate it.
    ``title``, ``description`` and ``source`` are the scene's own free text (``""`` when
    absent), quoted by the report.
    """

    file: str
    title: str
    model: ModelOptions
    materials: Mapping[str, Material]
    sections: Mapping[str, Section]
    nodes: Mapping[int, Vec3]
    elements: tuple[Element, ...]
    supports: tuple[Support, ...] = ()
    guides: tuple[Guide, ...] = ()
    hinges: tuple[Hinge, ...] = ()
    rigid_links: tuple[RigidLink, ...] = ()
    masses: tuple[PointMass, ...] = ()
    loads: tuple[Load, ...] = ()
    damping: Damping = field(default_factory=Damping)
    mechanism: Mechanism | None = None
    analysis: AnalysisRequests = field(default_factory=AnalysisRequests)
    description: str = ""
    source: str = ""

    def element(self, element_id: int) -> Element:
        """The element with id ``element_id``."""
        for e in self.elements:
            if e.id == element_id:
                return e
        raise KeyError(element_id)
