"""Reduced-path benchmark: the cycle basis (and Craig–Bampton) against the direct path, same dt.

The paper linkage (``examples/paper_linkage.toml``, 145 free DOFs, 5 revolutions of 120 steps)
and, with ``--dofs``, the same linkage refined to about that many DOFs
(:func:`common.refine_to_dofs`) over ``--dofs-revolutions`` (fewer steps: the direct path of a
1e4-DOF model costs tens of ms a step). Each run is a whole ``simulate`` call at the scene's dt
(Newmark, average acceleration). Times are **CPU seconds of this process** (steadier than wall
time on a shared machine); printed per method:

* ``offline s``: what ``simulate`` builds before its steps (the damping fit, the parametrised
  model and, for the reduced path, the reduced model: snapshots, POD, projection), measured by
  building them again alone;
* ``online s``: the ``simulate`` call less that;
* ``ms/step``: the online time less the rigid kinematics, per step. The kinematics (solved at
  every step, the same work for every path; being made cheaper separately) is measured alone
  by marching the same steps, and printed once;
* ``speed-up``: direct online over reduced online, with and without the kinematics;
* ``error``: the reduction error, the compare's ``max_rel_error`` against the direct path at
  the same dt (per output the largest difference over its peak, the largest over outputs);
* ``indicator``: the run's error indicator (docs/theory.md §9.3), and their ratio.

``--sizes`` sets the cycle-basis sizes (default 30, 50, 70); ``craig-bampton`` runs with the
scene's ``interior_modes`` when its module is present, else the line says it is not built.
``--repeat`` keeps the best of several runs; the load average is printed.

    python benchmarks/reduced.py [--sizes 30,50,70] [--dofs 1e4] [--dofs-revolutions 0.25]
        [--dofs-sizes 50] [--repeat 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from modalink.analyses.transient import SimulationResult, damping_model, simulate
from modalink.assembly.parametric import parametric_model
from modalink.exceptions import InputError
from modalink.kinematics import MechanismSolver
from modalink.reduction import reduced_model
from modalink.scene.types import ReducedOptions, Scene
from modalink.solvers.threads import small_model_threads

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


def _request(scene: Scene, **reduced: Any) -> Any:
    req = scene.analysis.transient
    assert req is not None
    if reduced:
        req = dataclasses.replace(req, reduced=dataclasses.replace(req.reduced, **reduced))
    return req


def run(scene: Scene, path: str, repeat: int, **reduced: Any) -> tuple[SimulationResult, float]:
    """The result of ``simulate`` and its best CPU seconds over ``repeat`` calls."""
    req = _request(scene, **reduced)
    best = float("inf")
    res: SimulationResult | None = None
    for _ in range(max(1, repeat)):
        t0 = time.process_time()
        res = simulate(scene, path, request=req)  # type: ignore[arg-type]
        best = min(best, time.process_time() - t0)
    assert res is not None
    return res, best


def setup_cpu(scene: Scene, **reduced: Any) -> float:
    """CPU seconds of what ``simulate`` builds before its steps: the damping fit and the
    parametrised model, and with ``reduced`` options the reduced model (offline)."""
    t0 = time.process_time()
    damping = damping_model(scene)
    model = parametric_model(scene)
    if reduced:
        with small_model_threads(model.n):
            reduced_model(
                scene, _request(scene, **reduced).reduced, model, rayleigh=damping.coefficients()
            )
    return time.process_time() - t0


def kinematics_cpu(scene: Scene, steps: int) -> float:
    """CPU seconds of the rigid kinematics of every step alone (as the steppers solve it)."""
    req = scene.analysis.transient
    assert req is not None
    kin = MechanismSolver(scene)
    state = kin.at_time(0.0, None)
    t0 = time.process_time()
    for step in range(1, steps + 1):
        state = kin.at_time(step * req.dt, state)
    return time.process_time() - t0


def row(
    label: str,
    res: SimulationResult,
    cpu: float,
    setup: float,
    kin: float,
    steps: int,
    direct: tuple[SimulationResult, float] | None,
) -> str:
    online = cpu - setup
    rest = online - kin
    text = f"  {label:<22} {setup:>9.2f} {online:>9.2f} {1e3 * rest / steps:>9.3f}"
    split = ", ".join(
        f"{k} {1e3 * v / steps:.3f}"
        for k, v in res.timings.items()
        if k in ("kinematics", "matrices", "factor", "solve", "observe", "indicator")
    )
    wall = res.online_seconds if res.online_seconds is not None else res.seconds
    split = f"\n  {'':<22} simulate's own: online {wall:.3f} s wall; ms/step {split}"
    if direct is None:
        return text + split
    d_res, d_online = direct
    err = rel_error(res, d_res)
    ind = res.error_indicator if res.error_indicator is not None else float("nan")
    return (
        text
        + (
            f" {d_online / online:>8.1f}x {(d_online - kin) / rest:>8.1f}x {err:>10.2e} "
            f"{ind:>10.2e} {err / ind if ind > 0 else float('nan'):>7.2f}"
        )
        + split
    )


def study(scene: Scene, title: str, sizes: list[int], repeat: int) -> None:
    req = scene.analysis.transient
    assert req is not None
    print(f"\n{title}: {common.dofs_of(scene)} free DOFs, dt = {req.dt:g} s; {load_average()}")
    direct, d_cpu = run(scene, "direct", repeat)
    steps = len(direct.time) - 1
    kin = kinematics_cpu(scene, steps)
    d_setup = setup_cpu(scene)
    print(
        f"  {steps} steps; kinematics alone {kin:.2f} s CPU ({1e3 * kin / steps:.3f} ms/step), "
        "the same for every path"
    )
    head = (
        f"  {'method':<22} {'offline s':>9} {'online s':>9} {'ms/step':>9} "
        f"{'speed-up':>9} {'w/o kin':>9} {'error':>10} {'indicator':>10} {'err/ind':>7}"
    )
    print(head)
    print(row("direct", direct, d_cpu, d_setup, kin, steps, None))
    d_pair = (direct, d_cpu - d_setup)
    for size in sizes:
        opts = {"method": "cycle-basis", "size": size}
        red, cpu = run(scene, "reduced", repeat, **opts)
        print(row(f"cycle-basis r={size}", red, cpu, setup_cpu(scene, **opts), kin, steps, d_pair))
        sys.stdout.flush()
    try:
        cb, cpu = run(scene, "reduced", repeat, method="craig-bampton")
    except InputError as exc:
        print(f"  craig-bampton          not run: {exc}")
    else:
        cb_size = cb.basis.get("size") if cb.basis else None
        setup = setup_cpu(scene, method="craig-bampton")
        print(row(f"craig-bampton r={cb_size}", cb, cpu, setup, kin, steps, d_pair))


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
