"""Rigid-body kinematics of mechanisms: closed forms, the paper mechanism, bad scenes, toggles.

References: the planar four-bar and offset slider-crank closed forms of
modalink.validation.linkages (Norton, *Design of Machinery*, chs. 4, 6, 7; checked on their own
in test_kinematics_linkages.py); the paper mechanism's slider stroke and conditioning from
docs/paper-model.md §2; everything else is a central difference or an exact identity
stated where it is used.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest
from builders import element, header, nodes_table, rotation_matrix
from hypothesis import given, settings
from hypothesis import strategies as st

from modalink import load_scene, parse_scene
from modalink.exceptions import InputError, KinematicsError, SceneError
from modalink.kinematics import (
    KinematicState,
    MechanismSolver,
    NearSingularWarning,
    SolverOptions,
    check_assembly,
    kinematics,
)
from modalink.scene import Scene
from modalink.validation import linkages as lk

SCENES = Path(__file__).parent / "scenes" / "kinematics"
Y = np.array([0.0, 1.0, 0.0])


def scene_text(name: str) -> str:
    return (SCENES / f"{name}.toml").read_text()


@pytest.fixture(scope="module")
def fourbar_scene() -> Scene:
    return load_scene(SCENES / "fourbar.toml")


@pytest.fixture(scope="module")
def slider_scene() -> Scene:
    return load_scene(SCENES / "slider_crank.toml")


@pytest.fixture(scope="module")
def paper_scene() -> Scene:
    return load_scene(SCENES / "paper_mechanism.toml")


@pytest.fixture(scope="module")
def paper_solver(paper_scene) -> MechanismSolver:
    return MechanismSolver(paper_scene)


@pytest.fixture(scope="module")
def paper_revolution(paper_solver) -> list[KinematicState]:
    """The paper mechanism every 3 deg over one revolution and back to 360 deg."""
    return list(paper_solver.sweep(np.radians(np.arange(0.0, 361.0, 3.0))))


# ------------------------------------------------------------------ planar <-> scene coordinates
# Scenes lie in the plane y = 0 with axes along +y; planar X = x, Y = -z turns a right-handed
# rotation about +y into a counter-clockwise planar angle (modalink.validation.linkages).


def planar(x) -> complex | np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[..., 0] - 1j * x[..., 2]


def spatial(z) -> np.ndarray:
    z = np.asarray(z, dtype=complex)
    return np.stack([z.real, np.zeros(z.shape), -z.imag], axis=-1)


def close(actual, expected, rel=1e-10, scale=None):
    """|actual - expected| <= rel * scale elementwise; scale defaults to the largest |expected|."""
    expected = np.asarray(expected, dtype=float)
    if scale is None:
        scale = float(np.max(np.abs(expected)))
    err = float(np.max(np.abs(np.asarray(actual) - expected)))
    assert err <= rel * scale, f"error {err:.3e} > {rel:g} x {scale:.3e}"


# ------------------------------------------------------------------ four-bar


def fourbar_geometry(scene: Scene) -> dict:
    """Link lengths, branch and coupler point of tests/scenes/kinematics/fourbar.toml."""
    X = {n: planar(x) for n, x in scene.nodes.items()}
    O2, A, B, O4, P = X[1], X[3], X[4], X[5], X[6]
    assert abs(O2) == 0.0
    assert O4.imag == 0.0
    geo = {
        "a": abs(A - O2),
        "b": abs(B - A),
        "c": abs(B - O4),
        "d": O4.real,
        # branch +1: B left of the directed line A -> O4 (linkages.fourbar)
        "branch": 1 if np.imag(np.conj(O4 - A) * (B - A)) > 0 else -1,
        "p": abs(P - A),
        "delta": np.angle((P - A) / (B - A)),
        "theta3_0": np.angle(B - A),
        "theta4_0": np.angle(B - O4),
    }
    return geo


def fourbar_reference(geo: dict, theta, omega, epsilon) -> tuple[np.ndarray, ...]:
    """Closed-form node motion (nodes 1..7) and body rates of the four-bar scene."""
    fb = lk.fourbar(
        geo["a"], geo["b"], geo["c"], geo["d"], theta, omega, epsilon, branch=geo["branch"]
    )
    P = lk.planar_point(
        fb.A, fb.vA, fb.aA, geo["p"], fb.theta3 + geo["delta"], fb.omega3, fb.alpha3
    )
    O4 = complex(geo["d"])
    zero = 0j
    pos = [zero, fb.A / 2, fb.A, fb.B, O4, P[0], (O4 + fb.B) / 2]
    vel = [zero, fb.vA / 2, fb.vA, fb.vB, zero, P[1], fb.vB / 2]
    acc = [zero, fb.aA / 2, fb.aA, fb.aB, zero, P[2], fb.aB / 2]
    return spatial(pos), spatial(vel), spatial(acc), fb


@pytest.mark.parametrize(("omega", "epsilon"), [(None, None), (12.0, -35.0)])
def test_fourbar_matches_closed_form_over_a_revolution(fourbar_scene, omega, epsilon):
    geo = fourbar_geometry(fourbar_scene)
    solver = MechanismSolver(fourbar_scene)
    theta0 = fourbar_scene.mechanism.drive.theta0
    w = fourbar_scene.mechanism.drive.omega if omega is None else omega
    e = 0.0 if epsilon is None else epsilon
    thetas = theta0 + np.radians(np.arange(0.0, 361.0, 10.0))
    for state in solver.sweep(thetas, omega=omega, epsilon=epsilon):
        pos, vel, acc, fb = fourbar_reference(geo, state.theta, w, e)
        rows = [state.row(n) for n in range(1, 8)]
        close(state.positions[rows], pos)
        close(state.velocities[rows], vel)
        close(state.accelerations[rows], acc)
        assert state.omega == w
        assert state.epsilon == e
        w_scale = max(abs(w), abs(fb.omega3), abs(fb.omega4))
        a_scale = max(abs(e), abs(fb.alpha3), abs(fb.alpha4))
        # bodies turn about +y: crank by θ − θ0, coupler by θ3 − θ3(θ0), rocker by θ4 − θ4(θ0)
        for body, angle, rate, accel in (
            ("crank", state.theta - theta0, w, e),
            ("coupler", fb.theta3 - geo["theta3_0"], fb.omega3, fb.alpha3),
            ("rocker", fb.theta4 - geo["theta4_0"], fb.omega4, fb.alpha4),
        ):
            close(state.body_rotation(body), rotation_matrix(Y, float(angle)), 1e-12)
            close(state.angular_velocity(body), float(rate) * Y, scale=w_scale)
            close(state.angular_acceleration(body), float(accel) * Y, scale=a_scale)


def test_fourbar_sweeps_backwards_and_solves_alone(fourbar_scene):
    geo = fourbar_geometry(fourbar_scene)
    solver = MechanismSolver(fourbar_scene)
    theta0 = fourbar_scene.mechanism.drive.theta0
    thetas = theta0 - np.radians(np.arange(0.0, 361.0, 30.0))
    for state in solver.sweep(thetas):
        pos, _, _, _ = fourbar_reference(geo, state.theta, 10.0, 0.0)
        close(state.positions[[state.row(n) for n in range(1, 8)]], pos)
    alone = kinematics(fourbar_scene, theta0 + math.radians(200.0))
    pos, vel, acc, _ = fourbar_reference(geo, alone.theta, 10.0, 0.0)
    close(alone.positions[[alone.row(n) for n in range(1, 8)]], pos)
    again = solver.solve(theta0 + math.radians(250.0), previous=alone)
    direct = solver.solve(theta0 + math.radians(250.0))
    close(again.positions, direct.positions, 1e-13)
    close(again.accelerations, direct.accelerations, 1e-12)


def test_slider_crank_matches_closed_form_over_a_revolution(slider_scene):
    X = {n: planar(x) for n, x in slider_scene.nodes.items()}
    a, b, offset = abs(X[2]), abs(X[3] - X[2]), X[3].imag
    branch = 1 if (X[3] - X[2]).real > 0 else -1
    theta3_0 = np.angle(X[3] - X[2])
    solver = MechanismSolver(slider_scene)
    w, e = 9.0, 25.0
    for state in solver.sweep(np.radians(np.arange(0.0, 361.0, 10.0)), omega=w, epsilon=e):
        sc = lk.slider_crank(a, b, offset, state.theta, w, e, branch=branch)
        half = (sc.A + sc.B) / 2, (sc.vA + sc.vB) / 2, (sc.aA + sc.aB) / 2
        # slider body 3-4-5 translates with the pin B; contact nodes 4, 5 at B -/+ 0.03 x
        pos = [0j, sc.A, sc.B, sc.B - 0.03, sc.B + 0.03, half[0]]
        vel = [0j, sc.vA, sc.vB, sc.vB, sc.vB, half[1]]
        acc = [0j, sc.aA, sc.aB, sc.aB, sc.aB, half[2]]
        rows = [state.row(n) for n in range(1, 7)]
        close(state.positions[rows], spatial(pos))
        close(state.velocities[rows], spatial(vel))
        close(state.accelerations[rows], spatial(acc))
        close(state.position(3)[0], float(sc.x))
        close(
            state.body_rotation("coupler"), rotation_matrix(Y, float(sc.theta3 - theta3_0)), 1e-12
        )
        # scales: the crank's rates (the coupler's pass through zero)
        close(state.angular_velocity("coupler"), float(sc.omega3) * Y, scale=w)
        close(state.angular_acceleration("coupler"), float(sc.alpha3) * Y, scale=w * w + e)
        close(state.body_rotation("slider"), np.eye(3), 1e-13)
        assert np.max(np.abs(state.angular_velocity("slider"))) < 1e-12
        assert np.max(np.abs(state.angular_acceleration("slider"))) < 1e-10


@settings(max_examples=12, deadline=None)
@given(
    b=st.floats(0.25, 0.45),
    c=st.floats(0.25, 0.45),
    d=st.floats(0.25, 0.45),
    frac=st.floats(0.3, 0.8),
    theta0=st.floats(-math.pi, math.pi),
    turn=st.floats(-2 * math.pi, 2 * math.pi),
)
def test_random_crank_rockers_match_closed_form(b, c, d, frac, theta0, turn):
    # A crank-rocker: the crank a is the shortest link and Grashof's s + l <= p + q holds
    # (Norton ch. 2) with margin, a <= min(b, c, d) and a + max <= the other two.
    longest = max(b, c, d)
    a = frac * min(b, c, d, b + c + d - 2 * longest)
    assert lk.grashof(a, b, c, d)
    fb0 = lk.fourbar(a, b, c, d, theta0)
    scene = parse_scene(fourbar_toml(complex(fb0.A), complex(fb0.B), d, theta0))
    state = kinematics(scene, theta0 + turn)
    ref = lk.fourbar(a, b, c, d, theta0 + turn, 10.0, 0.0)
    close(state.position(3), spatial(ref.B))
    close(state.velocity(3), spatial(ref.vB))
    close(state.acceleration(3), spatial(ref.aB))


def fourbar_toml(A: complex, B: complex, d: float, theta0: float) -> str:
    """A four-bar scene (crank 1-2, coupler 2-3, rocker 4-3, O4 = node 4 at x = d)."""
    text = header() + nodes_table(
        {1: (0.0, 0.0, 0.0), 2: spatial(A), 3: spatial(B), 4: (d, 0.0, 0.0)}
    )
    text += element(1, 1, 2) + element(2, 2, 3) + element(3, 4, 3)
    text += "[mechanism.bodies]\ncrank = [1]\ncoupler = [2]\nrocker = [3]\n"
    for name, pair, node in (
        ("O", '"ground", "crank"', 1),
        ("A", '"crank", "coupler"', 2),
        ("B", '"coupler", "rocker"', 3),
        ("D", '"ground", "rocker"', 4),
    ):
        text += (
            f'[[mechanism.joints]]\nname = "{name}"\ntype = "revolute"\nbodies = [{pair}]\n'
            f"node = {node}\naxis = [0.0, 1.0, 0.0]\n"
        )
    return text + f'[mechanism.drive]\njoint = "O"\nomega = 10.0\ntheta0 = {theta0!r}\n'


# ------------------------------------------------------------------ two coincident joint nodes


def split_joint(scene: Scene, joint: str, new_node: int, move: dict | None = None) -> Scene:
    """Write revolute ``joint`` with two coincident nodes, the new one on its second body.

    This is the ``nodes = [a, b]`` form of a revolute joint that the loader does not read yet;
    ``move`` overrides node coordinates afterwards.
    """
    mech = scene.mechanism
    j = mech.joint(joint)
    second = {b.name: set(b.elements) for b in mech.bodies}[j.bodies[1]]
    elements = tuple(
        dataclasses.replace(e, nodes=tuple(new_node if k == j.node else k for k in e.nodes))
        if e.id in second
        else e
        for e in scene.elements
    )
    nodes = dict(scene.nodes)
    nodes[new_node] = nodes[j.node]
    nodes.update(move or {})
    joints = tuple(
        dataclasses.replace(x, node=None, nodes=(j.node, new_node)) if x.name == joint else x
        for x in mech.joints
    )
    return dataclasses.replace(
        scene,
        nodes=MappingProxyType(nodes),
        elements=elements,
        mechanism=dataclasses.replace(mech, joints=joints),
    )


def test_revolute_with_two_coincident_nodes_moves_them_together(fourbar_scene):
    scene = split_joint(fourbar_scene, "B", 8)
    check_assembly(scene)
    geo = fourbar_geometry(fourbar_scene)
    state = kinematics(scene, math.radians(130.0))
    pos, vel, acc, _ = fourbar_reference(geo, state.theta, 10.0, 0.0)
    for n in (4, 8):  # B on the coupler and on the rocker
        close(state.position(n), pos[3])
        close(state.velocity(n), vel[3])
        close(state.acceleration(n), acc[3])


def test_coupler_one_percent_too_long_is_rejected(fourbar_scene):
    X = {n: np.asarray(x) for n, x in fourbar_scene.nodes.items()}
    b = float(np.linalg.norm(X[4] - X[3]))
    longer = X[3] + 1.01 * (X[4] - X[3])
    scene = split_joint(fourbar_scene, "B", 8, move={4: tuple(longer)})
    # the violation is 1 % of the coupler b = 0.35 m (fourbar.toml header): 0.0035 m
    with pytest.raises(SceneError, match=r"joint 'B' is violated by 0\.0035 m at theta0") as err:
        check_assembly(scene)
    assert err.value.key == "mechanism.joints[2]"
    assert f"{0.01 * b:.6g} m apart" in err.value.message


def test_paper_rod_one_percent_too_long_is_rejected(paper_scene):
    X = {n: np.asarray(x) for n, x in paper_scene.nodes.items()}
    longer = X[13] + 1.01 * (X[17] - X[13])  # rod A, L13-17 = 0.39 (docs/paper-model.md §1.4)
    scene = split_joint(paper_scene, "D", 26, move={17: tuple(longer)})
    # 1 % of 0.39 m: 0.0039 m; joint D is the fifth joint of paper_mechanism.toml
    with pytest.raises(SceneError, match=r"joint 'D' is violated by 0\.0039 m") as err:
        check_assembly(scene)
    assert err.value.key == "mechanism.joints[4]"
    check_assembly(split_joint(paper_scene, "D", 26))


# ------------------------------------------------------------------ bad mechanisms


def without_block(text: str, block: str) -> str:
    assert block in text
    return text.replace(block, "")


JOINT_B = (
    '\n[[mechanism.joints]]\nname = "B"\ntype = "revolute"\nbodies = ["coupler", "rocker"]\n'
    "node = 4\naxis = [0.0, 1.0, 0.0]\n"
)


def test_missing_joint_leaves_free_motions():
    # without B the coupler swings about A and the rocker about O4: 3 DOF, 2 beyond the drive
    text = without_block(scene_text("fourbar"), JOINT_B)
    with pytest.raises(SceneError, match="3 degrees of freedom.*2 free motion") as err:
        parse_scene(text, file="fourbar-no-B.toml")
    assert err.value.key == "mechanism.joints"
    assert "'coupler'" in err.value.message
    assert "'rocker'" in err.value.message
    assert err.value.file == "fourbar-no-B.toml"


def test_extra_joint_locks_the_mechanism():
    extra = JOINT_B.replace('"B"', '"X"').replace('["coupler", "rocker"]', '["ground", "coupler"]')
    text = scene_text("fourbar") + extra.replace("node = 4", "node = 6")
    with pytest.raises(SceneError, match="0 degrees of freedom"):
        parse_scene(text)


def test_inconsistent_axes_lock_a_planar_loop():
    text = scene_text("fourbar")
    block = 'bodies = ["ground", "rocker"]\nnode = 5\naxis = [0.0, 1.0, 0.0]'
    assert block in text
    text = text.replace(block, block.replace("[0.0, 1.0, 0.0]", "[0.0, 1.0, 0.05]"))
    with pytest.raises(SceneError, match="revolute axes of each closed loop are consistent"):
        parse_scene(text)


def test_prismatic_contact_nodes_must_be_collinear(slider_scene):
    x5 = np.asarray(slider_scene.nodes[5]) + (0.0, 0.0, 0.01)
    nodes = dict(slider_scene.nodes) | {5: tuple(x5)}
    bad = dataclasses.replace(slider_scene, nodes=MappingProxyType(nodes))
    with pytest.raises(SceneError, match=r"joint 'P' is violated by 0\.01 m.*contact node 5"):
        check_assembly(bad)


def test_check_assembly_ignores_fixed_structures(fourbar_scene):
    check_assembly(dataclasses.replace(fourbar_scene, mechanism=None))
    with pytest.raises(InputError, match="no \\[mechanism\\]"):
        MechanismSolver(dataclasses.replace(fourbar_scene, mechanism=None))


# ------------------------------------------------------------------ toggles and singular positions


def test_crank_driven_past_its_toggle_is_an_error():
    scene = load_scene(SCENES / "triple_rocker.toml")
    X = {n: planar(x) for n, x in scene.nodes.items()}
    a, b, c, d = abs(X[2]), abs(X[3] - X[2]), abs(X[3] - X[4]), X[4].real
    # cos θ* = (a² + d² − (b + c)²) / (2 a d): θ* = +92.29 deg (linkages.fourbar_toggle_angles)
    toggle = lk.fourbar_toggle_angles(a, b, c, d)[1]
    solver = MechanismSolver(scene)
    below = solver.solve(toggle - math.radians(1.0))
    ref = lk.fourbar(a, b, c, d, below.theta, 10.0, 0.0)
    close(below.position(3), spatial(ref.B))
    close(below.velocity(3), spatial(ref.vB))
    with pytest.raises(KinematicsError, match=r"cannot be assembled beyond theta = 92\.29") as err:
        solver.solve(math.radians(100.0))
    assert err.value.angle == pytest.approx(toggle, abs=1e-6)
    assert 0.0 <= err.value.sigma_min < 1e-3
    assert "sigma_min" in str(err.value)
    assert "toggle" in str(err.value)


def test_change_point_is_singular_and_its_neighbourhood_warns():
    scene = load_scene(SCENES / "parallelogram.toml")
    solver = MechanismSolver(scene)
    # parallelogram branch: the coupler translates and the rocker turns with the crank
    state = solver.solve(math.radians(150.0))
    close(state.body_rotation("coupler"), np.eye(3), 1e-12)
    close(state.body_rotation("rocker"), state.body_rotation("crank"), 1e-12)
    close(state.velocity(3), state.velocity(2))
    with pytest.raises(KinematicsError, match=r"singular \(toggle\) position at theta = 180 deg"):
        solver.solve(math.pi)
    # 1e-6 rad from the change point: σ_min ∝ distance, condition ≈ 7e6 > warn_condition 1e6
    with pytest.warns(NearSingularWarning, match=r"theta = 179\.99994\d* deg: sigma_min = "):
        near = solver.solve(math.pi - 1e-6)
    assert near.condition > 1e6


def test_warning_threshold_is_an_option(fourbar_scene):
    solver = MechanismSolver(fourbar_scene, SolverOptions(warn_condition=2.0))
    with pytest.warns(NearSingularWarning, match="condition number"):
        solver.solve(1.0)


# ------------------------------------------------------------------ the paper mechanism


def test_paper_rates_agree_with_central_differences(paper_solver):
    # h = 1e-4 rad: truncation ~h^2 = 1e-8 relative (1e-6 leaves margin). Rounding: positions
    # carry a few ulps (4 eps |x|max), which the first difference amplifies by w / h (1e-11
    # relative here) and the second by 4 w^2 / h^2: 16 eps |x|max w^2 / h^2 (1.6e-3..2.8e-3
    # m/s^2, 1e-6..2e-6 of the largest acceleration) is added to that tolerance (measured
    # 1.0e-7 on Haswell, 1.4e-7 on the Prescott kernel: 0.10 and 0.14 of the old 1e-6 alone).
    h = 1e-4
    for deg in (0.0, 47.0, 133.0, 251.0):
        mid = paper_solver.solve(math.radians(deg))
        w = mid.omega
        assert w == 100.0  # docs/paper-model.md §1.4: ω1 = 100 s^-1, ε1 = 0
        assert mid.epsilon == 0.0
        plus = paper_solver.solve(mid.theta + h, previous=mid)
        minus = paper_solver.solve(mid.theta - h, previous=mid)
        v_fd = (plus.positions - minus.positions) / (2 * h) * w
        a_fd = (plus.positions - 2 * mid.positions + minus.positions) / h**2 * w**2
        close(mid.velocities, v_fd, 1e-6)
        a_round = 16 * np.finfo(float).eps * np.abs(mid.positions).max() * w**2 / h**2
        assert np.abs(mid.accelerations - a_fd).max() <= 1e-6 * np.abs(a_fd).max() + a_round
        # [ω]× ≈ (R+ − R−)/(2h) Rᵀ θ̇ and the same for α from ω
        for k, name in enumerate(mid.body_names):
            W = (plus.rotations[k] - minus.rotations[k]) / (2 * h) @ mid.rotations[k].T * w
            fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
            if name != "slider":  # the slider does not turn: ω = α = 0
                close(mid.angular_velocities[k], fd, 1e-6)
            al_fd = (plus.angular_velocities[k] - minus.angular_velocities[k]) / (2 * h) * w
            if np.max(np.abs(al_fd)) > 1e-6:
                close(mid.angular_accelerations[k], al_fd, 1e-6)


def test_paper_mechanism_returns_after_a_revolution(paper_scene, paper_revolution):
    start, end = paper_revolution[0], paper_revolution[-1]
    assert end.theta == pytest.approx(2 * math.pi)
    x0 = np.array([paper_scene.nodes[n] for n in end.node_ids])
    assert np.max(np.abs(start.positions - x0)) < 1e-12
    assert np.max(np.abs(end.positions - x0)) < 1e-12
    assert np.max(np.abs(end.rotations - np.eye(3))) < 1e-12
    close(end.velocities, start.velocities, 1e-12)
    close(end.accelerations, start.accelerations, 1e-11)


def test_paper_slider_stroke_and_conditioning(paper_revolution):
    x = np.array([s.position(23)[0] for s in paper_revolution[:-1]])

    def vertex(k):  # extreme of the parabola through samples k-1, k, k+1
        y0, y1, y2 = x[k - 1], x[k], x[(k + 1) % x.size]
        return y1 - (y2 - y0) ** 2 / (8 * (y2 - 2 * y1 + y0))

    lo, hi = vertex(int(np.argmin(x))), vertex(int(np.argmax(x)))
    # docs/paper-model.md §2: slider stroke 0.3824-0.7237 m (x of node 23)
    # (printed to 4 decimals: half a unit, 5e-5, is the reference's own accuracy; measured 4.2e-5)
    assert lo == pytest.approx(0.3824, abs=5e-5)
    assert hi == pytest.approx(0.7237, abs=5e-5)
    # docs/paper-model.md §2: largest condition 12.2 in their scaling; ours is finite and moderate
    cond = max(s.condition for s in paper_revolution)
    assert 1.0 < cond < 100.0
    # the slider only translates along the guide (y = 0.06, z = 0.1 for node 23)
    for s in paper_revolution[::10]:
        close(s.body_rotation("slider"), np.eye(3), 1e-12)
        close(s.position(23)[1:], [0.06, 0.1], 1e-12)


def test_node_body_motion_gives_each_bodys_rotation_rates(paper_revolution):
    state = paper_revolution[17]
    field = state.node_body_motion()
    rows = np.flatnonzero(field.nodes == 8)  # node 8: coupler and rod A (docs/paper-model.md §2.2)
    assert sorted(field.bodies[r] for r in rows) == ["coupler", "rodA"]
    r0, r1 = rows
    close(field.position[r0], field.position[r1], 1e-13)
    close(field.velocity[r0], field.velocity[r1], 1e-12)
    close(field.acceleration[r0], field.acceleration[r1], 1e-12)
    for r in rows:
        close(field.angular_acceleration[r], state.angular_acceleration(field.bodies[r]), 0)
    assert not np.allclose(field.angular_acceleration[r0], field.angular_acceleration[r1])
    # each node appears once per body that touches it: 25 nodes, 6 shared at joints
    assert field.nodes.size == 25 + 5
    assert set(field.nodes.tolist()) == set(range(1, 26))
    # interior points of a body move rigidly: the midpoint of 13-17 is node 15
    x, v, a = state.point_motion(
        "rodA",
        (np.asarray(state.layout.node_positions0[12]) + state.layout.node_positions0[16]) / 2,
    )
    close(x, state.position(15), 1e-13)
    close(v, state.velocity(15), 1e-12)
    close(a, state.acceleration(15), 1e-12)
    close(state.node_rotation(8, "rodA"), state.body_rotation("rodA"), 0)
    close(state.node_rotation(1), state.body_rotation("crank"), 0)  # node 1: crank only


# ------------------------------------------------------------------ results


def test_state_is_immutable_and_serialises(fourbar_scene):
    state = kinematics(fourbar_scene, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.theta = 2.0  # type: ignore[misc]
    for arr in (state.positions, state.velocities, state.accelerations, state.rotations):
        with pytest.raises(ValueError, match="read-only"):
            arr[0, 0] = 1.0
    doc = json.loads(json.dumps(state.to_json()))
    assert doc["angle_deg"] == pytest.approx(math.degrees(1.0))
    assert list(doc["nodes"]) == [str(n) for n in range(1, 8)]  # docs/cli.md §2.2
    assert set(doc["nodes"]["4"]) == {"position", "velocity", "acceleration"}
    assert doc["nodes"]["4"]["position"] == state.position(4).tolist()
    assert set(doc["bodies"]) == {"crank", "coupler", "rocker"}
    with pytest.raises(KeyError, match="node 99"):
        state.position(99)
    with pytest.raises(KeyError, match="body 'arm'"):
        state.body_rotation("arm")
    assert np.array_equal(state.body_rotation("ground"), np.eye(3))


def test_drive_rates_of_an_accelerating_drive(fourbar_scene):
    mech = fourbar_scene.mechanism
    drive = dataclasses.replace(mech.drive, omega=4.0, epsilon=6.0)
    scene = dataclasses.replace(fourbar_scene, mechanism=dataclasses.replace(mech, drive=drive))
    solver = MechanismSolver(scene)
    t = 0.3
    by_time = solver.at_time(t)
    # θ(t) = θ0 + ω t + ε t²/2, θ̇ = ω + ε t (docs/scene-format.md §1.1)
    assert by_time.theta == pytest.approx(drive.theta0 + 4.0 * t + 3.0 * t * t)
    assert by_time.omega == pytest.approx(4.0 + 6.0 * t)
    assert by_time.epsilon == 6.0
    by_angle = solver.solve(by_time.theta)
    assert by_angle.omega == pytest.approx(by_time.omega, rel=1e-14)
    close(by_angle.accelerations, by_time.accelerations, 1e-13)
    with pytest.raises(InputError, match="never reaches"):
        solver.solve(drive.theta0 - 2.0)


def test_jacobian_is_the_derivative_of_the_constraints(paper_solver):
    # central differences of Φ along each coordinate, at a configuration off the solution
    # (the Jacobian is exact everywhere, not only where Φ = 0)
    cs = paper_solver.constraints
    rng = np.random.default_rng(7)
    p = cs.reference0 + 0.01 * rng.standard_normal(cs.reference0.shape)
    R = np.array([rotation_matrix(rng.standard_normal(3), 0.3) for _ in range(cs.n_bodies)])
    theta = 0.4
    ev = cs.evaluate(p, R, theta)
    h = 1e-6
    fd = np.empty_like(ev.jacobian)
    for k in range(cs.n_coordinates):
        b, j = divmod(k, 6)
        dq = np.zeros((cs.n_bodies, 3))
        dq[b, j % 3] = h
        if j < 3:  # scaled translation p / L
            plus = cs.evaluate(p + dq * cs.length, R, theta, jacobian=False).phi
            minus = cs.evaluate(p - dq * cs.length, R, theta, jacobian=False).phi
        else:  # global rotation vector: R -> exp([δφ]×) R
            rp = R.copy()
            rm = R.copy()
            rp[b] = rotation_matrix(dq[b], h) @ R[b]
            rm[b] = rotation_matrix(dq[b], -h) @ R[b]
            plus = cs.evaluate(p, rp, theta, jacobian=False).phi
            minus = cs.evaluate(p, rm, theta, jacobian=False).phi
        fd[:, k] = (plus - minus) / (2 * h)
    close(ev.jacobian, fd, 1e-8)
    d_theta = (
        cs.evaluate(p, R, theta + h, jacobian=False).phi
        - cs.evaluate(p, R, theta - h, jacobian=False).phi
    ) / (2 * h)
    close(ev.phi_theta, d_theta, 1e-8)


def test_nodes_on_no_body_stay_fixed(fourbar_scene):
    nodes = dict(fourbar_scene.nodes) | {50: (1.0, 2.0, 3.0)}
    scene = dataclasses.replace(fourbar_scene, nodes=MappingProxyType(nodes))
    state = kinematics(scene, 2.0)
    close(state.position(50), [1.0, 2.0, 3.0], 0)
    assert not np.any(state.velocity(50))
    assert not np.any(state.acceleration(50))
    motion = state.node_body_motion()
    assert motion.bodies[int(np.flatnonzero(motion.nodes == 50)[0])] == "ground"


def test_previous_state_must_belong_to_the_mechanism(fourbar_scene, slider_scene):
    other = kinematics(slider_scene, 0.5)
    with pytest.raises(InputError, match="another mechanism"):
        MechanismSolver(fourbar_scene).solve(1.0, previous=other)


def test_bundled_paper_scene_moves_like_the_test_copy(paper_solver):
    # examples/paper_linkage.toml (docs/cli.md §2.6), tests/scenes/kinematics/paper_mechanism.toml
    # both follow docs/paper-model.md §2; their rigid-body motion must be the same
    example = load_scene(Path(__file__).parents[1] / "examples" / "paper_linkage.toml")
    thetas = np.radians([0.0, 90.0, 213.0])
    for ours, theirs in zip(
        paper_solver.sweep(thetas), MechanismSolver(example).sweep(thetas), strict=True
    ):
        assert ours.node_ids == theirs.node_ids
        close(theirs.positions, ours.positions, 1e-13)
        close(theirs.velocities, ours.velocities, 1e-12)
        close(theirs.accelerations, ours.accelerations, 1e-12)


# ------------------------------------------------------------------ the quick Newton per step


@pytest.mark.parametrize("name", ["paper_mechanism", "fourbar", "slider_crank"])
def test_quick_newton_equals_the_full_newton_step_by_step(name):
    """The quick Newton (one factorization for the corrections, no SVD) against the full one.

    Reference: the same solver with ``SolverOptions(quick=False)``, the full Newton of every
    step as before (pivoted QR per iteration, SVD per position). Both converge to rounding, so
    node positions, velocities and accelerations agree to 1e-12 of their peak (observed
    ~2e-14); the conditioning (computed lazily by the quick one) to 1e-12 relative.
    """
    scene = load_scene(SCENES / f"{name}.toml")
    quick = MechanismSolver(scene)
    full = MechanismSolver(scene, SolverOptions(quick=False))
    assert quick.options.quick
    dt = math.radians(3.0) / abs(quick.drive.omega)  # 3-degree steps, as a transient's
    a = b = None
    peaks = np.zeros(3)
    worst = np.zeros(3)
    for step in range(1, 241):  # two revolutions
        a = quick.at_time(step * dt, a)
        b = full.at_time(step * dt, b)
        for k, (x, y) in enumerate(
            ((a.positions, b.positions), (a.velocities, b.velocities),
             (a.accelerations, b.accelerations))
        ):  # fmt: skip
            worst[k] = max(worst[k], float(np.max(np.abs(x - y))))
            peaks[k] = max(peaks[k], float(np.max(np.abs(y))))
        if step % 40 == 0:
            assert a.condition == pytest.approx(b.condition, rel=1e-12)
            assert a.sigma_min == pytest.approx(b.sigma_min, rel=1e-12)
    assert np.all(worst <= 1e-12 * peaks), (worst, peaks)


def test_quick_step_computes_no_singular_values(paper_solver):
    """A well-conditioned step decides its conditioning by the cheap screen, without an SVD."""
    state = paper_solver.solve(math.radians(3.0), previous=paper_solver.solve(0.0))
    point = paper_solver._points[state]
    assert "sigma" not in point.__dict__  # functools.cached_property not filled
    assert 1.0 < state.condition < 100.0  # docs/paper-model.md §2 (as above); now computed
    assert "sigma" in point.__dict__


def test_quick_newton_falls_back_near_a_toggle():
    """Near the parallelogram's change point the screen defers to the SVD: same warning."""
    scene = load_scene(SCENES / "parallelogram.toml")
    quick = MechanismSolver(scene)
    full = MechanismSolver(scene, SolverOptions(quick=False))
    with pytest.warns(NearSingularWarning):
        a = quick.solve(math.pi - 1e-6)
    with pytest.warns(NearSingularWarning):
        b = full.solve(math.pi - 1e-6)
    # Both converge to rounding, but here the position is determined only to ~condition x eps
    # = 7e6 x 1.1e-16 ~ 1e-9 along the singular direction, and sigma_min (~1e-6, proportional
    # to the distance from the change point) moves by that: ~1e-3 relative at most.
    assert a.condition == pytest.approx(b.condition, rel=1e-3)
    close(a.positions, b.positions, 1e-8)


def test_small_rotation_is_orthogonal_and_close_to_the_exponential():
    """``_small_rotation`` (I + [φ]× + [φ]×²/2) R, the quick Newton's update for corrections.

    Closed form: Eᵀ E = I + [φ]×⁴ / 4, so at |φ| = 1e-4 (its largest use) the orthogonality
    defect is 2.5e-17 plus the rounding of the products (measured 8.9e-16; bound 1e-13, 100x
    that, still 1e5 below the 1e-8 defect of a first-order update I + [φ]×). It differs from
    exp([φ]×) R by the remainder of the series from the third order, ≤ |φ|³/6 (1 + |φ|) = 1.7e-13
    in the 2-norm (measured 1.6e-13: the bound is attained; 3e-13 adds the products' rounding).
    """
    from modalink.kinematics.solver import _SMALL_ANGLE, _small_rotation

    rng = np.random.default_rng(3)
    R = np.array([rotation_matrix(rng.standard_normal(3), a) for a in (0.3, 1.7, 2.9)])
    phi = rng.standard_normal((3, 3))
    phi *= _SMALL_ANGLE / np.linalg.norm(phi, axis=1, keepdims=True)
    out = _small_rotation(phi, R)
    gram = np.swapaxes(out, 1, 2) @ out
    assert np.max(np.abs(gram - np.eye(3))) <= 1e-13
    exact = np.array([rotation_matrix(p / np.linalg.norm(p), np.linalg.norm(p)) for p in phi])
    assert np.max(np.abs(out - exact @ R)) <= 3e-13


def test_quick_step_stops_when_the_next_correction_is_round_off(paper_solver, monkeypatch):
    """A 3-degree step of the paper linkage: two corrections, one residual-only evaluation.

    The chord iteration contracts by about the prediction's error (~1e-5 here), so after the
    second correction (~1e-10) the next one extrapolates below 1e-14 and the iteration stops;
    the position is still the full Newton's to 1e-12 of its peak (test above, and here).
    """
    from modalink.kinematics.constraints import ConstraintStructure

    start = paper_solver.solve(0.0)
    full = MechanismSolver(paper_solver.scene, SolverOptions(quick=False))
    reference = full.solve(math.radians(3.0), previous=full.solve(0.0))
    calls = {True: 0, False: 0}
    original = ConstraintStructure.evaluate

    def counted(self, p, R, theta, jacobian=True):
        calls[jacobian] += 1
        return original(self, p, R, theta, jacobian)

    monkeypatch.setattr(ConstraintStructure, "evaluate", counted)
    state = paper_solver.solve(math.radians(3.0), previous=start)
    assert calls == {True: 2, False: 1}
    close(state.positions, reference.positions, 1e-12)
