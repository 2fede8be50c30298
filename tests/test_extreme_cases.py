"""Extreme cases (issue 6 item 3): each is handled with bounded, verified results or refused
with a clear message, never NaN, overflow or silent growth."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from modalink import load_scene
from modalink.analyses.transient import simulate
from modalink.exceptions import InputError, KinematicsError, SingularSystemError, StabilityError
from modalink.kinematics import MechanismSolver, NearSingularWarning
from modalink.scene import Damping
from modalink.scene.types import Support
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time import (
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    Newmark,
)
from modalink.validation import linkages as lk

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
LUMPED = ROOT / "tests" / "scenes" / "paper_theta0_lumped.toml"
FRAME = ROOT / "tests" / "scenes" / "frame.toml"
TRIPLE_ROCKER = ROOT / "tests" / "scenes" / "kinematics" / "triple_rocker.toml"
PAPER_DT = 0.0005235  # examples/paper_linkage.toml: 3 degrees of crank rotation at 100 rad/s
#: elements of the paper linkage marked "# axis" in examples/paper_linkage.toml (0.01 m pins)
AXIS_ELEMENTS = {3, 4, 11, 12, 13, 14, 19, 20, 21, 22}
#: physically sane bound on the elastic displacements of the 0.2 m-scale steel linkage at
#: 100 rad/s: 5 cm and 0.1 rad (the paper's Fig. 2 shows millimetres and milliradians)
SANE_TRANSLATION = 0.05
SANE_ROTATION = 0.1


def with_transient(scene, **kw):
    req = scene.analysis.transient
    modal = kw.pop("modal", {})
    return dataclasses.replace(req, modal=dataclasses.replace(req.modal, **modal), **kw)


def assert_bounded(result, translation=SANE_TRANSLATION, rotation=SANE_ROTATION):
    for key, values in result.series.items():
        assert np.all(np.isfinite(values)), key
        bound = rotation if key.split(".")[1].startswith("r") else translation
        assert np.abs(values).max() < bound, (key, np.abs(values).max())


def peak(result):
    return max(np.abs(v).max() for v in result.series.values())


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def lumped():
    return load_scene(LUMPED)


# ------------------------------------------------------------------ the paper scene at its dt


def test_paper_scene_average_acceleration_stays_bounded(paper):
    # omega_max dt = 785 at dt = 0.5235 ms, yet the trapezoidal rule is unconditionally
    # stable: a quarter revolution of the moving linkage (30 steps) stays physical.
    result = simulate(paper, "direct", request=with_transient(paper, revolutions=0.25))
    assert len(result.time) == 31
    assert_bounded(result)
    assert peak(result) > 1e-5  # the inertia loads do deform the linkage


def test_paper_scene_central_difference_refused_quoting_both_numbers(paper):
    mats = paper.at().matrices()
    system = LinearSystem(K=mats.K, M=mats.M)
    n = mats.n
    with pytest.raises(StabilityError) as err:
        CentralDifference().solve(system, np.zeros(n), np.zeros(n), PAPER_DT, 10)
    msg = str(err.value)
    dt_cr = 2.0 / system.highest_frequency  # Omega_cr = 2 (Hughes §9.1)
    assert f"dt = {PAPER_DT!r} s" in msg
    assert f"dt_cr = {dt_cr!r} s" in msg
    # the scene-level request is refused too (moving mechanisms integrate with the
    # unconditionally stable Newmark family only: newmark, hht, generalized-alpha)
    req = with_transient(paper, integrator="central-difference", revolutions=0.05)
    with pytest.raises(InputError, match="central-difference"):
        simulate(paper, "direct", request=req)


def _modal_coordinates(history, mass_phi):
    return np.asarray(history.u) @ mass_phi, np.asarray(history.v) @ mass_phi


def test_generalized_alpha_removes_spurious_high_frequencies(lumped):
    # The paper linkage frozen at theta = 0 (lumped, 77 massless DOFs) under a suddenly
    # applied constant load, undamped, at the paper's dt: modes with omega dt > pi cannot be
    # resolved (dt/T > 1/2). Reference: average acceleration at dt/100.
    config = lumped.at()
    mats = config.matrices()
    R = config.load_vector(mats, 0.05)  # the 50 N harmonic load at its crest, as a step
    system = LinearSystem(K=mats.K, M=mats.M, load=lambda t: R)
    modes = solve_modes(mats.K, mats.M, mats.n - mats.massless_dofs, solver="dense")
    phi = np.asarray(modes.shapes)
    w = np.sqrt(np.asarray(modes.eigenvalues))
    mass_phi = mats.M @ phi
    q_static = (phi.T @ R) / w**2
    n0 = np.zeros(mats.n)
    n_steps, fine = 40, 100

    ref = Newmark().solve(system, n0, n0, PAPER_DT / fine, n_steps * fine)
    q_ref, _ = _modal_coordinates(ref, mass_phi)
    q_ref = q_ref[::fine]
    low = w * PAPER_DT < 2 * math.pi * 0.1  # dt/T < 0.1: resolved
    high = w * PAPER_DT > math.pi  # dt/T > 1/2: unresolvable
    assert low.sum() >= 5
    assert high.sum() >= 40

    def dynamic_energy(q, qd):
        # energy of the oscillation about the static solution, per mode
        return 0.5 * (qd**2 + w**2 * (q - q_static) ** 2)

    results = {}
    for name, integrator in (("newmark", Newmark()), ("ga", GeneralizedAlpha(0.5))):
        hist = integrator.solve(system, n0, n0, PAPER_DT, n_steps)
        assert np.all(np.isfinite(hist.u))
        q, qd = _modal_coordinates(hist, mass_phi)
        e = dynamic_energy(q, qd)
        low_error = np.abs(q[:, low] - q_ref[:, low]).max() / np.abs(q_ref[:, low]).max()
        results[name] = (e[1, high].sum(), e[-1, high].sum(), low_error)
    nm_start, nm_end, nm_low = results["newmark"]
    ga_start, ga_end, ga_low = results["ga"]
    # Newmark keeps the spurious content (rho = 1), generalized-alpha removes it
    assert nm_end == pytest.approx(nm_start, rel=1e-6)
    assert ga_end < 1e-4 * nm_end
    # ... while the resolved modes stay as accurate (both second order)
    # (40 steps; the mode at dt/T ~ 0.1 carries 3 % period error, Bathe §9.4)
    assert nm_low < 0.1
    assert ga_low < 1.5 * nm_low


# ------------------------------------------------------------------ zero damping


def test_average_acceleration_conserves_energy_of_undamped_free_vibration():
    # Hughes §9.1: the trapezoidal rule conserves E = (v'Mv + u'Ku)/2 exactly in free vibration
    scene = load_scene(FRAME)
    mats = scene.at().matrices()
    system = LinearSystem(K=mats.K, M=mats.M)
    u0 = np.linalg.solve(mats.K.toarray(), np.ones(mats.n))  # a static shape
    hist = Newmark().solve(system, u0, np.zeros(mats.n), PAPER_DT, 500)
    u, v = np.asarray(hist.u), np.asarray(hist.v)
    energy = 0.5 * (
        np.einsum("ij,ij->i", v, (mats.M @ v.T).T) + np.einsum("ij,ij->i", u, (mats.K @ u.T).T)
    )
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)


def _revolution_peaks(result, revolutions):
    """Peak |u| of each output over each revolution, shape (outputs, revolutions)."""
    return np.array(
        [
            [np.abs(c).max() for c in np.array_split(v[1:], revolutions)]
            for v in result.series.values()
        ]
    )


def test_undamped_moving_linkage_is_bounded(paper):
    # Without damping the moving linkage is not an energy-conserving system (time-varying
    # matrices, crank-angle-dependent inertia loads), so the bound is checked, not constancy:
    # no NaN, physical amplitudes, and no exponential growth from one revolution to the next.
    # (Undamped, free-vibration content accumulates: mode 1, 32.56 Hz, lies 2 % above the
    # second crank harmonic, 31.83 Hz, so the envelope beats with a ~22-revolution period.)
    undamped = dataclasses.replace(paper, damping=Damping())
    result = simulate(undamped, "direct", request=with_transient(undamped, revolutions=2.0))
    assert result.damping == "no damping"
    assert_bounded(result)
    peaks = _revolution_peaks(result, 2)
    assert np.all(peaks[:, 1] <= 2.0 * peaks[:, 0])


@pytest.mark.slow
def test_undamped_moving_linkage_many_revolutions(paper):
    undamped = dataclasses.replace(paper, damping=Damping())
    result = simulate(undamped, "direct", request=with_transient(undamped, revolutions=10.0))
    assert_bounded(result)
    peaks = _revolution_peaks(result, 10)
    # sub-exponential: the second five revolutions at most 3x the first five (16-revolution
    # runs give 1.9x; an instability would grow by a constant factor per step)
    assert np.all(peaks[:, 5:].max(axis=1) <= 3.0 * peaks[:, :5].max(axis=1))


# ------------------------------------------------------------------ crank speed x 10


def test_crank_speed_times_ten(paper):
    drive = dataclasses.replace(paper.mechanism.drive, omega=10 * paper.mechanism.drive.omega)
    fast = dataclasses.replace(paper, mechanism=dataclasses.replace(paper.mechanism, drive=drive))
    # the same 3 degrees per step: dt / 10, half a revolution = 60 steps
    req = with_transient(fast, dt=PAPER_DT / 10, revolutions=0.5)
    result = simulate(fast, "direct", request=req)
    assert len(result.time) == 61
    for values in result.series.values():
        assert np.all(np.isfinite(values))
    base = simulate(paper, "direct", request=with_transient(paper, revolutions=0.5))
    # rigid-body inertia loads scale as omega^2 = 100: the linear elastic response follows
    ratio = peak(result) / peak(base)
    assert 10.0 < ratio < 1000.0


# ------------------------------------------------------------------ massless DOFs


def test_massless_dofs_direct_and_modal_agree(lumped):
    assert lumped.at().matrices().massless_dofs == 77
    req = with_transient(lumped, duration=0.02, modal={"count": "all", "static_correction": True})
    direct = simulate(lumped, "direct", request=req)
    modal = simulate(lumped, "modal", request=req)
    assert modal.modes == 145 - 77
    for key in direct.series:
        assert np.all(np.isfinite(direct.series[key]))
        err = np.abs(modal.series[key] - direct.series[key]).max()
        assert err <= 1e-8 * np.abs(direct.series[key]).max(), key


# ------------------------------------------------------------------ near-rigid axes


def stiffen_axes(scene, factor, damping=None):
    steel = scene.materials["steel"]
    stiff = dataclasses.replace(steel, name="stiff", E=steel.E * factor, G=steel.G * factor)
    elements = tuple(
        dataclasses.replace(e, material="stiff") if e.id in AXIS_ELEMENTS else e
        for e in scene.elements
    )
    return dataclasses.replace(
        scene,
        materials={**scene.materials, "stiff": stiff},
        elements=elements,
        damping=scene.damping if damping is None else damping,
    )


def test_stiff_axes_modes_certified_and_converging(paper):
    # E x 1e2 and x 1e4 on the 0.01 m axes: certified, and the low frequencies converge to the
    # rigid-axis limit from below (stiffening raises every frequency; Rayleigh's principle)
    base = solve_modes(*_km(paper.at()), 6, solver="subspace")
    previous = np.asarray(base.frequencies_hz)
    for factor in (1e2, 1e4):
        modes = solve_modes(*_km(stiffen_axes(paper, factor).at()), 6, solver="subspace")
        assert modes.certificate.sturm_ok
        f = np.asarray(modes.frequencies_hz)
        assert np.all(f >= previous * (1 - 1e-9))
        previous = f
    assert previous[0] == pytest.approx(33.913, abs=2e-3)  # the x1e4 value, converged


def _km(config):
    """K and M of a configuration (``scene.at(theta)``)."""
    mats = config.matrices()
    return mats.K, mats.M


def test_near_rigid_axes_eigen_is_certified_or_refused_clearly(paper):
    K, M = _km(stiffen_axes(paper, 1e8).at())
    try:
        modes = solve_modes(K, M, 6, solver="subspace")
    except SingularSystemError as exc:  # the current behaviour (see the xfail below)
        message = str(exc)
    else:
        assert modes.certificate.sturm_ok
        assert np.all(np.isfinite(modes.frequencies_hz))
        return
    # refused with a message that names ill-conditioning, not only rigid-body modes
    assert "too ill-conditioned" in message


@pytest.mark.xfail(
    strict=True,
    raises=SingularSystemError,
    reason=(
        "known limit: with E x 1e8 on the axis elements the lowest eigenvalue is ~1e-15 of "
        "max(k_ii/m_ii), below what double precision resolves, and solve_modes refuses K as "
        "singular (zero test |lambda| <= 1e-14 max(k_ii/m_ii) in solvers/eigen/interface.py; "
        "pivot ratio < 1e-15 in solvers/eigen/_linalg.py). K is positive definite (the cluster "
        "check of modalink.assembly.singular passes) and the direct transient runs; the refusal "
        "message names the ill-conditioning (test above)"
    ),
)
def test_near_rigid_axes_modes_are_certified(paper):
    K, M = _km(stiffen_axes(paper, 1e8).at())
    modes = solve_modes(K, M, 6, solver="subspace")
    assert modes.certificate.sturm_ok
    assert modes.frequencies_hz[0] == pytest.approx(33.913, abs=0.01)


def test_near_rigid_axes_transient_is_bounded(paper):
    # 'ratios' damping needs modes (refused as above), so run undamped; the direct path
    # does not need the eigen-solution
    req = with_transient(paper, revolutions=0.25)
    rigid = stiffen_axes(paper, 1e8, damping=Damping())
    with pytest.raises(SingularSystemError, match="singular"):
        simulate(stiffen_axes(paper, 1e8), "direct", request=req)  # clear refusal
    result = simulate(rigid, "direct", request=req)
    assert_bounded(result)
    moderate = simulate(stiffen_axes(paper, 1e4, damping=Damping()), "direct", request=req)
    for key in result.series:
        scale = np.abs(moderate.series[key]).max()
        assert np.abs(result.series[key] - moderate.series[key]).max() < 0.05 * scale, key


# ------------------------------------------------------------------ dt x 100


def test_dt_times_hundred(paper):
    dt = 100 * PAPER_DT  # 300 degrees of crank rotation per step
    result = simulate(paper, "direct", request=with_transient(paper, dt=dt, revolutions=10.0))
    assert len(result.time) == 13
    assert_bounded(result)  # unconditionally stable: bounded, though not accurate
    mats = paper.at().matrices()
    system = LinearSystem(K=mats.K, M=mats.M)
    with pytest.raises(StabilityError, match=rf"dt = {dt!r} s is not below .* dt_cr = "):
        CentralDifference().solve(system, np.zeros(mats.n), np.zeros(mats.n), dt, 5)


# ------------------------------------------------------------------ near a toggle position


@pytest.fixture(scope="module")
def triple_rocker():
    scene = load_scene(TRIPLE_ROCKER)
    nodes = scene.nodes
    a = math.hypot(nodes[2][0], nodes[2][2])
    b = math.dist(nodes[2], nodes[3])
    c = math.dist(nodes[3], nodes[4])
    d = nodes[4][0]
    # theta* = +92.29 deg (tests/test_kinematics.py, linkages.fourbar_toggle_angles)
    toggle = float(lk.fourbar_toggle_angles(a, b, c, d)[1])
    assert math.degrees(toggle) == pytest.approx(92.29, abs=0.01)
    return scene, toggle


def test_ground_pivots_are_pinned_in_the_elastic_model(triple_rocker):
    # A revolute joint to the ground pins its node (docs/scene-format.md §1.1: the moving body's
    # element ends rotate about the axis): the rocker's pivot (node 4) needs no extra support, and
    # the same model as with an explicit support at node 4 results.
    scene, toggle = triple_rocker
    theta = toggle - math.radians(1.0)
    plain = solve_modes(*_km(scene.at(theta)), 3, solver="dense")
    pinned = dataclasses.replace(scene, supports=(Support(node=4, fixed=_ALL),))
    explicit = solve_modes(*_km(pinned.at(theta)), 3, solver="dense")
    np.testing.assert_allclose(plain.eigenvalues, explicit.eigenvalues, rtol=1e-12)


def test_modes_near_the_toggle(triple_rocker):
    scene, toggle = triple_rocker
    pinned = scene  # the ground pivots are pinned by their joints
    f1 = {}
    for dist in (math.radians(1.0), 1e-4, 1e-7):
        mats = pinned.at(toggle - dist).matrices()
        modes = solve_modes(mats.K, mats.M, 3, solver="dense")
        assert modes.certificate.sturm_ok
        f1[dist] = float(modes.frequencies_hz[0])
    # at the toggle coupler and rocker are collinear: the lowest stiffness vanishes like the
    # distance to it, so f1 ~ sqrt(distance) (1000x closer: sqrt(1000) = 31.6x lower)
    assert f1[1e-4] / f1[1e-7] == pytest.approx(math.sqrt(1000.0), rel=0.1)
    assert f1[math.radians(1.0)] > f1[1e-4] > f1[1e-7] > 0.0
    # closer still the kinematics warns, and beyond it refuses
    with pytest.warns(NearSingularWarning, match="nearly singular position"):
        MechanismSolver(pinned).solve(toggle - 1e-11)
    with pytest.raises(KinematicsError, match="toggle"):
        pinned.at(toggle + 1e-3)


_ALL = ("ux", "uy", "uz", "rx", "ry", "rz")
