"""Element end forces and extreme-fibre stresses of a structure or a moving mechanism.

Offline, once per model (:meth:`StressRecovery.for_structure`,
:meth:`StressRecovery.for_mechanism`): every element's ``k_local Λ₀`` (local stiffness times
its frame at the reference configuration), its end DOFs among the raw DOFs, its body and the
fibre data of its section. Online, per state: the raw DOFs ``u = T q`` (for a mechanism
``T(θ) U`` by :meth:`~modalink.assembly.parametric.ParametricModel.raw_displacements`), one
gather of the element ends and one batched matrix product over all elements for the end forces
(two on a mechanism: the body rotations, then ``k Λ₀``). The local stiffness does not
change as an element turns with its body; its frame at θ is ``R_e(θ) = R_e0 R_bᵀ`` (``R_b`` the
body's rotation from θ0), so ``Λ(θ) u = Λ₀ (R_bᵀ u)`` per 3-vector.

The states: a static state (the initial state ``U0 = K⁻¹ R0``, :func:`static_stresses`), the
modes (:func:`modal_stresses`: stresses of M-normalized modes, per unit modal coordinate), and a
transient's history (:meth:`StressRecovery.tracker`: fed state by state from an ``observe``
hook, it keeps the peak ``|σ|`` of each element with its step, time, crank angle, end and
fibre). Sign conventions and the stress formula: :mod:`modalink.elements.forces` and
docs/theory.md §10.1.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from modalink.assembly.assemble import local_element_matrices
from modalink.assembly.configuration import Configuration, configure
from modalink.assembly.mesh import Mesh, build_mesh
from modalink.elements.forces import (
    FIBRE_NONE,
    FIBRE_RECTANGLE,
    FIBRE_ROUND,
    ExtremeStress,
    FibreTable,
    extreme_stress,
    rotation_blocks,
    section_forces,
)
from modalink.exceptions import InputError, NumericalError
from modalink.scene.sections import extreme_fibres
from modalink.scene.types import Scene
from modalink.vocabulary import FloatArray, read_only

if TYPE_CHECKING:
    from modalink.assembly.parametric import ParametricModel
    from modalink.kinematics import KinematicState

__all__ = [
    "ElementStresses",
    "ModeStresses",
    "PeakStresses",
    "PeakTracker",
    "StaticStresses",
    "StressHistory",
    "StressRecovery",
    "modal_stresses",
    "peak_stress_error",
    "static_stresses",
]


def _fibre_table(scene: Scene, mesh: Mesh) -> FibreTable:
    """The fibre data of every mesh element, from its scene element's section."""
    section_of = {e.id: scene.sections[e.section] for e in scene.elements}
    geo = {}
    for name, sec in scene.sections.items():
        geo[name] = extreme_fibres(sec.shape, sec.A, sec.Iy, sec.Iz)
    n = mesh.n_elements
    kind = np.zeros(n, dtype=np.int64)
    cy, cz = np.zeros(n), np.zeros(n)
    for e, parent in enumerate(mesh.parent):
        g = geo[section_of[int(parent)].name]
        if g is None:
            kind[e] = FIBRE_NONE
            continue
        kind[e] = FIBRE_RECTANGLE if g.kind == "rectangle" else FIBRE_ROUND
        cy[e], cz[e] = g.cy, g.cz
    p = mesh.props
    return FibreTable(
        kind=kind,
        cy=cy,
        cz=cz,
        A=np.array(p["A"]),
        Iy=np.array(p["Iy"]),
        Iz=np.array(p["Iz"]),
    )


@dataclass(frozen=True)
class ElementStresses:
    """The extreme-fibre stress of each element in one state, or ``(k, E)`` for k states.

    Attributes
    ----------
    sigma
        ``(..., E)`` the normal stress of largest magnitude over both ends and the extreme
        fibres (Pa, tension positive); NaN where the section has no shape.
    end
        ``(..., E)`` 1 or 2: the end where it occurs (0 where there is no stress).
    y, z
        ``(..., E)`` local fibre coordinates (m) where it occurs.
    """

    sigma: FloatArray
    end: NDArray[np.int64]
    y: FloatArray
    z: FloatArray


def _worst_end(stress: ExtremeStress) -> ElementStresses:
    """Reduce an :class:`ExtremeStress` of shape ``(..., E, 2)`` over the two ends."""
    mag = np.where(np.isnan(stress.sigma), -1.0, np.abs(stress.sigma))
    end = np.argmax(mag, axis=-1)
    pick = end[..., None]

    def take(x: FloatArray) -> FloatArray:
        return read_only(np.take_along_axis(x, pick, axis=-1)[..., 0])

    avail = ~np.isnan(stress.sigma[..., 0])
    return ElementStresses(
        sigma=take(stress.sigma),
        end=read_only(np.where(avail, end + 1, 0)),
        y=take(stress.y),
        z=take(stress.z),
    )


@dataclass(frozen=True, eq=False)
class StressRecovery:
    """Offline data of the force and stress recovery of one model (module docs).

    Build it with :meth:`for_structure` or :meth:`for_mechanism`.

    Attributes
    ----------
    file
        The scene file (for messages).
    parent
        ``(E,)`` the scene element id of each mesh element.
    element_dofs
        ``(E, 12)`` each element's end DOFs among the raw DOFs.
    kt
        ``(E, 12, 12)`` ``k_local Λ₀``: global end displacements at the reference frame to
        local end forces.
    mt
        ``(E, 12, 12)`` ``m_local Λ₀`` for the dynamic end forces.
    fibres
        The fibre data.
    body
        ``(E,)`` each element's body (index into the state's rotations; the number of bodies
        for the ground), or ``None`` for a fixed structure.
    body_names
        The mechanism's moving bodies in the kinematic state's order (empty for a structure).
    T
        ``u = T q`` of a fixed configuration (``None`` for a mechanism).
    model
        The parametrised model of a mechanism (``None`` for a structure).
    """

    file: str
    parent: NDArray[np.int64]
    element_dofs: NDArray[np.int64]
    kt: FloatArray
    mt: FloatArray
    fibres: FibreTable
    body: NDArray[np.int64] | None
    body_names: tuple[str, ...]
    T: sp.csr_matrix | None
    model: ParametricModel | None

    # ---------------------------------------------------------------------------- builders

    @classmethod
    def _offline(cls, scene: Scene, mesh: Mesh, element_dofs: NDArray[Any]) -> dict[str, Any]:
        k_loc, m_loc, rot = local_element_matrices(mesh, scene.model)
        return {
            "file": scene.file,
            "parent": read_only(np.array(mesh.parent, dtype=np.int64)),
            "element_dofs": read_only(np.array(element_dofs, dtype=np.int64)),
            "kt": read_only(rotation_blocks(k_loc, rot)),
            "mt": read_only(rotation_blocks(m_loc, rot)),
            "fibres": _fibre_table(scene, mesh),
        }

    @classmethod
    def for_structure(cls, config: Configuration) -> StressRecovery:
        """The recovery of one fixed configuration (a structure, or a mechanism frozen at θ).

        Parameters
        ----------
        config
            The configuration (``scene.at()`` or ``scene.at(theta)``).

        Returns
        -------
        StressRecovery
        """
        data = cls._offline(config.scene, config.mesh, config.transformation.element_dofs)
        return cls(
            **data,
            body=None,
            body_names=(),
            T=config.transformation.T.tocsr(),
            model=None,
        )

    @classmethod
    def for_mechanism(cls, model: ParametricModel) -> StressRecovery:
        """The recovery of a moving mechanism at any position of its parametrised model.

        Parameters
        ----------
        model
            :func:`~modalink.assembly.parametric.parametric_model` of the scene.

        Returns
        -------
        StressRecovery
        """
        scene = model.scene
        mech = scene.mechanism
        if mech is None:
            raise InputError(f"{scene.file}: the scene has no [mechanism]; use for_structure")
        # the θ0 frames of the parametrised model (the scene's own coordinates); the element
        # DOF numbering depends on the topology only, so the θ0 configuration's is the model's
        config0 = configure(scene, None)
        data = cls._offline(scene, build_mesh(scene), config0.transformation.element_dofs)
        names = tuple(b.name for b in mech.bodies if b.name != "ground")
        index = {name: k for k, name in enumerate(names)}
        body_of = mech.body_of_element()
        body = np.array(
            [index.get(body_of.get(int(e), "ground"), len(names)) for e in data["parent"]],
            dtype=np.int64,
        )
        return cls(**data, body=read_only(body), body_names=names, T=None, model=model)

    # ------------------------------------------------------------------------------ online

    @property
    def n_elements(self) -> int:
        """Number of mesh elements."""
        return int(self.parent.shape[0])

    def _ends(self, values: ArrayLike, state: KinematicState | None) -> FloatArray:
        """Global element end values ``(..., E, 12)`` of free-DOF vectors ``(n,)``/``(n, k)``."""
        q = np.asarray(values, dtype=np.float64)
        if q.ndim not in (1, 2):
            raise InputError(f"{self.file}: U must have shape (n,) or (n, k), got {q.shape}")
        if self.model is None:
            assert self.T is not None
            if q.shape[0] != self.T.shape[1]:
                raise InputError(
                    f"{self.file}: U has {q.shape[0]} rows, the model has {self.T.shape[1]} DOFs"
                )
            raw = np.asarray(self.T @ q)
        else:
            if state is None:
                raise InputError(f"{self.file}: a mechanism's stresses need the kinematic state")
            if q.shape[0] != self.model.n:
                raise InputError(
                    f"{self.file}: U has {q.shape[0]} rows, the model has {self.model.n} DOFs"
                )
            raw = self.model.raw_displacements(state, q)
        if raw.ndim == 1:
            out: FloatArray = raw[self.element_dofs]
        else:
            out = raw.T[:, self.element_dofs]
        return out

    def _apply(self, blocks: FloatArray, ends: FloatArray, state: KinematicState | None) -> Any:
        """``blocks (R_bᵀ u)`` per element: batched matrix products (``ends`` ``(..., E, 12)``)."""
        if self.body is None:
            return np.matmul(blocks, ends[..., None])[..., 0]
        assert state is not None
        if state.layout.body_names != self.body_names:
            raise InputError(
                f"{self.file}: the kinematic state's bodies {list(state.layout.body_names)} "
                f"are not this mechanism's {list(self.body_names)}"
            )
        rot = np.concatenate([np.asarray(state.rotations), np.eye(3)[None]], axis=0)
        rb = rot[self.body]  # (E, 3, 3)
        # (R_bᵀ u)_j = Σ_k R_b[k, j] u_k for each of the four 3-vectors: u (row) @ R_b
        w = np.matmul(ends.reshape(*ends.shape[:-1], 4, 3), rb)
        return np.matmul(blocks, w.reshape(*ends.shape, 1))[..., 0]

    def end_forces(
        self,
        U: ArrayLike,
        state: KinematicState | None = None,
        accelerations: ArrayLike | None = None,
        raw_accelerations: ArrayLike | None = None,
    ) -> FloatArray:
        """Local end forces ``k u`` (plus ``m a`` with accelerations) of every element.

        Parameters
        ----------
        U
            Free-DOF displacements ``(n,)``, or columns ``(n, k)`` (several states or modes).
        state
            The kinematic state of a mechanism position (required for a mechanism).
        accelerations
            Accelerations over the free DOFs, same shape as ``U`` (mapped by ``T`` like ``U``).
        raw_accelerations
            An acceleration field over the raw DOFs added to them, ``(n_raw,)`` (one state):
            for a mechanism the rigid-body field ``a_rigid`` less ``g`` on the translations.

        Returns
        -------
        ndarray, shape (E, 12) or (k, E, 12)
            End forces acting on each element, local axes (:mod:`modalink.elements.forces`).
            With accelerations: the dynamic end forces ``k u + m (a_total − g)``, whose
            assembly balances the nodal loads (docs/theory.md §10.1).
        """
        f = self._apply(self.kt, self._ends(U, state), state)
        acc: FloatArray | None = None
        if accelerations is not None:
            acc = self._ends(accelerations, state)
        if raw_accelerations is not None:
            raw = np.asarray(raw_accelerations, dtype=np.float64)
            n_raw = int(self.element_dofs.max()) + 1
            if raw.ndim != 1 or raw.shape[0] < n_raw:
                raise InputError(
                    f"{self.file}: raw_accelerations must have shape (n_raw,) with n_raw >= "
                    f"{n_raw}, got {raw.shape}"
                )
            field = raw[self.element_dofs]
            acc = field if acc is None else acc + field
        if acc is not None:
            f = f + self._apply(self.mt, acc, state)
        out: FloatArray = np.asarray(f)
        return out

    def sections(self, U: ArrayLike, state: KinematicState | None = None) -> FloatArray:
        """Section forces ``N, V_y, V_z, T, M_y, M_z`` at both ends, ``(..., E, 2, 6)``."""
        return section_forces(self.end_forces(U, state))

    def stresses(self, U: ArrayLike, state: KinematicState | None = None) -> ExtremeStress:
        """Extreme-fibre stress at both ends of every element, ``(..., E, 2)``."""
        return extreme_stress(self.sections(U, state), self.fibres)

    def element_stresses(
        self, U: ArrayLike, state: KinematicState | None = None
    ) -> ElementStresses:
        """The largest ``|σ|`` of every element over its ends and fibres, ``(..., E)``."""
        return _worst_end(self.stresses(U, state))

    def tracker(self, record: bool = False) -> PeakTracker:
        """A running peak of ``|σ|`` per element, to feed state by state (:class:`PeakTracker`).

        ``record``: also keep every state's stresses (:meth:`PeakTracker.history`).
        """
        return PeakTracker(self, record=record)

    def peak_over(
        self, states: Iterable[tuple[int, float, ArrayLike, KinematicState | None]]
    ) -> PeakStresses:
        """The peak ``|σ|`` per element over ``(step, t, U, state)`` tuples."""
        track = self.tracker()
        for step, t, U, state in states:
            track.observe(step, t, U, state)
        return track.peaks()


@dataclass(frozen=True)
class PeakStresses:
    """The largest extreme-fibre ``|σ|`` of each element over a set of states.

    Attributes
    ----------
    parent
        ``(E,)`` scene element id of each mesh element.
    sigma
        ``(E,)`` the signed stress (Pa) of largest magnitude; NaN for a section without
        shape (reported as ``None``).
    step, time, theta
        ``(E,)`` where it occurs: the step, its time (s) and crank angle (rad; NaN for a
        fixed structure).
    end
        ``(E,)`` 1 or 2 (0: no stress).
    y, z
        ``(E,)`` the fibre (local coordinates, m).
    """

    parent: NDArray[np.int64]
    sigma: FloatArray
    step: NDArray[np.int64]
    time: FloatArray
    theta: FloatArray
    end: NDArray[np.int64]
    y: FloatArray
    z: FloatArray

    def per_scene_element(self) -> dict[int, float | None]:
        """Scene element id -> the largest ``|σ|`` over its mesh elements (``None``: no shape)."""
        out: dict[int, float | None] = {}
        for pid in np.unique(self.parent):
            vals = np.abs(self.sigma[self.parent == pid])
            out[int(pid)] = None if np.all(np.isnan(vals)) else float(np.nanmax(vals))
        return out

    def most_loaded(self, count: int = 5) -> list[int]:
        """Mesh element indices of the largest peaks, largest first (at most ``count``)."""
        mag = np.where(np.isnan(self.sigma), -1.0, np.abs(self.sigma))
        order = np.argsort(-mag, kind="stable")
        return [int(e) for e in order[:count] if mag[e] >= 0.0]

    def to_markdown(self) -> str:
        """A table of the peak ``|σ|`` per scene element: where (piece, end, fibre) and when."""
        lines = [
            "| element | peak abs(σ) (MPa) | σ (MPa) | piece | end | fibre y, z (mm) "
            "| step | time (s) | crank angle (deg) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for pid in np.unique(self.parent):
            pieces = np.flatnonzero(self.parent == pid)
            mag = np.abs(self.sigma[pieces])
            if np.all(np.isnan(mag)):
                lines.append(f"| {int(pid)} | n/a (generic section) | | | | | | | |")
                continue
            e = int(pieces[np.nanargmax(mag)])
            angle = "" if np.isnan(self.theta[e]) else f"{math.degrees(self.theta[e]):.2f}"
            lines.append(
                f"| {int(pid)} | {abs(self.sigma[e]) / 1e6:.4g} | {self.sigma[e] / 1e6:.4g} "
                f"| {e} | {int(self.end[e])} | {self.y[e] * 1e3:.3g}, {self.z[e] * 1e3:.3g} "
                f"| {int(self.step[e])} | {self.time[e]:.6g} | {angle} |"
            )
        return "\n".join(lines) + "\n"

    def to_json(self) -> dict[str, Any]:
        """``{"peak_stress_pa": {...}, "where": [...]}``: per scene element, per mesh element."""
        rows: list[dict[str, Any]] = []
        for e in range(self.parent.shape[0]):
            if np.isnan(self.sigma[e]):
                rows.append({"element": int(self.parent[e]), "piece": e, "sigma_pa": None})
                continue
            rows.append(
                {
                    "element": int(self.parent[e]),
                    "piece": e,
                    "sigma_pa": float(self.sigma[e]),
                    "end": int(self.end[e]),
                    "fibre_m": [float(self.y[e]), float(self.z[e])],
                    "step": int(self.step[e]),
                    "time_s": float(self.time[e]),
                    "angle_deg": None
                    if np.isnan(self.theta[e])
                    else math.degrees(float(self.theta[e])),
                }
            )
        return {
            "peak_stress_pa": {str(k): v for k, v in self.per_scene_element().items()},
            "where": rows,
        }


@dataclass(frozen=True)
class StressHistory:
    """The extreme-fibre stress of every element at every recorded state.

    Attributes
    ----------
    parent
        ``(E,)`` scene element id of each mesh element.
    step, time, theta
        ``(S,)`` the states: step, time (s), crank angle (rad; NaN for a fixed structure).
    sigma
        ``(S, E)`` the signed stress of largest magnitude of each element (Pa; NaN: no shape).
    """

    parent: NDArray[np.int64]
    step: NDArray[np.int64]
    time: FloatArray
    theta: FloatArray
    sigma: FloatArray

    def per_scene_element(self) -> dict[int, FloatArray]:
        """Scene element id -> ``(S,)`` the largest ``|σ|`` over its pieces (NaN: no shape)."""
        mag = np.abs(self.sigma)
        out: dict[int, FloatArray] = {}
        for pid in np.unique(self.parent):
            cols = mag[:, self.parent == pid]
            out[int(pid)] = read_only(
                np.full(cols.shape[0], np.nan)
                if np.all(np.isnan(cols))
                else np.nanmax(np.where(np.isnan(cols), -np.inf, cols), axis=1)
            )
        return out


def peak_stress_error(reference: PeakStresses, other: PeakStresses) -> float:
    """Largest error of the per-element peak ``|σ|``, relative to the reference's largest peak.

    ``max_e | |σ_other|_e − |σ_ref|_e | / max_e |σ_ref|_e`` over the elements that have a
    stress (the same mesh on both sides): the stress counterpart of the comparison's
    ``max_rel_error`` of the displacements.

    Raises
    ------
    InputError
        If the two belong to different meshes, or no element has a stress.
    """
    if not np.array_equal(reference.parent, other.parent):
        raise InputError("the two peak-stress results belong to different meshes")
    ref = np.abs(reference.sigma)
    oth = np.abs(other.sigma)
    have = ~np.isnan(ref) & ~np.isnan(oth)
    if not np.any(have) or float(np.max(ref[have])) <= 0.0:
        raise InputError("no element has a (nonzero) stress to compare")
    return float(np.max(np.abs(oth[have] - ref[have])) / np.max(ref[have]))


class PeakTracker:
    """Running peak of the extreme-fibre ``|σ|`` per element (the one mutable piece).

    Feed it from an ``observe(step, t, U, U̇, Ü)`` hook of
    :func:`~modalink.solvers.time.varying.direct_varying` (with the step's kinematic state for
    a mechanism): ``tracker.observe(step, t, U, state)``; read :meth:`peaks` at the end. Each
    call is one gather and batched products over all elements, no loop over them. With
    ``record=True`` it also keeps every state's stresses (:meth:`history`, for the time series
    of the CSV/NPZ outputs and the plots of the most loaded elements).
    """

    def __init__(self, recovery: StressRecovery, record: bool = False) -> None:
        n = recovery.n_elements
        self._rec = recovery
        self._record = record
        self._rows: list[tuple[int, float, float, FloatArray]] = []
        self._mag = np.full(n, -1.0)
        self._sigma = np.full(n, np.nan)
        self._step = np.zeros(n, dtype=np.int64)
        self._time = np.zeros(n)
        self._theta = np.full(n, np.nan)
        self._end = np.zeros(n, dtype=np.int64)
        self._y = np.full(n, np.nan)
        self._z = np.full(n, np.nan)

    def observe(
        self, step: int, t: float, U: ArrayLike, state: KinematicState | None = None
    ) -> None:
        """Take one state: free-DOF displacements ``U`` (``(n,)``) at step ``step``, time ``t``."""
        s = self._rec.element_stresses(U, state)
        if np.any(np.isinf(s.sigma)):
            raise NumericalError(f"{self._rec.file}: the stress became infinite at t = {t:.6g} s")
        theta = math.nan if state is None else float(state.theta)
        if self._record:
            self._rows.append((int(step), float(t), theta, s.sigma))
        mag = np.where(np.isnan(s.sigma), -1.0, np.abs(s.sigma))
        better = mag > self._mag
        if not np.any(better):
            return
        self._mag[better] = mag[better]
        self._sigma[better] = s.sigma[better]
        self._step[better] = step
        self._time[better] = t
        self._theta[better] = theta
        self._end[better] = s.end[better]
        self._y[better] = s.y[better]
        self._z[better] = s.z[better]

    def history(self) -> StressHistory:
        """Every recorded state's stresses (needs ``record=True``)."""
        if not self._record:
            raise InputError("this tracker does not record: make it with tracker(record=True)")
        n = self._rec.n_elements
        sigma = np.array([row[3] for row in self._rows]).reshape(len(self._rows), n)
        return StressHistory(
            parent=self._rec.parent,
            step=read_only(np.array([row[0] for row in self._rows], dtype=np.int64)),
            time=read_only(np.array([row[1] for row in self._rows], dtype=np.float64)),
            theta=read_only(np.array([row[2] for row in self._rows], dtype=np.float64)),
            sigma=read_only(sigma),
        )

    def peaks(self) -> PeakStresses:
        """The peaks so far (a frozen copy)."""
        return PeakStresses(
            parent=self._rec.parent,
            sigma=read_only(self._sigma.copy()),
            step=read_only(self._step.copy()),
            time=read_only(self._time.copy()),
            theta=read_only(self._theta.copy()),
            end=read_only(self._end.copy()),
            y=read_only(self._y.copy()),
            z=read_only(self._z.copy()),
        )


@dataclass(frozen=True)
class StaticStresses:
    """End forces and stresses of the static state ``U = K⁻¹ R`` of a configuration.

    Attributes
    ----------
    U
        ``(n,)`` the static displacements over the free DOFs.
    end_forces
        ``(E, 12)`` local end forces acting on each element.
    stresses
        The extreme-fibre stress of each element (:class:`ElementStresses`).
    parent
        ``(E,)`` scene element id of each mesh element.
    """

    U: FloatArray
    end_forces: FloatArray
    stresses: ElementStresses
    parent: NDArray[np.int64]


def static_stresses(config: Configuration, t: float = 0.0) -> StaticStresses:
    """Forces and stresses of the static state ``U = K⁻¹ R(t)`` of one configuration.

    For a mechanism position this is the initial state of a transient (``U0 = K⁻¹ R0``, the
    load of docs/theory.md §2.2: gravity, the rigid-body inertia and the nodal loads).

    Parameters
    ----------
    config
        The configuration.
    t
        Time for the nodal loads' time functions.

    Returns
    -------
    StaticStresses

    Raises
    ------
    SingularSystemError
        If the stiffness is singular (a free motion).
    """
    mats = config.matrices(check=True)
    R = config.load_vector(mats, t)
    U = np.asarray(spla.splu(sp.csc_matrix(mats.K)).solve(R))
    rec = StressRecovery.for_structure(config)
    return StaticStresses(
        U=read_only(U),
        end_forces=read_only(rec.end_forces(U)),
        stresses=rec.element_stresses(U),
        parent=rec.parent,
    )


@dataclass(frozen=True)
class ModeStresses:
    """Extreme-fibre stresses of M-normalized modes (per unit modal coordinate).

    Attributes
    ----------
    stresses
        ``(k, E)`` per mode and mesh element (:class:`ElementStresses`).
    parent
        ``(E,)`` scene element id of each mesh element.
    """

    stresses: ElementStresses
    parent: NDArray[np.int64]

    def per_scene_element(self) -> dict[int, list[float | None]]:
        """Scene element id -> per mode, the largest ``|σ|`` over its mesh elements (Pa)."""
        mag = np.abs(self.stresses.sigma)
        out: dict[int, list[float | None]] = {}
        for pid in np.unique(self.parent):
            cols = mag[:, self.parent == pid]
            if np.all(np.isnan(cols)):
                out[int(pid)] = [None] * cols.shape[0]
            else:
                out[int(pid)] = [float(v) for v in np.nanmax(cols, axis=1)]
        return out

    def to_text(self) -> str:
        """Per mode, the most stressed scene element and its peak ``|σ|``."""
        per = self.per_scene_element()
        lines = ["  modal stresses (M-normalized modes, Pa per unit modal coordinate):"]
        count = self.stresses.sigma.shape[0]
        for k in range(count):
            values = {eid: v[k] for eid, v in per.items() if v[k] is not None}
            if not values:
                lines.append(f"  {k + 1:>4}  no element with a section shape")
                continue
            eid = max(values, key=lambda e: values[e] or 0.0)
            lines.append(f"  {k + 1:>4}  element {eid}: max |σ| {values[eid]:.4g}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """The ``stresses`` member of ``modalink modes --json --stresses`` (docs/cli.md)."""
        return {
            "normalization": "mass (phi^T M phi = 1): Pa per unit modal coordinate",
            "peak_abs_pa": {str(k): v for k, v in self.per_scene_element().items()},
        }


def modal_stresses(
    recovery: StressRecovery, shapes: ArrayLike, state: KinematicState | None = None
) -> ModeStresses:
    """Stresses of mode shapes (columns over the free DOFs), all modes in one batched product.

    The shapes of :func:`~modalink.solvers.eigen.solve_modes` are M-normalized
    (``φᵀ M φ = 1``), so the stresses are per unit modal coordinate; their sign is the mode's.

    Parameters
    ----------
    recovery
        The recovery of the configuration the modes belong to.
    shapes
        ``(n, k)`` mode shapes.
    state
        The kinematic state, for a mechanism's recovery.

    Returns
    -------
    ModeStresses
    """
    phi = np.asarray(shapes, dtype=np.float64)
    if phi.ndim != 2:
        raise InputError(f"{recovery.file}: shapes must have shape (n, k), got {phi.shape}")
    return ModeStresses(stresses=recovery.element_stresses(phi, state), parent=recovery.parent)
