"""Independent peer check: element end forces of a 3-D frame against OpenSeesPy.

Reference: OpenSeesPy's own static solution of an identical model (``elasticBeamColumn``
elements with the same sections and ``vecxz``, the hinge as a duplicate node tied by
``equalDOF``; builder ``benchmarks/common.py``) and its element recovery
``eleResponse(tag, 'localForce')``: the twelve end forces acting on the element, in its local
axes, in modalink's DOF order. Our side: :mod:`modalink.analyses.stresses` on our own static
solution. Tolerance 1e-9 of the largest end force: both sides solve the same exact
Euler–Bernoulli element model in double precision, so they differ by the round-off of two
different solves (measured 2.6e-12); 1e-9 is the acceptance level of issue 15.
"""

from __future__ import annotations

import numpy as np
import pytest
from builders import element, header, hinge, nodes_table, support, vec

import modalink
from modalink.analyses.stresses import static_stresses

pytestmark = pytest.mark.slow

LOADS = {
    3: ((120.0, -40.0, -300.0), (5.0, 12.0, -7.0)),
    4: ((0.0, 80.0, 25.0), (0.0, -3.0, 0.0)),
    6: ((-60.0, 0.0, -90.0), (2.0, 0.0, 4.0)),
}


def _frame() -> modalink.CheckedScene:
    """Members in six directions, two clamps, a pinned foot and a hinge about global z."""
    pts = {
        1: (0.0, 0.0, 0.0),
        2: (0.0, 0.0, 1.2),
        3: (0.9, 0.3, 1.4),
        4: (1.1, 1.0, 0.9),
        5: (1.3, 1.2, 0.0),
        6: (0.4, 1.1, 1.3),
        7: (0.2, 1.6, 0.0),
    }
    text = header(mass="lumped").replace("[model]\n", "[model]\ngravity = [0.0, 0.0, 0.0]\n")
    text += nodes_table(pts)
    text += element(1, 1, 2, subdivide=2) + element(2, 2, 3, vecxz=(0.2, 1.0, 0.1))
    text += element(3, 3, 4, subdivide=3) + element(4, 4, 5, vecxz=(1.0, 0.0, 0.0))
    text += element(5, 3, 6) + element(6, 6, 4) + element(7, 6, 7, subdivide=2)
    text += support(1) + support(5) + support(7, ["ux", "uy", "uz", "rx", "ry"])
    text += hinge(6, (0.0, 0.0, 1.0), [6])
    for node, (force, moment) in LOADS.items():
        text += f"[[loads]]\nnode = {node}\nforce = {vec(force)}\nmoment = {vec(moment)}\n"
    return modalink.parse_scene(text)


def test_frame_end_forces_equal_opensees_local_force(ops, common):
    scene = _frame()
    config = scene.at()
    mats = config.matrices()
    ours = static_stresses(config).end_forces

    # the masses play no part in a static solve: the diagonal rotary inertia avoids the
    # builder's dumbbells (and its refusal of a non-diagonal block at the hinged end)
    common.build_opensees_model(config, mats, rotary="diagonal", ops=ops)
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    for node, (force, moment) in LOADS.items():
        ops.load(config.mesh.index(node) + 1, *force, *moment)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("FullGeneral")
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    assert ops.analyze(1) == 0
    theirs = np.array([ops.eleResponse(e + 1, "localForce") for e in range(config.mesh.n_elements)])

    assert theirs.shape == ours.shape
    scale = float(np.max(np.abs(ours)))
    np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=1e-9 * scale)
