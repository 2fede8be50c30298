"""Integrator stability study (issue 6 item 2): closed forms, simulated SDOF, scene study."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modalink import load_scene
from modalink.analyses.stability import (
    default_schemes,
    integrator_study,
    measure_sdof,
    scene_study,
)
from modalink.exceptions import InputError
from modalink.reports.stability import write_stability
from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    Newmark,
    highest_frequency,
)
from modalink.validation.integrators import (
    average_acceleration_period_elongation,
    sdof_characteristics,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_linkage.toml"
LUMPED = ROOT / "tests" / "scenes" / "paper_theta0_lumped.toml"
PAPER_DT = 0.0005235  # examples/paper_linkage.toml: 3 degrees of crank rotation at 100 rad/s


@pytest.fixture(scope="module")
def study():
    return integrator_study()


@pytest.fixture(scope="module")
def paper():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def paper_study(paper):
    return scene_study(paper)


# ------------------------------------------------------------------ closed forms


def test_default_schemes_are_the_issue_list():
    s = default_schemes()
    assert list(s) == [
        "newmark_average_acceleration",
        "newmark_strict_gamma0.6",
        "hht_alpha-0.05",
        "hht_alpha-0.3",
        "generalized_alpha_rho0.8",
        "generalized_alpha_rho0.5",
        "central_difference",
    ]
    assert s["newmark_strict_gamma0.6"].satisfies_strict_condition
    assert s["newmark_strict_gamma0.6"].beta == pytest.approx(1.1**2 / 4)


def test_average_acceleration_is_energy_conserving_with_3_2075_percent_elongation(study):
    # Bathe, FEP 1996, §9.4 (Fig. 9.3) / Hughes, FEM 1987, §9.1: the trapezoidal rule has
    # rho = 1 for every dt/T, no algorithmic damping and T_bar/T = Omega / (2 arctan(Omega/2)),
    # i.e. 3.2075 % period elongation at dt/T = 0.1.
    c = study.curve("newmark_average_acceleration")
    np.testing.assert_allclose(c.spectral_radius, 1.0, atol=1e-12)
    np.testing.assert_allclose(c.algorithmic_damping, 0.0, atol=1e-12)
    np.testing.assert_allclose(
        c.period_elongation,
        average_acceleration_period_elongation(c.dt_over_T),
        rtol=1e-7,
        atol=1e-10,  # eigenvalue round-off at small Omega
    )
    at = integrator_study({"aa": Newmark()}, [0.1], measured_at=[0.1])
    assert at.curves[0].period_elongation[0] == pytest.approx(0.032075, abs=5e-7)
    assert at.measured[0].measured_period_elongation == pytest.approx(0.032075, abs=5e-7)
    assert c.rho_infinity == pytest.approx(1.0, abs=1e-12)
    assert math.isinf(c.critical_dt_over_T)


@pytest.mark.parametrize("alpha", [-0.05, -0.3])
def test_hht_spectral_radius_at_infinity(study, alpha):
    # Hilber, Hughes & Taylor 1977: rho_inf = (1 + alpha) / (1 - alpha)
    c = study.curve(f"hht_alpha{alpha:g}")
    assert c.rho_infinity == pytest.approx((1 + alpha) / (1 - alpha), abs=1e-12)
    assert np.all(c.spectral_radius <= 1.0 + 1e-12)
    # the curve approaches the limit from the last grid point (dt/T = 100)
    assert c.spectral_radius[-1] == pytest.approx((1 + alpha) / (1 - alpha), abs=2e-3)


@pytest.mark.parametrize("rho_inf", [0.8, 0.5])
def test_generalized_alpha_spectral_radius_at_infinity(study, rho_inf):
    # Chung & Hulbert 1993, J. Appl. Mech. 60: the spectral radius tends to rho_inf
    c = study.curve(f"generalized_alpha_rho{rho_inf:g}")
    assert c.rho_infinity == pytest.approx(rho_inf, abs=1e-12)
    assert np.all(c.spectral_radius <= 1.0 + 1e-12)
    # minimal low-frequency dissipation (second order): xi_bar = O(Omega^3) near 0
    small = c.dt_over_T <= 0.01
    assert np.all(np.abs(c.algorithmic_damping[small]) < 1e-5)


def test_strict_newmark_spectral_radius_at_infinity(study):
    # Newmark with beta = (gamma + 1/2)^2 / 4: the amplification matrix of Hughes §9.1 has,
    # as Omega -> infinity, the double root 1 - 2/(gamma + 1/2) (derived from its trace
    # 2 - (gamma + 1/2)/beta and determinant (1/2 + beta - gamma)/beta); gamma = 0.6: 9/11.
    c = study.curve("newmark_strict_gamma0.6")
    assert c.rho_infinity == pytest.approx(abs(1 - 2 / 1.1), abs=1e-12)
    # no bifurcation: complex principal roots (finite elongation and damping) everywhere
    assert np.all(np.isfinite(c.period_elongation))
    assert np.all(c.algorithmic_damping > 0.0)


def test_central_difference_is_unstable_above_one_over_pi(study):
    # Hughes §9.1: Omega_cr = 2, i.e. dt/T = 1/pi; T_bar/T = Omega / (2 arcsin(Omega/2))
    c = study.curve("central_difference")
    assert c.critical_dt_over_T == pytest.approx(1.0 / math.pi, rel=1e-14)
    below = c.dt_over_T < 1.0 / math.pi - 1e-9
    above = c.dt_over_T > 1.0 / math.pi + 1e-9
    np.testing.assert_allclose(c.spectral_radius[below], 1.0, atol=1e-7)
    assert np.all(c.spectral_radius[above] > 1.0 + 1e-6)
    assert np.all(np.isnan(c.period_elongation[above]))
    omega = 2 * math.pi * c.dt_over_T[below]
    np.testing.assert_allclose(
        c.period_elongation[below], omega / (2 * np.arcsin(omega / 2)) - 1, rtol=1e-7, atol=1e-10
    )
    assert math.isnan(c.rho_infinity)


# ------------------------------------------------------------------ simulated SDOF


def test_measured_sdof_matches_closed_forms_to_1e_6(study):
    ran = [p for p in study.measured if not p.refused]
    assert len(ran) == len(study.measured) - 2  # only CD at dt/T = 0.5 and 1 refused
    for p in ran:
        assert p.max_difference < 1e-6, p
    assert study.max_measured_difference < 1e-6
    # below bifurcation the principal roots dominate: the measured modulus is rho
    for p in ran:
        assert p.measured_root_modulus == pytest.approx(p.spectral_radius, abs=1e-6), p


def test_central_difference_refusal_is_recorded_with_both_numbers(study):
    refused = [p for p in study.measured if p.refused]
    assert {p.label for p in refused} == {"central_difference"}
    assert sorted(p.dt_over_T for p in refused) == [0.5, 1.0]
    for p in refused:
        assert f"dt = {p.dt_over_T!r} s" in p.refused
        assert f"dt_cr = {1 / math.pi!r} s" in p.refused
        assert math.isnan(p.measured_period_elongation)
        assert math.isnan(p.max_difference)


def test_measured_with_physical_damping():
    # xi > 0: the closed form includes the physical damping (Hughes's xi_bar)
    s = integrator_study({"ga": GeneralizedAlpha(0.8)}, [0.05], measured_at=[0.05], xi=0.05)
    p = s.measured[0]
    assert p.max_difference < 1e-6
    assert p.closed_damping == pytest.approx(0.05 / math.sqrt(1 - 0.05**2), rel=0.02)


@settings(max_examples=15, deadline=None)
@given(
    rho=st.floats(min_value=0.0, max_value=1.0),
    ratio=st.floats(min_value=0.005, max_value=0.3),
)
def test_measured_generalized_alpha_matches_closed_form(rho, ratio):
    scheme = GeneralizedAlpha(rho)
    lam, refused = measure_sdof(scheme, ratio)
    assert refused == ""
    closed = sdof_characteristics(scheme, 2 * math.pi * ratio).principal_root
    assert abs(lam - closed) < 1e-6


def test_bad_arguments_are_refused():
    with pytest.raises(InputError, match="at least one scheme"):
        integrator_study({})
    with pytest.raises(InputError, match="dt_over_T"):
        integrator_study(dt_over_T=[0.1, -1.0])
    with pytest.raises(InputError, match="dt_over_T"):
        measure_sdof(Newmark(), 0.0)


def test_integrator_study_json_is_strict(study):
    doc = json.loads(json.dumps(study.to_json(), allow_nan=False))
    assert [c["label"] for c in doc["curves"]] == list(default_schemes())
    assert doc["curves"][-1]["critical_dt_over_T"] == pytest.approx(1 / math.pi)
    assert doc["curves"][0]["critical_dt_over_T"] == "inf"


# ------------------------------------------------------------------ scene study


def test_paper_scene_is_stiff_at_its_step(paper, paper_study):
    s = paper_study
    # the 0.01 m axis elements make the paper linkage stiff: omega_max dt >> 2
    assert s.dt == PAPER_DT
    assert s.omega_max_dt > 100.0  # 785.4 (dense solve of the 145-DOF model)
    assert s.all_modes
    assert s.count == 145
    assert s.massless_dofs == 0
    mats = paper.at().matrices()
    assert s.omega_max == pytest.approx(highest_frequency(mats.K, mats.M), rel=1e-9)
    # average acceleration: unconditionally stable, no numerical damping on any mode
    assert s.stable
    assert s.refusal == ""
    assert math.isinf(s.critical_dt)
    assert np.all(s.mode_stable)
    np.testing.assert_allclose(s.spectral_radius, 1.0, atol=1e-9)
    np.testing.assert_allclose(s.numerical_damping, 0.0, atol=1e-9)
    # period errors are the closed form at each mode's dt/T (Hughes §9.1)
    np.testing.assert_allclose(
        s.period_error, average_acceleration_period_elongation(s.dt_over_T), rtol=1e-8
    )
    # the first mode (32.56 Hz, tests/test_eigen*) is resolved: dt/T = 0.017, 0.1 % error
    assert s.frequencies_hz[0] == pytest.approx(32.56, abs=0.01)
    assert s.period_error[0] < 1.5e-3
    assert s.period_error[-1] > 100.0  # the top modes are pure phase garbage


def test_paper_scene_refuses_central_difference_quoting_both_numbers(paper):
    s = scene_study(paper, integrator=CentralDifference())
    assert not s.stable
    assert s.omega_max_dt > 2.0
    assert s.critical_dt == pytest.approx(2.0 / s.omega_max)
    assert f"dt = {PAPER_DT!r} s" in s.refusal
    assert f"dt_cr = {s.critical_dt!r} s" in s.refusal
    assert np.sum(~s.mode_stable) > 100


def test_scene_study_with_massless_dofs():
    scene = load_scene(LUMPED)
    s = scene_study(scene, integrator=HHT(-0.3))
    assert s.massless_dofs == 77
    assert s.count == 145 - 77
    assert s.stable
    assert s.numerical_damping[-1] > 0.1  # HHT damps the unresolved top modes
    cd = scene_study(scene, integrator=CentralDifference())
    assert not cd.stable
    assert "massless" in cd.refusal


def test_scene_study_needs_a_step():
    scene = load_scene(ROOT / "tests" / "scenes" / "frame.toml")
    with pytest.raises(InputError, match="needs dt"):
        scene_study(scene)
    s = scene_study(scene, 1e-4)
    sys = LinearSystem(K=scene.at().matrices().K, M=scene.at().matrices().M)
    assert s.omega_max == pytest.approx(sys.highest_frequency, rel=1e-9)
    with pytest.raises(InputError, match="dt must be"):
        scene_study(scene, -1.0)


def test_scene_study_json_is_strict(paper_study):
    doc = json.loads(json.dumps(paper_study.to_json(), allow_nan=False))
    assert doc["count"] == 145
    assert doc["critical_dt"] == "inf"
    assert len(doc["period_error"]) == 145


def test_write_stability(tmp_path, study, paper_study):
    files = write_stability(study, paper_study, tmp_path / "out")
    expected = {
        "spectral_radius_png",
        "period_elongation_png",
        "damping_png",
        "closed_form_csv",
        "measured_csv",
        "scene_png",
        "scene_csv",
        "json",
        "markdown",
    }
    assert set(files) == expected
    for key, path in files.items():
        assert path.stat().st_size > 0, key
        if key.endswith("png"):
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list((tmp_path / "out").glob(".*.tmp"))  # atomic writes left no temporaries
    rows = files["closed_form_csv"].read_text().splitlines()
    assert len(rows) == 2 + 7 * 101
    assert len(files["scene_csv"].read_text().splitlines()) == 2 + 145
    doc = json.loads(files["json"].read_text())
    assert doc["scene"]["omega_max_dt"] == pytest.approx(paper_study.omega_max_dt)
    md = files["markdown"].read_text()
    assert "omega_max dt = 785.4" in md
    assert "refused" in md
    only = write_stability(study, None, tmp_path / "only")
    assert "scene_png" not in only
