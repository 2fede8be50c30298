"""Immutable results of the rigid-body kinematics: one mechanism position with its rates."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalink.kinematics.rotations import cross
from modalink.vocabulary import FloatArray, frozen

__all__ = ["KinematicState", "MechanismLayout", "NodeBodyMotion"]

IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class MechanismLayout:
    """Which nodes belong to which bodies, and where they are at θ0 (shared by all states).

    Attributes
    ----------
    body_names
        Moving bodies, in scene order (``ground`` is not listed; its index is ``n_bodies``).
    reference0
        θ0 reference points of the bodies, shape ``(n_bodies, 3)``.
    node_ids
        Every node of the scene, ascending; rows of the node arrays of a state.
    node_positions0
        θ0 coordinates, shape ``(n_nodes, 3)``.
    node_body
        The body index used for each node's values (the first body in scene order touching
        it, or ``n_bodies`` (ground) for nodes on no body), shape ``(n_nodes,)``.
    incidence_rows, incidence_bodies
        Every (node row, body index) pair with the body touching the node, node-major.
    """

    body_names: tuple[str, ...]
    reference0: FloatArray
    node_ids: tuple[int, ...]
    node_positions0: FloatArray
    node_body: IntArray
    incidence_rows: IntArray
    incidence_bodies: IntArray

    def __post_init__(self) -> None:
        for name in ("reference0", "node_positions0"):
            object.__setattr__(self, name, frozen(getattr(self, name)))
        for name in ("node_body", "incidence_rows", "incidence_bodies"):
            object.__setattr__(self, name, frozen(getattr(self, name), np.intp))
        object.__setattr__(
            self, "_rows", MappingProxyType({n: k for k, n in enumerate(self.node_ids)})
        )
        object.__setattr__(
            self, "_bodies", MappingProxyType({b: k for k, b in enumerate(self.body_names)})
        )

    @property
    def n_bodies(self) -> int:
        """Number of moving bodies."""
        return len(self.body_names)

    @property
    def rows(self) -> Mapping[int, int]:
        """Node id -> row."""
        rows: Mapping[int, int] = self._rows  # type: ignore[attr-defined]
        return rows

    def row(self, node: int) -> int:
        """The row of node ``node`` (raises ``KeyError`` naming it if unknown)."""
        try:
            return self.rows[node]
        except KeyError:
            raise KeyError(f"node {node} is not in the mechanism's scene") from None

    def body_index(self, body: str) -> int:
        """Index of ``body`` (``n_bodies`` for ``"ground"``)."""
        if body == "ground":
            return self.n_bodies
        bodies: Mapping[str, int] = self._bodies  # type: ignore[attr-defined]
        try:
            return bodies[body]
        except KeyError:
            raise KeyError(
                f"body {body!r} is not in the mechanism (bodies: {', '.join(self.body_names)})"
            ) from None


@dataclass(frozen=True, eq=False)
class NodeBodyMotion:
    """Rigid-body motion of every node for each body touching it (the KED load field).

    For a node shared by two bodies at a revolute joint both rows carry the same translation
    but each body's own rotation rates: the rotational DOFs' "acceleration" of an element end
    is the angular acceleration of the element's body.

    Attributes
    ----------
    nodes
        Node id of each row, shape ``(k,)``.
    bodies
        Body name of each row (``"ground"`` for nodes on no body).
    position, velocity, acceleration
        Translational motion, shape ``(k, 3)`` (m, m/s, m/s²).
    angular_velocity, angular_acceleration
        The body's ω and α (global axes), shape ``(k, 3)``.
    """

    nodes: IntArray
    bodies: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    angular_velocity: FloatArray
    angular_acceleration: FloatArray


@dataclass(frozen=True, eq=False)
class KinematicState:
    """The rigid-body kinematics of a mechanism at one crank angle (all arrays read-only).

    Attributes
    ----------
    theta
        Crank angle θ (rad).
    omega, epsilon
        θ̇ (rad/s) and θ̈ (rad/s²) used for the rates.
    layout
        Node and body bookkeeping, shared by every state of the mechanism.
    origins, origin_velocities, origin_accelerations
        Motion of each moving body's reference point (its nodes' θ0 centroid), ``(n_bodies, 3)``.
    rotations
        ``R_b``, each body's rotation relative to its θ0 pose, ``(n_bodies, 3, 3)``.
    angular_velocities, angular_accelerations
        ω_b and α_b in global axes, ``(n_bodies, 3)``.
    positions, velocities, accelerations
        Node motion, ``(n_nodes, 3)``, rows in ``layout.node_ids`` order.
    sigma_min
        Smallest singular value of the scaled Jacobian Φ_q (driver row included).
    condition
        Its condition number σ_max / σ_min.

    Notes
    -----
    ``sigma_min`` and ``condition`` may be computed on first use (one SVD of the Jacobian's
    triangular factor, cached): a transient asks for them at no step.
    """

    theta: float
    omega: float
    epsilon: float
    layout: MechanismLayout
    origins: FloatArray
    rotations: FloatArray
    origin_velocities: FloatArray
    angular_velocities: FloatArray
    origin_accelerations: FloatArray
    angular_accelerations: FloatArray
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    _conditioning: _Conditioning = field(repr=False)

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of the scaled Jacobian Φ_q (driver row included)."""
        return self._conditioning.values()[0]

    @property
    def condition(self) -> float:
        """Condition number σ_max / σ_min of the scaled Jacobian."""
        return self._conditioning.values()[1]

    def __post_init__(self) -> None:
        for name in (
            "origins",
            "rotations",
            "origin_velocities",
            "angular_velocities",
            "origin_accelerations",
            "angular_accelerations",
            "positions",
            "velocities",
            "accelerations",
        ):
            object.__setattr__(self, name, frozen(getattr(self, name)))

    # ---------------------------------------------------------------- lookups

    @property
    def node_ids(self) -> tuple[int, ...]:
        """Node ids, in row order."""
        return self.layout.node_ids

    @property
    def body_names(self) -> tuple[str, ...]:
        """Moving bodies, in scene order."""
        return self.layout.body_names

    def row(self, node: int) -> int:
        """The row of node ``node`` in :attr:`positions` etc."""
        return self.layout.row(node)

    def position(self, node: int) -> FloatArray:
        """Position of node ``node`` (m), shape ``(3,)``."""
        out: FloatArray = self.positions[self.layout.row(node)]
        return out

    def velocity(self, node: int) -> FloatArray:
        """Velocity of node ``node`` (m/s), shape ``(3,)``."""
        out: FloatArray = self.velocities[self.layout.row(node)]
        return out

    def acceleration(self, node: int) -> FloatArray:
        """Acceleration of node ``node`` (m/s²), shape ``(3,)``."""
        out: FloatArray = self.accelerations[self.layout.row(node)]
        return out

    def _body_rows(self, body: str) -> tuple[int, bool]:
        k = self.layout.body_index(body)
        return k, k == self.layout.n_bodies

    def body_rotation(self, body: str) -> FloatArray:
        """``R_b``: rotation of ``body`` relative to its θ0 pose (identity for ground)."""
        k, ground = self._body_rows(body)
        out: FloatArray = frozen(np.eye(3)) if ground else self.rotations[k]
        return out

    def angular_velocity(self, body: str) -> FloatArray:
        """ω_b of ``body``, global axes (rad/s)."""
        k, ground = self._body_rows(body)
        out: FloatArray = frozen(np.zeros(3)) if ground else self.angular_velocities[k]
        return out

    def angular_acceleration(self, body: str) -> FloatArray:
        """α_b of ``body``, global axes (rad/s²)."""
        k, ground = self._body_rows(body)
        out: FloatArray = frozen(np.zeros(3)) if ground else self.angular_accelerations[k]
        return out

    def node_rotation(self, node: int, body: str | None = None) -> FloatArray:
        """Rotation (relative to θ0) of the frame at ``node``.

        Parameters
        ----------
        node
            Node id.
        body
            The body whose frame is wanted; by default the node's first body (see
            :class:`MechanismLayout`). Nodes shared at revolute joints turn differently with
            each body, so give ``body`` there.
        """
        if body is None:
            k = int(self.layout.node_body[self.layout.row(node)])
            body = "ground" if k == self.layout.n_bodies else self.layout.body_names[k]
        return self.body_rotation(body)

    # ---------------------------------------------------------------- fields

    @classmethod
    def from_bodies(
        cls,
        theta: float,
        omega: float,
        epsilon: float,
        layout: MechanismLayout,
        origins: FloatArray,
        rotations: FloatArray,
        origin_velocities: FloatArray,
        angular_velocities: FloatArray,
        origin_accelerations: FloatArray,
        angular_accelerations: FloatArray,
        sigma_min: float | None = None,
        condition: float | None = None,
        conditioning: Callable[[], tuple[float, float]] | None = None,
    ) -> KinematicState:
        """Build a state from the bodies' motion; the node values follow by rigid motion.

        Parameters
        ----------
        theta, omega, epsilon
            Crank angle (rad) and its first two time derivatives.
        layout
            Node and body bookkeeping.
        origins, rotations, origin_velocities, angular_velocities, origin_accelerations,
        angular_accelerations
            Motion of the moving bodies (see the class attributes).
        sigma_min, condition
            Conditioning of the scaled Jacobian.
        conditioning
            Instead of ``sigma_min`` and ``condition``: a function returning them, called
            on first use.

        Returns
        -------
        KinematicState
        """
        motion = _BodyMotion(
            origins,
            rotations,
            origin_velocities,
            angular_velocities,
            origin_accelerations,
            angular_accelerations,
            layout.reference0,
        )
        x, v, a = motion.points(layout.node_body, layout.node_positions0)
        return cls(
            theta=theta,
            omega=omega,
            epsilon=epsilon,
            layout=layout,
            origins=origins,
            rotations=rotations,
            origin_velocities=origin_velocities,
            angular_velocities=angular_velocities,
            origin_accelerations=origin_accelerations,
            angular_accelerations=angular_accelerations,
            positions=x,
            velocities=v,
            accelerations=a,
            _conditioning=_Conditioning(sigma_min, condition, conditioning),
        )

    def _motion(self) -> _BodyMotion:
        return _BodyMotion(
            self.origins,
            self.rotations,
            self.origin_velocities,
            self.angular_velocities,
            self.origin_accelerations,
            self.angular_accelerations,
            self.layout.reference0,
        )

    def point_motion(
        self, body: str, points0: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration of material points of ``body``.

        Parameters
        ----------
        body
            Body name (or ``"ground"``).
        points0
            The points' θ0 coordinates, shape ``(k, 3)`` or ``(3,)`` (e.g. interior nodes of
            subdivided elements).

        Returns
        -------
        tuple of numpy.ndarray
            Each of the shape of ``points0``.
        """
        x0 = np.asarray(points0, dtype=float)
        k = self.layout.body_index(body)
        bodies = np.full(x0.reshape(-1, 3).shape[0], k, dtype=np.intp)
        x, v, a = self._motion().points(bodies, x0.reshape(-1, 3))
        return x.reshape(x0.shape), v.reshape(x0.shape), a.reshape(x0.shape)

    def node_body_motion(self) -> NodeBodyMotion:
        """Motion of every node for each body touching it (see :class:`NodeBodyMotion`)."""
        lay = self.layout
        rows, bodies = lay.incidence_rows, lay.incidence_bodies
        motion = self._motion()
        x, v, a = motion.points(bodies, lay.node_positions0[rows])
        names = (*lay.body_names, "ground")
        return NodeBodyMotion(
            nodes=frozen(np.asarray(lay.node_ids, dtype=np.intp)[rows], np.intp),
            bodies=tuple(names[b] for b in bodies),
            position=frozen(x),
            velocity=frozen(v),
            acceleration=frozen(a),
            angular_velocity=frozen(motion.w[bodies]),
            angular_acceleration=frozen(motion.alpha[bodies]),
        )

    # ---------------------------------------------------------------- output

    def to_json(self) -> dict[str, Any]:
        """The document of ``modalink kinematics --json`` (docs/cli.md §2.2), plus bodies.

        Returns
        -------
        dict
            ``{"angle_deg", "omega", "epsilon", "nodes": {"1": {"position", "velocity",
            "acceleration"}, ...}, "bodies": {name: {"rotation", "angular_velocity",
            "angular_acceleration"}}, "sigma_min", "condition"}``.
        """
        nodes = {
            str(n): {
                "position": self.positions[k].tolist(),
                "velocity": self.velocities[k].tolist(),
                "acceleration": self.accelerations[k].tolist(),
            }
            for k, n in enumerate(self.layout.node_ids)
        }
        bodies = {
            name: {
                "rotation": self.rotations[k].tolist(),
                "angular_velocity": self.angular_velocities[k].tolist(),
                "angular_acceleration": self.angular_accelerations[k].tolist(),
            }
            for k, name in enumerate(self.layout.body_names)
        }
        return {
            "angle_deg": math.degrees(self.theta),
            "omega": self.omega,
            "epsilon": self.epsilon,
            "nodes": nodes,
            "bodies": bodies,
            "sigma_min": self.sigma_min,
            "condition": self.condition,
        }


class _Conditioning:
    """``(sigma_min, condition)``, given or computed by ``source`` on first use."""

    __slots__ = ("_source", "_values")

    def __init__(
        self,
        sigma_min: float | None,
        condition: float | None,
        source: Callable[[], tuple[float, float]] | None,
    ) -> None:
        if source is None:
            if sigma_min is None or condition is None:
                raise TypeError("give sigma_min and condition, or conditioning")
            self._values: tuple[float, float] | None = (float(sigma_min), float(condition))
        else:
            self._values = None
        self._source = source

    def values(self) -> tuple[float, float]:
        if self._values is None:
            assert self._source is not None
            sigma_min, condition = self._source()
            self._values = (float(sigma_min), float(condition))
            self._source = None
        return self._values


_ZERO_ROW = frozen(np.zeros((1, 3)))
_EYE_BLOCK = frozen(np.eye(3)[None])


class _BodyMotion:
    """Body motion with ``ground`` appended as the last row (index ``n_bodies``)."""

    def __init__(
        self,
        origins: FloatArray,
        rotations: FloatArray,
        origin_velocities: FloatArray,
        angular_velocities: FloatArray,
        origin_accelerations: FloatArray,
        angular_accelerations: FloatArray,
        reference0: FloatArray,
    ) -> None:
        z = _ZERO_ROW
        self.p = np.concatenate([origins, z])
        self.R = np.concatenate([rotations, _EYE_BLOCK])
        self.v = np.concatenate([origin_velocities, z])
        self.w = np.concatenate([angular_velocities, z])
        self.a = np.concatenate([origin_accelerations, z])
        self.alpha = np.concatenate([angular_accelerations, z])
        self.ref = np.concatenate([reference0, z])

    def points(
        self, bodies: IntArray, points0: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Motion of points fixed in the given bodies.

        ``x = p + R (X − P)``, ``v = ṗ + ω × s``, ``a = p̈ + α × s + ω × (ω × s)`` with
        ``s = R (X − P)``.
        """
        s = np.einsum("kij,kj->ki", self.R[bodies], points0 - self.ref[bodies])
        w = self.w[bodies]
        ws = cross(w, s)
        x = self.p[bodies] + s
        vel = self.v[bodies] + ws
        acc = self.a[bodies] + cross(self.alpha[bodies], s) + cross(w, ws)
        return x, vel, acc
