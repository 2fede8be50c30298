"""Malformed scenes: `modalink check` rejects each with exit 2 and one line naming the key."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from modalink import parse_scene
from modalink.cli.main import main
from modalink.exceptions import SceneError

VALID = """
format = "modalink-scene/1"
title = "two-element frame"
[model]
mass = "lumped"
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
2 = [0.5, 0.0, 0.0]
3 = [0.5, 0.0, 0.5]
[[elements]]
id = 1
nodes = [1, 2]
section = "bar"
material = "steel"
[[elements]]
id = 2
nodes = [2, 3]
section = "bar"
material = "steel"
vecxz = [1.0, 0.0, 0.0]
subdivide = 2
[[supports]]
node = 1
fixed = "all"
[[hinges]]
node = 2
axis = [0.0, 1.0, 0.0]
elements = [2]
[[guides]]
node = 3
direction = [0.0, 0.0, 1.0]
[[masses]]
node = 3
mass = 1.0
[[loads]]
node = 3
force = [1.0, 0.0, 0.0]
time = "step"
"""

# (replace this, with that, the key the message must name, a fragment of the message)
CASES = [
    ('format = "modalink-scene/1"', 'format = "modalink-scene/9"', "format", "not supported"),
    ('format = "modalink-scene/1"', "", "format", "required"),
    ("[model]", "[model]\nbeam = 1", "model.beam", "unknown key"),
    ('mass = "lumped"', 'mass = "heavy"', "model.mass", "'heavy'"),
    ("E = 2.0e11", "E = -2.0e11", "materials.steel.E", "> 0"),
    ("E = 2.0e11", "E = nan", "materials.steel.E", "finite"),
    ("nu = 0.3", "nu = 0.5", "materials.steel.nu", "(-1, 0.5)"),
    ("rho = 7850.0", 'rho = "heavy"', "materials.steel.rho", "expected a number"),
    ("width = 0.01", "width = 0.0", "sections.bar.width", "> 0"),
    ('shape = "rectangle"', 'shape = "hexagon"', "sections.bar.shape", "'hexagon'"),
    ("1 = [0.0, 0.0, 0.0]", "x = [0.0, 0.0, 0.0]", "nodes.x", "positive integers"),
    ("3 = [0.5, 0.0, 0.5]", "3 = [0.5, 0.0]", "nodes.3", "3 numbers"),
    ("3 = [0.5, 0.0, 0.5]", "3 = [0.5, 0.0, inf]", "nodes.3", "finite"),
    ("id = 2", "id = 1", "elements[1].id", "duplicate element id 1"),
    ("nodes = [2, 3]", "nodes = [2, 9]", "elements[1].nodes[1]", "node 9"),
    ("nodes = [2, 3]", "nodes = [2, 2]", "elements[1].nodes", "itself"),
    ("3 = [0.5, 0.0, 0.5]", "3 = [0.5, 0.0, 0.0]", "elements[1].nodes", "zero length"),
    (
        'section = "bar"\nmaterial = "steel"\nvecxz',
        'section = "rod"\nmaterial = "steel"\nvecxz',
        "elements[1].section",
        "'rod'",
    ),
    ('material = "steel"\nvecxz', 'material = "wood"\nvecxz', "elements[1].material", "'wood'"),
    ("vecxz = [1.0, 0.0, 0.0]", "vecxz = [0.0, 0.0, 2.0]", "elements[1].vecxz", "parallel"),
    ("vecxz = [1.0, 0.0, 0.0]", "vecxz = [0.0, 0.0, 0.0]", "elements[1].vecxz", "nonzero"),
    ("subdivide = 2", "subdivide = 0", "elements[1].subdivide", ">= 1"),
    ('fixed = "all"', 'fixed = ["ux", "uw"]', "supports[0].fixed", "'uw'"),
    ("axis = [0.0, 1.0, 0.0]", "axis = [0.0, 0.0, 0.0]", "hinges[0].axis", "nonzero"),
    ("elements = [2]", "elements = [1, 7]", "hinges[0].elements", "element 7"),
    ("[[hinges]]\nnode = 2", "[[hinges]]\nnode = 1", "hinges[0].elements", "does not touch"),
    ("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0]", "guides[0].direction", "3 numbers"),
    ("mass = 1.0", "mass = 0.0", "masses[0].mass", "> 0"),
    ("mass = 1.0", "mass = 1.0\ninertia = [0.0, -1.0, 0.0]", "masses[0].inertia", ">= 0"),
    ('time = "step"', 'time = "sometimes"', "loads[0].time", "'sometimes'"),
    (
        'time = "step"',
        "time = { table = [[0.0, 1.0], [0.0, 2.0]] }",
        "loads[0].time.table",
        "increase",
    ),
    ("[[loads]]\nnode = 3", "[[loads]]\nnode = 30", "loads[0].node", "node 30"),
    (
        "[[loads]]",
        "[damping]\nrayleigh = { alpha = 1.0 }\nmodal = { xi = 0.1 }\n[[loads]]",
        "damping.modal",
        "one damping model",
    ),
    ("[[loads]]", "[damping]\nmodal = { xi = 1.5 }\n[[loads]]", "damping.modal.xi", "< 1"),
    ("[[loads]]", "[analysis.modes]\ncount = 0\n[[loads]]", "analysis.modes.count", ">= 1"),
    (
        "[[loads]]",
        '[analysis.modes]\nsolver = "lapack"\n[[loads]]',
        "analysis.modes.solver",
        "'lapack'",
    ),
    ("[[loads]]", "[analysis.sweep]\nstep_deg = 3.0\n[[loads]]", "analysis.sweep", "mechanism"),
    (
        "[[loads]]",
        "[analysis.transient]\ndt = 0.001\n[[loads]]",
        "analysis.transient.duration",
        "required",
    ),
    (
        "[[loads]]",
        "[analysis.transient]\ndt = 0.001\nduration = 1.0\ngamma = 0.4\n[[loads]]",
        "analysis.transient.gamma",
        "1/2",
    ),
    ("[[loads]]", "[analysis.fatigue]\ncycles = 3\n[[loads]]", "analysis.fatigue", "unknown key"),
    (
        "[[loads]]",
        "[[loads]]\nnode = 3\nforces = [1.0, 0.0, 0.0]\n[[loads]]",
        "loads[0].forces",
        "unknown key",
    ),
    ("[nodes]", "[nodes", "<toml>", "not valid TOML"),
]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_base_scene_is_valid(tmp_path, capsys):
    assert main(["check", str(_write(tmp_path, VALID)), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # 4 nodes (one generated by subdivide), 3 elements; DOFs: 24 - 6 (clamp) - 2 (guide
    # keeps 1 of 3 translations at node 3) + 1 (hinge) = 17
    assert (doc["nodes"], doc["elements"], doc["dofs"]) == (4, 3, 17)
    # rho A L: 7850 * 2e-4 * (0.5 + 0.5) = 1.57 kg, plus the 1 kg point mass
    assert doc["mass_kg"] == pytest.approx(2.57, rel=1e-12)


@pytest.mark.parametrize(("old", "new", "key", "fragment"), CASES)
def test_malformed_scene_is_rejected(tmp_path, capsys, old, new, key, fragment):
    assert old in VALID, old
    path = _write(tmp_path, VALID.replace(old, new, 1))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err  # one line
    assert "Traceback" not in err
    assert str(path) in err
    assert f": {key}:" in err or f": {key}." in err, err
    assert fragment in err, err


def test_at_least_twenty_cases():
    assert len(CASES) >= 20


def test_scene_error_is_a_value_error():
    with pytest.raises(ValueError, match="materials"):
        parse_scene(VALID.replace("[materials.steel]", "[materials.steel]\ncolour = 1"))
    with pytest.raises(SceneError) as info:
        parse_scene(VALID.replace("nu = 0.3", "nu = -1.2"), file="x.toml")
    assert (info.value.file, info.value.key) == ("x.toml", "materials.steel.nu")


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_singular_model_exits_3(tmp_path, capsys):
    # uz released at the clamp while node 3's guide runs along z: the frame slides along z
    text = VALID.replace('fixed = "all"', 'fixed = ["ux", "uy", "rx", "ry", "rz"]')
    assert main(["check", str(_write(tmp_path, text))]) == 3
    err = capsys.readouterr().err
    assert "singular" in err
    assert "nodes 1–3 can translate along [0, 0, 1]" in err


def test_python_dash_m_is_the_same_command(tmp_path):
    path = _write(tmp_path, VALID.replace("nu = 0.3", "nu = 0.7"))
    proc = subprocess.run(
        [sys.executable, "-m", "modalink", "check", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "materials.steel.nu" in proc.stderr
    assert "Traceback" not in proc.stderr
