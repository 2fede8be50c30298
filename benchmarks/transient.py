"""Transient benchmark: seconds per time step against the floor, and the KED step split.

1. A fixed structure (a clamped 3-D lattice frame of about ``--sizes`` DOFs): seconds per
   direct Newmark step (average acceleration) against the *floor* measured in the same run —
   one solve with the cached factor of K̂ plus the matrix-vector products of the effective
   load — and the modal path's seconds per step (20 modes, Newmark in modal coordinates).
   (OpenSeesPy's ``transient`` on the same model is not measured yet.)
2. The paper linkage (KED): seconds per step split into kinematics, assembly (matrices and
   load), factorization and solve.

    python benchmarks/transient.py [--sizes 1e4 1e5] [--steps 50]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

import modalink
from modalink.analyses.transient import simulate
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time import LinearSystem, ModalSuperposition, Newmark

ROOT = Path(__file__).resolve().parents[1]

HEADER = """
format = "modalink-scene/1"
[model]
mass = "lumped"
[materials.steel]
E = 2.0e11
nu = 0.3
rho = 7850.0
[sections.bar]
shape = "rectangle"
width = 0.01
height = 0.02
"""


def lattice(target: int) -> str:
    """A 3-D lattice frame of 0.3 m members (one element each), clamped at its base layer,
    loaded at its top corner: about ``target`` free DOFs (6 per node)."""
    side = max(2, round((target / 6) ** (1 / 3)))
    nx = ny = side
    nz = max(2, round(target / 6 / side**2))
    idx = {}
    lines = [HEADER, "[nodes]"]
    for k in range(nz + 1):
        for j in range(ny):
            for i in range(nx):
                idx[i, j, k] = len(idx) + 1
                lines.append(f"{idx[i, j, k]} = [{0.3 * i!r}, {0.3 * j!r}, {0.3 * k!r}]")
    eid = 0
    for (i, j, k), n in idx.items():
        for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
            m = idx.get((i + di, j + dj, k + dk))
            if m is None:
                continue
            eid += 1
            vec = "\nvecxz = [1.0, 0.0, 0.0]" if dk else ""
            lines.append(
                f'[[elements]]\nid = {eid}\nnodes = [{n}, {m}]\nsection = "bar"\n'
                f'material = "steel"{vec}'
            )
    for j in range(ny):
        for i in range(nx):
            lines.append(f'[[supports]]\nnode = {idx[i, j, 0]}\nfixed = "all"')
    top = idx[nx - 1, ny - 1, nz]
    lines.append(f'[[loads]]\nnode = {top}\nforce = [0.0, 0.0, -100.0]\ntime = "step"')
    return "\n".join(lines) + "\n"


def fixed_structure(target: int, steps: int) -> None:
    scene = modalink.parse_scene(lattice(target))
    config = scene.at()
    mats = config.matrices()
    K, M = mats.K, mats.M
    C = (0.5 * M + 1e-5 * K).tocsr()
    r = config.load_vector(mats, 0.0)
    dt = 1e-4
    nm = Newmark()
    system = LinearSystem(K=K, M=M, C=C, load=lambda t: r)
    t0 = time.perf_counter()
    nm.solve(system, None, None, dt, steps, outputs=np.array([0]))
    direct = (time.perf_counter() - t0) / steps
    # the floor: one cached-factor solve plus the effective-load products per step
    c = nm.constants(dt)
    t0 = time.perf_counter()
    lu = spla.splu((K + c.a0 * M + c.a1 * C).tocsc(), permc_spec="MMD_AT_PLUS_A")
    t_factor = time.perf_counter() - t0
    direct = max(direct - t_factor / steps, 0.0)  # per step, the one factorization excluded
    u = np.zeros(mats.n)
    t0 = time.perf_counter()
    for _ in range(steps):
        rhs = r + M @ (c.a0 * u + c.a2 * u + c.a3 * u) + C @ (c.a1 * u + c.a4 * u + c.a5 * u)
        u = lu.solve(rhs)
    floor = (time.perf_counter() - t0) / steps
    t0 = time.perf_counter()
    modes = solve_modes(K, M, 20, solver="subspace")
    t_modes = time.perf_counter() - t0
    w = np.sqrt(np.asarray(modes.eigenvalues))
    modal = ModalSuperposition(modes.shapes, w, 0.02, newmark=Newmark())
    t0 = time.perf_counter()
    modal.solve(LinearSystem(K=K, M=M, load=lambda t: r), None, None, dt, steps,
                outputs=np.array([0]))  # fmt: skip
    modal_step = (time.perf_counter() - t0) / steps
    print(
        f"{mats.n:>8} {direct * 1e3:>12.3f} {floor * 1e3:>11.3f} {direct / floor:>8.2f} "
        f"{modal_step * 1e3:>14.3f} {t_modes:>12.2f} {t_factor:>10.2f}"
    )


def ked(steps: int) -> None:
    scene = modalink.load_scene(ROOT / "examples" / "paper_linkage.toml")
    req = dataclasses.replace(scene.analysis.transient, revolutions=steps / 120.0)
    for path in ("direct", "modal"):
        res = simulate(scene, path, request=req)
        n = len(res.time) - 1
        parts = ", ".join(f"{k} {v / n * 1e3:.2f} ms" for k, v in res.timings.items())
        print(f"  {path:>6}: {res.seconds / n * 1e3:.2f} ms per step ({parts})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[1e4, 1e5])
    parser.add_argument("--steps", type=int, default=50)
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}")
    print("fixed 3-D lattice frame, average-acceleration Newmark, lumped mass, Rayleigh damping")
    print(f"{'DOFs':>8} {'direct ms/st':>12} {'floor ms/st':>11} {'ratio':>8} "
          f"{'modal ms/step':>14} {'modes s':>12} {'factor s':>10}")  # fmt: skip
    for size in args.sizes:
        fixed_structure(int(size), args.steps)
    print(f"paper linkage (KED), {args.steps} steps of 3 degrees:")
    ked(args.steps)


if __name__ == "__main__":
    main()
