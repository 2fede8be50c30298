"""``modalink compare``: the modal path against the direct path, error against run time.

A grid of runs (:class:`CompareGrid`) of the scene's transient -- the modal path with several
mode counts, with and without static correction, and the direct path with several time steps
and integrators -- is measured against a reference solution: the direct Newmark path
(average acceleration) at Δt/8, whose own convergence is checked by a second run at Δt/16.
For a fixed structure the modal superposition of every mode with exact (piecewise-exact)
integration at Δt is a second, independent reference, and its distance to the first is
recorded.

Errors of a run are evaluated at the run's own time points. When the run's step is an integer
multiple of the reference step (the default grid: Δt, Δt/2, 2Δt against Δt/8) the reference is
sampled exactly; otherwise it is interpolated linearly. Per output DOF: the maximum absolute
error, the RMS error and the maximum error relative to the peak of the reference; overall: the
maximum of the per-DOF maxima, the RMS over every DOF and time, and the largest per-DOF relative
error. Outputs mix metres and radians, so the overall absolute errors are only indicative; the
relative error is the one used to rank the methods (:meth:`Comparison.cheapest`).

A moving mechanism is integrated by the kineto-elastodynamic stepper, which supports the
implicit direct integrators (Newmark, HHT, generalized-alpha) and Newmark modal integration:
the explicit central difference and the 'exact' modal integration (fixed structures only) are
skipped, and each skipped entry is named with its reason in :attr:`Comparison.notes`. The modal
runs use the Newmark constants on both kinds of scene and are paired with the direct Newmark run
at the same Δt (:attr:`CompareRun.vs_direct_same_dt`). Every run on a mechanism repeats the
kinematics and the assembly at each step, so the default compares over a short span of the
motion, :attr:`CompareGrid.revolutions` = 0.25 crank revolution.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from modalink.analyses.transient import SimulationResult, simulate
from modalink.exceptions import InputError
from modalink.scene.types import Scene, TransientAnalysis
from modalink.solvers.threads import blas_threads
from modalink.vocabulary import (
    INTEGRATORS,
    MODAL_INTEGRATIONS,
    IntegratorName,
    ModalIntegration,
    PathName,
    json_float,
)

__all__ = [
    "CompareGrid",
    "CompareRun",
    "Comparison",
    "DofError",
    "ERROR_LEVELS",
    "Reference",
    "compare",
    "error_norms",
]

Count = int | Literal["all"]
Progress = Callable[[int, int], None]
DirectIntegrator = IntegratorName

#: Direct integrators of the moving-mechanism stepper (:mod:`modalink.solvers.time.varying`).
_MOVING_INTEGRATORS: tuple[DirectIntegrator, ...] = ("newmark", "hht", "generalized-alpha")

#: Relative error levels at which :meth:`Comparison.cheapest` is reported.
ERROR_LEVELS: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-4, 1e-6)


@dataclass(frozen=True)
class CompareGrid:
    """The runs of a comparison.

    Attributes
    ----------
    modal_counts
        Mode counts of the modal path (``"all"``: every finite mode).
    static_correction
        Static-correction settings tried for every mode count (one run only with every mode,
        where the correction is void).
    modal_integrations
        Modal integration rules; ``"exact"`` is used for fixed structures only.
    modal_dt_factors
        Time steps of the modal runs, as fractions of the scene's Δt.
    dt_factors
        Time steps of the direct runs, as fractions of the scene's Δt.
    integrators
        Direct integrators. A conditionally stable integrator above its limit is recorded as
        refused; a mechanism skips ``"central-difference"``, which its stepper does not support.
    duration
        Time span (s) compared; ``None``: the scene's for a fixed structure, ``revolutions``
        for a mechanism.
    revolutions
        Crank revolutions compared on a mechanism when ``duration`` is ``None``; ``None``:
        the scene's own duration or revolutions.
    reference_factor
        The reference step is Δt / ``reference_factor``; its check uses twice as many steps.
    blas_threads
        Threads of the BLAS during the runs (``None``: unchanged). One thread avoids
        oversubscription of the small dense eigen-solves and makes the timings comparable.
    """

    modal_counts: tuple[Count, ...] = (5, 10, 20, "all")
    static_correction: tuple[bool, ...] = (True, False)
    modal_integrations: tuple[ModalIntegration, ...] = MODAL_INTEGRATIONS
    modal_dt_factors: tuple[float, ...] = (1.0,)
    dt_factors: tuple[float, ...] = (1.0, 0.5, 2.0)
    integrators: tuple[DirectIntegrator, ...] = INTEGRATORS
    duration: float | None = None
    revolutions: float | None = 0.25
    reference_factor: int = 8
    blas_threads: int | None = 1

    def __post_init__(self) -> None:
        if self.reference_factor < 1:
            raise InputError(
                f"compare: grid.reference_factor must be >= 1, got {self.reference_factor!r}"
            )
        for f in (*self.dt_factors, *self.modal_dt_factors):
            if not (math.isfinite(f) and f > 0):
                raise InputError(f"compare: grid.dt_factors must be positive, got {f!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(f"compare: grid.duration must be positive, got {self.duration!r}")
        if self.revolutions is not None and not (
            math.isfinite(self.revolutions) and self.revolutions > 0
        ):
            raise InputError(
                f"compare: grid.revolutions must be positive, got {self.revolutions!r}"
            )


@dataclass(frozen=True)
class DofError:
    """Error norms of one output DOF against the reference."""

    max_abs: float
    rms: float
    max_rel: float

    def to_json(self) -> dict[str, float]:
        """``{"max_abs_error", "rms_error", "max_rel_error"}``."""
        return {"max_abs_error": self.max_abs, "rms_error": self.rms, "max_rel_error": self.max_rel}


@dataclass(frozen=True)
class CompareRun:
    """One run of the grid and its errors against the reference.

    Attributes
    ----------
    path
        ``"direct"`` or ``"modal"``.
    integrator
        Direct integrator (``"newmark"`` for the modal path, whose modal equations are
        integrated by ``integration``).
    dt, dt_factor
        Time step and its fraction of the scene's Δt.
    modes
        Modes actually used (``None`` for the direct path); ``requested_modes`` as asked.
    static_correction, integration
        Modal options (``None`` for the direct path).
    seconds
        Wall time of the run (kinematics, assembly, eigen-solves and integration).
    max_abs_error, rms_error, max_rel_error
        Overall errors against the reference (NaN when refused).
    per_dof
        ``"node.dof"`` -> :class:`DofError`.
    vs_direct_same_dt
        Modal runs: the largest difference, relative to the peak, to the direct Newmark run
        at the same Δt (round-off with every mode and Newmark integration).
    vs_exact
        Fixed structures: the largest relative error against the exact all-mode solution.
    refused
        Why the run could not be made (e.g. above the stability limit), else ``None``.
    """

    path: PathName
    integrator: str
    dt: float
    dt_factor: float
    seconds: float
    max_abs_error: float
    rms_error: float
    max_rel_error: float
    per_dof: Mapping[str, DofError] = field(default_factory=dict)
    modes: int | None = None
    requested_modes: Count | None = None
    static_correction: bool | None = None
    integration: str | None = None
    vs_direct_same_dt: float | None = None
    vs_exact: float | None = None
    refused: str | None = None

    @property
    def family(self) -> str:
        """Method family: ``direct-newmark``, ``modal-newmark+SC``, ``modal-exact``, ..."""
        if self.path == "direct":
            return f"direct-{self.integrator}"
        return f"modal-{self.integration}" + ("+SC" if self.static_correction else "")

    @property
    def label(self) -> str:
        """Short description of the run."""
        if self.path == "direct":
            return f"direct {self.integrator} dt×{self.dt_factor:g}"
        k = self.modes if self.modes is not None else self.requested_modes
        sc = " +SC" if self.static_correction else ""
        return f"modal {self.integration} k={k}{sc} dt×{self.dt_factor:g}"

    def to_json(self) -> dict[str, Any]:
        """One entry of ``runs`` (docs/cli.md §2.5)."""
        doc: dict[str, Any] = {"path": self.path}
        if self.path == "modal":
            doc.update(
                modes=self.modes,
                requested_modes=self.requested_modes,
                static_correction=self.static_correction,
                integration=self.integration,
            )
        else:
            doc["integrator"] = self.integrator
        doc.update(
            family=self.family,
            dt=self.dt,
            dt_factor=self.dt_factor,
            seconds=json_float(self.seconds),
            max_abs_error=json_float(self.max_abs_error),
            rms_error=json_float(self.rms_error),
            max_rel_error=json_float(self.max_rel_error),
            per_dof={k: v.to_json() for k, v in self.per_dof.items()},
        )
        if self.vs_direct_same_dt is not None:
            doc["vs_direct_same_dt"] = self.vs_direct_same_dt
        if self.vs_exact is not None:
            doc["vs_exact"] = self.vs_exact
        doc["refused"] = self.refused
        return doc


@dataclass(frozen=True)
class Reference:
    """The reference solution and its own error estimate.

    Attributes
    ----------
    dt
        Reference step Δt / ``factor``; ``check_dt`` the step of the convergence check.
    convergence_abs, convergence_rel
        Largest difference between the Δt/``factor`` and the Δt/(2 ``factor``) runs at the
        common times, absolute and relative to the peak (per DOF in ``convergence_per_dof``).
        For a second-order integrator the reference's own error is about 4/3 of it.
    seconds
        Wall time of the reference and of its check.
    exact_dt, exact_modes, exact_vs_reference
        Fixed structures: the exact all-mode modal solution (step, modes) and its largest
        relative difference to the reference; ``None`` for a mechanism.
    """

    dt: float
    factor: int
    check_dt: float
    convergence_abs: float
    convergence_rel: float
    convergence_per_dof: Mapping[str, DofError]
    seconds: float
    check_seconds: float
    peaks: Mapping[str, float]
    path: str = "direct"
    integrator: str = "newmark"
    exact_dt: float | None = None
    exact_modes: int | None = None
    exact_vs_reference: float | None = None
    exact_seconds: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The ``reference`` object (docs/cli.md §2.5)."""
        doc: dict[str, Any] = {
            "path": self.path,
            "integrator": self.integrator,
            "dt": self.dt,
            "dt_divisor": self.factor,
            "seconds": self.seconds,
            "convergence": {
                "check_dt": self.check_dt,
                "max_abs_difference": self.convergence_abs,
                "max_rel_difference": self.convergence_rel,
                "per_dof": {k: v.to_json() for k, v in self.convergence_per_dof.items()},
                "seconds": self.check_seconds,
            },
            "peaks": dict(self.peaks),
        }
        if self.exact_dt is not None:
            doc["exact"] = {
                "path": "modal",
                "integration": "exact",
                "modes": self.exact_modes,
                "dt": self.exact_dt,
                "max_rel_difference": self.exact_vs_reference,
                "seconds": self.exact_seconds,
            }
        return doc


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    scene_file, title
        The scene.
    mechanism
        True for a moving mechanism.
    duration
        Time span compared (s); ``revolutions`` the crank revolutions it spans (mechanism).
    base_dt
        The scene's Δt.
    outputs
        ``"node.dof"`` names of the compared outputs.
    reference
        The reference solution.
    runs
        The grid's runs, direct first.
    assumptions, damping, initial
        Model assumptions, damping and initial state, in words.
    notes
        Skipped grid entries and other remarks.
    seconds
        Wall time of the whole comparison.
    """

    scene_file: str
    title: str
    mechanism: bool
    duration: float
    revolutions: float | None
    base_dt: float
    outputs: tuple[str, ...]
    reference: Reference
    runs: tuple[CompareRun, ...]
    assumptions: str
    damping: str
    initial: str
    notes: tuple[str, ...]
    seconds: float

    def cheapest(self, error_level: float, measure: str = "max_rel_error") -> CompareRun | None:
        """The run of least wall time whose error is at most ``error_level``.

        Parameters
        ----------
        error_level
            Error bound.
        measure
            ``"max_rel_error"`` (default), ``"max_abs_error"`` or ``"rms_error"``.

        Returns
        -------
        CompareRun or None
            ``None`` when no run meets the level.
        """
        if measure not in ("max_rel_error", "max_abs_error", "rms_error"):
            raise ValueError(f"unknown error measure {measure!r}")
        ok = [
            r
            for r in self.runs
            if r.refused is None
            and math.isfinite(getattr(r, measure))
            and getattr(r, measure) <= error_level
        ]
        return min(ok, key=lambda r: r.seconds) if ok else None

    def span_text(self) -> str:
        """The compared time span, in words."""
        text = f"{self.duration:.6g} s"
        if self.revolutions is not None:
            text += (
                f" ({self.revolutions:g} crank revolution{'s' if self.revolutions != 1 else ''})"
            )
        return text

    def to_json(self) -> dict[str, Any]:
        """The ``modalink compare --json`` document (docs/cli.md §2.5)."""
        return {
            "scene": self.scene_file,
            "title": self.title,
            "mechanism": self.mechanism,
            "duration": self.duration,
            "revolutions": self.revolutions,
            "base_dt": self.base_dt,
            "outputs": list(self.outputs),
            "reference": self.reference.to_json(),
            "runs": [r.to_json() for r in self.runs],
            "cheapest": {
                f"{lvl:g}": (None if (c := self.cheapest(lvl)) is None else c.label)
                for lvl in ERROR_LEVELS
            },
            "assumptions": self.assumptions,
            "damping": self.damping,
            "initial": self.initial,
            "notes": list(self.notes),
            "seconds": self.seconds,
        }

    def to_text(self) -> str:
        """A short human summary: the reference, one line per run, the cheapest per level."""
        ref = self.reference
        lines = [
            f"modal vs direct over {self.span_text()}, scene dt = {self.base_dt:g} s, "
            f"{len(self.runs)} runs, {self.seconds:.1f} s",
            f"  model: {self.assumptions}; damping: {self.damping}; start: {self.initial}",
            f"  reference: direct newmark dt = {ref.dt:g} s; vs dt = {ref.check_dt:g} s: "
            f"max rel difference {ref.convergence_rel:.2e}",
        ]
        if ref.exact_vs_reference is not None:
            lines.append(
                f"  exact all-mode solution ({ref.exact_modes} modes) vs reference: "
                f"{ref.exact_vs_reference:.2e}"
            )
        lines.append(f"  {'run':<34} {'seconds':>8} {'max rel':>10} {'rms':>10}")
        for r in self.runs:
            if r.refused is not None:
                lines.append(f"  {r.label:<34} refused: {r.refused}")
            else:
                lines.append(
                    f"  {r.label:<34} {r.seconds:>8.3f} {r.max_rel_error:>10.2e} "
                    f"{r.rms_error:>10.2e}"
                )
        for lvl in ERROR_LEVELS:
            c = self.cheapest(lvl)
            lines.append(f"  error <= {lvl:g}: {'none' if c is None else c.label}")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


# ----------------------------------------------------------------------------- errors


def _sample(
    ref_t: NDArray[np.float64], ref_y: NDArray[np.float64], ref_dt: float, t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Reference values at times ``t``: exact samples on the reference grid, else linear."""
    idx = np.rint(t / ref_dt).astype(int)
    on_grid = np.allclose(idx * ref_dt, t, rtol=0.0, atol=1e-9 * ref_dt)
    if on_grid and idx.min() >= 0 and idx.max() < len(ref_t):
        return np.asarray(ref_y[idx], dtype=float)
    return np.asarray(np.interp(t, ref_t, ref_y), dtype=float)


def error_norms(
    result: SimulationResult, reference: SimulationResult
) -> tuple[DofError, dict[str, DofError]]:
    """Errors of ``result`` against ``reference`` at the times of ``result``.

    Parameters
    ----------
    result, reference
        Two simulations of the same outputs; times of ``result`` beyond the end of
        ``reference`` are ignored.

    Returns
    -------
    overall, per_dof
        Overall: the largest per-DOF maximum absolute error, the RMS over every DOF and time,
        the largest per-DOF relative error; per DOF: ``"node.dof"`` -> :class:`DofError`.
        The relative error is the maximum absolute error divided by the peak of the reference
        (DOFs whose reference stays zero are left out of the relative measure).
    """
    t = np.asarray(result.time, dtype=float)
    keep = t <= reference.time[-1] * (1.0 + 1e-12) + 1e-15
    t = t[keep]
    per: dict[str, DofError] = {}
    squares = 0.0
    count = 0
    for key, ref_y in reference.series.items():
        y = np.asarray(result.series[key], dtype=float)[keep]
        r = _sample(reference.time, ref_y, reference.dt, t)
        e = np.abs(y - r)
        peak = float(np.abs(ref_y).max())
        max_abs = float(e.max())
        rel = max_abs / peak if peak > 0 else math.nan
        per[key] = DofError(max_abs=max_abs, rms=float(np.sqrt(np.mean(e**2))), max_rel=rel)
        squares += float(np.sum(e**2))
        count += e.size
    rels = [v.max_rel for v in per.values() if math.isfinite(v.max_rel)]
    overall = DofError(
        max_abs=max(v.max_abs for v in per.values()),
        rms=math.sqrt(squares / max(count, 1)),
        max_rel=max(rels) if rels else math.nan,
    )
    return overall, per


# ----------------------------------------------------------------------------- runs


def _span(scene: Scene, base: TransientAnalysis, grid: CompareGrid) -> TransientAnalysis:
    if grid.duration is not None:
        return dataclasses.replace(base, duration=grid.duration, revolutions=None)
    if scene.mechanism is not None and grid.revolutions is not None:
        return dataclasses.replace(base, duration=None, revolutions=grid.revolutions)
    return base


def _timed(scene: Scene, path: PathName, req: TransientAnalysis) -> tuple[SimulationResult, float]:
    t0 = time.perf_counter()
    res = simulate(scene, path, request=req)
    return res, time.perf_counter() - t0


def compare(
    scene: Scene, *, grid: CompareGrid | None = None, progress: Progress | None = None
) -> Comparison:
    """Run the grid of modal and direct transients and measure them against the reference.

    Parameters
    ----------
    scene
        A scene with an ``[analysis.transient]`` table (its Δt, outputs, Newmark constants
        and damping are used).
    grid
        The runs (default :class:`CompareGrid`: on a mechanism 0.25 crank revolution).
    progress
        Called as ``progress(done, total)`` after each run.

    Returns
    -------
    Comparison

    Raises
    ------
    InputError
        No ``[analysis.transient]`` table, or the reference cannot be computed.
    """
    g = grid if grid is not None else CompareGrid()
    base = scene.analysis.transient
    if base is None:
        raise InputError(f"{scene.file}: compare needs an [analysis.transient] table")
    moving = scene.mechanism is not None
    span = _span(scene, base, g)
    start = time.perf_counter()
    notes: list[str] = []

    integrators: list[DirectIntegrator] = list(g.integrators)
    integrations: list[ModalIntegration] = list(g.modal_integrations)
    if moving:
        skipped = [i for i in integrators if i not in _MOVING_INTEGRATORS]
        if skipped:
            notes.append(
                "moving mechanism: skipped direct integrator "
                + ", ".join(skipped)
                + " (explicit and only conditionally stable, which the moving-mechanism stepper "
                "does not support; it runs " + ", ".join(_MOVING_INTEGRATORS) + ")"
            )
        integrators = [i for i in integrators if i in _MOVING_INTEGRATORS]
        if "exact" in integrations and g.modal_counts and g.modal_dt_factors:
            notes.append(
                "moving mechanism: skipped modal integration 'exact' (piecewise-exact "
                "integration needs constant matrices, i.e. a fixed structure; the modal runs "
                "use 'newmark')"
            )
        integrations = [i for i in integrations if i == "newmark"]
    direct_plan = [(i, f) for i in integrators for f in g.dt_factors]
    modal_plan: list[tuple[Count, bool, ModalIntegration, float]] = []
    for integ in integrations:
        for f in g.modal_dt_factors:
            for k in g.modal_counts:
                for sc in g.static_correction if k != "all" else (False,):
                    modal_plan.append((k, sc, integ, f))
    if any(k == "all" for k in g.modal_counts) and len(set(g.static_correction)) > 1:
        notes.append("every mode: the static correction is void, run once without it")
    total = 2 + (0 if moving else 1) + len(direct_plan) + len(modal_plan)
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    newmark = dataclasses.replace(span, integrator="newmark")
    with blas_threads(g.blas_threads):
        ref_req = dataclasses.replace(newmark, dt=base.dt / g.reference_factor)
        ref, ref_seconds = _timed(scene, "direct", ref_req)
        tick()
        chk_req = dataclasses.replace(newmark, dt=base.dt / (2 * g.reference_factor))
        chk, chk_seconds = _timed(scene, "direct", chk_req)
        tick()
        conv, conv_dof = error_norms(ref, chk)
        exact: SimulationResult | None = None
        exact_seconds: float | None = None
        if not moving:
            ex_req = dataclasses.replace(
                span,
                modal=dataclasses.replace(
                    span.modal, count="all", static_correction=False, integration="exact"
                ),
            )
            exact, exact_seconds = _timed(scene, "modal", ex_req)
            tick()
        reference = Reference(
            dt=ref.dt,
            factor=g.reference_factor,
            check_dt=chk.dt,
            convergence_abs=conv.max_abs,
            convergence_rel=conv.max_rel,
            convergence_per_dof=conv_dof,
            seconds=ref_seconds,
            check_seconds=chk_seconds,
            peaks={k: float(np.abs(v).max()) for k, v in ref.series.items()},
            exact_dt=None if exact is None else exact.dt,
            exact_modes=None if exact is None else exact.modes,
            exact_vs_reference=None if exact is None else error_norms(exact, ref)[0].max_rel,
            exact_seconds=exact_seconds,
        )

        runs: list[CompareRun] = []
        same_dt: dict[float, SimulationResult] = {}
        for integ_name, f in direct_plan:
            req = dataclasses.replace(span, integrator=integ_name, dt=base.dt * f)
            runs.append(_run(scene, "direct", req, f, ref, exact, None, same_dt))
            tick()
        for k, sc, integ, f in modal_plan:
            req = dataclasses.replace(
                newmark,
                dt=base.dt * f,
                modal=dataclasses.replace(
                    span.modal, count=k, static_correction=sc, integration=integ
                ),
            )
            runs.append(_run(scene, "modal", req, f, ref, exact, k, same_dt))
            tick()
    assumptions = ref.assumptions
    revolutions: float | None = None
    duration = float(ref.time[-1])
    if moving:
        assert scene.mechanism is not None
        revolutions = duration * abs(scene.mechanism.drive.omega) / (2.0 * math.pi)
        notes.append(
            f"compared over {duration:.6g} s ({revolutions:g} crank revolutions) of the motion, "
            "a shortened span to keep the grid affordable (each step of a mechanism repeats "
            "kinematics, assembly and factorization)"
        )
    return Comparison(
        scene_file=scene.file,
        title=scene.title,
        mechanism=moving,
        duration=duration,
        revolutions=revolutions,
        base_dt=base.dt,
        outputs=tuple(ref.series),
        reference=reference,
        runs=tuple(runs),
        assumptions=assumptions,
        damping=ref.damping,
        initial=ref.initial,
        notes=tuple(notes),
        seconds=time.perf_counter() - start,
    )


def _run(
    scene: Scene,
    path: PathName,
    req: TransientAnalysis,
    factor: float,
    ref: SimulationResult,
    exact: SimulationResult | None,
    requested: Count | None,
    same_dt: dict[float, SimulationResult],
) -> CompareRun:
    modal = path == "modal"
    try:
        res, seconds = _timed(scene, path, req)
    except InputError as exc:  # StabilityError is an InputError: the run is refused
        nan = math.nan
        return CompareRun(
            path=path,
            integrator=req.integrator,
            dt=req.dt,
            dt_factor=factor,
            seconds=nan,
            max_abs_error=nan,
            rms_error=nan,
            max_rel_error=nan,
            requested_modes=requested,
            static_correction=req.modal.static_correction if modal else None,
            integration=req.modal.integration if modal else None,
            refused=str(exc),
        )
    overall, per = error_norms(res, ref)
    vs_direct: float | None = None
    key = round(factor, 12)
    if not modal and req.integrator == "newmark":
        same_dt[key] = res
    elif modal and req.modal.integration == "newmark" and key in same_dt:
        vs_direct = error_norms(res, same_dt[key])[0].max_rel
    return CompareRun(
        path=path,
        integrator=req.integrator if not modal else "newmark",
        dt=res.dt,
        dt_factor=factor,
        seconds=seconds,
        max_abs_error=overall.max_abs,
        rms_error=overall.rms,
        max_rel_error=overall.max_rel,
        per_dof=per,
        modes=res.modes if modal else None,
        requested_modes=requested,
        static_correction=res.static_correction if modal else None,
        integration=res.modal_integration if modal else None,
        vs_direct_same_dt=vs_direct,
        vs_exact=None if exact is None else error_norms(res, exact)[0].max_rel,
    )
