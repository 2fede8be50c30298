"""Element-level tests of the two-node 3-D beam (modalink.elements.beam)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from modalink.elements import (
    BeamTheory,
    MassType,
    deformation_modes,
    element_frames,
    mass_local,
    stiffness_local,
    to_global,
)

# A steel bar of rectangular section 0.03 x 0.05 m (width along local y, height along z);
# values are arbitrary but distinct so that a swapped Iy/Iz or Asy/Asz shows up.
E = 210e9
G = 80e9
RHO = 7850.0
WIDTH, HEIGHT = 0.03, 0.05
A = WIDTH * HEIGHT
IY = WIDTH * HEIGHT**3 / 12.0  # about local y: bending in x-z
IZ = HEIGHT * WIDTH**3 / 12.0  # about local z: bending in x-y
J = 2.1e-7
IP = IY + IZ
ASY = 0.80 * A  # shear along y
ASZ = 0.85 * A  # shear along z
L0 = 0.15  # short enough that shear flexibility matters (Φy ≈ 0.13, Φz ≈ 0.34)

THEORIES: tuple[BeamTheory, ...] = ("euler-bernoulli", "timoshenko")
MASS_VARIANTS: tuple[tuple[BeamTheory, MassType, bool], ...] = (
    ("euler-bernoulli", "consistent", True),
    ("timoshenko", "consistent", True),
    ("euler-bernoulli", "lumped", True),
    ("euler-bernoulli", "lumped", False),
    ("timoshenko", "lumped", True),
    ("timoshenko", "lumped", False),
)
XY = (1, 5, 7, 11)  # (v1, r1z, v2, r2z)
XZ = (2, 4, 8, 10)  # (w1, r1y, w2, r2y)
XZ_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])  # planar θ = dw/dx = -r_y


def stiffness(
    L: float | NDArray[np.float64] = L0, theory: BeamTheory = "euler-bernoulli", g: float = G
) -> NDArray[np.float64]:
    return stiffness_local(np.atleast_1d(L), E, g, A, IY, IZ, J, ASY, ASZ, theory)


def mass(
    L: float | NDArray[np.float64] = L0,
    theory: BeamTheory = "euler-bernoulli",
    kind: MassType = "consistent",
    rotary: bool = True,
    g: float = G,
) -> NDArray[np.float64]:
    return mass_local(np.atleast_1d(L), RHO, A, IY, IZ, IP, E, g, ASY, ASZ, theory, kind, rotary)


def planar(mat: NDArray[np.float64], plane: str) -> NDArray[np.float64]:
    """4x4 block of a 12x12 matrix in the (v, θ = dv/dx) convention of the given plane."""
    if plane == "xy":
        return mat[np.ix_(XY, XY)]
    return XZ_SIGNS[:, None] * mat[np.ix_(XZ, XZ)] * XZ_SIGNS[None, :]


def cantilever_tip(k: NDArray[np.float64], load: NDArray[np.float64]) -> NDArray[np.float64]:
    """Clamp node 1 of a one-element model (DOFs 0..5) and solve for node 2's DOFs."""
    return np.linalg.solve(k[6:, 6:], load)


def rigid_motions(xi: NDArray[np.float64], xj: NDArray[np.float64]) -> NDArray[np.float64]:
    """Six rigid-body motions (3 translations, 3 small rotations about xi) as 12-vectors."""
    modes = []
    for d in range(3):
        t = np.zeros(3)
        t[d] = 1.0
        modes.append(np.concatenate([t, np.zeros(3), t, np.zeros(3)]))
    pivot = xi
    for d in range(3):
        w = np.zeros(3)
        w[d] = 1.0
        modes.append(np.concatenate([np.cross(w, xi - pivot), w, np.cross(w, xj - pivot), w]))
    return np.array(modes).T  # (12, 6)


coordinate = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate, coordinate).map(np.array)


@st.composite
def oriented_element(draw: st.DrawFn) -> tuple[NDArray[np.float64], ...]:
    xi = draw(point)
    xj = draw(point)
    v = draw(point)
    d = xj - xi
    L = float(np.linalg.norm(d))
    assume(L > 0.05)
    assume(np.linalg.norm(v) > 0.1)
    assume(np.linalg.norm(np.cross(v, d)) / (np.linalg.norm(v) * L) > 0.05)
    return xi, xj, v


# --------------------------------------------------------------------------------------------
# frames
# --------------------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(oriented_element())
def test_frames_are_right_handed_with_z_in_the_x_vecxz_plane(
    elem: tuple[NDArray[np.float64], ...],
) -> None:
    xi, xj, v = elem
    lengths, R = element_frames(xi[None], xj[None], v[None])
    r = R[0]
    # definition (OpenSees geomTransf vecxz): x = (xj - xi)/L, y ⟂ vecxz, z·vecxz > 0
    assert lengths[0] == pytest.approx(np.linalg.norm(xj - xi), rel=1e-14)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-13)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-13)
    np.testing.assert_allclose(r[0], (xj - xi) / lengths[0], atol=1e-14)
    assert abs(r[1] @ v) <= 1e-12 * np.linalg.norm(v)
    assert r[2] @ v > 0.0


def test_frames_of_axis_aligned_elements() -> None:
    # x along X with vecxz = Z gives the identity; along Z with vecxz = X:
    # y = X × Z = -Y, z = Z × (-Y) = X (right-hand rule)
    xi = np.zeros((2, 3))
    xj = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    v = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    lengths, R = element_frames(xi, xj, v)
    np.testing.assert_array_equal(lengths, [2.0, 3.0])
    np.testing.assert_allclose(R[0], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(R[1], [[0, 0, 1], [0, -1, 0], [1, 0, 0]], atol=1e-15)


def test_frames_reject_zero_length_and_parallel_vecxz_naming_the_element() -> None:
    xi = np.zeros((3, 3))
    xj = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0]])
    v = np.array([[0, 0, 1.0], [0, 0, 1.0], [1.0, 0, 0]])
    with pytest.raises(ValueError, match=r"element 2 has non-positive length 0\.0"):
        element_frames(xi, xj, v)
    xj[2] = [0, 0, 1.0]
    v[1] = [0, 2.0, 1e-12]  # |sin| = 5e-13 < 1e-9
    with pytest.raises(ValueError, match=r"vecxz \[0\.0, 2\.0, 1e-12\] of element 1 is parallel"):
        element_frames(xi, xj, v)


def test_kernels_reject_bad_input() -> None:
    with pytest.raises(ValueError, match=r"L of element 1 must be > 0, got -0\.5"):
        stiffness_local(np.array([1.0, -0.5]), E, G, A, IY, IZ, J, ASY, ASZ, "timoshenko")
    with pytest.raises(ValueError, match=r"L of element 0 must be > 0, got 0\.0"):
        mass_local(
            np.array([0.0]),
            RHO,
            A,
            IY,
            IZ,
            IP,
            E,
            G,
            ASY,
            ASZ,
            "euler-bernoulli",
            "consistent",
            True,
        )
    with pytest.raises(ValueError, match=r"L of element 0 must be > 0"):
        deformation_modes(np.array([0.0]))
    with pytest.raises(ValueError, match="'bernoulli'"):
        stiffness_local(np.array([1.0]), E, G, A, IY, IZ, J, ASY, ASZ, "bernoulli")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="'diagonal'"):
        mass_local(
            np.array([1.0]), RHO, A, IY, IZ, IP, E, G, ASY, ASZ, "timoshenko", "diagonal", True
        )  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"Asz of element 0 must be > 0, got 0\.0"):
        stiffness_local(np.array([1.0]), E, G, A, IY, IZ, J, ASY, 0.0, "timoshenko")


# --------------------------------------------------------------------------------------------
# rigid-body invariance and structure
# --------------------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(oriented_element(), st.sampled_from(THEORIES))
def test_global_stiffness_annihilates_rigid_motions_and_matrices_are_symmetric(
    elem: tuple[NDArray[np.float64], ...], theory: BeamTheory
) -> None:
    xi, xj, v = elem
    lengths, R = element_frames(xi[None], xj[None], v[None])
    kg = to_global(stiffness(lengths, theory), R)[0]
    r = rigid_motions(xi, xj)
    norm_k = np.linalg.norm(kg, 2)
    for col in r.T:
        assert np.linalg.norm(kg @ col) <= 1e-9 * norm_k * np.linalg.norm(col)
    np.testing.assert_allclose(kg, kg.T, rtol=0, atol=1e-12 * norm_k)
    for th, kind, rot in MASS_VARIANTS:
        if th != theory:
            continue
        mg = to_global(mass(lengths, th, kind, rot), R)[0]
        np.testing.assert_allclose(mg, mg.T, rtol=0, atol=1e-13 * np.linalg.norm(mg, 2))
        # rigid translation along each global axis carries the element mass ρAL
        for d in range(3):
            t = r[:, d]
            assert t @ mg @ t == pytest.approx(RHO * A * lengths[0], rel=1e-12)


def test_deformation_modes_null_space_is_the_rigid_motions() -> None:
    L = np.array([L0, 1.7])
    B = deformation_modes(L)
    for e in range(2):
        xi, xj = np.zeros(3), np.array([L[e], 0.0, 0.0])
        assert np.linalg.matrix_rank(B[e]) == 6
        np.testing.assert_allclose(B[e] @ rigid_motions(xi, xj), 0.0, atol=1e-14)


@pytest.mark.parametrize("theory", THEORIES)
def test_stiffness_is_bt_s_b_with_the_natural_stiffness(theory: BeamTheory) -> None:
    # Argyris natural-mode form: K = Bᵀ S B with S = diag(EA·L, GJ/L, S_xy, S_xz),
    # S_plane = EI/(L(1+Φ)) [[4+Φ, 2-Φ], [2-Φ, 4+Φ]] (Przemieniecki §5.6, Φ = 0 for EB);
    # K then has the rigid motions (null space of B) as its null space.
    L = L0
    if theory == "timoshenko":
        phi_y = 12 * E * IZ / (G * ASY * L**2)
        phi_z = 12 * E * IY / (G * ASZ * L**2)
    else:
        phi_y = phi_z = 0.0

    def s_plane(ei: float, phi: float) -> NDArray[np.float64]:
        return ei / (L * (1 + phi)) * np.array([[4 + phi, 2 - phi], [2 - phi, 4 + phi]])

    S = np.zeros((6, 6))
    S[0, 0] = E * A * L
    S[1, 1] = G * J / L
    S[2:4, 2:4] = s_plane(E * IZ, phi_y)
    S[4:6, 4:6] = s_plane(E * IY, phi_z)
    B = deformation_modes(np.array([L]))[0]
    k = stiffness(L, theory)[0]
    np.testing.assert_allclose(k, B.T @ S @ B, rtol=1e-13, atol=1e-13 * np.abs(k).max())
    null = np.linalg.svd(B)[2][6:].T  # orthonormal basis of null(B), 12 x 6
    assert np.linalg.norm(k @ null) <= 1e-10 * np.linalg.norm(k, 2)


def test_vectorised_kernels_equal_one_element_at_a_time() -> None:
    rng = np.random.default_rng(20240601)
    n = 5
    props = {
        name: rng.uniform(0.5, 2.0, n) * base
        for name, base in {
            "L": L0,
            "E": E,
            "G": G,
            "A": A,
            "Iy": IY,
            "Iz": IZ,
            "J": J,
            "Asy": ASY,
            "Asz": ASZ,
            "rho": RHO,
            "Ip": IP,
        }.items()
    }
    xi = rng.normal(size=(n, 3))
    xj = xi + rng.normal(size=(n, 3))
    v = rng.normal(size=(n, 3))
    lengths, R = element_frames(xi, xj, v)
    for theory, kind, rot in MASS_VARIANTS:
        args_k = [props[k] for k in ("L", "E", "G", "A", "Iy", "Iz", "J", "Asy", "Asz")]
        args_m = [props[k] for k in ("L", "rho", "A", "Iy", "Iz", "Ip", "E", "G", "Asy", "Asz")]
        k_all = to_global(stiffness_local(*args_k, theory), R)
        m_all = mass_local(*args_m, theory, kind, rot)
        for e in range(n):
            k_one = stiffness_local(*[a[e : e + 1] for a in args_k], theory)
            t = np.kron(np.eye(4), R[e])  # u_local = T u_global
            np.testing.assert_allclose(
                k_all[e], t.T @ k_one[0] @ t, rtol=1e-12, atol=1e-12 * np.abs(k_one).max()
            )
            m_one = mass_local(*[a[e : e + 1] for a in args_m], theory, kind, rot)
            np.testing.assert_array_equal(m_all[e], m_one[0])
        _, R1 = element_frames(xi[:1], xj[:1], v[:1])
        np.testing.assert_array_equal(R1[0], R[0])
    assert lengths.shape == (n,)


# --------------------------------------------------------------------------------------------
# one-element cantilever statics (node 1 clamped)
# --------------------------------------------------------------------------------------------

P, M_END, T_END = 1.3e3, 2.1e2, 0.7e2


def _load(dof: int, value: float) -> NDArray[np.float64]:
    f = np.zeros(6)
    f[dof - 6] = value
    return f


@pytest.mark.parametrize(
    ("dof", "load", "expected"),
    [
        # Roark's Formulas, 7th ed., Table 8.1: end force PL³/3EI, PL²/2EI; end moment ML²/2EI,
        # ML/EI. x-y plane: r_z = +dv/dx. x-z plane: r_y = -dw/dx.
        (7, P, {7: P * L0**3 / (3 * E * IZ), 11: P * L0**2 / (2 * E * IZ)}),
        (8, P, {8: P * L0**3 / (3 * E * IY), 10: -P * L0**2 / (2 * E * IY)}),
        (11, M_END, {7: M_END * L0**2 / (2 * E * IZ), 11: M_END * L0 / (E * IZ)}),
        (10, M_END, {8: -M_END * L0**2 / (2 * E * IY), 10: M_END * L0 / (E * IY)}),
        # uniform bar: twist TL/GJ, elongation PL/EA (Gere, Mechanics of Materials, chs. 2-3)
        (9, T_END, {9: T_END * L0 / (G * J)}),
        (6, P, {6: P * L0 / (E * A)}),
    ],
)
def test_euler_bernoulli_cantilever_tip_response(
    dof: int, load: float, expected: dict[int, float]
) -> None:
    u = cantilever_tip(stiffness()[0], _load(dof, load))
    for d, value in expected.items():
        assert u[d - 6] == pytest.approx(value, rel=1e-10)
    others = [d for d in range(6, 12) if d not in expected]
    assert np.all(np.abs(u[[d - 6 for d in others]]) <= 1e-12 * max(abs(x) for x in u))


@pytest.mark.parametrize(
    ("dof", "rot_dof", "inertia", "As", "rot_sign"),
    [(7, 11, IZ, ASY, 1.0), (8, 10, IY, ASZ, -1.0)],
)
def test_timoshenko_cantilever_tip_response(
    dof: int, rot_dof: int, inertia: float, As: float, rot_sign: float
) -> None:
    # Timoshenko cantilever under end force: PL³/3EI + PL/(κGA), section rotation PL²/2EI
    # (Przemieniecki's element is exact for end loads; shear strain V/(κGA) integrated)
    u = cantilever_tip(stiffness(theory="timoshenko")[0], _load(dof, P))
    shear = P * L0 / (G * As)
    bending = P * L0**3 / (3 * E * inertia)
    assert shear > 0.03 * bending  # the shear term is far above the tolerance
    assert u[dof - 6] == pytest.approx(bending + shear, rel=1e-10)
    assert u[rot_dof - 6] == pytest.approx(rot_sign * P * L0**2 / (2 * E * inertia), rel=1e-10)


def test_timoshenko_cantilever_at_a_rotated_orientation() -> None:
    xi = np.array([0.3, -1.2, 0.5])
    axis = np.array([1.0, 2.0, -0.5])
    xj = xi + L0 * axis / np.linalg.norm(axis)
    vecxz = np.array([0.2, 0.1, 1.0])
    lengths, R = element_frames(xi[None], xj[None], vecxz[None])
    kg = to_global(stiffness(lengths, "timoshenko"), R)[0]
    for local_dir, inertia, As in ((1, IZ, ASY), (2, IY, ASZ)):
        f = np.zeros(6)
        f[:3] = P * R[0][local_dir]  # global force along local y or z
        u = cantilever_tip(kg, f)
        u_local = R[0] @ u[:3]
        # PL³/3EI + PL/(κGA) along the load, nothing across it or along the axis
        expected = P * L0**3 / (3 * E * inertia) + P * L0 / (G * As)
        assert u_local[local_dir] == pytest.approx(expected, rel=1e-10)
        assert np.abs(np.delete(u_local, local_dir)).max() <= 1e-10 * expected


def test_tip_rotation_signs() -> None:
    # right-handed local frame: +Fz bends the tip towards +z, so r_y = -dw/dx < 0;
    # +Fy bends it towards +y, so r_z = +dv/dx > 0
    for theory in THEORIES:
        k = stiffness(theory=theory)[0]
        u_z = cantilever_tip(k, _load(8, P))
        u_y = cantilever_tip(k, _load(7, P))
        assert u_z[8 - 6] > 0.0
        assert u_z[10 - 6] < 0.0
        assert u_y[7 - 6] > 0.0
        assert u_y[11 - 6] > 0.0


# --------------------------------------------------------------------------------------------
# mass
# --------------------------------------------------------------------------------------------


def test_euler_bernoulli_consistent_mass_is_the_hermite_matrix() -> None:
    # Przemieniecki §11.7: ρAL/420 [[156, 22L, 54, -13L], [22L, 4L², 13L, -3L²], ...] in
    # (v, θ = dv/dx); axial ρAL/6 [[2, 1], [1, 2]]; torsion ρ Ip L/6 [[2, 1], [1, 2]]
    L = L0
    hermite = (
        RHO
        * A
        * L
        / 420
        * np.array(
            [
                [156, 22 * L, 54, -13 * L],
                [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                [54, 13 * L, 156, -22 * L],
                [-13 * L, -3 * L**2, -22 * L, 4 * L**2],
            ]
        )
    )
    m = mass(L, "euler-bernoulli", "consistent")[0]
    np.testing.assert_allclose(planar(m, "xy"), hermite, rtol=1e-14)
    np.testing.assert_allclose(planar(m, "xz"), hermite, rtol=1e-14)
    np.testing.assert_allclose(
        m[np.ix_((0, 6), (0, 6))], RHO * A * L / 6 * np.array([[2, 1], [1, 2]])
    )
    np.testing.assert_allclose(
        m[np.ix_((3, 9), (3, 9))], RHO * IP * L / 6 * np.array([[2, 1], [1, 2]])
    )
    # no coupling between the four sub-problems
    groups = [(0, 6), (3, 9), XY, XZ]
    for g1, g2 in itertools.combinations(groups, 2):
        assert np.all(m[np.ix_(g1, g2)] == 0.0)


def _interdependent_matrices(
    L: float, EI: float, kGA: float, rhoA: float, rhoI: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mass and stiffness of the interdependent-interpolation element, by quadrature.

    The shape functions are the exact homogeneous solution of the static Timoshenko
    equations EI θ'' + κGA (w' − θ) = 0, (κGA (w' − θ))' = 0 (Friedman & Kosmatka 1993, §2):
    w = a0 + a1 x + a2 x² + a3 x³, θ = a1 + 6 EI a3/κGA + 2 a2 x + 3 a3 x². M and K follow
    from ∫ ρA w² + ρI θ² and ∫ EI θ'² + κGA (w' − θ)² with 5-point Gauss–Legendre (exact).
    """
    c = 6 * EI / kGA

    def fields(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        one = np.ones_like(x)
        w = np.stack([one, x, x**2, x**3])
        th = np.stack([0 * x, one, 2 * x, 3 * x**2 + c])
        dth = np.stack([0 * x, 0 * x, 2 * one, 6 * x])
        gam = np.stack([0 * x, 0 * x, 0 * x, -c * one])  # w' - θ
        return w, th, dth, gam

    ends = np.array([0.0, L])
    w_e, th_e, _, _ = fields(ends)
    # DOFs (w1, θ1, w2, θ2) in terms of the coefficients a
    C = np.array([w_e[:, 0], th_e[:, 0], w_e[:, 1], th_e[:, 1]])
    Cinv = np.linalg.inv(C)
    xg, wg = np.polynomial.legendre.leggauss(5)
    x = 0.5 * L * (xg + 1)
    wq = 0.5 * L * wg
    w, th, dth, gam = (Cinv.T @ f for f in fields(x))
    Mq = rhoA * (w * wq) @ w.T + rhoI * (th * wq) @ th.T
    Kq = EI * (dth * wq) @ dth.T + kGA * (gam * wq) @ gam.T
    return Mq, Kq


def test_timoshenko_consistent_mass_and_stiffness_match_interdependent_interpolation() -> None:
    m = mass(L0, "timoshenko", "consistent")[0]
    k = stiffness(L0, "timoshenko")[0]
    for plane, inertia, As in (("xy", IZ, ASY), ("xz", IY, ASZ)):
        Mq, Kq = _interdependent_matrices(L0, E * inertia, G * As, RHO * A, RHO * inertia)
        np.testing.assert_allclose(planar(m, plane), Mq, rtol=1e-11, atol=1e-12 * np.abs(Mq).max())
        np.testing.assert_allclose(planar(k, plane), Kq, rtol=1e-11, atol=1e-12 * np.abs(Kq).max())


def test_timoshenko_consistent_mass_tends_to_euler_bernoulli_plus_rotary_inertia() -> None:
    # Φ → 0 (G → ∞): Hermite translational mass + the classical rotary-inertia matrix
    # ρI/(30L) [[36, 3L, -36, 3L], [3L, 4L², -3L, -L²], [-36, -3L, 36, -3L], [3L, -L², -3L, 4L²]]
    # (Przemieniecki §11.7, "rotatory inertia")
    L = L0
    m_t = mass(L, "timoshenko", "consistent", g=G * 1e9)[0]
    m_eb = mass(L, "euler-bernoulli", "consistent")[0]
    rot = np.array(
        [
            [36, 3 * L, -36, 3 * L],
            [3 * L, 4 * L**2, -3 * L, -(L**2)],
            [-36, -3 * L, 36, -3 * L],
            [3 * L, -(L**2), -3 * L, 4 * L**2],
        ]
    ) / (30 * L)
    expected = m_eb.copy()
    expected[np.ix_(XY, XY)] += RHO * IZ * rot
    expected[np.ix_(XZ, XZ)] += RHO * IY * (XZ_SIGNS[:, None] * rot * XZ_SIGNS[None, :])
    np.testing.assert_allclose(m_t, expected, rtol=1e-7, atol=1e-7 * np.abs(expected).max())
    # and at the actual G the shear correction is visible (guards against Φ being ignored)
    assert (
        np.abs(mass(L, "timoshenko", "consistent")[0] - expected).max()
        > 1e-3 * np.abs(expected).max()
    )


@pytest.mark.parametrize(("theory", "kind", "rotary"), MASS_VARIANTS)
def test_free_free_mass_is_positive_semidefinite(
    theory: BeamTheory, kind: MassType, rotary: bool
) -> None:
    m = mass(L0, theory, kind, rotary)[0]
    eig = np.linalg.eigvalsh(m)
    assert eig.min() >= -1e-14 * eig.max()
    if kind == "consistent" or rotary:
        assert eig.min() > 0.0  # positive definite unless rotations are massless
    else:
        assert np.count_nonzero(eig <= 1e-14 * eig.max()) == 6


@pytest.mark.parametrize("theory", THEORIES)
def test_lumped_mass_entries(theory: BeamTheory) -> None:
    L = L0
    m = mass(L, theory, "lumped", True)[0]
    half = RHO * A * L / 2
    arm = RHO * A * (L / 2) ** 3 / 3  # half-element about its end node: m (L/2)²/3
    expected = np.array(
        [half, half, half, RHO * IP * L / 2, arm + RHO * IY * L / 2, arm + RHO * IZ * L / 2] * 2
    )
    np.testing.assert_allclose(m, np.diag(expected), rtol=1e-15, atol=0)
    m0 = mass(L, theory, "lumped", False)[0]
    rot = [3, 4, 5, 9, 10, 11]
    assert np.all(m0[rot, :] == 0.0)
    assert np.all(m0[:, rot] == 0.0)
    np.testing.assert_allclose(np.diag(m0)[[0, 1, 2, 6, 7, 8]], half, rtol=1e-15)


def test_consistent_mass_ignores_rotary_flag() -> None:
    for theory in THEORIES:
        np.testing.assert_array_equal(
            mass(L0, theory, "consistent", True), mass(L0, theory, "consistent", False)
        )
