"""Detect a singular reduced stiffness (a mechanism, a missing support) before any solve.

A beam element's stiffness vanishes exactly on its six rigid-body motions, so ``K_q`` is
singular exactly when some motion of the free DOFs moves every element rigidly. Elements that
share a node without a hinge between them must then share one rigid motion: they form a rigid
*cluster* (found by union-find). What remains is a small problem with six unknowns per
cluster — its translation and rotation — and one block of constraint rows per hinge (equal
translation at the node, equal rotation except about the axis), support, guide and rigid link.
Its null space is exactly the null space of ``K_q``, and its entries are pure geometry of order
one, so unlike ``K`` (condition number ~ n⁴ for n elements in a chain) it is well conditioned:
a fine mesh is never mistaken for a mechanism.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from modalink.assembly.constraints import ConstraintSet
from modalink.assembly.mesh import Mesh
from modalink.exceptions import SingularSystemError
from modalink.scene.types import DOF_NAMES

__all__ = ["FreeMotions", "check_stiffness", "free_motions"]

#: Singular values of the (order-one) cluster constraint matrix below this are zero.
NULL_TOLERANCE = 1e-9
_DENSE_LIMIT = 3000


@dataclass(frozen=True)
class FreeMotions:
    """Motions that deform no element.

    Attributes
    ----------
    node_motions
        ``(k, N, 6)``: per free motion, each mesh node's translation (m per unit motion) and
        rotation.
    cluster_nodes
        Node indices of every rigid cluster.
    cluster_motion
        ``(k, n_clusters)``: how much each cluster moves in each free motion (0 = at rest).
    cluster_params
        ``(k, n_clusters, 6)``: each cluster's translation at its centre and its rotation.
    centres
        ``(n_clusters, 3)`` reference points of the clusters.
    orphan
        Per cluster, whether it is a node with no unreleased element (its own DOFs).
    """

    node_motions: NDArray[np.float64]
    cluster_nodes: tuple[tuple[int, ...], ...]
    cluster_motion: NDArray[np.float64]
    cluster_params: NDArray[np.float64]
    centres: NDArray[np.float64]
    orphan: tuple[bool, ...]

    @property
    def count(self) -> int:
        """Number of independent free motions."""
        return int(self.node_motions.shape[0])


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, a: int) -> int:
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


def _perp(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Two unit vectors perpendicular to ``a`` (rows)."""
    return np.asarray(scipy.linalg.null_space(a[None, :]).T)


def free_motions(mesh: Mesh, constraints: ConstraintSet) -> FreeMotions:
    """The motions of a constrained mesh that deform no element.

    Parameters
    ----------
    mesh
        The mesh.
    constraints
        Its supports, guides, hinges and rigid links.

    Returns
    -------
    FreeMotions
        Empty (``count == 0``) when the reduced stiffness is nonsingular.
    """
    n_nodes, n_el = mesh.n_nodes, mesh.n_elements
    hinged: dict[tuple[int, int], NDArray[np.float64]] = {}
    for h in constraints.hinges:
        for eid in h.elements:
            hinged[mesh.element_end(eid, h.node)] = np.asarray(h.axis, dtype=float)
    # Union elements that share a node where neither end is released.
    uf = _UnionFind(n_el + n_nodes)  # element e -> e, node n's own motion -> n_el + n
    for e in range(n_el):
        for end in (0, 1):
            if (e, end) not in hinged:
                uf.union(n_el + int(mesh.conn[e, end]), e)
    roots: dict[int, int] = {}
    owner = np.empty(n_nodes, dtype=np.int64)
    for n in range(n_nodes):
        owner[n] = roots.setdefault(uf.find(n_el + n), len(roots))
    elem_cluster = np.array([roots.setdefault(uf.find(e), len(roots)) for e in range(n_el)])
    n_cl = len(roots)
    members: list[set[int]] = [set() for _ in range(n_cl)]
    has_element = [False] * n_cl
    for e in range(n_el):
        members[elem_cluster[e]].update(int(i) for i in mesh.conn[e])
        has_element[elem_cluster[e]] = True
    for n in range(n_nodes):
        members[owner[n]].add(n)
    scale = max(float(np.ptp(mesh.coords, axis=0).max()), float(mesh.lengths().max()))
    centre = np.array([mesh.coords[sorted(m)].mean(axis=0) for m in members])

    def motion_at(cluster: int, node: int) -> NDArray[np.float64]:
        """6 × 6n_cl block rows: (u/scale, θ) of ``cluster``'s rigid motion at ``node``."""
        d = (mesh.coords[node] - centre[cluster]) / scale
        skew = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        block = np.zeros((6, 6 * n_cl))
        c = 6 * cluster
        block[:3, c : c + 3] = np.eye(3)
        block[:3, c + 3 : c + 6] = -skew  # w × d = -d × w
        block[3:, c + 3 : c + 6] = np.eye(3)
        return block

    rows: list[NDArray[np.float64]] = []
    for (e, end), axis in hinged.items():
        node = int(mesh.conn[e, end])
        diff = motion_at(int(elem_cluster[e]), node) - motion_at(int(owner[node]), node)
        rows.append(diff[:3])
        rows.append(_perp(axis) @ diff[3:])
    for sup in constraints.supports:
        node = mesh.index(sup.node)
        idx = [DOF_NAMES.index(d) for d in sup.fixed]
        rows.append(motion_at(int(owner[node]), node)[idx])
    for g in constraints.guides:
        node = mesh.index(g.node)
        rows.append(_perp(np.asarray(g.direction)) @ motion_at(int(owner[node]), node)[:3])
    for link in constraints.rigid_links:
        slave, master = mesh.index(link.slave), mesh.index(link.master)
        rows.append(motion_at(int(owner[slave]), slave) - motion_at(int(owner[master]), slave))
    C = np.vstack(rows) if rows else np.zeros((0, 6 * n_cl))
    basis = _null_space(C)
    if basis.shape[1]:
        # Localise: pivoted QR picks the clusters' DOFs that carry each motion.
        _, _, piv = scipy.linalg.qr(basis.T, pivoting=True, mode="economic")
        basis = basis @ np.linalg.inv(basis[piv[: basis.shape[1]]])
        basis /= np.abs(basis).max(axis=0, keepdims=True)
    k = basis.shape[1]
    node_motions = np.zeros((k, n_nodes, 6))
    for n in range(n_nodes):
        block = motion_at(int(owner[n]), n)
        node_motions[:, n, :] = (block @ basis).T
    node_motions[:, :, :3] *= scale
    cl = basis.reshape(n_cl, 6, k)
    cluster_motion = np.linalg.norm(cl, axis=1).T
    params = np.transpose(cl, (2, 0, 1)).copy()
    params[:, :, :3] *= scale
    return FreeMotions(
        node_motions=node_motions,
        cluster_nodes=tuple(tuple(sorted(m)) for m in members),
        cluster_motion=cluster_motion,
        cluster_params=params,
        centres=centre,
        orphan=tuple(not h for h in has_element),
    )


def _null_space(C: NDArray[np.float64]) -> NDArray[np.float64]:
    n = C.shape[1]
    if n <= _DENSE_LIMIT or C.shape[0] == 0:
        if C.shape[0] == 0:
            return np.eye(n)
        _, sv, vt = scipy.linalg.svd(C, full_matrices=True)
        sv_all = np.zeros(n)
        sv_all[: len(sv)] = sv
        return np.asarray(vt.T[:, sv_all < NULL_TOLERANCE])
    Cs = sp.csr_matrix(C)
    gram = (Cs.T @ Cs).tocsc()
    tol = NULL_TOLERANCE**2
    lu = spla.splu((gram + tol * sp.eye(n)).tocsc())
    op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    w, v = spla.eigsh(gram, k=min(24, n - 2), sigma=-tol, OPinv=op, which="LM", v0=np.ones(n))
    return np.asarray(v[:, w < tol])


def _ranges(ids: Sequence[int]) -> str:
    ids = sorted(set(ids))
    parts: list[str] = []
    start = prev = ids[0]
    for i in [*ids[1:], None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        parts.append(f"{start}" if start == prev else f"{start}–{prev}")
        if i is not None:
            start = prev = i
    return ", ".join(parts)


def _fmt_vec(v: NDArray[np.float64]) -> str:
    v = np.where(np.abs(v) < 1e-9, 0.0, v)
    return "[" + ", ".join(f"{c:.4g}" for c in v) + "]"


def _describe(mesh: Mesh, motions: FreeMotions, k: int) -> str:
    moving = np.flatnonzero(motions.cluster_motion[k] > 1e-9)
    nodes = sorted({n for c in moving for n in motions.cluster_nodes[c]})
    ids = [int(mesh.node_ids[n]) for n in nodes if n < mesh.n_scene_nodes] or [
        int(mesh.node_ids[n]) for n in nodes
    ]
    who = f"nodes {_ranges(ids)}" if len(ids) > 1 else f"node {ids[0]}"
    c = int(moving[0])
    t, w = motions.cluster_params[k, c, :3], motions.cluster_params[k, c, 3:]
    x0 = motions.centres[c]
    length = max(float(np.ptp(mesh.coords, axis=0).max()), 1e-300)
    size = float(np.linalg.norm(t)) + length * float(np.linalg.norm(w))
    for other in moving[1:]:
        # the same rigid motion seen from x0? (t_o + w_o × (x0 − c_o), w_o)
        t_o, w_o = motions.cluster_params[k, other, :3], motions.cluster_params[k, other, 3:]
        t_at = t_o + np.cross(w_o, x0 - motions.centres[other])
        if np.linalg.norm(t_at - t) + length * np.linalg.norm(w_o - w) > 1e-9 * size:
            return (
                f"{who} can move without deforming any element "
                f"(a mechanism of {len(moving)} rigid parts)"
            )
    if motions.orphan[c] and len(moving) == 1:
        nid = ids[0]
        if not any(nid in (int(mesh.node_ids[a]), int(mesh.node_ids[b])) for a, b in mesh.conn):
            return f"node {nid} is connected to no element and not fully supported"
        return (
            f"the rotation of node {nid} itself is free: every element end at node {nid} is "
            "released by a hinge; leave one element unreleased"
        )
    wn = float(np.linalg.norm(w))
    if wn * length < 1e-9 * float(np.linalg.norm(t)):
        return f"{who} can translate along {_fmt_vec(t / np.linalg.norm(t))} with no stiffness"
    axis = w / wn
    axis = axis * np.sign(axis[np.argmax(np.abs(axis))])
    point = x0 + np.cross(w, t) / wn**2  # closest point of the screw axis to the centre
    dist = np.linalg.norm(np.cross(mesh.coords[nodes] - point, axis), axis=1)
    on_axis = [ids_ for ids_, d in zip(nodes, dist, strict=True) if d < 1e-9 * length]
    where = f"at node {int(mesh.node_ids[on_axis[0]])}" if on_axis else f"through {_fmt_vec(point)}"
    text = f"{who} can rotate about {_fmt_vec(axis)} {where} with no stiffness"
    pitch = float(np.dot(t, axis)) / wn
    if abs(pitch) > 1e-9 * length:
        text += f" while sliding along it ({pitch:.4g} m/rad)"
    return text


def check_stiffness(mesh: Mesh, constraints: ConstraintSet) -> None:
    """Raise :class:`SingularSystemError` when the reduced stiffness is singular.

    The message describes each free motion in words, e.g. "nodes 3–7 can rotate about
    [0, 1, 0] at node 3 with no stiffness"; ``null_vectors`` holds the node motions.
    """
    motions = free_motions(mesh, constraints)
    if motions.count == 0:
        return
    shown = min(4, motions.count)
    words = [_describe(mesh, motions, k) for k in range(shown)]
    if motions.count > shown:
        words.append(f"and {motions.count - shown} more")
    head = (
        "the stiffness matrix is singular (a mechanism or a missing support): "
        if motions.count == 1
        else f"the stiffness matrix is singular with {motions.count} free motions: "
    )
    raise SingularSystemError(head + "; ".join(words), null_vectors=motions.node_motions)
