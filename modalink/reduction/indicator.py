"""The a-posteriori error indicator of a reduced run: the full residual, as a displacement.

The reduced solution ``U = V q`` satisfies the Newmark relations of the direct path exactly
(they are linear), and the Galerkin-projected balance; what it misses is the part of the full
balance outside the basis. At a sampled step the indicator forms the residual of the FULL
discrete balance of the step (docs/theory.md §4.5) at the reduced states of the step's two ends,

    r = (1 − αf)(R₁ − K₁U₁ − C₁U̇₁) + αf (R₀ − K₀U₀ − C₀U̇₀) − (1 − αm) M₁Ü₁ − αm M₀Ü₀

(zero for the direct path's own solution; ``Vᵀ r = 0`` by construction), turns it into a
displacement by one solve with the full ``K₁``, ``e = K₁⁻¹ r`` (the quasi-static response to
the forces the basis does not carry: the error ``U_direct − V q`` obeys the full discrete
equations driven by ``r``, and the KED response is quasi-static below the lowest mode, docs
§9.3), and measures it as the comparison does: per output, the largest ``|S e|`` over the
sampled steps divided by the peak ``|S V q|`` over the run, the largest over the outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from modalink.assembly.parametric import ParametricMatrices
from modalink.solvers.time.varying import DENSE_MAX_DOFS
from modalink.vocabulary import FloatArray

__all__ = [
    "INDICATOR_STEPS",
    "MIN_STEPS",
    "STEPS_PER_SAMPLE",
    "BalanceState",
    "indicator_steps",
    "residual_displacement",
]

#: sampled steps of a run (evenly spaced, the last included): ~10 a revolution over the
#: 5 revolutions of the paper scene, two full evaluations and one full solve each; a short run
#: samples one step in :data:`STEPS_PER_SAMPLE`, at least :data:`MIN_STEPS`
INDICATOR_STEPS = 48
STEPS_PER_SAMPLE = 12
MIN_STEPS = 4


@dataclass(frozen=True)
class BalanceState:
    """One end of a step: the full model's matrices there and the state ``(U, U̇, Ü)``."""

    matrices: ParametricMatrices
    u: FloatArray
    v: FloatArray
    a: FloatArray


def indicator_steps(n_steps: int, count: int = INDICATOR_STEPS) -> frozenset[int]:
    """The steps ``1 .. n_steps`` at which the indicator is evaluated (evenly spaced).

    ``min(count, max(MIN_STEPS, n_steps // STEPS_PER_SAMPLE))`` of them, never more than the
    steps.
    """
    k = min(count, max(MIN_STEPS, n_steps // STEPS_PER_SAMPLE), n_steps)
    return frozenset(int(round(x)) for x in np.linspace(n_steps / k, n_steps, k))


def _forces(b: BalanceState, rayleigh: tuple[float, float] | None) -> FloatArray:
    """``R − K U − C U̇`` of one end."""
    m = b.matrices
    f = m.R - m.K @ b.u
    if rayleigh is not None:
        f = f - rayleigh[0] * (m.M @ b.v) - rayleigh[1] * (m.K @ b.v)
    return np.asarray(f)


def residual_displacement(
    new: BalanceState,
    old: BalanceState | None,
    alpha_m: float,
    alpha_f: float,
    rayleigh: tuple[float, float] | None,
) -> FloatArray:
    """``K₁⁻¹ r`` of the full balance of one step (module docs) over the free DOFs.

    ``old`` may be ``None`` for Newmark (``alpha_m = alpha_f = 0``).
    """
    r = (1.0 - alpha_f) * _forces(new, rayleigh) - (1.0 - alpha_m) * (new.matrices.M @ new.a)
    if alpha_f or alpha_m:
        assert old is not None
        r = r + alpha_f * _forces(old, rayleigh) - alpha_m * (old.matrices.M @ old.a)
    K = new.matrices
    n = K.pattern.n
    if n <= DENSE_MAX_DOFS:
        dense = K.pattern.dense(K.k_data)
        return np.asarray(sla.cho_solve(sla.cho_factor(dense), r))
    Ks = sp.csc_matrix(K.K)
    Ks.eliminate_zeros()
    return np.asarray(spla.splu(Ks, permc_spec="MMD_AT_PLUS_A").solve(r))
