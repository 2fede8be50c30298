"""Benchmark of the eigen backends on the paper's linkage refined to 1e3 - 1e5 DOFs.

Usage::

    python benchmarks/eigen.py [--sizes 1e3 1e4 1e5] [--modes 10 50] [--repeat 1]
                               [--shift -1] [--defaults] [--profile auto|always|never]
                               [--no-opensees] [--json out.json]

For every size the paper linkage (``examples/paper_linkage.toml``) is refined with
``subdivide`` (elements cut in proportion to their length) to about that many free DOFs,
assembled once, and every available backend (``subspace``, ``arpack``, ``slepc`` when
petsc4py/slepc4py import, ``dense`` up to ``--dense-limit`` DOFs) solves the SAME matrices
for each mode count. Reported per run: the solve seconds (``certificate.seconds``: backend
plus normalization), the certificate seconds (``certificate.certify_seconds``: residuals,
M-orthogonality, the Sturm factorization), iterations, the largest relative residual,
the Sturm check, the ratio to ARPACK and the largest relative frequency difference to the
reference backend (dense when it ran, else ARPACK).

All backends get the same explicit ``--shift`` (default ``-1`` (rad/s)^2, i.e. essentially
``sigma = 0``; ``--shift none`` uses each backend's default). ``--defaults`` adds a section
that runs ``solve_modes`` exactly as a user would, with ``shift=None`` (ARPACK capped at
``--defaults-maxiter`` restarts), and reports what happens.

With openseespy importable, the same model is built in OpenSeesPy (see
``benchmarks/common.py``) and ``ops.eigen`` is timed: ``exact`` is modalink's model
(off-diagonal rotary inertia through rigid dumbbell masses) and is compared mode by mode;
``diagonal`` keeps only the diagonal of the nodal rotary inertia (same DOFs and sparsity as
modalink, a slightly different model) as the speed reference. ``-fullGenLapack`` runs up to
``--dense-limit`` DOFs. Ratios "best modalink backend / OpenSeesPy" are printed.

When subspace is slower than 2x ARPACK at some size (``--profile auto``), or always with
``--profile always``, both are re-run under a profiler that attributes the wall time to the
factorization, the triangular solves, the sparse products, the M-orthonormalization, the
Rayleigh-Ritz eigenproblem, the convergence checks and the certificate (residuals, Sturm
factorization).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
import traceback
import warnings
from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402

import modalink  # noqa: E402
from modalink.solvers.eigen import arpack as arpack_mod  # noqa: E402
from modalink.solvers.eigen import certificate as certificate_mod  # noqa: E402
from modalink.solvers.eigen import interface as interface_mod  # noqa: E402
from modalink.solvers.eigen import subspace as subspace_mod  # noqa: E402

TARGET_SUBSPACE_OVER_ARPACK = 2.0


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------


@dataclass
class Run:
    """One backend on one problem."""

    backend: str
    count: int
    wall: float = math.nan
    solve: float = math.nan
    certify: float = math.nan
    iterations: int = 0
    max_residual: float = math.nan
    sturm_ok: bool = False
    passed: bool = False
    detail: str = ""
    error: str = ""
    freqs: list[float] = field(default_factory=list)
    diff_to_ref: float = math.nan
    rounding_floor: float = math.nan


@dataclass
class PeerRun:
    """One OpenSeesPy eigen call."""

    variant: str
    solver: str
    count: int
    seconds: float = math.nan
    build_seconds: float = math.nan
    diff_to_modalink: float = math.nan
    error: str = ""
    notes: list[str] = field(default_factory=list)
    freqs: list[float] = field(default_factory=list)


@dataclass
class Size:
    """One refinement level."""

    target: float
    dofs: int
    nnz_k: int
    nnz_m: int
    elements: int
    nodes: int
    h: float
    assembly_seconds: float
    runs: list[Run] = field(default_factory=list)
    peers: list[PeerRun] = field(default_factory=list)
    defaults: list[Run] = field(default_factory=list)
    profiles: dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------
# modalink runs
# --------------------------------------------------------------------------------------------


def _slepc_available() -> bool:
    try:
        from modalink.solvers.eigen import slepc
    except ImportError:
        return False
    return bool(slepc.available())


def run_backend(
    K: sp.csr_matrix,
    M: sp.csr_matrix,
    count: int,
    backend: str,
    *,
    shift: float | None,
    repeat: int,
    max_iterations: int | None = None,
) -> Run:
    """Solve with one backend, best of ``repeat`` (by wall time), never raising."""
    run = Run(backend=backend, count=count)
    best: Any = None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        try:
            modes = modalink.solve_modes(
                K, M, count, solver=backend, shift=shift, max_iterations=max_iterations
            )
        except Exception as exc:  # noqa: BLE001 - a benchmark reports every failure
            wall = time.perf_counter() - t0
            run.error = f"{type(exc).__name__}: {exc}"
            run.wall = wall
            partial = getattr(exc, "partial", None) or getattr(exc, "result", None)
            if partial is not None and hasattr(partial, "certificate"):
                cert = partial.certificate
                run.solve, run.certify = cert.seconds, cert.certify_seconds
                run.iterations = cert.iterations
                run.max_residual = cert.max_relative_residual
                run.sturm_ok = cert.sturm_ok
                run.freqs = [float(f) for f in partial.frequencies_hz]
            return run
        wall = time.perf_counter() - t0
        if best is None or wall < run.wall:
            best, run.wall = modes, wall
    cert = best.certificate
    run.solve = cert.seconds
    run.certify = cert.certify_seconds
    run.iterations = cert.iterations
    run.max_residual = cert.max_relative_residual
    run.sturm_ok = cert.sturm_ok
    run.passed = cert.passed
    run.detail = cert.backend
    run.freqs = [float(f) for f in best.frequencies_hz]
    run.rounding_floor = rounding_floor(K, best.eigenvalues, best.shapes)
    return run


def rounding_floor(K: sp.csr_matrix, eigenvalues: np.ndarray, shapes: np.ndarray) -> float:
    """Relative frequency change that rounding the entries of ``K`` can cause, at most.

    A componentwise relative perturbation ``|dK| <= eps |K|`` moves a simple eigenvalue by
    ``|phi^T dK phi| <= eps |phi|^T |K| |phi|`` (first order, ``phi`` M-normalized, so
    ``phi^T K phi = lambda``); the frequency moves by half of that relative. For a refined
    beam mesh ``|phi|^T |K| |phi| / lambda`` grows like ``(L / h)^4``: two correct solvers
    can disagree by this much, and it is the bound to judge frequency agreement against.
    """
    lam = np.asarray(eigenvalues, dtype=float)
    phi = np.abs(np.asarray(shapes, dtype=float))
    if lam.size == 0:
        return math.nan
    quad = np.einsum("ij,ij->j", phi, abs(K) @ phi)
    kappa = quad / np.maximum(np.abs(lam), np.finfo(float).tiny)
    return float(0.5 * np.finfo(float).eps * np.max(kappa))


def _max_rel_diff(a: list[float], b: list[float]) -> float:
    if not a or not b or len(a) != len(b):
        return math.nan
    x, y = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(x - y) / np.abs(y)))


# --------------------------------------------------------------------------------------------
# profiler: exclusive wall time per category, by wrapping functions in the solver modules
# --------------------------------------------------------------------------------------------


class _Clock:
    """Exclusive time per category with a stack (inner calls are not counted twice)."""

    def __init__(self) -> None:
        self.exclusive: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.columns: dict[str, int] = defaultdict(int)
        self._stack: list[list[Any]] = []

    @contextlib.contextmanager
    def section(self, name: str, columns: int = 0) -> Iterator[None]:
        frame = [name, time.perf_counter(), 0.0]
        self._stack.append(frame)
        try:
            yield
        finally:
            self._stack.pop()
            elapsed = time.perf_counter() - frame[1]
            self.exclusive[name] += elapsed - frame[2]
            self.calls[name] += 1
            self.columns[name] += columns
            if self._stack:
                self._stack[-1][2] += elapsed

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapped(*args: Any, **kwargs: Any) -> Any:
            with self.section(name):
                return fn(*args, **kwargs)

        return wrapped


def _columns(x: Any) -> int:
    shape = getattr(x, "shape", ())
    return int(shape[1]) if len(shape) == 2 else 1


class _TimedLU:
    """Proxy of a SuperLU object whose ``solve`` is timed."""

    def __init__(self, lu: Any, clock: _Clock) -> None:
        self._lu, self._clock = lu, clock

    def solve(self, b: Any, *args: Any) -> Any:
        with self._clock.section("triangular solves (lu.solve)", _columns(b)):
            return self._lu.solve(b, *args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._lu, name)


def _timed_csr_class(clock: _Clock) -> type:
    class TimedCSR(sp.csr_matrix):  # type: ignore[misc]
        def __matmul__(self, other: Any) -> Any:
            if isinstance(other, np.ndarray):
                with clock.section("sparse K@X, M@X products", _columns(other)):
                    return sp.csr_matrix.__matmul__(self, other)
            return sp.csr_matrix.__matmul__(self, other)

    return TimedCSR


@contextlib.contextmanager
def _patched(obj: Any, name: str, value: Any) -> Iterator[None]:
    old = getattr(obj, name)
    setattr(obj, name, value)
    try:
        yield
    finally:
        setattr(obj, name, old)


def profile_backend(
    K: sp.csr_matrix, M: sp.csr_matrix, count: int, backend: str, shift: float | None
) -> dict[str, Any]:
    """Run one backend with timed wrappers around its building blocks.

    Returns
    -------
    dict
        ``{"total", "solve", "certify", "iterations", "parts": {name: (seconds, calls,
        columns)}}``; the parts are exclusive times, ``other`` is the rest of the solve
        (dense BLAS of the projection ``Z^T (K Z)``, ``Z Q``, bookkeeping).
    """
    clock = _Clock()
    module = subspace_mod if backend == "subspace" else arpack_mod
    timed_csr = _timed_csr_class(clock)

    as_csr_orig = interface_mod._as_csr

    def as_csr_timed(A: Any, name: str) -> Any:
        return timed_csr(as_csr_orig(A, name))

    factorize_orig = module.factorize

    def factorize_timed(*args: Any, **kwargs: Any) -> Any:
        with clock.section("factorization (splu of K - sigma M)"):
            lu = factorize_orig(*args, **kwargs)
        return _TimedLU(lu, clock)

    inertia_orig = certificate_mod.inertia_below

    def inertia_timed(*args: Any, **kwargs: Any) -> Any:
        with clock.section("certificate: Sturm count (splu LDL^T)"):
            return inertia_orig(*args, **kwargs)

    patches = [
        (interface_mod, "_as_csr", as_csr_timed),
        (module, "factorize", factorize_timed),
        (certificate_mod, "inertia_below", inertia_timed),
        (
            certificate_mod,
            "relative_residuals",
            clock.wrap("certificate: residuals", certificate_mod.relative_residuals),
        ),
        (interface_mod, "normalize", clock.wrap("normalize (interface)", interface_mod.normalize)),
        (
            interface_mod,
            "_check_symmetric",
            clock.wrap("input checks", interface_mod._check_symmetric),
        ),
        (interface_mod, "problem_info", clock.wrap("input checks", interface_mod.problem_info)),
    ]
    if backend == "subspace":
        patches += [
            (
                subspace_mod,
                "m_orthonormalize",
                clock.wrap("M-orthonormalization", subspace_mod.m_orthonormalize),
            ),
            (
                subspace_mod,
                "residuals_from_products",
                clock.wrap("convergence check (residuals)", subspace_mod.residuals_from_products),
            ),
            (
                subspace_mod,
                "_start_vectors",
                clock.wrap("start vectors", subspace_mod._start_vectors),
            ),
            (
                subspace_mod,
                "_rayleigh_ritz",
                clock.wrap("Rayleigh-Ritz (projected pair)", subspace_mod._rayleigh_ritz),
            ),
        ]
    else:
        patches += [
            (arpack_mod.spla, "eigsh", clock.wrap("ARPACK eigsh (Lanczos)", arpack_mod.spla.eigsh))
        ]
    with contextlib.ExitStack() as stack:
        for obj, name, value in patches:
            stack.enter_context(_patched(obj, name, value))
        t0 = time.perf_counter()
        with clock.section("other"):
            with warnings.catch_warnings():  # a failed certificate is reported, not raised
                warnings.simplefilter("ignore", RuntimeWarning)
                modes = modalink.solve_modes(
                    K, M, count, solver=backend, shift=shift, on_failure="warn"
                )
        total = time.perf_counter() - t0
    cert = modes.certificate
    parts = {
        name: (clock.exclusive[name], clock.calls[name], clock.columns[name])
        for name in sorted(clock.exclusive, key=lambda n: -clock.exclusive[n])
    }
    return {
        "backend": backend,
        "count": count,
        "total": total,
        "solve": cert.seconds,
        "certify": cert.certify_seconds,
        "iterations": cert.iterations,
        "parts": parts,
    }


# --------------------------------------------------------------------------------------------
# OpenSees runs
# --------------------------------------------------------------------------------------------


def run_opensees(
    config: Any,
    mats: Any,
    counts: list[int],
    reference: dict[int, list[float]],
    *,
    dense_limit: int,
) -> list[PeerRun]:
    """Build the exact and diagonal OpenSees models and time ``ops.eigen`` on them."""
    import openseespy.opensees as ops

    out: list[PeerRun] = []
    for variant in ("exact", "diagonal"):
        try:
            model = common.build_opensees_model(config, mats, rotary=variant, ops=ops)  # type: ignore[arg-type]
        except Exception as exc:  # noqa: BLE001
            out.append(PeerRun(variant, "-", 0, error=f"{type(exc).__name__}: {exc}"))
            continue
        solvers = ["-genBandArpack"]
        if mats.n <= dense_limit:
            solvers.append("-fullGenLapack")
        for solver in solvers:
            for count in counts:
                peer = PeerRun(variant, solver, count, build_seconds=model.build_seconds)
                peer.notes = list(model.notes)
                try:
                    lam, seconds = common.opensees_eigen(count, solver, ops=ops)
                    peer.seconds = seconds
                    peer.freqs = [float(f) for f in np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)]
                    peer.diff_to_modalink = _max_rel_diff(peer.freqs, reference.get(count, []))
                except Exception as exc:  # noqa: BLE001
                    peer.error = f"{type(exc).__name__}: {exc}"
                out.append(peer)
    ops.wipe()
    return out


# --------------------------------------------------------------------------------------------
# printing
# --------------------------------------------------------------------------------------------


def _fmt(x: float, spec: str = ".3f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def print_size(size: Size, counts: list[int], shift_text: str) -> None:
    """Print the tables of one refinement level."""
    print()
    print(
        f"=== ~{size.target:g} DOFs: n = {size.dofs} free DOFs, nnz(K) = {size.nnz_k}, "
        f"nnz(M) = {size.nnz_m}, {size.elements} elements, {size.nodes} nodes, "
        f"h = {size.h:.4g} m, assembly {size.assembly_seconds:.2f} s; shift = {shift_text}"
    )
    for count in counts:
        runs = [r for r in size.runs if r.count == count]
        arp = next((r for r in runs if r.backend == "arpack" and not r.error), None)
        print(f"\n  {count} modes")
        head = (
            f"  {'backend':<10} {'solve s':>9} {'certify s':>9} {'total s':>9} {'iters':>6} "
            f"{'solve/ARP':>9} {'total/ARP':>9} {'max resid':>9} {'Sturm':>5} "
            f"{'max|df/f| vs ref':>16} {'round floor':>11}"
        )
        print(head)
        print("  " + "-" * (len(head) - 2))
        for r in runs:
            if r.error and math.isnan(r.solve):
                print(f"  {r.backend:<10} FAILED after {r.wall:.2f} s: {r.error[:150]}")
                continue
            ratio_s = r.solve / arp.solve if arp else math.nan
            ratio_t = (r.solve + r.certify) / (arp.solve + arp.certify) if arp else math.nan
            print(
                f"  {r.backend:<10} {_fmt(r.solve):>9} {_fmt(r.certify):>9} "
                f"{_fmt(r.solve + r.certify):>9} {r.iterations:>6} {_fmt(ratio_s, '.2f'):>9} "
                f"{_fmt(ratio_t, '.2f'):>9} {_fmt(r.max_residual, '.1e'):>9} "
                f"{('ok' if r.sturm_ok else 'NO'):>5} {_fmt(r.diff_to_ref, '.1e'):>16} "
                f"{_fmt(r.rounding_floor, '.1e'):>11}"
                + ("" if r.passed else "  certificate FAILED")
                + (f"  [{r.error[:80]}]" if r.error else "")
            )
        peers = [p for p in size.peers if p.count == count]
        if peers:
            good = [r for r in runs if not r.error and r.passed]
            best = min(good, key=lambda r: r.solve) if good else None
            best_t = min(good, key=lambda r: r.solve + r.certify) if good else None
            print(
                f"  {'OpenSeesPy':<26} {'eigen s':>9} {'max|df/f| vs modalink':>22} "
                f"{'best solve/OS':>14} {'best total/OS':>14}"
            )
            for p in peers:
                name = f"{p.solver} ({p.variant})"
                if p.error:
                    print(f"  {name:<26} FAILED: {p.error[:150]}")
                    continue
                rs = best.solve / p.seconds if best else math.nan
                rt = (best_t.solve + best_t.certify) / p.seconds if best_t else math.nan
                print(
                    f"  {name:<26} {_fmt(p.seconds):>9} {_fmt(p.diff_to_modalink, '.1e'):>22} "
                    f"{_fmt(rs, '.2f'):>14} {_fmt(rt, '.2f'):>14}"
                )
            if best:
                print(
                    f"  best modalink backend by solve time: {best.backend}; by solve+certify: "
                    f"{best_t.backend if best_t else '-'}; OpenSees times include its own "
                    "numbering, constraint handling and assembly (modalink's assembly above is "
                    "not in its solve times)"
                )
    if size.defaults:
        print("\n  solve_modes defaults (shift=None), 10 modes:")
        for r in size.defaults:
            status = "ok" if r.passed else ("FAILED" if not r.error else "ERROR")
            freq = f"f1 = {r.freqs[0]:.9g} Hz" if r.freqs else ""
            print(
                f"  {r.backend:<10} {status:<6} wall {r.wall:8.2f} s, iterations {r.iterations}, "
                f"{freq} {r.error[:200]}"
            )
    for key, prof in size.profiles.items():
        print(
            f"\n  profile {key}: total {prof['total']:.3f} s (solve {prof['solve']:.3f} s, "
            f"certify {prof['certify']:.3f} s), iterations {prof['iterations']}"
        )
        for name, (sec, calls, cols) in prof["parts"].items():
            share = 100.0 * sec / prof["total"] if prof["total"] > 0 else math.nan
            extra = f", {cols} columns" if cols else ""
            print(f"    {name:<42} {sec:8.3f} s {share:5.1f} %  ({calls} calls{extra})")


def _peer(size: Size, count: int, variant: str) -> PeerRun | None:
    return next(
        (
            p
            for p in size.peers
            if p.count == count
            and p.variant == variant
            and p.solver == "-genBandArpack"
            and not p.error
        ),
        None,
    )


def print_summary(sizes: list[Size], counts: list[int], peers_wanted: bool) -> None:
    """Targets: subspace within 2x ARPACK at the largest size; best backend vs OpenSees."""
    print("\n=== summary (solve seconds = certificate.seconds; OS = OpenSeesPy -genBandArpack)")
    head = (
        f"  {'DOFs':>7} {'modes':>5} "
        + " ".join(f"{b + ' s':>11}" for b in _BACKENDS)
        + f" {'sub/ARP':>7} {'best':>8} {'OS diag s':>9} {'best/OS':>7} {'+asm/OS':>7} "
        f"{'OS exact s':>10} {'OS |df/f|':>9} {'ml spread':>9} {'floor':>7}"
    )
    print(head)
    print("  " + "-" * (len(head) - 2))
    for size in sizes:
        for count in counts:
            runs = {r.backend: r for r in size.runs if r.count == count}
            cells = []
            for b in _BACKENDS:
                r = runs.get(b)
                if r is None:
                    cell = "-"
                elif r.error and math.isnan(r.solve):
                    cell = "fail"
                else:
                    cell = _fmt(r.solve)
                cells.append(f"{cell:>11}")
            sub, arp = runs.get("subspace"), runs.get("arpack")
            both = sub is not None and arp is not None and _timed(sub) and _timed(arp)
            ratio = sub.solve / arp.solve if both and sub and arp else math.nan
            ex, dg = _peer(size, count, "exact"), _peer(size, count, "diagonal")
            good = [r for r in runs.values() if not r.error and r.passed]
            best = min(good, key=lambda r: r.solve) if good else None
            spread = max(
                (r.diff_to_ref for r in good if not math.isnan(r.diff_to_ref)), default=math.nan
            )
            floor = max((r.rounding_floor for r in good), default=math.nan)
            b_s = best.solve if best else math.nan
            os_s = dg.seconds if dg else math.nan
            print(
                f"  {size.dofs:>7} {count:>5} " + " ".join(cells) + f" {_fmt(ratio, '.2f'):>7} "
                f"{best.backend if best else '-':>8} {_fmt(os_s):>9} {_fmt(b_s / os_s, '.2f'):>7} "
                f"{_fmt((b_s + size.assembly_seconds) / os_s, '.2f'):>7} "
                f"{_fmt(ex.seconds if ex else math.nan):>10} "
                f"{_fmt(ex.diff_to_modalink if ex else math.nan, '.1e'):>9} "
                f"{_fmt(spread, '.1e'):>9} {_fmt(floor, '.0e'):>7}"
            )
    print(
        "  best/OS: best modalink solve / OpenSees eigen (diagonal-rotary model, same DOFs and "
        "sparsity); +asm/OS: with modalink's assembly added (OpenSees' eigen assembles too);\n"
        "  OS |df/f|: exact OpenSees model vs modalink; ml spread: largest difference between "
        "modalink's backends; floor: worst-case rounding bound (see rounding_floor)"
    )
    if not sizes:
        return
    largest = max(sizes, key=lambda s: s.dofs)
    for count in counts:
        runs = {r.backend: r for r in largest.runs if r.count == count}
        sub, arp = runs.get("subspace"), runs.get("arpack")
        if sub and arp and _timed(sub) and _timed(arp):
            ratio = sub.solve / arp.solve
            verdict = "MET" if ratio <= TARGET_SUBSPACE_OVER_ARPACK else "MISSED"
            print(
                f"  target subspace <= {TARGET_SUBSPACE_OVER_ARPACK:g}x ARPACK at {largest.dofs} "
                f"DOFs, {count} modes: {ratio:.2f}x -> {verdict}" + _uncertified(sub, arp)
            )
    if not peers_wanted:
        return
    for size in sizes:
        for count in counts:
            runs = {r.backend: r for r in size.runs if r.count == count}
            dg = _peer(size, count, "diagonal")
            good = [r for r in runs.values() if not r.error and r.passed]
            good = good or [r for r in runs.values() if _timed(r) and r.backend != "dense"]
            if dg and good:
                best = min(good, key=lambda r: r.solve)
                verdict = "MET" if best.solve < dg.seconds else "MISSED"
                print(
                    f"  target best backend faster than OpenSeesPy at {size.dofs} DOFs, {count} "
                    f"modes: {best.backend} {best.solve:.3f} s (solve; +certify "
                    f"{best.solve + best.certify:.3f} s) vs OpenSeesPy {dg.seconds:.3f} s -> "
                    f"{verdict}" + _uncertified(best)
                )


_BACKENDS: list[str] = []


def _timed(run: Run) -> bool:
    """The run finished its solve (certified, or its certificate failed with a result)."""
    return not math.isnan(run.solve)


def _uncertified(*runs: Run) -> str:
    """A remark when a timed run's certificate failed (e.g. the rounding check at 1e5)."""
    failed = [r.backend for r in runs if not r.passed]
    if not failed:
        return ""
    return f" (timing only: the certificate of {', '.join(failed)} failed, see the table above)"


# --------------------------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------------------------


def _parse_shift(text: str) -> float | None:
    return None if text.lower() == "none" else float(text)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[1e3, 1e4, 1e5])
    parser.add_argument("--modes", type=int, nargs="+", default=[10, 50])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument(
        "--shift", type=_parse_shift, default=-1.0,
        help="shift for every backend ((rad/s)^2), or 'none' for each backend's default",
    )  # fmt: skip
    parser.add_argument("--backends", nargs="+", default=["subspace", "arpack", "slepc", "dense"])
    parser.add_argument("--dense-limit", type=int, default=2000, help="largest n for dense")
    parser.add_argument(
        "--opensees-dense-limit", type=int, default=200,
        help="largest n for OpenSees' -fullGenLapack (very slow: ~30 s at 1e3 DOFs)",
    )  # fmt: skip
    parser.add_argument("--defaults", action="store_true", help="also run with shift=None")
    parser.add_argument(
        "--defaults-maxiter", type=int, default=100,
        help="max_iterations of ARPACK and SLEPc in the --defaults section",
    )  # fmt: skip
    parser.add_argument("--profile", choices=["auto", "always", "never"], default="auto")
    parser.add_argument("--no-opensees", action="store_true")
    parser.add_argument("--json", type=Path, default=None, help="write all results as JSON")
    parser.add_argument(
        "--threads", type=int, default=None,
        help="limit the BLAS threads (threadpoolctl); default: leave them as they are",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.threads is not None:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            print("--threads needs threadpoolctl (pip install threadpoolctl)")
            return 2
        with threadpool_limits(limits=args.threads):
            return _run(args)
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    """The benchmark proper (``main`` after the argument parsing)."""

    print("modalink eigen benchmark: paper linkage (examples/paper_linkage.toml) refined")
    for line in common.machine_facts():
        print(f"  {line}")
    backends = [b for b in args.backends if b != "slepc" or _slepc_available()]
    if "slepc" in args.backends and "slepc" not in backends:
        print("  slepc: petsc4py/slepc4py not importable, skipped")
    _BACKENDS[:] = backends
    peers_wanted = not args.no_opensees and common.opensees_available()
    if not args.no_opensees and not peers_wanted:
        print("  openseespy not importable: no OpenSees reference (pip install openseespy)")
    shift_text = "each backend's default" if args.shift is None else f"{args.shift:g} (rad/s)^2"

    base = common.paper_scene()
    sizes: list[Size] = []
    for target in args.sizes:
        scene, h = common.refine_to_dofs(base, target)
        t0 = time.perf_counter()
        config = scene.at()
        mats = config.matrices()
        t_asm = time.perf_counter() - t0
        K, M = mats.K, mats.M
        size = Size(
            target=target, dofs=int(mats.n), nnz_k=int(K.nnz), nnz_m=int(M.nnz),
            elements=int(config.mesh.n_elements), nodes=int(config.mesh.n_nodes), h=h,
            assembly_seconds=t_asm,
        )  # fmt: skip
        print(f"\n... n = {size.dofs}: solving", flush=True)
        for count in args.modes:
            runs: list[Run] = []
            for backend in backends:
                if backend == "dense" and size.dofs > args.dense_limit:
                    continue
                run = run_backend(K, M, count, backend, shift=args.shift, repeat=args.repeat)
                print(
                    f"    {count:>3} modes {backend:<9} solve {_fmt(run.solve)} s certify "
                    f"{_fmt(run.certify)} s {run.error[:120]}",
                    flush=True,
                )
                runs.append(run)
            ref = next((r for r in runs if r.backend == "dense" and r.passed), None) or next(
                (r for r in runs if r.backend == "arpack" and r.passed), None
            )
            for r in runs:
                if ref is not None:
                    r.diff_to_ref = _max_rel_diff(r.freqs, ref.freqs)
            size.runs += runs
        if peers_wanted:
            reference: dict[int, list[float]] = {}
            for count in args.modes:
                runs = [r for r in size.runs if r.count == count and r.passed]
                pick = (
                    next((r for r in runs if r.backend == "dense"), None)
                    or next((r for r in runs if r.backend == "arpack"), None)
                    or (runs[0] if runs else None)
                )
                reference[count] = pick.freqs if pick else []
            print("    OpenSeesPy ...", flush=True)
            try:
                size.peers = run_opensees(
                    config, mats, list(args.modes), reference, dense_limit=args.opensees_dense_limit
                )
            except Exception:  # noqa: BLE001
                traceback.print_exc()
        if args.defaults:
            for backend in backends:
                if backend == "dense" and size.dofs > args.dense_limit:
                    continue
                cap = args.defaults_maxiter if backend in ("arpack", "slepc") else None
                print(f"    defaults: {backend} (shift=None, max_iterations={cap})", flush=True)
                run = run_backend(K, M, 10, backend, shift=None, repeat=1, max_iterations=cap)
                if cap is not None and run.error.startswith("ConvergenceError"):
                    run.error += f" (capped at max_iterations={cap} by the benchmark)"
                size.defaults.append(run)
        want_profile = args.profile == "always"
        if args.profile == "auto":
            for count in args.modes:
                rs = {r.backend: r for r in size.runs if r.count == count}
                sub, arp = rs.get("subspace"), rs.get("arpack")
                if sub and arp and not sub.error and not arp.error:
                    want_profile |= sub.solve > TARGET_SUBSPACE_OVER_ARPACK * arp.solve
        if want_profile:
            for count in args.modes:
                for backend in ("subspace", "arpack"):
                    if backend in backends:
                        print(f"    profiling {backend}, {count} modes", flush=True)
                        try:
                            size.profiles[f"{backend}, {count} modes"] = profile_backend(
                                K, M, count, backend, args.shift
                            )
                        except Exception:  # noqa: BLE001
                            traceback.print_exc()
        print_size(size, list(args.modes), shift_text)
        sizes.append(size)
        del K, M, mats, config
    print_summary(sizes, list(args.modes), peers_wanted)
    if args.json is not None:
        args.json.write_text(json.dumps([asdict(s) for s in sizes], indent=1, default=str))
        print(f"\nresults written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
