"""Eigenvalues of a symmetric pencil certified by exact-enough Sturm counts.

A dense ``eigh`` of a stiff pencil is accurate only to about ``eps * lambda_max`` in absolute
terms, so its lowest eigenvalues may carry relative errors of ``eps * lambda_max / lambda_1``
(2e-9 on a 40-element lumped cantilever). A reference for tests must do better than the
solvers it checks. This module proves an interval for every eigenvalue instead:

By Sylvester's law of inertia, the number of negative pivots of ``K - sigma M = L D L^T`` is the
number of finite eigenvalues of ``K x = lambda M x`` below ``sigma`` (``K`` positive
semi-definite, ``M`` positive semi-definite, ``sigma`` not an eigenvalue; the infinite
eigenvalues of a singular ``M`` never count). If ``count(lo) <= i < count(hi)``, the ``i``-th
eigenvalue (0-based, ascending) lies in ``[lo, hi)``. Bisection on that predicate brackets
every eigenvalue, repeated ones included, to any relative width.

The pivots are computed in decimal arithmetic with :data:`DIGITS` significant digits on the exact
binary values of the matrix entries (``Decimal(float)`` is exact), exploiting the band of the
matrices. By the backward stability of LDLᵀ (Higham, *Accuracy and Stability of Numerical
Algorithms*, 2nd ed., SIAM 2002, §10.4 and Thm. 10.3 for the symmetric indefinite case), the
computed inertia is the exact inertia of ``K - sigma M + E`` with ``|E| <= c n u |L||D||L^T|``,
``u = 10**(1 - DIGITS)``. With ``u = 1e-49`` the perturbation stays far below the 1e-13 relative
bracket widths used here unless the element growth exceeds ~1e30, which banded stiffness pencils
with shifts between their eigenvalues do not produce; a zero pivot raises instead of guessing.

References
----------
B. N. Parlett, *The Symmetric Eigenvalue Problem*, SIAM 1998, §3.3 (Sylvester's inertia and
spectrum slicing) and §15 (the pencil ``K - sigma M``).
"""

from __future__ import annotations

import decimal
from decimal import Decimal
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from modalink.exceptions import InputError

__all__ = ["DIGITS", "banded", "certified_eigenvalues", "sturm_count"]

#: Significant decimal digits of the pivots (see the module docstring for why this suffices).
DIGITS = 50


def _band(
    K: Any, M: Any
) -> tuple[int, dict[tuple[int, int], Decimal], dict[tuple[int, int], Decimal]]:
    """Upper-triangle entries of K and M as exact decimals, and the half-bandwidth."""
    n = K.shape[0]
    if K.shape != (n, n) or M.shape != (n, n):
        raise InputError(f"K and M must be square of one size, got {K.shape} and {M.shape}")
    entries: list[dict[tuple[int, int], Decimal]] = []
    width = 0
    for A in (K, M):
        coo = sp.triu(sp.coo_matrix(A)).tocoo()
        if not np.all(np.isfinite(coo.data)):
            raise InputError("the pencil has non-finite entries")
        found = {
            (int(i), int(j)): Decimal(float(v))
            for i, j, v in zip(coo.row, coo.col, coo.data, strict=True)
            if v != 0.0
        }
        if found:
            width = max(width, max(j - i for i, j in found))
        entries.append(found)
    return width, entries[0], entries[1]


def banded(K: Any, M: Any) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """The pencil permuted symmetrically by reverse Cuthill-McKee (same eigenvalues).

    Parameters
    ----------
    K, M
        Square matrices of one size, dense or sparse.

    Returns
    -------
    K, M
        ``P K P^T`` and ``P M P^T`` as CSR matrices, with the entries of the input unchanged.
    """
    Ks, Ms = sp.csr_matrix(K), sp.csr_matrix(M)
    if Ks.shape != Ms.shape or Ks.shape[0] != Ks.shape[1]:
        raise InputError(f"K and M must be square of one size, got {Ks.shape} and {Ms.shape}")
    pattern = (abs(Ks) + abs(Ms)).tocsr()
    perm = reverse_cuthill_mckee(pattern, symmetric_mode=True)
    return Ks[perm][:, perm].tocsr(), Ms[perm][:, perm].tocsr()


class _Pencil:
    """K - sigma M in band storage, ready for repeated inertia counts."""

    def __init__(self, K: Any, M: Any) -> None:
        self.n = int(K.shape[0])
        self.width, self.k, self.m = _band(K, M)

    def count(self, sigma: float) -> int:
        """Negative pivots of the LDLᵀ factorization of K - sigma M (no pivoting)."""
        n, b = self.n, self.width
        with decimal.localcontext() as ctx:
            ctx.prec = DIGITS
            s = Decimal(float(sigma))
            # rows[i][d] holds entry (i, i + d) of the trailing matrix, d = 0..b
            rows = [[Decimal(0)] * (b + 1) for _ in range(n)]
            for (i, j), v in self.k.items():
                rows[i][j - i] += v
            for (i, j), v in self.m.items():
                rows[i][j - i] -= s * v
            negative = 0
            for p in range(n):
                row = rows[p]
                d = row[0]
                if d == 0:
                    raise ZeroDivisionError(
                        f"zero pivot at {p}: sigma = {sigma!r} hits an eigenvalue"
                    )
                if d < 0:
                    negative += 1
                reach = min(b, n - 1 - p)
                for a in range(1, reach + 1):
                    if row[a] == 0:
                        continue
                    factor = row[a] / d
                    target = rows[p + a]
                    for c in range(a, reach + 1):
                        if row[c] != 0:
                            target[c - a] -= factor * row[c]
            return negative


def sturm_count(K: Any, M: Any, sigma: float) -> int:
    """Number of finite eigenvalues of ``K x = lambda M x`` below ``sigma``.

    Parameters
    ----------
    K, M
        Symmetric positive semi-definite matrices (dense or sparse) of one size; only their
        upper triangles are read.
    sigma
        The shift; must not be an eigenvalue of a leading block of ``K - sigma M``.

    Returns
    -------
    int
        The negative inertia of ``K - sigma M``, computed with :data:`DIGITS` digits.

    Raises
    ------
    ZeroDivisionError
        When a pivot is exactly zero (the shift hits an eigenvalue of a leading block).
    """
    return _Pencil(K, M).count(sigma)


def certified_eigenvalues(
    K: Any, M: Any, estimates: Any, rtol: float = 1e-13, atol: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Bracket the lowest eigenvalues of a pencil by bisection on Sturm counts.

    Parameters
    ----------
    K, M
        Symmetric positive semi-definite pencil (see :func:`sturm_count`).
    estimates
        Approximations of the eigenvalues ``0 .. len(estimates) - 1`` (ascending), e.g. from a
        dense ``eigh``; they only seed the brackets.
    rtol, atol
        Target half-width of each bracket: ``rtol * |lambda| + atol`` (``atol`` for zero
        eigenvalues, e.g. rigid-body modes).

    Returns
    -------
    values, halfwidths
        Midpoints of the proven brackets and their half-widths: eigenvalue ``i`` lies within
        ``halfwidths[i]`` of ``values[i]``.
    """
    pencil = _Pencil(*banded(K, M))  # the band sets the cost of every count
    est = np.asarray(estimates, dtype=float)
    if est.ndim != 1 or not np.all(np.isfinite(est)):
        raise InputError(f"estimates must be a finite 1-D array, got {estimates!r}")
    if rtol <= 0.0 and atol <= 0.0:
        raise InputError(f"rtol or atol must be > 0, got rtol={rtol!r}, atol={atol!r}")
    values = np.empty(est.size)
    half = np.empty(est.size)

    def probe(x: float) -> tuple[float, int]:
        """The count at x, or at the next float above when x hits a leading block's eigenvalue."""
        try:
            return x, pencil.count(x)
        except ZeroDivisionError:
            x = float(np.nextafter(x, np.inf))
            return x, pencil.count(x)

    for i, guess in enumerate(est):
        target = rtol * abs(guess) + atol
        # widen a bracket around the estimate until it provably holds eigenvalue i
        width = max(target, 1e-300)
        for _ in range(200):
            (lo, c_lo), (hi, c_hi) = probe(guess - width), probe(guess + width)
            if c_lo <= i < c_hi:
                break
            width *= 16.0
        else:  # pragma: no cover - the estimates were not of this pencil
            raise InputError(f"no bracket found for eigenvalue {i} near {guess!r}")
        # bisection keeps count(lo) <= i < count(hi)
        while (hi - lo) / 2.0 > rtol * max(abs(lo), abs(hi)) + atol:
            mid, c_mid = probe(0.5 * (lo + hi))
            if not lo < mid < hi:
                break
            if c_mid > i:
                hi = mid
            else:
                lo = mid
        values[i] = 0.5 * (lo + hi)
        half[i] = 0.5 * (hi - lo)
    return values, half
