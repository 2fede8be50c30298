"""Frequency sweep benchmark: warm-started subspace iteration against cold ARPACK.

The paper linkage as bundled (145 DOFs) and refined with ``subdivide`` (about 1e4 DOFs);
``--positions`` crank positions over a revolution, ``--modes`` modes. For each model, in the same
run: seconds per position of (a) our subspace iteration warm-started from the previous
position's modes and (b) ARPACK (shift-invert, cold) on the same configurations, split into the
eigen-solve and the rest (kinematics, assembly, certificate), plus total iterations.

    python benchmarks/sweep.py [--positions 120] [--modes 10] [--dofs 0 1e4]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import modalink
from modalink.analyses.sweep import sweep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import refine_to_dofs  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def refined(scene: modalink.Scene, dofs: float) -> modalink.Scene:
    """The scene refined to about ``dofs`` free DOFs, each element in proportion to its length
    (uniform subdivision would make the 0.01 m axes sub-millimetre elements)."""
    if dofs <= 0:
        return scene
    return refine_to_dofs(scene, dofs)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--positions", type=int, default=120)
    parser.add_argument("--modes", type=int, default=10)
    parser.add_argument(
        "--dofs", type=float, nargs="+", default=[0, 1e4],
        help="target free DOFs of the refined models (0: the scene as bundled)",
    )  # fmt: skip
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}, python {platform.python_version()}")  # fmt: skip
    base = modalink.load_scene(ROOT / "examples" / "paper_linkage.toml")
    step = 360.0 / args.positions
    stop = 360.0 - step
    header = (
        f"{'DOFs':>7} {'solver':>18} {'s/position':>11} {'eigen s/pos':>12} "
        f"{'iterations':>11} {'eigen ratio to arpack':>22}"
    )
    print(header)
    for target in args.dofs:
        scene = refined(base, target)
        dofs = scene.at().matrices(check=False).n
        rows = []
        for label, solver, warm in (("subspace (warm)", "subspace", True),
                                    ("arpack (cold)", "arpack", False)):  # fmt: skip
            t0 = time.perf_counter()
            res = sweep(
                scene, start_deg=0.0, stop_deg=stop, step_deg=step, count=args.modes,
                solver=solver, warm_start=warm,
            )  # fmt: skip
            total = time.perf_counter() - t0
            rows.append((label, total / args.positions, res))
        ref = float(rows[1][2].eigen_seconds.mean())
        for label, per_pos, res in rows:
            eig = float(res.eigen_seconds.mean())
            print(
                f"{dofs:>7} {label:>18} {per_pos:>11.4f} {eig:>12.4f} "
                f"{int(res.iterations.sum()):>11} {eig / ref:>6.2f}"
            )
        diff = np.abs(rows[0][2].sorted_frequencies_hz - rows[1][2].sorted_frequencies_hz)
        rel = float((diff / rows[1][2].sorted_frequencies_hz).max())
        print(f"{'':>7} max relative difference of the two sweeps' frequencies: {rel:.2e}")


if __name__ == "__main__":
    main()
