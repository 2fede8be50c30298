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

from modalink.exceptions import InputError
from modalink.vocabulary import FloatArray

if TYPE_CHECKING:
    from modalink.assembly.parametric import ParametricModel
    from modalink.kinematics import KinematicState
    from modalink.scene.types import ReducedOptions, Scene
    from modalink.solvers.time.varying import StepMatrices

__all__ = ["ReducedModel", "reduced_model"]


@runtime_checkable
class ReducedModel(Protocol):
    """What the reduced path needs of a reduced-order model.

    ``method``, ``size`` and ``offline_seconds`` are read-only (a frozen dataclass's fields
    satisfy them).
    """

    @property
    def method(self) -> str:
        """``"cycle-basis"`` or ``"craig-bampton"``."""
        ...

    @property
    def size(self) -> int:
        """The number r of generalized coordinates."""
        ...

    @property
    def offline_seconds(self) -> float:
        """Wall time spent building the model."""
        ...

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


def reduced_model(
    scene: Scene,
    options: ReducedOptions,
    model: ParametricModel,
    *,
    rayleigh: tuple[float, float] | None = None,
) -> ReducedModel:
    """Build the reduced model that ``options.method`` names (offline).

    Parameters
    ----------
    scene
        A mechanism scene.
    options
        ``[analysis.transient] reduced``.
    model
        The scene's parametrised model.
    rayleigh
        ``(alpha, beta)`` of the Rayleigh damping actually used (the transient's fitted
        coefficients); default: the scene's own.

    Returns
    -------
    ReducedModel

    Raises
    ------
    InputError
        An unknown method, or a method that is not available.
    """
    if options.method == "cycle-basis":
        from modalink.reduction.cycle import cycle_basis_model

        return cycle_basis_model(scene, options, model, rayleigh=rayleigh)
    if options.method == "craig-bampton":
        from modalink.reduction.craig_bampton import craig_bampton_model

        built: ReducedModel = craig_bampton_model(scene, options, model, rayleigh=rayleigh)
        return built
    raise InputError(
        f"{scene.file}: analysis.transient.reduced.method: expected 'cycle-basis' or "
        f"'craig-bampton', got {options.method!r}"
    )
