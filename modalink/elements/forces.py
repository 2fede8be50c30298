"""Element end forces, section forces and extreme-fibre stresses, vectorised over elements.

Sign conventions
----------------
*End forces* ``f`` (12 per element, the DOF order of :mod:`modalink.elements.beam`) are the
forces and moments that the nodes apply **to the element**, in its local axes:
``f = k_local u_local + m_local ü_local`` with ``u_local = Λ u_global`` (``Λ`` the block
diagonal of the element's rotation ``R``, rows the local axes). Without accelerations only the
elastic part ``k u`` is formed.

*Section forces* (``N, V_y, V_z, T, M_y, M_z`` at each end) follow the vector convention at a
cut: the resultant that the part of the member beyond the cut (larger local ``x``) applies to
the part before it, as components along the local axes. At end 2 this is the end force itself;
at end 1 it is minus the end force. So ``N > 0`` is tension, ``T`` is the twisting moment
about ``+x``, and a positive ``M_y`` stretches the fibres at ``+z``, a positive ``M_z`` those at
``−y``: the normal stress at the fibre ``(y, z)`` is

    σ = N / A + M_y z / I_y − M_z y / I_z.

*Extreme fibres*: for a rectangle the corners ``(±c_y, ±c_z)``, where the largest ``|σ|`` is
``|N|/A + |M_y|/W_y + |M_z|/W_z`` (``W_y = I_y / c_z``, ``W_z = I_z / c_y``); for a circle or
tube every point of the outer circle of radius ``r``, where the bending stress is largest along
the resultant moment, ``|N|/A + r sqrt(M_y² + M_z²)/I``. Shear stresses are not included.

With consistent mass the end forces ``k u`` of a dynamic state do not carry the inertia of the
element's own distributed mass: the section forces inside the element differ from the linear
interpolation of ``k u`` by the inertia load of the interior (docs/theory.md §10.1). The dynamic
end forces ``k u + m ü`` (total accelerations) are in equilibrium with that inertia.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError
from modalink.vocabulary import FloatArray, read_only

__all__ = [
    "FIBRE_NONE",
    "FIBRE_RECTANGLE",
    "FIBRE_ROUND",
    "FORCE_NAMES",
    "ExtremeStress",
    "FibreTable",
    "end_forces",
    "end_forces_from_transformed",
    "extreme_stress",
    "rotation_blocks",
    "section_forces",
]

#: The six section forces at each end, in this order.
FORCE_NAMES = ("N", "Vy", "Vz", "T", "My", "Mz")

#: Fibre kinds of :class:`FibreTable`.
FIBRE_NONE = 0
FIBRE_RECTANGLE = 1
FIBRE_ROUND = 2


def rotation_blocks(k_local: ArrayLike, R: ArrayLike) -> FloatArray:
    """``k_local Λ`` per element: the map from global end displacements to local end forces.

    Parameters
    ----------
    k_local
        Local element matrices (stiffness or mass), shape ``(n, 12, 12)``.
    R
        Element rotations (rows: local axes in global coordinates), shape ``(n, 3, 3)``.

    Returns
    -------
    ndarray, shape (n, 12, 12)
        ``k_local blockdiag(R, R, R, R)``.

    Raises
    ------
    InputError
        If the shapes do not match.
    """
    k = np.asarray(k_local, dtype=np.float64)
    r = np.asarray(R, dtype=np.float64)
    if k.ndim != 3 or k.shape[1:] != (12, 12):
        raise InputError(f"k_local must have shape (n, 12, 12), got shape {k.shape}")
    if r.shape != (k.shape[0], 3, 3):
        raise InputError(f"R must have shape ({k.shape[0]}, 3, 3), got shape {r.shape}")
    n = k.shape[0]
    out: FloatArray = np.einsum("eanj,ejk->eank", k.reshape(n, 12, 4, 3), r).reshape(n, 12, 12)
    return out


def end_forces_from_transformed(kt: FloatArray, u_e: FloatArray) -> FloatArray:
    """End forces ``kt u_e`` from precomputed ``k Λ`` blocks (:func:`rotation_blocks`).

    Parameters
    ----------
    kt
        ``(n, 12, 12)`` blocks ``k_local Λ``.
    u_e
        Global end displacements, shape ``(..., n, 12)`` (leading axes: several states).

    Returns
    -------
    ndarray, shape (..., n, 12)
    """
    out: FloatArray = np.einsum("eab,...eb->...ea", kt, u_e, optimize=True)
    return out


def end_forces(
    k_local: ArrayLike,
    R: ArrayLike,
    u_e: ArrayLike,
    m_local: ArrayLike | None = None,
    a_e: ArrayLike | None = None,
) -> FloatArray:
    """Local end forces of elements from their global end displacements.

    ``f = k_local Λ u_e`` (elastic), plus ``m_local Λ a_e`` when accelerations are given (the
    dynamic end forces; ``a_e`` the *total* accelerations of the element ends, global axes).

    Parameters
    ----------
    k_local
        Local stiffness, shape ``(n, 12, 12)``.
    R
        Element rotations, shape ``(n, 3, 3)`` (:func:`~modalink.elements.beam.element_frames`).
    u_e
        Global end displacements, shape ``(..., n, 12)``.
    m_local, a_e
        Local mass ``(n, 12, 12)`` and global end accelerations ``(..., n, 12)``; both or
        neither.

    Returns
    -------
    ndarray, shape (..., n, 12)
        End forces acting on each element, local axes (module docs for the signs).

    Raises
    ------
    InputError
        For mismatched shapes, only one of ``m_local``/``a_e``, or a non-finite value.
    """
    kt = rotation_blocks(k_local, R)
    u = _end_values("u_e", u_e, kt.shape[0])
    f = end_forces_from_transformed(kt, u)
    if (m_local is None) != (a_e is None):
        raise InputError("m_local and a_e go together: give both (dynamic end forces) or neither")
    if m_local is not None and a_e is not None:
        mt = rotation_blocks(m_local, R)
        f = f + end_forces_from_transformed(mt, _end_values("a_e", a_e, kt.shape[0]))
    return f


def _end_values(name: str, values: ArrayLike, n: int) -> FloatArray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (n, 12):
        raise InputError(f"{name} must have shape (..., {n}, 12), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite")
    return arr


def section_forces(f: ArrayLike) -> FloatArray:
    """Section forces ``N, V_y, V_z, T, M_y, M_z`` at both ends from the end forces.

    Parameters
    ----------
    f
        End forces, shape ``(..., n, 12)`` (:func:`end_forces`).

    Returns
    -------
    ndarray, shape (..., n, 2, 6)
        ``[..., e, 0, :] = −f[..., e, 0:6]`` (end 1) and ``[..., e, 1, :] = f[..., e, 6:12]``
        (end 2), in the order of :data:`FORCE_NAMES`.
    """
    arr = np.asarray(f, dtype=np.float64)
    s = arr.reshape(*arr.shape[:-1], 2, 6).copy()
    s[..., 0, :] *= -1.0
    return s


@dataclass(frozen=True)
class FibreTable:
    """Per-element section data for the extreme-fibre stress.

    Attributes
    ----------
    kind
        ``(n,)`` :data:`FIBRE_RECTANGLE`, :data:`FIBRE_ROUND` or :data:`FIBRE_NONE` (a section
        without a shape: no stress).
    cy, cz
        ``(n,)`` half-width and half-height of a rectangle; the outer radius (twice) of a round
        section; 0 where there is no shape.
    A, Iy, Iz
        ``(n,)`` area and second moments.
    """

    kind: NDArray[np.int64]
    cy: FloatArray
    cz: FloatArray
    A: FloatArray
    Iy: FloatArray
    Iz: FloatArray

    def __post_init__(self) -> None:
        n = self.kind.shape[0]
        for name in ("cy", "cz", "A", "Iy", "Iz"):
            if getattr(self, name).shape != (n,):
                raise InputError(
                    f"FibreTable.{name} must have shape ({n},), got {getattr(self, name).shape}"
                )
        for name in ("kind", "cy", "cz", "A", "Iy", "Iz"):
            read_only(getattr(self, name))

    @property
    def available(self) -> NDArray[np.bool_]:
        """``(n,)`` whether each element has a fibre stress."""
        out: NDArray[np.bool_] = self.kind != FIBRE_NONE
        return out


@dataclass(frozen=True)
class ExtremeStress:
    """The largest ``|σ|`` over the extreme fibres of each element end.

    Attributes
    ----------
    sigma
        ``(..., n, 2)`` the normal stress (Pa, signed: tension positive) of largest magnitude
        at end 1 and end 2; NaN where the section has no shape.
    y, z
        ``(..., n, 2)`` local coordinates (m) of the fibre where it occurs.
    """

    sigma: FloatArray
    y: FloatArray
    z: FloatArray


def extreme_stress(sections: ArrayLike, fibres: FibreTable) -> ExtremeStress:
    """Extreme-fibre normal stress ``σ = N/A + M_y z/I_y − M_z y/I_z`` at both ends.

    For a rectangle the fibre is the corner ``(y, z) = (−sign(M_z) s c_y, sign(M_y) s c_z)``
    with ``s = sign(N)`` (``+1`` for ``N = 0``), where the three terms add in magnitude; for a
    round section the point of the outer circle along ``s (−M_z, M_y)/|M|``.

    Parameters
    ----------
    sections
        Section forces, shape ``(..., n, 2, 6)`` (:func:`section_forces`).
    fibres
        The elements' fibre data.

    Returns
    -------
    ExtremeStress
    """
    s = np.asarray(sections, dtype=np.float64)
    n = fibres.kind.shape[0]
    if s.ndim < 3 or s.shape[-3:] != (n, 2, 6):
        raise InputError(f"sections must have shape (..., {n}, 2, 6), got shape {s.shape}")
    N, My, Mz = s[..., 0], s[..., 4], s[..., 5]
    A, Iy, Iz = (x[:, None] for x in (fibres.A, fibres.Iy, fibres.Iz))
    cy, cz = fibres.cy[:, None], fibres.cz[:, None]
    kind = fibres.kind[:, None]
    sign_n = np.where(N < 0.0, -1.0, 1.0)
    # rectangle: the corner where the three terms share the sign of N
    y_rect = -np.where(Mz < 0.0, -1.0, 1.0) * sign_n * cy
    z_rect = np.where(My < 0.0, -1.0, 1.0) * sign_n * cz
    # round: along the resultant bending direction (−M_z, M_y), with the sign of N
    m_abs = np.hypot(My, Mz)
    safe = np.where(m_abs > 0.0, m_abs, 1.0)
    y_round = np.where(m_abs > 0.0, -Mz / safe, 0.0) * sign_n * cy
    z_round = np.where(m_abs > 0.0, My / safe, 1.0) * sign_n * cz
    rect = kind == FIBRE_RECTANGLE
    y = np.where(rect, y_rect, y_round)
    z = np.where(rect, z_rect, z_round)
    sigma = N / A + My * z / Iy - Mz * y / Iz
    none = kind == FIBRE_NONE
    nan = np.nan
    return ExtremeStress(
        sigma=read_only(np.where(none, nan, sigma)),
        y=read_only(np.where(none, nan, y)),
        z=read_only(np.where(none, nan, z)),
    )
