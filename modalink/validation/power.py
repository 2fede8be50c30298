"""The rigid-body drive torque of a one-degree-of-freedom mechanism by the power balance.

For a mechanism of rigid bodies driven through one joint at the crank rate θ̇, the power the
drive supplies equals the rate of change of the kinetic and potential energy less the power of
the applied loads (the power, or virtual-work, method of inverse dynamics; J. J. Uicker,
G. R. Pennock and J. E. Shigley, *Theory of Machines and Mechanisms*, Oxford University
Press, the chapter on dynamic force analysis, method of virtual work: the ideal joints'
reactions do no work)::

    T θ̇ = d/dt(KE) + d/dt(PE) − Σ (F · v + M · ω),  PE = −Σ m g · x.

The kinetic energy is taken from the beam model's own mass: each element's mass matrix ``m_e``
in global axes at the position (:func:`~modalink.assembly.assemble.element_matrices`) and the
point masses, with the rigid velocity field ``v_e = (v_i, ω_b, v_j, ω_b)`` of the element's body
(node velocities, exact along the element because a rigid body's velocity field is affine).
For rigid motion ``d/dt(½ v_eᵀ m_e v_e) = v_eᵀ m_e a_e`` (the element mass reproduces a rigid
body's momentum and angular momentum, whose rates are ``m a_c`` and ``J α + ω × J ω``; the
``ω × J ω`` term is orthogonal to ``ω``), so with ``g_e = (g, 0, g, 0)``::

    T = [Σ_e v_eᵀ m_e (a_e − g_e) + Σ_p (m_p v_p · (a_p − g) + ω · (J_p α)) − P_loads] / θ̇.

This uses the kinematics and the masses alone: no stiffness, no elastic displacement. The
kineto-elastodynamic drive torque (:mod:`modalink.analyses.loads`) tends to it as the links are
made stiffer; the difference is the elastic part, which falls like 1/E.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from modalink.assembly.assemble import element_matrices
from modalink.assembly.configuration import configure
from modalink.assembly.mesh import Mesh
from modalink.exceptions import InputError
from modalink.scene.types import Scene
from modalink.vocabulary import FloatArray

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = ["PowerBalance", "rigid_power_balance"]


@dataclass(frozen=True)
class PowerBalance:
    """The rigid-body power balance at one position (W, and the torque in N m).

    Attributes
    ----------
    kinetic_rate
        d/dt of the kinetic energy.
    potential_rate
        d/dt of the potential energy of gravity, ``−Σ m g · v``.
    load_power
        Power of the nodal loads ``Σ F · v + M · ω``.
    omega
        The crank rate θ̇ (rad/s).
    torque
        The drive torque ``(kinetic_rate + potential_rate − load_power) / omega`` about the
        drive axis, right-handed, on the driven joint's second body.
    """

    kinetic_rate: float
    potential_rate: float
    load_power: float
    omega: float
    torque: float


def rigid_power_balance(
    scene: Scene,
    state: KinematicState,
    t: float = 0.0,
    *,
    element_mass: FloatArray | None = None,
    mesh: Mesh | None = None,
) -> PowerBalance:
    """The drive torque of the rigid mechanism at ``state`` by the power balance (module docs).

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``.
    state
        The rigid kinematics of the position, with a nonzero crank rate.
    t
        Time for the nodal loads' time functions.
    element_mass, mesh
        The ``(E, 12, 12)`` element masses in global axes at the position and the scene's mesh
        (its topology: element ends, parents, interpolation), both or neither; by default both
        come from a fresh assembly at the position (``configure``).

    Returns
    -------
    PowerBalance

    Raises
    ------
    InputError
        If the scene has no mechanism or the crank rate is zero (the torque is then undefined
        by the power balance).
    """
    mech = scene.mechanism
    if mech is None:
        raise InputError(f"{scene.file}: the power balance needs a [mechanism]")
    if state.omega == 0.0 or not np.isfinite(state.omega):
        raise InputError(
            f"{scene.file}: the power balance needs a nonzero crank rate, got {state.omega!r}"
        )
    if element_mass is None or mesh is None:
        mesh = configure(scene, state.theta, kinematic_state=state).mesh
        _, m_e, _ = element_matrices(mesh, scene.model)
    else:
        m_e = np.asarray(element_mass)
    names = list(state.layout.body_names)
    body_of = mech.body_of_element()
    nb = len(names)
    index = {name: k for k, name in enumerate(names)}
    elem_body = np.array(
        [index.get(body_of.get(int(p), "ground"), nb) for p in mesh.parent], dtype=np.int64
    )
    w = np.zeros((nb + 1, 3))
    w[:nb] = state.angular_velocities
    alpha = np.zeros((nb + 1, 3))
    alpha[:nb] = state.angular_accelerations
    v_n = mesh.interpolate(np.asarray(state.velocities))
    a_n = mesh.interpolate(np.asarray(state.accelerations))
    g = np.asarray(scene.model.gravity, dtype=float)
    i, j = mesh.conn[:, 0], mesh.conn[:, 1]
    v_e = np.concatenate([v_n[i], w[elem_body], v_n[j], w[elem_body]], axis=1)
    a_e = np.concatenate([a_n[i], alpha[elem_body], a_n[j], alpha[elem_body]], axis=1)
    g_e = np.zeros_like(a_e)
    g_e[:, 0:3] = g
    g_e[:, 6:9] = g
    kinetic = float(np.einsum("ei,eij,ej->", v_e, m_e, a_e))
    potential = -float(np.einsum("ei,eij,ej->", v_e, m_e, g_e))
    node_body = _node_bodies(scene, mesh, elem_body, index, nb)
    for pm in scene.masses:
        n = mesh.index(pm.node)
        b = node_body[n]
        kinetic += pm.mass * float(v_n[n] @ a_n[n])
        kinetic += float(w[b] @ (np.asarray(pm.inertia) * alpha[b]))
        potential -= pm.mass * float(v_n[n] @ g)
    load = 0.0
    for ld in scene.loads:
        n = mesh.index(ld.node)
        f = float(ld.time(t))
        load += f * (float(np.dot(ld.force, v_n[n])) + float(np.dot(ld.moment, w[node_body[n]])))
    omega = float(state.omega)
    return PowerBalance(
        kinetic_rate=kinetic,
        potential_rate=potential,
        load_power=load,
        omega=omega,
        torque=(kinetic + potential - load) / omega,
    )


def _node_bodies(
    scene: Scene, mesh: Mesh, elem_body: NDArray[np.int64], index: dict[str, int], nb: int
) -> NDArray[np.int64]:
    """The body whose rotation each node's rotational DOFs follow (``nb``: the ground).

    A node inside a body turns with it. At a revolute joint the elastic model hinges the second
    body's element ends, so the node turns with the first body; a joint to the ground (and a
    locked drive) fixes the node. The second node of a two-node joint follows the first by a
    rigid link.
    """
    assert scene.mechanism is not None
    out = np.full(mesh.n_nodes, nb, dtype=np.int64)
    for end in (1, 0):
        out[mesh.conn[:, end]] = elem_body
    for joint in scene.mechanism.joints:
        if joint.type != "revolute":
            continue
        first = joint.bodies[0]
        body = nb if "ground" in joint.bodies else index[first]
        for node in (joint.node,) if joint.node is not None else joint.nodes:
            out[mesh.index(node)] = body
    return out
