"""The moving elastic model as sums of constant sparse pieces: built once, evaluated per position.

At every crank position the rigid kinematics (:class:`~modalink.kinematics.KinematicState`)
fixes each body's rotation ``R_b`` from its θ0 pose. An element of body ``b`` is the θ0
element turned rigidly by ``R_b``, so its blocks in global axes are exactly
``Λ_b k₀ Λ_bᵀ`` with ``Λ_b = blockdiag(R_b, R_b, R_b, R_b)``: every 3 × 3 sub-block is
``R_b k₀ᴵᴶ R_bᵀ``, linear in the 81 entries of ``R_b ⊗ R_b``. The constraints enter as
``u = T q``; ``T`` is *affine* in a few scalars of the motion: the hinge axes (the joint axis
turned by the frame of the joint's first body) and the rigid-link offsets ``x_s − x_m`` (the
guides of the elastic model are fixed to the ground). So, with ``s`` those scalars,

* ``T(s) = T₀ + Σ_j s_j T_j`` on one fixed sparsity pattern (the ``T_j`` are read off
  :func:`~modalink.assembly.constraints.build_transformation` itself, once, by setting one
  scalar to one and the others to zero; affinity is checked at θ0);
* ``K_q = Tᵀ K_raw T`` is, entry by entry, a sum over the element entries
  ``T[p, a] k_e[p, q] T[q, b]``: the list of these triples (the *product plan*) is built once
  on a pattern that is the union over all configurations. The triples whose two ``T``
  entries are constant are weighted once, symmetrised (``(K + Kᵀ)/2`` as the assembly) and
  stored as one sparse matrix ``P``; online ``K_q.data = P k + bincount(t₁ · k · t₂)`` over
  the few triples with a moving ``T`` entry, ``k`` the element entries of the position (one
  ``(16 E_b, 9) @ (9, 9)`` product with ``R_b ⊗ R_b`` per body). M likewise, with the point
  masses;
* the KED load ``R = Tᵀ [M_raw (g − a_rigid) + R_nodal(t)]`` is two scatters of element
  products, with the rigid accelerations from the state's arrays.

No step loops over elements in Python. The result equals ``scene.at(θ).matrices()`` and
:meth:`~modalink.assembly.configuration.Configuration.load_vector` to round-off (the summation
order differs), in the same DOF order, for kinematic states solved to round-off: the assembly
places a node shared by two bodies by its first body's motion, so it carries the kinematic
closure residual (up to the solver's tolerance, 1e-13 L), which the rigid rotation of each
body's elements here does not; and it rounds the moved coordinates, which matters for short
elements (K agrees to 1.5e-13 on the paper linkage refined to 1e4 DOFs). A mechanism outside
this structure (a prismatic guide whose direction turns with a moving body, a ``T`` that fails
the affinity check, or a model that fails the self-check against a fresh assembly at θ0) gets a
model that assembles at each position instead; :attr:`ParametricModel.exact` is then ``False``
and :attr:`ParametricModel.reason` says why, once.

For a body turning about a fixed axis by φ, ``R_b ⊗ R_b`` holds the harmonics 0, 1 and 2 of φ
(products of ``cos φ``, ``sin φ`` and constants), so each block is
``A + B₁ cos φ + C₁ sin φ + B₂ cos 2φ + C₂ sin 2φ``; the first harmonics come from the
couplings of the axial with the in-plane components (``tests/test_parametric.py`` checks both
that and that the form without them is wrong for a 3-D beam).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from modalink.assembly.assemble import element_matrices
from modalink.assembly.configuration import _joint_constraints, configure
from modalink.assembly.constraints import ConstraintSet, DofMap, build_transformation
from modalink.assembly.mesh import Mesh, build_mesh
from modalink.exceptions import InputError
from modalink.kinematics.rotations import skew
from modalink.scene.types import Scene
from modalink.vocabulary import FloatArray

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = [
    "ParametricDerivatives",
    "ParametricMatrices",
    "ParametricModel",
    "Pattern",
    "TransformationRows",
    "parametric_model",
]

IntArray = NDArray[np.int64]

#: relative mismatch, at θ0, between the affine ``T(s)`` and a fresh ``build_transformation``
#: beyond which the structure is not affine (a few ulps of the entries, which are O(1))
_AFFINE_TOL = 1e-12
#: relative mismatch of K, M and R against a fresh assembly at θ0 beyond which the model falls
#: back (the self-check; the parametrised values differ from assembly by round-off only)
_SELF_CHECK_TOL = 1e-10
#: element entries from which the per-body products ``(16 E_b, 9) @ (9, 9)`` run on one BLAS
#: thread: their inner dimension is 9, and two OpenBLAS threads made them 20x slower on a
#: busy 2-core machine (measured: 23 ms against 1 ms for 8288 rows); smaller models run on
#: one thread anyway (``simulate`` limits BLAS below ``SMALL_MODEL_DOFS``)
_ONE_THREAD_ENTRIES = 100_000
#: crank-angle step (rad) of the fallback's central differences of the assembled K and M: the
#: truncation error (h²/6 of the third derivative, relative ~1e-9 for harmonics of θ) balances
#: the kinematic closure residual (1e-13 L) divided by h
_FALLBACK_STEP = 1e-4


def _one_blas_thread(limit: bool) -> contextlib.AbstractContextManager[Any]:
    return threadpool_limits(limits=1, user_api="blas") if limit else contextlib.nullcontext()


@dataclass(frozen=True, eq=False)
class Pattern:
    """The fixed sparsity pattern of K, M and C over the free DOFs (sorted CSR, symmetric).

    Attributes
    ----------
    n
        Number of free DOFs.
    indices, indptr
        CSR column indices and row pointers (``int32``).
    flat
        ``row · n + column`` of every entry, to scatter the data into a dense matrix.
    """

    n: int
    indices: NDArray[np.int32]
    indptr: NDArray[np.int32]
    flat: IntArray

    def csr(self, data: FloatArray) -> sp.csr_matrix:
        """A CSR matrix with these entries (sharing the read-only index arrays).

        Copy it before changing its pattern in place.
        """
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

    def dense(self, data: FloatArray) -> FloatArray:
        """A dense ``(n, n)`` matrix with these entries."""
        out = np.zeros(self.n * self.n)
        out[self.flat] = data
        return out.reshape(self.n, self.n)


def _pattern(indices: NDArray[Any], indptr: NDArray[Any], n: int) -> Pattern:
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    # read-only: every position's CSR matrices share these arrays, so an in-place change
    # (``eliminate_zeros``, ``sort_indices`` ...) must fail instead of corrupting the others
    ind = np.array(indices, dtype=np.int32)
    ptr = np.array(indptr, dtype=np.int32)
    flat = rows * n + ind.astype(np.int64)
    for a in (ind, ptr, flat):
        a.setflags(write=False)
    return Pattern(n=n, indices=ind, indptr=ptr, flat=flat)


@dataclass(frozen=True, eq=False)
class ParametricMatrices:
    """K, M, C and the KED load of one position, as data on the model's fixed pattern.

    Attributes
    ----------
    pattern
        The sparsity pattern shared by K, M and C (explicit zeros where an entry vanishes at
        this position).
    k_data, m_data
        The entries of the symmetric K and M.
    c_data
        The entries of C for the scene's ``none``/``rayleigh`` damping, else ``None`` (as
        :meth:`~modalink.assembly.configuration.Configuration.matrices`).
    R
        The KED load ``Tᵀ [M_raw (g − a_rigid) + R_nodal(t)]`` over the free DOFs.
    """

    pattern: Pattern
    k_data: FloatArray
    m_data: FloatArray
    c_data: FloatArray | None
    R: FloatArray

    @property
    def K(self) -> sp.csr_matrix:
        """K as a CSR matrix ``(n, n)``."""
        return self.pattern.csr(self.k_data)

    @property
    def M(self) -> sp.csr_matrix:
        """M as a CSR matrix ``(n, n)``."""
        return self.pattern.csr(self.m_data)

    @property
    def C(self) -> sp.csr_matrix | None:
        """C as a CSR matrix, or ``None`` (damping that needs the modes)."""
        return None if self.c_data is None else self.pattern.csr(self.c_data)


@dataclass(frozen=True, eq=False)
class ParametricDerivatives:
    """dK/dθ and dM/dθ of one position (per radian of crank angle) on a fixed pattern.

    Attributes
    ----------
    pattern
        The sparsity pattern of the data (the model's for a parametrised model).
    k_data, m_data
        The entries of the symmetric dK/dθ and dM/dθ.
    """

    pattern: Pattern
    k_data: FloatArray
    m_data: FloatArray

    @property
    def K(self) -> sp.csr_matrix:
        """dK/dθ as a CSR matrix ``(n, n)``."""
        return self.pattern.csr(self.k_data)

    @property
    def M(self) -> sp.csr_matrix:
        """dM/dθ as a CSR matrix ``(n, n)``."""
        return self.pattern.csr(self.m_data)


@dataclass(frozen=True, eq=False)
class TransformationRows:
    """Chosen rows of ``T(θ)``, from :meth:`ParametricModel.transformation_rows`.

    Attributes
    ----------
    rows
        The raw DOFs, in the caller's order.
    entry_rows, entry_cols
        Each structural entry's position in ``rows`` and its free DOF (column of ``T``);
        the union over all positions, one entry per pair.
    moving
        Whether the entry changes with the configuration.
    """

    rows: IntArray
    entry_rows: IntArray
    entry_cols: IntArray
    moving: NDArray[np.bool_]
    _model: ParametricModel
    _t0: FloatArray
    _lin: FloatArray | None

    def at(self, state: KinematicState) -> FloatArray:
        """The entries at the position of ``state`` (in ``entry_rows``/``entry_cols`` order)."""
        if self._lin is None:
            return self._t0
        model = self._model
        s = model._t_scalars(state, model._rotations(state))
        out: FloatArray = self._t0 + self._lin @ s
        return out


@dataclass(frozen=True, eq=False)
class ParametricModel:
    """The elastic model of a mechanism at any position, from constant pieces (module docs).

    Build it with :func:`parametric_model`; evaluate it with :meth:`at`.

    Attributes
    ----------
    scene
        The scene.
    dofmap
        Labels of the free DOFs (the order of ``Configuration.matrices()``).
    exact
        ``True`` when the model is parametrised; ``False`` for the per-position fallback.
    reason
        Why the fallback is used (empty when ``exact``).
    """

    scene: Scene
    dofmap: DofMap
    exact: bool
    reason: str
    _data: dict[str, Any]

    @property
    def n(self) -> int:
        """Number of free DOFs."""
        return self.dofmap.n_free

    def at(self, state: KinematicState, t: float = 0.0) -> ParametricMatrices:
        """K, M, C and the KED load at the position of ``state`` (nodal loads at time ``t``).

        Parameters
        ----------
        state
            The rigid kinematics of the position (from this scene's mechanism).
        t
            Time for the nodal loads' time functions.

        Returns
        -------
        ParametricMatrices
        """
        if not self.exact:
            return _assembled(self.scene, state, t)
        d = self._data
        rot = self._rotations(state)
        nb = d["n_bodies"]
        # R ⊗ R per body; every 3x3 sub-block R k R^T of a body's elements is one product
        kron = self._kron(rot)
        with _one_blas_thread(d["n_blk"] >= _ONE_THREAD_ENTRIES):
            k_parts = [k0 if b == nb else k0 @ kron[b] for b, k0 in d["k_groups"]]
            m_parts = [m0 if b == nb else m0 @ kron[b] for b, m0 in d["m_groups"]]
        k_vals = np.concatenate([x.reshape(-1) for x in k_parts] + [d["pm_zeros"]])
        m_vals = np.concatenate([x.reshape(-1) for x in m_parts] + [d["pm_vals"]])
        t_data = self._t_data(state, rot)
        # the symmetrised sums (K + Kᵀ)/2 of the constant-weight triples, then the others
        kd = d["p_const"] @ k_vals
        md = d["p_const"] @ m_vals
        var = d["var"]
        if var is not None:
            src, t1, t2, out = var
            w = 0.5 * t_data[t1] * t_data[t2]
            nnz = kd.shape[0]
            kd += np.bincount(out, w * k_vals[src], minlength=nnz)
            md += np.bincount(out, w * m_vals[src], minlength=nnz)
        damping = self.scene.damping
        cd: FloatArray | None
        if damping.kind == "none":
            cd = np.zeros_like(kd)
        elif damping.kind == "rayleigh":
            cd = damping.alpha * md + damping.beta * kd
        else:
            cd = None
        R = self._load(state, t, m_vals, t_data)
        return ParametricMatrices(pattern=d["pattern"], k_data=kd, m_data=md, c_data=cd, R=R)

    def derivatives(self, state: KinematicState) -> ParametricDerivatives:
        """dK/dθ and dM/dθ at the position of ``state`` (per radian of crank angle).

        The chain rule through the parametrisation: each body's ``dR_b/dθ = [w_b]× R_b`` with
        ``w_b = ω_b / θ̇`` (the state's angular velocity per unit crank rate), so
        ``d(R_b ⊗ R_b) = dR_b ⊗ R_b + R_b ⊗ dR_b``; and ``dT/dθ = Σ_j (ds_j/dθ) T_j`` from the
        turning hinge axes (``[w_b]×`` of the axis) and the rigid-link offsets (the node
        velocities per unit crank rate). The fallback model differentiates the assembled K
        and M by central differences in θ (step ``1e-4`` rad, two more kinematic solves).

        Parameters
        ----------
        state
            The rigid kinematics of the position, with a nonzero crank rate ``omega`` (its
            rates give the derivatives; solve it with ``omega=1.0`` when the drive has none).

        Returns
        -------
        ParametricDerivatives
            On the pattern of :meth:`at` for a parametrised model.

        Raises
        ------
        InputError
            If the state's crank rate is zero or the state is of another mechanism.
        """
        if state.omega == 0.0 or not math.isfinite(state.omega):
            raise InputError(
                f"{self.scene.file}: the derivatives in θ need a kinematic state with a nonzero "
                f"crank rate, got omega = {state.omega!r}"
            )
        if not self.exact:
            return _differenced(self.scene, state)
        d = self._data
        rot = self._rotations(state)
        nb = d["n_bodies"]
        w = np.zeros((nb + 1, 3))
        w[:nb] = np.asarray(state.angular_velocities) / state.omega
        drot = np.einsum("bij,bjk->bik", skew(w), rot)
        kron = self._kron(rot)
        dkron = (
            np.einsum("bpa,bqc->bacpq", drot, rot) + np.einsum("bpa,bqc->bacpq", rot, drot)
        ).reshape(nb + 1, 9, 9)
        zeros = d["pm_zeros"]
        with _one_blas_thread(d["n_blk"] >= _ONE_THREAD_ENTRIES):
            k_parts = [np.zeros_like(k0) if b == nb else k0 @ dkron[b] for b, k0 in d["k_groups"]]
            m_parts = [np.zeros_like(m0) if b == nb else m0 @ dkron[b] for b, m0 in d["m_groups"]]
        dk_vals = np.concatenate([x.reshape(-1) for x in k_parts] + [zeros])
        dm_vals = np.concatenate([x.reshape(-1) for x in m_parts] + [zeros])
        dkd = d["p_const"] @ dk_vals
        dmd = d["p_const"] @ dm_vals
        var = d["var"]
        if var is not None:
            with _one_blas_thread(d["n_blk"] >= _ONE_THREAD_ENTRIES):
                k_parts = [k0 if b == nb else k0 @ kron[b] for b, k0 in d["k_groups"]]
                m_parts = [m0 if b == nb else m0 @ kron[b] for b, m0 in d["m_groups"]]
            k_vals = np.concatenate([x.reshape(-1) for x in k_parts] + [zeros])
            m_vals = np.concatenate([x.reshape(-1) for x in m_parts] + [d["pm_vals"]])
            t_data = self._t_data(state, rot)
            dt_data = self._dt_data(state, drot)
            src, t1, t2, out = var
            w0 = 0.5 * t_data[t1] * t_data[t2]
            w1 = 0.5 * (dt_data[t1] * t_data[t2] + t_data[t1] * dt_data[t2])
            nnz = dkd.shape[0]
            dkd += np.bincount(out, w0 * dk_vals[src] + w1 * k_vals[src], minlength=nnz)
            dmd += np.bincount(out, w0 * dm_vals[src] + w1 * m_vals[src], minlength=nnz)
        return ParametricDerivatives(pattern=d["pattern"], k_data=dkd, m_data=dmd)

    def raw_displacements(self, state: KinematicState, u: FloatArray) -> FloatArray:
        """The raw DOFs ``T(θ) U`` of free-DOF vectors (or ``(n, k)`` columns) at ``state``.

        The raw DOFs are six per mesh node and three per hinged element end (the DOFs that
        ``element_dofs`` of :meth:`element_matrices` index), so element end displacements are
        ``raw[element_dofs]``.
        """
        u = np.asarray(u, dtype=float)
        if not self.exact:
            config = configure(self.scene, state.theta, kinematic_state=state)
            out_f: FloatArray = np.asarray(config.transformation.T @ u)
            return out_f
        d = self._data
        t_data = self._t_data(state, self._rotations(state))
        if u.ndim == 1:
            # one scatter on T's fixed pattern (no sparse matrix built per call)
            scattered = np.bincount(d["t_rows"], t_data * u[d["t_cols"]], minlength=d["n_raw"])
            return np.asarray(scattered, dtype=np.float64)
        t_mat = sp.csr_matrix((t_data, (d["t_rows"], d["t_cols"])), shape=(d["n_raw"], self.n))
        out: FloatArray = np.asarray(t_mat @ u)
        return out

    def transformation_rows(self, rows: NDArray[Any]) -> TransformationRows:
        """Some rows of ``T(θ)``, evaluated at any position at the cost of their own entries.

        For a reduced model that needs ``T`` at a few raw DOFs only (the joints of a
        component mode synthesis): the entries of these rows are affine in the same scalars
        as ``T`` itself (hinge axes, rigid-link offsets), so a position costs one small
        product, whatever the model's size.

        Parameters
        ----------
        rows
            Raw DOF indices (as :meth:`raw_displacements` numbers them).

        Returns
        -------
        TransformationRows

        Raises
        ------
        InputError
            For the per-position fallback model (it has no parametrised ``T``).
        """
        if not self.exact:
            raise InputError(f"{self.scene.file}: the model is not parametrised: {self.reason}")
        d = self._data
        rows = np.asarray(rows, dtype=np.int64)
        local = np.full(d["n_raw"], -1, dtype=np.int64)
        local[rows] = np.arange(rows.size)
        sel = np.flatnonzero(local[d["t_rows"]] >= 0)
        t_lin = d["t_lin"]
        lin = None if t_lin is None else np.array(t_lin[sel])
        moving = np.zeros(sel.size, dtype=bool) if lin is None else np.any(lin != 0.0, axis=1)
        return TransformationRows(
            rows=rows,
            entry_rows=local[d["t_rows"][sel]],
            entry_cols=d["t_cols"][sel],
            moving=moving,
            _model=self,
            _t0=np.array(d["t0"][sel]),
            _lin=lin,
        )

    def element_matrices(
        self, state: KinematicState
    ) -> tuple[FloatArray, FloatArray, NDArray[Any]]:
        """Every element's stiffness and mass in global axes at ``state``, and its raw DOFs.

        Returns
        -------
        k, m, element_dofs
            ``(E, 12, 12)``, ``(E, 12, 12)`` (the mesh's element order) and the ``(E, 12)``
            indices of each element's end DOFs into the raw DOFs of
            :meth:`raw_displacements`. Point masses are not element entries.
        """
        if not self.exact:
            config = configure(self.scene, state.theta, kinematic_state=state)
            k_e, m_e, _ = element_matrices(config.mesh, self.scene.model)
            return k_e, m_e, config.transformation.element_dofs
        d = self._data
        kron = self._kron(self._rotations(state))
        nb = d["n_bodies"]
        with _one_blas_thread(d["n_blk"] >= _ONE_THREAD_ENTRIES):
            k_vals = np.concatenate(
                [(k0 if b == nb else k0 @ kron[b]).reshape(-1) for b, k0 in d["k_groups"]]
            )
            m_vals = np.concatenate(
                [(m0 if b == nb else m0 @ kron[b]).reshape(-1) for b, m0 in d["m_groups"]]
            )
        pos = d["blk_pos"]
        n_el = pos.size // 144
        return (
            k_vals[pos].reshape(n_el, 12, 12),
            m_vals[pos].reshape(n_el, 12, 12),
            d["element_dofs"],
        )

    def _rotations(self, state: KinematicState) -> FloatArray:
        """Each body's rotation from its θ0 pose, and the identity for the ground last."""
        d = self._data
        if state.layout.body_names != d["names"]:
            raise InputError(
                f"{self.scene.file}: the kinematic state's bodies {list(state.layout.body_names)} "
                f"are not this mechanism's {list(d['names'])}"
            )
        nb = d["n_bodies"]
        rot = np.empty((nb + 1, 3, 3))
        rot[:nb] = state.rotations
        rot[nb] = np.eye(3)
        return rot

    @staticmethod
    def _kron(rot: FloatArray) -> FloatArray:
        """``R_b ⊗ R_b`` per body as ``(B + 1, 9, 9)`` (the sub-block map ``k -> R k Rᵀ``)."""
        return np.einsum("bpa,bqc->bacpq", rot, rot).reshape(rot.shape[0], 9, 9)

    def _dt_data(self, state: KinematicState, drot: FloatArray) -> FloatArray:
        """dT/dθ on T's pattern (zero where T does not move)."""
        d = self._data
        if d["t_lin"] is None:
            return np.zeros_like(d["t0"])
        daxes = np.einsum("hij,hj->hi", drot[d["hinge_frame"]], d["hinge_axis0"])
        v = np.asarray(state.velocities) / state.omega
        doffsets = v[d["link_slave"]] - v[d["link_master"]]
        ds = np.concatenate([daxes.ravel(), doffsets.ravel()])
        out: FloatArray = d["t_lin"] @ ds
        return out

    def _t_data(self, state: KinematicState, rot: FloatArray) -> FloatArray:
        d = self._data
        if d["t_lin"] is None:
            constant: FloatArray = d["t0"]
            return constant
        out: FloatArray = d["t0"] + d["t_lin"] @ self._t_scalars(state, rot)
        return out

    def _t_scalars(self, state: KinematicState, rot: FloatArray) -> FloatArray:
        """The scalars ``s`` of ``T(s)``: the turned hinge axes, then the rigid-link offsets."""
        d = self._data
        axes = np.einsum("hij,hj->hi", rot[d["hinge_frame"]], d["hinge_axis0"])
        x = state.positions
        offsets = x[d["link_slave"]] - x[d["link_master"]]
        return np.concatenate([axes.ravel(), offsets.ravel()])

    def _load(
        self, state: KinematicState, t: float, m_vals: FloatArray, t_data: FloatArray
    ) -> FloatArray:
        d = self._data
        mesh: Mesh = d["mesh"]
        n_raw = d["n_raw"]
        field = np.zeros(n_raw)
        n_nodes = mesh.n_nodes
        node_field = field[: 6 * n_nodes].reshape(n_nodes, 6)
        node_field[:, :3] = -mesh.interpolate(np.asarray(state.accelerations))
        alpha = np.zeros((d["n_bodies"] + 1, 3))
        alpha[: d["n_bodies"]] = state.angular_accelerations
        field[d["rot_dofs"]] = -alpha[d["elem_body"]][:, None, :]
        node_field[:, :3] += d["gravity"]
        n_blk = d["n_blk"]
        raw = np.bincount(d["rows_e"], m_vals[:n_blk] * field[d["cols_e"]], minlength=n_raw)
        raw += d["pm_diag"] * field
        for node, force, moment, fn in d["loads"]:
            f = float(fn(t))
            raw[6 * node : 6 * node + 3] += f * force
            raw[6 * node + 3 : 6 * node + 6] += f * moment
        r_q = np.bincount(d["t_cols"], t_data * raw[d["t_rows"]], minlength=self.n)
        return np.asarray(r_q, dtype=np.float64)


def _assembled(scene: Scene, state: KinematicState, t: float) -> ParametricMatrices:
    """The per-position assembly (the fallback, and the reference of the tests)."""
    config = configure(scene, state.theta, kinematic_state=state)
    mats = config.matrices(check=False)
    parts = [mats.K, mats.M] + ([] if mats.C is None else [mats.C])
    union = _union_pattern(parts)
    data = [_on_pattern(m, union) for m in parts]
    return ParametricMatrices(
        pattern=_pattern(union.indices, union.indptr, mats.n),
        k_data=data[0],
        m_data=data[1],
        c_data=data[2] if mats.C is not None else None,
        R=config.load_vector(mats, t),
    )


def _differenced(scene: Scene, state: KinematicState) -> ParametricDerivatives:
    """dK/dθ, dM/dθ of the per-position assembly by central differences (the fallback)."""
    from modalink.kinematics import MechanismSolver

    solver = MechanismSolver(scene)
    h = _FALLBACK_STEP
    mats = []
    for theta in (state.theta + h, state.theta - h):
        near = solver.solve(theta, state, omega=state.omega, epsilon=state.epsilon)
        config = configure(scene, near.theta, kinematic_state=near)
        mats.append(config.matrices(check=False))
    plus, minus = mats
    union = _union_pattern([plus.K, minus.K, plus.M, minus.M])
    dk = (_on_pattern(plus.K, union) - _on_pattern(minus.K, union)) / (2.0 * h)
    dm = (_on_pattern(plus.M, union) - _on_pattern(minus.M, union)) / (2.0 * h)
    return ParametricDerivatives(
        pattern=_pattern(union.indices, union.indptr, plus.n), k_data=dk, m_data=dm
    )


def _expand(starts: IntArray, counts: IntArray) -> tuple[IntArray, IntArray]:
    """For groups ``k`` of ``counts[k]`` items from ``starts[k]``: (group of item, item)."""
    group = np.repeat(np.arange(len(counts)), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    item = starts[group] + (np.arange(group.size) - first[group])
    return group.astype(np.int64), item.astype(np.int64)


def _pair_plan(
    rows: IntArray, cols: IntArray, T: sp.csr_matrix
) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """All ``(source, T entry of row p, T entry of row q)`` for raw entries ``(p, q)``.

    Returns the source index, the two T data indices and the output key ``a · n + b``.
    """
    indptr = T.indptr.astype(np.int64)
    cnt = np.diff(indptr)
    g1, i1 = _expand(indptr[rows], cnt[rows])
    g2, i2 = _expand(indptr[cols[g1]], cnt[cols[g1]])
    src = g1[g2]
    t1 = i1[g2]
    n = T.shape[1]
    keys = T.indices[t1].astype(np.int64) * n + T.indices[i2].astype(np.int64)
    return src, t1, i2, keys


def _fallback(scene: Scene, dofmap: DofMap, reason: str) -> ParametricModel:
    return ParametricModel(scene=scene, dofmap=dofmap, exact=False, reason=reason, _data={})


def _union_pattern(mats: list[sp.csr_matrix]) -> sp.csr_matrix:
    """A CSR matrix with the union pattern of ``mats`` (values: ones), sorted indices."""
    total = abs(mats[0]).tocsr()
    for m in mats[1:]:
        total = total + abs(m)
    pattern = sp.csr_matrix(
        (np.ones(total.nnz), total.indices.copy(), total.indptr.copy()), shape=total.shape
    )
    pattern.sort_indices()
    return pattern


def _on_pattern(m: sp.csr_matrix, pattern: sp.csr_matrix) -> FloatArray:
    """The entries of ``m`` on ``pattern`` (``m``'s pattern must lie inside it)."""
    coo = m.tocoo()
    n = pattern.shape[1]
    keys_p = np.repeat(np.arange(pattern.shape[0]), np.diff(pattern.indptr)) * n + pattern.indices
    keys_m = coo.row.astype(np.int64) * n + coo.col
    pos = np.searchsorted(keys_p, keys_m)
    out = np.zeros(pattern.nnz)
    np.add.at(out, pos, coo.data)
    return out


def parametric_model(scene: Scene) -> ParametricModel:
    """Build the parametrised elastic model of a mechanism scene (once per scene).

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``.

    Returns
    -------
    ParametricModel
        Exact (``exact``) or, for a structure it does not cover, the per-position fallback with
        the reason.

    Raises
    ------
    InputError
        If the scene has no ``[mechanism]``.
    """
    mech = scene.mechanism
    if mech is None:
        raise InputError(f"{scene.file}: the scene has no [mechanism]; nothing moves")
    names = tuple(b.name for b in mech.bodies if b.name != "ground")
    index = {name: k for k, name in enumerate(names)}
    nb = len(names)
    eye = np.eye(3)

    # the constraints at the θ0 pose, and which body's frame turns each hinge axis / guide
    supports, guides, hinges, links = _joint_constraints(scene, {})
    frame = np.full(len(scene.hinges) + len(hinges), nb, dtype=np.int64)
    turning_guides: list[str] = []
    for name in names:
        _, g_b, h_b, _ = _joint_constraints(scene, {name: -eye})
        for k, (h0, h1) in enumerate(zip(hinges, h_b, strict=True)):
            if h0.axis != h1.axis:
                frame[len(scene.hinges) + k] = index[name]
        if any(g0.direction != g1.direction for g0, g1 in zip(guides, g_b, strict=True)):
            turning_guides.append(name)
    cons = ConstraintSet(
        supports=scene.supports + tuple(supports),
        guides=scene.guides + tuple(guides),
        hinges=scene.hinges + tuple(hinges),
        rigid_links=scene.rigid_links + tuple(links),
    )
    mesh = build_mesh(scene)
    tr0 = build_transformation(mesh, cons, scene.file)
    dofmap = tr0.dofmap
    if turning_guides:
        return _fallback(
            scene,
            dofmap,
            f"a prismatic guide turns with body {turning_guides[0]!r}: its allowed directions "
            "are not affine in the motion; the model is assembled at each position",
        )

    # T(s) = T0 + sum_j s_j T_j, read off build_transformation with unit scalars
    n_h, n_l = len(cons.hinges), len(cons.rigid_links)
    link_slave = np.array([mesh.index(r.slave) for r in cons.rigid_links], dtype=np.int64)
    link_master = np.array([mesh.index(r.master) for r in cons.rigid_links], dtype=np.int64)
    axis0 = np.array([h.axis for h in cons.hinges], dtype=float).reshape(n_h, 3)

    def t_of(s: FloatArray) -> sp.csr_matrix:
        ax = s[: 3 * n_h].reshape(n_h, 3)
        off = s[3 * n_h :].reshape(n_l, 3)
        hs = tuple(
            dataclasses.replace(h, axis=(float(ax[k, 0]), float(ax[k, 1]), float(ax[k, 2])))
            for k, h in enumerate(cons.hinges)
        )
        coords = np.array(mesh.coords)
        coords[link_slave] = coords[link_master] + off
        probe = dataclasses.replace(mesh, coords=coords)
        c = dataclasses.replace(cons, hinges=hs)
        return build_transformation(probe, c, scene.file).T

    ns = 3 * (n_h + n_l)
    s0 = np.concatenate(
        [axis0.ravel(), (mesh.coords[link_slave] - mesh.coords[link_master]).ravel()]
    )
    t_zero = t_of(np.zeros(ns))
    probes = [t_of(np.eye(ns)[j]) for j in range(ns)]
    pattern = _union_pattern([tr0.T, t_zero, *probes])
    t0 = _on_pattern(t_zero, pattern)
    t_lin = np.zeros((pattern.nnz, ns))
    for j, tj in enumerate(probes):
        t_lin[:, j] = _on_pattern(tj, pattern) - t0
    t_check = t0 + t_lin @ s0
    ref = _on_pattern(tr0.T, pattern)
    if np.max(np.abs(t_check - ref)) > _AFFINE_TOL * max(1.0, float(np.max(np.abs(ref)))):
        return _fallback(
            scene,
            dofmap,
            "the constraint transformation T is not affine in the hinge axes and rigid-link "
            "offsets; the model is assembled at each position",
        )

    # element blocks at θ0 (R_b = I) as (E, 16, 9): sub-block (I, J), entries (a, b)
    k_el, m_el, _ = element_matrices(mesh, scene.model)
    n_el = mesh.n_elements

    def blocks(x: FloatArray) -> FloatArray:
        return x.reshape(n_el, 4, 3, 4, 3).transpose(0, 1, 3, 2, 4).reshape(n_el, 16, 9)

    body_of = mech.body_of_element()
    elem_body = np.array(
        [index.get(body_of.get(int(p), "ground"), nb) for p in mesh.parent], dtype=np.int64
    )
    # online layout of the element entries: elements grouped by body, each element as its
    # 16 sub-blocks (I, J) of 9 entries (a, b); blk_pos: raw entry e*144 + 12 i + j -> layout
    el_order = np.argsort(elem_body, kind="stable")
    rank = np.empty(n_el, dtype=np.int64)
    rank[el_order] = np.arange(n_el)
    ii, jj = np.meshgrid(np.arange(12), np.arange(12), indexing="ij")
    local = ((ii // 3) * 4 + jj // 3) * 9 + (ii % 3) * 3 + (jj % 3)
    blk_pos = (rank[:, None, None] * 144 + local[None]).reshape(-1)
    bodies_sorted = elem_body[el_order]
    groups = [(int(b), el_order[bodies_sorted == b]) for b in np.unique(bodies_sorted)]
    k_blocks, m_blocks = blocks(k_el), blocks(m_el)
    k_groups = [(b, k_blocks[els].reshape(-1, 9)) for b, els in groups]
    m_groups = [(b, m_blocks[els].reshape(-1, 9)) for b, els in groups]

    # raw entries: element blocks (12 x 12 each), then the point masses' diagonal
    edofs = tr0.element_dofs
    n_raw = dofmap.n_raw
    rows_e = np.repeat(edofs, 12, axis=1).ravel()
    cols_e = np.tile(edofs, (1, 12)).ravel()
    pm_diag = np.zeros(n_raw)
    for pm in scene.masses:
        node = mesh.index(pm.node)
        pm_diag[6 * node : 6 * node + 3] += pm.mass
        pm_diag[6 * node + 3 : 6 * node + 6] += pm.inertia
    pm_dofs = np.flatnonzero(pm_diag).astype(np.int64)
    rows = np.concatenate([rows_e, pm_dofs])
    cols = np.concatenate([cols_e, pm_dofs])
    src, t1, t2, keys_all = _pair_plan(rows, cols, pattern)
    n = dofmap.n_free
    keys, out = np.unique(keys_all, return_inverse=True)
    out = out.ravel()
    q_rows, q_cols = keys // n, keys % n
    indptr = np.concatenate([[0], np.cumsum(np.bincount(q_rows, minlength=n))])
    perm = np.searchsorted(keys, q_cols * n + q_rows)
    if not np.array_equal(keys[perm], q_cols * n + q_rows):  # pragma: no cover - by symmetry
        return _fallback(scene, dofmap, "the reduced pattern is not symmetric")
    # triples whose two T entries are constant get their weight now, in one sparse matrix;
    # the others (hinge axes, rigid-link offsets) are weighted at each position
    moving_t = np.any(t_lin != 0.0, axis=1)
    varying = moving_t[t1] | moving_t[t2]
    fixed = ~varying
    n_src = rows.size
    n_blk = 144 * n_el
    # sources in the online layout (element entries by blk_pos, the point masses after them)
    src = np.where(src < n_blk, blk_pos[np.minimum(src, n_blk - 1)], src)
    p_raw = sp.csr_matrix(
        (t0[t1[fixed]] * t0[t2[fixed]], (out[fixed], src[fixed])), shape=(keys.size, n_src)
    )
    # (P + P[perm]) / 2: the symmetrised K = (K + Kᵀ)/2 of the assembly, in one matrix
    p_const = (0.5 * (p_raw + p_raw[perm])).tocsr()
    p_const.sort_indices()
    var = None
    if varying.any():
        v_out = out[varying]
        var = (
            np.tile(src[varying], 2),
            np.tile(t1[varying], 2),
            np.tile(t2[varying], 2),
            np.concatenate([v_out, perm[v_out]]),
        )
    rows_layout = np.empty(n_blk, dtype=np.int64)
    cols_layout = np.empty(n_blk, dtype=np.int64)
    rows_layout[blk_pos] = rows_e
    cols_layout[blk_pos] = cols_e

    t_coo = pattern.tocoo()
    loads = [
        (mesh.index(ld.node), np.asarray(ld.force, float), np.asarray(ld.moment, float), ld.time)
        for ld in scene.loads
    ]
    data: dict[str, Any] = {
        "n_bodies": nb,
        "names": names,
        "n_blk": n_blk,
        "k_groups": k_groups,
        "m_groups": m_groups,
        "elem_body": elem_body,
        "pm_vals": pm_diag[pm_dofs],
        "pm_zeros": np.zeros(pm_dofs.size),
        "pm_diag": pm_diag,
        "p_const": p_const,
        "var": var,
        "pattern": _pattern(q_cols, indptr, n),
        "hinge_frame": frame,
        "hinge_axis0": axis0,
        "link_slave": link_slave,
        "link_master": link_master,
        "t0": t0,
        "t_lin": t_lin if moving_t.any() else None,
        "t_rows": t_coo.row.astype(np.int64),
        "t_cols": t_coo.col.astype(np.int64),
        "mesh": mesh,
        "n_raw": n_raw,
        "rows_e": rows_layout,
        "cols_e": cols_layout,
        "blk_pos": blk_pos,
        "element_dofs": edofs,
        "rot_dofs": edofs[:, [3, 4, 5, 9, 10, 11]].reshape(-1, 2, 3),
        "gravity": np.asarray(scene.model.gravity, dtype=float),
        "loads": loads,
    }
    model = ParametricModel(scene=scene, dofmap=dofmap, exact=True, reason="", _data=data)
    return _self_checked(model)


def _self_checked(model: ParametricModel) -> ParametricModel:
    """The model if it reproduces a fresh assembly at θ0, else the fallback saying so."""
    from modalink.kinematics import kinematics

    scene = model.scene
    assert scene.mechanism is not None
    state = kinematics(scene, scene.mechanism.drive.theta0)
    fast, ref = model.at(state), _assembled(scene, state, 0.0)
    worst = max(_relative(fast.K, ref.K), _relative(fast.M, ref.M), _relative(fast.R, ref.R))
    if worst > _SELF_CHECK_TOL:
        return _fallback(
            scene,
            model.dofmap,
            f"the parametrised model differs from the assembled one by {worst:.1e} at theta0; "
            "the model is assembled at each position",
        )
    return model


def _relative(a: Any, b: Any) -> float:
    """Largest entry of ``a − b`` over the largest of ``b`` (dense or sparse)."""
    diff = a - b
    num = float(abs(diff).max()) if sp.issparse(diff) else float(np.max(np.abs(diff)))
    den = float(abs(b).max()) if sp.issparse(b) else float(np.max(np.abs(b)))
    return num / den if den > 0.0 else num
