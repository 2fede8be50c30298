"""Joint forces and the drive torque of the KED transient (modalink.analyses.loads).

References: the rigid-body power balance (modalink.validation.power: Uicker, Pennock & Shigley,
the method of virtual work), the virtual-power identity of the element forces, Newton's third
law at each joint node and the momentum balance of each body (its mass from ρ A L).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import modalink.analyses.transient as transient
from modalink.analyses.loads import LoadRecorder, load_recovery
from modalink.assembly import load_scene, parse_scene
from modalink.assembly.mesh import build_mesh
from modalink.assembly.parametric import parametric_model
from modalink.kinematics import MechanismSolver
from modalink.scene.types import Scene
from modalink.validation.power import rigid_power_balance

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
FOURBAR = ROOT / "tests" / "scenes" / "kinematics" / "fourbar.toml"


def _stiffer(scene: Scene, factor: float) -> Scene:
    """The scene with E and G of every material times ``factor`` (ν unchanged)."""
    mats = {
        k: dataclasses.replace(m, E=m.E * factor, G=m.G * factor)
        for k, m in scene.materials.items()
    }
    return dataclasses.replace(scene, materials=mats)


def _fourbar_text() -> str:
    return FOURBAR.read_text() + (
        "\n[analysis.transient]\ndt = 0.005\nrevolutions = 1\nforces = true\n"
        'outputs = [ { node = 4, dofs = ["ux", "ry"] } ]\n'
    )


def _fourbar() -> Scene:
    return parse_scene(_fourbar_text(), "fourbar_forces.toml")


def _paper(revolutions: float = 1.0, factor: float = 1.0, **options: Any) -> Scene:
    scene = _stiffer(load_scene(PAPER), factor)
    req = scene.analysis.transient
    assert req is not None
    req = dataclasses.replace(req, revolutions=revolutions, forces=True, **options)
    return dataclasses.replace(scene, analysis=dataclasses.replace(scene.analysis, transient=req))


def test_drive_torque_of_stiff_paper_linkage_equals_rigid_power_balance() -> None:
    # E and G x 1e4: the elastic displacements fall like 1/E and with them the elastic part of
    # the drive torque (the power of the elastic accelerations); two revolutions, compared over
    # the second (the first carries the start-up transient of the static initial state).
    # The stiff model's lowest mode is 3.3 kHz, ω dt = 11 at the scene's dt: Newmark's average
    # acceleration does not damp such unresolved modes (its error then grows over the turn),
    # generalized-α with ρ∞ = 0.5 does
    scene = _paper(revolutions=2.0, factor=1e4, integrator="generalized-alpha", rho_inf=0.5)
    result = transient.simulate(scene, "direct")
    assert result.drive_torque is not None
    assert result.rigid_drive_torque is not None
    half = len(result.time) // 2
    total = result.drive_torque[half:]
    rigid = result.rigid_drive_torque[half:]
    peak = float(np.max(np.abs(rigid)))
    # measured 7.2e-5 of the peak (312 N m); 1e-3 is the acceptance level, 14x room
    assert float(np.max(np.abs(total - rigid))) <= 1e-3 * peak
    # the reference is not trivially the recovery: the real linkage's torque differs from it
    # by its elastic part (measured 85 % of the peak; E x 100 gives 0.3 %)
    real = transient.simulate(_paper(revolutions=1.0), "direct")
    assert real.drive_torque is not None
    assert real.rigid_drive_torque is not None
    assert float(np.max(np.abs(real.drive_torque - real.rigid_drive_torque))) > 0.1 * peak


def _fourbar_loaded() -> Scene:
    """The four-bar with point masses at a pin (A), at the rocker's ground pivot (D) and in a
    link, and a harmonic force and moment at pin B."""
    text = (
        _fourbar_text()
        + """
[[masses]]
node = 3
mass = 0.4
inertia = [1e-4, 2e-4, 3e-4]

[[masses]]
node = 5
mass = 0.3
inertia = [1e-4, 1e-4, 1e-4]

[[masses]]
node = 7
mass = 0.2
inertia = [2e-4, 1e-4, 1e-4]

[[loads]]
node = 4
force = [3.0, -1.0, 2.0]
moment = [0.1, 0.5, -0.2]
time = { harmonic = { frequency_hz = 5.0, phase_deg = 30.0 } }
"""
    )
    return parse_scene(text, "fourbar_loaded.toml")


@pytest.mark.parametrize("name", ["paper", "fourbar", "fourbar-loaded"])
def test_drive_torque_of_a_static_state_equals_the_power_balance(name: str) -> None:
    # for U = K⁻¹ R (no elastic rates) the element forces' virtual power along the rigid
    # velocity field is exactly the rigid power balance (k_e kills rigid fields, the joints'
    # reactions do no work): an identity, met to round-off (measured 8e-12 of the peak torque)
    scenes = {
        "paper": lambda: load_scene(PAPER),
        "fourbar": _fourbar,
        "fourbar-loaded": _fourbar_loaded,
    }
    scene = scenes[name]()
    model = parametric_model(scene)
    recovery = load_recovery(scene, model)
    kin = MechanismSolver(scene)
    assert scene.mechanism is not None
    omega = scene.mechanism.drive.omega
    worst = 0.0
    peak = 0.0
    for theta in np.linspace(0.0, 2.0 * math.pi, 7, endpoint=False):
        state = kin.solve(float(theta), omega=omega, epsilon=0.0)
        t = 0.013 * theta  # the load's phase
        pm = model.at(state, t)
        u = spla.spsolve(pm.K.tocsc(), pm.R)
        zero = np.zeros_like(u)
        got = recovery.at(state, t, u, zero, zero).drive_torque
        # the reference assembles the model afresh at the position (configure)
        want = rigid_power_balance(scene, state, t).torque
        worst = max(worst, abs(got - want))
        peak = max(peak, abs(want))
    assert worst <= 1e-9 * peak  # round-off of sums of kN-size forces, 125x the measured


class _Capture(LoadRecorder):
    """A recorder that also keeps every step's state and elastic solution."""

    steps: list[tuple[Any, ...]] = []

    def __call__(self, step: int, t: float, u: Any, v: Any, a: Any) -> None:
        super().__call__(step, t, u, v, a)
        _Capture.steps.append((self.state_at(t), t, u.copy(), v.copy(), a.copy()))


def _owner(scene: Scene, mesh: Any, elem_body: Any) -> dict[int, str]:
    """The body that a node's point masses and loads belong to (docs/theory.md §10.2)."""
    assert scene.mechanism is not None
    owner = {int(n): str(elem_body[e]) for e, pair in enumerate(mesh.conn) for n in pair}
    for joint in scene.mechanism.joints:
        first, second = joint.bodies
        body = second if first == "ground" else first if second == "ground" else first
        for node in joint.nodes if joint.node is None else (joint.node,):
            owner[mesh.index(node)] = body
    return owner


@pytest.mark.parametrize("name", ["paper", "fourbar", "fourbar-loaded"])
def test_joint_forces_balance_at_every_step(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    scenes = {"paper": _paper, "fourbar": _fourbar, "fourbar-loaded": _fourbar_loaded}
    scene = scenes[name]()
    assert scene.mechanism is not None
    _Capture.steps = []
    monkeypatch.setattr(transient, "LoadRecorder", _Capture)
    result = transient.simulate(scene, "direct")
    assert result.joint_forces is not None
    assert result.joint_moments is not None
    mech = scene.mechanism
    mesh = build_mesh(scene)
    model = parametric_model(scene)
    damping = transient.damping_model(scene)
    recovery = load_recovery(scene, model, (damping.alpha, damping.beta))
    body_of = mech.body_of_element()
    elem_body = np.array([body_of[int(p)] for p in mesh.parent])
    owner = _owner(scene, mesh, elem_body)
    # each element's mass from ρ A L; its rigid momentum rate m (a_i + a_j) / 2 is exact for
    # the affine acceleration field of a rigid body, lumped or consistent
    mass = mesh.props["rho"] * mesh.props["A"] * mesh.lengths()
    g = np.asarray(scene.model.gravity)
    bodies = [b.name for b in mech.bodies if b.name != "ground"]
    peak_f = max(float(np.max(np.abs(f))) for f in result.joint_forces.values())
    peak_m = max(float(np.max(np.abs(m))) for m in result.joint_moments.values())
    third = body = hinge = 0.0
    assert len(_Capture.steps) == len(result.time)
    for step, (state, t, u, v, a) in enumerate(_Capture.steps):
        f = recovery.end_forces(state, u, v, a)
        acc = mesh.interpolate(np.asarray(state.accelerations))
        # the elastic inertia, and the mass-proportional damping (a drag on the elastic rates)
        raw = model.raw_displacements(state, a + damping.alpha * v)
        # each node's own point masses (inertia and weight) less its loads
        node: dict[int, Any] = {}
        for pm in scene.masses:
            n = mesh.index(pm.node)
            node[n] = node.get(n, 0.0) + pm.mass * (raw[6 * n : 6 * n + 3] + acc[n] - g)
        for ld in scene.loads:
            n = mesh.index(ld.node)
            node[n] = node.get(n, 0.0) - float(ld.time(t)) * np.asarray(ld.force)
        # Newton's third law: the first body's element ends at the node take the opposite,
        # less the node's own share
        for joint in mech.joints:
            if joint.type != "revolute" or "ground" in joint.bodies or joint.node is None:
                continue
            n = mesh.index(joint.node)
            first = node.get(n, np.zeros(3))
            for end in (0, 1):
                on = (mesh.conn[:, end] == n) & (elem_body == joint.bodies[0])
                first = first + f[on, 6 * end : 6 * end + 3].sum(axis=0)
            third = max(third, float(np.max(np.abs(first + result.joint_forces[joint.name][step]))))
            axis = np.asarray(state.body_rotation(joint.bodies[0])) @ np.asarray(joint.axis)
            hinge = max(hinge, abs(float(axis @ result.joint_moments[joint.name][step])))
        # each body: the forces of its joints balance gravity, its loads and its inertia
        _, m_e, edofs = model.element_matrices(state)
        elastic = np.einsum("eij,ej->ei", m_e, raw[edofs])
        for name_b in bodies:
            sel = elem_body == name_b
            ends = 0.5 * (acc[mesh.conn[sel, 0]] + acc[mesh.conn[sel, 1]])
            rigid = (mass[sel, None] * (ends - g)).sum(axis=0)
            inertia = rigid + elastic[sel][:, [0, 1, 2]].sum(0) + elastic[sel][:, [6, 7, 8]].sum(0)
            inertia = inertia + sum((x for n, x in node.items() if owner[n] == name_b), np.zeros(3))
            joints = np.zeros(3)
            for joint in mech.joints:
                force = result.joint_forces[joint.name][step]
                if joint.bodies[1] == name_b:
                    joints += force
                elif joint.bodies[0] == name_b:
                    joints -= force
            body = max(body, float(np.max(np.abs(joints - inertia))))
    # sums of element forces of size peak_f: round-off, measured 8e-12 (third law) and
    # 1.5e-11 (bodies) of the peak joint force
    assert third <= 1e-8 * peak_f
    assert body <= 1e-8 * peak_f
    # the hinges release the rotation about their axis: no moment about it (measured 2e-15
    # of the peak moment)
    assert hinge <= 1e-9 * peak_m


def test_forces_in_the_json_document_only_when_asked() -> None:
    scene = _fourbar()
    doc = transient.simulate(scene, "modal").to_json()
    assert set(doc["joint_forces"]) == {"O", "A", "B", "D"}
    assert len(doc["drive_torque"]) == len(doc["time"])
    assert np.asarray(doc["joint_forces"]["A"]).shape == (len(doc["time"]), 3)
    req = scene.analysis.transient
    assert req is not None
    plain = transient.simulate(scene, "direct", request=dataclasses.replace(req, forces=False))
    assert "drive_torque" not in plain.to_json()
    assert plain.joint_forces is None


def test_modal_path_with_every_mode_gives_the_direct_forces() -> None:
    # with every mode the modal path solves the direct path's equations (to round-off), so
    # its recovered forces are the same; measured 7e-12 of the peak force
    scene = _fourbar()
    req = scene.analysis.transient
    assert req is not None
    req = dataclasses.replace(req, modal=dataclasses.replace(req.modal, count="all"))
    direct = transient.simulate(scene, "direct", request=req)
    modal = transient.simulate(scene, "modal", request=req)
    assert direct.joint_forces is not None
    assert modal.joint_forces is not None
    peak = max(float(np.max(np.abs(f))) for f in direct.joint_forces.values())
    for name, f in direct.joint_forces.items():
        assert np.max(np.abs(modal.joint_forces[name] - f)) <= 1e-7 * peak


def test_simulate_writes_the_loads_files_and_the_report_has_the_section(tmp_path: Path) -> None:
    from modalink.analyses import summarize
    from modalink.analyses.run import RunResult
    from modalink.cli.main import main
    from modalink.reports.html import write_report

    scene = _fourbar()
    path = tmp_path / "fourbar.toml"
    path.write_text(_fourbar_text())
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--path", "direct", "-o", str(out)]) == 0
    for name in ("loads_direct.csv", "loads_direct.npz", "loads_direct.md", "loads_direct.json"):
        assert (out / name).stat().st_size > 100, name
    for name in ("torque_direct.png", "joint_forces_direct.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    peaks = json.loads((out / "loads_direct.json").read_text())["peaks"]
    assert [p["joint"] for p in peaks] == ["O", "A", "B", "D", "drive torque"]
    table = np.loadtxt(out / "loads_direct.csv", delimiter=",", skiprows=2)
    result = transient.simulate(scene, "direct")
    assert result.joint_forces is not None
    # the CSV holds the result's values (written with 10 significant digits)
    np.testing.assert_allclose(table[:, 4:7], result.joint_forces["O"], rtol=1e-9, atol=1e-9)
    # the report's section, from a run result with this transient only (a whole run of the
    # four-bar adds the comparison and the stability study: half a minute)
    report = tmp_path / "report"
    run_result = RunResult(
        scene=scene,
        summary=summarize(scene),
        modes=None,
        sweep=None,
        transients=(result,),
        comparison=None,
        stability=None,
    )
    # the element stresses: where/when table, every step's series, the most loaded plotted
    assert (out / "stress_direct.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| element | peak abs(σ) (MPa)" in (out / "stresses_direct.md").read_text()
    stresses = np.loadtxt(out / "stresses_direct.csv", delimiter=",", skiprows=2)
    assert result.peak_stress_pa is not None
    assert stresses.shape == (len(result.time), 2 + len(result.peak_stress_pa))
    # the CSV's per-element series peak at the JSON's peak_stress_pa (same recovery, 10 digits)
    ids = sorted(result.peak_stress_pa)
    np.testing.assert_allclose(
        stresses[:, 2:].max(axis=0), [result.peak_stress_pa[e] for e in ids], rtol=1e-9
    )
    with np.load(out / "stresses_direct.npz") as z:
        assert z["sigma"].shape == (len(result.time), len(z["element"]))
    write_report(run_result, report)
    page = (report / "report.html").read_text(encoding="utf-8")
    assert '<h2 id="loads">' in page
    assert "torque_direct.png" in page
    assert "stress_direct.png" in page


def test_modal_damping_is_left_out_and_the_run_says_so() -> None:
    scene = parse_scene(
        _fourbar_text() + "\n[damping]\nmodal = { xi = 0.02 }\n", "fourbar_modal_damping.toml"
    )
    req = scene.analysis.transient
    assert req is not None
    result = transient.simulate(
        scene, "direct", request=dataclasses.replace(req, duration=5 * req.dt, revolutions=None)
    )
    assert result.joint_forces is not None
    assert any("modal damping" in w for w in result.warnings)
    assert "modal damping" in " ".join(result.to_json()["warnings"])
