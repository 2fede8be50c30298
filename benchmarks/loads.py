"""Loads benchmark: what recovering the joint forces and the drive torque adds to a KED step.

The paper linkage (``examples/paper_linkage.toml``, 145 free DOFs) and, with ``--dofs``, the
same linkage refined to about that many DOFs (:func:`common.refine_to_dofs`), marched by the
direct path for ``--steps`` steps twice in the same run: with ``forces = false`` (the peer) and
with ``forces = true``. Printed per size: seconds per step of both runs, the ``observe`` phase
(the recovery, :mod:`modalink.analyses.loads`, with the rigid-body torque of the power
balance) per step, and the ratios ``observe / (model + factor + solve)`` and
``with forces / without``. Nothing here asserts a time.

Usage::

    python benchmarks/loads.py [--steps 240] [--dofs 1e3 1e4] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses

from common import best_of, dofs_of, machine_facts, paper_scene, refine_to_dofs

from modalink.analyses.transient import SimulationResult, simulate
from modalink.scene.types import Scene


def _run(scene: Scene, steps: int, forces: bool) -> SimulationResult:
    req = scene.analysis.transient
    assert req is not None
    request = dataclasses.replace(req, duration=steps * req.dt, revolutions=None, forces=forces)
    return simulate(scene, "direct", request=request)


def main() -> None:
    """Parse the arguments, run the sizes and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=240)
    parser.add_argument("--dofs", type=float, nargs="*", default=[])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    for line in machine_facts():
        print(line)
    scenes = [("paper", paper_scene())]
    for target in args.dofs:
        refined, _ = refine_to_dofs(paper_scene(), target)
        scenes.append((f"~{target:g} DOFs", refined))
    print(
        f"{'scene':>12} {'DOFs':>6} {'plain ms/step':>14} {'forces ms/step':>15} "
        f"{'observe ms/step':>16} {'observe/step':>13} {'forces/plain':>13}"
    )
    for name, scene in scenes:
        plain_s, _ = best_of(lambda s=scene: _run(s, args.steps, False), args.repeat)
        forces_s, res = best_of(lambda s=scene: _run(s, args.steps, True), args.repeat)
        t = res.timings
        step = t.get("matrices", 0.0) + t.get("factor", 0.0) + t.get("solve", 0.0)
        observe = t.get("observe", 0.0)
        n = args.steps
        print(
            f"{name:>12} {dofs_of(scene):>6} {1e3 * plain_s / n:>14.3f} "
            f"{1e3 * forces_s / n:>15.3f} {1e3 * observe / (n + 1):>16.3f} "
            f"{observe / step:>13.2f} {forces_s / plain_s:>13.2f}"
        )


if __name__ == "__main__":
    main()
