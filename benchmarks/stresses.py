"""Cost of the stress recovery per state of a mechanism, against the step's own model evaluation.

For the paper linkage (and refined to about ``--dofs`` free DOFs) at ``--positions`` crank
angles, with U a static state of each position, the best of ``--repeat`` times of:

* ``observe``: one :meth:`PeakTracker.observe` (``T(θ) U``, gather of the element ends, one
  einsum over all elements, the extreme-fibre stresses and the running peak);
* ``T(θ) U``: :meth:`ParametricModel.raw_displacements` alone (the floor: the recovery cannot
  be cheaper than forming the raw DOFs);
* ``model.at``: :meth:`ParametricModel.at`, the matrices and load that every KED step evaluates
  anyway (the peer: the recovery is cheap when it is a small fraction of it).

It prints the per-state seconds and the ratios ``observe / model.at`` and
``observe / T(θ) U``, measured in the same run. Run from the repository root::

    python benchmarks/stresses.py [--dofs 1e4] [--positions 20] [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from common import best_of, machine_facts, paper_scene, refine_to_dofs

from modalink.analyses.stresses import StressRecovery
from modalink.assembly.parametric import parametric_model
from modalink.kinematics import MechanismSolver


def measure(scene, positions: int, repeat: int) -> dict[str, float]:
    """Per-state seconds of the three operations (module docstring), summed over positions."""
    t0 = time.perf_counter()
    model = parametric_model(scene)
    recovery = StressRecovery.for_mechanism(model)
    offline = time.perf_counter() - t0
    solver = MechanismSolver(scene)
    states = [
        solver.solve(math.radians(d), omega=10.0, epsilon=0.0)
        for d in np.linspace(0.0, 360.0, positions, endpoint=False)
    ]
    totals = {"observe": 0.0, "raw": 0.0, "at": 0.0}
    tracker = recovery.tracker()
    for k, state in enumerate(states):
        pm = model.at(state)
        U = spla.splu(sp.csc_matrix(pm.K)).solve(pm.R)
        totals["observe"] += best_of(
            lambda k=k, U=U, state=state: tracker.observe(k, 0.0, U, state), repeat
        )[0]
        totals["raw"] += best_of(
            lambda U=U, state=state: model.raw_displacements(state, U), repeat
        )[0]
        totals["at"] += best_of(lambda state=state: model.at(state), repeat)[0]
    out = {key: value / positions for key, value in totals.items()}
    out["offline"] = offline
    out["dofs"] = float(model.n)
    out["elements"] = float(recovery.n_elements)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dofs", type=float, nargs="*", default=[1e4], help="refined sizes")
    parser.add_argument("--positions", type=int, default=20, help="crank angles")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions (best of)")
    args = parser.parse_args()
    for line in machine_facts():
        print(line)
    scenes = [("paper linkage", paper_scene())]
    for target in args.dofs:
        refined, _ = refine_to_dofs(paper_scene(), target)
        scenes.append((f"refined to ~{target:g} DOFs", refined))
    print()
    print(
        f"{'model':<26} {'DOFs':>6} {'elements':>8} {'offline s':>10} {'observe s':>10} "
        f"{'T(θ)U s':>10} {'model.at s':>10} {'obs/at':>7} {'obs/TU':>7}"
    )
    for name, scene in scenes:
        r = measure(scene, args.positions, args.repeat)
        print(
            f"{name:<26} {int(r['dofs']):>6} {int(r['elements']):>8} {r['offline']:>10.3g} "
            f"{r['observe']:>10.3g} {r['raw']:>10.3g} {r['at']:>10.3g} "
            f"{r['observe'] / r['at']:>7.2f} {r['observe'] / r['raw']:>7.2f}"
        )


if __name__ == "__main__":
    main()
