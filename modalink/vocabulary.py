"""The names, defaults and small helpers every layer shares, each defined once.

This module is the base of the layer order (see ``tests/test_layers.py``): every layer may
import it, and it imports nothing from modalink. What lives here is vocabulary, not behaviour:

* the names a user may write in a scene, on the command line or in the API: beam theories
  (:data:`BEAM_THEORIES`), mass matrices (:data:`MASS_TYPES`), eigen-solver backends
  (:data:`SOLVERS`), direct integrators (:data:`INTEGRATORS`), solution paths (:data:`PATHS`),
  modal-path integrations (:data:`MODAL_INTEGRATIONS`); each is a ``Literal`` type and the
  tuple of its values, derived from the type so that the two cannot drift;
* the defaults that more than one layer needs (the mode count, the solver, the seed);
* the array alias :data:`FloatArray` and the read-only-array helpers :func:`read_only` and
  :func:`frozen`;
* the JSON rule for non-finite numbers, :func:`json_float`.
"""

from __future__ import annotations

import math
from typing import Any, Literal, TypeVar, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BEAM_THEORIES",
    "DEFAULT_INTEGRATOR",
    "DEFAULT_MODAL_COUNT",
    "DEFAULT_MODE_COUNT",
    "DEFAULT_PATHS",
    "DEFAULT_SEED",
    "DEFAULT_SOLVER",
    "INTEGRATORS",
    "MASS_TYPES",
    "MODAL_INTEGRATIONS",
    "PATHS",
    "REDUCTION_METHODS",
    "SOLVERS",
    "BeamTheory",
    "FloatArray",
    "IntegratorName",
    "MassType",
    "ModalIntegration",
    "PathName",
    "ReductionMethod",
    "SolverName",
    "frozen",
    "json_float",
    "read_only",
]

#: A float64 numpy array of any shape.
FloatArray = NDArray[np.float64]

#: Beam theories (scene key ``[model] beam_theory``).
BeamTheory = Literal["euler-bernoulli", "timoshenko"]
BEAM_THEORIES: tuple[BeamTheory, ...] = get_args(BeamTheory)
#: Mass matrices (scene key ``[model] mass``).
MassType = Literal["consistent", "lumped"]
MASS_TYPES: tuple[MassType, ...] = get_args(MassType)

#: Eigen-solver backends of :func:`modalink.solve_modes` (scene key ``[analysis.modes] solver``).
SolverName = Literal["subspace", "arpack", "slepc", "dense"]
SOLVERS: tuple[SolverName, ...] = get_args(SolverName)
DEFAULT_SOLVER: SolverName = "subspace"

#: Direct time integrators (scene key ``[analysis.transient] integrator``).
IntegratorName = Literal["newmark", "hht", "generalized-alpha", "central-difference"]
INTEGRATORS: tuple[IntegratorName, ...] = get_args(IntegratorName)
DEFAULT_INTEGRATOR: IntegratorName = "newmark"

#: Solution paths of a transient (scene key ``[analysis.transient] paths``).
PathName = Literal["direct", "modal", "reduced"]
PATHS: tuple[PathName, ...] = get_args(PathName)
#: The paths a transient runs when the scene names none (the reduced path needs its options).
DEFAULT_PATHS: tuple[PathName, ...] = ("direct", "modal")

#: Reduced-order bases of the ``reduced`` path (``[analysis.transient] reduced.method``).
ReductionMethod = Literal["cycle-basis", "craig-bampton"]
REDUCTION_METHODS: tuple[ReductionMethod, ...] = get_args(ReductionMethod)

#: How the modal path integrates its uncoupled equations (``[analysis.transient.modal]``).
ModalIntegration = Literal["newmark", "exact"]
MODAL_INTEGRATIONS: tuple[ModalIntegration, ...] = get_args(ModalIntegration)

#: Modes computed by ``[analysis.modes]`` and tracked by ``[analysis.sweep]`` by default.
DEFAULT_MODE_COUNT = 10
#: Modes kept by the modal path of a transient by default.
DEFAULT_MODAL_COUNT = 20
#: Seed of the random start vectors when none is given (results reproducible by default).
DEFAULT_SEED = 0

_ArrayT = TypeVar("_ArrayT", bound=np.ndarray)


def read_only(array: _ArrayT) -> _ArrayT:
    """Mark ``array`` read-only in place and return it (no copy).

    Parameters
    ----------
    array
        An array the caller owns (nobody else holds a writable reference).

    Returns
    -------
    numpy.ndarray
        The same object, now with ``flags.writeable`` False.
    """
    array.flags.writeable = False
    return array


def frozen(values: ArrayLike, dtype: Any = float) -> NDArray[Any]:
    """A read-only copy of ``values`` as an array of ``dtype``.

    Parameters
    ----------
    values
        Anything :func:`numpy.array` accepts.
    dtype
        The dtype of the copy (float by default).

    Returns
    -------
    numpy.ndarray
        A new array with ``flags.writeable`` False; ``values`` is not changed.
    """
    out = np.array(values, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


def json_float(x: float | None) -> float | str | None:
    """A float as JSON allows it: ``nan`` and ``None`` give ``null``, ``±inf`` ``"inf"``/``"-inf"``.

    The one rule for non-finite numbers in every JSON document modalink writes. Infinity keeps
    its meaning as a string (a critical time step of ``"inf"`` says "unconditionally stable",
    which ``null`` would lose); ``nan`` means "not available" and becomes ``null``.

    Parameters
    ----------
    x
        A number, or ``None``.

    Returns
    -------
    float or str or None
    """
    if x is None:
        return None
    v = float(x)
    if math.isnan(v):
        return None
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v
