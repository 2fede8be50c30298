"""The public facade ``modalink`` (docs/cli.md §3, the README's Python API) and one vocabulary.

References: docs/cli.md §3 for the verbs and what they return; the README's Python API example
for the call forms (``scene.at()``, ``modalink.kinematics(scene, 1.0)``,
``modalink.sweep(scene, step_deg=...)``); ``modalink/vocabulary.py`` for the one definition
of each shared name. No numerical tolerance here except where stated.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import math
import types
from pathlib import Path

import numpy as np
import pytest

import modalink
import modalink.exceptions
import modalink.kinematics as kinematics_package
from modalink import vocabulary
from modalink.analyses.run import RunResult, run_analyses
from modalink.assembly import CheckedScene
from modalink.scene import Scene, read_scene

ROOT = Path(__file__).resolve().parent.parent
FOURBAR = ROOT / "tests" / "scenes" / "kinematics" / "fourbar.toml"
FRAME = ROOT / "tests" / "scenes" / "frame.toml"
PACKAGE_DIR = Path(modalink.__file__).parent


# ----------------------------------------------------------------------------- the facade


def test_every_domain_exception_is_exported() -> None:
    public = {
        name
        for name, obj in vars(modalink.exceptions).items()
        if isinstance(obj, type)
        and issubclass(obj, BaseException)
        and obj.__module__ == "modalink.exceptions"
        and not name.startswith("_")
    }
    assert "ModalinkError" in public
    assert "SceneError" in public
    for name in sorted(public):
        assert getattr(modalink, name) is getattr(modalink.exceptions, name), name
        assert name in modalink.__all__, name


def test_all_names_exist() -> None:
    for name in modalink.__all__:
        assert hasattr(modalink, name), name


def test_kinematics_is_the_callable_subpackage() -> None:
    # not shadowed by a function: the attribute is the subpackage itself ...
    assert modalink.kinematics is kinematics_package
    assert isinstance(modalink.kinematics, types.ModuleType)
    assert modalink.kinematics.MechanismSolver.__name__ == "MechanismSolver"
    # ... and calling it is the verb of docs/cli.md §3, with the function's signature
    assert callable(modalink.kinematics)
    assert inspect.signature(modalink.kinematics) == inspect.signature(
        kinematics_package.kinematics
    )


def test_kinematics_call_forms_agree() -> None:
    scene = modalink.load_scene(FOURBAR)
    via_package = modalink.kinematics(scene, 1.0)  # the README's call
    via_function = modalink.kinematics.kinematics(scene, 1.0)
    via_solver = modalink.kinematics.MechanismSolver(scene).solve(1.0)
    assert via_package.theta == 1.0
    # the same deterministic computation (same Newton path from θ0): identical results
    np.testing.assert_array_equal(via_package.positions, via_function.positions)
    np.testing.assert_array_equal(via_package.positions, via_solver.positions)


def test_load_scene_returns_the_checked_scene_with_at() -> None:
    scene = modalink.load_scene(FOURBAR)
    assert isinstance(scene, CheckedScene)
    assert isinstance(scene, Scene)
    assert isinstance(scene, modalink.Scene)
    config = scene.at()
    mats = config.matrices()
    assert mats.K.shape == mats.M.shape == (mats.n, mats.n)
    assert config.scene is scene
    moved = scene.at(1.0)
    assert moved.theta == 1.0
    # dataclasses.replace keeps the type, so a modified scene keeps .at
    again = dataclasses.replace(scene, title="renamed")
    assert isinstance(again, CheckedScene)
    assert again.title == "renamed"
    # the scene layer's data has no .at (it cannot import the assembly)
    assert not hasattr(read_scene(FOURBAR), "at")


def test_a_mechanism_that_does_not_assemble_is_refused_at_load(tmp_path: Path) -> None:
    text = FOURBAR.read_text(encoding="utf-8")
    joint_d = text.index('[[mechanism.joints]]\nname = "D"')
    end = text.index("[mechanism.drive]")
    broken = tmp_path / "fourbar_without_D.toml"
    broken.write_text(text[:joint_d] + text[end:], encoding="utf-8")
    # plain data: the scene layer cannot run the kinematics' check ...
    assert read_scene(broken).mechanism is not None
    # ... the public loader does, and names the file (without joint D the rocker is free)
    with pytest.raises(modalink.SceneError, match="degrees of freedom") as err:
        modalink.load_scene(broken)
    assert err.value.file == str(broken)
    with pytest.raises(modalink.SceneError, match="degrees of freedom"):
        modalink.parse_scene(broken.read_text(encoding="utf-8"), file=str(broken))


def test_options_after_the_scene_are_keyword_only() -> None:
    for fn, positional in [
        (modalink.sweep, ["scene"]),
        (modalink.modal_analysis, ["scene"]),
        (modalink.simulate, ["scene", "path"]),  # the README's simulate(scene, "direct")
        (modalink.compare, ["scene"]),
        (modalink.run, ["scene", "out_dir"]),  # docs/cli.md §3: run(scene, out_dir)
        (modalink.kinematics.kinematics, ["scene", "theta"]),
        (modalink.solve_modes, ["K", "M", "count"]),
    ]:
        params = inspect.signature(fn).parameters.values()
        names = [p.name for p in params if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]
        assert names == positional, fn.__name__


def test_one_name_for_the_seed_and_for_the_crank_angle() -> None:
    # the seed is `seed` and the crank angle (rad) is `theta` wherever the API takes one
    for fn in (
        modalink.sweep,
        modalink.modal_analysis,
        modalink.solve_modes,
        modalink.kinematics.kinematics,
        CheckedScene.at,
    ):
        names = set(inspect.signature(fn).parameters)
        assert not names & {"rng", "random_state", "angle", "crank_angle"}, fn.__name__
    assert "seed" in inspect.signature(modalink.solve_modes).parameters
    assert "seed" in inspect.signature(modalink.sweep).parameters
    assert "theta" in inspect.signature(modalink.modal_analysis).parameters


def test_modal_analysis_at_theta_is_the_model_at_theta() -> None:
    scene = modalink.load_scene(FOURBAR)
    result = modalink.modal_analysis(scene, count=3, solver="dense", theta=1.0)
    assert result.theta == 1.0
    mats = scene.at(1.0).matrices()
    direct = modalink.solve_modes(mats.K, mats.M, 3, solver="dense")
    # the same pencil solved by the same dense LAPACK path: equal to rounding (1e-12 is far
    # above the ~1e-15 of one eigh call and far below any physical difference)
    np.testing.assert_allclose(
        result.modes.frequencies_hz, direct.frequencies_hz, rtol=1e-12, atol=0.0
    )


def test_run_is_analyses_then_report(tmp_path: Path) -> None:
    scene = modalink.load_scene(FRAME)
    computed = run_analyses(scene)
    assert isinstance(computed, RunResult)
    assert computed.files == {}
    assert not any(tmp_path.iterdir())  # nothing written by the analyses
    written = modalink.write_report(computed, tmp_path / "out")
    assert written.files["report"] == tmp_path / "out" / "report.html"
    assert written.files["report"].is_file()
    assert written.summary is computed.summary  # the same results, now with their files
    stages: list[str] = []
    result = modalink.run(scene, tmp_path / "again", progress=stages.append)
    assert stages[0] == "check"
    assert stages[-1] == "report"
    assert result.files["report"].is_file()
    json.dumps(result.to_json())  # the CLI's JSON document is serialisable


# ----------------------------------------------------------------------------- vocabulary


def test_vocabulary_values() -> None:
    # the spelling of docs/scene-format.md §1 (scene keys) and docs/cli.md §2 (CLI choices)
    assert vocabulary.SOLVERS == ("subspace", "arpack", "slepc", "dense")
    assert vocabulary.INTEGRATORS == ("newmark", "hht", "generalized-alpha", "central-difference")
    assert vocabulary.PATHS == ("direct", "modal", "reduced")
    assert vocabulary.DEFAULT_PATHS == ("direct", "modal")
    assert vocabulary.REDUCTION_METHODS == ("cycle-basis", "craig-bampton")
    assert vocabulary.DEFAULT_SOLVER in vocabulary.SOLVERS
    assert modalink.solvers.eigen.SOLVERS is vocabulary.SOLVERS


def test_json_float_rule() -> None:
    assert vocabulary.json_float(math.nan) is None
    assert vocabulary.json_float(None) is None
    assert vocabulary.json_float(math.inf) == "inf"
    assert vocabulary.json_float(-math.inf) == "-inf"
    assert vocabulary.json_float(np.float64(1.5)) == 1.5
    assert type(vocabulary.json_float(np.float64(1.5))) is float


def test_read_only_helpers() -> None:
    a = np.arange(3.0)
    assert vocabulary.read_only(a) is a
    assert not a.flags.writeable
    src = [1, 2, 3]
    b = vocabulary.frozen(src)
    assert b.dtype == np.float64
    assert not b.flags.writeable
    c = np.ones(2)
    d = vocabulary.frozen(c)
    assert c.flags.writeable
    assert not np.shares_memory(c, d)


def _value_sets() -> dict[str, frozenset[str]]:
    return {
        "SOLVERS": frozenset(vocabulary.SOLVERS),
        "INTEGRATORS": frozenset(vocabulary.INTEGRATORS),
        "PATHS": frozenset(vocabulary.PATHS),
        "BEAM_THEORIES": frozenset(vocabulary.BEAM_THEORIES),
        "MASS_TYPES": frozenset(vocabulary.MASS_TYPES),
    }


def _string_groups(tree: ast.AST) -> list[tuple[int, frozenset[str]]]:
    """Every tuple, list or ``Literal[...]`` subscript made only of string constants."""
    out = []
    for node in ast.walk(tree):
        elts = None
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            elts = node.elts
        if elts and all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in elts):
            out.append((node.lineno, frozenset(e.value for e in elts)))  # type: ignore[attr-defined]
    return out


def test_each_name_list_and_helper_is_defined_once() -> None:
    """Outside vocabulary.py, no module spells out a name list, redefines FloatArray, or
    defines its own read-only or JSON-float helper."""
    sets = _value_sets()
    helpers = {"_readonly", "_frozen", "read_only", "frozen", "_json_float", "json_float", "_num"}
    problems = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        if path.name == "vocabulary.py" and path.parent == PACKAGE_DIR:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        rel = path.relative_to(PACKAGE_DIR.parent)
        for line, values in _string_groups(tree):
            for name, full in sets.items():
                if values == full:
                    problems.append(f"{rel}:{line}: spells out {name}")
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and node.name in helpers:
                problems.append(f"{rel}:{node.lineno}: defines its own {node.name}")
            targets = (
                [node.target]
                if isinstance(node, ast.AnnAssign)
                else node.targets
                if isinstance(node, ast.Assign)
                else []
            )
            for t in targets:
                if isinstance(t, ast.Name) and t.id in {"FloatArray", "SOLVERS", "DEFAULT_SEED"}:
                    problems.append(f"{rel}:{node.lineno}: defines {t.id} again")
    assert not problems, "\n".join(problems)
