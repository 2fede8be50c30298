"""KED benchmark: seconds per step of the moving linkage, before and after the parametric model.

The paper linkage (``examples/paper_linkage.toml``, 145 free DOFs) and, with ``--dofs``, the
same linkage refined to about that many DOFs (:func:`common.refine_to_dofs`, elements cut in
proportion to their length), marched by the direct path (Newmark, average acceleration, the
scene's dt of 3 degrees at 100 rad/s) for ``--steps`` steps. Per step, split into

* ``kin``: the rigid kinematics of the new position;
* ``model``: K, M, C and the KED load R at that position;
* ``factor``: forming K̂ = K + a0 M + a1 C and factoring it;
* ``solve``: K̂ U = R̂ (with R̂) and the Newmark update;

for

* ``before``: as on main before issue 10: kinematics continued from a *copy* of the previous
  state (so the solver converges it again first), ``scene.at(θ).matrices()`` and
  ``load_vector`` (per-position assembly), SuperLU of K̂;
* ``after``: the kinematics continued from the solver's own previous state, the
  :mod:`modalink.assembly.parametric` model (dense K, M, C up to ``DENSE_MAX_DOFS``), dense
  Cholesky of K̂ up to ``DENSE_MAX_DOFS``, else SuperLU;
* ``floor``: measured in the same run on the same K̂ of every step: its dense Cholesky factor
  + solve (LAPACK ``potrf``/``potrs``), or above ``DENSE_MAX_DOFS`` its SuperLU factor +
  solve;

and the whole ``simulate(scene, "direct")`` of both (``assembly="parametric"`` and
``"per-step"``) with the largest difference of their output histories over the peak.

Then, on the paper linkage:

* the kinematics step alone, full Newton (``SolverOptions(quick=False)``, as before issue 10
  item 2) against the quick Newton (:mod:`modalink.kinematics.solver`), the quick one split
  into ``eval+J`` (constraints and Jacobian), ``eval`` (constraints only, the chord
  corrections), ``factor`` (QR of the Jacobian), ``gamma`` (the acceleration right-hand
  side), ``state`` (node motion of the new state) and ``other`` (prediction, rotations,
  triangular solves, bookkeeping), with their call counts per step;
* the modal path (the scene's modal request: 20 modes and the static correction) against the
  direct path, whole ``simulate`` calls per step with the chosen clock, and the split that
  ``simulate`` reports (``kinematics``, ``matrices``, ``modes``/``factor``, ``solve``;
  always wall time).
``--scan`` adds the dense-Cholesky against SuperLU factor + solve times of K̂ of the refined
linkage at a few sizes (the ``DENSE_MAX_DOFS`` threshold). BLAS runs on one thread for models
below ``SMALL_MODEL_DOFS`` as in ``simulate``. Timings are sums over the steps of the
``perf_counter`` differences, best of ``--repeat`` runs; the load average is printed (on a
busy machine the times are noisy: compare ratios within one run, or use ``--clock cpu``,
this process's CPU time, for the split and the factor scan).

    python benchmarks/ked.py [--steps 600] [--dofs 1e4] [--dofs-steps 20] [--repeat 3] [--scan]
        [--clock wall|cpu]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from modalink.analyses.transient import damping_model, simulate
from modalink.assembly.parametric import parametric_model
from modalink.kinematics import KinematicState, MechanismSolver
from modalink.scene.types import Scene
from modalink.solvers.threads import small_model_threads
from modalink.solvers.time.newmark import NewmarkConstants
from modalink.solvers.time.varying import DENSE_MAX_DOFS, StepMatrices, _effective, _factor

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

PHASES = ("kin", "model", "factor", "solve")

#: the clock of the per-phase split: wall time, or this process's CPU time (``--clock cpu``,
#: steadier on a busy machine: other processes' load does not count)
CLOCK = {"wall": time.perf_counter, "cpu": time.process_time}
clock = time.perf_counter


def load_average() -> str:
    if not hasattr(os, "getloadavg"):
        return "load average unknown"
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} on {os.cpu_count()} cores"


def march(scene: Scene, steps: int, variant: str) -> dict[str, float]:
    """Seconds per phase over ``steps`` Newmark steps (``variant``: before / after / floor)."""
    assert scene.mechanism is not None
    assert scene.analysis.transient is not None
    dt = scene.analysis.transient.dt
    c = NewmarkConstants.of(0.25, 0.5, dt)
    damping = damping_model(scene)
    kin = MechanismSolver(scene)
    model = parametric_model(scene)
    config0 = scene.at()
    n = config0.dofmap.n_free
    dense = n <= DENSE_MAX_DOFS
    u, v, a = np.zeros(n), np.zeros(n), np.zeros(n)
    out = dict.fromkeys((*PHASES, "floor"), 0.0)
    state: KinematicState | None = None
    for step in range(1, steps + 1):
        t = step * dt
        t0 = clock()
        if variant == "before":
            state = kin.at_time(t, None if state is None else dataclasses.replace(state))
        else:
            state = kin.at_time(t, state)
        t1 = clock()
        K: Any
        M: Any
        C: Any
        if variant == "before":
            config = scene.at(state.theta, kinematic_state=state)
            mats = config.matrices(check=False)
            K, M, R = mats.K, mats.M, config.load_vector(mats, t)
            C = damping.matrix(K, M)
        else:
            pm = model.at(state, t)
            pat, R = pm.pattern, pm.R
            cd = damping.alpha * pm.m_data + damping.beta * pm.k_data
            conv: Callable[[np.ndarray], Any] = pat.dense if dense else pat.csr
            K, M = conv(pm.k_data), conv(pm.m_data)
            C = conv(cd) if damping.kind == "rayleigh" else None
        t2 = clock()
        if variant == "before":
            k_hat = K + c.a0 * M + (0.0 if C is None else c.a1 * C)
        else:  # as direct_varying: one sum of the data on the shared pattern
            k_hat = _effective(StepMatrices(K=K, M=M, C=C, R=R), 1.0, c.a0, c.a1)
        if variant == "before":
            lu = spla.splu(sp.csc_matrix(k_hat), permc_spec="MMD_AT_PLUS_A")
            solve: Callable[[np.ndarray], np.ndarray] = lu.solve
        else:
            solve = _factor(k_hat.copy() if variant == "floor" else k_hat, DENSE_MAX_DOFS)
        t3 = clock()
        r_hat = R + M @ (c.a0 * u + c.a2 * v + c.a3 * a)
        if C is not None:
            r_hat = r_hat + C @ (c.a1 * u + c.a4 * v + c.a5 * a)
        u_new = solve(r_hat)
        a_new = c.a0 * (u_new - u) - c.a2 * v - c.a3 * a
        v = v + c.a6 * a + c.a7 * a_new
        u, a = u_new, a_new
        t4 = clock()
        for k, dt_k in zip(PHASES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            out[k] += dt_k
        if variant == "floor":
            # the floor: factor + solve of this very K̂, nothing else
            work = k_hat.copy() if dense else sp.csc_matrix(k_hat)
            if not dense:
                work.eliminate_zeros()
            t5 = clock()
            if dense:
                fac = sla.cho_factor(work, overwrite_a=True, check_finite=False)
                sla.cho_solve(fac, r_hat, check_finite=False)
            else:
                spla.splu(work, permc_spec="MMD_AT_PLUS_A").solve(r_hat)
            out["floor"] += clock() - t5
    return {k: val / steps for k, val in out.items()}


def best(fn: Callable[[], dict[str, float]], repeat: int) -> dict[str, float]:
    runs = [fn() for _ in range(max(1, repeat))]
    return {k: min(r[k] for r in runs) for k in runs[0]}


def report(scene: Scene, label: str, steps: int, repeat: int) -> None:
    n = scene.at().dofmap.n_free
    print(f"\n{label}: {n} free DOFs, {steps} steps (dense below {DENSE_MAX_DOFS} DOFs)")
    with small_model_threads(n):
        before = best(lambda: march(scene, steps, "before"), repeat)
        after = best(lambda: march(scene, steps, "after"), repeat)
        floor = best(lambda: march(scene, steps, "floor"), repeat)["floor"]
    print(f"  {'ms/step':>8} " + " ".join(f"{k:>8}" for k in (*PHASES, "total")))
    for name, row in (("before", before), ("after", after)):
        total = sum(row[k] for k in PHASES)
        print(
            f"  {name:>8} "
            + " ".join(f"{row[k] * 1e3:>8.3f}" for k in PHASES)
            + f" {total * 1e3:>8.3f}"
        )
    tb = sum(before[k] for k in PHASES)
    ta = sum(after[k] for k in PHASES)
    kind = "dense Cholesky" if n <= DENSE_MAX_DOFS else "SuperLU"
    print(f"  floor ({kind} factor + solve of the same K^): {floor * 1e3:.3f} ms")
    print(
        f"  ratios: before/after {tb / ta:.1f}x; after/floor {ta / floor:.1f}x "
        f"(without kinematics {(ta - after['kin']) / floor:.1f}x); before/floor {tb / floor:.1f}x"
    )
    req = scene.analysis.transient
    assert req is not None
    req = dataclasses.replace(req, revolutions=None, duration=steps * req.dt)
    t0 = clock()
    new = simulate(scene, "direct", request=req)
    t_new = clock() - t0
    t0 = clock()
    old = simulate(scene, "direct", request=req, assembly="per-step")
    t_old = clock() - t0
    diff = max(
        float(np.max(np.abs(new.series[k] - old.series[k])) / np.max(np.abs(old.series[k])))
        for k in old.series
    )
    print(
        f"  simulate(direct), whole call: parametric {t_new:.2f} s, per-step {t_old:.2f} s "
        f"({t_old / t_new:.1f}x); histories differ by {diff:.1e} of the peak"
    )


def kinematics_split(scene: Scene, steps: int, repeat: int) -> None:
    """The kinematics step alone: full against quick Newton, the quick one split."""
    from modalink.kinematics import SolverOptions
    from modalink.kinematics import solver as ksolver
    from modalink.kinematics.constraints import ConstraintStructure
    from modalink.kinematics.state import KinematicState as KS

    assert scene.analysis.transient is not None
    dt = scene.analysis.transient.dt

    def run(options: SolverOptions) -> float:
        kin = MechanismSolver(scene, options)
        state = None
        t0 = clock()
        for step in range(1, steps + 1):
            state = kin.at_time(step * dt, state)
        return (clock() - t0) / steps

    # interleaved, best of each: a drifting load on a shared machine hits both alike
    full = quick = float("inf")
    for _ in range(max(1, repeat)):
        full = min(full, run(SolverOptions(quick=False)))
        quick = min(quick, run(SolverOptions()))
    spent: dict[str, float] = {}
    calls: dict[str, int] = {}
    originals = {
        "evaluate": ConstraintStructure.evaluate,
        "gamma": ConstraintStructure.gamma,
        "of": ksolver._QR.of.__func__,  # type: ignore[attr-defined]
        "from_bodies": KS.from_bodies.__func__,  # type: ignore[attr-defined]
    }

    def timed(name: str, fn: Callable[..., Any], key: Callable[..., str]) -> Callable[..., Any]:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            out = fn(*args, **kwargs)
            k = key(*args, **kwargs)
            spent[k] = spent.get(k, 0.0) + clock() - t0
            calls[k] = calls.get(k, 0) + 1
            return out

        return wrapper

    def eval_key(self: Any, p: Any, R: Any, theta: Any, jacobian: bool = True) -> str:
        return "eval+J" if jacobian else "eval"

    try:
        ConstraintStructure.evaluate = timed("evaluate", originals["evaluate"], eval_key)  # type: ignore[method-assign]
        ConstraintStructure.gamma = timed("gamma", originals["gamma"], lambda *a, **k: "gamma")  # type: ignore[method-assign]
        ksolver._QR.of = classmethod(timed("of", originals["of"], lambda *a, **k: "factor"))  # type: ignore[method-assign,assignment]
        KS.from_bodies = classmethod(  # type: ignore[method-assign,assignment]
            timed("from_bodies", originals["from_bodies"], lambda *a, **k: "state")
        )
        total = run(SolverOptions())
    finally:
        ConstraintStructure.evaluate = originals["evaluate"]  # type: ignore[method-assign]
        ConstraintStructure.gamma = originals["gamma"]  # type: ignore[method-assign]
        ksolver._QR.of = classmethod(originals["of"])  # type: ignore[method-assign,assignment]
        KS.from_bodies = classmethod(originals["from_bodies"])  # type: ignore[method-assign,assignment]
    # one extra run's worth of calls at θ0 (the solvers' construction) is negligible
    parts = {k: v / steps for k, v in spent.items()}
    parts["other"] = total - sum(parts.values())
    print(f"\nkinematics step ({steps} steps of the paper linkage, ms/step):")
    print(f"  full Newton {full * 1e3:.3f}, quick Newton {quick * 1e3:.3f} ({full / quick:.1f}x)")
    names = ("eval+J", "eval", "factor", "gamma", "state", "other")
    print("  quick split: " + ", ".join(
        f"{k} {parts.get(k, 0.0) * 1e3:.3f}"
        + (f" ({calls.get(k, 0) / steps:.1f}/step)" if k in calls else "")
        for k in names
    ) + f"  [instrumented total {total * 1e3:.3f}]")  # fmt: skip


def modal_against_direct(scene: Scene, steps: int, repeat: int) -> None:
    """Whole ``simulate`` calls per step: the modal path against the direct one."""
    req = scene.analysis.transient
    assert req is not None
    req = dataclasses.replace(req, revolutions=None, duration=steps * req.dt)
    best_t = {"direct": float("inf"), "modal": float("inf")}
    split: dict[str, dict[str, float]] = {}
    for _ in range(max(1, repeat)):  # interleaved, as above
        for path in ("direct", "modal"):
            t0 = clock()
            res = simulate(scene, path, request=req)  # type: ignore[arg-type]
            elapsed = clock() - t0
            if elapsed < best_t[path]:
                best_t[path], split[path] = elapsed, dict(res.timings)
    rows = {
        path: (best_t[path] / steps, {k: v / steps for k, v in split[path].items()})
        for path in ("direct", "modal")
    }
    print(f"\nmodal against direct path ({steps} steps, {req.modal.count} modes, static "
          f"correction {req.modal.static_correction}), ms/step:")  # fmt: skip
    for path, (per, split) in rows.items():
        parts = ", ".join(f"{k} {v * 1e3:.3f}" for k, v in split.items())
        print(f"  {path:>6}: {per * 1e3:.3f}  ({parts}; wall)")
    print(f"  modal/direct {rows['modal'][0] / rows['direct'][0]:.2f}x")


def factor_times(k_hat: sp.csc_matrix, rhs: np.ndarray, reps: int) -> tuple[float, float]:
    """Best seconds of (dense Cholesky, SuperLU) factor + solve of ``k_hat``."""
    dense = k_hat.toarray()

    def chol() -> None:
        fac = sla.cho_factor(dense.copy(), overwrite_a=True, check_finite=False)
        sla.cho_solve(fac, rhs, check_finite=False)

    def lu() -> None:
        spla.splu(k_hat, permc_spec="MMD_AT_PLUS_A").solve(rhs)

    def timed(fn: Callable[[], None]) -> float:
        t0 = clock()
        fn()
        return clock() - t0

    return min(timed(chol) for _ in range(reps)), min(timed(lu) for _ in range(reps))


def scan(repeat: int) -> None:
    """Dense Cholesky against SuperLU (factor + solve) of K̂ of the refined linkage."""
    print("\nK^ factor + solve, dense Cholesky against SuperLU (refined paper linkage at theta0):")
    print(f"  {'DOFs':>6} {'dense ms':>9} {'SuperLU ms':>10} {'ratio':>6}")
    base = common.paper_scene()
    for target in (145, 200, 300, 500, 1000, 2000):
        scene = base if target == 145 else common.refine_to_dofs(base, target)[0]
        mats = scene.at().matrices(check=False)
        dt = 5.235e-4
        k_hat = (mats.K + (4.0 / dt**2) * mats.M).tocsc()
        reps = max(3, int(200 / max(1.0, mats.n / 100.0))) * repeat
        with small_model_threads(mats.n):
            td, ts = factor_times(k_hat, np.ones(mats.n), reps)
        print(f"  {mats.n:>6} {td * 1e3:>9.3f} {ts * 1e3:>10.3f} {td / ts:>6.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600, help="steps of the paper scene")
    parser.add_argument("--dofs", type=float, nargs="*", default=[], help="refined sizes")
    parser.add_argument("--dofs-steps", type=int, default=20, help="steps of the refined runs")
    parser.add_argument("--repeat", type=int, default=3, help="timing runs, best taken")
    parser.add_argument("--scan", action="store_true", help="dense/sparse threshold scan")
    parser.add_argument("--clock", choices=sorted(CLOCK), default="wall")
    args = parser.parse_args()
    global clock
    clock = CLOCK[args.clock]
    print(f"clock: {args.clock}")
    for line in common.machine_facts():
        print(line)
    print(load_average())
    report(common.paper_scene(), "paper linkage", args.steps, args.repeat)
    with small_model_threads(145):
        kinematics_split(common.paper_scene(), args.steps, args.repeat)
        modal_against_direct(common.paper_scene(), args.steps, args.repeat)
    for target in args.dofs:
        scene, h = common.refine_to_dofs(common.paper_scene(), target)
        report(scene, f"paper linkage refined (h = {h:.4g} m)", args.dofs_steps, args.repeat)
    if args.scan:
        scan(args.repeat)
    print(load_average())


if __name__ == "__main__":
    main()
