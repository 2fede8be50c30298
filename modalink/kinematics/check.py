"""Assembly and mobility checks of a scene's mechanism at θ0 (run by ``modalink.load_scene``)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from modalink.exceptions import SceneError
from modalink.kinematics.constraints import (
    ConstraintStructure,
    build_constraints,
    revolute_nodes,
)
from modalink.scene.types import Scene

__all__ = ["ASSEMBLY_TOLERANCE", "RANK_TOLERANCE", "check_assembly"]

#: Largest joint violation accepted at θ0, relative to the characteristic length L.
ASSEMBLY_TOLERANCE = 1e-8
#: Relative singular-value cutoff for the rank of the scaled Jacobian in the mobility count.
RANK_TOLERANCE = 1e-8


def check_assembly(scene: Scene) -> None:
    """Check that the scene's coordinates assemble its mechanism, with one degree of freedom.

    At θ0 (the scene's coordinates): every revolute joint's two nodes coincide (trivially so
    for a shared node), every prismatic joint's contact nodes lie on one line along its
    direction, and the scaled constraint Jacobian (:mod:`modalink.kinematics.constraints`)
    leaves exactly one motion free, which the drive controls: the loop-closure Jacobian has
    rank ``n − 1`` and, with the driver row, full column rank ``n``. Ranks count singular
    values above ``RANK_TOLERANCE · σ_max``; violations above ``ASSEMBLY_TOLERANCE · L`` fail.

    Parameters
    ----------
    scene
        A scene; without a ``[mechanism]`` there is nothing to check.

    Raises
    ------
    SceneError
        Naming the joint (``mechanism.joints[k]``) and the size of the violation in m, or
        describing the free motions (``mechanism.joints``) or the idle drive
        (``mechanism.drive``).
    """
    mech = scene.mechanism
    if mech is None:
        return
    cs = build_constraints(scene)
    tol = ASSEMBLY_TOLERANCE * cs.length
    nodes = scene.nodes
    for k, joint in enumerate(mech.joints):
        key = f"mechanism.joints[{k}]"
        if joint.type == "revolute":
            na, nb = revolute_nodes(joint.node, joint.nodes)
            gap = float(np.linalg.norm(np.subtract(nodes[na], nodes[nb])))
            if gap > tol:
                raise SceneError(
                    scene.file,
                    key,
                    f"joint {joint.name!r} is violated by {gap:.3g} m at theta0: node {na} "
                    f"(body {joint.bodies[0]!r}) and node {nb} (body {joint.bodies[1]!r}) "
                    f"must coincide but are {gap:.6g} m apart",
                )
        else:
            assert joint.direction is not None
            d = np.asarray(joint.direction, dtype=float)
            x0 = np.asarray(nodes[joint.nodes[0]], dtype=float)
            for n in joint.nodes[1:]:
                r = np.asarray(nodes[n], dtype=float) - x0
                off = float(np.linalg.norm(r - (r @ d) * d))
                if off > tol:
                    raise SceneError(
                        scene.file,
                        key,
                        f"joint {joint.name!r} is violated by {off:.3g} m at theta0: contact "
                        f"node {n} is {off:.6g} m off the line through node {joint.nodes[0]} "
                        f"along direction {list(joint.direction)}",
                    )
    _check_mobility(scene, cs)


def _moving_bodies(cs: ConstraintStructure, null: NDArray[np.float64]) -> str:
    """The bodies that a set of null vectors (columns) moves, in words."""
    amount = np.linalg.norm(null.reshape(cs.n_bodies, 6, -1), axis=(1, 2))
    names = [cs.body_names[b] for b in np.flatnonzero(amount > 1e-6)]
    return ", ".join(repr(n) for n in names) or "none"


def _check_mobility(scene: Scene, cs: ConstraintStructure) -> None:
    mech = scene.mechanism
    assert mech is not None
    n = cs.n_coordinates
    p0 = np.array(cs.reference0)
    R0 = np.broadcast_to(np.eye(3), (cs.n_bodies, 3, 3)).copy()
    J = cs.evaluate(p0, R0, cs.theta0).jacobian
    assert J is not None
    _, s_all, vt = np.linalg.svd(J)
    s_loop = np.linalg.svd(J[:-1], compute_uv=False)
    scale = float(max(s_all[0], 1.0))
    rank_all = int(np.count_nonzero(s_all > RANK_TOLERANCE * scale))
    rank_loop = int(np.count_nonzero(s_loop > RANK_TOLERANCE * scale))
    dof = n - rank_loop
    if dof == 0:
        raise SceneError(
            scene.file,
            "mechanism.joints",
            f"the mechanism has 0 degrees of freedom at theta0 (its joints lock it; expected "
            f"exactly 1, the drive {mech.drive.joint!r}): check that the revolute axes of each "
            "closed loop are consistent (parallel for a planar loop) and that prismatic "
            "directions lie in the plane of motion",
        )
    free = n - rank_all
    if free > 0:
        motion = _moving_bodies(cs, vt[rank_all:].T)
        if rank_all == rank_loop:
            raise SceneError(
                scene.file,
                "mechanism.drive",
                f"the drive joint {mech.drive.joint!r} does not control the mechanism at "
                f"theta0: the mechanism's free motion (moving bodies {motion}) leaves it "
                "still (a toggle position at theta0, or a drive on a joint outside the moving "
                "chain)",
            )
        raise SceneError(
            scene.file,
            "mechanism.joints",
            f"the mechanism has {dof} degrees of freedom at theta0, but the drive "
            f"{mech.drive.joint!r} fixes only one: {free} free motion(s) remain, moving bodies "
            f"{motion}; add the joints that hold them",
        )
