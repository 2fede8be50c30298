"""The parametrised moving model as an exact affine sum, projected once on a basis V.

:class:`~modalink.assembly.parametric.ParametricModel` evaluates K(θ), M(θ) and R(θ, t) per
position from constant pieces; this module writes the same quantities as sums
``Σ_j c_j(state, t) A_j`` of *constant* matrices (vectors for R) times scalar coefficients of
the rigid motion, so that a Galerkin projection ``Vᵀ A_j V`` is done once and a position of the
reduced model costs sums of r × r matrices (docs/theory.md §9.1):

* **K and M, constant T entries.** The element entries of body b in global axes are
  ``k₀ (R_b ⊗ R_b)`` (one ``(rows, 9) @ (9, 9)`` product), so the part of ``Tᵀ K_raw T`` whose
  two T entries are constant is ``Σ_b Σ_ij (R_b ⊗ R_b)_ij A_bij + A_const``: 81 matrices per
  moving body; the ground's elements and the point masses are ``A_const``.
* **K and M, moving T entries** (hinge axes, rigid-link offsets): a few triples
  ``½ t₁ t₂ k`` whose T entries are affine in the scalars s of the motion. They are kept as a
  correction on the few DOF pairs they touch, evaluated per position from the element rows
  involved only (``V[I]ᵀ ΔK[I, J] V[J]``): its cost does not grow with the model.
* **The KED load.** Over a body the field ``g − a_rigid`` at a θ0 point X is affine in X:
  ``g − a(X) = ĝ_b − B_b X`` with ``B_b = ([α_b]× + [ω_b]×²) R_b``,
  ``ĝ_b = g − a_O + B_b X_O`` (O the body's reference point), and ``−α_b`` on the rotations.
  In the body's θ0 frame ``h = R_bᵀ (g − a)`` is linear in 15 scalars
  ``ẑ_b = (R_bᵀ ĝ_b, R_bᵀ B_b, −R_bᵀ α_b)``, and an element's load is
  ``Λ_b m₀ h``: linear in the 135 products ``R_b[p, a] ẑ_b[k]``. With the nodal loads' time
  functions, ``R_raw = Σ_j c_j Y_j``; then ``Tᵀ`` splits as above (constant entries
  projected once, the moving ones evaluated on their few rows).

Nothing per position loops over elements, and no online array has the model's size n.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from modalink.assembly.parametric import ParametricModel
from modalink.exceptions import InputError
from modalink.kinematics.rotations import skew
from modalink.vocabulary import FloatArray

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = ["AffineProjection", "project_affine"]

#: load scalars per body: R_bᵀ ĝ_b (3), R_bᵀ B_b (9), −R_bᵀ α_b (3)
_NZ = 15
#: relative size below which a singular value of the sampled matrix coefficients is round-off
#: (the entries of R_b ⊗ R_b are O(1), computed to ~1e-16), and the largest residual
#: ``|c − P Pᵀ c|`` (relative) at which a position uses the compressed terms
_COMPRESSION_TOL = 1e-13


@dataclass(frozen=True, eq=False)
class AffineProjection:
    """``Vᵀ K(θ) V``, ``Vᵀ M(θ) V`` and ``Vᵀ R(θ, t)`` as sums of precomputed r × r pieces.

    Build it with :func:`project_affine`; evaluate with :meth:`at`.

    Attributes
    ----------
    size
        r, the number of columns of V.
    n_terms
        Number of affine terms (matrix terms, load terms).
    """

    size: int
    n_terms: tuple[int, int]
    _d: dict[str, Any]

    def coefficients(self, state: KinematicState, t: float) -> tuple[FloatArray, FloatArray]:
        """The matrix coefficients ``(R_b ⊗ R_b, 1)`` and the load coefficients at a position."""
        return coefficients(self._d, state, t)

    def compressed(self, states: list[KinematicState]) -> AffineProjection:
        """The same sums over an orthonormal basis of the matrix coefficients' span.

        The coefficients ``R_b ⊗ R_b`` of a body span far fewer than 81 functions of the
        motion (5 for a rotation about a fixed axis: 1, cos φ, sin φ, cos 2φ, sin 2φ; at most
        35 for any rotation, the matrix entries of the irreducible parts 1 ⊕ 3 ⊕ 5 of
        ``R ⊗ R``), and so do the values of the moving-T correction. From the coefficient
        vectors of ``states`` over the cycle (each entry scaled by its largest magnitude),
        the singular vectors ``P`` above :data:`_COMPRESSION_TOL` of the largest give
        ``c = P Pᵀ c`` and the terms ``Pᵀ A``: fewer, smaller sums per position. The online
        evaluation checks ``|c − P Pᵀ c|`` at every position (cheap) and uses the uncompressed
        terms wherever it exceeds the tolerance, so the compression never changes a result
        beyond round-off. No compression when the span is not resolved by the samples
        (numerical rank above half of them).
        """
        d = self._d
        samples = np.array([_extended(d, st) for st in states])
        if samples.size == 0:
            return self
        # one scale per kind (the O(1) coefficients, the dk values, the dm values): scaling
        # each entry alone would blow the round-off of entries that vanish up to O(1)
        n_c = samples.shape[1] - (0 if d["var"] is None else 2 * d["var"]["agg"].shape[0])
        n_u = (samples.shape[1] - n_c) // 2
        scale = np.ones(samples.shape[1])
        for lo, hi in ((0, n_c), (n_c, n_c + n_u), (n_c + n_u, n_c + 2 * n_u)):
            top = float(np.abs(samples[:, lo:hi]).max()) if hi > lo else 0.0
            scale[lo:hi] = top if top > 0.0 else 1.0
        _, sv, Wt = np.linalg.svd(samples / scale, full_matrices=False)
        rank = int(np.count_nonzero(sv > _COMPRESSION_TOL * sv[0])) if sv.size else 0
        if rank == 0 or 2 * rank > samples.shape[0] or rank >= samples.shape[1]:
            return self
        P = np.ascontiguousarray(Wt[:rank].T)
        data = dict(d)
        data["c_basis"] = P
        data["c_scale"] = scale
        data["km_terms_c"] = np.ascontiguousarray(P.T @ (scale[:, None] * d["km_terms"]))
        return AffineProjection(size=self.size, n_terms=self.n_terms, _d=data)

    def at(
        self, state: KinematicState, t: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Vᵀ K V, Vᵀ M V, Vᵀ R)`` at the position of ``state`` (nodal loads at ``t``)."""
        d = self._d
        rot = _rotations(state, d["names"])
        kron = np.einsum("bpa,bqc->bacpq", rot, rot).reshape(rot.shape[0], 81)
        c_mat, c_load = _coefficients(d, state, t, rot, kron)
        r = self.size
        var = d["var"]
        t_vals = None
        if var is not None or d["t_mov"] is not None:
            t_vals = d["t0_sel"] + (d["t_lin_sel"] @ _motion_scalars(d, state, rot))
        e = c_mat if var is None else np.concatenate([c_mat, _pair_values(var, kron, t_vals)])
        P = d.get("c_basis")
        km = None
        if P is not None:
            es = e / d["c_scale"]
            a = P.T @ es
            if np.abs(es - P @ a).max() <= _COMPRESSION_TOL:
                km = a @ d["km_terms_c"]
        if km is None:
            km = e @ d["km_terms"]
        K = km[: r * r].reshape(r, r)
        M = km[r * r :].reshape(r, r)
        R = d["r_terms"] @ c_load
        if d["t_mov"] is not None:
            mov = d["t_mov"]
            raw = mov["y_rows"] @ c_load
            assert t_vals is not None
            R = R + mov["v_cols"].T @ (t_vals[mov["t_idx"]] * raw)
        return K, M, np.asarray(R, dtype=float)


def coefficients(
    d: dict[str, Any], state: KinematicState, t: float
) -> tuple[FloatArray, FloatArray]:
    """The matrix coefficients ``(R_b ⊗ R_b, 1)`` and the load coefficients of a position.

    ``d`` is :func:`scalar_data` of the model (or an :class:`AffineProjection`'s data).
    """
    rot = _rotations(state, d["names"])
    kron = np.einsum("bpa,bqc->bacpq", rot, rot).reshape(rot.shape[0], 81)
    return _coefficients(d, state, t, rot, kron)


def _coefficients(
    d: dict[str, Any], state: KinematicState, t: float, rot: FloatArray, kron: FloatArray
) -> tuple[FloatArray, FloatArray]:
    c_mat = np.concatenate([kron[d["moving_groups"]].ravel(), [1.0]])
    nb = d["n_bodies"]
    z = np.zeros((nb + 1, _NZ))
    alpha = np.asarray(state.angular_accelerations, dtype=float)
    omega = np.asarray(state.angular_velocities, dtype=float)
    g = d["gravity"]
    w = skew(omega)
    b_mat = (skew(alpha) + np.einsum("bij,bjk->bik", w, w)) @ rot[:nb]
    g_hat = g - np.asarray(state.origin_accelerations) + np.einsum("bij,bj->bi", b_mat, d["x_o"])
    rt = rot[:nb].transpose(0, 2, 1)
    z[:nb, :3] = np.einsum("bij,bj->bi", rt, g_hat)
    z[:nb, 3:12] = (rt @ b_mat).reshape(nb, 9)
    z[:nb, 12:] = -np.einsum("bij,bj->bi", rt, alpha)
    z[nb, :3] = g
    c_load = np.einsum("bp,bk->bpk", rot.reshape(nb + 1, 9), z).ravel()
    f = [float(fn(t)) for fn in d["load_fns"]]
    return c_mat, np.concatenate([c_load, f])


def _pair_values(var: dict[str, Any], kron: FloatArray, t_vals: Any) -> FloatArray:
    """The values ``(dk, dm)`` on the DOF pairs of the triples with a moving T entry."""
    vals = var["src"] @ kron.ravel()
    n_var = var["n_var"]
    w = 0.5 * t_vals[var["t1"]] * t_vals[var["t2"]]
    dk = var["agg"] @ (w * vals[:n_var])
    dm = var["agg"] @ (w * (vals[n_var:] + var["m_const"]))
    return np.concatenate([dk, dm])


def _extended(d: dict[str, Any], state: KinematicState) -> FloatArray:
    """The matrix coefficients and the pair values of a position (what ``km_terms`` weighs)."""
    rot = _rotations(state, d["names"])
    kron = np.einsum("bpa,bqc->bacpq", rot, rot).reshape(rot.shape[0], 81)
    c_mat, _ = _coefficients(d, state, 0.0, rot, kron)
    var = d["var"]
    if var is None:
        return c_mat
    t_vals = d["t0_sel"] + (d["t_lin_sel"] @ _motion_scalars(d, state, rot))
    return np.concatenate([c_mat, _pair_values(var, kron, t_vals)])


def _rotations(state: KinematicState, names: tuple[str, ...]) -> FloatArray:
    if state.layout.body_names != names:
        raise InputError(
            f"the kinematic state's bodies {list(state.layout.body_names)} are not this "
            f"mechanism's {list(names)}"
        )
    nb = len(names)
    rot = np.empty((nb + 1, 3, 3))
    rot[:nb] = state.rotations
    rot[nb] = np.eye(3)
    return rot


def _motion_scalars(d: dict[str, Any], state: KinematicState, rot: FloatArray) -> FloatArray:
    """The hinge axes and rigid-link offsets s of ``T(s)`` (as ``ParametricModel._t_data``)."""
    axes = np.einsum("hij,hj->hi", rot[d["hinge_frame"]], d["hinge_axis0"])
    x = state.positions
    offsets = x[d["link_slave"]] - x[d["link_master"]]
    return np.concatenate([axes.ravel(), offsets.ravel()])


def _project(A: sp.csr_matrix, V: FloatArray) -> FloatArray:
    return np.asarray(V.T @ (A @ V)).ravel()


def project_affine(model: ParametricModel, V: FloatArray) -> AffineProjection:
    """Project the affine terms of a parametrised model once on the columns of ``V``.

    Parameters
    ----------
    model
        An exact (not fallback) parametrised model.
    V
        ``(n, r)`` basis over the model's free DOFs.

    Returns
    -------
    AffineProjection

    Raises
    ------
    InputError
        If the model is the per-position fallback (nothing affine to project), V has the
        wrong shape, or two bodies share a rotational DOF.
    """
    scene = model.scene
    if not model.exact:
        raise InputError(
            f"{scene.file}: the reduced path needs the parametrised model: {model.reason}"
        )
    V = np.ascontiguousarray(V, dtype=float)
    n = model.n
    if V.ndim != 2 or V.shape[0] != n:
        raise InputError(f"{scene.file}: the basis has shape {V.shape}, the model {n} free DOFs")
    r = V.shape[1]
    d = model._data
    nb = d["n_bodies"]
    pattern = d["pattern"]
    p_const = d["p_const"].tocsc()
    n_blk = d["n_blk"]

    def on_pattern(data: FloatArray) -> sp.csr_matrix:
        return sp.csr_matrix((data, pattern.indices, pattern.indptr), shape=(n, n))

    # --- K and M: the constant-T part, 81 terms per moving body and one constant term
    offsets: list[int] = []
    off = 0
    for _, k0 in d["k_groups"]:
        offsets.append(off)
        off += k0.size
    k_terms: list[FloatArray] = []
    m_terms: list[FloatArray] = []
    k_const = np.zeros(pattern.indices.size)
    m_const = p_const[:, n_blk:] @ d["pm_vals"] if d["pm_vals"].size else np.zeros_like(k_const)
    for g, ((b, k0), (_, m0)) in enumerate(zip(d["k_groups"], d["m_groups"], strict=True)):
        rows = k0.shape[0]
        block = p_const[:, offsets[g] : offsets[g] + 9 * rows]
        if b == nb:
            k_const = k_const + block @ k0.ravel()
            m_const = m_const + block @ m0.ravel()
            continue
        per_j_k = [block[:, j::9] @ k0 for j in range(9)]  # (nnz, 9 over i) for each j
        per_j_m = [block[:, j::9] @ m0 for j in range(9)]
        for i in range(9):
            for j in range(9):
                k_terms.append(_project(on_pattern(per_j_k[j][:, i]), V))
                m_terms.append(_project(on_pattern(per_j_m[j][:, i]), V))
    k_terms.append(_project(on_pattern(k_const), V))
    m_terms.append(_project(on_pattern(np.asarray(m_const).ravel()), V))

    # the T entries the online part needs (moving ones and the partners in moving triples)
    t_lin = d["t_lin"]
    t0 = d["t0"]
    moving_t = np.zeros(t0.size, dtype=bool) if t_lin is None else np.any(t_lin != 0.0, axis=1)
    var_d = d["var"]
    needed = [np.flatnonzero(moving_t)]
    if var_d is not None:
        needed += [var_d[1], var_d[2]]
    sel = np.unique(np.concatenate(needed)).astype(np.int64)

    def remap(idx: Any) -> Any:
        return np.searchsorted(sel, idx)

    var: dict[str, Any] | None = None
    if var_d is not None:
        src, t1, t2, out = var_d
        starts = np.asarray(offsets, dtype=np.int64)
        blk = src < n_blk
        g_of = np.searchsorted(starts, np.minimum(src, n_blk - 1), side="right") - 1
        local = np.minimum(src, n_blk - 1) - starts[g_of]
        body = np.array([d["k_groups"][g][0] for g in g_of], dtype=np.int64)
        k_rows = np.zeros((src.size, 9))
        m_rows = np.zeros((src.size, 9))
        for g, ((_, k0), (_, m0)) in enumerate(zip(d["k_groups"], d["m_groups"], strict=True)):
            mask = blk & (g_of == g)
            k_rows[mask] = k0[local[mask] // 9]
            m_rows[mask] = m0[local[mask] // 9]
        m_extra = np.where(
            blk, 0.0, d["pm_vals"][np.maximum(src - n_blk, 0)] if d["pm_vals"].size else 0.0
        )
        rows_all = np.repeat(np.arange(n), np.diff(pattern.indptr))
        uniq, pair = np.unique(out, return_inverse=True)
        n_var = src.size
        body_v = np.where(blk, body, nb)
        col_v = np.where(blk, local % 9, 0)
        # kron.ravel() index of (body, i, col) for each triple's 9 entries i
        kidx = body_v[:, None] * 81 + np.arange(9)[None, :] * 9 + col_v[:, None]
        vrow = np.repeat(np.arange(n_var), 9)
        src_k = sp.csr_matrix((k_rows.ravel(), (vrow, kidx.ravel())), shape=(n_var, 81 * (nb + 1)))
        src_m = sp.csr_matrix((m_rows.ravel(), (vrow, kidx.ravel())), shape=(n_var, 81 * (nb + 1)))
        n_u = uniq.size
        agg = sp.csr_matrix((np.ones(n_var), (pair.ravel(), np.arange(n_var))), shape=(n_u, n_var))
        vr, vc = V[rows_all[uniq]], V[pattern.indices[uniq]]
        outer = np.einsum("ui,uj->uij", vr, vc).reshape(n_u, r * r)
        zeros = np.zeros_like(outer)
        var = {
            "src": sp.vstack([src_k, src_m]).tocsr(),
            "m_const": m_extra,
            "n_var": n_var,
            "agg": agg,
            "t1": remap(t1),
            "t2": remap(t2),
            # the terms of the pair values dk (K only) and dm (M only)
            "terms": np.vstack([np.hstack([outer, zeros]), np.hstack([zeros, outer])]),
        }

    # --- the load: raw terms Y (n_raw, 135 (nb + 1) + loads)
    y = _load_terms(model)
    t_rows, t_cols = d["t_rows"], d["t_cols"]
    n_raw = d["n_raw"]
    t_const = sp.csr_matrix((np.where(moving_t, 0.0, t0), (t_rows, t_cols)), shape=(n_raw, n))
    r_terms = np.asarray(V.T @ np.asarray((t_const.T @ y).todense()))
    t_mov: dict[str, Any] | None = None
    mov = np.flatnonzero(moving_t)
    if mov.size:
        t_mov = {
            "t_idx": remap(mov),
            "y_rows": np.asarray(y[t_rows[mov]].todense()),
            "v_cols": V[t_cols[mov]],
        }
    data: dict[str, Any] = scalar_data(model)
    data.update(
        {
            "km_terms": np.vstack(
                [np.hstack([np.asarray(k_terms), np.asarray(m_terms)])]
                + ([] if var is None else [var.pop("terms")])
            ),
            "r_terms": r_terms,
            "var": var,
            "t_mov": t_mov,
            "t0_sel": t0[sel],
            "t_lin_sel": np.zeros((sel.size, 0)) if t_lin is None else t_lin[sel],
        }
    )
    return AffineProjection(size=r, n_terms=(len(k_terms), r_terms.shape[1]), _d=data)


def scalar_data(model: ParametricModel) -> dict[str, Any]:
    """What :func:`coefficients` needs of a parametrised model (small: per body and joint)."""
    d = model._data
    nb = d["n_bodies"]
    return {
        "names": d["names"],
        "n_bodies": nb,
        "moving_groups": np.asarray([b for b, _ in d["k_groups"] if b != nb], dtype=np.int64),
        "hinge_frame": d["hinge_frame"],
        "hinge_axis0": d["hinge_axis0"],
        "link_slave": d["link_slave"],
        "link_master": d["link_master"],
        "gravity": d["gravity"],
        "x_o": _origins0(model),
        "load_fns": [fn for _, _, _, fn in d["loads"]],
    }


def _origins0(model: ParametricModel) -> FloatArray:
    """Each moving body's reference point at θ0 (the state's ``origins`` at θ0)."""
    from modalink.kinematics import kinematics

    scene = model.scene
    assert scene.mechanism is not None
    return np.array(kinematics(scene, scene.mechanism.drive.theta0).origins, dtype=float)


def _load_terms(model: ParametricModel) -> sp.csr_matrix:
    """The raw load terms ``Y`` (n_raw, 135 (B + 1) + loads) with ``R_raw = Y c_load``.

    Term ``b·135 + (3p + a)·15 + k`` has the coefficient ``R_b[p, a] ẑ_b[k]`` (module docs).
    """
    d = model._data
    scene = model.scene
    mesh = d["mesh"]
    nb = d["n_bodies"]
    n_raw = d["n_raw"]
    edofs = d["element_dofs"]
    elem_body = d["elem_body"]
    # the rotational field is the element's body's -alpha; a DOF two bodies share breaks that
    owner = np.full(n_raw, -1, dtype=np.int64)
    owner[d["rot_dofs"]] = elem_body[:, None, None]
    if np.any(owner[d["rot_dofs"]] != elem_body[:, None, None]):
        raise InputError(
            f"{scene.file}: two bodies share a rotational DOF; the reduced load is not affine"
        )
    pos = d["blk_pos"]
    n_el = pos.size // 144
    m_layout = np.concatenate([m0.reshape(-1) for _, m0 in d["m_groups"]])
    # the θ0 element masses (E, 4 I, 4 J, 3 a, 3 c) from the layout
    m0 = m_layout[pos].reshape(n_el, 12, 12).reshape(n_el, 4, 3, 4, 3).transpose(0, 1, 3, 2, 4)
    X = np.asarray(mesh.coords, dtype=float)
    conn = np.asarray(mesh.conn, dtype=np.int64)
    phi = np.zeros((n_el, 4, 3, _NZ))  # (E, J, c, k): the unit fields in the body frame
    eye = np.eye(3)
    for end, J in ((0, 0), (1, 2)):
        xn = X[conn[:, end]]
        phi[:, J, :, :3] = eye
        for c in range(3):
            phi[:, J, c, 3 + 3 * c : 6 + 3 * c] = -xn
    phi[:, 1, :, 12:] = eye
    phi[:, 3, :, 12:] = eye
    yv = np.einsum("eIJac,eJck->eIak", m0, phi)  # (E, I, a, k)
    rows_l, cols_l, vals_l = [], [], []
    term = np.arange(9 * _NZ).reshape(3, 3, _NZ)  # (p, a, k) within a body
    for p in range(3):
        r_idx = edofs[:, [p, 3 + p, 6 + p, 9 + p]]  # (E, I)
        rows_l.append(np.broadcast_to(r_idx[:, :, None, None], yv.shape).ravel())
        body_base = elem_body[:, None, None, None] * 9 * _NZ
        cols_l.append((body_base + np.broadcast_to(term[p][None, None], yv.shape)).ravel())
        vals_l.append(yv.ravel())
    # point masses: translations by the node's body, rotations by the DOF's body
    node_body = np.full(mesh.n_nodes, nb, dtype=np.int64)
    node_body[conn[:, 0]] = elem_body
    node_body[conn[:, 1]] = elem_body
    pm_diag = d["pm_diag"]
    for node in np.flatnonzero(np.any(pm_diag[: 6 * mesh.n_nodes].reshape(-1, 6) != 0.0, axis=1)):
        b = int(node_body[node])
        for p in range(3):
            mass = pm_diag[6 * node + p]
            for a in range(3):
                base = b * 9 * _NZ + term[p, a]
                # translation: h_a = ĝ_a − Σ_d (RᵀB)[a, d] X_d
                rows_l.append(np.full(4, 6 * node + p))
                cols_l.append(base[[a, 3 + 3 * a, 4 + 3 * a, 5 + 3 * a]])
                vals_l.append(mass * np.concatenate([[1.0], -X[node]]))
            rb = int(owner[6 * node + 3 + p])
            if rb >= 0:
                inertia = pm_diag[6 * node + 3 + p]
                for a in range(3):
                    rows_l.append(np.array([6 * node + 3 + p]))
                    cols_l.append(np.array([rb * 9 * _NZ + term[p, a, 12 + a]]))
                    vals_l.append(np.array([inertia]))
    n_cl = (nb + 1) * 9 * _NZ
    for k, (node, force, moment, _) in enumerate(d["loads"]):
        rows_l.append(6 * node + np.arange(6))
        cols_l.append(np.full(6, n_cl + k))
        vals_l.append(np.concatenate([force, moment]))
    rows = np.concatenate(rows_l)
    cols = np.concatenate(cols_l)
    vals = np.concatenate(vals_l)
    shape = (n_raw, n_cl + len(d["loads"]))
    return sp.csr_matrix((vals, (rows, cols)), shape=shape)
