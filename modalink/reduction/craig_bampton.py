"""Craig–Bampton component mode synthesis per body of a moving linkage.

Each body of the mechanism is reduced once, in its own θ0 frame, by the fixed-interface
component mode synthesis of Craig & Bampton (AIAA J. 6, 1968; Craig & Kurdila, *Fundamentals of
Structural Dynamics*, 2006, ch. 18); the reduced bodies are joined at every crank position
through the joints of the full model (``docs/theory.md §9.2``).

**Partition.** A body's DOFs are the raw DOFs its elements touch (six per node, three more per
hinged element end). Its *interior* DOFs are those of the nodes that belong to it alone and that
the constraints leave untouched (a unit row of ``T`` whose free DOF no other row uses); every
other DOF of the body is a *boundary* DOF: the joint nodes (shared with another body, hinged
element ends), the supports and the locked drive's clamp, the guides, the rigid links.

**Offline, per body** (``K⁰``, ``M⁰`` its element matrices at θ0): the constraint modes
``Ψ = −K_ii⁻¹ K_ib`` and the ``k`` lowest fixed-interface modes ``Φ`` of ``(K_ii, M_ii)``
(M-orthonormal) give ``ũ = V_b [x̃; η]`` with ``V_b = [[I, 0], [Ψ, Φ]]``, and the body's reduced
``K̂ = V_bᵀ K⁰ V_b``, ``M̂ = V_bᵀ M⁰ V_b`` and load pieces ``L̂ = V_bᵀ M⁰ F`` (``F``: the 15
unit fields below); dense up to :data:`_DENSE_BODY_DOFS` DOFs, sparse above. A point mass (its
rotary inertia is given in global axes, so it does not turn with a body) makes its node a
boundary node and enters the boundary as in the full model.

**Coordinates.** ``z = [x; η_1; …; η_B]``: ``x`` the free DOFs of the full model that are not
interior (the boundary in global axes, exactly the direct path's DOFs there), ``η_b`` each body's
interior modal coordinates in the body frame. At a position, body ``b`` turned by ``R_b``, its
boundary in body axes is ``x̃_b = Λ_bᵀ T_b(θ) x`` (``T_b``: the rows of the full model's
``T(θ)`` at the body's boundary, ``Λ_b = blockdiag(R_b, …)``), and its interior free DOFs are
``Λ_b (Ψ x̃_b + Φ η_b)``: this is the basis ``V(θ)`` of :meth:`CraigBamptonModel.basis`.

**Online.** ``Vᵀ K V`` is the sum over bodies of ``K̂`` turned by ``R_b`` (the boundary block
``Λ_b K̂_bb Λ_bᵀ``, linear in ``R_b ⊗ R_b``; the coupling ``Λ_b K̂_bη``, linear in ``R_b``;
the interior block constant), joined by ``T_bᵀ(θ) · T_b(θ)`` on the boundary; M likewise and
Rayleigh C from both. The KED load: the rigid acceleration of a body is affine in its θ0
coordinates, ``a(X) = a_o + W_b R_b (X − X_o)`` with ``W_b = [α_b]× + [ω_b]×²``, so the body
frame field ``R_bᵀ (g − a) = c + A (X − X_o)`` and the rotations' ``−R_bᵀ α_b`` are 15
coefficients of the precomputed ``L̂``; nodal loads are turned into the body frame. A position
costs products of the size of the boundary and the modes, none of the size of the full model.

**State between positions.** The boundary coordinates ``x`` are global: kept. The interior
displacement ``q_i`` that the direct path carries unchanged reads ``ΔR_b ũ_i`` in the new body
frame (``ΔR_b = R_b,newᵀ R_b,old`` per node), which is fitted by the new interior modes in the
interior mass norm with the boundary held: ``η_new = Φᵀ M_ii [ΔR_b (Ψ x̃_old + Φ η_old) − Ψ
x̃_new]``, an ``r × r`` map :meth:`CraigBamptonModel.transfer` from nine precomputed pieces
per body (one per entry of ``ΔR_b``), applied alike to ``z``, ``ż`` and ``z̈``. With every
interior mode, ``Φ Φᵀ M_ii = I`` and the map is ``V_new⁻¹ V_old``: the reduced Newmark steps
are then the direct path's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from modalink.assembly.assemble import element_matrices
from modalink.assembly.mesh import build_mesh
from modalink.assembly.parametric import ParametricModel, TransformationRows
from modalink.exceptions import InputError
from modalink.kinematics import KinematicState, kinematics
from modalink.kinematics.rotations import skew
from modalink.limits import check_limit
from modalink.scene.types import ReducedOptions, Scene, TimeFunction
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time.varying import StepMatrices
from modalink.vocabulary import FloatArray

__all__ = ["CraigBamptonModel", "craig_bampton_model"]

IntArray = NDArray[np.int64]

#: bodies up to this many DOFs are reduced with dense factorizations (a dense ``eigh`` of
#: 600 DOFs takes ~0.1 s; at 3000 it took 20 s on the paper linkage refined to 1e4 DOFs,
#: where the sparse path takes ~1 s)
_DENSE_BODY_DOFS = 600


@dataclass(frozen=True, eq=False)
class _Body:
    """One reduced body: its place in ``z`` and its precomputed pieces (module docstring).

    ``bnd``: its boundary DOFs as positions in the model's boundary raw DOFs (triples of one
    node or hinged end, in order); ``interior``: its interior free DOFs (triples);
    ``z0, k``: where its modal coordinates start in ``z`` and how many.
    """

    name: str
    frame: int
    bnd: IntArray
    interior: IntArray
    z0: int
    k: int
    #: the boundary blocks of ``K̂`` then ``M̂`` as rows of 3 x 3 sub-blocks ``(2 G², 9)``
    kmbb: FloatArray
    #: the couplings of ``K̂`` and ``M̂`` stacked ``(2, 3 G, k)``
    kmbe: FloatArray
    lb: FloatArray
    le: FloatArray
    psi: FloatArray
    phi: FloatArray
    #: ``Φᵀ M_ii (I ⊗ e_p e_qᵀ) Ψ`` and ``… Φ`` as ``(9, k, ·)``, and ``Φᵀ M_ii Ψ``
    pa: FloatArray
    pb: FloatArray
    qpsi: FloatArray
    #: ``Φᵀ M_ii`` (the interior projection)
    q: FloatArray
    #: the nodal loads at its interior nodes: (the node's 6 rows of the interior, force,
    #: moment, time function)
    loads: tuple[tuple[IntArray, FloatArray, FloatArray, TimeFunction], ...]


def _turn1(R: FloatArray, x: FloatArray) -> FloatArray:
    """``blockdiag(R, R, …) x`` for ``x`` of ``3 G`` rows (and any columns)."""
    g = x.shape[0] // 3
    return np.asarray((R @ x.reshape(g, 3, -1)).reshape(x.shape))


def _block_index(bnd: IntArray, nr: int) -> IntArray:
    """Flat positions in ``(2, nr, nr)`` of a body's ``kmbb`` rows (K sub-blocks, then M)."""
    g = bnd.size // 3
    rows = bnd.reshape(g, 3)
    flat = (rows[:, None, :, None] * nr + rows[None, :, None, :]).reshape(-1)
    return np.concatenate([flat, flat + nr * nr])


def _body_modes(
    file: str,
    name: str,
    loc: IntArray,
    k_el: FloatArray,
    m_el: FloatArray,
    nd: int,
    n_b: int,
    k: int,
) -> tuple[FloatArray, FloatArray, Any, Any]:
    """A body's constraint modes Ψ, its ``k`` fixed-interface modes Φ and its K⁰, M⁰.

    Bodies up to :data:`_DENSE_BODY_DOFS` DOFs (or with every mode kept) are solved dense
    (Cholesky, LAPACK ``eigh``); larger ones sparse (SuperLU, the certified subspace iteration).
    """
    rows = np.broadcast_to(loc[:, :, None], k_el.shape).ravel()
    cols = np.broadcast_to(loc[:, None, :], k_el.shape).ravel()
    K0: Any = sp.csr_matrix((k_el.ravel(), (rows, cols)), shape=(nd, nd))
    M0: Any = sp.csr_matrix((m_el.ravel(), (rows, cols)), shape=(nd, nd))
    K0 = (0.5 * (K0 + K0.T)).tocsr()
    M0 = (0.5 * (M0 + M0.T)).tocsr()
    ni = nd - n_b
    dense = nd <= _DENSE_BODY_DOFS or k == ni
    if dense:
        K0, M0 = K0.toarray(), M0.toarray()
    psi = np.zeros((ni, n_b))
    phi = np.zeros((ni, k))
    if not ni:
        return psi, phi, K0, M0
    k_ii, m_ii = K0[n_b:, n_b:], M0[n_b:, n_b:]
    k_ib = K0[n_b:, :n_b]
    held = (
        f"{file}: craig-bampton: the interior of body {name!r} is not held by its joints (its "
        "stiffness with the joints fixed is singular)"
    )
    massless = (
        f"{file}: craig-bampton: the interior of body {name!r} has DOFs without mass (its "
        "fixed-interface modes need a positive-definite mass; use rotary inertia or consistent "
        "mass)"
    )
    if dense:
        try:
            psi = -sla.cho_solve(sla.cho_factor(k_ii), k_ib)
        except np.linalg.LinAlgError:
            raise InputError(held) from None
        if k:
            try:
                _, phi = sla.eigh(k_ii, m_ii, subset_by_index=[0, k - 1])
            except np.linalg.LinAlgError:
                raise InputError(massless) from None
        return psi, phi, K0, M0
    try:
        lu = spla.splu(sp.csc_matrix(k_ii))
    except RuntimeError:
        raise InputError(held) from None
    psi = -lu.solve(np.asarray(k_ib.toarray()))
    if k:
        if np.any(m_ii.diagonal() <= 0.0):
            raise InputError(massless)
        phi = solve_modes(k_ii, m_ii, k, solver="subspace").shapes
    return psi, phi, K0, M0


@dataclass(frozen=True, eq=False)
class CraigBamptonModel:
    """A linkage reduced by Craig–Bampton per body (module docstring); a ``ReducedModel``.

    Build it with :func:`craig_bampton_model`.

    Attributes
    ----------
    scene
        The scene.
    method
        ``"craig-bampton"``.
    size
        ``r``: boundary free DOFs plus the interior modes of every body.
    offline_seconds
        Wall time of the build.
    n
        Free DOFs of the full model.
    boundary
        The full model's free DOFs that are boundary coordinates (the first ``len(boundary)``
        entries of ``z``).
    interior_modes
        Per body name, the interior modes kept and the interior DOFs (``(k, n_i)``).
    """

    scene: Scene
    method: str
    size: int
    offline_seconds: float
    n: int
    boundary: IntArray
    interior_modes: dict[str, tuple[int, int]]
    _bodies: tuple[_Body, ...]
    _n_bodies: int
    _names: tuple[str, ...]
    _rows: TransformationRows
    _t_flat: IntArray
    #: where each body's boundary block and boundary load go in the raw boundary arrays
    _bb_flat: IntArray
    _b_flat: IntArray
    #: the constant interior blocks of the reduced K and M (block-diagonal over the bodies)
    _ee: FloatArray
    _n_raw_b: int
    _origins: FloatArray
    _gravity: FloatArray
    _rayleigh: tuple[float, float] | None
    _b_loads: tuple[tuple[IntArray, FloatArray, FloatArray, TimeFunction], ...]
    #: point masses (all at boundary nodes): their boundary positions ``(P, 6)``, diagonal
    #: ``(P, 6)``, where their node's acceleration comes from (two node rows and weights)
    #: and the body whose angular acceleration their rotations feel (``nb``: none)
    _pm: tuple[IntArray, FloatArray, IntArray, FloatArray, IntArray] | None

    # ------------------------------------------------------------------ per position pieces

    def _rotations(self, state: KinematicState) -> FloatArray:
        if state.layout.body_names != self._names:
            raise InputError(
                f"{self.scene.file}: the kinematic state's bodies {list(state.layout.body_names)} "
                f"are not this mechanism's {list(self._names)}"
            )
        nb = self._n_bodies
        rot = np.empty((nb + 1, 3, 3))
        rot[:nb] = state.rotations
        rot[nb] = np.eye(3)
        return rot

    def _t_boundary(self, state: KinematicState) -> FloatArray:
        """``T(θ)`` on the boundary raw DOFs and the boundary free DOFs, dense."""
        out = np.zeros(self._n_raw_b * self.boundary.size)
        out[self._t_flat] = self._rows.at(state)
        return out.reshape(self._n_raw_b, self.boundary.size)

    def _coefficients(self, state: KinematicState, rot: FloatArray) -> FloatArray:
        """The 15 body-frame coefficients of each body's KED field (module docstring)."""
        nb = self._n_bodies
        g = self._gravity
        c = np.zeros((nb + 1, 15))
        c[nb, :3] = g
        if nb:
            R = rot[:nb]
            Rt = np.transpose(R, (0, 2, 1))
            alpha = np.asarray(state.angular_accelerations)
            w = skew(np.asarray(state.angular_velocities))
            W = skew(alpha) + w @ w
            c[:nb, :3] = np.einsum("bij,bj->bi", Rt, g[None, :] - state.origin_accelerations)
            c[:nb, 3:12] = -(Rt @ W @ R).reshape(nb, 9)
            c[:nb, 12:] = -np.einsum("bij,bj->bi", Rt, alpha)
        return c

    # ------------------------------------------------------------------ protocol

    def at(self, state: KinematicState, t: float = 0.0) -> StepMatrices:
        """The reduced ``Vᵀ K V``, ``Vᵀ M V``, ``Vᵀ C V`` (dense ``r × r``) and ``Vᵀ R``.

        Parameters
        ----------
        state
            The rigid kinematics of the position.
        t
            Time for the nodal loads' time functions.

        Returns
        -------
        StepMatrices
            ``C`` is ``None`` without damping (as the direct path's).
        """
        rot = self._rotations(state)
        tb = self._t_boundary(state)
        coef = self._coefficients(state, rot)
        nr, nx, r = self._n_raw_b, self.boundary.size, self.size
        f = np.zeros(r)
        # R ⊗ R per body: a 3 x 3 sub-block k (row a, b) turns into R k Rᵀ (row i, j)
        kron = np.einsum("fia,fjb->fabij", rot, rot).reshape(rot.shape[0], 9, 9)
        blocks = []
        loads = []
        coupling = np.zeros((2, nr, r - nx))
        for b in self._bodies:
            R = rot[b.frame]
            c = coef[b.frame]
            blocks.append(b.kmbb @ kron[b.frame])
            load = _turn1(R, b.lb @ c)
            if b.k:
                e = slice(b.z0, b.z0 + b.k)
                g = b.bnd.size // 3
                turned = (R @ b.kmbe.reshape(2, g, 3, b.k)).reshape(b.kmbe.shape)
                coupling[:, b.bnd, b.z0 - nx : b.z0 - nx + b.k] = turned
                f[e] = b.le @ c
            for rows, force, moment, fn in b.loads:
                # V rows of an interior node: Λ (Ψ x̃ + Φ η); its load in the body frame
                fb = float(fn(t)) * np.concatenate([R.T @ force, R.T @ moment])
                load = load + _turn1(R, b.psi[rows].T @ fb)
                if b.k:
                    f[b.z0 : b.z0 + b.k] += b.phi[rows].T @ fb
            loads.append(load)
        raw = np.bincount(
            self._bb_flat,
            np.concatenate([x.ravel() for x in blocks]),
            minlength=2 * nr * nr,
        ).reshape(2, nr, nr)
        f_raw = np.asarray(
            np.bincount(self._b_flat, np.concatenate(loads), minlength=nr), dtype=np.float64
        )
        if self._pm is not None:
            pos, diag, ends, frac, frame = self._pm
            acc = np.asarray(state.accelerations)
            a_node = acc[ends[:, 0]] * (1.0 - frac[:, None]) + acc[ends[:, 1]] * frac[:, None]
            alpha = np.zeros((self._n_bodies + 1, 3))
            alpha[: self._n_bodies] = state.angular_accelerations
            field = np.concatenate([self._gravity[None, :] - a_node, -alpha[frame]], axis=1)
            np.add.at(raw[1], (pos.ravel(), pos.ravel()), diag.ravel())
            np.add.at(f_raw, pos.ravel(), (diag * field).ravel())
        for pos, force, moment, fn in self._b_loads:
            s = float(fn(t))
            f_raw[pos[:3]] += s * force
            f_raw[pos[3:]] += s * moment
        xx = tb.T @ raw @ tb
        xe = tb.T @ coupling
        K = np.empty((r, r))
        M = np.empty((r, r))
        for j, A in enumerate((K, M)):
            A[:nx, :nx] = 0.5 * (xx[j] + xx[j].T)
            A[:nx, nx:] = xe[j]
            A[nx:, :nx] = xe[j].T
            A[nx:, nx:] = self._ee[j]
        f[:nx] += tb.T @ f_raw
        C = None
        if self._rayleigh is not None:
            a, bta = self._rayleigh
            C = a * M + bta * K
        return StepMatrices(K=K, M=M, C=C, R=f)

    def basis(self, state: KinematicState) -> FloatArray:
        """``V(θ)`` as a dense ``(n, r)`` array over the full model's free DOFs."""
        return self.basis_rows(state, np.arange(self.n))

    def basis_rows(self, state: KinematicState, rows: NDArray[Any]) -> FloatArray:
        """Rows of ``V(θ)`` (free DOFs ``rows``): the outputs ``S V(θ) z`` at reduced cost."""
        rows = np.asarray(rows, dtype=np.int64)
        nx = self.boundary.size
        out = np.zeros((rows.size, self.size))
        where = np.full(self.n, -1, dtype=np.int64)
        where[self.boundary] = np.arange(nx)
        hit = where[rows] >= 0
        out[np.flatnonzero(hit), where[rows[hit]]] = 1.0
        if hit.all():
            return out
        rot = self._rotations(state)
        tb = self._t_boundary(state)
        for b in self._bodies:
            local = np.full(self.n, -1, dtype=np.int64)
            local[b.interior] = np.arange(b.interior.size)
            pick = np.flatnonzero(local[rows] >= 0)
            if not pick.size:
                continue
            li = local[rows[pick]]
            groups = np.unique(li // 3)
            sub = (3 * groups[:, None] + np.arange(3)).ravel()
            at = np.searchsorted(sub, li)
            R = rot[b.frame]
            x_body = _turn1(R.T, tb[b.bnd])
            out[pick, :nx] = _turn1(R, b.psi[sub] @ x_body)[at]
            if b.k:
                out[pick, b.z0 : b.z0 + b.k] = _turn1(R, b.phi[sub])[at]
        return out

    def transfer(self, old: KinematicState, new: KinematicState) -> FloatArray:
        """``P`` with ``z_new = P z_old`` (module docstring: boundary kept, interior refitted).

        With every interior mode, ``V(new) P = V(old)``: the full-model state is carried
        unchanged, as the direct path carries it.
        """
        rot_o, rot_n = self._rotations(old), self._rotations(new)
        tb_o, tb_n = self._t_boundary(old), self._t_boundary(new)
        nx = self.boundary.size
        P = np.eye(self.size)
        for b in self._bodies:
            if not b.k:
                continue
            Ro, Rn = rot_o[b.frame], rot_n[b.frame]
            dR = (Rn.T @ Ro).ravel()
            e = slice(b.z0, b.z0 + b.k)
            x_old = _turn1(Ro.T, tb_o[b.bnd])
            x_new = _turn1(Rn.T, tb_n[b.bnd])
            P[e, :nx] = (dR @ b.pa.reshape(9, -1)).reshape(b.k, -1) @ x_old - b.qpsi @ x_new
            P[e, e] = (dR @ b.pb.reshape(9, -1)).reshape(b.k, b.k)
        return P

    def coordinates(self, state: KinematicState, u: FloatArray) -> FloatArray:
        """``z`` of a full-model vector (or ``(n, m)`` columns) by the map of :meth:`transfer`.

        The boundary entries are taken, each body's interior fitted by its modes in the
        interior mass norm; exact (``V z = u``) with every interior mode.
        """
        u = np.asarray(u, dtype=float)
        rot = self._rotations(state)
        tb = self._t_boundary(state)
        nx = self.boundary.size
        x = u[self.boundary]
        z = np.zeros((self.size,) + u.shape[1:])
        z[:nx] = x
        for b in self._bodies:
            if not b.k:
                continue
            R = rot[b.frame]
            x_body = _turn1(R.T, tb[b.bnd] @ x)
            z[b.z0 : b.z0 + b.k] = b.q @ (_turn1(R.T, u[b.interior]) - b.psi @ x_body)
        return z

    def describe(self) -> dict[str, Any]:
        """The JSON ``basis`` document of the reduced path."""
        return {
            "method": self.method,
            "size": self.size,
            "offline_seconds": self.offline_seconds,
            "boundary_dofs": int(self.boundary.size),
            "interior_modes": {k: v[0] for k, v in self.interior_modes.items()},
            "interior_dofs": {k: v[1] for k, v in self.interior_modes.items()},
        }


def _check_request(scene: Scene) -> None:
    """Refuse what the Craig–Bampton transient cannot carry (one line naming the key)."""
    tr = scene.analysis.transient
    if tr is None or "reduced" not in tr.paths or tr.reduced.method != "craig-bampton":
        return
    if tr.integrator != "newmark":
        raise InputError(
            f"{scene.file}: analysis.transient.integrator: {tr.integrator!r}: the craig-bampton "
            "reduced path carries its state between configurations with Newmark only (the "
            "alpha-methods' share of the previous balance is not transferred); use 'newmark'"
        )
    if scene.damping.kind == "modal":
        raise InputError(
            f"{scene.file}: damping: 'modal' damping needs the full model's modes at every step; "
            "the craig-bampton reduced path takes Rayleigh damping (rayleigh or ratios)"
        )


def craig_bampton_model(
    scene: Scene,
    options: ReducedOptions,
    model: ParametricModel,
    *,
    rayleigh: tuple[float, float] | None = None,
) -> CraigBamptonModel:
    """Reduce a mechanism by Craig–Bampton per body (module docstring), once.

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``.
    options
        The reduced-path options; ``interior_modes`` (an integer >= 0 or ``"all"``) is the
        number of fixed-interface modes kept per body (at most its interior DOFs).
    model
        The scene's parametrised model (:func:`~modalink.assembly.parametric.parametric_model`).
    rayleigh
        ``(alpha, beta)`` of the damping ``C = alpha M + beta K`` (the transient's resolved
        Rayleigh coefficients), or ``None``: no damping (``C`` is ``None``).

    Returns
    -------
    CraigBamptonModel

    Raises
    ------
    InputError
        A model that is not parametrised, an integrator other than Newmark or modal damping
        asked for this path, a body whose interior its joints do not hold, or an interior
        without mass.
    """
    start = time.perf_counter()
    mech = scene.mechanism
    if mech is None:
        raise InputError(f"{scene.file}: the scene has no [mechanism]; nothing moves")
    if not model.exact:
        raise InputError(
            f"{scene.file}: analysis.transient.reduced: 'craig-bampton' needs the parametrised "
            f"model, which this mechanism does not have: {model.reason}"
        )
    _check_request(scene)
    modes_opt = options.interior_modes
    names = tuple(b.name for b in mech.bodies if b.name != "ground")
    nb = len(names)
    index = {name: k for k, name in enumerate(names)}
    mesh = build_mesh(scene)
    k_el, m_el, _ = element_matrices(mesh, scene.model)
    state0 = kinematics(scene, mech.drive.theta0)
    _, _, edofs_any = model.element_matrices(state0)
    edofs = np.asarray(edofs_any, dtype=np.int64)
    n_raw, n = model.dofmap.n_raw, model.n
    n_nodes, n_el = mesh.n_nodes, mesh.n_elements
    body_of = mech.body_of_element()
    elem_body = np.array(
        [index.get(body_of.get(int(p), "ground"), nb) for p in mesh.parent], dtype=np.int64
    )

    # which raw DOFs the constraints leave alone: one constant unit entry, its column alone
    t_all = model.transformation_rows(np.arange(n_raw))
    er, ec = t_all.entry_rows, t_all.entry_cols
    vals = t_all.at(state0)
    row_count = np.bincount(er, minlength=n_raw)
    col_count = np.bincount(ec, minlength=n)
    unit = (row_count[er] == 1) & (col_count[ec] == 1) & ~t_all.moving & (vals == 1.0)
    simple = np.zeros(n_raw, dtype=bool)
    simple[er[unit]] = True
    col_of = np.full(n_raw, -1, dtype=np.int64)
    col_of[er[unit]] = ec[unit]
    has_t = np.zeros(n_raw, dtype=bool)
    has_t[er] = True

    # interior nodes: one body's alone, no hinged end, no point mass, constraints untouched
    owner = np.full(n_nodes, -1, dtype=np.int64)
    joint = np.zeros(n_nodes, dtype=bool)
    for e in range(n_el):
        for j in (0, 1):
            node = int(mesh.conn[e, j])
            if owner[node] < 0:
                owner[node] = elem_body[e]
            elif owner[node] != elem_body[e]:
                joint[node] = True
            if not np.array_equal(edofs[e, 6 * j : 6 * j + 6], 6 * node + np.arange(6)):
                joint[node] = True
    pm_nodes = sorted({mesh.index(pm.node) for pm in scene.masses})
    joint[pm_nodes] = True
    interior_node = (owner >= 0) & ~joint & simple[: 6 * n_nodes].reshape(n_nodes, 6).all(axis=1)

    # groups of three raw DOFs (a node's translations, its rotations, a hinged end's rotations)
    n_groups = n_raw // 3
    group_interior = np.zeros(n_groups, dtype=bool)
    group_interior[: 2 * n_nodes] = np.repeat(interior_node, 2)
    body_groups: list[tuple[int, IntArray, IntArray]] = []
    for b in range(nb + 1):
        els = np.flatnonzero(elem_body == b)
        if not els.size:
            continue
        groups = np.unique(edofs[els] // 3)
        inner = group_interior[groups]
        body_groups.append((b, groups[~inner], groups[inner]))
    in_body = np.zeros(n_groups, dtype=bool)
    for _, gb, gi in body_groups:
        in_body[gb] = True
        in_body[gi] = True
    load_nodes = [mesh.index(ld.node) for ld in scene.loads]
    extra = np.zeros(n_groups, dtype=bool)
    extra[has_t.reshape(n_groups, 3).any(axis=1) & ~group_interior] = True
    for node in load_nodes + pm_nodes:
        if not interior_node[node]:
            extra[[2 * node, 2 * node + 1]] = True
    b_groups = np.flatnonzero((in_body | extra) & ~group_interior)
    group_pos = np.full(n_groups, -1, dtype=np.int64)
    group_pos[b_groups] = np.arange(b_groups.size)
    braw = (3 * b_groups[:, None] + np.arange(3)).ravel()

    def positions(groups: IntArray) -> IntArray:
        return np.asarray((3 * group_pos[groups][:, None] + np.arange(3)).ravel(), np.int64)

    def dofs(groups: IntArray) -> IntArray:
        return np.asarray((3 * groups[:, None] + np.arange(3)).ravel(), np.int64)

    # boundary coordinates: every free DOF that is not an interior node's
    int_cols = col_of[dofs(np.flatnonzero(group_interior))]
    boundary = np.setdiff1d(np.arange(n), int_cols)
    nx = boundary.size
    rows = model.transformation_rows(braw)
    col_pos = np.full(n, -1, dtype=np.int64)
    col_pos[boundary] = np.arange(nx)
    if np.any(col_pos[rows.entry_cols] < 0):  # pragma: no cover - by the unit-row test
        raise InputError(f"{scene.file}: craig-bampton: a joint DOF depends on an interior one")
    t_flat = rows.entry_rows * nx + col_pos[rows.entry_cols]

    # dense arrays: the r x r reduced matrices (K, M, C, the step's K̂, the transfer P) and
    # each body's matrices and basis
    sizes = [(3 * (gb.size + gi.size), 3 * gi.size) for _, gb, gi in body_groups]
    r_est = nx + sum(ni if modes_opt == "all" else min(int(modes_opt), ni) for _, ni in sizes)
    nd_max = max(
        (nd for nd, ni in sizes if nd <= _DENSE_BODY_DOFS or modes_opt == "all"), default=0
    )
    check_limit(
        "memory_bytes",
        8.0 * (6 * r_est**2 + 4 * nd_max**2),
        file=scene.file,
        key="analysis.transient.reduced.interior_modes",
        detail=f"a craig-bampton model of size {r_est} (bodies up to {nd_max} DOFs, dense)",
    )
    origins0 = np.zeros((nb + 1, 3))
    origins0[:nb] = state0.origins
    bodies: list[_Body] = []
    modes_used: dict[str, tuple[int, int]] = {}
    kee: list[FloatArray] = []
    mee: list[FloatArray] = []
    z0 = nx
    for b, gb, gi in body_groups:
        name = names[b] if b < nb else "ground"
        d_all = np.concatenate([dofs(gb), dofs(gi)])
        nd, n_b = d_all.size, 3 * gb.size
        ni = nd - n_b
        local = np.full(n_raw, -1, dtype=np.int64)
        local[d_all] = np.arange(nd)
        els = np.flatnonzero(elem_body == b)
        loc = local[edofs[els]]
        k = ni if modes_opt == "all" else min(int(modes_opt), ni)
        psi, phi, K0, M0 = _body_modes(scene.file, name, loc, k_el[els], m_el[els], nd, n_b, k)
        V = np.zeros((nd, n_b + k))
        V[:n_b, :n_b] = np.eye(n_b)
        V[n_b:, :n_b] = psi
        V[n_b:, n_b:] = phi
        kh = V.T @ (K0 @ V)
        mh = V.T @ (M0 @ V)
        kh = 0.5 * (kh + kh.T)
        mh = 0.5 * (mh + mh.T)
        # the 15 unit fields: translations (3), translations times X − X_o (9), rotations (3)
        F = np.zeros((nd, 15))
        groups = np.concatenate([gb, gi])
        for p, g in enumerate(groups):
            r3 = slice(3 * p, 3 * p + 3)
            if g < 2 * n_nodes and g % 2 == 0:
                rel = mesh.coords[g // 2] - origins0[b]
                F[r3, :3] = np.eye(3)
                F[r3, 3:12] = np.kron(np.eye(3), rel[None, :])
            else:
                F[r3, 12:] = np.eye(3)
        lh = V.T @ (M0 @ F)
        q = np.asarray((M0[n_b:, n_b:] @ phi).T)
        g_i, g_b = gi.size, gb.size
        q3 = q.reshape(k, g_i, 3)
        pa = np.einsum("kgp,gqm->pqkm", q3, psi.reshape(g_i, 3, n_b)).reshape(9, k, n_b)
        pb = np.einsum("kgp,gqm->pqkm", q3, phi.reshape(g_i, 3, k)).reshape(9, k, k)
        loads: list[tuple[IntArray, FloatArray, FloatArray, TimeFunction]] = []
        for ld, node in zip(scene.loads, load_nodes, strict=True):
            if interior_node[node] and owner[node] == b:
                rows6 = local[6 * node + np.arange(6)] - n_b
                force, moment = np.asarray(ld.force, float), np.asarray(ld.moment, float)
                loads.append((rows6, force, moment, ld.time))
        bodies.append(
            _Body(
                name=name,
                frame=b,
                bnd=positions(gb),
                interior=col_of[dofs(gi)],
                z0=z0,
                k=k,
                kmbb=np.stack([kh[:n_b, :n_b], mh[:n_b, :n_b]])
                .reshape(2, g_b, 3, g_b, 3)
                .transpose(0, 1, 3, 2, 4)
                .reshape(2 * g_b * g_b, 9),
                kmbe=np.stack([kh[:n_b, n_b:], mh[:n_b, n_b:]]),
                lb=lh[:n_b],
                le=lh[n_b:],
                psi=psi,
                phi=phi,
                pa=pa,
                pb=pb,
                qpsi=q @ psi,
                q=q,
                loads=tuple(loads),
            )
        )
        modes_used[name] = (k, ni)
        kee.append(kh[n_b:, n_b:])
        mee.append(mh[n_b:, n_b:])
        z0 += k

    b_loads: list[tuple[IntArray, FloatArray, FloatArray, TimeFunction]] = []
    for ld, node in zip(scene.loads, load_nodes, strict=True):
        if not interior_node[node]:
            pos = positions(np.array([2 * node, 2 * node + 1]))
            force, moment = np.asarray(ld.force, float), np.asarray(ld.moment, float)
            b_loads.append((pos, force, moment, ld.time))
    pm = _point_masses(scene, mesh, edofs, elem_body, nb, positions)
    return CraigBamptonModel(
        scene=scene,
        method="craig-bampton",
        size=z0,
        offline_seconds=time.perf_counter() - start,
        n=n,
        boundary=boundary,
        interior_modes=modes_used,
        _bodies=tuple(bodies),
        _n_bodies=nb,
        _names=names,
        _rows=rows,
        _t_flat=t_flat,
        _bb_flat=np.concatenate([_block_index(b.bnd, braw.size) for b in bodies]),
        _b_flat=np.concatenate([b.bnd for b in bodies]),
        _ee=np.stack([sla.block_diag(*kee), sla.block_diag(*mee)]).reshape(2, z0 - nx, z0 - nx),
        _n_raw_b=braw.size,
        _origins=origins0,
        _gravity=np.asarray(scene.model.gravity, dtype=float),
        _rayleigh=rayleigh,
        _b_loads=tuple(b_loads),
        _pm=pm,
    )


def _point_masses(
    scene: Scene,
    mesh: Any,
    edofs: IntArray,
    elem_body: IntArray,
    nb: int,
    positions: Callable[[IntArray], IntArray],
) -> tuple[IntArray, FloatArray, IntArray, FloatArray, IntArray] | None:
    """The point masses as the full model has them (constant diagonal, nodal field)."""
    if not scene.masses:
        return None
    per_node: dict[int, FloatArray] = {}
    for pm in scene.masses:
        node = mesh.index(pm.node)
        diag = per_node.setdefault(node, np.zeros(6))
        diag[:3] += pm.mass
        diag[3:] += np.asarray(pm.inertia, dtype=float)
    nodes = np.array(sorted(per_node), dtype=np.int64)
    n_scene = mesh.n_scene_nodes
    ends = np.stack([nodes, nodes], axis=1)
    frac = np.zeros(nodes.size)
    for p, node in enumerate(nodes):
        if node >= n_scene:  # a generated node: the scene nodes it lies between
            ends[p] = mesh.interior_ends[node - n_scene]
            frac[p] = mesh.interior_fraction[node - n_scene]
    # the rotational field of a node is that of the last element (mesh order) ending there
    frame = np.full(nodes.size, nb, dtype=np.int64)
    for p, node in enumerate(nodes):
        hits = np.flatnonzero(np.any(edofs == 6 * node + 3, axis=1))
        if hits.size:
            frame[p] = elem_body[hits[-1]]
    pos = np.stack([positions(np.array([2 * nd, 2 * nd + 1])) for nd in nodes])
    diag = np.stack([per_node[int(nd)] for nd in nodes])
    return pos, diag, ends, frac, frame
