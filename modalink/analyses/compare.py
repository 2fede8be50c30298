"""``modalink compare``: every path against a certified reference, error against run time.

A grid of runs (:class:`CompareGrid`) of the scene's transient over its whole span -- the direct
path with several integrators and time steps, the modal path with several mode counts, with and
without static correction, and on a mechanism the reduced path with several bases -- is measured
against a reference whose own error is estimated (docs/theory.md §8.1).

The reference is the Richardson extrapolation of two direct Newmark (average acceleration) runs
at Δt/d and Δt/2d: the trapezoidal rule is second order and its global error has an expansion in
even powers of the step, so U* = U_{h/2} + (U_{h/2} − U_h)/3 is fourth-order accurate. Its error
is estimated from the extrapolation one level coarser (runs at Δt/(d/2) and Δt/d): the two differ
by about 15 times the finer one's error, so the estimate is their largest difference over 15,
relative to the peak (:attr:`Reference.error_estimate`). The divisor d starts at 2 (runs at Δt,
Δt/2, Δt/4) and doubles until the estimate is at most :attr:`CompareGrid.certify` or d reaches
:attr:`CompareGrid.max_reference_divisor`. The observed order of the direct runs is checked
against 2; when it is off (the step does not resolve the response), the estimate falls back to
the conservative difference between the extrapolated and the finer run (the finer run's own
error), and a note says so. Every Newmark run the reference made is also a run of the grid.

Errors of a run are evaluated at the time points the run shares with the reference (the coarser
grid of the two when the steps divide each other, else the reference interpolated linearly at the
run's times, which a note names). Per output DOF: the maximum absolute error, the RMS error and
the maximum error relative to the peak of the reference; overall: the maximum of the per-DOF
maxima, the RMS over every DOF and time, and the largest per-DOF relative error, the measure that
ranks the methods. Two causes are separated: the **time-step error** (the direct Newmark run at
the same Δt against the reference) and, for the modal and reduced runs, the **reduction error**
(against that direct run: what the reduction adds at the same discrete time grid).

An error level is certified when it exceeds the reference's error estimate; a run meets a level
when its error plus that estimate is at most the level (:meth:`Comparison.cheapest`). A reduced
run reports its offline seconds (building the basis) and online seconds (the integration) apart,
and the number of revolutions after which its offline cost is repaid against the direct run at
the same Δt (:attr:`CompareRun.break_even_revolutions`).

A moving mechanism is integrated by the kineto-elastodynamic stepper, which supports the
implicit direct integrators (Newmark, HHT, generalized-alpha) and Newmark modal integration:
the explicit central difference and the 'exact' modal integration (fixed structures only) are
skipped, and so are the reduced runs on a fixed structure (its reduced model is the modal path);
each skipped entry is named with its reason in :attr:`Comparison.notes`.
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
from modalink.scene.types import ReducedOptions, Scene, TransientAnalysis
from modalink.solvers.threads import blas_threads
from modalink.vocabulary import (
    INTEGRATORS,
    MODAL_INTEGRATIONS,
    IntegratorName,
    ModalIntegration,
    PathName,
    frozen,
    json_float,
)

__all__ = [
    "ERROR_LEVELS",
    "REDUCED_RUNS",
    "REPORT_GRID",
    "CompareGrid",
    "CompareRun",
    "Comparison",
    "DofError",
    "Reference",
    "compare",
    "error_norms",
    "richardson",
]

Count = int | Literal["all"]
Progress = Callable[[int, int], None]
DirectIntegrator = IntegratorName

#: Direct integrators of the moving-mechanism stepper (:mod:`modalink.solvers.time.varying`).
_MOVING_INTEGRATORS: tuple[DirectIntegrator, ...] = ("newmark", "hht", "generalized-alpha")

#: Relative error levels of the cheapest-method table (:meth:`Comparison.cheapest`).
ERROR_LEVELS: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-4, 1e-6)

#: Global order of the Newmark trapezoidal rule (average acceleration) and of its Richardson
#: extrapolation (the error expansion has even powers only: Hairer, Nørsett & Wanner, Solving
#: Ordinary Differential Equations I, §II.8, symmetric methods).
_ORDER = 2
_EXTRAPOLATED_ORDER = 4

#: The observed order of the reference's direct runs must lie within this distance of 2 for the
#: asymptotic error estimate to be used (else the conservative estimate).
_ORDER_SLACK = 0.5

#: Reduced runs for a mechanism (the default of :attr:`CompareGrid.reduced`): the cycle basis
#: at three sizes and Craig–Bampton at three interior-mode counts per body (on the paper scene
#: their reduction errors span ~1e-1 to ~1e-4, docs/theory.md §9).
REDUCED_RUNS: tuple[ReducedOptions, ...] = (
    ReducedOptions(method="cycle-basis", size=20),
    ReducedOptions(method="cycle-basis", size=50),
    ReducedOptions(method="cycle-basis", size=70),
    ReducedOptions(method="craig-bampton", interior_modes=4),
    ReducedOptions(method="craig-bampton", interior_modes=8),
    ReducedOptions(method="craig-bampton", interior_modes=16),
)

#: The force-error fields of a run, in the JSON when the runs carry forces.
_FORCE_FIELDS = (
    "torque_error",
    "peak_stress_error",
    "torque_reduction_error",
    "peak_stress_reduction_error",
)


def _key(factor: float) -> float:
    return round(factor, 12)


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
        Time steps of the modal runs, as multiples of the scene's Δt.
    dt_factors
        Time steps of the direct runs, as multiples of the scene's Δt (the reference's own
        Newmark runs at Δt/2, Δt/4, ... are added).
    integrators
        Direct integrators. A conditionally stable integrator above its limit is recorded as
        refused; a mechanism skips ``"central-difference"``, which its stepper does not support.
    reduced
        Options of the reduced runs (mechanisms only; default :data:`REDUCED_RUNS`).
    reduced_dt_factors
        Time steps of the reduced runs, as multiples of the scene's Δt (default Δt and Δt/4,
        where the reference has a direct Newmark run, so both have a reduction error). Their
        reduction error is measured where a direct Newmark run at the same step exists (Δt and
        the reference's Δt/2, Δt/4, ...).
    duration
        Time span (s) compared; ``None``: the scene's (its duration or its revolutions).
    revolutions
        Crank revolutions compared on a mechanism; ``None``: the scene's span.
    certify
        The reference is refined until its error estimate is at most this (relative to the
        peak), or until ``max_reference_divisor``.
    max_reference_divisor
        Finest step of the reference's runs, Δt / ``max_reference_divisor`` (a power of two,
        at least 4).
    blas_threads
        Threads of the BLAS during the runs (``None``: unchanged). One thread avoids
        oversubscription of the small dense eigen-solves and makes the timings comparable.
    """

    modal_counts: tuple[Count, ...] = (5, 10, 20, "all")
    static_correction: tuple[bool, ...] = (True, False)
    modal_integrations: tuple[ModalIntegration, ...] = MODAL_INTEGRATIONS
    modal_dt_factors: tuple[float, ...] = (1.0,)
    dt_factors: tuple[float, ...] = (1.0, 2.0, 4.0)
    integrators: tuple[DirectIntegrator, ...] = INTEGRATORS
    reduced: tuple[ReducedOptions, ...] = REDUCED_RUNS
    reduced_dt_factors: tuple[float, ...] = (1.0, 0.25)
    duration: float | None = None
    revolutions: float | None = None
    certify: float = 1e-4
    max_reference_divisor: int = 8
    blas_threads: int | None = 1

    def __post_init__(self) -> None:
        d = self.max_reference_divisor
        if not (isinstance(d, int) and d >= 4 and d & (d - 1) == 0):
            raise InputError(
                f"compare: grid.max_reference_divisor must be a power of two >= 4, got {d!r}"
            )
        if not (math.isfinite(self.certify) and 0 < self.certify < 1):
            raise InputError(f"compare: grid.certify must be in (0, 1), got {self.certify!r}")
        for f in (*self.dt_factors, *self.modal_dt_factors, *self.reduced_dt_factors):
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


#: A lighter grid for the report of ``modalink run``: the reference to Δt/4 only (on the paper
#: scene it certifies 1e-2, estimate 1.4e-3, at half the reference's cost), the direct Newmark
#: runs at Δt, 2Δt, 4Δt (and the reference's own), the modal run with the scene's 20 modes and
#: static correction, and one reduced run of each method at Δt (cycle basis of 50, Craig–Bampton
#: with 8 interior modes per body). ``modalink compare`` runs the full grid.
REPORT_GRID = CompareGrid(
    modal_counts=(20,),
    static_correction=(True,),
    integrators=("newmark",),
    max_reference_divisor=4,
    reduced=(REDUCED_RUNS[1], REDUCED_RUNS[4]),
    reduced_dt_factors=(1.0,),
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
        ``"direct"``, ``"modal"`` or ``"reduced"``.
    integrator
        Direct integrator (``"newmark"`` for the modal and reduced paths).
    dt, dt_factor
        Time step and its multiple of the scene's Δt.
    seconds
        Wall time of the run (kinematics, assembly, eigen-solves and integration); for a reduced
        run ``offline_seconds + online_seconds``.
    max_abs_error, rms_error, max_rel_error
        Overall errors against the reference (NaN when refused); ``max_rel_error`` is the total
        error of the run, time step and reduction together.
    per_dof
        ``"node.dof"`` -> :class:`DofError`.
    modes
        Modes actually used (modal path); ``requested_modes`` as asked.
    static_correction, integration
        Modal options (``None`` for the other paths).
    method, size, interior_modes
        Reduced runs: the basis method, its size (generalized coordinates) and, for
        Craig–Bampton, the interior modes per body as asked.
    offline_seconds, online_seconds
        Reduced runs: building the basis, and integrating with it.
    error_indicator
        Reduced runs: the path's a-posteriori error indicator, beside the true error.
    time_step_error
        The time-step part of the error: the direct Newmark run at the same Δt against the
        reference (for a direct run, its own ``max_rel_error``); ``None`` when no such run.
    reduction_error
        Modal and reduced runs: the largest difference, relative to the peak, to the direct
        Newmark run at the same Δt (round-off with every mode); ``None`` without that run.
    break_even_revolutions
        Reduced runs on a mechanism: revolutions after which the offline cost is repaid by the
        cheaper online steps against the direct Newmark run at the same Δt
        (``inf`` when the online steps are not cheaper).
    vs_exact
        Fixed structures: the largest relative error against the exact all-mode solution.
    in_reference
        True for the Newmark runs the reference is made of; their errors against it are
        Richardson estimates of their own error.
    torque_error, peak_stress_error
        With ``forces = true``: the largest error of the drive torque relative to the
        reference's peak torque, and the largest error of the elements' peak stresses relative
        to the reference's largest peak stress; ``None`` without forces.
    torque_reduction_error, peak_stress_reduction_error
        The same against the direct Newmark run at the same Δt (modal and reduced runs).
    warnings
        What the run flagged (e.g. an error indicator above its tolerance).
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
    method: str | None = None
    size: int | None = None
    interior_modes: Count | None = None
    offline_seconds: float | None = None
    online_seconds: float | None = None
    error_indicator: float | None = None
    time_step_error: float | None = None
    reduction_error: float | None = None
    break_even_revolutions: float | None = None
    vs_exact: float | None = None
    in_reference: bool = False
    torque_error: float | None = None
    peak_stress_error: float | None = None
    torque_reduction_error: float | None = None
    peak_stress_reduction_error: float | None = None
    warnings: tuple[str, ...] = ()
    refused: str | None = None

    @property
    def vs_direct_same_dt(self) -> float | None:
        """The reduction error (its former name, kept in the JSON)."""
        return self.reduction_error

    @property
    def family(self) -> str:
        """Method family: ``direct-newmark``, ``modal-newmark+SC``, ``reduced-cycle-basis``..."""
        if self.path == "direct":
            return f"direct-{self.integrator}"
        if self.path == "reduced":
            return f"reduced-{self.method}"
        return f"modal-{self.integration}" + ("+SC" if self.static_correction else "")

    @property
    def label(self) -> str:
        """Short description of the run."""
        if self.path == "direct":
            return f"direct {self.integrator} dt×{self.dt_factor:g}"
        if self.path == "reduced":
            if self.method == "craig-bampton":
                what = f"k={self.interior_modes}"
                if self.size is not None:
                    what += f" r={self.size}"
            else:
                what = f"r={self.size}"
            return f"reduced {self.method} {what} dt×{self.dt_factor:g}"
        k = self.modes if self.modes is not None else self.requested_modes
        sc = " +SC" if self.static_correction else ""
        return f"modal {self.integration} k={k}{sc} dt×{self.dt_factor:g}"

    def meets(self, level: float, reference_error: float) -> bool:
        """Whether the run is certified to be within ``level``: its error plus the reference's."""
        if self.refused is not None or not math.isfinite(self.max_rel_error):
            return False
        return self.max_rel_error + reference_error <= level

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
        elif self.path == "reduced":
            doc.update(
                integrator=self.integrator,
                method=self.method,
                size=self.size,
                interior_modes=self.interior_modes,
                offline_seconds=json_float(self.offline_seconds),
                online_seconds=json_float(self.online_seconds),
                error_indicator=json_float(self.error_indicator),
                break_even_revolutions=json_float(self.break_even_revolutions),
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
            time_step_error=json_float(self.time_step_error),
            per_dof={k: v.to_json() for k, v in self.per_dof.items()},
        )
        if self.path != "direct":
            doc["reduction_error"] = json_float(self.reduction_error)
            doc["vs_direct_same_dt"] = json_float(self.reduction_error)
        if self.vs_exact is not None:
            doc["vs_exact"] = self.vs_exact
        if self.in_reference:
            doc["in_reference"] = True
        for name in _FORCE_FIELDS:
            if getattr(self, name) is not None:
                doc[name] = json_float(getattr(self, name))
        if self.warnings:
            doc["warnings"] = list(self.warnings)
        doc["refused"] = self.refused
        return doc


@dataclass(frozen=True)
class Reference:
    """The reference solution and its own error estimate.

    Attributes
    ----------
    dt
        Step of the reference's time points: the coarser run of the extrapolated pair,
        Δt / ``factor``; ``check_dt`` = Δt / (2 ``factor``) is the finer one. With the
        conservative estimate the reference is the finest run, at ``dt`` = ``check_dt``.
    factor
        The divisor d of ``dt``.
    run_dts, run_seconds
        Steps and wall times of every direct Newmark run made for the reference (Δt, Δt/2,
        ..., Δt/(2d)), coarsest first.
    error_estimate
        Estimated largest error of the reference itself, relative to the peak (the largest
        over the outputs); error levels below it are not certified.
    estimate_method
        ``"richardson"`` (the two finest extrapolations differ by ~15 times the finer one's
        error: their largest difference over 15) or ``"conservative"`` (the observed order is
        off: the reference is the finest run, its estimate the largest difference to the next
        coarser run).
    observed_order
        log2 of the ratio of the successive differences of the three finest runs (2 when the
        runs are in their asymptotic range).
    extrapolation_ratio
        Ratio of the successive differences of the extrapolations (16 for a fourth-order
        extrapolation), when at least four runs were made; else ``None``.
    convergence_abs, convergence_rel
        Largest difference between the reference and the finest run, absolute and relative to
        the peak (per DOF in ``convergence_per_dof``): the finest run's own error (zero when
        the finest run is the reference).
    seconds
        Wall time of all the reference's runs; ``check_seconds`` of the finer run alone.
    peaks
        Peak |value| of each output in the reference.
    exact_dt, exact_modes, exact_vs_reference, exact_seconds
        Fixed structures: the exact all-mode modal solution (step, modes) and its largest
        relative difference to the reference; ``None`` for a mechanism.
    torque_error_estimate, stress_error_estimate
        With ``forces = true``: the same estimate for the extrapolated drive torque (relative
        to its peak) and for the extrapolated peak stresses (relative to the largest); ``None``
        when the runs carry no forces.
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
    error_estimate: float
    estimate_method: Literal["richardson", "conservative"]
    observed_order: float
    run_dts: tuple[float, ...]
    run_seconds: tuple[float, ...]
    extrapolation_ratio: float | None = None
    path: str = "direct"
    integrator: str = "newmark"
    exact_dt: float | None = None
    exact_modes: int | None = None
    exact_vs_reference: float | None = None
    exact_seconds: float | None = None
    torque_error_estimate: float | None = None
    stress_error_estimate: float | None = None

    def certified(self, level: float) -> bool:
        """Whether an error ``level`` (relative to the peak) is above the reference's error."""
        return math.isfinite(self.error_estimate) and self.error_estimate < level

    def to_json(self) -> dict[str, Any]:
        """The ``reference`` object (docs/cli.md §2.5)."""
        doc: dict[str, Any] = {
            "path": self.path,
            "integrator": self.integrator,
            "method": "richardson" if self.estimate_method == "richardson" else "finest-run",
            "dt": self.dt,
            "dt_divisor": self.factor,
            "error_estimate": json_float(self.error_estimate),
            "estimate_method": self.estimate_method,
            "observed_order": json_float(self.observed_order),
            "extrapolation_ratio": json_float(self.extrapolation_ratio),
            "runs": [
                {"dt": d, "seconds": s} for d, s in zip(self.run_dts, self.run_seconds, strict=True)
            ],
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
        if self.torque_error_estimate is not None:
            doc["torque_error_estimate"] = json_float(self.torque_error_estimate)
        if self.stress_error_estimate is not None:
            doc["stress_error_estimate"] = json_float(self.stress_error_estimate)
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
        The grid's runs: direct, modal, reduced.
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

    def certified(self, error_level: float) -> bool:
        """Whether ``error_level`` is above the reference's own error estimate."""
        return self.reference.certified(error_level)

    def cheapest(self, error_level: float, measure: str = "max_rel_error") -> CompareRun | None:
        """The run of least wall time certified to be within ``error_level``.

        Parameters
        ----------
        error_level
            Error bound.
        measure
            ``"max_rel_error"`` (default: a run qualifies when its error plus the reference's
            error estimate is at most the level, so a level at or below the estimate has no
            run), ``"max_abs_error"`` or ``"rms_error"`` (compared with the level as they are).

        Returns
        -------
        CompareRun or None
            ``None`` when no run meets the level (or the level is not certified).
        """
        if measure not in ("max_rel_error", "max_abs_error", "rms_error"):
            raise ValueError(f"unknown error measure {measure!r}")
        if measure == "max_rel_error":
            est = self.reference.error_estimate
            ok = [r for r in self.runs if r.meets(error_level, est)]
        else:
            ok = [
                r
                for r in self.runs
                if r.refused is None
                and math.isfinite(getattr(r, measure))
                and getattr(r, measure) <= error_level
            ]
        return min(ok, key=lambda r: r.seconds) if ok else None

    def levels(self) -> list[dict[str, Any]]:
        """The cheapest-method table: one entry per :data:`ERROR_LEVELS` level (JSON-ready)."""
        rows: list[dict[str, Any]] = []
        for lvl in ERROR_LEVELS:
            c = self.cheapest(lvl)
            row: dict[str, Any] = {"level": lvl, "certified": self.certified(lvl)}
            row["run"] = None if c is None else c.label
            if c is not None:
                row.update(
                    path=c.path,
                    seconds=json_float(c.seconds),
                    offline_seconds=json_float(c.offline_seconds),
                    online_seconds=json_float(c.online_seconds),
                    max_rel_error=json_float(c.max_rel_error),
                    break_even_revolutions=json_float(c.break_even_revolutions),
                )
            rows.append(row)
        return rows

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
            "levels": self.levels(),
            "assumptions": self.assumptions,
            "damping": self.damping,
            "initial": self.initial,
            "notes": list(self.notes),
            "seconds": self.seconds,
        }

    def to_text(self) -> str:
        """A short human summary: the reference, one line per run, the cheapest per level."""
        ref = self.reference
        what = (
            f"Richardson extrapolation of direct newmark dt = {ref.dt:g} s and {ref.check_dt:g} s"
            if ref.estimate_method == "richardson"
            else f"the finest direct newmark run, dt = {ref.dt:g} s"
        )
        lines = [
            f"paths compared over {self.span_text()}, scene dt = {self.base_dt:g} s, "
            f"{len(self.runs)} runs, {self.seconds:.1f} s",
            f"  model: {self.assumptions}; damping: {self.damping}; start: {self.initial}",
            f"  reference: {what}; estimated error {ref.error_estimate:.2e} of the peak "
            f"({ref.estimate_method}; observed order {ref.observed_order:.2f})",
        ]
        if ref.exact_vs_reference is not None:
            lines.append(
                f"  exact all-mode solution ({ref.exact_modes} modes) vs reference: "
                f"{ref.exact_vs_reference:.2e}"
            )
        lines.append(
            f"  {'run':<42} {'seconds':>8} {'max rel':>10} {'time step':>10} {'reduction':>10}"
        )
        for r in self.runs:
            if r.refused is not None:
                lines.append(f"  {r.label:<42} refused: {r.refused}")
                continue
            ts = "" if r.time_step_error is None else f"{r.time_step_error:.2e}"
            red = "" if r.reduction_error is None else f"{r.reduction_error:.2e}"
            line = f"  {r.label:<42} {r.seconds:>8.3f} {r.max_rel_error:>10.2e} {ts:>10} {red:>10}"
            if r.path == "reduced":
                line += (
                    f"  offline {_short(r.offline_seconds, '.3f')} s, online "
                    f"{_short(r.online_seconds, '.3f')} s, indicator {_short(r.error_indicator)}"
                )
            lines.append(line)
        for lvl in ERROR_LEVELS:
            c = self.cheapest(lvl)
            if not self.certified(lvl):
                lines.append(f"  error <= {lvl:g}: not certified (below the reference's error)")
            else:
                lines.append(f"  error <= {lvl:g}: {'none' if c is None else c.label}")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


def _short(x: float | None, spec: str = ".2e") -> str:
    return "–" if x is None or not math.isfinite(x) else format(x, spec)


# ----------------------------------------------------------------------------- errors


def _ratio(a: float, b: float) -> int | None:
    """``a / b`` when it is an integer (to 1e-9), else ``None``."""
    m = round(a / b)
    return m if m >= 1 and abs(a - m * b) <= 1e-9 * a else None


def _common(
    result: SimulationResult, reference: SimulationResult
) -> tuple[NDArray[np.intp], NDArray[np.intp] | None, NDArray[np.float64]]:
    """Common time points: indices into ``result``, into ``reference``, and the times.

    The reference's indices are ``None`` when it is to be interpolated at those times.
    """
    t = np.asarray(result.time, dtype=float)
    rt = np.asarray(reference.time, dtype=float)
    end = min(t[-1], rt[-1]) * (1.0 + 1e-12) + 1e-15
    step = min(result.dt, reference.dt)
    m = _ratio(result.dt, reference.dt)  # the result is the coarser (or equal) grid
    if m is not None:
        i = np.flatnonzero(t <= end)
        j = np.rint(t[i] / reference.dt).astype(np.intp)
        if j.max() < len(rt) and np.allclose(rt[j], t[i], rtol=0.0, atol=1e-9 * step):
            return i, j, t[i]
    m = _ratio(reference.dt, result.dt)  # the reference is the coarser grid
    if m is not None:
        j = np.flatnonzero(rt <= end)
        i = np.rint(rt[j] / result.dt).astype(np.intp)
        if i.max() < len(t) and np.allclose(t[i], rt[j], rtol=0.0, atol=1e-9 * step):
            return i, j, rt[j]
    i = np.flatnonzero(t <= end)
    return i, None, t[i]


def error_norms(
    result: SimulationResult, reference: SimulationResult
) -> tuple[DofError, dict[str, DofError]]:
    """Errors of ``result`` against ``reference`` at their common time points.

    Parameters
    ----------
    result, reference
        Two simulations of the same outputs. When one step is an integer multiple of the other
        the errors are taken at the coarser grid's times (exact samples of both); otherwise the
        reference is interpolated linearly at the times of ``result``. Times beyond the end of
        either are ignored.

    Returns
    -------
    overall, per_dof
        Overall: the largest per-DOF maximum absolute error, the RMS over every DOF and time,
        the largest per-DOF relative error; per DOF: ``"node.dof"`` -> :class:`DofError`.
        The relative error is the maximum absolute error divided by the peak of the reference
        (DOFs whose reference stays zero are left out of the relative measure).
    """
    i, j, t = _common(result, reference)
    per: dict[str, DofError] = {}
    squares = 0.0
    count = 0
    for key, ref_y in reference.series.items():
        ref_y = np.asarray(ref_y, dtype=float)
        y = np.asarray(result.series[key], dtype=float)[i]
        r = ref_y[j] if j is not None else np.interp(t, reference.time, ref_y)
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


def richardson(
    coarse: SimulationResult, fine: SimulationResult, order: int = _ORDER
) -> SimulationResult:
    """The Richardson extrapolation of two runs whose steps are h and h/2.

    Parameters
    ----------
    coarse, fine
        The runs at step h and h/2 (same outputs, same start).
    order
        Global order p of the method: U* = U_{h/2} + (U_{h/2} − U_h) / (2^p − 1).

    Returns
    -------
    SimulationResult
        ``coarse`` with the extrapolated series, at the coarse run's time points.

    Raises
    ------
    InputError
        The steps are not h and h/2 or the time grids do not match.
    """
    if _ratio(coarse.dt, fine.dt) != 2:
        raise InputError(
            f"richardson: the fine step must be half the coarse one, got {fine.dt!r} and "
            f"{coarse.dt!r}"
        )
    n = min(len(coarse.time), (len(fine.time) + 1) // 2)
    if not np.allclose(fine.time[: 2 * n - 1 : 2], coarse.time[:n], rtol=0.0, atol=1e-9 * fine.dt):
        raise InputError("richardson: the two runs' time points do not match")
    c = 1.0 / (2.0**order - 1.0)
    series = {}
    for key, yc in coarse.series.items():
        yf = np.asarray(fine.series[key], dtype=float)[: 2 * n - 1 : 2]
        series[key] = frozen(yf + c * (yf - np.asarray(yc, dtype=float)[:n]))
    return dataclasses.replace(coarse, time=frozen(coarse.time[:n]), series=series)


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


Runner = Callable[[float], tuple[SimulationResult, float]]


def _reference(
    newmark_run: Runner, grid: CompareGrid, notes: list[str]
) -> tuple[Reference, SimulationResult, set[float], list[SimulationResult]]:
    """Refine the Newmark runs until the Richardson estimate certifies ``grid.certify``."""
    factors = [1.0, 0.5, 0.25]
    runs = [newmark_run(f) for f in factors]
    while True:
        fine = richardson(runs[-2][0], runs[-1][0])
        coarser = richardson(runs[-3][0], runs[-2][0])
        estimate = error_norms(coarser, fine)[0].max_rel / (2.0**_EXTRAPOLATED_ORDER - 1.0)
        d1 = error_norms(runs[-3][0], runs[-2][0])[0].max_rel
        d2 = error_norms(runs[-2][0], runs[-1][0])[0].max_rel
        order = math.log2(d1 / d2) if d1 > 0 and d2 > 0 else math.nan
        asymptotic = math.isfinite(order) and abs(order - _ORDER) <= _ORDER_SLACK
        divisor = round(1.0 / factors[-1])
        if (asymptotic and estimate <= grid.certify) or divisor >= grid.max_reference_divisor:
            break
        factors.append(factors[-1] / 2.0)
        runs.append(newmark_run(factors[-1]))
    ratio: float | None = None
    if len(runs) >= 4:
        coarsest = richardson(runs[-4][0], runs[-3][0])
        q = error_norms(coarsest, coarser)[0].max_rel
        q_fine = error_norms(coarser, fine)[0].max_rel
        ratio = q / q_fine if q_fine > 0 else math.inf
    method: Literal["richardson", "conservative"] = "richardson"
    reference = fine
    if not asymptotic:
        # Outside the asymptotic range the extrapolation may be worse than the finer run: the
        # reference is the finest run, its error bounded by its distance to the next coarser
        # one (true whenever halving the step at least halves the error).
        method = "conservative"
        reference = runs[-1][0]
        estimate = d2
        notes.append(
            f"reference: observed order {order:.2f} of the direct Newmark runs, not 2: the "
            "steps do not resolve the response, so the reference is the finest run "
            f"(Δt/{divisor}) and its error estimate the difference to the next coarser run"
        )
    if estimate > grid.certify:
        notes.append(
            f"reference: estimated error {estimate:.2e} of the peak is above the level "
            f"{grid.certify:g} asked for, with runs down to Δt/{divisor} "
            "(grid.max_reference_divisor); lower levels are not certified"
        )
    conv, conv_dof = error_norms(runs[-1][0], reference)
    res_coarse = runs[-2][0]
    ref = Reference(
        dt=reference.dt if method == "conservative" else res_coarse.dt,
        factor=divisor if method == "conservative" else divisor // 2,
        check_dt=runs[-1][0].dt,
        convergence_abs=conv.max_abs,
        convergence_rel=conv.max_rel,
        convergence_per_dof=conv_dof,
        seconds=sum(s for _, s in runs),
        check_seconds=runs[-1][1],
        peaks={k: float(np.abs(v).max()) for k, v in reference.series.items()},
        error_estimate=estimate,
        estimate_method=method,
        observed_order=order,
        run_dts=tuple(r.dt for r, _ in runs),
        run_seconds=tuple(s for _, s in runs),
        extrapolation_ratio=ratio,
    )
    used = {_key(factors[-1])} if method == "conservative" else {_key(f) for f in factors[-2:]}
    return ref, reference, used, [r for r, _ in runs]


#: Runs already made by the caller, by ``(path, request)``: the result and its wall seconds
Reuse = Mapping[tuple[PathName, TransientAnalysis], tuple[SimulationResult, float]]


def compare(
    scene: Scene,
    *,
    grid: CompareGrid | None = None,
    progress: Progress | None = None,
    reuse: Reuse | None = None,
) -> Comparison:
    """Run the grid of direct, modal and reduced transients against a certified reference.

    Parameters
    ----------
    scene
        A scene with an ``[analysis.transient]`` table (its Δt, span, outputs, Newmark
        constants and damping are used).
    grid
        The runs (default :class:`CompareGrid`: the scene's whole span).
    progress
        Called as ``progress(done, total)`` after each run (``total`` counts the reference's
        runs at their most).
    reuse
        Runs the caller has already made (``modalink run`` passes the scene's own transients):
        a run of the grid whose path and whole request equal one of them is taken from it,
        with its measured wall seconds, instead of being run again.

    Returns
    -------
    Comparison

    Raises
    ------
    InputError
        No ``[analysis.transient]`` table, or the reference cannot be computed.
    """
    g = grid if grid is not None else CompareGrid()
    made = dict(reuse or {})

    def timed(path: PathName, req: TransientAnalysis) -> tuple[SimulationResult, float]:
        if (path, req) in made:
            return made[(path, req)]
        return _timed(scene, path, req)

    base = scene.analysis.transient
    if base is None:
        raise InputError(f"{scene.file}: compare needs an [analysis.transient] table")
    moving = scene.mechanism is not None
    span = _span(scene, base, g)
    start = time.perf_counter()
    notes: list[str] = []

    integrators: list[DirectIntegrator] = list(g.integrators)
    integrations: list[ModalIntegration] = list(g.modal_integrations)
    reduced: list[ReducedOptions] = list(g.reduced)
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
    elif reduced:
        notes.append(
            "fixed structure: skipped the reduced runs (the reduced path reduces a moving "
            "mechanism; a fixed structure's reduced model is the modal path)"
        )
        reduced = []
    direct_plan = [(i, f) for i in integrators for f in g.dt_factors]
    modal_plan: list[tuple[Count, bool, ModalIntegration, float]] = []
    for integ in integrations:
        for f in g.modal_dt_factors:
            for k in g.modal_counts:
                for sc in g.static_correction if k != "all" else (False,):
                    modal_plan.append((k, sc, integ, f))
    if any(k == "all" for k in g.modal_counts) and len(set(g.static_correction)) > 1:
        notes.append("every mode: the static correction is void, run once without it")
    reduced_plan = [(o, f) for o in reduced for f in g.reduced_dt_factors]
    ref_factors = {_key(2.0**-j) for j in range(1 + round(math.log2(g.max_reference_divisor)))}
    own = [p for p in direct_plan if not (p[0] == "newmark" and _key(p[1]) in ref_factors)]
    total = len(ref_factors) + (0 if moving else 1) + len(own) + len(modal_plan)
    total += len(reduced_plan)
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(min(done[0], total), total)

    newmark = dataclasses.replace(span, integrator="newmark")
    cache: dict[float, tuple[SimulationResult, float]] = {}

    def newmark_run(f: float) -> tuple[SimulationResult, float]:
        if _key(f) not in cache:
            cache[_key(f)] = timed("direct", dataclasses.replace(newmark, dt=base.dt * f))
            tick()
        return cache[_key(f)]

    with blas_threads(g.blas_threads):
        reference, ref, used, ref_runs = _reference(newmark_run, g, notes)
        forces = _force_reference(ref_runs, reference.estimate_method == "conservative")
        if forces is not None:
            reference = dataclasses.replace(
                reference,
                torque_error_estimate=forces.torque_estimate,
                stress_error_estimate=forces.stress_estimate,
            )
        exact: SimulationResult | None = None
        if not moving:
            ex_req = dataclasses.replace(
                span,
                modal=dataclasses.replace(
                    span.modal, count="all", static_correction=False, integration="exact"
                ),
            )
            exact, exact_seconds = timed("modal", ex_req)
            tick()
            reference = dataclasses.replace(
                reference,
                exact_dt=exact.dt,
                exact_modes=exact.modes,
                exact_vs_reference=error_norms(exact, ref)[0].max_rel,
                exact_seconds=exact_seconds,
            )
        ctx = _Context(scene, ref, exact, cache, used, _revolutions(scene, ref), forces, timed)
        runs: list[CompareRun] = []
        for integ_name, f in direct_plan:
            req = dataclasses.replace(span, integrator=integ_name, dt=base.dt * f)
            if integ_name == "newmark":  # kept: the modal and reduced runs' same-Δt partner
                try:
                    runs.append(ctx.measure("direct", newmark_run(f), f))
                except InputError:
                    runs.append(ctx.run("direct", req, f))  # recorded as refused
                continue
            runs.append(ctx.run("direct", req, f))
            tick()
        planned = {_key(f) for i, f in direct_plan if i == "newmark"}
        extra = sorted((k for k in cache if k not in planned), reverse=True)
        insert_at = next((n for n, r in enumerate(runs) if r.integrator != "newmark"), len(runs))
        runs[insert_at:insert_at] = [ctx.measure("direct", cache[k], k) for k in extra]
        for k, sc, integ, f in modal_plan:
            req = dataclasses.replace(
                newmark,
                dt=base.dt * f,
                modal=dataclasses.replace(
                    span.modal, count=k, static_correction=sc, integration=integ
                ),
            )
            runs.append(ctx.run("modal", req, f, requested=k))
            tick()
        for opts, f in reduced_plan:
            req = dataclasses.replace(newmark, dt=base.dt * f, reduced=opts)
            runs.append(ctx.run("reduced", req, f, options=opts))
            tick()
    if progress is not None and done[0] < total:
        progress(total, total)  # the reference stopped before its finest step
    shared = [k for k in used if any(r.path == "direct" and _key(r.dt_factor) == k for r in runs)]
    if shared and reference.estimate_method == "conservative":
        notes.append(
            f"the direct Newmark run at Δt×{shared[0]:g} is the reference itself (no error "
            "against it)"
        )
    elif shared:
        notes.append(
            "the direct Newmark runs at "
            + ", ".join(f"Δt×{k:g}" for k in sorted(shared, reverse=True))
            + " are the reference's own runs: their errors against it are Richardson "
            "estimates of their own error"
        )
    if any(
        r.refused is None
        and r.reduction_error is None
        and (r.path == "reduced" or (r.path == "modal" and r.integration == "newmark"))
        for r in runs
    ):
        notes.append(
            "runs without a direct Newmark run at the same Δt have no reduction error (only "
            "Δt×" + ", ".join(f"{k:g}" for k in sorted(cache, reverse=True)) + " were run)"
        )
    duration = float(ref.time[-1])
    revolutions = _revolutions(scene, ref)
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
        assumptions=ref.assumptions,
        damping=ref.damping,
        initial=ref.initial,
        notes=tuple(notes),
        seconds=time.perf_counter() - start,
    )


def _revolutions(scene: Scene, ref: SimulationResult) -> float | None:
    if scene.mechanism is None:
        return None
    return float(ref.time[-1]) * abs(scene.mechanism.drive.omega) / (2.0 * math.pi)


@dataclass(frozen=True)
class _Context:
    """What every run is measured against."""

    scene: Scene
    ref: SimulationResult
    exact: SimulationResult | None
    newmark: Mapping[float, tuple[SimulationResult, float]]
    used: set[float]
    revolutions: float | None
    forces: _Forces | None
    timed: Callable[[PathName, TransientAnalysis], tuple[SimulationResult, float]]

    def run(
        self,
        path: PathName,
        req: TransientAnalysis,
        factor: float,
        requested: Count | None = None,
        options: ReducedOptions | None = None,
    ) -> CompareRun:
        try:
            done = self.timed(path, req)
        except InputError as exc:  # StabilityError is an InputError: the run is refused
            nan = math.nan
            modal = path == "modal"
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
                method=None if options is None else options.method,
                size=_size(options),
                interior_modes=None if options is None else _interior(options),
                refused=str(exc),
            )
        return self.measure(path, done, factor, requested, options)

    def measure(
        self,
        path: PathName,
        done: tuple[SimulationResult, float],
        factor: float,
        requested: Count | None = None,
        options: ReducedOptions | None = None,
    ) -> CompareRun:
        res, seconds = done
        overall, per = error_norms(res, self.ref)
        same = self.newmark.get(_key(factor))
        newmark_steps = path == "reduced" or (
            path == "modal" and res.modal_integration == "newmark"
        )
        time_step: float | None = None
        reduction: float | None = None
        if path != "direct" and newmark_steps and same is not None:
            time_step = error_norms(same[0], self.ref)[0].max_rel
            reduction = error_norms(res, same[0])[0].max_rel
        fields: dict[str, Any] = {}
        if path == "modal":
            fields.update(
                modes=res.modes,
                requested_modes=requested,
                static_correction=res.static_correction,
                integration=res.modal_integration,
            )
        if path == "reduced":
            basis = dict(res.basis or {})
            offline = basis.get("offline_seconds")
            online = res.online_seconds
            if offline is not None and online is not None:
                seconds = float(offline) + float(online)
            be: float | None = None
            if same is not None and offline is not None and online is not None:
                be = _break_even(float(offline), float(online), same[1], self.revolutions)
            fields.update(
                method=basis.get("method", None if options is None else options.method),
                size=basis.get("size", _size(options)),
                interior_modes=None if options is None else _interior(options),
                offline_seconds=None if offline is None else float(offline),
                online_seconds=online,
                error_indicator=res.error_indicator,
                break_even_revolutions=be,
            )
        if self.forces is not None:
            fields.update(self.forces.errors(res, None if same is None else same[0], path))
        return CompareRun(
            path=path,
            integrator=res.integrator if path == "direct" else "newmark",
            dt=res.dt,
            dt_factor=factor,
            seconds=seconds,
            max_abs_error=overall.max_abs,
            rms_error=overall.rms,
            max_rel_error=overall.max_rel,
            per_dof=per,
            time_step_error=overall.max_rel if path == "direct" else time_step,
            reduction_error=reduction,
            vs_exact=None if self.exact is None else error_norms(res, self.exact)[0].max_rel,
            in_reference=path == "direct"
            and res.integrator == "newmark"
            and _key(factor) in self.used,
            warnings=tuple(res.warnings),
            **fields,
        )


def _size(options: ReducedOptions | None) -> int | None:
    if options is None or options.method != "cycle-basis" or not isinstance(options.size, int):
        return None
    return options.size


def _interior(options: ReducedOptions) -> Count | None:
    return options.interior_modes if options.method == "craig-bampton" else None


def _break_even(
    offline: float, online: float, direct: float, revolutions: float | None
) -> float | None:
    """Revolutions after which ``offline`` is repaid by the cheaper online steps."""
    if revolutions is None or revolutions <= 0:
        return None
    saved_per_revolution = (direct - online) / revolutions
    return offline / saved_per_revolution if saved_per_revolution > 0 else math.inf


# ----------------------------------------------------------------------------- forces


def _torque(res: SimulationResult) -> SimulationResult | None:
    """The drive torque of a run as a one-series result (for :func:`error_norms`)."""
    if res.drive_torque is None:
        return None
    return dataclasses.replace(res, series={"drive_torque": res.drive_torque})


def _stress_distance(a: Mapping[int, float] | None, b: Mapping[int, float] | None) -> float | None:
    """Largest |a_e − b_e| over the common elements, relative to the largest |b_e|."""
    if not a or not b:
        return None
    common = [e for e in b if e in a]
    peak = max(abs(v) for v in b.values())
    if not common or peak == 0:
        return None
    return max(abs(a[e] - b[e]) for e in common) / peak


def _extrapolated_stress(c: Mapping[int, float], f: Mapping[int, float]) -> dict[int, float]:
    c3 = 1.0 / (2.0**_ORDER - 1.0)
    return {e: f[e] + c3 * (f[e] - c[e]) for e in f if e in c}


@dataclass(frozen=True)
class _Forces:
    """The reference's drive torque and peak stresses, and their error estimates."""

    torque: SimulationResult | None
    stress: Mapping[int, float] | None
    torque_estimate: float | None
    stress_estimate: float | None

    def errors(
        self, res: SimulationResult, same: SimulationResult | None, path: str
    ) -> dict[str, float | None]:
        own = _torque(res)
        out: dict[str, float | None] = {
            "torque_error": None
            if own is None or self.torque is None
            else error_norms(own, self.torque)[0].max_rel,
            "peak_stress_error": _stress_distance(res.peak_stress_pa, self.stress),
        }
        if path != "direct" and same is not None:
            other = _torque(same)
            out["torque_reduction_error"] = (
                None if own is None or other is None else error_norms(own, other)[0].max_rel
            )
            out["peak_stress_reduction_error"] = _stress_distance(
                res.peak_stress_pa, same.peak_stress_pa
            )
        return out


def _force_reference(runs: list[SimulationResult], conservative: bool) -> _Forces | None:
    """The drive torque and peak stresses extrapolated as the displacements are (§8.1)."""
    if not any(r.drive_torque is not None or r.peak_stress_pa for r in runs[-3:]):
        return None
    a, b, c = runs[-3:]
    torque = None
    t_est = None
    views = [_torque(r) for r in (a, b, c)]
    if all(v is not None for v in views):
        ta, tb, tc = (v for v in views if v is not None)
        if conservative:
            torque, t_est = tc, error_norms(tb, tc)[0].max_rel
        else:
            torque = richardson(tb, tc)
            coarser = richardson(ta, tb)
            t_est = error_norms(coarser, torque)[0].max_rel / (2.0**_EXTRAPOLATED_ORDER - 1.0)
    stress = None
    s_est = None
    sa, sb, sc = a.peak_stress_pa, b.peak_stress_pa, c.peak_stress_pa
    if sa and sb and sc:
        if conservative:
            stress, s_est = dict(sc), _stress_distance(sb, sc)
        else:
            stress = _extrapolated_stress(sb, sc)
            d = _stress_distance(_extrapolated_stress(sa, sb), stress)
            s_est = None if d is None else d / (2.0**_EXTRAPOLATED_ORDER - 1.0)
    return _Forces(torque, stress, t_est, s_est)
