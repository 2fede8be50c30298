"""Scene -> mesh -> constraints -> K, M: statics, frequencies, hinges, guides, invariances.

Every reference value is an analytic formula from modalink.validation.beams (cited there) or a
closed form derived in the test's comment.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse.linalg as spla
from builders import (
    cantilever,
    element,
    guide,
    header,
    hinge,
    nodes_table,
    rotation_matrix,
    support,
    vec,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from modalink import parse_scene
from modalink.exceptions import SingularSystemError
from modalink.scene.sections import rectangle
from modalink.validation import beams
from modalink.validation.inertia import certified_eigenvalues

E, NU, RHO = 2.0e11, 0.3, 7850.0
G = E / (2 * (1 + NU))
W, H = 0.01, 0.02
SEC = rectangle(W, H)


def static(text: str, node: int, force=(0, 0, 0), moment=(0, 0, 0), read: int | None = None):
    """Solve K q = Tᵀ R for a load at ``node``; return the six global displacements of ``read``
    (default: the loaded node)."""
    text += f"[[loads]]\nnode = {node}\nforce = {vec(force)}\nmoment = {vec(moment)}\n"
    config = parse_scene(text).at()
    mats = config.matrices()
    r = mats.T.T @ config.nodal_load(0.0)
    q = spla.spsolve(mats.K.tocsc(), r)
    u = mats.T @ q
    k = config.mesh.index(node if read is None else read)
    return u[6 * k : 6 * k + 6]


def frequencies(text: str, count: int) -> np.ndarray:
    mats = parse_scene(text).at().matrices()
    w = scipy.linalg.eigh(mats.K.toarray(), mats.M.toarray(), eigvals_only=True)
    return np.sqrt(w[:count])


# ------------------------------------------------------------------------------------ statics


@pytest.mark.parametrize("n", [1, 3])
def test_cantilever_statics_euler_bernoulli(n):
    L, P, Mo, Tq = 0.7, 120.0, 15.0, 4.0
    text = cantilever(L, n)  # along x, vecxz default = global Z: local z = Z (height 0.02)
    iy, iz = SEC["Iy"], SEC["Iz"]
    # End force along z: bending about y (Iy). Roark: w = PL^3/3EI, |slope| = PL^2/2EI,
    # r_y = -dw/dx for a beam along +x.
    tip = beams.cantilever_tip_force(P, E, iy, L)
    u = static(text, 2, force=(0, 0, P))
    assert u[2] == pytest.approx(tip.deflection, rel=1e-10)
    assert u[4] == pytest.approx(-tip.rotation, rel=1e-10)
    # End force along y: bending about z (Iz), r_z = +dv/dx.
    tip = beams.cantilever_tip_force(P, E, iz, L)
    u = static(text, 2, force=(0, P, 0))
    assert u[1] == pytest.approx(tip.deflection, rel=1e-10)
    assert u[5] == pytest.approx(tip.rotation, rel=1e-10)
    # End moment about z: v = ML^2/2EI, r_z = ML/EI (Roark).
    tip = beams.cantilever_tip_moment(Mo, E, iz, L)
    u = static(text, 2, moment=(0, 0, Mo))
    assert u[1] == pytest.approx(tip.deflection, rel=1e-10)
    assert u[5] == pytest.approx(tip.rotation, rel=1e-10)
    # Torque: TL/GJ with the exact Saint-Venant J; axial PL/EA.
    u = static(text, 2, moment=(Tq, 0, 0))
    assert u[3] == pytest.approx(beams.cantilever_tip_torque(Tq, G, SEC["J"], L), rel=1e-10)
    u = static(text, 2, force=(P, 0, 0))
    assert u[0] == pytest.approx(beams.cantilever_tip_axial(P, E, SEC["A"], L), rel=1e-10)


@pytest.mark.parametrize("n", [1, 4])
def test_cantilever_tip_deflection_timoshenko(n):
    L, P = 0.05, 300.0  # short: shear deflection is a large part
    text = cantilever(L, n, beam_theory="timoshenko")
    # Timoshenko tip deflection PL^3/3EI + PL/(kappa G A), kappa A = 5/6 A (rectangle).
    tip = beams.cantilever_tip_force(P, E, SEC["Iy"], L, G=G, kappa_A=SEC["shear_area_z"])
    u = static(text, 2, force=(0, 0, P))
    assert u[2] == pytest.approx(tip.deflection, rel=1e-10)
    shear = P * L / (G * SEC["shear_area_z"])
    assert shear / tip.deflection > 0.05  # the check is not dominated by bending alone


def test_skew_cantilever_statics_match_formula():
    # A cantilever along a skew direction loaded perpendicular to it, in its local z.
    d = np.array([1.0, 2.0, -0.5])
    d /= np.linalg.norm(d)
    vz = np.cross(d, [0.0, 0.0, 1.0])
    vz /= np.linalg.norm(vz)
    L, P = 0.4, 50.0
    text = cantilever(L, 2, direction=d, vecxz=vz)
    u = static(text, 2, force=P * vz)
    # PL^3/3EI about the local y axis (local z = vz carries the 0.02 m height).
    tip = beams.cantilever_tip_force(P, E, SEC["Iy"], L)
    assert float(u[:3] @ vz) == pytest.approx(tip.deflection, rel=1e-10)
    assert np.linalg.norm(u[:3] - (u[:3] @ vz) * vz) < 1e-12 * tip.deflection


# -------------------------------------------------------------------------------- frequencies


def test_cantilever_frequencies_converge_at_rate_four():
    L = 0.5
    iy = SEC["Iy"]
    # Bending in the x-z plane (about local y, Iy): Euler-Bernoulli roots of
    # cos(bL)cosh(bL) = -1, solved in modalink.validation.beams.
    exact = beams.euler_bernoulli_frequencies("clamped-free", 3, E, iy, RHO, SEC["A"], L)
    ns = [2, 4, 8, 16]
    errs = []
    for n in ns:
        text = cantilever(L, n, vecxz=(0, 0, 1))
        mats = parse_scene(text).at().matrices()
        # keep only the x-z bending DOFs (uz, ry) to isolate that family
        labels = mats.dofmap.labels
        keep = [k for k, (_, lab) in enumerate(labels) if lab in ("uz", "ry")]
        K = mats.K.toarray()[np.ix_(keep, keep)]
        M = mats.M.toarray()[np.ix_(keep, keep)]
        w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[:3])
        errs.append(np.abs(w - exact) / exact)
    errs = np.array(errs)
    assert np.all(errs[-1] < 1e-4)
    for mode in range(3):
        rate = np.polyfit(np.log(1.0 / np.array(ns[1:])), np.log(errs[1:, mode]), 1)[0]
        assert 3.6 < rate < 4.4, (mode, rate)


def test_rectangle_torsion_frequency():
    # f_k = (2k-1)/(4L) sqrt(GJ/(rho Ip)) with the exact Saint-Venant J and Ip = Iy + Iz.
    L = 0.3
    exact = beams.torsion_frequencies_clamped_free(2, G, SEC["J"], RHO, SEC["Ip"], L)
    errs = []
    ns = [16, 32, 64]
    for n in ns:
        mats = parse_scene(cantilever(L, n)).at().matrices()
        keep = [k for k, (_, lab) in enumerate(mats.dofmap.labels) if lab == "rx"]
        K = mats.K.toarray()[np.ix_(keep, keep)]
        M = mats.M.toarray()[np.ix_(keep, keep)]
        w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[:2])
        errs.append(np.abs(w - exact) / exact)
    errs = np.array(errs)
    assert errs[-1, 0] < 1e-4
    # linear torsion elements with consistent mass converge at order 2
    rate = np.polyfit(np.log(1.0 / np.array(ns)), np.log(errs[:, 0]), 1)[0]
    assert 1.8 < rate < 2.2


def test_short_timoshenko_beam_matches_frequency_equation():
    H_ = 0.02
    L = 2 * H_  # L/h = 2
    text = cantilever(L, 48, beam_theory="timoshenko", vecxz=(0, 0, 1))
    mats = parse_scene(text).at().matrices()
    keep = [k for k, (_, lab) in enumerate(mats.dofmap.labels) if lab in ("uz", "ry")]
    K = mats.K.toarray()[np.ix_(keep, keep)]
    M = mats.M.toarray()[np.ix_(keep, keep)]
    w = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[:2])
    # Timoshenko cantilever frequency equation (Huang 1961), kappa A = 5/6 A.
    exact = beams.timoshenko_frequencies_clamped_free(
        2, E, G, RHO, SEC["A"], SEC["Iy"], SEC["shear_area_z"], L
    )
    np.testing.assert_allclose(w, exact, rtol=2e-4)
    eb = beams.euler_bernoulli_frequencies("clamped-free", 2, E, SEC["Iy"], RHO, SEC["A"], L)
    assert np.all(w < 0.9 * eb)  # shear and rotary inertia lower the frequencies markedly


def test_lumped_mass_carries_rho_a_l():
    L = 0.8
    for mass, ri in (("lumped", True), ("lumped", False), ("consistent", True)):
        text = cantilever(L, 5, mass=mass, rotary_inertia=ri)
        mats = parse_scene(text).at().matrices()
        # rho A L of the whole beam, the clamped half-element mass included
        assert mats.total_mass() == pytest.approx(RHO * SEC["A"] * L, rel=1e-12)
        if mass == "lumped" and not ri:
            assert mats.massless_dofs == 3 * 5  # every free rotation is massless


# ------------------------------------------------------------------------------------- hinges


def _clamped_clamped_with_hinge(axis=(0.0, 1.0, 0.0), rot=None, n_half=2):
    L = 1.0
    R = np.eye(3) if rot is None else rot
    coords = {1: (0, 0, 0), 2: (L / 2, 0, 0), 3: (L, 0, 0)}
    coords = {k: tuple(R @ np.asarray(v, float)) for k, v in coords.items()}
    vz = R @ np.array([0.0, 0.0, 1.0])
    text = header() + nodes_table(coords)
    text += element(1, 1, 2, vecxz=vz, subdivide=n_half) + element(
        2, 2, 3, vecxz=vz, subdivide=n_half
    )
    text += support(1) + support(3) + hinge(2, R @ np.asarray(axis), [2])
    return text, R


def test_mid_span_hinge_static_deflection():
    # Clamped-clamped beam, hinge at mid-span releasing bending about y, central load P.
    # By symmetry each half is a cantilever of length L/2 carrying P/2 at the hinge:
    # w = (P/2)(L/2)^3 / (3 E Iy) = P L^3 / (48 E Iy). Without the hinge it is PL^3/(192 EI).
    P = 200.0
    text, _ = _clamped_clamped_with_hinge()
    u = static(text, 2, force=(0, 0, P))
    assert u[2] == pytest.approx(P * 1.0**3 / (48 * E * SEC["Iy"]), rel=1e-10)
    # The y-bending released, z-bending (force along y) still continuous: PL^3/(192 E Iz)
    u = static(text, 2, force=(0, P, 0))
    assert u[1] == pytest.approx(P / (192 * E * SEC["Iz"]), rel=1e-10)


def test_skew_hinge_equals_rotated_model():
    R = rotation_matrix((1.0, -2.0, 0.7), 0.9)
    text0, _ = _clamped_clamped_with_hinge()
    text1, _ = _clamped_clamped_with_hinge(rot=R)
    f0 = frequencies(text0, 8)
    f1 = frequencies(text1, 8)
    np.testing.assert_allclose(f1, f0, rtol=1e-9)
    P = np.array([0.0, 30.0, 200.0])
    u0 = static(text0, 2, force=P)
    u1 = static(text1, 2, force=R @ P)
    np.testing.assert_allclose(u1[:3], R @ u0[:3], rtol=1e-9, atol=1e-12 * np.abs(u0).max())


def test_guide_along_skew_direction_equals_rotated_support():
    # A beam clamped at node 1 whose far end may only slide along the beam axis.
    # Model A: along x with a guide along x. Model B: the same rotated by R, guide along R x.
    def model(R):
        coords = {1: (0, 0, 0), 2: tuple(R @ np.array([0.6, 0.0, 0.0]))}
        text = header() + nodes_table(coords)
        text += element(1, 1, 2, vecxz=R @ np.array([0.0, 0.0, 1.0]), subdivide=4)
        text += support(1) + guide(2, R @ np.array([1.0, 0.0, 0.0]))
        return text

    R = rotation_matrix((0.3, 1.0, -0.4), 1.2)
    np.testing.assert_allclose(
        frequencies(model(R), 8), frequencies(model(np.eye(3)), 8), rtol=1e-9
    )
    # The guided end of model A under a transverse force: the support fixes uy, uz but not
    # rotations, so a guide and a support on (uy, uz) must give identical stiffness.
    coords = {1: (0, 0, 0), 2: (0.6, 0.0, 0.0)}
    text_s = header() + nodes_table(coords) + element(1, 1, 2, subdivide=4)
    text_s += support(1) + support(2, ["uy", "uz"])
    np.testing.assert_allclose(frequencies(text_s, 8), frequencies(model(np.eye(3)), 8), rtol=1e-12)


# ------------------------------------------------------------------------------- invariance


def _frame(R):
    """A bent 3-D bar with a hinge, clamped at one end and guided at the other."""
    pts = {1: (0, 0, 0), 2: (0.3, 0, 0), 3: (0.3, 0.2, 0.1), 4: (0.3, 0.4, 0.0)}
    coords = {k: tuple(R @ np.asarray(v, float)) for k, v in pts.items()}
    text = header() + nodes_table(coords)
    text += element(1, 1, 2, vecxz=R @ np.array([0, 0, 1.0]), subdivide=2)
    text += element(2, 2, 3, vecxz=R @ np.array([1.0, 0, 0]), subdivide=2)
    text += element(3, 3, 4, vecxz=R @ np.array([1.0, 0, 0]))
    text += (
        support(1) + hinge(3, R @ np.array([1.0, 0, 0]), [3]) + guide(4, R @ np.array([0, 1.0, 0]))
    )
    return text


@settings(max_examples=15, deadline=None)
@given(
    axis=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda a: np.linalg.norm(a) > 0.1),
    angle=st.floats(-math.pi, math.pi),
)
def test_rigid_rotation_leaves_frequencies_unchanged(axis, angle):
    R = rotation_matrix(axis, angle)
    np.testing.assert_allclose(
        frequencies(_frame(R), 10), frequencies(_frame(np.eye(3)), 10), rtol=1e-9
    )


# ---------------------------------------------------------------------------- singular models


def test_missing_support_is_described():
    text = header() + nodes_table({1: (0, 0, 0), 2: (1, 0, 0)}) + element(1, 1, 2)
    text += support(1, ["ux", "uy", "uz", "rx", "rz"])  # ry left free: a pin about y
    with pytest.raises(
        SingularSystemError, match=r"node(s)? 1.*rotate about \[0, 1, 0\] at node 1"
    ):
        parse_scene(text).at().check()


def test_free_hinge_is_a_mechanism():
    # Two collinear bars, clamped at node 1, with a hinge at node 2 and nothing at node 3:
    # bar 2 rotates about z at node 2 with no stiffness.
    text = header() + nodes_table({1: (0, 0, 0), 2: (1, 0, 0), 3: (2, 0, 0)})
    text += element(1, 1, 2) + element(2, 2, 3) + support(1) + hinge(2, (0, 0, 1), [2])
    with pytest.raises(SingularSystemError, match=r"rotate about \[0, 0, 1\] at node 2") as info:
        parse_scene(text).at().matrices()
    assert info.value.null_vectors.shape[0] == 1


def test_fine_mesh_is_not_flagged_singular():
    # 2000 elements in one cantilever: K's condition number ~ n^4 ~ 1e13, yet not singular.
    parse_scene(cantilever(1.0, 2000)).at().check()


# -------------------------------------------------------------------- rigid links and masses


def test_rigid_link_transmits_force_and_moment():
    # Node 3 follows node 2 rigidly at offset d. A force F at node 3 is statically the force F
    # plus the moment d x F at node 2, and u_3 = u_2 + theta_2 x d (rigid-body kinematics).
    d = np.array([0.05, 0.1, -0.02])
    coords = {1: (0, 0, 0), 2: (0.5, 0, 0), 3: tuple(np.array([0.5, 0, 0]) + d)}
    base = header() + nodes_table(coords) + element(1, 1, 2, subdivide=3) + support(1)
    linked = base + "[[rigid_links]]\nmaster = 2\nslave = 3\n"
    F = np.array([10.0, -20.0, 35.0])
    u_slave = static(linked, 3, force=F)
    u_master = static(linked, 3, force=F, read=2)
    # reference without the link: node 2 loaded by F and d x F
    text = header() + nodes_table({1: (0, 0, 0), 2: (0.5, 0, 0)}) + element(1, 1, 2, subdivide=3)
    text += support(1)
    u_ref = static(text, 2, force=F, moment=np.cross(d, F))
    np.testing.assert_allclose(u_master, u_ref, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(u_slave[:3], u_ref[:3] + np.cross(u_ref[3:], d), rtol=1e-10)
    np.testing.assert_allclose(u_slave[3:], u_ref[3:], rtol=1e-10)


def test_tip_mass_on_light_cantilever():
    # A light cantilever (beam mass m_b = 1e-4 of the 5 kg tip mass): Rayleigh's estimate
    # omega^2 = (3EI/L^3) / (m_tip + 33/140 m_b) (Blevins, Formulas for Natural Frequency and
    # Mode Shape, Table 8-1 case 'cantilever with end mass'), exact to O((m_b/m_tip)^2).
    L, m_tip = 0.4, 5.0
    rho = 1e-4 * m_tip / (SEC["A"] * L)
    light = {"E": E, "nu": NU, "rho": rho}
    text = header(material=light) + nodes_table({1: (0, 0, 0), 2: (L, 0, 0)})
    text += element(1, 1, 2, subdivide=4) + support(1)
    text += f"[[masses]]\nnode = 2\nmass = {m_tip}\n"
    # The beam's own modes are ~8e9 times stiffer than the tip-mass mode, so a dense eigh is
    # good only to eps * lambda_max / lambda_1 = 1.8e-6 here (it was 4.8e-7 off on lambda_1, by
    # an amount that depends on the BLAS kernel): it only seeds the reference, the eigenvalue
    # certified by 50-digit Sturm bisection (modalink.validation.inertia) to 1e-12.
    mats = parse_scene(text).at().matrices()
    lam, _ = certified_eigenvalues(mats.K, mats.M, frequencies(text, 1) ** 2, rtol=1e-12)
    k_bend = 3 * E * SEC["Iz"] / L**3  # weak axis: bending about z (width 0.01 along y)
    m_beam = rho * SEC["A"] * L
    # Rayleigh's error O((m_b/m_tip)^2) = 1e-8 sets the tolerance (10x); measured 8e-12
    rayleigh = math.sqrt(k_bend / (m_tip + 33 / 140 * m_beam))
    assert math.sqrt(lam[0]) == pytest.approx(rayleigh, rel=1e-7)
