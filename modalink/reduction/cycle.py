"""One reduced basis for the whole crank cycle: modes and load responses, by an M-weighted POD.

Offline (docs/theory.md §9.1), at ``samples`` crank positions over a revolution:

* the lowest modes of K(θ), M(θ) (:data:`MODES_PER_SAMPLE`, fewer for a small model);
* the quasi-static responses ``K(θ)⁻¹ f`` of the KED load patterns: for each body the 15
  patterns of its rigid field (the body-frame field ``R_bᵀ (g − a_O + B_b X_O)``, the 9 entries
  of ``R_bᵀ B_b`` and ``R_bᵀ α_b`` of :mod:`modalink.reduction.affine`), each scaled by its
  coefficient at that position (so the patterns weigh what they weigh in the real load), the
  ground's gravity load and every nodal load: the load-dependent Ritz vectors that Nastran's
  RESVEC adds to a modal basis. The modes are scaled to the largest load response of their
  position.

The snapshots ``X`` are combined by a POD in the inner product of the reference mass
``M̄ = M(θ0)``: the singular values of ``Lᵀ X`` for ``M̄ = L Lᵀ``, computed from QRs of the
snapshots, position by position and then of what each keeps (:func:`_pod`), and ``V`` the
leading ``r`` left singular vectors mapped back (M̄-orthonormal).
Online the model is the projected affine sum of
:mod:`modalink.reduction.affine`: ``Vᵀ K(θ) V`` etc. as r × r sums. ``size = "all"`` is the
parametrised model itself (``V = I``), so the reduced path then solves the direct path's
equations.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from modalink.assembly.parametric import ParametricModel
from modalink.exceptions import InputError, NumericalError
from modalink.reduction.affine import (
    AffineProjection,
    _load_terms,
    coefficients,
    project_affine,
    scalar_data,
)
from modalink.scene.types import ReducedOptions, Scene
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time.varying import DENSE_MAX_DOFS, StepMatrices, dense_step_modes
from modalink.vocabulary import FloatArray

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = ["MODES_PER_SAMPLE", "CycleBasisModel", "FullModel", "cycle_basis_model"]

#: modes per sampled position (the lowest; the KED response lives in the low modes and the
#: load responses, and the POD keeps what they share)
MODES_PER_SAMPLE = 16
#: positions over a revolution whose matrix coefficients find their span (the compression of
#: :meth:`~modalink.reduction.affine.AffineProjection.compressed`; 5 functions a body turning
#: about a fixed axis, at most 35 for any rotation)
COEFFICIENT_SAMPLES = 72
#: singular values below this fraction of the largest are round-off of the snapshots (their
#: solves and the QR carry ~1e-14 relative; 1e-11 leaves a margin) and are never kept
_POD_FLOOR = 1e-11


@dataclass(frozen=True, eq=False)
class CycleBasisModel:
    """The cycle-basis reduced model (satisfies :class:`~modalink.reduction.ReducedModel`).

    Attributes
    ----------
    method
        ``"cycle-basis"``.
    size
        r, the number of basis vectors.
    offline_seconds
        Time spent on the snapshots, the POD and the projection.
    V
        The ``(n, r)`` basis (M̄-orthonormal).
    singular_values
        The POD's singular values, relative to the largest (all resolved ones).
    """

    method: str
    size: int
    offline_seconds: float
    V: FloatArray
    singular_values: FloatArray
    samples: int
    snapshots: int
    rayleigh: tuple[float, float] | None
    projection: AffineProjection
    notes: tuple[str, ...] = field(default=())

    def at(self, state: KinematicState, t: float = 0.0) -> StepMatrices:
        """``Vᵀ K V``, ``Vᵀ M V``, ``Vᵀ C V`` (dense r × r) and ``Vᵀ R`` at a position."""
        K, M, R = self.projection.at(state, t)
        C = None if self.rayleigh is None else self.rayleigh[0] * M + self.rayleigh[1] * K
        return StepMatrices(K=K, M=M, C=C, R=R)

    def basis(self, state: KinematicState) -> FloatArray:
        """``V``: the same at every position."""
        return self.V

    def transfer(self, old: KinematicState, new: KinematicState) -> FloatArray | None:
        """``None``: the basis does not change with the configuration."""
        return None

    def describe(self) -> dict[str, Any]:
        """The JSON ``basis`` document."""
        return {
            "method": self.method,
            "size": self.size,
            "offline_seconds": self.offline_seconds,
            "samples": self.samples,
            "snapshots": self.snapshots,
            "singular_values": [float(s) for s in self.singular_values],
        }


@dataclass(frozen=True, eq=False)
class FullModel:
    """``size = "all"``: the parametrised model itself (``V = I``), no projection."""

    method: str
    size: int
    offline_seconds: float
    model: ParametricModel
    rayleigh: tuple[float, float] | None

    def at(self, state: KinematicState, t: float = 0.0) -> StepMatrices:
        """K, M, C and R of the full model (dense for small models, else CSR)."""
        pm = self.model.at(state, t)
        pat = pm.pattern
        cd = None
        if self.rayleigh is not None:
            cd = self.rayleigh[0] * pm.m_data + self.rayleigh[1] * pm.k_data
        if self.size <= DENSE_MAX_DOFS:
            C = None if cd is None else pat.dense(cd)
            return StepMatrices(K=pat.dense(pm.k_data), M=pat.dense(pm.m_data), C=C, R=pm.R)
        return StepMatrices(K=pm.K, M=pm.M, C=None if cd is None else pat.csr(cd), R=pm.R)

    def basis(self, state: KinematicState) -> FloatArray:
        """The identity ``(n, n)``."""
        return np.eye(self.size)

    def transfer(self, old: KinematicState, new: KinematicState) -> FloatArray | None:
        """``None``: the basis does not change."""
        return None

    def describe(self) -> dict[str, Any]:
        """The JSON ``basis`` document."""
        return {"method": self.method, "size": self.size, "offline_seconds": self.offline_seconds}


def _rayleigh(scene: Scene, rayleigh: tuple[float, float] | None) -> tuple[float, float] | None:
    if rayleigh is not None:
        return rayleigh
    d = scene.damping
    if d.kind == "rayleigh":
        return (d.alpha, d.beta)
    if d.kind == "none":
        return None
    raise InputError(
        f"{scene.file}: damping: the cycle basis needs Rayleigh damping (C = alpha M + beta K) "
        f"or none, got {d.kind!r} without fitted coefficients"
    )


def cycle_basis_model(
    scene: Scene,
    options: ReducedOptions,
    model: ParametricModel,
    *,
    rayleigh: tuple[float, float] | None = None,
) -> CycleBasisModel | FullModel:
    """Build the cycle-basis reduced model of a mechanism scene (offline).

    Parameters
    ----------
    scene
        The scene (with a ``[mechanism]``).
    options
        ``[analysis.transient] reduced``: ``size`` (or ``"all"``, or ``None`` to choose it by
        ``tolerance``) and ``samples``.
    model
        The scene's parametrised model (:func:`~modalink.assembly.parametric.parametric_model`).
    rayleigh
        ``(alpha, beta)`` of ``C = alpha M + beta K`` (default: the scene's Rayleigh damping,
        none for ``none``).

    Returns
    -------
    CycleBasisModel or FullModel
        :class:`FullModel` for ``size = "all"``.

    Raises
    ------
    InputError
        Modal damping without coefficients, a model that the parametrisation does not cover,
        or a size beyond what the snapshots resolve.
    """
    start = time.perf_counter()
    ray = _rayleigh(scene, rayleigh)
    if options.size == "all":
        return FullModel(
            method="cycle-basis",
            size=model.n,
            offline_seconds=time.perf_counter() - start,
            model=model,
            rayleigh=ray,
        )
    if not model.exact:
        raise InputError(
            f"{scene.file}: analysis.transient.reduced: the cycle basis projects the "
            f"parametrised model, which this mechanism does not have: {model.reason}"
        )
    blocks, samples = _snapshots(scene, options, model)
    M0 = _reference_mass(scene, model)
    V, sigma, note = _pod(blocks, M0, options, scene.file)
    projection = project_affine(model, V).compressed(_cycle_states(scene))
    return CycleBasisModel(
        method="cycle-basis",
        size=V.shape[1],
        offline_seconds=time.perf_counter() - start,
        V=V,
        singular_values=sigma,
        samples=samples,
        snapshots=sum(b.shape[1] for b in blocks),
        rayleigh=ray,
        projection=projection,
        notes=note,
    )


def _reference_mass(scene: Scene, model: ParametricModel) -> sp.csr_matrix:
    from modalink.kinematics import kinematics

    assert scene.mechanism is not None
    state = kinematics(scene, scene.mechanism.drive.theta0)
    M = model.at(state).M.copy()
    M.eliminate_zeros()
    return M


def _snapshots(
    scene: Scene,
    options: ReducedOptions,
    model: ParametricModel,
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> tuple[list[FloatArray], int]:
    """Modes and scaled load responses at ``options.samples`` positions, a block for each."""
    from modalink.kinematics import MechanismSolver

    assert scene.mechanism is not None
    drive = scene.mechanism.drive
    samples = int(options.samples)
    solver = MechanismSolver(scene)
    d = model._data
    nb = d["n_bodies"]
    y = _load_terms(model)
    n = model.n
    t_rows, t_cols = d["t_rows"], d["t_cols"]
    scalars = scalar_data(model)
    columns: list[FloatArray] = []
    state = None
    prev_modes: FloatArray | None = None
    for k in range(samples):
        theta = drive.theta0 + 2.0 * math.pi * k / samples
        state = solver.solve(theta, state)
        pm = model.at(state)
        K = pm.K.copy()
        K.eliminate_zeros()
        M = pm.M.copy()
        M.eliminate_zeros()
        t_data = model._t_data(state, _rot(state, nb))
        T = sp.csr_matrix((t_data, (t_rows, t_cols)), shape=(d["n_raw"], n))
        _, c_load = coefficients(scalars, state, 0.0)
        # the load patterns at this position: per body and scalar k, Σ_pa R[p, a] ẑ[k] Y_pak
        n_cl = (nb + 1) * 135
        coeff = c_load[:n_cl].reshape(nb + 1, 9, 15)
        parts = []
        for b in range(nb + 1):
            for kk in range(15 if b < nb else 3):
                w = np.zeros(c_load.size)
                w[b * 135 + np.arange(9) * 15 + kk] = coeff[b, :, kk]
                if np.any(w):
                    parts.append(w)
        for j in range(n_cl, c_load.size):
            w = np.zeros(c_load.size)
            w[j] = 1.0
            parts.append(w)
        W = np.array(parts).T
        F = np.asarray(T.T @ (y @ W))
        R = pm.R
        dense = n <= DENSE_MAX_DOFS
        Kd = pm.pattern.dense(pm.k_data) if dense else None
        Md = pm.pattern.dense(pm.m_data) if dense else None
        try:
            if Kd is not None:
                cho = sla.cho_factor(Kd)
                S = np.asarray(sla.cho_solve(cho, np.column_stack([R, F])))
            else:
                lu = spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A")
                S = np.asarray(lu.solve(np.column_stack([R, F])))
        except (RuntimeError, np.linalg.LinAlgError) as exc:
            raise NumericalError(f"{scene.file}: K is singular at theta = {theta:.6g} rad") from exc
        count = min(MODES_PER_SAMPLE, n - int(np.count_nonzero(M.diagonal() == 0.0)))
        quick = dense_step_modes(Kd, Md, count) if Kd is not None and Md is not None else None
        if quick is None:
            kind: Literal["dense", "subspace"] = "dense" if n <= 600 else "subspace"
            modes = solve_modes(
                K, M, count, solver=kind, start=prev_modes if kind == "subspace" else None
            )
            phi, w = np.asarray(modes.shapes), np.sqrt(np.asarray(modes.eigenvalues))
        else:
            phi, w = quick
        prev_modes = phi
        # each mode scaled by its share of the static response, |φᵀ R| / ω²
        part = np.abs(phi.T @ R) / w**2
        columns.append(
            np.hstack([S[:, :1] * weights[0], S[:, 1:] * weights[1], phi * part * weights[2]])
        )
    return columns, samples


def _cycle_states(scene: Scene) -> list[KinematicState]:
    """The kinematic states at :data:`COEFFICIENT_SAMPLES` positions over a revolution."""
    from modalink.kinematics import MechanismSolver

    assert scene.mechanism is not None
    theta0 = scene.mechanism.drive.theta0
    solver = MechanismSolver(scene)
    states = []
    state = None
    for k in range(COEFFICIENT_SAMPLES):
        state = solver.solve(theta0 + 2.0 * math.pi * k / COEFFICIENT_SAMPLES, state)
        states.append(state)
    return states


def _rot(state: KinematicState, nb: int) -> FloatArray:
    rot = np.empty((nb + 1, 3, 3))
    rot[:nb] = state.rotations
    rot[nb] = np.eye(3)
    return rot


def _weighted_svd(X: FloatArray, M0: sp.csr_matrix, file: str) -> tuple[FloatArray, FloatArray]:
    """``(V Σ, Σ)``: the M̄-weighted left singular vectors of ``X`` times their values.

    ``X = Q R`` (Householder), ``Qᵀ M̄ Q = Cᵀ C`` (Cholesky): the singular values of
    ``Lᵀ X`` (``M̄ = L Lᵀ``) are those of ``C R``, whose SVD ``U Σ Wᵀ`` gives the M̄-orthonormal
    ``V = Q C⁻¹ U``, without forming ``Xᵀ M̄ X`` (which would square the singular values).
    """
    Q, Rq = np.linalg.qr(X, mode="reduced")
    G = Q.T @ np.asarray(M0 @ Q)
    try:
        C = sla.cholesky(0.5 * (G + G.T), lower=False)
    except np.linalg.LinAlgError:
        raise InputError(
            f"{file}: analysis.transient.reduced: the reference mass M(theta0) is singular on "
            "the snapshots (massless DOFs); the cycle basis needs a positive definite mass"
        ) from None
    U, sv, _ = np.linalg.svd(C @ Rq, full_matrices=False)
    V = Q @ sla.solve_triangular(C, U, lower=False)
    return V * sv, sv


def _pod(
    blocks: list[FloatArray], M0: sp.csr_matrix, options: ReducedOptions, file: str
) -> tuple[FloatArray, FloatArray, tuple[str, ...]]:
    """The M̄-weighted POD of the snapshot blocks: basis, relative singular values, notes.

    Two levels, exact up to the cut: each position's block is replaced by its own weighted
    singular vectors times their values, ``W_k`` (``Lᵀ W_k`` and ``Lᵀ X_k`` have the same
    ``(·)(·)ᵀ``), dropping those below :data:`_POD_FLOOR` of the block's largest; the POD of
    ``[W_1 … W_s]`` is then that of all the snapshots. Cost: one QR of each block and one of
    the kept columns, instead of one QR of all the snapshots.
    """
    kept = []
    for B in blocks:
        W, sv = _weighted_svd(B, M0, file)
        if sv.size and sv[0] > 0.0:
            kept.append(W[:, sv > _POD_FLOOR * sv[0]])
    if not kept:
        raise NumericalError(f"{file}: the cycle-basis snapshots have no mass-weighted content")
    Vs, sv = _weighted_svd(np.hstack(kept), M0, file)
    top = float(sv[0]) if sv.size else 0.0
    if not (top > 0.0 and math.isfinite(top)):
        raise NumericalError(f"{file}: the cycle-basis snapshots have no mass-weighted content")
    sigma = sv / top
    resolved = int(np.count_nonzero(sigma > _POD_FLOOR))
    notes: tuple[str, ...] = ()
    if options.size is None:
        r = int(np.count_nonzero(sigma > options.tolerance))
        r = max(1, min(r, resolved))
    else:
        r = int(options.size)
        if r > resolved:
            raise InputError(
                f"{file}: analysis.transient.reduced.size: {r} basis vectors asked, the "
                f"cycle-basis snapshots resolve {resolved} (singular values above "
                f'{_POD_FLOOR:g} of the largest); use size <= {resolved} or size = "all"'
            )
    V = Vs[:, :r] / sv[:r]
    return np.ascontiguousarray(V), sigma[:resolved], notes
