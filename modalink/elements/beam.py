"""Two-node 3-D beam element with 12 degrees of freedom, vectorised over elements.

Local degrees of freedom of one element, in this order::

    [u1x, u1y, u1z, r1x, r1y, r1z, u2x, u2y, u2z, r2x, r2y, r2z]

(translations then rotations, node 1 then node 2). Local ``x`` runs from node 1 to node 2;
local ``y = normalize(vecxz × x)`` and ``z = x × y`` (the ``vecxz`` convention of OpenSees'
``geomTransf``), so local ``z`` lies in the plane of ``x`` and ``vecxz``.

Section convention
------------------
``Iy`` is the second moment about local ``y`` and governs bending in the local x–z plane
(deflection ``w`` along ``z``, rotation ``r_y = -dw/dx``); ``Iz`` is about local ``z`` and
governs bending in the x–y plane (deflection ``v`` along ``y``, rotation ``r_z = +dv/dx``).
``Asy`` is the shear area for shear along ``y`` (it goes with ``Iz``), ``Asz`` the one for
shear along ``z`` (it goes with ``Iy``). ``J`` is the Saint-Venant torsion constant, ``Ip``
the polar moment used only for the torsional inertia ``rho * Ip``.

Every kernel works on arrays of shape ``(n,)`` (one value per element; scalars broadcast) and
returns stacks of shape ``(n, 12, 12)`` built by broadcasting, without a Python loop over
elements.

References
----------
.. [1] J. S. Przemieniecki, *Theory of Matrix Structural Analysis*, McGraw-Hill, 1968, §5.6
   (shear-flexible beam stiffness) and §11.7 (consistent mass).
.. [2] W. McGuire, R. H. Gallagher, R. D. Ziemian, *Matrix Structural Analysis*, 2nd ed.,
   Wiley, 2000, eq. 4.34 (3-D frame element stiffness).
.. [3] A. Friedman, J. B. Kosmatka, "An improved two-node Timoshenko beam finite element",
   *Computers & Structures* 47(3) (1993) 473–481 (interdependent interpolation, mass matrix).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from modalink.exceptions import InputError
from modalink.vocabulary import BEAM_THEORIES, MASS_TYPES, BeamTheory, FloatArray, MassType

__all__ = [
    "BeamTheory",
    "MassType",
    "deformation_modes",
    "element_frames",
    "mass_local",
    "stiffness_local",
    "to_global",
]


#: Smallest admissible |sin| of the angle between ``vecxz`` and the element axis.
PARALLEL_TOLERANCE = 1e-9

# Planar bending sub-problems, each written in the (v, theta = dv/dx) convention:
# local DOF indices (node 1 deflection, node 1 rotation, node 2 deflection, node 2 rotation)
# and the sign that maps the 12-DOF entry to the planar one. In the x-y plane theta = +r_z;
# in the x-z plane theta = dw/dx = -r_y.
_XY_DOFS = (1, 5, 7, 11)
_XY_SIGNS = (1.0, 1.0, 1.0, 1.0)
_XZ_DOFS = (2, 4, 8, 10)
_XZ_SIGNS = (1.0, -1.0, 1.0, -1.0)
_AXIAL_DOFS = (0, 6)
_TORSION_DOFS = (3, 9)


# --------------------------------------------------------------------------------------------
# argument handling
# --------------------------------------------------------------------------------------------


def _element_arrays(**values: ArrayLike) -> dict[str, FloatArray]:
    """Broadcast per-element arguments to float arrays of one common shape ``(n,)``.

    Parameters
    ----------
    **values
        Name to array-like of shape ``(n,)`` or scalar.

    Returns
    -------
    dict of str to ndarray
        The same names, each a float64 array of shape ``(n,)``.

    Raises
    ------
    InputError
        If the arguments do not broadcast to one 1-D shape, or a value is not finite.
    """
    names = list(values)
    arrays = [np.asarray(values[name], dtype=np.float64) for name in names]
    try:
        broadcast = np.broadcast_arrays(*arrays)
    except ValueError as exc:
        shapes = ", ".join(f"{name}{np.shape(a)}" for name, a in zip(names, arrays, strict=True))
        raise InputError(f"element arguments do not broadcast to one shape: {shapes}") from exc
    out: dict[str, FloatArray] = {}
    for name, arr in zip(names, broadcast, strict=True):
        arr = np.atleast_1d(arr)
        if arr.ndim != 1:
            raise InputError(
                f"{name} must have shape (n,) (one value per element), got shape {arr.shape}"
            )
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"{name} of element {i} must be finite, got {float(arr[i])!r}")
        out[name] = np.array(arr, dtype=np.float64)
    return out


def _require_positive(name: str, arr: FloatArray) -> None:
    """Raise :class:`InputError` naming the first element whose value is not > 0."""
    bad = np.flatnonzero(arr <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{name} of element {i} must be > 0, got {float(arr[i])!r}")


def _require_non_negative(name: str, arr: FloatArray) -> None:
    """Raise :class:`InputError` naming the first element whose value is < 0."""
    bad = np.flatnonzero(arr < 0.0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{name} of element {i} must be >= 0, got {float(arr[i])!r}")


def _check_theory(theory: str) -> None:
    """Raise :class:`InputError` for an unknown beam theory."""
    if theory not in BEAM_THEORIES:
        raise InputError(f"theory must be one of {BEAM_THEORIES}, got {theory!r}")


def _check_mass_type(mass: str) -> None:
    """Raise :class:`InputError` for an unknown mass type."""
    if mass not in MASS_TYPES:
        raise InputError(f"mass must be one of {MASS_TYPES}, got {mass!r}")


# --------------------------------------------------------------------------------------------
# planar building blocks, shape (n, 4, 4) or (n, 2, 2)
# --------------------------------------------------------------------------------------------


def _symmetric4(
    d11: FloatArray,
    d12: FloatArray,
    d13: FloatArray,
    d14: FloatArray,
    d22: FloatArray,
    d23: FloatArray,
    d24: FloatArray,
    d33: FloatArray,
    d34: FloatArray,
    d44: FloatArray,
) -> FloatArray:
    """Stack the upper-triangle entries of symmetric 4×4 matrices into shape ``(n, 4, 4)``."""
    rows = [
        [d11, d12, d13, d14],
        [d12, d22, d23, d24],
        [d13, d23, d33, d34],
        [d14, d24, d34, d44],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def _bending_stiffness(L: FloatArray, EI: FloatArray, phi: FloatArray) -> FloatArray:
    """Planar bending stiffness in the ``(v1, θ1, v2, θ2)``, ``θ = dv/dx`` convention.

    Przemieniecki's shear-flexible element [1]_ (§5.6): ``EI / ((1 + Φ) L³)`` times
    ``[[12, 6L, -12, 6L], [6L, (4+Φ)L², -6L, (2-Φ)L²], ...]``; ``Φ = 0`` gives the
    Euler–Bernoulli element.
    """
    c = EI / ((1.0 + phi) * L**3)
    L2 = L * L
    return c[:, None, None] * _symmetric4(
        np.full_like(L, 12.0),
        6.0 * L,
        np.full_like(L, -12.0),
        6.0 * L,
        (4.0 + phi) * L2,
        -6.0 * L,
        (2.0 - phi) * L2,
        np.full_like(L, 12.0),
        -6.0 * L,
        (4.0 + phi) * L2,
    )


def _translational_mass(L: FloatArray, rhoA: FloatArray, phi: FloatArray) -> FloatArray:
    """Planar translational consistent mass, ``(v1, θ1, v2, θ2)``, ``θ = dv/dx``.

    Friedman & Kosmatka (1993) [3]_, the ``ρA`` part: ``ρAL / (1+Φ)²`` times the polynomials
    in Φ below. At ``Φ = 0`` it is the cubic-Hermite matrix ``ρAL/420 [156, 22L, 54, -13L; …]``.
    """
    p, p2 = phi, phi * phi
    c = rhoA * L / (1.0 + phi) ** 2
    m11 = 13.0 / 35.0 + 7.0 / 10.0 * p + p2 / 3.0
    m12 = (11.0 / 210.0 + 11.0 / 120.0 * p + p2 / 24.0) * L
    m13 = 9.0 / 70.0 + 3.0 / 10.0 * p + p2 / 6.0
    m14 = -(13.0 / 420.0 + 3.0 / 40.0 * p + p2 / 24.0) * L
    m22 = (1.0 / 105.0 + p / 60.0 + p2 / 120.0) * L * L
    m24 = -(1.0 / 140.0 + p / 60.0 + p2 / 120.0) * L * L
    return c[:, None, None] * _symmetric4(m11, m12, m13, m14, m22, -m14, m24, m11, -m12, m22)


def _rotary_mass(L: FloatArray, rhoI: FloatArray, phi: FloatArray) -> FloatArray:
    """Planar rotary-inertia consistent mass, ``(v1, θ1, v2, θ2)``, ``θ = dv/dx``.

    Friedman & Kosmatka (1993) [3]_, the ``ρI`` part: ``ρI / ((1+Φ)² L)`` times the polynomials
    in Φ below. At ``Φ = 0`` it is the classical ``ρI/(30L) [36, 3L, -36, 3L; …]``.
    """
    p, p2 = phi, phi * phi
    c = rhoI / ((1.0 + phi) ** 2 * L)
    r11 = np.full_like(L, 6.0 / 5.0)
    r12 = (1.0 / 10.0 - p / 2.0) * L
    r22 = (2.0 / 15.0 + p / 6.0 + p2 / 3.0) * L * L
    r24 = (-1.0 / 30.0 - p / 6.0 + p2 / 6.0) * L * L
    return c[:, None, None] * _symmetric4(r11, r12, -r11, r12, r22, -r12, r24, r11, -r12, r22)


def _scatter(
    out: FloatArray, block: FloatArray, dofs: tuple[int, ...], signs: tuple[float, ...]
) -> None:
    """Add ``S block S`` (``S = diag(signs)``) into ``out[:, dofs, dofs]`` in place."""
    idx = np.asarray(dofs)
    s = np.asarray(signs)
    out[:, idx[:, None], idx[None, :]] += (s[:, None] * s[None, :]) * block


def _two_node_rod(c: FloatArray, diagonal: float, off_diagonal: float) -> FloatArray:
    """``c * [[diagonal, off_diagonal], [off_diagonal, diagonal]]``, shape ``(n, 2, 2)``."""
    pattern = np.array([[diagonal, off_diagonal], [off_diagonal, diagonal]])
    out: FloatArray = c[:, None, None] * pattern
    return out


# --------------------------------------------------------------------------------------------
# public kernels
# --------------------------------------------------------------------------------------------


def element_frames(xi: ArrayLike, xj: ArrayLike, vecxz: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Lengths and local frames of two-node elements.

    Parameters
    ----------
    xi, xj
        Global coordinates of node 1 and node 2, shape ``(n, 3)`` (or ``(3,)`` for one).
    vecxz
        A vector in the local x–z plane, not parallel to the element, shape ``(n, 3)`` or
        ``(3,)`` (then shared by all elements).

    Returns
    -------
    lengths : ndarray, shape (n,)
        Element lengths ``|xj - xi|``.
    R : ndarray, shape (n, 3, 3)
        Rotation matrices whose rows are local ``x``, ``y``, ``z`` in global coordinates, so
        that ``local = R @ global``. ``x = (xj - xi)/L``, ``y = normalize(vecxz × x)``,
        ``z = x × y``.

    Raises
    ------
    InputError
        (a :class:`ValueError`) for a non-finite coordinate, a zero-length element, or a
        ``vecxz`` of zero length or parallel to the element (``|sin angle| < 1e-9``); the
        message names the element index and quotes the value.
    """
    a = np.atleast_2d(np.asarray(xi, dtype=np.float64))
    b = np.atleast_2d(np.asarray(xj, dtype=np.float64))
    v = np.atleast_2d(np.asarray(vecxz, dtype=np.float64))
    for name, arr in (("xi", a), ("xj", b), ("vecxz", v)):
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise InputError(f"{name} must have shape (n, 3), got shape {arr.shape}")
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"{name} of element {i} must be finite, got {arr[i].tolist()}")
    try:
        a, b, v = np.broadcast_arrays(a, b, v)
    except ValueError as exc:
        raise InputError(
            f"xi, xj, vecxz do not broadcast: shapes {a.shape}, {b.shape}, {v.shape}"
        ) from exc

    d = b - a
    lengths = np.linalg.norm(d, axis=1)
    bad = np.flatnonzero(lengths <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"element {i} has non-positive length {float(lengths[i])!r} (xi = xj = {a[i].tolist()})"
        )
    ex = d / lengths[:, None]

    vnorm = np.linalg.norm(v, axis=1)
    bad = np.flatnonzero(vnorm <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"vecxz of element {i} has zero length: {v[i].tolist()}")
    cross = np.cross(v, ex)
    cross_norm = np.linalg.norm(cross, axis=1)
    sin_angle = cross_norm / vnorm
    bad = np.flatnonzero(sin_angle < PARALLEL_TOLERANCE)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"vecxz {v[i].tolist()} of element {i} is parallel to its axis {ex[i].tolist()} "
            f"(|sin angle| = {sin_angle[i]:.3e} < {PARALLEL_TOLERANCE:g})"
        )
    ey = cross / cross_norm[:, None]
    ez = np.cross(ex, ey)
    R = np.stack([ex, ey, ez], axis=1)
    return lengths, R


def stiffness_local(
    L: ArrayLike,
    E: ArrayLike,
    G: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    J: ArrayLike,
    Asy: ArrayLike,
    Asz: ArrayLike,
    theory: BeamTheory,
) -> FloatArray:
    """Local stiffness matrices of 3-D beam elements.

    Axial ``EA/L``, torsion ``GJ/L``; bending by the standard 3-D frame element
    (Euler–Bernoulli, McGuire et al. [2]_ eq. 4.34) or by Przemieniecki's shear-flexible
    element [1]_ (Timoshenko), with ``Φy = 12 E Iz / (G Asy L²)`` for bending in the x–y
    plane and ``Φz = 12 E Iy / (G Asz L²)`` for bending in the x–z plane. Both are exact for
    a uniform member loaded at its ends.

    Parameters
    ----------
    L
        Element lengths (> 0), shape ``(n,)``.
    E, G
        Young's and shear moduli (> 0).
    A
        Cross-section area (> 0).
    Iy, Iz
        Second moments about local y and local z (> 0).
    J
        Saint-Venant torsion constant (> 0).
    Asy, Asz
        Shear areas for shear along local y and local z; must be > 0 for ``"timoshenko"``,
        ignored for ``"euler-bernoulli"``.
    theory
        ``"euler-bernoulli"`` or ``"timoshenko"``.

    Returns
    -------
    ndarray, shape (n, 12, 12)
        Symmetric local stiffness matrices in the DOF order of this module.

    Raises
    ------
    InputError
        (a :class:`ValueError`) for an unknown theory or a non-positive / non-finite property,
        naming the element index and quoting the value.
    """
    _check_theory(theory)
    p = _element_arrays(L=L, E=E, G=G, A=A, Iy=Iy, Iz=Iz, J=J, Asy=Asy, Asz=Asz)
    for name in ("L", "E", "G", "A", "Iy", "Iz", "J"):
        _require_positive(name, p[name])
    Ln = p["L"]
    if theory == "timoshenko":
        _require_positive("Asy", p["Asy"])
        _require_positive("Asz", p["Asz"])
        phi_y = 12.0 * p["E"] * p["Iz"] / (p["G"] * p["Asy"] * Ln**2)
        phi_z = 12.0 * p["E"] * p["Iy"] / (p["G"] * p["Asz"] * Ln**2)
    else:
        phi_y = np.zeros_like(Ln)
        phi_z = np.zeros_like(Ln)

    k = np.zeros((Ln.shape[0], 12, 12))
    _scatter(k, _two_node_rod(p["E"] * p["A"] / Ln, 1.0, -1.0), _AXIAL_DOFS, (1.0, 1.0))
    _scatter(k, _two_node_rod(p["G"] * p["J"] / Ln, 1.0, -1.0), _TORSION_DOFS, (1.0, 1.0))
    _scatter(k, _bending_stiffness(Ln, p["E"] * p["Iz"], phi_y), _XY_DOFS, _XY_SIGNS)
    _scatter(k, _bending_stiffness(Ln, p["E"] * p["Iy"], phi_z), _XZ_DOFS, _XZ_SIGNS)
    return k


def mass_local(
    L: ArrayLike,
    rho: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    Ip: ArrayLike,
    E: ArrayLike,
    G: ArrayLike,
    Asy: ArrayLike,
    Asz: ArrayLike,
    theory: BeamTheory,
    mass: MassType,
    rotary_inertia: bool,
) -> FloatArray:
    """Local mass matrices of 3-D beam elements.

    ``mass="consistent"``:

    * axial ``ρAL/6 [[2, 1], [1, 2]]``, torsion ``ρ Ip L/6 [[2, 1], [1, 2]]``;
    * Euler–Bernoulli bending: the cubic-Hermite matrix ``ρAL/420 [156, 22L, 54, -13L; …]``
      (Przemieniecki [1]_ §11.7), without rotary inertia;
    * Timoshenko bending: the interdependent-interpolation element of Friedman & Kosmatka
      [3]_, translational (``ρA``) plus rotary (``ρIz`` in x–y, ``ρIy`` in x–z) inertia, with
      the shear parameters of :func:`stiffness_local`; as ``Φ → 0`` it becomes the
      Euler–Bernoulli matrix plus the classical ``ρI/(30L) [36, 3L, -36, 3L; …]``.

    ``rotary_inertia`` is ignored for consistent mass.

    ``mass="lumped"`` (both theories): ``ρAL/2`` on each translation of each node. With
    ``rotary_inertia=True``, each node also gets the inertia of its half-element about the
    node: ``ρ Ip L/2`` on ``r_x``, ``ρA (L/2)³/3 + ρ Iy L/2`` on ``r_y`` and
    ``ρA (L/2)³/3 + ρ Iz L/2`` on ``r_z``. With ``rotary_inertia=False`` every rotational
    entry (torsion included) is zero and the matrix is singular on purpose.

    Parameters
    ----------
    L
        Element lengths (> 0), shape ``(n,)``.
    rho
        Density (>= 0).
    A
        Area (> 0).
    Iy, Iz
        Second moments about local y and z (>= 0) for rotary inertia.
    Ip
        Polar moment for torsional inertia (>= 0).
    E, G, Asy, Asz
        Moduli and shear areas, used only by the Timoshenko consistent mass (then > 0).
    theory
        ``"euler-bernoulli"`` or ``"timoshenko"``.
    mass
        ``"consistent"`` or ``"lumped"``.
    rotary_inertia
        Lumped mass only: whether rotations carry inertia.

    Returns
    -------
    ndarray, shape (n, 12, 12)
        Symmetric local mass matrices in the DOF order of this module.

    Raises
    ------
    InputError
        (a :class:`ValueError`) for an unknown theory or mass type, or a property out of
        range, naming the element index and quoting the value.
    """
    _check_theory(theory)
    _check_mass_type(mass)
    p = _element_arrays(L=L, rho=rho, A=A, Iy=Iy, Iz=Iz, Ip=Ip, E=E, G=G, Asy=Asy, Asz=Asz)
    _require_positive("L", p["L"])
    _require_positive("A", p["A"])
    for name in ("rho", "Iy", "Iz", "Ip"):
        _require_non_negative(name, p[name])
    Ln, rho_ = p["L"], p["rho"]
    rhoA = rho_ * p["A"]
    n = Ln.shape[0]
    m = np.zeros((n, 12, 12))

    if mass == "lumped":
        half = rhoA * Ln / 2.0
        for dof in (0, 1, 2, 6, 7, 8):
            m[:, dof, dof] = half
        if rotary_inertia:
            arm = rhoA * (Ln / 2.0) ** 3 / 3.0
            for node in (0, 6):
                m[:, node + 3, node + 3] = rho_ * p["Ip"] * Ln / 2.0
                m[:, node + 4, node + 4] = arm + rho_ * p["Iy"] * Ln / 2.0
                m[:, node + 5, node + 5] = arm + rho_ * p["Iz"] * Ln / 2.0
        return m

    _scatter(m, _two_node_rod(rhoA * Ln / 6.0, 2.0, 1.0), _AXIAL_DOFS, (1.0, 1.0))
    _scatter(m, _two_node_rod(rho_ * p["Ip"] * Ln / 6.0, 2.0, 1.0), _TORSION_DOFS, (1.0, 1.0))
    if theory == "euler-bernoulli":
        zero = np.zeros_like(Ln)
        _scatter(m, _translational_mass(Ln, rhoA, zero), _XY_DOFS, _XY_SIGNS)
        _scatter(m, _translational_mass(Ln, rhoA, zero), _XZ_DOFS, _XZ_SIGNS)
        return m

    for name in ("E", "G", "Asy", "Asz"):
        _require_positive(name, p[name])
    phi_y = 12.0 * p["E"] * p["Iz"] / (p["G"] * p["Asy"] * Ln**2)
    phi_z = 12.0 * p["E"] * p["Iy"] / (p["G"] * p["Asz"] * Ln**2)
    m_xy = _translational_mass(Ln, rhoA, phi_y) + _rotary_mass(Ln, rho_ * p["Iz"], phi_y)
    m_xz = _translational_mass(Ln, rhoA, phi_z) + _rotary_mass(Ln, rho_ * p["Iy"], phi_z)
    _scatter(m, m_xy, _XY_DOFS, _XY_SIGNS)
    _scatter(m, m_xz, _XZ_DOFS, _XZ_SIGNS)
    return m


def to_global(local: ArrayLike, R: ArrayLike) -> FloatArray:
    """Rotate local element matrices to global coordinates.

    Computes ``Tᵀ k T`` with ``T = blockdiag(R, R, R, R)`` for every element, where the rows
    of ``R`` are the local axes in global coordinates (as returned by
    :func:`element_frames`), so that ``u_local = T u_global``.

    Parameters
    ----------
    local
        Local matrices, shape ``(n, 12, 12)``.
    R
        Rotation matrices, shape ``(n, 3, 3)``.

    Returns
    -------
    ndarray, shape (n, 12, 12)
        Global matrices.

    Raises
    ------
    InputError
        If the shapes do not match.
    """
    k = np.asarray(local, dtype=np.float64)
    r = np.asarray(R, dtype=np.float64)
    if k.ndim != 3 or k.shape[1:] != (12, 12):
        raise InputError(f"local must have shape (n, 12, 12), got shape {k.shape}")
    if r.ndim != 3 or r.shape[1:] != (3, 3) or r.shape[0] != k.shape[0]:
        raise InputError(
            f"R must have shape ({k.shape[0]}, 3, 3) to match local, got shape {r.shape}"
        )
    n = k.shape[0]
    blocks = k.reshape(n, 4, 3, 4, 3)
    rotated = np.einsum("nki,nakbl,nlj->naibj", r, blocks, r, optimize=True)
    out: FloatArray = rotated.reshape(n, 12, 12)
    return out


def deformation_modes(L: ArrayLike) -> FloatArray:
    """Natural deformation modes of beam elements (local coordinates).

    Rows, in order: axial strain ``(u2x - u1x)/L``; twist ``r2x - r1x``; natural rotations in
    the x–y plane ``r1z - (u2y - u1y)/L`` and ``r2z - (u2y - u1y)/L``; natural rotations in
    the x–z plane ``r1y + (u2z - u1z)/L`` and ``r2y + (u2z - u1z)/L``. ``B`` has rank 6 and
    its null space is exactly the six rigid-body motions, so every element stiffness of the
    form ``Bᵀ S B`` is free of rigid-body strain.

    Parameters
    ----------
    L
        Element lengths (> 0), shape ``(n,)``.

    Returns
    -------
    ndarray, shape (n, 6, 12)
        The matrices ``B``.

    Raises
    ------
    InputError
        (a :class:`ValueError`) for a non-positive or non-finite length.
    """
    Ln = _element_arrays(L=L)["L"]
    _require_positive("L", Ln)
    inv = 1.0 / Ln
    b = np.zeros((Ln.shape[0], 6, 12))
    b[:, 0, 0], b[:, 0, 6] = -inv, inv
    b[:, 1, 3], b[:, 1, 9] = -1.0, 1.0
    for row, rot in ((2, 5), (3, 11)):
        b[:, row, rot] = 1.0
        b[:, row, 1], b[:, row, 7] = inv, -inv
    for row, rot in ((4, 4), (5, 10)):
        b[:, row, rot] = 1.0
        b[:, row, 2], b[:, row, 8] = -inv, inv
    return b
