"""The layer order of modalink, enforced on its import graph.

Order, lowest first (a module may import its own layer and the layers below, never above):

0. ``base``: ``modalink.exceptions``, ``modalink.vocabulary`` (names, defaults, the array
   alias, read-only helpers, the JSON rule) and ``modalink.limits`` (the size limits of a
   request); every layer may import them, they import only each other;
1. ``scene``: the frozen scene data and the TOML reader;
2. ``elements``: the beam element kernels;
3. ``kinematics``: the rigid-body kinematics (it reads the scene only);
4. ``assembly``: mesh, K and M, constraints, the configuration at a crank angle, and the
   checked scene (``CheckedScene``: ``load_scene`` with the assembly check, ``.at``).
   Assembly imports kinematics (a configuration places the mesh by the rigid-body motion),
   never the reverse: one direction only;
5. ``solvers``: eigen-solvers and time integrators (matrices in, results out);
6. ``reduction``: reduced-order models of a moving mechanism (built from the parametrised
   model with the eigen-solvers, evaluated per position; the steppers integrate them);
7. ``validation``: analytic references only; it imports layers 0-6, and only layers above it
   (analyses, reports, cli) import it. (Below the solvers it could not use them, and a solver
   importing it would close a cycle.);
8. ``analyses``: what a scene asks for, each returning an immutable result;
9. ``reports``: output files and the HTML report;
10. ``cli`` and the ``facade`` (``modalink/__init__.py``, ``modalink/__main__.py``): the top,
   composing every layer; they are peers (the CLI reads ``modalink.__version__``).

How ``Scene.at`` obeys it: the scene layer's :class:`~modalink.scene.Scene` is plain data with
no ``at``. ``modalink.load_scene`` is :func:`modalink.assembly.checked.load_scene`: the
assembly layer reads the scene through the scene layer, runs the kinematics' assembly check
(which the scene layer may not import) and returns a :class:`~modalink.assembly.CheckedScene`,
a subclass with the same fields whose ``at`` calls ``configure`` directly: no registration, no
import from below to above, and a scene that does not assemble is still refused at load time.

Every import counts: module level, function-local, and under ``TYPE_CHECKING``, absolute and
relative. ``from package import name`` is an import of ``package.name`` when that is a module
of modalink (so ``from modalink.analyses import stability`` is an edge to the analyses).
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

import modalink

PACKAGE_DIR = Path(modalink.__file__).parent
#: (line, module, ``module.name`` of a from-import or None)
RawImport = tuple[int, str, str | None]

#: The rank of every layer (see the module docstring); imports may only go to equal or lower.
RANKS: dict[str, int] = {
    "base": 0,
    "scene": 1,
    "elements": 2,
    "kinematics": 3,
    "assembly": 4,
    "solvers": 5,
    "reduction": 6,
    "validation": 7,
    "analyses": 8,
    "reports": 9,
    "cli": 10,
    "facade": 10,
}
#: Top-level modules (not subpackages) and their layer.
MODULE_LAYERS: dict[str, str] = {
    "modalink": "facade",
    "modalink.__main__": "facade",
    "modalink.exceptions": "base",
    "modalink.vocabulary": "base",
    "modalink.limits": "base",
}


def layer_of(module: str) -> str | None:
    """The layer of a modalink module, or None for a module outside modalink."""
    if module in MODULE_LAYERS:
        return MODULE_LAYERS[module]
    parts = module.split(".")
    if parts[0] != "modalink":
        return None
    if len(parts) >= 2 and parts[1] in RANKS:
        return parts[1]
    raise AssertionError(
        f"{module} belongs to no layer: give its top-level name a rank in tests/test_layers.py"
    )


def discover(root: Path = PACKAGE_DIR) -> dict[str, tuple[str, bool]]:
    """Every module under ``root``: its dotted name -> (source, is a package ``__init__``)."""
    return dict(_discover(root))


@functools.cache
def _discover(root: Path) -> tuple[tuple[str, tuple[str, bool]], ...]:
    out: list[tuple[str, tuple[str, bool]]] = []
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        out.append((".".join(parts), (path.read_text(encoding="utf-8"), is_package)))
    return tuple(out)


def imports_of(
    module: str, source: str, is_package: bool, known: Iterable[str]
) -> list[tuple[int, str]]:
    """(line, imported module) for every import statement anywhere in ``source``.

    Relative imports are resolved against ``module``; ``from P import n`` counts as an import
    of ``P.n`` when that is one of the ``known`` modules, else of ``P``.
    """
    modules = set(known)
    return [
        (line, sub if sub is not None and sub in modules else target)
        for line, target, sub in _raw_imports(module, source, is_package)
    ]


@functools.cache
def _raw_imports(
    module: str, source: str, is_package: bool
) -> tuple[tuple[int, str, str | None], ...]:
    """(line, module, ``module.name`` of a from-import or None), parsed once per source."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[RawImport] = []
    for node in ast.walk(ast.parse(source, filename=module)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name, None) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.extend((node.lineno, target, f"{target}.{alias.name}") for alias in node.names)
    return tuple(found)


def back_edges(modules: Mapping[str, tuple[str, bool]]) -> list[str]:
    """Every import from a layer to a higher one, as ``file:line: a (layer) imports b (layer)``."""
    problems: list[str] = []
    for name, (source, is_package) in sorted(modules.items()):
        src_layer = layer_of(name)
        assert src_layer is not None
        for line, target in sorted(set(imports_of(name, source, is_package, modules))):
            dst_layer = layer_of(target)
            if dst_layer is None:
                continue
            if RANKS[dst_layer] > RANKS[src_layer]:
                problems.append(
                    f"{name} (line {line}, layer {src_layer}) imports {target} "
                    f"(layer {dst_layer}, above it)"
                )
    return problems


def test_the_package_has_no_back_edge() -> None:
    modules = discover()
    # sanity: the walk saw the whole package, every layer included
    assert {layer_of(m) for m in modules} == set(RANKS)
    problems = back_edges(modules)
    assert not problems, "imports against the layer order:\n" + "\n".join(problems)


def _with(extra: Mapping[str, str]) -> dict[str, tuple[str, bool]]:
    """The real package plus synthetic modules (name -> source; ``__init__`` if it ends so)."""
    modules = discover()
    for name, source in extra.items():
        is_package = name.endswith(".__init__")
        modules[name.removesuffix(".__init__")] = (source, is_package)
    return modules


@pytest.mark.parametrize(
    ("name", "source", "edge"),
    [
        # module-level, the example of the issue
        ("modalink.scene.bad", "from modalink.analyses import run\n", "modalink.analyses.run"),
        # function-local, as Scene.at and the loader had it
        (
            "modalink.scene.bad",
            "def at(self):\n    from modalink.assembly.configuration import configure\n",
            "modalink.assembly.configuration",
        ),
        # under TYPE_CHECKING (analyses/run.py had this one, function-local)
        (
            "modalink.analyses.bad",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from modalink.reports.html import write_report\n",
            "modalink.reports.html",
        ),
        # relative, two levels up
        (
            "modalink.solvers.eigen.bad",
            "from ...analyses import sweep\n",
            "modalink.analyses.sweep",
        ),
        # plain import statement
        ("modalink.kinematics.bad", "import modalink.assembly.mesh\n", "modalink.assembly.mesh"),
        # validation holds references only: no analyses
        (
            "modalink.validation.bad",
            "from modalink.analyses.transient import simulate\n",
            "modalink.analyses.transient",
        ),
        # a solver may not use the references (they sit above the solvers)
        (
            "modalink.solvers.bad",
            "from modalink.validation import beams\n",
            "modalink.validation.beams",
        ),
        # the base imports nothing above it, not even the scene (replaces the real module)
        (
            "modalink.vocabulary",
            "from modalink.scene.types import Scene\n",
            "modalink.scene.types",
        ),
        # the facade is above everything: nothing below may reach it
        ("modalink.reports.bad", "from modalink import load_scene\n", "modalink"),
    ],
)
def test_a_synthetic_back_edge_is_reported(name: str, source: str, edge: str) -> None:
    problems = back_edges(_with({name: source}))
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{name} (line ")
    assert f"imports {edge} (layer" in problems[0]


def test_a_module_outside_every_layer_is_refused() -> None:
    # a new top-level module or subpackage must be given a rank, not silently accepted
    with pytest.raises(AssertionError, match="belongs to no layer"):
        back_edges(_with({"modalink.helpers": "import math\n"}))


@pytest.mark.parametrize(
    ("name", "source"),
    [
        (
            "modalink.analyses.ok",
            "from modalink.validation.integrators import sdof_characteristics\n",
        ),
        ("modalink.assembly.ok", "from modalink.kinematics import kinematics\n"),
        ("modalink.reports.ok", "from modalink.analyses.run import RunResult\n"),
        ("modalink.cli.ok", "from modalink import __version__\n"),
        ("modalink.scene.ok", "from modalink.vocabulary import SOLVERS\nfrom . import types\n"),
        ("modalink.elements.ok", "import numpy\nfrom modalink.scene.types import Material\n"),
    ],
)
def test_allowed_imports_are_not_reported(name: str, source: str) -> None:
    assert back_edges(_with({name: source})) == []


def test_the_base_imports_nothing_above_it() -> None:
    modules = discover()
    for name in ("modalink.vocabulary", "modalink.exceptions", "modalink.limits"):
        source, is_package = modules[name]
        targets = {t for _, t in imports_of(name, source, is_package, modules)}
        assert {t for t in targets if t.startswith("modalink")} <= {
            "modalink.exceptions",
            "modalink.vocabulary",
            "modalink.limits",
        }
