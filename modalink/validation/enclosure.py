"""Prove that computed eigenvalues lie within a tolerance of the exact ones, by Sturm counts.

A test that compares a solver with a dense ``eigh`` inherits ``eigh``'s error, about
``eps * lambda_max`` absolute, i.e. ``eps * lambda_max / lambda_i`` relative on eigenvalue ``i``
(7e-10 on the paper linkage, whose ``lambda_max / lambda_1`` is ~5e7), and that error changes with
the BLAS kernel. This module checks the claim itself instead: eigenvalue ``i`` of
``K x = lambda M x`` lies in ``[lo, hi)`` if ``count(lo) <= i < count(hi)``, where ``count(s)`` is
the number of finite eigenvalues below ``s``, the negative inertia of ``K - s M`` computed in
50-digit arithmetic by :func:`modalink.validation.inertia.sturm_count` (see that module for why
the counts are exact). Two counts per eigenvalue decide a tolerance, where bisecting a bracket
(:func:`modalink.validation.inertia.certified_eigenvalues`) takes some fifty.

The pencil is first permuted by reverse Cuthill-McKee (the same eigenvalues, exactly: a
permutation moves entries without rounding them), which cuts the half-bandwidth of an assembled
linkage from ~130 to ~20 and the cost of a count, ``O(n b^2)``, accordingly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from modalink.exceptions import InputError
from modalink.validation.inertia import banded, sturm_count

__all__ = ["banded", "eigenvalues_enclosed"]


def eigenvalues_enclosed(K: Any, M: Any, values: Any, rtol: float, atol: float = 0.0) -> np.ndarray:
    """Which ``values[i]`` provably lie within ``rtol * |values[i]| + atol`` of eigenvalue ``i``.

    Parameters
    ----------
    K, M
        Symmetric positive semi-definite matrices of one size (dense or sparse), the pencil
        ``K x = lambda M x``; the infinite eigenvalues of a singular ``M`` never count.
    values
        Claimed lowest finite eigenvalues, ascending, 0-based: ``values[i]`` claims eigenvalue
        ``i``.
    rtol, atol
        The tolerance to prove, relative to ``|values[i]|`` and absolute.

    Returns
    -------
    numpy.ndarray
        Booleans: ``True`` where ``count(v - w) <= i < count(v + w)``, ``w`` the tolerance, i.e.
        where the exact eigenvalue ``i`` lies in ``[v - w, v + w)``.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or not np.all(np.isfinite(v)):
        raise InputError(f"values must be a finite 1-D array, got {values!r}")
    if rtol < 0.0 or atol < 0.0 or rtol + atol <= 0.0:
        raise InputError(f"rtol and atol must be >= 0 and not both 0, got {rtol!r}, {atol!r}")
    Kb, Mb = banded(K, M)

    def count(x: float) -> int:
        try:
            return sturm_count(Kb, Mb, x)
        except ZeroDivisionError:  # x hits an eigenvalue of a leading block: step off it
            return sturm_count(Kb, Mb, float(np.nextafter(x, np.inf)))

    ok = np.empty(v.size, dtype=bool)
    for i, x in enumerate(v):
        w = rtol * abs(x) + atol
        ok[i] = count(x - w) <= i < count(x + w)
    return ok
