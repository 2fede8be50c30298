"""Joint constraint equations Φ(q, θ) = 0 of a mechanism, their Jacobian and γ.

Coordinates
-----------
Every moving body ``b`` is a rigid frame: a reference point ``p_b`` (its nodes' centroid at θ0)
and a rotation ``R_b`` relative to its θ0 pose, so a material point with θ0 position ``X``
is at ``x = p_b + R_b (X − P_b)``, ``P_b`` the θ0 reference point. ``ground`` has ``p = 0``,
``R = I``. Variations and velocities use, per body, the scaled translation ``δp / L`` and the
global rotation vector ``δφ`` (``δR = [δφ]× R``); velocities are ``(ṗ / L, ω)`` and
accelerations ``(p̈ / L, α)``, ω and α the global angular velocity and acceleration.

Equations (all dimensionless: lengths are divided by the characteristic length ``L``)
---------------------------------------------------------------------------------------
Three primitive kinds, evaluated for all instances at once:

``PP`` (3 rows)
    ``(x_a(r_a) − x_b(r_b)) / L``: two material points coincide.
``VV`` (1 row)
    ``(R_a c_a) · (R_b c_b)``: two body-fixed directions stay perpendicular.
``PV`` (1 row)
    ``(x_b(r_b) − x_a(r_a)) · (R_a c) / L``: a point of ``b`` stays on a plane of ``a``.

A revolute joint at node ``n`` (or at two coincident nodes, one per body) with axis ``e`` is
one ``PP`` and two ``VV`` rows (``e`` in ``a`` ⟂ the two normals of ``e`` in ``b``). A prismatic
joint with direction ``d`` is, per contact node, two ``PV`` rows (the node stays on the line
along ``d`` through its θ0 position, fixed in the first body), and three ``VV`` rows that keep
the relative rotation zero. The driver is one row ``S cos θ' − C sin θ' = sin(φ − θ')``, where
``θ' = θ − θ0``, ``C = (R_a u)·(R_b u) = cos φ`` and ``S = (R_a w)·(R_b u) = sin φ`` with
``(u, w, e)`` right-handed: the rotation angle ``φ`` of the second body relative to the first
about ``e``, right-handed, equals ``θ − θ0``.

γ is obtained by differentiating these closed forms analytically (product rule on
``ẋ = ṗ + ω × s`` and ``v̇ = ω × v``), so it is exact to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from modalink.kinematics.rotations import cross, perpendicular_pair
from modalink.scene.types import Scene
from modalink.vocabulary import FloatArray, read_only

__all__ = [
    "ConstraintStructure",
    "Evaluation",
    "body_nodes",
    "build_constraints",
    "characteristic_length",
    "revolute_nodes",
]

IntArray = NDArray[np.intp]


_EYE = read_only(np.eye(3))


@dataclass(frozen=True)
class Evaluation:
    """Constraint values at one configuration.

    Attributes
    ----------
    phi
        Residuals Φ, shape ``(m,)``.
    jacobian
        Φ_q over the moving bodies' scaled coordinates, shape ``(m, 6 n_bodies)``, or ``None``.
    phi_theta
        ∂Φ/∂θ, shape ``(m,)`` (nonzero only in the driver row).
    geometry
        The turned body-fixed vectors of the configuration, for :meth:`ConstraintStructure.gamma`
        at the same configuration (internal).
    """

    phi: FloatArray
    jacobian: FloatArray | None
    phi_theta: FloatArray
    geometry: _Geometry | None = None


@dataclass(frozen=True, eq=False)
class ConstraintStructure:
    """The prepared equations of a mechanism (see the module docstring).

    Body indices run over the moving bodies in scene order; index ``n_bodies`` is ``ground``.
    Every array is read-only. The driver's two direction pairs (``w_a · u_b`` = S and
    ``u_a · u_b`` = C) are the last two entries of the ``vv_*`` arrays, after the ``VV`` rows.

    Attributes
    ----------
    body_names
        Moving bodies, in scene order.
    reference0
        θ0 reference points ``P_b`` (centroid of the body's nodes), shape ``(n_bodies, 3)``.
    length
        The characteristic length ``L`` (m) that scales lengths (see
        :func:`characteristic_length`).
    theta0
        Crank angle of the scene's coordinates (rad).
    joint_names
        Joint names, in scene order; ``joint_rows[k]`` are the rows of joint ``k``.
    joint_rows
        Row ranges ``(start, stop)`` of each joint, the driver row excluded.
    driver_row
        Index of the driver equation (the last row).
    """

    body_names: tuple[str, ...]
    reference0: FloatArray
    length: float
    theta0: float
    joint_names: tuple[str, ...]
    joint_rows: tuple[tuple[int, int], ...]
    driver_row: int
    pp_a: IntArray
    pp_b: IntArray
    pp_ra: FloatArray
    pp_rb: FloatArray
    pp_rows: IntArray
    vv_a: IntArray
    vv_b: IntArray
    vv_ca: FloatArray
    vv_cb: FloatArray
    vv_rows: IntArray
    pv_a: IntArray
    pv_b: IntArray
    pv_ra: FloatArray
    pv_rb: FloatArray
    pv_c: FloatArray
    pv_rows: IntArray

    def __post_init__(self) -> None:
        # Flat indices into the (m, 6 (n_bodies + 1)) Jacobian, ground columns last; every
        # (row, column) pair occurs once, so the Jacobian is filled by one assignment.
        ncol = 6 * (self.n_bodies + 1)
        m = self.n_rows
        k3 = np.arange(3)

        def block(rows: IntArray, cols0: IntArray) -> IntArray:
            """Indices of the (k, 3, 3) blocks rows × (cols0 + 0..2)."""
            out: IntArray = rows[:, :, None] * ncol + (cols0[:, None] + k3)[:, None, :]
            return out

        def strip(rows: IntArray, cols0: IntArray) -> IntArray:
            """Indices of the (k, 3) strips row × (cols0 + 0..2)."""
            out: IntArray = rows[:, None] * ncol + cols0[:, None] + k3
            return out

        template = np.zeros((m, ncol))
        flat = template.reshape(-1)
        flat[block(self.pp_rows, 6 * self.pp_a)] = np.eye(3)
        flat[block(self.pp_rows, 6 * self.pp_b)] = -np.eye(3)
        nvv = self.vv_rows.shape[0]
        drv_rows = np.full(2, self.driver_row, dtype=np.intp)
        index = np.concatenate(
            [
                block(self.pp_rows, 6 * self.pp_a + 3).ravel(),
                block(self.pp_rows, 6 * self.pp_b + 3).ravel(),
                strip(self.vv_rows, 6 * self.vv_a[:nvv] + 3).ravel(),
                strip(self.vv_rows, 6 * self.vv_b[:nvv] + 3).ravel(),
                strip(self.pv_rows, 6 * self.pv_b).ravel(),
                strip(self.pv_rows, 6 * self.pv_a).ravel(),
                strip(self.pv_rows, 6 * self.pv_b + 3).ravel(),
                strip(self.pv_rows, 6 * self.pv_a + 3).ravel(),
                strip(drv_rows[:1], 6 * self.vv_a[nvv:][:1] + 3).ravel(),
                strip(drv_rows[:1], 6 * self.vv_b[nvv:][:1] + 3).ravel(),
            ]
        )
        assert np.unique(index).size == index.size
        assert not np.any(flat[index])
        object.__setattr__(self, "_template", read_only(template))
        object.__setattr__(self, "_index", read_only(index))
        # Every body-fixed vector of every primitive, stacked, so that turning them (and
        # crossing them with the bodies' ω) is one operation: see _Geometry.
        parts = (
            (self.pp_a, self.pp_ra),
            (self.pp_b, self.pp_rb),
            (self.vv_a, self.vv_ca),
            (self.vv_b, self.vv_cb),
            (self.pv_a, self.pv_ra),
            (self.pv_b, self.pv_rb),
            (self.pv_a, self.pv_c),
        )
        bounds = np.cumsum([0] + [len(owner) for owner, _ in parts])
        object.__setattr__(
            self, "_owners", read_only(np.concatenate([o for o, _ in parts]).astype(np.intp))
        )
        object.__setattr__(self, "_locals", read_only(np.concatenate([v for _, v in parts])))
        object.__setattr__(
            self,
            "_slices",
            tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)),
        )

    @property
    def n_bodies(self) -> int:
        """Number of moving bodies."""
        return len(self.body_names)

    @property
    def n_rows(self) -> int:
        """Number of equations ``m``, the driver included."""
        return self.driver_row + 1

    @property
    def n_coordinates(self) -> int:
        """Number of coordinates ``n = 6 n_bodies``."""
        return 6 * self.n_bodies

    # ------------------------------------------------------------------ evaluation

    def _geometry(self, p: FloatArray, R: FloatArray) -> _Geometry:
        pe = np.concatenate([p, np.zeros((1, 3))])
        Re = np.concatenate([R, _EYE[None]])
        owners: IntArray = self._owners  # type: ignore[attr-defined]
        vectors = np.einsum("kij,kj->ki", Re[owners], self._locals)  # type: ignore[attr-defined]
        return _Geometry(pe, vectors, self._slices)  # type: ignore[attr-defined]

    def evaluate(
        self, p: FloatArray, R: FloatArray, theta: float, jacobian: bool = True
    ) -> Evaluation:
        """Residuals, Jacobian and ∂Φ/∂θ at a configuration.

        Parameters
        ----------
        p
            Reference points of the moving bodies (m), shape ``(n_bodies, 3)``.
        R
            Their rotations relative to θ0, shape ``(n_bodies, 3, 3)``.
        theta
            Crank angle (rad).
        jacobian
            Also build Φ_q.

        Returns
        -------
        Evaluation
        """
        L = self.length
        m = self.n_rows
        g = self._geometry(p, R)
        pe = g.pe
        nvv = self.vv_rows.shape[0]
        phi = np.empty(m)
        phi[self.pp_rows] = ((pe[self.pp_a] + g.pp_sa) - (pe[self.pp_b] + g.pp_sb)) / L
        dots = np.einsum("ki,ki->k", g.vv_va, g.vv_vb)
        phi[self.vv_rows] = dots[:nvv]
        d = (pe[self.pv_b] + g.pv_sb) - (pe[self.pv_a] + g.pv_sa)
        phi[self.pv_rows] = np.einsum("ki,ki->k", d, g.pv_v) / L
        S, C = dots[nvv], dots[nvv + 1]
        th = theta - self.theta0
        c, s = np.cos(th), np.sin(th)
        r = self.driver_row
        phi[r] = S * c - C * s
        phi_theta = np.zeros(m)
        phi_theta[r] = -S * s - C * c
        if not jacobian:
            return Evaluation(phi=phi, jacobian=None, phi_theta=phi_theta)
        cab = cross(g.vv_va, g.vv_vb)
        drv = c * cab[nvv] - s * cab[nvv + 1]
        values = np.concatenate(
            [
                (-_skew_rows(g.pp_sa) / L).ravel(),
                (_skew_rows(g.pp_sb) / L).ravel(),
                cab[:nvv].ravel(),
                -cab[:nvv].ravel(),
                g.pv_v.ravel(),
                -g.pv_v.ravel(),
                (cross(g.pv_sb, g.pv_v) / L).ravel(),
                ((cross(g.pv_v, d) - cross(g.pv_sa, g.pv_v)) / L).ravel(),
                drv,
                -drv,
            ]
        )
        template: FloatArray = self._template  # type: ignore[attr-defined]
        J = template.copy()
        J.reshape(-1)[self._index] = values  # type: ignore[attr-defined]
        return Evaluation(
            phi=phi, jacobian=J[:, : self.n_coordinates], phi_theta=phi_theta, geometry=g
        )

    def gamma(
        self,
        p: FloatArray,
        R: FloatArray,
        qdot: FloatArray,
        theta: float,
        theta_dot: float,
        theta_ddot: float,
        geometry: _Geometry | None = None,
    ) -> FloatArray:
        """Right-hand side γ of the acceleration equation Φ_q q̈ = γ.

        γ = −(Φ_q q̇)_q q̇ − 2 Φ_qθ q̇ θ̇ − Φ_θθ θ̇² − Φ_θ θ̈, from the analytic second time
        derivative of every equation.

        Parameters
        ----------
        p, R
            Configuration (see :meth:`evaluate`).
        qdot
            Velocities ``(ṗ / L, ω)`` per body, shape ``(6 n_bodies,)``.
        theta, theta_dot, theta_ddot
            Crank angle (rad) and its first two time derivatives.
        geometry
            :attr:`Evaluation.geometry` of :meth:`evaluate` at the same ``p``, ``R`` (saves
            turning the vectors again).

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``.
        """
        L = self.length
        nb = self.n_bodies
        g = self._geometry(p, R) if geometry is None else geometry
        pe = g.pe
        qd = np.concatenate([np.asarray(qdot, dtype=float).reshape(nb, 6), np.zeros((1, 6))])
        vel = qd[:, :3] * L  # ṗ (m/s)
        om = qd[:, 3:]  # ω (rad/s)
        # ω × v and ω × (ω × v) of every body-fixed vector v, with ω of its body
        owners: IntArray = self._owners  # type: ignore[attr-defined]
        w = om[owners]
        t1 = cross(w, g.vectors)
        t2 = cross(w, t1)
        T = _Geometry(pe, t1, g.slices)
        TT = _Geometry(pe, t2, g.slices)
        h = np.empty(self.n_rows)
        nvv = self.vv_rows.shape[0]

        # PP: ẍ = p̈ + α × s + ω × (ω × s); the last term is the q̈-free part.
        h[self.pp_rows] = (TT.pp_sa - TT.pp_sb) / L

        # VV (and the driver's S, C): (v_a · v_b)'' without its α terms.
        vv_h = _dot(TT.vv_va, g.vv_vb) + 2.0 * _dot(T.vv_va, T.vv_vb) + _dot(g.vv_va, TT.vv_vb)
        vv_dot = _dot(T.vv_va, g.vv_vb) + _dot(g.vv_va, T.vv_vb)
        h[self.vv_rows] = vv_h[:nvv]

        # PV: (d · v)'' = d̈ · v + 2 ḋ · v̇ + d · v̈ without the q̈ terms.
        a, b = self.pv_a, self.pv_b
        d = (pe[b] + g.pv_sb) - (pe[a] + g.pv_sa)
        d_dot = (vel[b] + T.pv_sb) - (vel[a] + T.pv_sa)
        d_dd = TT.pv_sb - TT.pv_sa
        h[self.pv_rows] = (_dot(d_dd, g.pv_v) + 2.0 * _dot(d_dot, T.pv_v) + _dot(d, TT.pv_v)) / L

        # driver: f = S c − C s with c = cos θ', s = sin θ'.
        S, C = g.vv_va[nvv] @ g.vv_vb[nvv], g.vv_va[nvv + 1] @ g.vv_vb[nvv + 1]
        hS, hC = vv_h[nvv], vv_h[nvv + 1]
        S_dot, C_dot = vv_dot[nvv], vv_dot[nvv + 1]
        th = theta - self.theta0
        c, s = np.cos(th), np.sin(th)
        h[self.driver_row] = (
            hS * c
            - hC * s
            - 2.0 * theta_dot * (S_dot * s + C_dot * c)
            - theta_dot**2 * (S * c - C * s)
            - theta_ddot * (S * s + C * c)
        )
        out: FloatArray = -h
        return out


class _Geometry:
    """The stacked body-fixed vectors of every primitive (or their ω-products), by kind."""

    __slots__ = (
        "pe",
        "pp_sa",
        "pp_sb",
        "pv_sa",
        "pv_sb",
        "pv_v",
        "slices",
        "vectors",
        "vv_va",
        "vv_vb",
    )

    def __init__(self, pe: FloatArray, vectors: FloatArray, slices: tuple[slice, ...]) -> None:
        self.pe = pe
        self.vectors = vectors
        self.slices = slices
        (
            self.pp_sa,
            self.pp_sb,
            self.vv_va,
            self.vv_vb,
            self.pv_sa,
            self.pv_sb,
            self.pv_v,
        ) = (vectors[k] for k in slices)


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot products."""
    out: FloatArray = np.einsum("ki,ki->k", a, b)
    return out


def _skew_rows(s: FloatArray) -> FloatArray:
    """``[s]×`` for each row of ``s`` (shape ``(k, 3)`` -> ``(k, 3, 3)``)."""
    out = np.zeros((s.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -s[:, 2], s[:, 1]
    out[:, 1, 0], out[:, 1, 2] = s[:, 2], -s[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -s[:, 1], s[:, 0]
    return out


# ---------------------------------------------------------------------------- building


def body_nodes(scene: Scene) -> dict[str, tuple[int, ...]]:
    """Node ids touched by each moving body, in ascending order."""
    assert scene.mechanism is not None
    elements = {e.id: e for e in scene.elements}
    return {
        b.name: tuple(sorted({n for e in b.elements for n in elements[e].nodes}))
        for b in scene.mechanism.bodies
    }


def characteristic_length(scene: Scene) -> float:
    """The length ``L`` that makes the equations dimensionless.

    The mean over the moving bodies of their radius (largest distance of a body's node from
    the body's centroid), so a unit rotation of a body moves its nodes by about one scaled unit.
    """
    radii = []
    for ids in body_nodes(scene).values():
        x = np.array([scene.nodes[n] for n in ids], dtype=float)
        radii.append(float(np.max(np.linalg.norm(x - x.mean(axis=0), axis=1))))
    L = float(np.mean(radii)) if radii else 0.0
    if L <= 0.0:
        x = np.array(list(scene.nodes.values()), dtype=float)
        L = float(np.max(np.linalg.norm(x - x.mean(axis=0), axis=1))) or 1.0
    return L


def revolute_nodes(joint_node: int | None, joint_nodes: tuple[int, ...]) -> tuple[int, int]:
    """The node of each body of a revolute joint: ``(n, n)`` for a shared node, else ``nodes``."""
    if joint_node is not None:
        return joint_node, joint_node
    assert len(joint_nodes) == 2
    return joint_nodes[0], joint_nodes[1]


def build_constraints(scene: Scene) -> ConstraintStructure:
    """Prepare the constraint equations of ``scene.mechanism``.

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``; the loader has checked names and node membership.

    Returns
    -------
    ConstraintStructure
    """
    mech = scene.mechanism
    assert mech is not None, "build_constraints needs a scene with a [mechanism]"
    names = tuple(b.name for b in mech.bodies)
    index = {n: k for k, n in enumerate(names)}
    index["ground"] = len(names)
    nodes_of = body_nodes(scene)
    ref = np.array(
        [np.mean([scene.nodes[n] for n in nodes_of[b]], axis=0) for b in names], dtype=float
    ).reshape(len(names), 3)
    ref_ext = np.concatenate([ref, np.zeros((1, 3))])

    def local(body: int, node: int) -> FloatArray:
        out: FloatArray = np.asarray(scene.nodes[node], dtype=float) - ref_ext[body]
        return out

    pp: list[tuple[int, int, FloatArray, FloatArray, list[int]]] = []
    vv: list[tuple[int, int, FloatArray, FloatArray, int]] = []
    pv: list[tuple[int, int, FloatArray, FloatArray, FloatArray, int]] = []
    joint_rows: list[tuple[int, int]] = []
    row = 0
    for joint in mech.joints:
        a, b = index[joint.bodies[0]], index[joint.bodies[1]]
        start = row
        if joint.type == "revolute":
            assert joint.axis is not None
            na, nb_ = revolute_nodes(joint.node, joint.nodes)
            pp.append((a, b, local(a, na), local(b, nb_), [row, row + 1, row + 2]))
            row += 3
            e = np.asarray(joint.axis, dtype=float)
            for normal in perpendicular_pair(e):
                vv.append((a, b, e, normal, row))
                row += 1
        else:
            assert joint.direction is not None
            dvec = np.asarray(joint.direction, dtype=float)
            u, w = perpendicular_pair(dvec)
            for n in joint.nodes:
                for normal in (u, w):
                    pv.append((a, b, local(a, n), local(b, n), normal, row))
                    row += 1
            for c1, c2 in ((u, w), (w, dvec), (dvec, u)):
                vv.append((a, b, c1, c2, row))
                row += 1
        joint_rows.append((start, row))
    drive = mech.joint(mech.drive.joint)
    assert drive.axis is not None
    du, dw = perpendicular_pair(np.asarray(drive.axis, dtype=float))
    da, db = index[drive.bodies[0]], index[drive.bodies[1]]
    # The driver's S = (R_a w)·(R_b u) and C = (R_a u)·(R_b u) ride at the end of VV.
    vv_all = [*vv, (da, db, dw, du, -1), (da, db, du, du, -1)]

    def ints(xs: list[int]) -> IntArray:
        return read_only(np.asarray(xs, dtype=np.intp).reshape(-1))

    def vecs(xs: list[FloatArray]) -> FloatArray:
        return read_only(np.asarray(xs, dtype=float).reshape(-1, 3))

    return ConstraintStructure(
        body_names=names,
        reference0=read_only(ref),
        length=characteristic_length(scene),
        theta0=mech.drive.theta0,
        joint_names=tuple(j.name for j in mech.joints),
        joint_rows=tuple(joint_rows),
        driver_row=row,
        pp_a=ints([t[0] for t in pp]),
        pp_b=ints([t[1] for t in pp]),
        pp_ra=vecs([t[2] for t in pp]),
        pp_rb=vecs([t[3] for t in pp]),
        pp_rows=read_only(np.asarray([t[4] for t in pp], dtype=np.intp).reshape(-1, 3)),
        vv_a=ints([t[0] for t in vv_all]),
        vv_b=ints([t[1] for t in vv_all]),
        vv_ca=vecs([t[2] for t in vv_all]),
        vv_cb=vecs([t[3] for t in vv_all]),
        vv_rows=ints([t[4] for t in vv]),
        pv_a=ints([t[0] for t in pv]),
        pv_b=ints([t[1] for t in pv]),
        pv_ra=vecs([t[2] for t in pv]),
        pv_rb=vecs([t[3] for t in pv]),
        pv_c=vecs([t[4] for t in pv]),
        pv_rows=ints([t[5] for t in pv]),
    )
