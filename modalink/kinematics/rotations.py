"""Small rotation helpers, vectorised over leading axes.

Rotations are 3×3 matrices acting on column vectors; an incremental rotation vector ``φ``
(axis × angle, global axes) updates a rotation as ``R ← exp([φ]×) R`` (Rodrigues' formula).
"""

from __future__ import annotations

import numpy as np

from modalink.vocabulary import FloatArray, read_only

__all__ = ["cross", "orthonormalize", "perpendicular_pair", "rotation_vector_to_matrix", "skew"]


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross products along the last axis (a fast :func:`numpy.cross` for 3-vectors).

    Parameters
    ----------
    a, b
        Vectors, shapes ``(..., 3)`` that broadcast.

    Returns
    -------
    numpy.ndarray
        ``a × b``, shape ``(..., 3)``.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out: FloatArray = np.empty(a.shape if a.shape == b.shape else np.broadcast(a, b).shape)
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def skew(v: FloatArray) -> FloatArray:
    """Cross-product matrices ``[v]×`` with ``[v]× w = v × w``.

    Parameters
    ----------
    v
        Vectors, shape ``(..., 3)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 3, 3)``.
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def rotation_vector_to_matrix(phi: FloatArray) -> FloatArray:
    """Rotation matrices ``exp([φ]×)`` of rotation vectors (Rodrigues' formula).

    Small angles use the Taylor series of the coefficients, so the result is accurate to
    rounding for every angle, including zero.

    Parameters
    ----------
    phi
        Rotation vectors (axis times angle in rad), shape ``(..., 3)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 3, 3)``.
    """
    phi = np.asarray(phi, dtype=float)
    t2 = np.einsum("...i,...i->...", phi, phi)
    t = np.sqrt(t2)
    small = t < 1e-4
    safe_t = np.where(small, 1.0, t)
    # sin t / t and (1 - cos t) / t², with their Taylor series below 1e-4 (error < 1e-17);
    # exp([φ]×) = cos t I + (sin t / t) [φ]× + ((1 - cos t) / t²) φ φᵀ.
    a = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(safe_t) / safe_t)
    b = np.where(
        small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - np.cos(safe_t)) / (safe_t * safe_t)
    )
    out = (b[..., None, None] * phi[..., :, None]) * phi[..., None, :]
    ap = a[..., None] * phi
    c = 1.0 - b * t2  # cos t, accurate for small t too
    out[..., 0, 0] += c
    out[..., 1, 1] += c
    out[..., 2, 2] += c
    out[..., 0, 1] -= ap[..., 2]
    out[..., 0, 2] += ap[..., 1]
    out[..., 1, 0] += ap[..., 2]
    out[..., 1, 2] -= ap[..., 0]
    out[..., 2, 0] -= ap[..., 1]
    out[..., 2, 1] += ap[..., 0]
    result: FloatArray = out
    return result


def orthonormalize(rotations: FloatArray) -> FloatArray:
    """Restore the orthogonality of nearly orthogonal matrices lost to rounding.

    One Newton–Schulz step of the polar decomposition, ``R ← R (3 I − Rᵀ R) / 2``: for
    ``|Rᵀ R − I| = δ`` it leaves ``O(δ²)``, so it is exact to rounding for the ``δ ≈ 1e-15``
    that products of rotations accumulate (use an SVD for matrices far from orthogonal).

    Parameters
    ----------
    rotations
        Nearly orthogonal matrices, shape ``(..., 3, 3)``.

    Returns
    -------
    numpy.ndarray
        Orthogonal matrices of the same shape.
    """
    R = np.asarray(rotations, dtype=float)
    gram = np.swapaxes(R, -1, -2) @ R
    out: FloatArray = R @ (_THREE_HALVES_EYE - 0.5 * gram)
    return out


_THREE_HALVES_EYE = read_only(1.5 * np.eye(3))


def perpendicular_pair(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors ``u``, ``w`` with ``(u, w, axis)`` right-handed orthonormal.

    Parameters
    ----------
    axis
        A unit vector, shape ``(3,)``.

    Returns
    -------
    tuple of numpy.ndarray
        ``u`` and ``w = axis × u``.
    """
    a = np.asarray(axis, dtype=float)
    e = np.zeros(3)
    e[int(np.argmin(np.abs(a)))] = 1.0
    u = cross(a, e)
    u /= np.linalg.norm(u)
    w = cross(a, u)
    return u, w
