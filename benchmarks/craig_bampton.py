"""Craig–Bampton per body: frequency error, offline seconds and size against k, over the cycle.

For each model (the paper linkage as bundled, the four-bar of ``tests/scenes/kinematics`` with
every element cut in four, and with ``--dofs`` the paper linkage refined to about that many
free DOFs), ``--positions`` crank positions evenly over a revolution: the full parametrised
model's lowest ``--modes`` frequencies (certified subspace iteration) are the reference; for
each ``k`` of ``--k`` (interior modes per body; ``all`` keeps every one) the Craig–Bampton
model is built once (offline) and evaluated at every position (online: ``cb.at`` plus the
same certified solver on the reduced pencil). Each row: k, the reduced size r (boundary
DOFs + interior modes), the offline seconds, the largest relative frequency error over the
positions and modes, the index of the worst mode, and the online milliseconds per position,
the reduced matrices alone (``cb.at``) and with the modes, each with its ratio to the full
model's (``model.at``, and with the same solver) measured in the same run.

    python benchmarks/craig_bampton.py [--positions 24] [--modes 10] [--k 2 4 8 16 all] \
        [--dofs 0]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

import modalink
from modalink.assembly import parse_scene
from modalink.assembly.parametric import parametric_model
from modalink.kinematics import kinematics
from modalink.reduction.craig_bampton import craig_bampton_model
from modalink.scene.types import ReducedOptions
from modalink.solvers.threads import blas_threads

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import refine_to_dofs  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def fourbar_refined() -> modalink.Scene:
    """The four-bar with every element cut in four (42 to 60 interior DOFs per body)."""
    path = ROOT / "tests" / "scenes" / "kinematics" / "fourbar.toml"
    old = 'material = "steel"\n'
    text = path.read_text().replace(old, old + "subdivide = 4\n")
    return parse_scene(text, "fourbar_refined.toml")


def lowest(K: Any, M: Any, count: int) -> np.ndarray:
    """The ``count`` lowest frequencies (Hz), certified subspace iteration."""
    modes = modalink.solve_modes(sp.csr_matrix(K), sp.csr_matrix(M), count, solver="subspace")
    return np.asarray(modes.frequencies_hz)


def study(name: str, scene: modalink.Scene, args: argparse.Namespace) -> None:
    assert scene.mechanism is not None
    t0 = time.perf_counter()
    model = parametric_model(scene)
    build = time.perf_counter() - t0
    theta0 = scene.mechanism.drive.theta0
    step = 2.0 * np.pi / args.positions
    states = [kinematics(scene, theta0 + (j + 0.2) * step) for j in range(args.positions)]
    full = []
    at_s = eig_s = 0.0
    for state in states:
        t0 = time.perf_counter()
        pm = model.at(state)
        t1 = time.perf_counter()
        full.append(lowest(pm.K, pm.M, args.modes))
        at_s += t1 - t0
        eig_s += time.perf_counter() - t1
    full_at, full_s = at_s / len(states), (at_s + eig_s) / len(states)
    print(f"\n{name}: {model.n} free DOFs, parametric model built in {build:.3f} s; full model "
          f"per position: matrices {1e3 * full_at:.2f} ms, with {args.modes} modes "
          f"{1e3 * full_s:.2f} ms")  # fmt: skip
    print(f"{'k':>5} {'r':>5} {'offline s':>10} {'max rel err f':>14} {'worst mode':>10} "
          f"{'at ms':>8} {'vs full':>8} {'+modes ms':>10} {'vs full':>8}")  # fmt: skip
    for k_raw in args.k:
        k: int | str = k_raw if k_raw == "all" else int(k_raw)
        options = ReducedOptions(method="craig-bampton", interior_modes=k)  # type: ignore[arg-type]
        cb = craig_bampton_model(scene, options, model)
        worst, worst_mode = 0.0, 0
        at_s = eig_s = 0.0
        for state, f_full in zip(states, full, strict=True):
            t0 = time.perf_counter()
            red = cb.at(state)
            t1 = time.perf_counter()
            f = lowest(red.K, red.M, min(args.modes, cb.size))
            at_s += t1 - t0
            eig_s += time.perf_counter() - t1
            rel = np.abs(f / f_full[: f.size] - 1.0)
            if rel.max() > worst:
                worst, worst_mode = float(rel.max()), int(np.argmax(rel)) + 1
        red_at, red_s = at_s / len(states), (at_s + eig_s) / len(states)
        print(f"{k!s:>5} {cb.size:>5} {cb.offline_seconds:>10.3f} {worst:>14.2e} "
              f"{worst_mode:>10} {1e3 * red_at:>8.2f} {red_at / full_at:>8.2f} "
              f"{1e3 * red_s:>10.2f} {red_s / full_s:>8.2f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--positions", type=int, default=24)
    parser.add_argument("--modes", type=int, default=10)
    parser.add_argument("--k", nargs="+", default=["2", "4", "8", "16", "all"])
    parser.add_argument(
        "--dofs", type=float, nargs="*", default=[],
        help="also the paper linkage refined to about these free DOFs",
    )  # fmt: skip
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}, python {platform.python_version()}; one BLAS thread; "
          f"{args.positions} positions, first {args.modes} frequencies")  # fmt: skip
    paper = modalink.load_scene(ROOT / "examples" / "paper_linkage.toml")
    scenes: list[tuple[str, modalink.Scene]] = [
        ("paper linkage", paper),
        ("four-bar, elements cut in four", fourbar_refined()),
    ]
    for dofs in args.dofs:
        refined, _ = refine_to_dofs(paper, dofs)
        scenes.append((f"paper linkage refined to ~{dofs:g} DOFs", refined))
    with blas_threads(1):
        for name, scene in scenes:
            study(name, scene, args)


if __name__ == "__main__":
    main()
