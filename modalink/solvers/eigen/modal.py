"""Modal quantities: participation factors, effective modal masses and the MAC.

With M-orthonormal mode shapes ``Phi`` (``Phi^T M Phi = I``) and an influence matrix ``r``
whose columns are unit rigid-body motions (three translations, three rotations about a
reference point chosen by the caller):

* participation factors ``Gamma = Phi^T M r``, shape ``(count, k)``;
* effective modal masses ``Gamma**2`` (generalized masses are 1);
* total rigid-body mass per direction ``diag(r^T M r)``; for a complete set of modes the
  effective masses sum to it (mass of the free DOFs, Chopra, *Dynamics of Structures*,
  §13.2);
* cumulative effective-mass fractions ``cumsum(Gamma**2) / diag(r^T M r)``.

The modal assurance criterion (Allemang & Brown, "A correlation coefficient for modal
vector analysis", Proc. 1st IMAC, 1982) ``MAC_ij = |a_i^T W b_j|^2 / ((a_i^T W a_i)
(b_j^T W b_j))`` with ``W = I`` (plain) or ``W = M`` (mass-weighted).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from modalink.exceptions import InputError
from modalink.solvers.eigen._types import FloatArray
from modalink.solvers.eigen.interface import Modes
from modalink.vocabulary import frozen, json_float

__all__ = ["DEFAULT_DIRECTIONS", "Participation", "mac", "participation"]

#: Direction names of a 6-column influence matrix.
DEFAULT_DIRECTIONS: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")


def _json_list(a: np.ndarray) -> list[Any]:
    return [_json_list(row) if np.ndim(row) else json_float(float(row)) for row in a]


@dataclass(frozen=True)
class Participation:
    """Participation of modes in rigid-body motions.

    Attributes
    ----------
    factors
        ``Gamma = Phi^T M r``, shape ``(count, k)``.
    effective_masses
        ``Gamma**2``, shape ``(count, k)``.
    total_masses
        ``diag(r^T M r)``, shape ``(k,)``.
    cumulative_fractions
        ``cumsum(Gamma**2, axis=0) / total_masses`` (``nan`` where the total is 0).
    directions
        Names of the ``k`` directions.
    """

    factors: FloatArray
    effective_masses: FloatArray
    total_masses: FloatArray
    cumulative_fractions: FloatArray
    directions: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in ("factors", "effective_masses", "total_masses", "cumulative_fractions"):
            object.__setattr__(self, name, frozen(getattr(self, name)))

    def to_json(self) -> dict[str, Any]:
        """A JSON-serializable dict (rows are modes; non-finite numbers by ``json_float``)."""
        return {
            "directions": list(self.directions),
            "factors": _json_list(self.factors),
            "effective_masses": _json_list(self.effective_masses),
            "total_masses": _json_list(self.total_masses),
            "cumulative_fractions": _json_list(self.cumulative_fractions),
        }


def _shapes_of(modes: Modes | np.ndarray) -> FloatArray:
    if isinstance(modes, Modes):
        return np.asarray(modes.shapes, dtype=float)
    arr = np.asarray(modes, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise InputError(f"mode shapes must be (n, count), got shape {arr.shape}")
    return arr


def participation(
    modes: Modes | np.ndarray,
    M: Any,
    influence: Any,
    *,
    directions: Sequence[str] | None = None,
) -> Participation:
    """Participation factors and effective modal masses.

    Parameters
    ----------
    modes
        A :class:`Modes` or M-orthonormal shapes ``(n, count)``.
    M
        Mass matrix ``(n, n)``, sparse or dense.
    influence
        Unit rigid-body motions ``(n, k)``, usually ``k = 6`` (translations x, y, z and
        rotations about x, y, z through the caller's reference point).
    directions
        Names of the ``k`` columns; default ``x, y, z, rx, ry, rz`` for ``k = 6``, else
        ``d0, d1, ...``.

    Returns
    -------
    Participation
        Factors, effective masses, total masses, cumulative fractions.

    Raises
    ------
    InputError
        Inconsistent shapes.
    """
    Phi = _shapes_of(modes)
    n = Phi.shape[0]
    if M is None or not (sp.issparse(M) or isinstance(M, np.ndarray)) or M.shape != (n, n):
        raise InputError(f"wrong M dimensions {getattr(M, 'shape', None)}, should be ({n}, {n})")
    r = np.asarray(influence, dtype=float)
    if r.ndim == 1:
        r = r[:, None]
    if r.ndim != 2 or r.shape[0] != n:
        raise InputError(f"wrong influence dimensions {np.shape(influence)}, should be ({n}, k)")
    k = r.shape[1]
    if directions is None:
        names = DEFAULT_DIRECTIONS if k == 6 else tuple(f"d{i}" for i in range(k))
    else:
        names = tuple(str(d) for d in directions)
        if len(names) != k:
            raise InputError(f"{len(names)} direction names {names!r} for {k} influence columns")
    Mr = np.asarray(M @ r)
    gamma = Phi.T @ Mr
    eff = gamma**2
    total = np.einsum("ij,ij->j", r, Mr)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(total > 0, np.cumsum(eff, axis=0) / np.where(total > 0, total, 1.0), np.nan)
    return Participation(gamma, eff, total, frac, names)


def mac(phi_a: Any, phi_b: Any, M: Any = None) -> FloatArray:
    """Modal assurance criterion matrix, plain or mass-weighted.

    Parameters
    ----------
    phi_a
        Shapes ``(n, a)`` (or one vector ``(n,)``).
    phi_b
        Shapes ``(n, b)`` (or ``(n,)``).
    M
        Weight ``(n, n)`` (sparse or dense); ``None`` for the plain MAC.

    Returns
    -------
    numpy.ndarray
        ``(a, b)`` with entries in ``[0, 1]``; 0 where a vector has zero norm.

    Raises
    ------
    InputError
        Inconsistent shapes.
    """
    A = _shapes_of(np.asarray(phi_a, dtype=float))
    B = _shapes_of(np.asarray(phi_b, dtype=float))
    if A.shape[0] != B.shape[0]:
        raise InputError(f"mode shapes have different lengths {A.shape[0]} and {B.shape[0]}")
    n = A.shape[0]
    if M is None:
        WB = B
        WA = A
    else:
        if getattr(M, "shape", None) != (n, n):
            raise InputError(
                f"wrong M dimensions {getattr(M, 'shape', None)}, should be ({n}, {n})"
            )
        WB = np.asarray(M @ B)
        WA = np.asarray(M @ A)
    cross = A.T @ WB
    na = np.einsum("ij,ij->j", A, WA)
    nb = np.einsum("ij,ij->j", B, WB)
    den = np.outer(na, nb)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(den > 0, cross**2 / np.where(den > 0, den, 1.0), 0.0)
    return np.asarray(out, dtype=float)
