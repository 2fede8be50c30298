"""``modalink run``: every analysis the scene asks for (and nothing else).

:func:`run_analyses` computes and returns an immutable :class:`RunResult`; it writes nothing.
The report is written one layer up, by :func:`modalink.reports.write_report`; ``modalink.run``
and the ``modalink run`` command compose the two.

Stages, each only when its table is present in the scene:

* ``[analysis.modes]`` — the certified modes at θ0;
* ``[analysis.sweep]`` — frequencies per crank position (needs ``[mechanism]``);
* ``[analysis.transient]`` — the time histories of every requested path (``direct``,
  ``modal``, ``reduced``); when the direct and the modal path are asked for, also their
  comparison over a grid of methods (``compare.REPORT_GRID``)
  and the stability study of the integrators and of the scene at its Δt.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from modalink.analyses import stability as stability_study
from modalink.analyses._entry import require_scene
from modalink.analyses.compare import REPORT_GRID, Comparison, compare
from modalink.analyses.modes import ModalAnalysis, modal_analysis
from modalink.analyses.summary import ModelSummary, summarize
from modalink.analyses.sweep import SweepResult, sweep
from modalink.analyses.transient import SimulationResult, simulate
from modalink.scene.types import Scene

__all__ = ["RunResult", "run_analyses"]

Progress = Callable[[str], None]


@dataclass(frozen=True)
class RunResult:
    """Everything ``modalink run`` computed, and (once the report is written) its files.

    Attributes
    ----------
    scene
        The scene analysed.
    summary
        The model summary.
    modes, sweep, transients, comparison, stability
        Each stage's result, or ``None`` / empty when the scene did not ask for it.
    files
        Written files by name (``report`` is the HTML page); empty until
        :func:`modalink.reports.write_report` returns the result with its files.
    seconds
        Per stage wall time.
    """

    scene: Scene
    summary: ModelSummary
    modes: ModalAnalysis | None
    sweep: SweepResult | None
    transients: tuple[SimulationResult, ...]
    comparison: Comparison | None
    stability: Any
    files: dict[str, Path] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A JSON summary: the stages run, their key results, and the files."""
        doc: dict[str, Any] = {
            "summary": self.summary.to_json(),
            "stages": list(self.seconds),
            "seconds": self.seconds,
            "files": {k: str(v) for k, v in self.files.items()},
        }
        if self.modes is not None:
            doc["modes"] = self.modes.to_json()
        if self.sweep is not None:
            doc["sweep"] = {
                "angles_deg": self.sweep.angles_deg.tolist(),
                "extremes": self.sweep.extremes(),
                "events": [e.to_json() for e in self.sweep.events],
                "resonances": (
                    [] if self.sweep.resonance is None else self.sweep.resonance.to_json()
                ),
            }
        if self.transients:
            doc["transients"] = [
                {"path": t.path, "seconds": t.seconds, "steps": len(t.time) - 1,
                 "peaks": {k: float(abs(v).max()) for k, v in t.series.items()}}
                for t in self.transients
            ]  # fmt: skip
        if self.comparison is not None:
            doc["compare"] = self.comparison.to_json()
        return doc


def run_analyses(scene: Scene, *, progress: Progress | None = None) -> RunResult:
    """Run the scene's analyses; nothing is written.

    Parameters
    ----------
    scene
        The scene.
    progress
        Called with a short message as each stage starts.

    Returns
    -------
    RunResult
        With ``files`` empty; :func:`modalink.reports.write_report` writes the report.
    """
    require_scene("run", scene)
    say = progress or (lambda _msg: None)
    seconds: dict[str, float] = {}

    def stage(name: str, fn: Callable[[], Any]) -> Any:
        say(name)
        t0 = time.perf_counter()
        value = fn()
        seconds[name] = time.perf_counter() - t0
        return value

    summary = stage("check", lambda: summarize(scene))
    a = scene.analysis
    modes = stage("modes", lambda: modal_analysis(scene)) if a.modes is not None else None
    swept = stage("sweep", lambda: sweep(scene)) if a.sweep is not None else None
    transients: tuple[SimulationResult, ...] = ()
    comparison = None
    stability = None
    if a.transient is not None:
        req = a.transient
        transients = tuple(
            stage(f"transient ({path})", functools.partial(simulate, scene, path))
            for path in req.paths
        )
        # the comparison takes these runs instead of repeating them (same path and request)
        made = {
            (path, req): (res, seconds[f"transient ({path})"])
            for path, res in zip(req.paths, transients, strict=True)
        }
        if "direct" in req.paths and "modal" in req.paths:
            comparison = stage("compare", lambda: compare(scene, grid=REPORT_GRID, reuse=made))
        stability = stage("stability", lambda: _stability(scene))
    return RunResult(
        scene=scene,
        summary=summary,
        modes=modes,
        sweep=swept,
        transients=transients,
        comparison=comparison,
        stability=stability,
        seconds=seconds,
    )


def _stability(scene: Scene) -> Any:
    """The integrator study and the scene study at the scene's Δt."""
    import numpy as np

    integrators = stability_study.integrator_study(dt_over_T=np.logspace(-3, 2, 101))
    at_scene = stability_study.scene_study(scene)
    return integrators, at_scene
