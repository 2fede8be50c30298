"""Global assembly: element kernels for all elements at once, COO triplets, CSR at the edge."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from modalink.assembly.mesh import Mesh
from modalink.elements import beam
from modalink.scene.types import ModelOptions, PointMass

__all__ = ["assemble", "element_matrices", "local_element_matrices", "point_mass_matrix"]


def local_element_matrices(
    mesh: Mesh, options: ModelOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Local-axis stiffness and mass of every element, and their rotation matrices.

    Returns
    -------
    k, m, R
        ``(E, 12, 12)``, ``(E, 12, 12)`` in each element's own axes, and the ``(E, 3, 3)``
        frames (rows: local x, y, z in global axes).
    """
    p = mesh.props
    xi = mesh.coords[mesh.conn[:, 0]]
    xj = mesh.coords[mesh.conn[:, 1]]
    length, rot = beam.element_frames(xi, xj, mesh.vecxz)
    k_loc = beam.stiffness_local(
        length, p["E"], p["G"], p["A"], p["Iy"], p["Iz"], p["J"], p["Asy"], p["Asz"],
        options.beam_theory,
    )  # fmt: skip
    m_loc = beam.mass_local(
        length, p["rho"], p["A"], p["Iy"], p["Iz"], p["Ip"], p["E"], p["G"], p["Asy"], p["Asz"],
        options.beam_theory, options.mass, options.rotary_inertia,
    )  # fmt: skip
    return k_loc, m_loc, rot


def element_matrices(
    mesh: Mesh, options: ModelOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Global-axis stiffness and mass of every element, and their rotation matrices.

    Returns
    -------
    k, m, R
        ``(E, 12, 12)``, ``(E, 12, 12)`` and ``(E, 3, 3)`` arrays.
    """
    k_loc, m_loc, rot = local_element_matrices(mesh, options)
    return beam.to_global(k_loc, rot), beam.to_global(m_loc, rot), rot


def _scatter(blocks: NDArray[np.float64], dofs: NDArray[np.int64], n: int) -> sp.csr_matrix:
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    coo = sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n))
    return coo.tocsr()


def point_mass_matrix(mesh: Mesh, masses: Sequence[PointMass], n_raw: int) -> sp.csr_matrix:
    """Diagonal mass matrix of the point masses (raw DOFs)."""
    diag = np.zeros(n_raw)
    for pm in masses:
        node = mesh.index(pm.node)
        diag[6 * node : 6 * node + 3] += pm.mass
        diag[6 * node + 3 : 6 * node + 6] += pm.inertia
    return sp.diags(diag, format="csr")


def assemble(
    mesh: Mesh,
    options: ModelOptions,
    element_dofs: NDArray[np.int64],
    n_raw: int,
    masses: Sequence[PointMass] = (),
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Assemble the raw (unconstrained) stiffness and mass matrices.

    Parameters
    ----------
    mesh
        The mesh.
    options
        Beam theory and mass type.
    element_dofs
        ``(E, 12)`` indices of every element's DOFs among the raw DOFs.
    n_raw
        Number of raw DOFs.
    masses
        Point masses added to the mass matrix.

    Returns
    -------
    K, M
        Symmetric CSR matrices of shape ``(n_raw, n_raw)``.
    """
    k_el, m_el, _ = element_matrices(mesh, options)
    K = _scatter(k_el, element_dofs, n_raw)
    M = _scatter(m_el, element_dofs, n_raw)
    if masses:
        M = (M + point_mass_matrix(mesh, masses, n_raw)).tocsr()
    return K, M
