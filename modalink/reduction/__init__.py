"""Reduced-order models of a moving mechanism: U ≈ V(θ) q, integrated online at size r.

A reduced model is built once (offline) from a scene's parametrised elastic model
(:mod:`modalink.assembly.parametric`) and then evaluated at every position at the cost of sums
of small precomputed matrices (online). Every method satisfies :class:`ReducedModel`, so the
transient stepper of :mod:`modalink.solvers.time.varying` integrates any of them with the very
recurrence of the direct path (on the r × r Galerkin-projected equations).

Methods: ``cycle-basis`` (one basis for the whole crank cycle) and ``craig-bampton``
(component mode synthesis per body).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from modalink.vocabulary import FloatArray

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState
    from modalink.solvers.time.varying import StepMatrices

__all__ = ["ReducedModel"]


@runtime_checkable
class ReducedModel(Protocol):
    """What the reduced path needs of a reduced-order model.

    Attributes
    ----------
    method
        ``"cycle-basis"`` or ``"craig-bampton"``.
    size
        The number r of generalized coordinates.
    offline_seconds
        Wall time spent building the model.
    """

    method: str
    size: int
    offline_seconds: float

    def at(self, state: KinematicState, t: float = 0.0) -> StepMatrices:
        """The projected equations ``Vᵀ K V``, ``Vᵀ M V``, ``Vᵀ C V`` (dense r × r) and ``Vᵀ R``."""
        ...

    def basis(self, state: KinematicState) -> FloatArray:
        """``V(θ)`` as a dense ``(n, r)`` array over the free DOFs of the full model."""
        ...

    def transfer(self, old: KinematicState, new: KinematicState) -> FloatArray | None:
        """``P`` carrying coordinates of the basis at ``old`` into the basis at ``new``.

        ``None`` for a basis that does not change with the configuration (the cycle basis).
        """
        ...

    def describe(self) -> dict[str, Any]:
        """The JSON ``basis`` document: at least ``method``, ``size`` and ``offline_seconds``."""
        ...
