"""Element end forces and extreme-fibre stresses against closed forms and equilibrium.

References (``modalink.validation.beams``): the cantilever's internal forces by statics and
the extreme-fibre stress of a rectangle and a round section (Gere & Goodno, *Mechanics of
Materials*); the fixed–fixed beam under a point load (Roark's *Formulas for Stress and
Strain*, Table 8.1); the three-hinged portal frame (Hibbeler, *Structural Analysis*).

Tolerance of the closed-form checks, 1e-10 relative to the load's scale: the Euler–Bernoulli
element is exact for members loaded at their ends (its stiffness is the exact one of such a
member), and every load here is nodal, so the end forces carry only the round-off of the solve
and of the products ``k Λ u`` (measured: at most 6e-13 of the load's scale, on the slender
skewed cantilever; 1e-16 on the fixed–fixed beam, 9e-14 on the portal); 1e-10 leaves more
than two orders of magnitude for other machines' BLAS.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from builders import element, header, hinge, nodes_table, support, vec

import modalink
from modalink.analyses.stresses import (
    StressRecovery,
    modal_stresses,
    static_stresses,
)
from modalink.elements import beam
from modalink.elements.forces import end_forces, section_forces
from modalink.exceptions import InputError
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time import LinearSystem, ModalSuperposition, Newmark
from modalink.validation.beams import (
    cantilever_section_forces,
    fixed_fixed_point_load,
    rectangle_extreme_stress,
    round_extreme_stress,
    three_hinged_portal_lateral,
)

REPO = Path(__file__).resolve().parents[1]
#: closed forms: round-off only (module docstring)
CLOSED = 1e-10
WIDTH, HEIGHT = 0.01, 0.02
PORTAL_B, PORTAL_H = 0.2, 0.3


def load(node: int, force=(0.0, 0.0, 0.0), moment=(0.0, 0.0, 0.0)) -> str:
    return f"[[loads]]\nnode = {node}\nforce = {vec(force)}\nmoment = {vec(moment)}\n"


def no_gravity(text: str) -> str:
    return text.replace("[model]\n", "[model]\ngravity = [0.0, 0.0, 0.0]\n", 1)


def round_section(text: str, shape: str) -> str:
    """Replace the rectangle ``bar`` of :func:`builders.header` by a circle or a tube."""
    rect = f'shape = "rectangle"\nwidth = {WIDTH!r}\nheight = {HEIGHT!r}\n'
    new = (
        'shape = "circle"\ndiameter = 0.03\n'
        if shape == "circle"
        else 'shape = "tube"\nouter_diameter = 0.05\nthickness = 0.004\n'
    )
    assert rect in text
    return text.replace(rect, new)


def free_body(points, forces, moments, cut):
    """Section resultant at ``cut`` from the forces on the part before it (global axes).

    The part before the cut is in equilibrium under the external forces on it and the
    resultant ``S`` that the part beyond applies, so ``S = −Σ F`` and
    ``M_S = −Σ [(x_k − cut) × F_k + C_k]``.
    """
    f = -np.sum(forces, axis=0)
    m = -np.sum(np.cross(np.asarray(points) - cut, forces) + np.asarray(moments), axis=0)
    return f, m


def frames(config):
    mesh = config.mesh
    _, R = beam.element_frames(
        mesh.coords[mesh.conn[:, 0]], mesh.coords[mesh.conn[:, 1]], mesh.vecxz
    )
    return R


# ------------------------------------------------------------------------------- cantilever


@pytest.mark.parametrize(
    ("shape", "theory"),
    [
        ("rectangle", "euler-bernoulli"),
        ("circle", "euler-bernoulli"),
        ("tube", "euler-bernoulli"),
        ("rectangle", "timoshenko"),
    ],
)
def test_cantilever_tip_load_end_forces_and_root_stress_equal_statics(shape, theory):
    """A skewed 4-element cantilever under a general tip force and moment: N, V, T, M at every
    element end equal statics (a cantilever is statically determinate, so for the Timoshenko
    element too); the largest |σ| is at the root and equals the closed form."""
    d = np.array([1.0, 2.0, -0.5])
    d /= np.linalg.norm(d)
    length = 1.3
    vecxz = (0.3, -0.2, 1.0)
    force, moment = (35.0, -120.0, 80.0), (4.0, -6.0, 9.0)
    text = header(beam_theory=theory) + nodes_table({1: (0.0, 0.0, 0.0), 2: tuple(length * d)})
    text += element(1, 1, 2, vecxz=vecxz, subdivide=4) + support(1) + load(2, force, moment)
    if shape != "rectangle":
        text = round_section(text, shape)
    scene = modalink.parse_scene(no_gravity(text))
    config = scene.at()
    st = static_stresses(config)
    R = frames(config)
    assert np.allclose(R, R[0])  # one straight member: every piece has the frame of the whole
    f_loc, m_loc = R[0] @ np.array(force), R[0] @ np.array(moment)
    sections = section_forces(st.end_forces)  # (E, 2, 6)
    lengths = config.mesh.lengths()
    x = np.concatenate([[0.0], np.cumsum(lengths)])
    scale = np.linalg.norm(force) * length + np.linalg.norm(moment)
    for e in range(4):
        for end in (0, 1):
            ref = cantilever_section_forces(
                tuple(f_loc), tuple(m_loc), length, min(float(x[e + end]), length)
            )
            np.testing.assert_allclose(sections[e, end], ref, rtol=0.0, atol=CLOSED * scale)

    root = cantilever_section_forces(tuple(f_loc), tuple(m_loc), length, 0.0)
    if shape == "rectangle":
        expected = rectangle_extreme_stress(root.N, root.My, root.Mz, WIDTH, HEIGHT)
    elif shape == "circle":
        expected = round_extreme_stress(root.N, root.My, root.Mz, 0.03)
    else:
        expected = round_extreme_stress(root.N, root.My, root.Mz, 0.05, 0.004)
    s = st.stresses
    assert s.end[0] == 1  # the root is end 1 of the first piece
    assert int(np.argmax(np.abs(s.sigma))) == 0
    assert abs(abs(s.sigma[0]) - expected) <= CLOSED * expected
    # the fibre reported gives the same stress by the section formula
    sec = scene.sections["bar"]
    n_, my, mz = sections[0, 0, 0], sections[0, 0, 4], sections[0, 0, 5]
    at_fibre = n_ / sec.A + my * s.z[0] / sec.Iy - mz * s.y[0] / sec.Iz
    assert abs(at_fibre - s.sigma[0]) <= CLOSED * expected


# --------------------------------------------------------------------------------- fixed-fixed


def test_fixed_fixed_mid_span_load_moments_pl_over_8_and_shear_p_over_2():
    """Fixed–fixed beam, point load P at mid-span: M = PL/8 hogging at the ends, PL/8 sagging
    under the load, V = P/2 (Roark Table 8.1), in the vector sign convention of
    modalink.elements.forces (M_y > 0 stretches the +z fibres: hogging for a load along −z)."""
    span, P = 2.0, 500.0
    text = header() + nodes_table({1: (0.0, 0.0, 0.0), 2: (span, 0.0, 0.0), 3: (span / 2, 0, 0)})
    text += element(1, 1, 3, subdivide=2) + element(2, 3, 2, subdivide=2)
    text += support(1) + support(2) + load(3, (0.0, 0.0, -P))
    scene = modalink.parse_scene(no_gravity(text))
    st = static_stresses(scene.at())
    ref = fixed_fixed_point_load(P, span, span / 2)
    assert math.isclose(ref.M_left, P * span / 8)
    assert math.isclose(ref.R_left, P / 2)
    s = section_forces(st.end_forces)
    order = np.argsort(scene.at().mesh.coords[scene.at().mesh.conn[:, 0], 0])
    s = s[order]  # pieces from x = 0 to x = L
    scale = P * span
    tol = CLOSED * scale
    assert abs(s[0, 0, 4] - ref.M_left) <= tol  # left end, hogging
    assert abs(s[-1, 1, 4] - ref.M_right) <= tol  # right end, hogging
    assert abs(s[1, 1, 4] + ref.M_load) <= tol  # under the load, sagging
    assert abs(s[2, 0, 4] + ref.M_load) <= tol
    np.testing.assert_allclose(s[:2, :, 2], -ref.R_left, rtol=0.0, atol=tol)  # V_z left half
    np.testing.assert_allclose(s[2:, :, 2], ref.R_right, rtol=0.0, atol=tol)
    for k in (0, 1, 3, 5):  # no axial force, no in-plane shear or moment, no twist
        assert np.max(np.abs(s[..., k])) <= tol
    # the quarter points: the moment is zero there (linear from PL/8 to −PL/8)
    assert abs(s[0, 1, 4]) <= tol
    assert abs(s[3, 0, 4]) <= tol
    sigma = rectangle_extreme_stress(0.0, ref.M_left, 0.0, WIDTH, HEIGHT)
    assert np.max(np.abs(st.stresses.sigma)) == pytest.approx(sigma, rel=CLOSED, abs=0.0)


# ------------------------------------------------------------------------------------ portal


def test_three_hinged_portal_lateral_load_equals_statics():
    """Three-hinged portal (pinned bases, crown hinge) under a lateral load at a knee: every
    element end's N, V, M equal the statics of the determinate frame (Hibbeler), the hinged
    end carries no moment about the hinge axis, and the knee stress is the closed form."""
    h, span, H = 3.0, 4.0, 1000.0
    pts = {1: (0.0, 0.0, 0.0), 2: (0.0, h, 0.0), 3: (span / 2, h, 0.0), 4: (span, h, 0.0)}
    pts[5] = (span, 0.0, 0.0)
    # a stocky section: the round-off of the solve grows with the ratio of axial to bending
    # stiffness, A L² / I (3e5 for the 1 x 2 cm bar at these lengths: 4e-11 measured)
    text = header(width=PORTAL_B, height=PORTAL_H) + nodes_table(pts)
    text += element(1, 1, 2, subdivide=2) + element(2, 2, 3) + element(3, 3, 4)
    text += element(4, 4, 5, subdivide=2)
    pinned = ["ux", "uy", "uz", "rx", "ry"]
    text += support(1, pinned) + support(5, pinned) + hinge(3, (0.0, 0.0, 1.0), [3])
    text += load(2, (H, 0.0, 0.0))
    scene = modalink.parse_scene(no_gravity(text))
    config = scene.at()
    st = static_stresses(config)
    ref = three_hinged_portal_lateral(H, h, span)
    mesh = config.mesh
    R = frames(config)
    s = section_forces(st.end_forces)
    # external forces along the chain 1 -> 2 -> 3 -> 4 -> 5: base reaction, knee load
    base = np.array(pts[1])
    reaction = np.array([ref.Hx_left, ref.Vy_left, 0.0])
    knee = np.array(pts[2])
    scale = H * h
    chain_x = {1: 0.0, 2: h, 3: h + span / 2, 4: h + span, 5: 2 * h + span}
    worst = 0.0
    for e in range(mesh.n_elements):
        for end in (0, 1):
            cut = mesh.coords[mesh.conn[e, end]]
            # distance along the chain, to know whether the knee load is before the cut
            # (at the knee itself: before the beam's first end, not the column's last)
            along = _chain_position(cut, pts, chain_x)
            pts_before, f_before = [base], [reaction]
            if along > chain_x[2] or (along == chain_x[2] and end == 0):
                pts_before.append(knee)
                f_before.append(np.array([H, 0.0, 0.0]))
            f, m = free_body(pts_before, f_before, np.zeros((len(f_before), 3)), cut)
            expected = np.concatenate([R[e] @ f, R[e] @ m])
            worst = max(worst, float(np.max(np.abs(s[e, end] - expected))))
    assert worst <= CLOSED * scale
    # the crown hinge: the element end released about z carries no moment about z
    e3 = mesh.pieces[3][0]
    assert abs(st.end_forces[e3, 5]) <= CLOSED * scale  # local z of element 3 is global z
    # the knee moment and stress
    knee_elem = mesh.pieces[1][-1]
    assert abs(abs(s[knee_elem, 1, 5]) - ref.M_knee) <= CLOSED * scale
    n_knee = s[knee_elem, 1, 0]
    assert abs(n_knee - H * h / span) <= CLOSED * H  # the left column is in tension
    # in-plane bending of a column is about its local z, along the width
    sigma = rectangle_extreme_stress(n_knee, 0.0, ref.M_knee, PORTAL_B, PORTAL_H)
    assert abs(abs(st.stresses.sigma[knee_elem]) - sigma) <= CLOSED * sigma


def _chain_position(x, pts, chain_x):
    """Arc length of the point ``x`` along the chain of nodes 1..5 (it lies on a member)."""
    for a, b in ((1, 2), (2, 3), (3, 4), (4, 5)):
        pa, pb = np.array(pts[a]), np.array(pts[b])
        seg = pb - pa
        t = float(np.dot(x - pa, seg) / np.dot(seg, seg))
        if -1e-12 <= t <= 1 + 1e-12 and np.linalg.norm(pa + t * seg - x) < 1e-12:
            return chain_x[a] + t * (chain_x[b] - chain_x[a])
    raise AssertionError(f"{x} is not on the frame")


# ------------------------------------------------------------------------------- equilibrium


def _space_frame(mass: str = "consistent") -> modalink.CheckedScene:
    """A 3-D frame of four members in different directions, clamped at two ends."""
    pts = {
        1: (0.0, 0.0, 0.0),
        2: (0.0, 0.0, 1.2),
        3: (0.9, 0.3, 1.4),
        4: (1.1, 1.0, 0.9),
        5: (1.3, 1.2, 0.0),
    }
    text = header(mass=mass) + nodes_table(pts)
    text += element(1, 1, 2, subdivide=2) + element(2, 2, 3, vecxz=(0.2, 1.0, 0.1))
    text += element(3, 3, 4, subdivide=3) + element(4, 4, 5, vecxz=(1.0, 0.0, 0.0))
    text += support(1) + support(5)
    text += load(3, (120.0, -40.0, -300.0), (5.0, 12.0, -7.0)) + load(4, (0.0, 80.0, 0.0))
    return modalink.parse_scene(text)


def test_every_element_is_in_equilibrium_and_the_nodes_balance_the_loads():
    """Each element's end forces balance (forces and moments about end 1) to round-off; the
    assembled end forces Tᵀ Σ Λᵀ f are K U, and they balance the applied loads (with gravity)
    at every free DOF."""
    scene = _space_frame()
    config = scene.at()
    st = static_stresses(config)
    f = st.end_forces
    lengths = config.mesh.lengths()
    scale = float(np.max(np.abs(f)))
    force_sum = f[:, 0:3] + f[:, 6:9]
    arm = np.zeros_like(f[:, 0:3])
    arm[:, 0] = lengths
    moment_sum = f[:, 3:6] + f[:, 9:12] + np.cross(arm, f[:, 6:9])
    # round-off of k u with entries up to EA/L u (measured 1.5e-14 of the largest end force)
    assert np.max(np.abs(force_sum)) <= 1e-11 * scale
    assert np.max(np.abs(moment_sum)) <= 1e-11 * scale
    # nodal balance: Tᵀ Σ_e Λᵀ f_e = R over the free DOFs
    mats = config.matrices()
    R_frames = frames(config)
    glob = np.einsum("eji,enj->eni", R_frames, f.reshape(-1, 4, 3)).reshape(-1, 12)
    raw = np.zeros(mats.T.shape[0])
    np.add.at(raw, config.transformation.element_dofs, glob)
    load_vec = config.load_vector(mats)
    nodal = mats.T.T @ raw
    ku = mats.K @ st.U
    # the same products in another order: round-off of |K| |U| (measured 4e-17)
    bound = float(np.max(abs(mats.K) @ np.abs(st.U)))
    assert np.max(np.abs(nodal - ku)) <= 1e-12 * bound
    # and the loads: the backward error of the solve, amplified by cancellation in K U
    # (measured 1e-11 of the largest load)
    assert np.max(np.abs(nodal - load_vec)) <= 1e-8 * np.max(np.abs(load_vec))


def test_dynamic_end_forces_of_a_mode_balance_at_every_free_dof():
    """In free vibration in mode φ (Ü = −ω² φ) the dynamic end forces k u + m ü assemble to
    (K − ω² M) φ = 0 at every free DOF; the elastic end forces alone do not (the interior
    inertia that k u leaves out)."""
    scene = _space_frame()
    config = scene.at()
    mats = config.matrices()
    modes = solve_modes(mats.K, mats.M, 3, solver="dense")
    rec = StressRecovery.for_structure(config)
    phi = modes.shapes[:, 2]
    w2 = float(modes.eigenvalues[2])
    R_frames = frames(config)

    def assembled(f):
        glob = np.einsum("eji,enj->eni", R_frames, f.reshape(-1, 4, 3)).reshape(-1, 12)
        raw = np.zeros(mats.T.shape[0])
        np.add.at(raw, config.transformation.element_dofs, glob)
        return mats.T.T @ raw

    elastic = assembled(rec.end_forces(phi))
    dynamic = assembled(rec.end_forces(phi, accelerations=-w2 * phi))
    # the eigen-residual of the certified mode (<= 1e-8 relative, docs/theory.md §3.3;
    # measured 4.7e-11)
    assert np.max(np.abs(dynamic)) <= 1e-8 * np.max(np.abs(elastic))
    assert np.max(np.abs(elastic)) > 0.1 * np.max(np.abs(mats.K @ phi))


def test_kernel_end_forces_equal_k_local_of_the_local_displacements():
    """elements.forces.end_forces is k_local (Λ u): checked against the explicit product."""
    rng = np.random.default_rng(3)
    n = 5
    xi = rng.normal(size=(n, 3))
    xj = xi + rng.normal(size=(n, 3))
    L, R = beam.element_frames(xi, xj, (0.1, 0.2, 1.0))
    k = beam.stiffness_local(L, 2e11, 8e10, 1e-4, 2e-8, 3e-8, 4e-8, 8e-5, 8e-5, "timoshenko")
    u = rng.normal(size=(n, 12))
    lam = np.zeros((n, 12, 12))
    for b in range(4):
        lam[:, 3 * b : 3 * b + 3, 3 * b : 3 * b + 3] = R
    expected = np.einsum("eab,eb->ea", k, np.einsum("eab,eb->ea", lam, u))
    got = end_forces(k, R, u)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-12 * np.max(np.abs(expected)))
    with pytest.raises(InputError, match="m_local and a_e go together"):
        end_forces(k, R, u, m_local=k)
    with pytest.raises(InputError, match="u_e must have shape"):
        end_forces(k, R, u[:, :6])


# ------------------------------------------------------------------------- modal vs direct


def test_modal_with_every_mode_gives_the_direct_stresses():
    """Fixed structure, a step load: the stresses of the modal path with every mode (Newmark
    per mode) equal the direct Newmark path's at every step, and the modal stresses combine
    linearly to the static stresses (U = Σ φ φᵀR / ω²)."""
    scene = _space_frame()
    config = scene.at()
    mats = config.matrices()
    R0 = config.load_vector(mats)
    rec = StressRecovery.for_structure(config)
    modes = solve_modes(mats.K, mats.M, mats.n, solver="dense")
    system = LinearSystem(K=mats.K, M=mats.M, C=None, load=lambda t: R0)
    dt, steps = 2e-4, 60
    direct = Newmark().solve(system, None, None, dt, steps)
    modal = ModalSuperposition(modes.shapes, np.sqrt(modes.eigenvalues), newmark=Newmark())
    via_modes = modal.solve(system, None, None, dt, steps)
    s_direct = rec.sections(direct.u.T)  # (steps + 1, E, 2, 6)
    s_modal = rec.sections(via_modes.u.T)
    scale = float(np.max(np.abs(s_direct)))
    # the same discrete equations in two bases (docs/theory.md §5.1): round-off of the
    # modal transformation, about cond(Φ) ε (measured 1.8e-12 of the peak)
    assert np.max(np.abs(s_modal - s_direct)) <= 1e-9 * scale
    peak_direct = rec.peak_over((k, k * dt, direct.u[k], None) for k in range(steps + 1))
    peak_modal = rec.peak_over((k, k * dt, via_modes.u[k], None) for k in range(steps + 1))
    np.testing.assert_allclose(peak_modal.sigma, peak_direct.sigma, rtol=1e-9, atol=0.0)

    # static: the modal sections, weighted by φᵀR/ω², sum to the direct static sections
    ms = rec.sections(modes.shapes)  # (k, E, 2, 6)
    weights = (modes.shapes.T @ R0) / modes.eigenvalues
    combined = np.einsum("k,k...->...", weights, ms)
    static = static_stresses(config)
    expected = section_forces(static.end_forces)
    # the sum over the whole spectrum divides by ω² from the lowest to the highest mode:
    # cond(K) ε (measured 4.7e-11 of the peak)
    assert np.max(np.abs(combined - expected)) <= 1e-8 * np.max(np.abs(expected))
    # the modal stresses themselves: per mode, the worst fibre of each element
    mode_st = modal_stresses(rec, modes.shapes[:, :4])
    assert mode_st.stresses.sigma.shape == (4, config.mesh.n_elements)
    per = mode_st.per_scene_element()
    assert set(per) == {1, 2, 3, 4}
    assert all(len(v) == 4 for v in per.values())


# ---------------------------------------------------------------------------------- tracker


def test_tracker_keeps_each_elements_peak_with_its_step_end_and_fibre():
    """peak_over equals the brute-force maximum over the stored stresses of every state."""
    scene = _space_frame()
    config = scene.at()
    mats = config.matrices()
    R0 = config.load_vector(mats)
    rec = StressRecovery.for_structure(config)
    system = LinearSystem(K=mats.K, M=mats.M, C=None, load=lambda t: R0 * math.cos(900 * t))
    hist = Newmark().solve(system, None, None, 2e-4, 40)
    every = rec.element_stresses(hist.u.T)  # (steps + 1, E)
    peaks = rec.peak_over((k, 2e-4 * k, hist.u[k], None) for k in range(41))
    k_best = np.argmax(np.abs(every.sigma), axis=0)
    cols = np.arange(config.mesh.n_elements)
    np.testing.assert_array_equal(peaks.step, k_best)
    # one state at a time against all at once: einsum's summation order differs by an ulp
    np.testing.assert_allclose(peaks.sigma, every.sigma[k_best, cols], rtol=1e-13, atol=0.0)
    np.testing.assert_array_equal(peaks.end, every.end[k_best, cols])
    np.testing.assert_array_equal(peaks.y, every.y[k_best, cols])
    assert np.all(np.isnan(peaks.theta))  # a fixed structure has no crank angle
    doc = peaks.to_json()
    assert set(doc["peak_stress_pa"]) == {"1", "2", "3", "4"}
    top = peaks.most_loaded(1)[0]
    assert doc["where"][top]["sigma_pa"] == pytest.approx(float(peaks.sigma[top]))


def test_generic_section_has_no_stress_and_the_others_keep_theirs():
    """A "generic" section has no outline: its stress is None (not invented), its forces are."""
    text = _space_frame_text_with_generic()
    scene = modalink.parse_scene(text)
    config = scene.at()
    st = static_stresses(config)
    generic = list(config.mesh.pieces[2])
    assert np.all(np.isnan(st.stresses.sigma[generic]))
    assert np.all(st.stresses.end[generic] == 0)
    assert np.all(np.isfinite(st.end_forces[generic]))
    others = [e for e in range(config.mesh.n_elements) if e not in generic]
    assert np.all(np.isfinite(st.stresses.sigma[others]))
    rec = StressRecovery.for_structure(config)
    peaks = rec.peak_over([(0, 0.0, st.U, None)])
    per = peaks.per_scene_element()
    assert per[2] is None
    assert per[1] is not None
    assert peaks.to_json()["where"][generic[0]]["sigma_pa"] is None


def _space_frame_text_with_generic() -> str:
    scene_text = (
        header()
        + '[sections.gen]\nshape = "generic"\nA = 2e-4\nIy = 6.7e-9\nIz = 1.7e-9\nJ = 4.6e-9\n'
    )
    pts = {1: (0.0, 0.0, 0.0), 2: (0.0, 0.0, 1.0), 3: (1.0, 0.0, 1.0)}
    scene_text += (
        nodes_table(pts)
        + element(1, 1, 2)
        + element(2, 2, 3).replace('section = "bar"', 'section = "gen"')
    )
    scene_text += support(1) + load(3, (0.0, 50.0, -100.0))
    return scene_text


def test_bad_input_is_refused_with_a_message():
    scene = _space_frame()
    rec = StressRecovery.for_structure(scene.at())
    with pytest.raises(InputError, match="rows"):
        rec.end_forces(np.zeros(3))
    with pytest.raises(InputError, match=r"shape \(n,\) or \(n, k\)"):
        rec.end_forces(np.zeros((2, 2, 2)))
    from modalink.assembly.parametric import ParametricModel

    not_moving = ParametricModel(
        scene=scene, dofmap=scene.at().dofmap, exact=False, reason="", _data={}
    )
    with pytest.raises(InputError, match="no \\[mechanism\\]"):
        StressRecovery.for_mechanism(not_moving)


# -------------------------------------------------------------------------------- mechanism


def test_mechanism_recovery_equals_a_fresh_configuration_at_every_angle():
    """The mechanism's recovery (θ0 frames turned by the body rotations, T(θ) U of the
    parametrised model) equals the recovery of a freshly assembled configuration at θ, for
    the static state U = K⁻¹ R(θ), at several crank angles."""
    from modalink.assembly.parametric import parametric_model
    from modalink.kinematics import MechanismSolver

    scene = modalink.load_scene(REPO / "examples" / "paper_linkage.toml")
    model = parametric_model(scene)
    assert model.exact
    rec = StressRecovery.for_mechanism(model)
    solver = MechanismSolver(scene)
    track = rec.tracker()
    for step, deg in enumerate((0.0, 47.0, 133.0, 260.0)):
        state = solver.solve(math.radians(deg), omega=10.0, epsilon=0.0)
        config = _configured(scene, state)
        st = static_stresses(config)
        ours = rec.end_forces(st.U, state)
        # the fresh assembly places nodes by the kinematic solution (closure residual ~1e-13 L)
        # and the parametrised frames are θ0 frames turned: they agree to that round-off
        # (measured at most 3e-12 of the largest end force)
        assert np.max(np.abs(ours - st.end_forces)) <= 1e-8 * np.max(np.abs(st.end_forces))
        track.observe(step, 0.01 * step, st.U, state)
    peaks = track.peaks()
    assert np.all(np.isfinite(peaks.theta))
    assert np.all(np.isin(np.round(np.degrees(peaks.theta), 9), [0.0, 47.0, 133.0, 260.0]))
    with pytest.raises(InputError, match="kinematic state"):
        rec.end_forces(st.U)


def _configured(scene, state):
    from modalink.assembly.configuration import configure

    return configure(scene, state.theta, kinematic_state=state)


# ------------------------------------------------------------------------------ modal stress


def test_cantilever_first_mode_root_stress_converges_to_the_closed_form_at_h4():
    """Root stress of the M-normalized first mode of a cantilever: the closed form is
    M(0) = EI φ''(0) with φ = [cosh βx − cos βx − σ (sinh βx − sin βx)] / sqrt(ρAL)
    (unit ρA-weighted norm; Blevins Table 8-1), so φ''(0) = 2 β² / sqrt(ρAL) and
    σ = M(0) c / I. The Hermite element's end moments converge as h⁴ (measured 8.3e-6,
    5.3e-7, 3.4e-8 at 10, 20, 40 elements; ratio 15.8)."""
    from builders import cantilever

    from modalink.analyses.modes import modal_analysis
    from modalink.validation.beams import euler_bernoulli_roots

    E, rho, b, h = 2.0e11, 7850.0, WIDTH, HEIGHT
    area, iz = b * h, h * b**3 / 12.0  # mode 1 bends about local z (the weak axis)
    beta = float(euler_bernoulli_roots("clamped-free", 1)[0])
    sigma = 2.0 * E * iz * beta**2 / math.sqrt(rho * area) * (b / 2.0) / iz
    errors = []
    for n in (10, 20):
        res = modal_analysis(modalink.parse_scene(cantilever(1.0, n)), count=1, stresses=True)
        assert res.stresses is not None
        root = res.stresses.stresses
        assert root.end[0, 0] == 1
        errors.append(abs(abs(root.sigma[0, 0]) / sigma - 1.0))
    # 100x the measured error at 20 elements; the rate is the theory's 2⁴ = 16 within 25 %
    assert errors[1] <= 5e-5
    assert 12.0 <= errors[0] / errors[1] <= 20.0


def test_cli_modes_stresses_json(capsys, tmp_path):
    """``modalink modes --stresses --json`` adds ``stresses`` (peak |σ| per scene element and
    mode, equal to modal_stresses of the same modes); without the flag there is none."""
    from modalink.analyses.modes import modal_analysis
    from modalink.cli.main import main

    path = tmp_path / "frame.toml"
    path.write_text(
        (REPO / "examples" / "paper_linkage.toml").read_text(encoding="utf-8"), encoding="utf-8"
    )
    assert main(["modes", str(path), "--count", "3", "--stresses", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ref = modal_analysis(modalink.load_scene(path), count=3, stresses=True)
    assert ref.stresses is not None
    expected = ref.stresses.per_scene_element()
    got = doc["stresses"]["peak_abs_pa"]
    assert set(got) == {str(k) for k in expected}
    for k, values in expected.items():
        # the same deterministic computation twice (same seed): identical up to threads
        np.testing.assert_allclose(got[str(k)], values, rtol=1e-9)
    assert "M" in doc["stresses"]["normalization"]
    assert main(["modes", str(path), "--count", "3", "--json"]) == 0
    assert "stresses" not in json.loads(capsys.readouterr().out)


def test_mechanism_dynamic_end_forces_balance_the_ked_load():
    """Paper linkage at a moving position, its static elastic state K U = Tᵀ M_raw (g − a_rigid):
    the dynamic end forces k u + m (a_rigid − g) (the element ends' total acceleration, less
    gravity) assemble to zero at every free DOF, through the mechanism path of the recovery
    (θ0 frames turned by the body rotations); k u alone assembles to the KED load."""
    from modalink.assembly.parametric import parametric_model
    from modalink.kinematics import MechanismSolver

    scene = modalink.load_scene(REPO / "examples" / "paper_linkage.toml")
    model = parametric_model(scene)
    rec = StressRecovery.for_mechanism(model)
    state = MechanismSolver(scene).solve(math.radians(75.0), omega=30.0, epsilon=50.0)
    config = _configured(scene, state)
    st = static_stresses(config)
    mats = config.matrices()
    field = config.rigid_acceleration()
    n_nodes = config.mesh.n_nodes
    field[: 6 * n_nodes].reshape(n_nodes, 6)[:, :3] -= np.asarray(scene.model.gravity)
    R_frames = frames(config)

    def assembled(f):
        glob = np.einsum("eji,enj->eni", R_frames, f.reshape(-1, 4, 3)).reshape(-1, 12)
        raw = np.zeros(mats.T.shape[0])
        np.add.at(raw, config.transformation.element_dofs, glob)
        return mats.T.T @ raw

    elastic = assembled(rec.end_forces(st.U, state))
    dynamic = assembled(rec.end_forces(st.U, state, raw_accelerations=field))
    load_vec = config.load_vector(mats)
    scale = float(np.max(np.abs(load_vec)))
    # the point masses are no element's: their inertia stays at the nodes
    point = np.zeros(mats.T.shape[0])
    for pm in scene.masses:
        k = config.mesh.index(pm.node)
        point[6 * k : 6 * k + 3] = pm.mass * field[6 * k : 6 * k + 3]
        point[6 * k + 3 : 6 * k + 6] = pm.inertia * field[6 * k + 3 : 6 * k + 6]
    # the solve's backward error, amplified by cancellation in K U (measured 1.8e-11 of the
    # largest load entry, for both)
    assert np.max(np.abs(elastic - load_vec)) <= 1e-8 * scale
    assert np.max(np.abs(dynamic + mats.T.T @ point)) <= 1e-8 * scale
    with pytest.raises(InputError, match="raw_accelerations"):
        rec.end_forces(st.U, state, raw_accelerations=np.zeros(3))


# ---------------------------------------------------------------------- modal truncation


def test_stresses_converge_more_slowly_than_displacements_and_the_static_correction_fixes_it():
    """Modal truncation under a slow load (a (1 − cos Ωt)/2 ramp, Ω = 0.2 ω₁): the peak-stress
    error exceeds the displacement error and falls more slowly with the mode count; the static
    correction removes most of it (Chopra, *Dynamics of Structures*, ch. 12: element forces
    need more modes than displacements; the mode-acceleration method restores the
    quasi-static part of the omitted modes). Measured errors (translations, relative to the
    peak; mode counts 4, 10): displacements 0.021, 0.0042; peak stress 0.22, 0.19; peak
    stress with the correction 8.1e-5, 9.6e-7."""
    from modalink.analyses.stresses import peak_stress_error

    scene = _space_frame()
    config = scene.at()
    mats = config.matrices()
    R0 = config.load_vector(mats)
    rec = StressRecovery.for_structure(config)
    modes = solve_modes(mats.K, mats.M, mats.n, solver="dense")
    omega = 0.2 * math.sqrt(float(modes.eigenvalues[0]))
    system = LinearSystem(
        K=mats.K, M=mats.M, C=None, load=lambda t: R0 * (1.0 - math.cos(omega * t)) / 2.0
    )
    dt, steps = 2.0 * math.pi / omega / 400, 400
    trans = np.array([label in ("ux", "uy", "uz") for _, label in config.dofmap.labels])
    ref = Newmark().solve(system, None, None, dt, steps)
    ref_peaks = rec.peak_over((k, k * dt, ref.u[k], None) for k in range(steps + 1))
    u_peak = float(np.max(np.abs(ref.u[:, trans])))

    def errors(count, correction):
        modal = ModalSuperposition(
            modes.shapes[:, :count],
            np.sqrt(modes.eigenvalues[:count]),
            newmark=Newmark(),
            static_correction=correction,
        ).solve(system, None, None, dt, steps)
        peaks = rec.peak_over((k, k * dt, modal.u[k], None) for k in range(steps + 1))
        u_err = float(np.max(np.abs(modal.u[:, trans] - ref.u[:, trans]))) / u_peak
        return u_err, peak_stress_error(ref_peaks, peaks)

    u4, s4 = errors(4, False)
    u10, s10 = errors(10, False)
    _, s4_corrected = errors(4, True)
    _, s10_corrected = errors(10, True)
    assert s4 > 3.0 * u4  # measured 10x
    assert s10 > 10.0 * u10  # measured 45x
    assert s4 / s10 < 0.5 * (u4 / u10)  # measured 1.2 against 5.1: stresses converge slower
    assert s4_corrected < 1e-2 * s4  # measured 3.6e-4 of it
    assert s10_corrected < 1e-2 * s10  # measured 5e-6 of it
    assert peak_stress_error(ref_peaks, ref_peaks) == 0.0


def test_recorded_history_and_the_markdown_table():
    """A recording tracker keeps every state; its per-element maxima are the peaks; the
    markdown table has one row per scene element with the peak in MPa."""
    scene = _space_frame()
    config = scene.at()
    mats = config.matrices()
    R0 = config.load_vector(mats)
    rec = StressRecovery.for_structure(config)
    system = LinearSystem(K=mats.K, M=mats.M, C=None, load=lambda t: R0)
    hist = Newmark().solve(system, None, None, 2e-4, 30)
    track = rec.tracker(record=True)
    for k in range(31):
        track.observe(k, 2e-4 * k, hist.u[k])
    history = track.history()
    peaks = track.peaks()
    assert history.sigma.shape == (31, config.mesh.n_elements)
    np.testing.assert_array_equal(np.max(np.abs(history.sigma), axis=0), np.abs(peaks.sigma))
    per = history.per_scene_element()
    summary = peaks.per_scene_element()
    for eid, series in per.items():
        assert series.shape == (31,)
        assert float(np.max(series)) == summary[eid]
    table = peaks.to_markdown()
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 1 + 4  # header and the four scene elements
    top = peaks.most_loaded(1)[0]
    assert f"{abs(peaks.sigma[top]) / 1e6:.4g}" in table
    with pytest.raises(InputError, match="record=True"):
        rec.tracker().history()


def test_fixed_base_portal_approaches_kleinlogel_linearly_as_the_members_become_axially_rigid():
    """Fixed-base portal under a lateral load at the girder: Kleinlogel's moments assume
    axially rigid members, the beam elements have EA. The FE moments differ by c I/(A h²)
    (measured c = 5.58 at the base, 0.83 at the top, constant to 4e-5 from A = 0.1 to 10 m²),
    so the error is within 10 I/(A h²) and falls 100-fold when A grows 100-fold (to 1 %; the
    ratio measured 100.004: the next term, O((I/(A h²))²), and round-off are far below)."""
    from modalink.validation.beams import fixed_base_portal_lateral

    h, span, H, inertia = 3.0, 4.0, 1000.0, 1e-5
    ref = fixed_base_portal_lateral(H, h, span, inertia, inertia)
    assert math.isclose(ref.M_base + ref.M_top, H * h / 2.0)
    errors = {}
    for area in (0.1, 10.0):
        generic = (
            f'shape = "generic"\nA = {area!r}\nIy = {inertia!r}\nIz = {inertia!r}\n'
            f"J = {2 * inertia!r}\n"
        )
        text = header().replace(
            f'shape = "rectangle"\nwidth = {WIDTH!r}\nheight = {HEIGHT!r}\n', generic
        )
        pts = {1: (0.0, 0.0, 0.0), 2: (0.0, h, 0.0), 3: (span, h, 0.0), 4: (span, 0.0, 0.0)}
        text += nodes_table(pts) + element(1, 1, 2) + element(2, 2, 3) + element(3, 3, 4)
        text += support(1) + support(4) + load(2, (H, 0.0, 0.0))
        st = static_stresses(modalink.parse_scene(no_gravity(text)).at())
        s = section_forces(st.end_forces)
        ratio = inertia / (area * h * h)
        base = abs(abs(s[0, 0, 5]) / ref.M_base - 1.0)
        top = abs(abs(s[0, 1, 5]) / ref.M_top - 1.0)
        assert base <= 10.0 * ratio
        assert top <= 10.0 * ratio
        assert abs(abs(s[0, 0, 1]) - ref.V_column) <= 10.0 * ratio * ref.V_column
        assert abs(abs(s[0, 0, 0]) - ref.N_column) <= 10.0 * ratio * ref.N_column
        errors[area] = (base, top)
        assert np.all(np.isnan(st.stresses.sigma))  # a generic section has no fibre stress
    assert errors[0.1][0] / errors[10.0][0] == pytest.approx(100.0, rel=1e-2)
    assert errors[0.1][1] / errors[10.0][1] == pytest.approx(100.0, rel=1e-2)


def test_tracker_on_the_observe_hook_of_the_ked_stepper():
    """The intended wiring: a PeakTracker fed from direct_varying's observe hook with the
    state that system_at solved for the step. Its peaks equal the peaks recomputed afterwards
    from the stored full history with freshly solved states at the same times (so the hook
    sees each step's own state, not the previous one); the crank angles are the drive's."""
    import scipy.sparse as sp

    from modalink.assembly.parametric import parametric_model
    from modalink.kinematics import MechanismSolver
    from modalink.solvers.time import initial_acceleration
    from modalink.solvers.time.varying import StepMatrices, direct_varying

    scene = modalink.load_scene(REPO / "examples" / "paper_linkage.toml")
    model = parametric_model(scene)
    rec = StressRecovery.for_mechanism(model)
    kin = MechanismSolver(scene)
    previous = [kin.at_time(0.0)]

    def system_at(t):
        state = kin.at_time(t, previous[-1])
        previous[-1] = state
        pm = model.at(state, t)
        return StepMatrices(K=pm.K, M=pm.M, C=None, R=pm.R)

    m0 = system_at(0.0)
    u0 = np.asarray(sp.linalg.spsolve(sp.csc_matrix(m0.K), m0.R))
    v0 = np.zeros(model.n)
    a0 = initial_acceleration(LinearSystem(K=m0.K, M=m0.M, C=None, load=lambda t: m0.R), u0, v0)
    track = rec.tracker()
    dt, steps = 5e-4, 12
    hist = direct_varying(
        system_at, u0, v0, a0, dt, steps, sp.identity(model.n, format="csr"), 0.25, 0.5,
        r0=m0.R, observe=lambda step, t, u, v, a: track.observe(step, t, u, previous[-1]),
    )  # fmt: skip
    hooked = track.peaks()
    states = [kin.at_time(0.0)]
    for k in range(1, steps + 1):
        states.append(kin.at_time(k * dt, states[-1]))
    again = rec.peak_over((k, k * dt, hist.u[k], states[k]) for k in range(steps + 1))
    # the same states and displacements: the same arithmetic (identical up to BLAS order)
    np.testing.assert_allclose(hooked.sigma, again.sigma, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(hooked.step, again.step)
    drive = scene.mechanism.drive
    expected = drive.theta0 + drive.omega * hooked.time + 0.5 * drive.epsilon * hooked.time**2
    np.testing.assert_allclose(hooked.theta, expected, rtol=0.0, atol=1e-12)
