"""Scene texts for tests: straight beams and small frames (format: docs/scene-format.md §1)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

#: the kinematics test scenes (tests/scenes/kinematics/)
KINEMATICS_SCENES = Path(__file__).resolve().parent / "scenes" / "kinematics"

STEEL = {"E": 2.0e11, "nu": 0.3, "rho": 7850.0}


def header(
    beam_theory: str = "euler-bernoulli",
    mass: str = "consistent",
    rotary_inertia: bool = True,
    width: float = 0.01,
    height: float = 0.02,
    material: dict[str, float] | None = None,
) -> str:
    mat = material or STEEL
    lines = [
        'format = "modalink-scene/1"',
        "[model]",
        f'beam_theory = "{beam_theory}"',
        f'mass = "{mass}"',
        f"rotary_inertia = {'true' if rotary_inertia else 'false'}",
        "[materials.steel]",
        *(f"{k} = {v!r}" for k, v in mat.items()),
        "[sections.bar]",
        'shape = "rectangle"',
        f"width = {width!r}",
        f"height = {height!r}",
    ]
    return "\n".join(lines) + "\n"


def vec(v: Iterable[float]) -> str:
    return "[" + ", ".join(repr(float(c)) for c in v) + "]"


def nodes_table(coords: dict[int, Sequence[float]]) -> str:
    return "[nodes]\n" + "".join(f"{n} = {vec(x)}\n" for n, x in coords.items())


def element(
    eid: int, a: int, b: int, vecxz: Sequence[float] | None = None, subdivide: int = 1
) -> str:
    text = f'[[elements]]\nid = {eid}\nnodes = [{a}, {b}]\nsection = "bar"\nmaterial = "steel"\n'
    if vecxz is not None:
        text += f"vecxz = {vec(vecxz)}\n"
    if subdivide != 1:
        text += f"subdivide = {subdivide}\n"
    return text


def support(node: int, fixed: str | Sequence[str] = "all") -> str:
    f = '"all"' if fixed == "all" else "[" + ", ".join(f'"{d}"' for d in fixed) + "]"
    return f"[[supports]]\nnode = {node}\nfixed = {f}\n"


def guide(node: int, direction: Sequence[float]) -> str:
    return f"[[guides]]\nnode = {node}\ndirection = {vec(direction)}\n"


def hinge(node: int, axis: Sequence[float], elements: Sequence[int]) -> str:
    return f"[[hinges]]\nnode = {node}\naxis = {vec(axis)}\nelements = {list(elements)}\n"


def cantilever(
    length: float,
    n: int,
    direction: Sequence[float] = (1.0, 0.0, 0.0),
    vecxz: Sequence[float] | None = None,
    **kw: object,
) -> str:
    """A cantilever of ``n`` elements (one scene element subdivided), clamped at node 1."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    text = header(**kw)  # type: ignore[arg-type]
    text += nodes_table({1: (0.0, 0.0, 0.0), 2: tuple(length * d)})
    text += element(1, 1, 2, vecxz=vecxz, subdivide=n)
    text += support(1)
    return text


def rotation_matrix(axis: Sequence[float], angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def fourbar_links_text() -> str:
    """The four-bar with joint B on two coincident nodes and a rigid link with an offset.

    Joint B (coupler-rocker) joins node 4 of the coupler to a new node 8 of the rocker (a
    rigid link with zero offset plus a hinge); a new coupler node 9, 0.02 m off the coupler
    point 6, follows node 6 by a rigid link whose offset turns with the coupler: constraint
    entries T that move with the configuration.
    """
    text = (KINEMATICS_SCENES / "fourbar.toml").read_text()
    node4 = "[0.33799283376819533, 0.0, -0.29352190946486656]"
    node7 = "7 = [0.3689964168840977, 0.0, -0.14676095473243328]\n"
    edits = (
        (node7, f"{node7}8 = {node4}\n9 = [0.16, 0.01, -0.26]\n"),
        ("id = 7\nnodes = [7, 4]", "id = 7\nnodes = [7, 8]"),
        (
            'bodies = ["coupler", "rocker"]\nnode = 4',
            'bodies = ["coupler", "rocker"]\nnodes = [4, 8]',
        ),
        ("coupler = [3, 4, 5]", "coupler = [3, 4, 5, 8]"),
        (
            "[mechanism.bodies]",
            '[[elements]]\nid = 8\nnodes = [9, 4]\nsection = "bar"\nmaterial = "steel"\n\n'
            "[[rigid_links]]\nmaster = 6\nslave = 9\n\n[mechanism.bodies]",
        ),
    )
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text
