"""Transient benchmark: seconds per time step against the floor and OpenSeesPy, and the KED split.

1. A fixed structure, a 40-storey steel moment-frame tower, meshed to about ``--sizes``
   free DOFs (the same tower at every size, its members cut by
   :func:`common.refine_to_dofs`). Per size:

   * modalink's direct Newmark (average acceleration, ``Newmark().iterate``): seconds per
     step, the one factorization of ``K^`` (and the initial acceleration) excluded and
     reported separately;
   * the *floor*, measured in the same run: per step one solve with the cached factor of
     ``K^`` (the same SuperLU factor Newmark uses) plus the two products ``M x``, ``C y`` of
     the effective load and their sum;
   * OpenSeesPy on the same model (``integrator('Newmark', 0.5, 0.25)``,
     ``algorithm('Linear', '-factorOnce')``, ``analysis('Transient')``, ``--opensees-system``
     solvers): seconds per step after the first, the first step (OpenSees' numbering,
     assembly and factorization) reported separately; the displacement history at the
     loaded DOF is compared with modalink's (relative max error) and the lowest frequencies
     with ``ops.eigen`` (``--eigen-check``);
   * the modal path: 20 modes (subspace), Newmark in modal coordinates (``solve`` with the
     loaded DOF as output): seconds per step, its fixed cost (``solve`` of 0 steps: the
     check of the modes and the projections) excluded and reported separately, and the
     seconds of the modes.

   Every timing is the best of ``--repeat`` runs, the runs of modalink, the floor and
   OpenSees interleaved so that they share the machine's load.
2. The paper linkage (KED): seconds per step split into kinematics, assembly (matrices and
   load), factorization and solve.

The tower: 3 x 3 columns on a 6 m grid (two bays each way, 12 m x 12 m plan), 40 storeys of
3.5 m (140 m high), every storey with the 12 beams between its 9 column heads. Columns: a
wide-flange ``generic`` section (HEB 400-like: A = 1.98e-2 m^2, Iy = 5.77e-4 m^4, Iz =
1.08e-4 m^4, J = 3.56e-6 m^4), beams an IPE 450-like one (A = 9.88e-3 m^2, Iy = 3.37e-4 m^4,
Iz = 1.68e-5 m^4, J = 6.69e-7 m^4), steel (E = 210 GPa, nu = 0.3, rho = 7850 kg/m^3),
Euler-Bernoulli beams, lumped mass with rotary inertia plus an 8 t point mass at every floor
node (the floor slabs); clamped at the 9 column bases; a 10 kN horizontal (x) step load at a
top corner, applied from the first step (``R(0) = 0``, ``R(t > 0) = R``: the structure
starts at rest, as OpenSees' ``Constant`` time series does); Rayleigh damping ``C = 0.1 M +
1e-3 K``; ``dt = 1e-3`` s. Every member is axis-aligned, so the nodal rotary inertia is
diagonal in global axes and OpenSees' ``mass`` command represents the lumped mass exactly
(no extra nodes: the same DOFs and sparsity as modalink). The mesh is refined along the
members only (storeys, plan and load stay), so the factor stays cheap: the members' interior
nodes are eliminated without fill and what is left couples 9 column heads per floor.

    python benchmarks/transient.py [--sizes 1e4 1e5] [--steps 50] [--repeat 3] [--threads N]
        [--opensees-system BandSPD ...] [--no-opensees] [--no-eigen-check]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import modalink
from modalink.analyses.transient import simulate
from modalink.solvers.eigen import solve_modes
from modalink.solvers.threads import blas_threads
from modalink.solvers.time import LinearSystem, ModalSuperposition, Newmark
from modalink.solvers.time._linalg import Factorized

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: the tower: columns per side, bay (m), storeys, storey height (m), floor mass per node (kg)
SIDE, BAY, STOREYS, STOREY, FLOOR_MASS = 3, 6.0, 40, 3.5, 8000.0
#: horizontal step load at the top corner (N), Rayleigh damping C = ALPHA M + BETA K, step (s)
LOAD, ALPHA, BETA, DT = 10e3, 0.1, 1e-3, 1e-3

HEADER = """
format = "modalink-scene/1"
[model]
mass = "lumped"
beam_theory = "euler-bernoulli"
[materials.steel]
E = 2.1e11
nu = 0.3
rho = 7850.0
[sections.column]
shape = "generic"
A = 1.98e-2
Iy = 5.77e-4
Iz = 1.08e-4
J = 3.56e-6
[sections.beam]
shape = "generic"
A = 9.88e-3
Iy = 3.37e-4
Iz = 1.68e-5
J = 6.69e-7
"""


def tower() -> tuple[str, int]:
    """The tower's scene (one element per member) and the id of its loaded top-corner node."""
    idx: dict[tuple[int, int, int], int] = {}
    lines = [HEADER, "[nodes]"]
    for k in range(STOREYS + 1):
        for j in range(SIDE):
            for i in range(SIDE):
                idx[i, j, k] = len(idx) + 1
                lines.append(f"{idx[i, j, k]} = [{BAY * i!r}, {BAY * j!r}, {STOREY * k!r}]")
    eid = 0
    for (i, j, k), n in idx.items():
        for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
            m = idx.get((i + di, j + dj, k + dk))
            if m is None or (k == 0 and not dk):
                continue  # no beams at the base
            eid += 1
            section, vec = ("column", "[1.0, 0.0, 0.0]") if dk else ("beam", "[0.0, 0.0, 1.0]")
            lines.append(
                f'[[elements]]\nid = {eid}\nnodes = [{n}, {m}]\nsection = "{section}"\n'
                f'material = "steel"\nvecxz = {vec}'
            )
    for (_i, _j, k), n in idx.items():
        if k == 0:
            lines.append(f'[[supports]]\nnode = {n}\nfixed = "all"')
        else:
            lines.append(f"[[masses]]\nnode = {n}\nmass = {FLOOR_MASS!r}")
    top = idx[SIDE - 1, SIDE - 1, STOREYS]
    lines.append(f'[[loads]]\nnode = {top}\nforce = [{LOAD!r}, 0.0, 0.0]\ntime = "step"')
    return "\n".join(lines) + "\n", top


@dataclasses.dataclass
class Case:
    """One size of the tower: its configuration, matrices, load and loaded DOF."""

    config: Any
    mats: Any
    K: Any
    M: Any
    C: Any
    r: np.ndarray
    top: int
    dof: int
    h: float
    build_seconds: float

    def load(self, t: float) -> np.ndarray:
        return self.r if t > 0.0 else np.zeros_like(self.r)

    def system(self, damped: bool = True) -> LinearSystem:
        return LinearSystem(K=self.K, M=self.M, C=self.C if damped else None, load=self.load)


def make_case(target: float) -> Case:
    t0 = time.perf_counter()
    text, top = tower()
    scene, h = common.refine_to_dofs(modalink.parse_scene(text), target)
    config = scene.at()
    mats = config.matrices()
    K, M = mats.K, mats.M
    C = (ALPHA * M + BETA * K).tocsr()
    r = config.load_vector(mats, 0.0)  # the step's value (its factor is 1 at t = 0)
    dof = config.dofmap.labels.index((top, "ux"))
    return Case(config, mats, K, M, C, r, top, dof, h, time.perf_counter() - t0)


def direct_run(case: Case, system: LinearSystem, steps: int) -> tuple[float, float, np.ndarray]:
    """``Newmark().iterate``: (setup seconds incl. the factorization, seconds/step, u[dof])."""
    nm = Newmark()
    t0 = time.perf_counter()
    states = nm.iterate(system, None, None, DT, steps)
    t1 = time.perf_counter()
    u = np.empty(steps + 1)
    for s in states:
        u[s.step] = s.u[case.dof]
    return t1 - t0, (time.perf_counter() - t1) / steps, u


def floor_run(case: Case, fac: Factorized, steps: int) -> float:
    """Seconds per step of one cached-factor solve plus ``M x + C y`` (the floor)."""
    rng = np.random.default_rng(0)
    x, y = rng.standard_normal(case.mats.n), rng.standard_normal(case.mats.n)
    t0 = time.perf_counter()
    for _ in range(steps):
        u = fac.solve(case.r + case.M @ x + case.C @ y)
        x, y = u, u
    return (time.perf_counter() - t0) / steps


def opensees_define(case: Case, ops: Any) -> common.OpenSeesModel:
    model = common.build_opensees_model(case.config, case.mats, rotary="exact", ops=ops)
    if model.dumbbell_nodes or model.hinge_nodes:
        raise RuntimeError("the tower should need neither dumbbell nor hinge nodes")
    return model


def opensees_run(
    case: Case, steps: int, system: str, ops: Any
) -> tuple[float, float, float, np.ndarray]:
    """OpenSees Newmark on the case: (build s, first-step s, seconds/step after it, u[dof])."""
    model = opensees_define(case, ops)
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(case.top, LOAD, 0.0, 0.0, 0.0, 0.0, 0.0)
    ops.rayleigh(ALPHA, BETA, 0.0, 0.0)  # C = alphaM M + betaK K (current = initial: linear)
    ops.constraints("Plain")  # supports only (fix)
    ops.numberer("RCM")
    ops.system(system)
    ops.integrator("Newmark", 0.5, 0.25)
    ops.algorithm("Linear", "-factorOnce")
    ops.analysis("Transient")
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "u.txt")
        ops.recorder("Node", "-file", out, "-precision", 17, "-node", case.top, "-dof", 1, "disp")
        t0 = time.perf_counter()
        ops.analyze(1, DT)  # numbering, assembly, factorization and the first step
        t1 = time.perf_counter()
        ops.analyze(steps - 1, DT)
        t2 = time.perf_counter()
        ops.remove("recorders")  # flushes and closes the file
        u = np.concatenate([[0.0], np.loadtxt(out, ndmin=1)])
    ops.wipe()
    return model.build_seconds, t1 - t0, (t2 - t1) / max(steps - 1, 1), u


def opensees_frequencies(case: Case, count: int, ops: Any) -> tuple[np.ndarray, float]:
    opensees_define(case, ops)
    lam, seconds = common.opensees_eigen(count, "-genBandArpack", ops=ops)
    ops.wipe()
    return np.sqrt(lam) / (2.0 * math.pi), seconds


def fixed_structure(target: float, args: argparse.Namespace, ops: Any) -> dict[str, Any]:
    case = make_case(target)
    n = case.mats.n
    system = case.system()
    print(
        f"  -- {n} DOFs: h = {case.h:.3g} m, {case.config.mesh.n_elements} elements, "
        f"nnz(K) = {case.K.nnz}, model built in {case.build_seconds:.1f} s",
        flush=True,
    )
    nm = Newmark()
    wk, wm, wc = nm.effective_weights(DT)
    t0 = time.perf_counter()
    fac = Factorized((wk * case.K + wm * case.M + wc * case.C).tocsr(), "K^")
    t_factor = time.perf_counter() - t0
    best: dict[str, float] = {"direct": math.inf, "setup": math.inf, "floor": math.inf}
    os_best: dict[str, dict[str, float]] = {
        s: {"step": math.inf, "first": math.inf, "build": math.inf} for s in args.opensees_system
    }
    u_ours = u_os = None
    agree: dict[str, float] = {}
    for _ in range(args.repeat):
        setup, step, u_ours = direct_run(case, system, args.steps)
        best["direct"] = min(best["direct"], step)
        best["setup"] = min(best["setup"], setup)
        best["floor"] = min(best["floor"], floor_run(case, fac, args.steps))
        if ops is not None:
            for s in args.opensees_system:
                build, first, step_os, u_os = opensees_run(case, args.steps, s, ops)
                b = os_best[s]
                b["step"], b["first"] = min(b["step"], step_os), min(b["first"], first)
                b["build"] = min(b["build"], build)
                agree[s] = float(np.max(np.abs(u_os - u_ours)) / np.max(np.abs(u_ours)))
    # the modal path
    t0 = time.perf_counter()
    modes = solve_modes(case.K, case.M, 20, solver="subspace")
    t_modes = time.perf_counter() - t0
    w = np.sqrt(np.asarray(modes.eigenvalues))
    modal = ModalSuperposition(modes.shapes, w, 0.02, newmark=Newmark())
    modal_system = case.system(damped=False)
    modal_run = {0: math.inf, args.steps: math.inf}
    for _ in range(args.repeat):
        for count in modal_run:  # 0 steps: the fixed cost (mode check, projections)
            t0 = time.perf_counter()
            modal.solve(modal_system, None, None, DT, count, outputs=np.array([case.dof]))
            modal_run[count] = min(modal_run[count], time.perf_counter() - t0)
    modal_step = (modal_run[args.steps] - modal_run[0]) / args.steps
    row: dict[str, Any] = {
        "n": n,
        "direct": best["direct"],
        "floor": best["floor"],
        "modal": modal_step,
        "modes_s": t_modes,
        "factor_s": t_factor,
        "setup_s": best["setup"],
        "f_ours": w[:3] / (2.0 * math.pi),
    }
    if ops is not None:
        fastest = min(os_best, key=lambda s: os_best[s]["step"])
        row.update(os_system=fastest, os_step=os_best[fastest]["step"], agree=agree[fastest])
        print("     OpenSeesPy (best of the runs; first step = numbering, assembly, factor):")
        for s, b in os_best.items():
            print(
                f"       system('{s}'): {b['step'] * 1e3:.3f} ms/step, first step "
                f"{b['first']:.2f} s, model definition {b['build']:.2f} s, "
                f"max|u_OS - u_ours| / max|u_ours| at the loaded DOF = {agree[s]:.2e}"
            )
        if args.eigen_check:
            f_os, t_eig = opensees_frequencies(case, 3, ops)
            f_ours = row["f_ours"]
            df = float(np.max(np.abs(f_os / f_ours - 1.0)))
            row["df"] = df
            print(
                f"     lowest frequencies (Hz): modalink {np.array2string(f_ours, precision=6)}, "
                f"OpenSees eigen {np.array2string(f_os, precision=6)} ({t_eig:.1f} s): "
                f"max |df/f| = {df:.1e}"
            )
    print(
        f"     modalink: factor of K^ {t_factor:.2f} s (Newmark setup incl. factor "
        f"{best['setup']:.2f} s), u_x(top) at t = {args.steps * DT:g} s: {u_ours[-1]:.6e} m; "
        f"modal solve() fixed cost (mode check, projections) {modal_run[0]:.3f} s",
        flush=True,
    )
    return row


TABLE_HEAD = (
    f"{'DOFs':>7} {'direct':>8} {'floor':>8} {'dir/fl':>6} {'OpenSees':>9} {'OS system':>10} "
    f"{'ours/OS':>7} "
    f"{'agree':>8} {'modal':>8} {'modes s':>7} {'factor s':>8}"
)


def table_row(row: dict[str, Any]) -> str:
    os_part = (
        f"{row['os_step'] * 1e3:>9.3f} {row['os_system']:>10} "
        f"{row['direct'] / row['os_step']:>7.3f} {row['agree']:>8.1e}"
        if "os_step" in row
        else f"{'-':>9} {'-':>10} {'-':>7} {'-':>8}"
    )
    return (
        f"{row['n']:>7} {row['direct'] * 1e3:>8.3f} {row['floor'] * 1e3:>8.3f} "
        f"{row['direct'] / row['floor']:>6.2f} {os_part} {row['modal'] * 1e3:>8.3f} "
        f"{row['modes_s']:>7.2f} {row['factor_s']:>8.2f}"
    )


def ked(steps: int) -> None:
    scene = modalink.load_scene(ROOT / "examples" / "paper_linkage.toml")
    req = dataclasses.replace(scene.analysis.transient, revolutions=steps / 120.0)
    for path in ("direct", "modal"):
        res = simulate(scene, path, request=req)
        n = len(res.time) - 1
        parts = ", ".join(f"{k} {v / n * 1e3:.2f} ms" for k, v in res.timings.items())
        print(f"  {path:>6}: {res.seconds / n * 1e3:.2f} ms per step ({parts})")


def load_average() -> str:
    if not hasattr(os, "getloadavg"):
        return "load average unknown"
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} on {os.cpu_count()} cores"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[1e4, 1e5])
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=3, help="timing runs, best taken")
    parser.add_argument("--threads", type=int, default=None, help="BLAS threads (threadpoolctl)")
    parser.add_argument(
        "--opensees-system",
        nargs="+",
        default=["BandSPD", "SparseSYM"],
        help="OpenSees system(s) to time; the fastest is compared (default BandSPD SparseSYM)",
    )
    parser.add_argument("--no-opensees", dest="opensees", action="store_false")
    parser.add_argument("--no-eigen-check", dest="eigen_check", action="store_false")
    args = parser.parse_args()
    args.steps = max(2, args.steps)
    for line in common.machine_facts():
        print(line)
    ops = None
    if args.opensees and common.opensees_available():
        import openseespy.opensees as ops
    elif args.opensees:
        print("openseespy not installed: no OpenSees peer")
    print(
        f"fixed structure: {STOREYS}-storey steel moment-frame tower, {SIDE} x {SIDE} columns on "
        f"a {BAY:g} m grid, storeys {STOREY:g} m, members cut to ~DOFs (refine_to_dofs);\n"
        f"  lumped mass + {FLOOR_MASS / 1e3:g} t per floor node, Rayleigh C = {ALPHA:g} M + "
        f"{BETA:g} K, {LOAD / 1e3:g} kN x step load at a top corner, Newmark average "
        f"acceleration, dt = {DT:g} s, {args.steps} steps, best of {args.repeat}"
        + (f", {args.threads} BLAS thread(s)" if args.threads else "")
    )
    rows = []
    with blas_threads(args.threads):
        for size in args.sizes:
            rows.append(fixed_structure(size, args, ops))
        print(
            "\nsummary (ms per step; direct: Newmark, its one factorization excluded; floor: "
            "cached-factor solve + M x + C y;\n OpenSees: the fastest system, Linear "
            "-factorOnce, steps after the first; agree: max relative difference of the loaded "
            "DOF's history;\n modal: 20 modes, its fixed cost excluded; modes s: their subspace "
            "solve; factor s: SuperLU factor of K^)"
        )
        print(TABLE_HEAD)
        for row in rows:
            print(table_row(row))
        print(f"{load_average()} after the fixed-structure runs")
        print(
            "targets: direct within 1.5x the floor: "
            + ", ".join(
                f"{r['n']} {'met' if r['direct'] <= 1.5 * r['floor'] else 'NOT met'}" for r in rows
            )
            + (
                "; faster than OpenSeesPy: "
                + ", ".join(
                    f"{r['n']} {'met' if r['direct'] < r['os_step'] else 'NOT met'}" for r in rows
                )
                if ops is not None
                else ""
            )
        )
        print(f"\npaper linkage (KED), {args.steps} steps of 3 degrees:")
        ked(args.steps)
    print(load_average())


if __name__ == "__main__":
    main()
