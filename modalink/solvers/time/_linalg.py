"""Private linear-algebra and argument helpers of the time integrators.

Everything here is internal to :mod:`modalink.solvers.time`; the public API re-exports
nothing from this module.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError, SingularSystemError
from modalink.vocabulary import FloatArray, read_only

__all__ = [
    "Factorized",
    "as_finite_float",
    "as_positive_float",
    "as_sparse_matrix",
    "as_vector",
    "check_symmetric",
    "massless_rows",
    "read_only",
]


#: normwise backward error above which the no-pivoting factorization is redone with pivoting
_BACKWARD_ERROR_TOL = 1e-10


def as_finite_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float or raise :class:`InputError` quoting it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InputError(f"{name} must be finite, got {value!r}")
    return out


def as_positive_float(value: Any, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise :class:`InputError` quoting it."""
    out = as_finite_float(value, name)
    if out <= 0.0:
        raise InputError(f"{name} must be > 0, got {value!r}")
    return out


def as_nonnegative_int(value: Any, name: str) -> int:
    """Return ``value`` as an int >= 0 or raise :class:`InputError` quoting it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer >= 0, got {value!r}")
    out = int(value)
    if out < 0:
        raise InputError(f"{name} must be an integer >= 0, got {value!r}")
    return out


def as_vector(value: ArrayLike | None, n: int, name: str, t: float | None = None) -> FloatArray:
    """Return a fresh finite float vector of shape ``(n,)`` (``None`` gives zeros).

    ``t``, if given, is quoted in the messages (for load vectors ``R(t)``).
    """
    if value is None:
        return np.zeros(n)
    where = "" if t is None else f" at t = {t!r}"
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name} must be a real vector of shape ({n},){where}, got {value!r}"
        ) from exc
    if out.shape != (n,):
        raise InputError(f"{name} must have shape ({n},){where}, got shape {out.shape}")
    if not np.isfinite(out).all():
        bad = int(np.flatnonzero(~np.isfinite(out))[0])
        raise InputError(f"{name} must be finite{where}, got {name}[{bad}] = {out[bad]!r}")
    return out


def as_sparse_matrix(value: Any, name: str) -> sp.csr_array:
    """Return a square, finite CSR copy of a dense or sparse matrix."""
    try:
        mat = sp.csr_array(value, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a 2-D real matrix, got {value!r}") from exc
    if mat.ndim != 2 or mat.shape[0] != mat.shape[1]:
        raise InputError(f"{name} must be square, got shape {mat.shape}")
    mat.sum_duplicates()
    if not np.all(np.isfinite(mat.data)):
        raise InputError(f"{name} has non-finite entries")
    mat.eliminate_zeros()
    mat.sort_indices()
    return mat


def check_symmetric(mat: sp.csr_array, name: str, rtol: float = 1e-10) -> None:
    """Raise :class:`InputError` unless ``mat`` is symmetric to ``rtol`` (max-norm)."""
    if mat.nnz == 0:
        return
    scale = float(np.max(np.abs(mat.data)))
    diff = mat - mat.T
    asym = float(np.max(np.abs(diff.data))) if diff.nnz else 0.0
    if asym > rtol * scale:
        raise InputError(
            f"{name} must be symmetric: max |{name} - {name}^T| = {asym!r} "
            f"(max |{name}| = {scale!r})"
        )


def massless_rows(mat: sp.csr_array) -> NDArray[np.intp]:
    """Indices of the rows of ``mat`` that are entirely zero (massless DOFs of a mass matrix)."""
    counts = np.diff(mat.indptr)
    return np.flatnonzero(counts == 0)


class Factorized:
    """A sparse matrix factored once with SuperLU, reused for every solve.

    The matrix is first factored in SuperLU's symmetric mode (minimum degree on
    ``A^T + A``, no pivoting: a Cholesky-like ``LDL^T`` for the symmetric positive
    definite effective matrices of the integrators). A residual check on one random
    right-hand side guards that choice; if it fails the matrix is refactored with
    SuperLU's default partial pivoting.

    Parameters
    ----------
    mat
        Square sparse matrix.
    what
        Words for error messages, e.g. ``"the effective stiffness K + a0 M + a1 C"``.

    Raises
    ------
    SingularSystemError
        If the matrix is singular.
    """

    def __init__(self, mat: sp.csr_array, what: str) -> None:
        self.n = int(mat.shape[0])
        self.what = what
        csc = sp.csc_matrix(mat)
        try:
            lu = spla.splu(
                csc,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
            ok = self._residual_ok(lu, csc)
        except RuntimeError:
            ok = False
        if not ok:
            try:
                lu = spla.splu(csc)
            except RuntimeError as exc:
                raise SingularSystemError(
                    f"{what} is singular (SuperLU: {exc}); a mechanism or a missing support?"
                ) from exc
            if not self._residual_ok(lu, csc):
                raise SingularSystemError(f"{what} is numerically singular")
        self._lu = lu

    def _residual_ok(self, lu: Any, csc: Any) -> bool:
        if self.n == 0:
            return True
        rng = np.random.default_rng(12345)
        x = rng.standard_normal(self.n)
        b = csc @ x
        norm_a = float(abs(csc).sum(axis=1).max())
        with np.errstate(all="ignore"):
            y = lu.solve(b)
            if not np.all(np.isfinite(y)):
                return False
            res = float(np.max(np.abs(csc @ y - b)))
            scale = norm_a * float(np.max(np.abs(y))) + float(np.max(np.abs(b)))
        return res <= _BACKWARD_ERROR_TOL * scale

    def solve(self, rhs: FloatArray) -> FloatArray:
        """Solve ``A x = rhs`` (``rhs`` of shape ``(n,)`` or ``(n, k)``)."""
        out: FloatArray = self._lu.solve(np.asarray(rhs, dtype=float))
        return out
