"""Joint forces and the drive torque of a moving mechanism, recovered at every time step.

In the kineto-elastodynamic model the load ``R = Tᵀ M_raw (g − a_rigid)`` already carries
gravity and the rigid-body inertia, so the dynamic end forces of each element, in global axes,

    f_e = k_e u_e + c_e u̇_e + m_e (ü_e + a_rigid,e − g_e),

are the full forces that the element's end nodes exert on it (``u_e`` the element's raw end
displacements ``T(θ) U``, ``c_e = α m_e + β k_e`` for Rayleigh damping, ``a_rigid,e`` the
rigid accelerations of the end nodes and ``α_b`` of the element's body on the rotations,
``g_e = (g, 0, g, 0)``). The force that a joint's first body exerts on its second at the joint
node is then the sum of the second body's element end forces there (translations), and the
moment the sum of their end moments (about the axes the joint does not release; about a
released hinge axis it vanishes). For a joint to the ground the point masses and nodal loads at
the joint nodes belong to the moving body and are added to its side; between two moving bodies
they belong to the first body (as the node's motion does in the assembly), so the two sides at a
node differ by the node's own inertia and load. A prismatic joint's force is the sum over its
contact nodes, its moment taken about their mean. The drive torque is the component along the
drive axis of the moment on the driven joint's second body (the locked drive is a clamp in the
elastic model, so it carries it); it is recorded only for a locked drive.

Offline (:func:`load_recovery`): per joint the element ends, nodes and signs. Online
(:meth:`LoadRecovery.at`): the element matrices of the position, three products with ``T(θ)``
and a few einsums and bincounts; no Python loop over elements. Modal damping has no element
form: its damping forces are left out (the recovery says so in :attr:`LoadRecovery.note`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from modalink.assembly.mesh import build_mesh
from modalink.assembly.parametric import ParametricModel
from modalink.exceptions import InputError
from modalink.scene.types import Scene
from modalink.validation.power import rigid_power_balance
from modalink.vocabulary import FloatArray, frozen

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = ["LoadRecorder", "LoadRecovery", "StepLoads", "load_recovery"]

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class StepLoads:
    """The loads of one step.

    Attributes
    ----------
    forces
        ``(J, 3)`` force on each joint's second body from its first (N, global axes).
    moments
        ``(J, 3)`` moment on the second body (N m, global axes; about the joint node, or the
        mean of a prismatic joint's contact nodes).
    drive_torque
        The moment about the drive axis on the driven body (N m), ``nan`` for an unlocked drive.
    rigid_torque
        The rigid-body drive torque by the power balance, ``nan`` unless asked for.
    """

    forces: FloatArray
    moments: FloatArray
    drive_torque: float
    rigid_torque: float = float("nan")


@dataclass(frozen=True, eq=False)
class LoadRecovery:
    """The offline plan of the joint-force recovery of one scene (module docs).

    Attributes
    ----------
    scene
        The mechanism scene.
    joints
        The joint names, in the scene's order.
    note
        What the recovery leaves out (modal damping forces), else empty.
    """

    scene: Scene
    joints: tuple[str, ...]
    note: str
    _model: ParametricModel
    _plan: dict[str, Any]

    def end_forces(
        self, state: KinematicState, u: FloatArray, v: FloatArray, a: FloatArray
    ) -> FloatArray:
        """``(E, 12)`` end forces ``f_e`` of every mesh element in global axes (module docs).

        Parameters
        ----------
        state
            The rigid kinematics of the position.
        u, v, a
            The elastic displacement, velocity and acceleration over the free DOFs.
        """
        return self._forces(state, u, v, a, self._model.element_matrices(state))[0]

    def _forces(
        self,
        state: KinematicState,
        u: FloatArray,
        v: FloatArray,
        a: FloatArray,
        mats: tuple[FloatArray, FloatArray, NDArray[Any]],
    ) -> tuple[FloatArray, FloatArray]:
        """The end forces and the raw ``T(θ) [U, U̇, Ü]`` (``(n_raw, 3)``)."""
        p = self._plan
        k, m, edofs = mats
        raw = self._model.raw_displacements(state, np.column_stack([u, v, a]))
        ue = raw[edofs]  # (E, 12, 3)
        conn = p["conn"]
        acc = p["interpolate"](np.asarray(state.accelerations))
        ab = self._alpha(state)[p["elem_body"]]
        rigid = np.concatenate([acc[conn[:, 0]], ab, acc[conn[:, 1]], ab], axis=1)
        rigid[:, 0:3] -= p["gravity"]
        rigid[:, 6:9] -= p["gravity"]
        c_m, c_k = p["rayleigh"]
        elastic = ue[:, :, 0] + c_k * ue[:, :, 1]
        inertial = ue[:, :, 2] + c_m * ue[:, :, 1] + rigid
        out: FloatArray = np.einsum("eij,ej->ei", k, elastic) + np.einsum("eij,ej->ei", m, inertial)
        return out, raw

    def _alpha(self, state: KinematicState) -> FloatArray:
        """Each body's angular acceleration, and zero for the ground last."""
        nb = self._plan["n_bodies"]
        alpha = np.zeros((nb + 1, 3))
        alpha[:nb] = state.angular_accelerations
        return alpha

    def at(
        self,
        state: KinematicState,
        t: float,
        u: FloatArray,
        v: FloatArray,
        a: FloatArray,
        rigid: bool = False,
    ) -> StepLoads:
        """The joint forces, moments and drive torque at one step.

        Parameters
        ----------
        state
            The rigid kinematics at time ``t``.
        t
            Time (for the nodal loads).
        u, v, a
            The elastic displacement, velocity and acceleration over the free DOFs.
        rigid
            Also the rigid-body drive torque by the power balance
            (:func:`~modalink.validation.power.rigid_power_balance`, on the same element
            masses; it needs a nonzero crank rate).

        Returns
        -------
        StepLoads
        """
        p = self._plan
        mats = self._model.element_matrices(state)
        f_all, raw = self._forces(state, u, v, a, mats)
        f = f_all.reshape(-1, 2, 6)
        ends = f[p["end_elem"], p["end_slot"]]  # (P, 6)
        n_j = len(self.joints)
        forces = _sum_rows(p["end_joint"], ends[:, :3], n_j)
        x = p["interpolate"](np.asarray(state.positions))
        ref = _mean_rows(p["ref_joint"], x[p["ref_node"]], n_j)
        arm = x[p["end_node"]] - ref[p["end_joint"]]
        moments = _sum_rows(p["end_joint"], ends[:, 3:] + np.cross(arm, ends[:, :3]), n_j)
        if p["shares"]:
            acc = p["interpolate"](np.asarray(state.accelerations))
            alpha = self._alpha(state)
            c_m = p["rayleigh"][0]
            # the point mass's elastic inertia and mass-proportional damping, as in M_raw
            node_rate = raw[:, 2] + c_m * raw[:, 1]
            g = p["gravity"]
            for j, node, body, mass, inertia, loads in p["shares"]:  # the few joint nodes
                lin = mass * (node_rate[6 * node : 6 * node + 3] + acc[node] - g)
                rot = inertia * (node_rate[6 * node + 3 : 6 * node + 6] + alpha[body])
                for force, moment, fn in loads:
                    s = float(fn(t))
                    lin = lin - s * force
                    rot = rot - s * moment
                forces[j] += lin
                moments[j] += rot + np.cross(x[node] - ref[j], lin)
        forces *= p["sign"][:, None]
        moments *= p["sign"][:, None]
        torque = float("nan")
        if p["drive"] is not None:
            j, frame, axis0 = p["drive"]
            rot_b = np.eye(3) if frame is None else np.asarray(state.rotations[frame])
            torque = float((rot_b @ axis0) @ moments[j])
        rigid_torque = float("nan")
        if rigid:
            rigid_torque = rigid_power_balance(
                self.scene, state, t, element_mass=mats[1], mesh=p["mesh"]
            ).torque
        return StepLoads(
            forces=forces, moments=moments, drive_torque=torque, rigid_torque=rigid_torque
        )


def _sum_rows(group: IntArray, rows: FloatArray, n: int) -> FloatArray:
    """Sum ``rows`` (``(P, 3)``) by ``group`` into ``(n, 3)``."""
    return np.stack([np.bincount(group, rows[:, c], minlength=n) for c in range(3)], axis=1)


def _mean_rows(group: IntArray, rows: FloatArray, n: int) -> FloatArray:
    count = np.bincount(group, minlength=n).astype(float)
    return _sum_rows(group, rows, n) / np.maximum(count, 1.0)[:, None]


def load_recovery(
    scene: Scene, model: ParametricModel, rayleigh: tuple[float, float] | None = (0.0, 0.0)
) -> LoadRecovery:
    """Plan the recovery of the joint forces and the drive torque of a mechanism (offline).

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``.
    model
        Its parametric elastic model (:func:`~modalink.assembly.parametric.parametric_model`).
    rayleigh
        The Rayleigh coefficients ``(α, β)`` of the damping actually used (``C = α M + β K``,
        element by element), or ``None`` for modal damping (then left out, with a note).

    Returns
    -------
    LoadRecovery

    Raises
    ------
    InputError
        If the scene has no mechanism.
    """
    mech = scene.mechanism
    if mech is None:
        raise InputError(f"{scene.file}: joint forces need a [mechanism]")
    mesh = build_mesh(scene)
    names = tuple(b.name for b in mech.bodies if b.name != "ground")
    index = {name: k for k, name in enumerate(names)}
    nb = len(names)
    body_of = mech.body_of_element()
    elem_body = np.array(
        [index.get(body_of.get(int(q), "ground"), nb) for q in mesh.parent], dtype=np.int64
    )
    conn = np.asarray(mesh.conn, dtype=np.int64)
    end_elem: list[IntArray] = []
    end_slot: list[IntArray] = []
    end_joint: list[IntArray] = []
    ref_joint: list[int] = []
    ref_node: list[int] = []
    shares: list[tuple[Any, ...]] = []
    sign = np.ones(len(mech.joints))
    for j, joint in enumerate(mech.joints):
        first, second = joint.bodies
        side, sgn = (second, 1.0) if second != "ground" else (first, -1.0)
        sign[j] = sgn
        if joint.type == "prismatic":
            nodes = list(joint.nodes)
        elif joint.node is not None:
            nodes = [joint.node]
        else:  # two coincident nodes: the first body's, then the second's
            nodes = [joint.nodes[1] if side == second else joint.nodes[0]]
        b = index[side]
        for node_id in nodes:
            n = mesh.index(node_id)
            ref_joint.append(j)
            ref_node.append(n)
            for slot in (0, 1):
                hit = np.flatnonzero((conn[:, slot] == n) & (elem_body == b))
                end_elem.append(hit)
                end_slot.append(np.full(hit.size, slot, dtype=np.int64))
                end_joint.append(np.full(hit.size, j, dtype=np.int64))
            if "ground" in joint.bodies:
                mass = sum(pm.mass for pm in scene.masses if pm.node == node_id)
                inertia = sum(
                    (np.asarray(pm.inertia, float) for pm in scene.masses if pm.node == node_id),
                    np.zeros(3),
                )
                loads = [
                    (np.asarray(ld.force, float), np.asarray(ld.moment, float), ld.time)
                    for ld in scene.loads
                    if ld.node == node_id
                ]
                # a revolute joint to the ground fixes the node: its rotation is the ground's
                turns = nb if joint.type == "revolute" else b
                if mass or np.any(inertia) or loads:
                    shares.append((j, n, turns, float(mass), inertia, loads))
    drive = None
    dj = mech.joint(mech.drive.joint)
    if mech.drive.locked and dj.axis is not None:
        first = dj.bodies[0]
        frame = None if first == "ground" else index[first]
        axis0 = np.asarray(dj.axis, float) / np.linalg.norm(dj.axis)
        # moments are on the second body; for a drive whose second body is the ground the
        # recovered moment (sign −1) is already the one on the ground
        drive = ([k for k, jt in enumerate(mech.joints) if jt.name == dj.name][0], frame, axis0)
    note = ""
    if rayleigh is None:
        rayleigh = (0.0, 0.0)
        note = "modal damping has no element form: the joint forces leave its forces out"
    plan: dict[str, Any] = {
        "n_bodies": nb,
        "elem_body": elem_body,
        "conn": conn,
        "interpolate": mesh.interpolate,
        "mesh": mesh,
        "gravity": np.asarray(scene.model.gravity, dtype=float),
        "rayleigh": rayleigh,
        "end_elem": np.concatenate(end_elem) if end_elem else np.zeros(0, np.int64),
        "end_slot": np.concatenate(end_slot) if end_slot else np.zeros(0, np.int64),
        "end_joint": np.concatenate(end_joint) if end_joint else np.zeros(0, np.int64),
        "ref_joint": np.asarray(ref_joint, dtype=np.int64),
        "ref_node": np.asarray(ref_node, dtype=np.int64),
        "shares": shares,
        "sign": sign,
        "drive": drive,
    }
    plan["end_node"] = conn[plan["end_elem"], plan["end_slot"]]
    return LoadRecovery(
        scene=scene,
        joints=tuple(jt.name for jt in mech.joints),
        note=note,
        _model=model,
        _plan=plan,
    )


class LoadRecorder:
    """Collects :class:`StepLoads` over a run through the steppers' ``observe`` hook.

    The one mutable object of the recovery: it lives for one integration and hands its arrays
    over, read-only, in :meth:`results`. ``state_at(t)`` gives the kinematic state of the step
    (the stepper's own, solved for its matrices).

    Parameters
    ----------
    recovery
        The plan.
    state_at
        ``t -> KinematicState`` of the step at time ``t``.
    n_steps
        Number of steps (the recorder holds ``n_steps + 1`` rows).
    rigid
        Also record the rigid-body drive torque of the power balance at every step.
    """

    def __init__(
        self,
        recovery: LoadRecovery,
        state_at: Callable[[float], KinematicState],
        n_steps: int,
        rigid: bool = True,
    ) -> None:
        self.recovery = recovery
        self.state_at = state_at
        n_j = len(recovery.joints)
        self.forces = np.full((n_steps + 1, n_j, 3), np.nan)
        self.moments = np.full((n_steps + 1, n_j, 3), np.nan)
        self.torque = np.full(n_steps + 1, np.nan)
        self.rigid_torque = np.full(n_steps + 1, np.nan)
        self.theta = np.full(n_steps + 1, np.nan)
        self.rigid = rigid

    def __call__(self, step: int, t: float, u: FloatArray, v: FloatArray, a: FloatArray) -> None:
        """Record the loads of ``step`` (the :data:`~modalink.solvers.time.varying.Observer`)."""
        state = self.state_at(t)
        loads = self.recovery.at(state, t, u, v, a, rigid=self.rigid and state.omega != 0.0)
        self.forces[step] = loads.forces
        self.moments[step] = loads.moments
        self.torque[step] = loads.drive_torque
        self.rigid_torque[step] = loads.rigid_torque
        self.theta[step] = state.theta

    def results(self) -> dict[str, Any]:
        """The recorded arrays, read-only.

        ``drive_torque`` and ``rigid_drive_torque`` (``None`` for an unlocked drive),
        ``joint_forces`` and ``joint_moments`` (joint -> ``(n + 1, 3)``) and ``theta``.
        """
        locked = self.recovery._plan["drive"] is not None
        return {
            "drive_torque": frozen(self.torque) if locked else None,
            "rigid_drive_torque": frozen(self.rigid_torque) if locked and self.rigid else None,
            "joint_forces": {
                name: frozen(self.forces[:, j]) for j, name in enumerate(self.recovery.joints)
            },
            "joint_moments": {
                name: frozen(self.moments[:, j]) for j, name in enumerate(self.recovery.joints)
            },
            "theta": frozen(self.theta),
        }
