"""Reduced-path benchmark: the cycle basis (and Craig–Bampton) against the direct path, same dt.

The paper linkage (``examples/paper_linkage.toml``, 145 free DOFs, 5 revolutions of 120 steps)
and, with ``--dofs``, the same linkage refined to about that many DOFs
(:func:`common.refine_to_dofs`) over ``--dofs-revolutions`` (fewer steps: the direct path of a
1e4-DOF model costs tens of ms a step). Each run is a whole ``simulate`` call at the scene's dt
(Newmark, average acceleration); printed per method:

* ``offline s``: the reduced model's construction (snapshots, POD, projection);
* ``online s``: the integration (``simulate``'s seconds less the offline part), and apart from
  it the kinematics (``kin ms/step``: the rigid kinematics solved at every step, the same work
  for every path, being made cheaper separately) and the rest (``ms/step``: matrices, factor,
  solve, outputs and, for the reduced path, the error indicator's sampled full solves);
* ``speed-up``: direct online over reduced online, with and without the kinematics;
* ``error``: the reduction error, the compare's ``max_rel_error`` against the direct path at
  the same dt (per output the largest difference over its peak, the largest over outputs);
* ``indicator``: the run's error indicator (docs/theory.md §9.3), and their ratio.

``--sizes`` sets the cycle-basis sizes (default 30, 50, 70); ``craig-bampton`` runs with the
scene's ``interior_modes`` when its module is present, else the line says it is not built.
Timings are wall time of one run each (``--repeat`` for the best of several); the load average
is printed: on a busy machine compare ratios within one run.

    python benchmarks/reduced.py [--sizes 30,50,70] [--dofs 1e4] [--dofs-revolutions 0.25]
        [--dofs-sizes 50] [--repeat 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from modalink.analyses.transient import SimulationResult, simulate
from modalink.exceptions import InputError
from modalink.scene.types import ReducedOptions, Scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402


def load_average() -> str:
    if not hasattr(os, "getloadavg"):
        return "load average unknown"
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} on {os.cpu_count()} cores"


def rel_error(a: SimulationResult, b: SimulationResult) -> float:
    """The compare's max_rel_error of ``a`` against ``b``."""
    return max(
        float(np.abs(a.series[k] - b.series[k]).max() / np.abs(b.series[k]).max()) for k in b.series
    )


def run(scene: Scene, path: str, repeat: int, **reduced: Any) -> SimulationResult:
    req = scene.analysis.transient
    assert req is not None
    if reduced:
        req = dataclasses.replace(req, reduced=dataclasses.replace(req.reduced, **reduced))
    best: SimulationResult | None = None
    for _ in range(max(1, repeat)):
        res = simulate(scene, path, request=req)  # type: ignore[arg-type]
        if best is None or res.seconds < best.seconds:
            best = res
    assert best is not None
    return best


def row(label: str, res: SimulationResult, steps: int, direct: SimulationResult | None) -> str:
    offline = float(res.basis["offline_seconds"]) if res.basis else 0.0
    online = res.online_seconds if res.online_seconds is not None else res.seconds
    kin = res.timings.get("kinematics", 0.0)
    rest = online - kin
    text = (
        f"  {label:<22} {offline:>9.2f} {online:>9.2f} {1e3 * kin / steps:>12.3f} "
        f"{1e3 * rest / steps:>9.3f}"
    )
    if direct is None:
        return text
    d_on = direct.seconds
    d_rest = d_on - direct.timings.get("kinematics", 0.0)
    err = rel_error(res, direct)
    ind = res.error_indicator if res.error_indicator is not None else float("nan")
    return text + (
        f" {d_on / online:>8.1f}x {d_rest / rest:>8.1f}x {err:>10.2e} {ind:>10.2e} "
        f"{err / ind if ind > 0 else float('nan'):>7.2f}"
    )


def study(scene: Scene, title: str, sizes: list[int], repeat: int) -> None:
    req = scene.analysis.transient
    assert req is not None
    print(f"\n{title}: {common.dofs_of(scene)} free DOFs, dt = {req.dt:g} s; {load_average()}")
    head = (
        f"  {'method':<22} {'offline s':>9} {'online s':>9} {'kin ms/step':>12} {'ms/step':>9} "
        f"{'speed-up':>9} {'w/o kin':>9} {'error':>10} {'indicator':>10} {'err/ind':>7}"
    )
    print(head)
    direct = run(scene, "direct", repeat)
    steps = len(direct.time) - 1
    print(row("direct", direct, steps, None))
    for size in sizes:
        red = run(scene, "reduced", repeat, method="cycle-basis", size=size)
        print(row(f"cycle-basis r={size}", red, steps, direct), flush=True)
    try:
        cb = run(scene, "reduced", repeat, method="craig-bampton")
    except InputError as exc:
        print(f"  craig-bampton          not run: {exc}")
    else:
        print(row(f"craig-bampton r={cb.basis and cb.basis.get('size')}", cb, steps, direct))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="30,50,70", help="cycle-basis sizes on the paper scene")
    p.add_argument("--dofs", type=float, default=0.0, help="also the refined linkage (~DOFs)")
    p.add_argument("--dofs-revolutions", type=float, default=0.25)
    p.add_argument("--dofs-sizes", default="50", help="cycle-basis sizes on the refined one")
    p.add_argument("--repeat", type=int, default=1)
    args = p.parse_args(argv)
    for line in common.machine_facts():
        print(line)
    paper = common.paper_scene()
    study(
        paper, "paper linkage, 5 revolutions", [int(s) for s in args.sizes.split(",")], args.repeat
    )
    if args.dofs:
        refined, h = common.refine_to_dofs(paper, args.dofs)
        req = refined.analysis.transient
        assert req is not None
        refined = dataclasses.replace(
            refined,
            analysis=dataclasses.replace(
                refined.analysis,
                transient=dataclasses.replace(
                    req, revolutions=args.dofs_revolutions, reduced=ReducedOptions()
                ),
            ),
        )
        study(
            refined,
            f"paper linkage refined (h = {h:.4g} m), {args.dofs_revolutions:g} revolutions",
            [int(s) for s in args.dofs_sizes.split(",")],
            args.repeat,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
