"""Frequency sweep benchmark: the eigen backends on the parametric model, time split per part.

The paper linkage as bundled (145 DOFs) and refined with ``subdivide`` (about 1e4 DOFs);
``--positions`` crank positions over a revolution, ``--modes`` modes. For each model, in the same
run, ``modalink.analyses.sweep.sweep`` with: (a) our subspace iteration warm-started from the
previous positions' modes (the default), (b) ARPACK (shift-invert) cold and (c) warm (the
previous position's first mode as its start vector), (d) the dense LAPACK solver (small models
only). Each row: the whole sweep's wall seconds and CPU seconds of the process (steadier than
the wall clock on a busy machine), and the sweep's own split over the positions: eigen (backend
and certificate), model (K, M and their θ-derivatives from the parametric model, and the
slopes), kinematics; the parametric model's one-off build; total iterations. Every solution is
certified (the sweep refuses one that fails its certificate). The last line per model: the
largest relative difference between the backends' frequencies.

    python benchmarks/sweep.py [--positions 120] [--modes 10] [--dofs 0 1e4] [--repeat 1]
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
from modalink.analyses.sweep import SweepResult, sweep
from modalink.assembly.parametric import parametric_model

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import refine_to_dofs  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: the dense backend only below this many DOFs (it solves the full n x n problem)
DENSE_BENCH_DOFS = 2000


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
    parser.add_argument("--repeat", type=int, default=1, help="best of N runs per row (CPU)")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numpy {np.__version__}, python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    base = modalink.load_scene(ROOT / "examples" / "paper_linkage.toml")
    step = 360.0 / args.positions
    stop = 360.0 - step
    print(
        f"{'DOFs':>7} {'solver':>16} {'wall s':>7} {'cpu s':>7} {'eigen s':>8} {'model s':>8} "
        f"{'kin s':>6} {'eig+mod':>8} {'build s':>8} {'iters':>6}"
    )
    for target in args.dofs:
        scene = refined(base, target)
        t0 = time.perf_counter()
        model = parametric_model(scene)
        build = time.perf_counter() - t0
        dofs = model.n
        runs = [("subspace (warm)", "subspace", True), ("arpack (cold)", "arpack", False),
                ("arpack (warm)", "arpack", True)]  # fmt: skip
        if dofs <= DENSE_BENCH_DOFS:
            runs.append(("dense", "dense", False))
        results: list[SweepResult] = []
        for label, solver, warm in runs:
            best: tuple[float, float, SweepResult] | None = None
            for _ in range(max(1, args.repeat)):
                c0, w0 = time.process_time(), time.perf_counter()
                res = sweep(
                    scene, start_deg=0.0, stop_deg=stop, step_deg=step, count=args.modes,
                    solver=solver, warm_start=warm,  # type: ignore[arg-type]
                )  # fmt: skip
                cpu, wall = time.process_time() - c0, time.perf_counter() - w0
                if best is None or cpu < best[0]:
                    best = (cpu, wall, res)
            assert best is not None
            cpu, wall, res = best
            results.append(res)
            eig, mod = float(res.eigen_seconds.sum()), float(res.model_seconds.sum())
            print(
                f"{dofs:>7} {label:>16} {wall:>7.3f} {cpu:>7.3f} {eig:>8.3f} {mod:>8.3f} "
                f"{float(res.kinematics_seconds.sum()):>6.3f} {eig + mod:>8.3f} {build:>8.3f} "
                f"{int(res.iterations.sum()):>6}"
            )
        ref = results[1].sorted_frequencies_hz
        rel = max(float((np.abs(r.sorted_frequencies_hz - ref) / ref).max()) for r in results)
        print(f"{'':>7} max relative difference of the sweeps' frequencies: {rel:.2e}")


if __name__ == "__main__":
    main()
