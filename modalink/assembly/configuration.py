"""The elastic model of a scene at one configuration, and its system matrices.

``scene.at(theta)`` gives a :class:`Configuration`: the mesh at that crank angle, the
constraints (the scene's own plus its joints turned into hinges, guides and the locked drive's
clamp, docs/scene-format.md §1.1) and, through :meth:`Configuration.matrices`, K, M and C over
the free DOFs. A configuration is a new frozen object; the scene is never changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from modalink.assembly.assemble import assemble
from modalink.assembly.constraints import (
    ConstraintSet,
    DofMap,
    Transformation,
    build_transformation,
)
from modalink.assembly.mesh import Mesh, build_mesh
from modalink.assembly.singular import check_stiffness
from modalink.exceptions import InputError
from modalink.scene.types import DOF_NAMES, Guide, Hinge, RigidLink, Scene, Support

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = ["Configuration", "SystemMatrices", "configure"]


@dataclass(frozen=True)
class SystemMatrices:
    """K, M (and C) over the free DOFs of a configuration, with the map back to node DOFs.

    Attributes
    ----------
    K, M
        Symmetric CSR matrices ``(n, n)``.
    C
        Damping matrix for the ``none``/``rayleigh`` models, else ``None`` (ratio-fitted and
        modal damping need modes; the time-integration stage builds them).
    T
        ``u = T q``: raw node DOFs from free DOFs.
    dofmap
        Labels of the free DOFs.
    M_raw
        The assembled mass matrix over the raw DOFs (for loads ``Tᵀ M_raw a``).
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix | None
    T: sp.csr_matrix
    dofmap: DofMap
    M_raw: sp.csr_matrix

    @property
    def n(self) -> int:
        """Number of free DOFs."""
        return int(self.K.shape[0])

    @property
    def massless_dofs(self) -> int:
        """Free DOFs with no mass at all (zero rows of M)."""
        nnz_rows = np.diff(abs(self.M).tocsr().indptr)
        row_abs = np.asarray(abs(self.M).sum(axis=1)).ravel()
        return int(np.count_nonzero((nnz_rows == 0) | (row_abs == 0.0)))

    def total_mass(self) -> float:
        """Translational mass of the free structure (kg), from the raw mass matrix."""
        n_nodes = self.dofmap.node_ids.shape[0]
        ux = np.zeros(self.M_raw.shape[0])
        ux[0 : 6 * n_nodes : 6] = 1.0
        return float(ux @ (self.M_raw @ ux))

    def selector(self, node_id: int, dof: str) -> sp.csr_matrix:
        """The row of ``T`` giving a node's global DOF from ``q`` (shape ``(1, n)``)."""
        return self.T[self.dofmap.raw_index(node_id, dof)]

    def gravity_load(self, gravity: NDArray[np.float64] | tuple[float, ...]) -> NDArray:
        """``Tᵀ M_raw g``: the load of a uniform acceleration field ``g`` on the translations."""
        n_nodes = self.dofmap.node_ids.shape[0]
        field_raw = np.zeros(self.M_raw.shape[0])
        for k in range(3):
            field_raw[k : 6 * n_nodes : 6] = gravity[k]
        return np.asarray(self.T.T @ (self.M_raw @ field_raw))


@dataclass(frozen=True)
class Configuration:
    """The elastic model at one configuration.

    Attributes
    ----------
    scene
        The scene it comes from.
    theta
        Crank angle (rad), or ``None`` for a fixed structure.
    mesh
        Nodes and elements at this configuration.
    constraints
        Supports, guides, hinges and rigid links, including those from the joints.
    transformation
        ``u = T q`` and the element DOF map.
    kinematic_state
        The rigid-body kinematics at ``theta`` (``None`` for a fixed structure).
    """

    scene: Scene
    theta: float | None
    mesh: Mesh
    constraints: ConstraintSet
    transformation: Transformation
    kinematic_state: KinematicState | None = None

    @property
    def dofmap(self) -> DofMap:
        """Labels of the free DOFs."""
        return self.transformation.dofmap

    def check(self) -> None:
        """Raise :class:`~modalink.exceptions.SingularSystemError` if K is singular.

        The message describes the free motion (a mechanism or a missing support).
        """
        check_stiffness(self.mesh, self.constraints)

    def matrices(self, check: bool = True) -> SystemMatrices:
        """Assemble K, M (and C) over the free DOFs.

        Parameters
        ----------
        check
            First verify that the reduced stiffness is nonsingular (raises
            :class:`~modalink.exceptions.SingularSystemError` naming the free motion).

        Returns
        -------
        SystemMatrices
        """
        tr = self.transformation
        if check:
            check_stiffness(self.mesh, self.constraints)
        K_raw, M_raw = assemble(
            self.mesh, self.scene.model, tr.element_dofs, tr.dofmap.n_raw, self.scene.masses
        )
        T = tr.T
        K = (T.T @ K_raw @ T).tocsr()
        M = (T.T @ M_raw @ T).tocsr()
        K = ((K + K.T) * 0.5).tocsr()
        M = ((M + M.T) * 0.5).tocsr()
        damping = self.scene.damping
        C: sp.csr_matrix | None
        if damping.kind == "none":
            C = sp.csr_matrix(K.shape)
        elif damping.kind == "rayleigh":
            C = (damping.alpha * M + damping.beta * K).tocsr()
        else:
            C = None
        return SystemMatrices(K=K, M=M, C=C, T=T, dofmap=tr.dofmap, M_raw=M_raw)

    def rigid_acceleration(self) -> NDArray[np.float64]:
        """The rigid-body acceleration field over the raw DOFs (zeros for a fixed structure).

        Translations: each node's acceleration in the rigid mechanism; rotations of every element
        end (the node's own, or a hinged end's): the angular acceleration of the element's body.
        """
        tr = self.transformation
        a = np.zeros(tr.dofmap.n_raw)
        state = self.kinematic_state
        mech = self.scene.mechanism
        if state is None or mech is None:
            return a
        scene_ids = self.mesh.node_ids[: self.mesh.n_scene_nodes]
        acc = np.array([state.acceleration(int(n)) for n in scene_ids])
        n_nodes = self.mesh.n_nodes
        a[: 6 * n_nodes].reshape(n_nodes, 6)[:, :3] = self.mesh.interpolate(acc)
        body_of = mech.body_of_element()
        alpha = {name: np.asarray(state.angular_acceleration(name)) for name in state.body_names}
        per_element = np.array([alpha[body_of[int(p)]] for p in self.mesh.parent])  # (E, 3)
        rot = tr.element_dofs[:, [3, 4, 5, 9, 10, 11]].reshape(-1, 2, 3)
        a[rot] = per_element[:, None, :]
        return a

    def load_vector(self, matrices: SystemMatrices, t: float = 0.0) -> NDArray[np.float64]:
        """The load over the free DOFs: ``Tᵀ [M_raw (g − a_rigid) + R_nodal(t)]``.

        For a mechanism this is the KED load of docs/theory.md §2.2 (gravity plus the rigid-body
        inertia forces at this configuration) plus the scene's nodal loads; for a fixed
        structure, gravity plus the nodal loads.

        Parameters
        ----------
        matrices
            This configuration's matrices (for ``M_raw`` and ``T``).
        t
            Time for the nodal loads' time functions.
        """
        n_nodes = self.mesh.n_nodes
        field = -self.rigid_acceleration()
        field[: 6 * n_nodes].reshape(n_nodes, 6)[:, :3] += np.asarray(self.scene.model.gravity)
        raw = matrices.M_raw @ field + self.nodal_load(t)
        return np.asarray(matrices.T.T @ raw)

    def nodal_load(self, t: float) -> NDArray[np.float64]:
        """The scene's ``[[loads]]`` at time ``t`` over the raw DOFs (global axes)."""
        n_raw = self.transformation.dofmap.n_raw
        r = np.zeros(n_raw)
        for load in self.scene.loads:
            node = self.mesh.index(load.node)
            factor = float(load.time(t))
            r[6 * node : 6 * node + 3] += factor * np.asarray(load.force)
            r[6 * node + 3 : 6 * node + 6] += factor * np.asarray(load.moment)
        return r


def _joint_constraints(
    scene: Scene, rotations: dict[str, NDArray[np.float64]]
) -> tuple[list[Support], list[Guide], list[Hinge], list[RigidLink]]:
    """Turn the mechanism's joints into elastic-model constraints (docs/scene-format.md §1.1)."""
    mech = scene.mechanism
    assert mech is not None
    by_body = {b.name: set(b.elements) for b in mech.bodies}
    supports: list[Support] = []
    guides: list[Guide] = []
    hinges: list[Hinge] = []
    links: list[RigidLink] = []
    eye = np.eye(3)
    for joint in mech.joints:
        first, second = joint.bodies
        frame = rotations.get(first, eye) if first != "ground" else eye
        if joint.type == "revolute" and joint.node is None:
            # two coincident nodes, one per body: the second follows the first, and the
            # second body's elements there rotate freely about the axis
            assert joint.axis is not None
            a, b = joint.nodes
            axis = frame @ np.asarray(joint.axis)
            if joint.name == mech.drive.joint and mech.drive.locked:
                supports += [Support(node=a, fixed=DOF_NAMES)]
                links.append(RigidLink(master=a, slave=b))
                continue
            if first == "ground":
                supports.append(Support(node=a, fixed=DOF_NAMES))
            links.append(RigidLink(master=a, slave=b))
            elems = tuple(e.id for e in scene.elements if b in e.nodes and e.id in by_body[second])
            if elems:
                hinges.append(Hinge(node=b, axis=tuple(axis), elements=elems))
            continue
        if joint.type == "revolute":
            assert joint.node is not None
            assert joint.axis is not None
            if joint.name == mech.drive.joint and mech.drive.locked:
                supports.append(Support(node=joint.node, fixed=DOF_NAMES))
                continue
            axis = frame @ np.asarray(joint.axis)
            moving = first if second == "ground" else second
            elems = tuple(
                e.id for e in scene.elements if joint.node in e.nodes and e.id in by_body[moving]
            )
            if "ground" in joint.bodies:
                # pinned to the ground: the node itself is fixed, the moving body's element
                # ends there rotate about the axis
                supports.append(Support(node=joint.node, fixed=DOF_NAMES))
            hinges.append(Hinge(node=joint.node, axis=tuple(axis), elements=elems))
        else:
            assert joint.direction is not None
            direction = frame @ np.asarray(joint.direction)
            if first != "ground" and second != "ground":
                raise InputError(
                    f"{scene.file}: mechanism.joints: prismatic joint {joint.name!r} between two "
                    "moving bodies is not supported in the elastic model yet"
                )
            guides += [Guide(node=n, direction=tuple(direction)) for n in joint.nodes]
    return supports, guides, hinges, links


def configure(
    scene: Scene, theta: float | None, kinematic_state: KinematicState | None = None
) -> Configuration:
    """Build the elastic model of ``scene`` at crank angle ``theta`` (``CheckedScene.at``)."""
    if scene.mechanism is None:
        if theta is not None:
            raise InputError(
                f"{scene.file}: a crank angle ({math.degrees(theta):g} deg) was given but the "
                "scene has no [mechanism]"
            )
        mesh = build_mesh(scene)
        cons = ConstraintSet(
            supports=scene.supports,
            guides=scene.guides,
            hinges=scene.hinges,
            rigid_links=scene.rigid_links,
        )
        return Configuration(
            scene=scene,
            theta=None,
            mesh=mesh,
            constraints=cons,
            transformation=build_transformation(mesh, cons, scene.file),
        )

    from modalink.kinematics import kinematics

    angle = scene.mechanism.drive.theta0 if theta is None else float(theta)
    if not math.isfinite(angle):
        raise InputError(f"{scene.file}: crank angle must be finite, got {theta!r}")
    if kinematic_state is not None and abs(kinematic_state.theta - angle) > 1e-12 * (
        1.0 + abs(angle)
    ):
        raise InputError(
            f"the kinematic state is at {math.degrees(kinematic_state.theta):g} deg, "
            f"not at the requested {math.degrees(angle):g} deg"
        )
    state = kinematic_state if kinematic_state is not None else kinematics(scene, angle)
    body_of = scene.mechanism.body_of_element()
    rotations = {name: np.asarray(state.body_rotation(name)) for name in state.body_names}
    coords = {nid: np.asarray(state.position(nid)) for nid in scene.nodes}
    element_rotations = {eid: rotations[body_of[eid]] for eid in body_of}
    mesh = build_mesh(scene, coords=coords, element_rotations=element_rotations)
    supports, guides, hinges, links = _joint_constraints(scene, rotations)
    cons = ConstraintSet(
        supports=scene.supports + tuple(supports),
        guides=scene.guides + tuple(guides),
        hinges=scene.hinges + tuple(hinges),
        rigid_links=scene.rigid_links + tuple(links),
    )
    return Configuration(
        scene=scene,
        theta=angle,
        mesh=mesh,
        constraints=cons,
        transformation=build_transformation(mesh, cons, scene.file),
        kinematic_state=state,
    )
