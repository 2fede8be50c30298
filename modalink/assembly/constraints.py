"""Constraints as one transformation ``u = T q``, applied after assembly.

The assembled ("raw") DOFs are six per mesh node plus three rotations for every hinged
element end (its own rotation, coupled to the node's except about the hinge axis). The free
DOFs ``q`` are what remains after

* hinges: a released element end rotates as ``θ_end = θ_node + a r`` with its own relative
  rotation ``r`` about the axis ``a``;
* rigid links: a slave node moves as ``u_s = u_m + θ_m × (x_s − x_m)``, ``θ_s = θ_m``;
* supports and guides: each node's allowed motion is the null space of its constraint rows
  (fixed global DOFs; for a guide along ``d``, translation only along ``d``).

``K_q = Tᵀ K T``, ``M_q = Tᵀ M T`` and ``R_q = Tᵀ R`` then hold over the free DOFs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from numpy.typing import NDArray

from modalink.assembly.mesh import Mesh
from modalink.exceptions import SceneError
from modalink.scene.types import DOF_NAMES, Guide, Hinge, RigidLink, Support

__all__ = ["ConstraintSet", "DofMap", "Transformation", "build_transformation"]


@dataclass(frozen=True)
class ConstraintSet:
    """The structural constraints of one configuration (the scene's plus the joints')."""

    supports: tuple[Support, ...] = ()
    guides: tuple[Guide, ...] = ()
    hinges: tuple[Hinge, ...] = ()
    rigid_links: tuple[RigidLink, ...] = ()

    def describe(self) -> list[str]:
        """One line per constraint, in words."""
        out = [f"support at node {s.node}: {', '.join(s.fixed)} fixed" for s in self.supports]
        out += [f"guide at node {g.node} along {_vec(g.direction)}" for g in self.guides]
        out += [
            f"hinge at node {h.node} about {_vec(h.axis)} releasing elements {list(h.elements)}"
            for h in self.hinges
        ]
        out += [f"rigid link: node {r.slave} follows node {r.master}" for r in self.rigid_links]
        return out


def _vec(v: Sequence[float]) -> str:
    return "[" + ", ".join(f"{c:.6g}" for c in v) + "]"


@dataclass(frozen=True)
class DofMap:
    """What each free DOF is, and how to read node DOFs back from ``q``.

    Attributes
    ----------
    labels
        One ``(node id, label)`` per free DOF, e.g. ``(15, "ux")``, ``(24, "guide")``,
        ``(3, "hinge")``.
    n_raw
        Number of assembled DOFs (``6 N`` + 3 per hinged element end).
    """

    labels: tuple[tuple[int, str], ...]
    n_raw: int
    node_ids: NDArray[np.int64]

    @property
    def n_free(self) -> int:
        """Number of free DOFs."""
        return len(self.labels)

    def raw_index(self, node_id: int, dof: str) -> int:
        """Index of a node's global DOF (``"ux"`` … ``"rz"``) among the assembled DOFs."""
        hits = np.flatnonzero(self.node_ids == node_id)
        if len(hits) != 1:
            raise KeyError(node_id)
        return 6 * int(hits[0]) + DOF_NAMES.index(dof)


@dataclass(frozen=True)
class Transformation:
    """``u = T q`` with the element-DOF map into the assembled DOFs."""

    T: sp.csr_matrix
    element_dofs: NDArray[np.int64]
    dofmap: DofMap


def build_transformation(mesh: Mesh, constraints: ConstraintSet, file: str) -> Transformation:
    """Build the constraint transformation of a mesh.

    Parameters
    ----------
    mesh
        The mesh.
    constraints
        Supports, guides, hinges and rigid links (node ids are the mesh's).
    file
        Scene file name for error messages.

    Returns
    -------
    Transformation
        ``T`` (raw × free, CSR), the ``(E, 12)`` element DOF indices into the raw DOFs and the
        DOF map.
    """
    n_nodes = mesh.n_nodes
    n_hinge = sum(len(h.elements) for h in constraints.hinges)
    n_node_dofs = 6 * n_nodes
    n_raw = n_node_dofs + 3 * n_hinge
    n_a = n_node_dofs + n_hinge  # node DOFs + one relative rotation per hinged end

    # Element DOFs in the raw numbering; hinged ends get their own rotation triple.
    edofs = np.empty((mesh.n_elements, 12), dtype=np.int64)
    base = 6 * mesh.conn
    edofs[:, 0:6] = base[:, [0]] + np.arange(6)
    edofs[:, 6:12] = base[:, [1]] + np.arange(6)

    rows: list[NDArray[np.int64]] = [np.arange(n_node_dofs)]
    cols: list[NDArray[np.int64]] = [np.arange(n_node_dofs)]
    vals: list[NDArray[np.float64]] = [np.ones(n_node_dofs)]
    hinge_labels: list[tuple[int, str]] = []
    h = 0
    for k, hinge in enumerate(constraints.hinges):
        node = mesh.index(hinge.node)
        for eid in hinge.elements:
            try:
                e, end = mesh.element_end(eid, hinge.node)
            except KeyError:
                raise SceneError(
                    file, f"hinges[{k}].elements", f"element {eid} does not touch node {hinge.node}"
                ) from None
            sub = n_node_dofs + 3 * h + np.arange(3)
            edofs[e, 6 * end + 3 : 6 * end + 6] = sub
            # θ_end = θ_node + a r_h
            rows += [sub, sub]
            cols += [6 * node + 3 + np.arange(3), np.full(3, n_node_dofs + h)]
            vals += [np.ones(3), np.asarray(hinge.axis, dtype=float)]
            hinge_labels.append((hinge.node, f"hinge e{eid}"))
            h += 1
    t_h = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_raw, n_a)
    )

    # Rigid links: slave rows expressed in the master's DOFs.
    slave_of: dict[int, int] = {
        mesh.index(r.slave): mesh.index(r.master) for r in constraints.rigid_links
    }
    t_r: sp.csr_matrix | None = None
    if slave_of:
        keep = np.ones(n_a, dtype=bool)
        for slave in slave_of:
            keep[6 * slave : 6 * slave + 6] = False
        diag = np.flatnonzero(keep)
        rows, cols, vals = [diag], [diag], [np.ones(len(diag))]
        for slave, master in slave_of.items():
            d = mesh.coords[slave] - mesh.coords[master]
            # u_s = u_m - S(d) θ_m with S(d) θ = d × θ;  θ_s = θ_m
            skew = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
            block = np.zeros((6, 6))
            block[:3, :3] = np.eye(3)
            block[:3, 3:] = -skew
            block[3:, 3:] = np.eye(3)
            r, c = np.nonzero(block)
            rows.append(6 * slave + r)
            cols.append(6 * master + c)
            vals.append(block[r, c])
        t_r = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_a, n_a)
        )

    # Supports and guides: per-node bases of the allowed motion.
    free = np.ones((n_nodes, 6), dtype=bool)
    for k, s in enumerate(constraints.supports):
        idx = mesh.index(s.node)
        if idx in slave_of:
            raise SceneError(
                file,
                f"supports[{k}].node",
                f"node {s.node} is a rigid-link slave; support its master",
            )
        free[idx, [DOF_NAMES.index(d) for d in s.fixed]] = False
    guides: dict[int, list[NDArray[np.float64]]] = {}
    for k, g in enumerate(constraints.guides):
        idx = mesh.index(g.node)
        if idx in slave_of:
            raise SceneError(
                file, f"guides[{k}].node", f"node {g.node} is a rigid-link slave; guide its master"
            )
        guides.setdefault(idx, []).append(np.asarray(g.direction, dtype=float))
    for slave in slave_of:
        free[slave] = False
    # guided nodes: a translation basis from the null space of their constraint rows
    guide_basis: dict[int, NDArray[np.float64]] = {}
    for node, dirs in guides.items():
        cons = [np.eye(3)[i] for i in range(3) if not free[node, i]]
        for d in dirs:
            cons += list(scipy.linalg.null_space(d[None, :]).T)
        basis = scipy.linalg.null_space(np.array(cons))
        guide_basis[node] = basis * np.sign(
            basis[np.argmax(np.abs(basis), axis=0), range(basis.shape[1])]
        )
        free[node, :3] = False
    per_node = free.sum(axis=1) + np.array(
        [guide_basis[n].shape[1] if n in guide_basis else 0 for n in range(n_nodes)]
    )
    col_start = np.concatenate([[0], np.cumsum(per_node)])
    n_node_cols = int(col_start[-1])
    # plain free DOFs: the guide columns of a node come first, then its free DOFs in order
    offset = np.array([guide_basis[n].shape[1] if n in guide_basis else 0 for n in range(n_nodes)])
    node_idx, dof_idx = np.nonzero(free)
    rank = (np.cumsum(free, axis=1) - 1)[node_idx, dof_idx]
    plain_cols = col_start[node_idx] + offset[node_idx] + rank
    rows = [6 * node_idx + dof_idx]
    cols = [plain_cols]
    vals = [np.ones(len(node_idx))]
    labels: list[tuple[int, str]] = [("", "")] * n_node_cols  # type: ignore[list-item]
    ids = mesh.node_ids
    for nd, dof, c in zip(node_idx.tolist(), dof_idx.tolist(), plain_cols.tolist(), strict=True):
        labels[c] = (int(ids[nd]), DOF_NAMES[dof])
    for node, basis in guide_basis.items():
        for j, b in enumerate(basis.T):
            nz = np.flatnonzero(np.abs(b) > 1e-15)
            rows.append(6 * node + nz)
            cols.append(np.full(len(nz), col_start[node] + j))
            vals.append(b[nz])
            labels[int(col_start[node]) + j] = (int(ids[node]), "guide")
    hinge_cols = n_node_cols + np.arange(n_hinge)
    rows.append(n_node_dofs + np.arange(n_hinge))
    cols.append(hinge_cols)
    vals.append(np.ones(n_hinge))
    labels += hinge_labels
    col = n_node_cols + n_hinge
    if col == 0:
        raise SceneError(file, "supports", "every DOF is fixed: nothing is left to move")
    t_s = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_a, col)
    )
    T = (t_h @ (t_s if t_r is None else t_r @ t_s)).tocsr()
    T.eliminate_zeros()
    return Transformation(
        T=T,
        element_dofs=edofs,
        dofmap=DofMap(labels=tuple(labels), n_raw=n_raw, node_ids=mesh.node_ids),
    )
