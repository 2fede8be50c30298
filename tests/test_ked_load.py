"""The KED load R = M (g − a_rigid) at a configuration (docs/theory.md §2.2)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from modalink import load_scene, parse_scene

ROOT = Path(__file__).resolve().parents[1]

CRANK = """
format = "modalink-scene/1"
[model]
mass = "consistent"
gravity = [0.0, 0.0, -9.81]
[materials.steel]
E = 2.0e11
nu = 0.3
rho = 7850.0
[sections.bar]
shape = "rectangle"
width = 0.01
height = 0.02
[nodes]
1 = [0.0, 0.0, 0.0]
2 = [0.17, 0.0, 0.0]
[[elements]]
id = 1
nodes = [1, 2]
section = "bar"
material = "steel"
subdivide = 6
[mechanism.bodies]
crank = [1]
[[mechanism.joints]]
name = "O"
type = "revolute"
bodies = ["ground", "crank"]
node = 1
axis = [0.0, 1.0, 0.0]
[mechanism.drive]
joint = "O"
omega = 100.0
epsilon = 50.0
"""


@pytest.mark.parametrize("deg", [0.0, 40.0, 250.0])
def test_resultant_of_the_crank_load(deg):
    # A uniform crank of mass m = rho A L turning about y at theta(t): the resultant of
    # M (g - a_rigid) over all its DOFs is m (g - a_cm), with a_cm the acceleration of its
    # midpoint r = (L/2)(cos t, 0, -sin t): a_cm = -w^2 r + eps (y x r) (rigid-body kinematics).
    scene = parse_scene(CRANK)
    theta = math.radians(deg)
    config = scene.at(theta)
    mats = config.matrices()
    field = -config.rigid_acceleration()
    n = config.mesh.n_nodes
    field[: 6 * n].reshape(n, 6)[:, :3] += [0.0, 0.0, -9.81]
    force = mats.M_raw @ field
    resultant = force[: 6 * n].reshape(n, 6)[:, :3].sum(axis=0)
    state = config.kinematic_state
    omega, eps = state.omega, state.epsilon
    r = 0.085 * np.array([math.cos(theta), 0.0, -math.sin(theta)])
    a_cm = -(omega**2) * r + eps * np.cross([0.0, 1.0, 0.0], r)
    m = 7850.0 * 2e-4 * 0.17
    np.testing.assert_allclose(
        resultant, m * (np.array([0, 0, -9.81]) - a_cm), rtol=1e-10, atol=1e-9
    )
    # the rotational DOFs carry the body's angular acceleration eps about y
    rot = config.rigid_acceleration()[: 6 * n].reshape(n, 6)[:, 3:]
    np.testing.assert_allclose(rot, np.tile([0.0, eps, 0.0], (n, 1)), atol=1e-9 * eps)


def test_paper_load_uses_each_bodys_motion():
    scene = load_scene(ROOT / "examples" / "paper_linkage.toml")
    config = scene.at(math.radians(75.0))
    a = config.rigid_acceleration()
    state = config.kinematic_state
    k = config.mesh.index(23)
    # the slider translates: its nodes share the acceleration of node 23 from the kinematics
    np.testing.assert_allclose(a[6 * k : 6 * k + 3], state.acceleration(23), rtol=1e-12)
    assert abs(a[6 * k + 1]) < 1e-9  # moves along x only
    assert abs(a[6 * k]) > 1.0
    # a fixed structure has no rigid motion: only gravity and the nodal loads
    fixed = load_scene(ROOT / "tests" / "scenes" / "frame.toml").at()
    assert not fixed.rigid_acceleration().any()
