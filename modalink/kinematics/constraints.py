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

import math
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
        # Every body-fixed vector of every primitive is stacked (``_locals``, the body of
        # each in ``_owners``), so that turning them all, adding the bodies' reference points
        # to the material points and crossing them with the bodies' ω are one numpy call
        # each; a last zero vector (owned by ground) stands for "no second point". Every
        # equation but PP is then one generic dot row ``scale (x1 − x2) · x3`` (VV: x1 =
        # R_a c_a, x2 = 0, x3 = R_b c_b; PV: x1, x2 the two material points, x3 the plane's
        # normal; the driver's S and C are two VV-like rows), so the residuals, the Jacobian
        # and γ are a fixed sequence of gathers and row-wise products over the index arrays
        # built here: the same number of numpy calls for any mechanism.
        nb = self.n_bodies
        ground = nb
        parts = (
            (self.pp_a, self.pp_ra, True),
            (self.pp_b, self.pp_rb, True),
            (self.vv_a, self.vv_ca, False),
            (self.vv_b, self.vv_cb, False),
            (self.pv_a, self.pv_ra, True),
            (self.pv_b, self.pv_rb, True),
            (self.pv_a, self.pv_c, False),
        )
        bounds = np.cumsum([0] + [len(owner) for owner, _, _ in parts])
        zero = int(bounds[-1])  # index of the zero vector
        owners = np.concatenate([o for o, _, _ in parts] + [np.array([ground])]).astype(np.intp)
        points = np.concatenate([np.full(len(o), pt) for o, _, pt in parts] + [np.array([False])])
        loc = np.concatenate([v.reshape(-1, 3) for _, v, _ in parts] + [np.zeros((1, 3))])
        pp_sa, pp_sb, vv_va, vv_vb, pv_sa, pv_sb, pv_v = (
            np.arange(a, b, dtype=np.intp) for a, b in zip(bounds[:-1], bounds[1:], strict=True)
        )
        nvv = self.vv_rows.shape[0]
        kpv = self.pv_rows.shape[0]
        L = self.length
        m, n = self.n_rows, self.n_coordinates
        # dot rows, in this order: the VV rows, the driver's S and C, the PV rows
        d1 = np.concatenate([vv_va, pv_sb])
        d2 = np.concatenate([np.full(nvv + 2, zero, dtype=np.intp), pv_sa])
        d3 = np.concatenate([vv_vb, pv_v])
        dscale = np.concatenate([np.ones(nvv + 2), np.full(kpv, 1.0 / L)])
        drow = np.concatenate(
            [self.vv_rows, np.full(2, self.driver_row, dtype=np.intp), self.pv_rows]
        ).astype(np.intp)

        # The Jacobian is summed by one bincount over flat indices of (m, n); an entry in a
        # ground column goes to the extra slot m n, which is dropped.
        trash = m * n
        k3 = np.arange(3)

        def flat(rows: IntArray, bodies: IntArray, offset: int) -> IntArray:
            """Flat indices of (row, 6 body + offset + j), j = 0..2, shape (k, 3)."""
            out: IntArray = rows[:, None] * n + (6 * bodies + offset)[:, None] + k3
            out[bodies == ground] = trash
            return out

        ppr = self.pp_rows.reshape(-1, 3)
        kpp = ppr.shape[0]
        rows9 = np.repeat(ppr.reshape(-1), 3)  # the row of each entry of a 3x3 block
        cols3 = np.tile(k3, 3 * kpp)  # its column within the block

        def block(bodies: IntArray, offset: int, diagonal: bool) -> IntArray:
            """Flat indices of each PP row triple's 3x3 block (or its diagonal)."""
            body9 = np.repeat(bodies, 9)
            out: IntArray = rows9 * n + 6 * body9 + offset + cols3
            out[body9 == ground] = trash
            if diagonal:
                out = out.reshape(kpp, 3, 3)[:, k3, k3].reshape(-1)
            return out

        # PP: ∂/∂(δp/L) = ±I (constant), ∂/∂δφ = ∓[s]× / L with s each body's turned offset.
        # Dot rows: the PV points' translations ±x3, and the rotations of the owners of x1, x2
        # and x3: δφ · (v1 × x3), −δφ · (v2 × x3), δφ · (v3 × (x1 − x2)).
        index = np.concatenate(
            [
                block(self.pp_a, 0, True),
                block(self.pp_b, 0, True),
                block(self.pp_a, 3, False),
                block(self.pp_b, 3, False),
                flat(self.pv_rows, self.pv_b, 0).ravel(),
                flat(self.pv_rows, self.pv_a, 0).ravel(),
                flat(drow, owners[d1], 3).ravel(),
                flat(drow, owners[d2], 3).ravel(),
                flat(drow, owners[d3], 3).ravel(),
            ]
        ).astype(np.intp)
        internal = {
            "_owners": owners,
            "_pos_owner": np.where(points, owners, ground).astype(np.intp),
            "_locals": loc,
            "_pp_1": pp_sa,
            "_pp_2": pp_sb,
            "_pp_ab": np.concatenate([pp_sa, pp_sb]),
            "_pp_sign": np.concatenate([np.full(kpp, -1.0 / L), np.full(kpp, 1.0 / L)])[:, None]
            * _SKEW_SIGN,
            "_pp_rows_flat": ppr.reshape(-1),
            "_d1": d1,
            "_d2": d2,
            "_d3": d3,
            "_d123": np.concatenate([d1, d2, d3]),
            "_dscale": dscale,
            "_jindex": index,
            "_const_values": np.concatenate([np.ones(3 * kpp), -np.ones(3 * kpp)]),
        }
        for name, value in internal.items():
            object.__setattr__(self, name, read_only(np.asarray(value)))
        object.__setattr__(self, "_nvv", nvv)
        object.__setattr__(self, "_kpv", kpv)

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
        nb = self.n_bodies
        Re = np.empty((nb + 1, 3, 3))
        Re[:nb] = R
        Re[nb] = _EYE
        pe = np.zeros((nb + 1, 3))
        pe[:nb] = p
        s: _Slots = self  # type: ignore[assignment]
        v = np.einsum("kij,kj->ki", Re[s._owners], s._locals)
        x = v + pe[s._pos_owner]
        d = x[s._d1] - x[s._d2]
        return _Geometry(v, x, d, x[s._d3])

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
        s: _Slots = self  # type: ignore[assignment]
        m = self.n_rows
        g = self._geometry(p, R)
        x = g.x
        nvv = s._nvv
        dots = _dot(g.d, g.x3) * s._dscale
        phi = np.empty(m)
        phi[s._pp_rows_flat] = ((x[s._pp_1] - x[s._pp_2]) * (1.0 / self.length)).ravel()
        phi[self.vv_rows] = dots[:nvv]
        phi[self.pv_rows] = dots[nvv + 2 :]
        S, C = float(dots[nvv]), float(dots[nvv + 1])
        th = theta - self.theta0
        c, sn = math.cos(th), math.sin(th)
        r = self.driver_row
        phi[r] = S * c - C * sn
        phi_theta = np.zeros(m)
        phi_theta[r] = -S * sn - C * c
        if not jacobian:
            return Evaluation(phi=phi, jacobian=None, phi_theta=phi_theta)
        n = self.n_coordinates
        ws = s._dscale.copy()
        ws[nvv] = c
        ws[nvv + 1] = -sn
        x3 = g.x3
        x3pv = x3[nvv + 2 :].ravel()
        # v1 × x3, v2 × x3, v3 × (x1 − x2) of every dot row, weighted +, −, +
        crossed = cross(g.v[s._d123], np.concatenate([x3, x3, g.d]))
        crossed *= np.concatenate([ws, -ws, ws])[:, None]
        values = np.concatenate(
            [
                s._const_values,
                (g.v[s._pp_ab][:, _SKEW_SOURCE] * s._pp_sign).ravel(),
                x3pv,
                -x3pv,
                crossed.ravel(),
            ]
        )
        summed: FloatArray = np.bincount(  # type: ignore[assignment]
            s._jindex, weights=values, minlength=m * n + 1
        )
        J = summed[: m * n].reshape(m, n)
        return Evaluation(phi=phi, jacobian=J, phi_theta=phi_theta, geometry=g)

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
        s: _Slots = self  # type: ignore[assignment]
        L = self.length
        nb = self.n_bodies
        g = self._geometry(p, R) if geometry is None else geometry
        qd = np.zeros((nb + 1, 6))
        qd[:nb] = np.asarray(qdot, dtype=float).reshape(nb, 6)
        # ω × v and ω × (ω × v) of every body-fixed vector v, with ω of its body; the
        # velocity of a material point is ṗ + ω × v, its acceleration without the q̈ terms
        # (p̈ + α × v) is ω × (ω × v).
        w = qd[s._owners, 3:]
        t1 = cross(w, g.v)
        t2 = cross(w, t1)
        xd = t1 + qd[s._pos_owner, :3] * L
        h = np.empty(self.n_rows)
        # PP: ẍ_a − ẍ_b without the q̈ terms
        h[s._pp_rows_flat] = ((t2[s._pp_1] - t2[s._pp_2]) * (1.0 / L)).ravel()
        # dot rows: ((x1 − x2) · x3)'' = d̈ · x3 + 2 ḋ · ẋ3 + d · ẍ3 without the q̈ terms
        d1, d2, d3 = s._d1, s._d2, s._d3
        dd = xd[d1] - xd[d2]
        x3d = xd[d3]
        pairs = _dot(
            np.concatenate([t2[d1] - t2[d2], dd, g.d, dd, g.d]),
            np.concatenate([g.x3, x3d, t2[d3], g.x3, x3d]),
        ).reshape(5, -1)
        second = (pairs[0] + 2.0 * pairs[1] + pairs[2]) * s._dscale
        nvv = s._nvv
        h[self.vv_rows] = second[:nvv]
        h[self.pv_rows] = second[nvv + 2 :]
        # driver: f = S c − C s with c = cos θ', s = sin θ'
        SC = _dot(g.d[nvv : nvv + 2], g.x3[nvv : nvv + 2])
        S, C = float(SC[0]), float(SC[1])
        hS, hC = float(second[nvv]), float(second[nvv + 1])
        S_dot = float(pairs[3, nvv] + pairs[4, nvv])
        C_dot = float(pairs[3, nvv + 1] + pairs[4, nvv + 1])
        th = theta - self.theta0
        c, sn = math.cos(th), math.sin(th)
        h[self.driver_row] = (
            hS * c
            - hC * sn
            - 2.0 * theta_dot * (S_dot * sn + C_dot * c)
            - theta_dot**2 * (S * c - C * sn)
            - theta_ddot * (S * sn + C * c)
        )
        out: FloatArray = -h
        return out


class _Slots:
    """The private index arrays :meth:`ConstraintStructure.__post_init__` adds (typing only)."""

    _owners: IntArray
    _pos_owner: IntArray
    _locals: FloatArray
    _pp_1: IntArray
    _pp_2: IntArray
    _pp_ab: IntArray
    _pp_sign: FloatArray
    _pp_rows_flat: IntArray
    _d1: IntArray
    _d2: IntArray
    _d3: IntArray
    _d123: IntArray
    _dscale: FloatArray
    _jindex: IntArray
    _const_values: FloatArray
    _nvv: int
    _kpv: int


class _Geometry:
    """The turned body-fixed vectors of a configuration (internal).

    ``v``: every stacked vector turned, ``R_b c``; ``x``: the same with the bodies' reference
    points added to the material points; ``d``, ``x3``: ``x1 − x2`` and ``x3`` of every dot
    row.
    """

    __slots__ = ("d", "v", "x", "x3")

    def __init__(self, v: FloatArray, x: FloatArray, d: FloatArray, x3: FloatArray) -> None:
        self.v = v
        self.x = x
        self.d = d
        self.x3 = x3


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot products."""
    out: FloatArray = np.einsum("ki,ki->k", a, b)
    return out


#: ``[s]×`` of a row ``s``, flattened row-major: ``s[_SKEW_SOURCE] * _SKEW_SIGN``.
_SKEW_SOURCE = np.array([0, 2, 1, 2, 0, 0, 1, 0, 0])
_SKEW_SIGN = np.array([0.0, -1.0, 1.0, 1.0, 0.0, -1.0, -1.0, 1.0, 0.0])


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
