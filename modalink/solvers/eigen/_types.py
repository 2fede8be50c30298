"""Types shared by the eigen backends and the interface (private)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from modalink.vocabulary import FloatArray

__all__ = ["FloatArray", "ProblemInfo", "RawSolution", "RngLike"]

RngLike = np.random.Generator | int | None


class RawSolution(NamedTuple):
    """What a backend hook ``_solve`` returns, before normalization and certification.

    Attributes
    ----------
    eigenvalues
        Approximate eigenvalues, shape ``(m,)``, any order.
    vectors
        Approximate eigenvectors as columns, shape ``(n, m)``, any scaling.
    iterations
        Backend iterations (subspace iterations, ARPACK/SLEPc restarts; 1 for dense).
    detail
        Backend detail for the certificate (e.g. ``"krylovschur"``), or ``""``.
    shift
        The spectral shift the backend actually used (``None``: none).
    operator
        ``B -> (K - sigma M)^{-1} B`` with the backend's factorization (``sigma`` = ``shift``,
        0 for ``None``), if it has one: the interface polishes the modes with it
        (:func:`~modalink.solvers.eigen.certificate.normalize`). ``None``: the interface
        factors ``K - sigma M`` itself.
    """

    eigenvalues: FloatArray
    vectors: FloatArray
    iterations: int
    detail: str = ""
    shift: float | None = None
    operator: Callable[[FloatArray], FloatArray] | None = None


@dataclass(frozen=True)
class ProblemInfo:
    """Cheap facts about a validated pencil ``(K, M)``, computed once by the interface.

    Attributes
    ----------
    n
        Number of DOFs.
    massless
        Boolean mask of the massless DOFs (rows of ``M`` that are entirely zero).
    finite_size
        Size of the finite spectrum, ``n - massless.sum()``.
    lambda_ref
        ``max k_ii / m_ii`` over the DOFs with ``m_ii > 0``: a Rayleigh quotient, so a lower
        bound of the largest eigenvalue and in practice of its order.
    lambda_mean
        ``mean(k_ii) / mean(m_ii)`` over the massive DOFs: a typical eigenvalue.
    zero_tolerance
        ``1e-14 * lambda_ref``: eigenvalues with ``|lambda|`` below it count as zero
        (rigid-body modes or mechanisms); see :func:`modalink.solvers.eigen.solve_modes`.
    """

    n: int
    massless: NDArray[np.bool_]
    finite_size: int
    lambda_ref: float
    lambda_mean: float
    zero_tolerance: float

    def __post_init__(self) -> None:
        mask = np.array(self.massless, dtype=bool)
        mask.setflags(write=False)
        object.__setattr__(self, "massless", mask)

    @property
    def suggested_shift(self) -> float:
        """A safe negative spectral shift, ``-1e-6 * lambda_mean``.

        Small against a typical eigenvalue (so it hardly changes the spectral
        transformation of the wanted low modes) but it makes ``K - sigma M`` positive
        definite even when ``K`` has rigid-body modes.
        """
        return -1e-6 * self.lambda_mean
