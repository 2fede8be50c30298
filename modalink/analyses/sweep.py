"""``[analysis.sweep]``: natural frequencies per crank position, each curve one physical mode.

At every crank angle the kinematics is solved, the elastic model evaluated at that
configuration (the parametric model of :mod:`modalink.assembly.parametric`, built once) and its
lowest modes computed (subspace iteration warm-started from the previous position's modes by
default), with the slopes df/dθ of the modes from the derivatives of K(θ) and M(θ)
(:mod:`modalink.analyses.slopes`). Curves are *tracked*: the modes of neighbouring positions
are matched by the mass-weighted MAC (an optimal assignment), so a curve follows one mode shape
through crossings.

Events between tracked curves ``a`` and ``b``:

* **crossing** — their frequencies change order from one position to the next while both keep
  their shapes (assigned MAC ≥ ``CROSSING_MAC``);
* **veering** — their relative frequency gap has a local minimum below ``VEERING_GAP`` while the
  shapes of the curves rotate into each other across it (the MAC of a curve's own shape across
  the minimum falls below ``VEERING_MAC``): the curves approach and turn away without crossing.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from modalink.analyses import parallel
from modalink.analyses._entry import (
    in_scene,
    require_choice,
    require_int,
    require_number,
    require_scene,
)
from modalink.analyses.resonance import DEFAULT_RESONANCE_MARGIN, ResonanceMap, sweep_resonance
from modalink.analyses.slopes import frequency_slopes
from modalink.assembly.configuration import configure
from modalink.assembly.parametric import ParametricModel, parametric_model
from modalink.exceptions import InputError, SceneError
from modalink.limits import check_limit
from modalink.scene.types import Scene
from modalink.solvers.eigen import mac, solve_modes
from modalink.solvers.threads import small_model_threads
from modalink.vocabulary import (
    DEFAULT_MODE_COUNT,
    DEFAULT_SEED,
    DEFAULT_SOLVER,
    SOLVERS,
    SolverName,
    frozen,
)

if TYPE_CHECKING:
    from modalink.kinematics import KinematicState

__all__ = ["CROSSING_MAC", "VEERING_GAP", "VEERING_MAC", "SweepEvent", "SweepResult", "sweep"]

CROSSING_MAC = 0.9
VEERING_GAP = 0.05
VEERING_MAC = 0.9
TRACK_WARNING_MAC = 0.5

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class SweepEvent:
    """A crossing or veering of two tracked curves (mode numbers from 1)."""

    kind: Literal["crossing", "veering"]
    modes: tuple[int, int]
    angle_deg: float
    frequency_hz: float

    def to_json(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "kind": self.kind,
            "modes": list(self.modes),
            "angle_deg": self.angle_deg,
            "frequency_hz": self.frequency_hz,
        }


@dataclass(frozen=True)
class SweepResult:
    """Frequencies per crank position.

    Attributes
    ----------
    angles_deg
        ``(n,)`` crank angles.
    frequencies_hz
        ``(n, count)`` tracked curves: column ``j`` follows the mode that was ``j + 1``-th
        lowest at the first angle.
    sorted_frequencies_hz
        ``(n, count)`` the lowest ``count`` frequencies at each angle, ascending.
    track_order
        ``(n, count)`` the position (0 = lowest) of each tracked curve among the frequencies
        computed at each angle.
    track_mac
        ``(n,)`` the smallest assigned MAC of a tracked curve from the previous angle (1 at
        the first).
    events
        Crossings and veerings.
    slopes_hz_per_deg
        ``(n, count)`` df/dθ of each tracked curve (Hz per degree), from the derivatives of
        K(θ) and M(θ) at the position (:mod:`modalink.analyses.slopes`), not from differences
        between positions.
    iterations
        ``(n,)`` eigen-solver iterations per angle.
    eigen_seconds
        ``(n,)`` seconds of the eigen-solve per angle (backend and certificate).
    model_seconds
        ``(n,)`` seconds of K, M and their θ-derivatives per angle (the parametric model) and
        of the slopes.
    kinematics_seconds
        ``(n,)`` seconds of the rigid kinematics per angle.
    max_residual
        ``(n,)`` the largest relative residual per angle.
    sturm_ok
        ``(n,)`` the Sturm check per angle.
    seconds
        Wall time of the whole sweep.
    solver, warm_start, assumptions, damping
        How it was computed and what the model assumes.
    resonance
        The tracked curves against the crank-order lines (:mod:`modalink.analyses.resonance`).
    processes
        How many processes shared the positions (``mpiexec -n P``; 1 in a serial run,
        :mod:`modalink.analyses.parallel`).
    """

    angles_deg: NDArray[np.float64]
    frequencies_hz: NDArray[np.float64]
    sorted_frequencies_hz: NDArray[np.float64]
    track_order: NDArray[np.int64]
    track_mac: NDArray[np.float64]
    events: tuple[SweepEvent, ...]
    slopes_hz_per_deg: NDArray[np.float64]
    iterations: NDArray[np.int64]
    eigen_seconds: NDArray[np.float64]
    model_seconds: NDArray[np.float64]
    kinematics_seconds: NDArray[np.float64]
    max_residual: NDArray[np.float64]
    sturm_ok: NDArray[np.bool_]
    seconds: float
    solver: str
    warm_start: bool
    assumptions: str
    resonance: ResonanceMap | None = None
    processes: int = 1

    @property
    def count(self) -> int:
        """Number of tracked curves."""
        return int(self.frequencies_hz.shape[1])

    def to_json(self) -> dict[str, Any]:
        """The ``modalink sweep --json`` document (docs/cli.md §2.3) with the tracking data."""
        return {
            "angles_deg": self.angles_deg.tolist(),
            "frequencies_hz": self.frequencies_hz.tolist(),
            "slopes_hz_per_deg": self.slopes_hz_per_deg.tolist(),
            "tracked": True,
            "seconds": self.seconds,
            "sorted_frequencies_hz": self.sorted_frequencies_hz.tolist(),
            "track_order": self.track_order.tolist(),
            "track_mac": self.track_mac.tolist(),
            "events": [e.to_json() for e in self.events],
            "iterations": self.iterations.tolist(),
            "total_iterations": int(self.iterations.sum()),
            "eigen_seconds": self.eigen_seconds.tolist(),
            "model_seconds": self.model_seconds.tolist(),
            "kinematics_seconds": self.kinematics_seconds.tolist(),
            "max_relative_residual": float(self.max_residual.max()),
            "sturm_ok": bool(self.sturm_ok.all()),
            "solver": self.solver,
            "warm_start": self.warm_start,
            "assumptions": self.assumptions,
            "processes": self.processes,
            **self._resonance_json(),
        }

    def _resonance_json(self) -> dict[str, Any]:
        if self.resonance is None:
            return {}
        r = self.resonance
        doc: dict[str, Any] = {
            "resonances": r.to_json(),
            "crank_hz": r.crank_hz,
            "resonance_margin": r.margin,
            "max_order": r.max_order,
        }
        if r.note:
            doc["resonance_note"] = r.note
        if r.campbell is not None:
            doc["campbell"] = r.campbell.to_json()
        return doc

    def extremes(self) -> list[dict[str, float]]:
        """Per tracked curve: its minimum and maximum, its steepest slope, and where they occur.

        ``steepest_hz_per_deg`` is the slope of largest magnitude (with its sign) among the
        positions, ``steepest_angle_deg`` its angle.
        """
        out = []
        for j in range(self.count):
            f = self.frequencies_hz[:, j]
            lo, hi = int(np.nanargmin(f)), int(np.nanargmax(f))
            s = self.slopes_hz_per_deg[:, j]
            st = int(np.nanargmax(np.abs(s))) if np.isfinite(s).any() else 0
            out.append(
                {
                    "mode": j + 1,
                    "min_hz": float(f[lo]),
                    "min_angle_deg": float(self.angles_deg[lo]),
                    "max_hz": float(f[hi]),
                    "max_angle_deg": float(self.angles_deg[hi]),
                    "steepest_hz_per_deg": float(s[st]),
                    "steepest_angle_deg": float(self.angles_deg[st]),
                }
            )
        return out

    def to_text(self) -> str:
        """A short human summary."""
        lines = [
            f"{len(self.angles_deg)} crank positions "
            f"{self.angles_deg[0]:g}..{self.angles_deg[-1]:g} deg, {self.count} tracked modes "
            f"({self.solver}{', warm start' if self.warm_start else ''}; {self.assumptions})",
            f"  {'mode':>4}  {'min (Hz)':>12} {'at deg':>7}  {'max (Hz)':>12} {'at deg':>7}  "
            f"{'steepest (Hz/deg)':>17} {'at deg':>7}",
        ]
        for e in self.extremes():
            lines.append(
                f"  {e['mode']:>4}  {e['min_hz']:>12.4f} {e['min_angle_deg']:>7g}  "
                f"{e['max_hz']:>12.4f} {e['max_angle_deg']:>7g}  "
                f"{e['steepest_hz_per_deg']:>+17.4g} {e['steepest_angle_deg']:>7g}"
            )
        for ev in self.events:
            lines.append(
                f"  {ev.kind} of modes {ev.modes[0]} and {ev.modes[1]} near {ev.angle_deg:g} deg "
                f"({ev.frequency_hz:.4g} Hz)"
            )
        lines.append(
            f"  certificates: max residual {self.max_residual.max():.2e}, Sturm checks "
            f"{'all ok' if self.sturm_ok.all() else 'FAILED at some angles'}; "
            f"{int(self.iterations.sum())} iterations in total, {self.seconds:.2f} s"
        )
        if self.resonance is not None:
            lines.extend(self.resonance.text_lines())
        return "\n".join(lines)


def sweep_angles(start_deg: float, stop_deg: float, step_deg: float) -> NDArray[np.float64]:
    """The grid ``start, start + step, …``, including ``stop`` when it falls on the grid."""
    if not (math.isfinite(start_deg) and math.isfinite(stop_deg) and math.isfinite(step_deg)):
        raise InputError(f"sweep angles must be finite, got {start_deg}, {stop_deg}, {step_deg}")
    if step_deg <= 0.0:
        raise InputError(f"step_deg must be > 0, got {step_deg!r}")
    if stop_deg < start_deg:
        raise InputError(f"stop_deg {stop_deg!r} is below start_deg {start_deg!r}")
    n = int(math.floor((stop_deg - start_deg) / step_deg + 1e-9)) + 1
    return np.asarray(start_deg + step_deg * np.arange(n), dtype=np.float64)


def sweep(
    scene: Scene,
    *,
    start_deg: float | None = None,
    stop_deg: float | None = None,
    step_deg: float | None = None,
    count: int | None = None,
    solver: SolverName = DEFAULT_SOLVER,
    warm_start: bool = True,
    tolerance: float = 1e-10,
    seed: int = DEFAULT_SEED,
    progress: Progress | None = None,
    resonance_margin: float | None = None,
) -> SweepResult:
    """Natural frequencies of a mechanism per crank position, tracked by MAC.

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``. Defaults of the angles and ``count`` come from its
        ``[analysis.sweep]`` (else 0..357 step 3, 10 modes).
    start_deg, stop_deg, step_deg
        Crank angles (degrees), ``stop`` included when on the grid.
    count
        Number of tracked curves.
    solver
        Eigen-solver backend.
    warm_start
        Start each position's subspace iteration from the previous position's modes.
    tolerance
        Relative eigenvalue tolerance.
    seed
        Seed of the random start vectors.
    progress
        Called as ``progress(done, total)`` after each position.
    resonance_margin
        Relative margin of a resonance approach (default the scene's
        ``resonance_margin``, else 0.05; :mod:`modalink.analyses.resonance`).

    Returns
    -------
    SweepResult
    """
    fn = "sweep"
    require_scene(fn, scene)
    if scene.mechanism is None:
        raise InputError(f"{scene.file}: a sweep needs a [mechanism] (crank positions)")
    req = scene.analysis.sweep
    count_given = count is not None
    step_key = "step_deg" if step_deg is not None else "analysis.sweep.step_deg"
    stop_key = "stop_deg" if stop_deg is not None else "analysis.sweep.stop_deg"
    start_deg = start_deg if start_deg is not None else (req.start_deg if req else 0.0)
    stop_deg = stop_deg if stop_deg is not None else (req.stop_deg if req else 357.0)
    step_deg = step_deg if step_deg is not None else (req.step_deg if req else 3.0)
    count = count if count is not None else (req.count if req else DEFAULT_MODE_COUNT)
    start_deg = require_number(fn, "start_deg", start_deg)
    stop_deg = require_number(fn, "stop_deg", stop_deg)
    step_deg = require_number(fn, "step_deg", step_deg, positive=True)
    count = require_int(fn, "count", count, minimum=1)
    require_choice(fn, "solver", solver, SOLVERS)
    tolerance = require_number(fn, "tolerance", tolerance, positive=True)
    seed = require_int(fn, "seed", seed, minimum=0)
    if not isinstance(warm_start, bool):
        raise InputError(f"{fn}: warm_start: expected True or False, got {warm_start!r}")
    if resonance_margin is None:  # the scene's value is checked when it is read
        margin = req.resonance_margin if req else DEFAULT_RESONANCE_MARGIN
    else:
        margin = require_number(fn, "resonance_margin", resonance_margin)
        if not 0.0 <= margin < 1.0:
            raise InputError(f"{fn}: resonance_margin: must lie in [0, 1), got {margin!r}")
    if progress is not None and not callable(progress):
        raise InputError(f"{fn}: progress: expected a callable or None, got {progress!r}")
    if stop_deg < start_deg:
        raise SceneError(
            scene.file,
            stop_key,
            f"{stop_deg!r} is below start_deg {start_deg!r}",
        )
    check_limit(
        "positions",
        math.floor((stop_deg - start_deg) / step_deg) + 1.0,
        file=scene.file,
        key=step_key,
        detail=f"{start_deg:g} .. {stop_deg:g} deg in steps of {step_deg:g} deg",
    )
    angles = sweep_angles(start_deg, stop_deg, step_deg)
    n_free = configure(scene, None).dofmap.n_free
    if count > n_free:  # before the (angles x count) arrays are allocated
        raise SceneError(
            scene.file,
            "count" if count_given else "analysis.sweep.count",
            f"count = {count} exceeds the {n_free} DOFs of the model",
        )
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()

    guard = min(4, count)
    from modalink.kinematics import MechanismSolver

    # rates per unit crank rate (θ̇ = 1): K and M depend on the positions only, and the
    # angular velocities are then dR_b/dθ for the derivatives of K(θ), M(θ)
    states = MechanismSolver(scene).sweep(np.radians(angles), omega=1.0, epsilon=0.0)
    with small_model_threads(n_free), in_scene(scene, "analysis.sweep"):
        model = parametric_model(scene)
        result = _sweep_loop(
            scene,
            model,
            angles,
            states,
            count,
            guard,
            solver,
            warm_start,
            tolerance,
            rng,
            progress,
            t0,
        )
    found = sweep_resonance(
        scene, result.angles_deg, result.frequencies_hz, result.slopes_hz_per_deg, margin
    )
    return dataclasses.replace(result, resonance=found)


@dataclass(frozen=True)
class _Position:
    """What one crank position's solve gives the tracking (shared between processes).

    ``link`` is the ``(p, p)`` mass-weighted MAC of the previous position's modes against
    this position's (with this position's M); ``None`` at the first position of an arc.
    """

    frequencies_hz: NDArray[np.float64]
    slopes: NDArray[np.float64]
    shapes: NDArray[np.float64]
    link: NDArray[np.float64] | None
    iterations: int
    eigen_seconds: float
    model_seconds: float
    kinematics_seconds: float
    max_residual: float
    sturm_ok: bool


def _arcs(n_ang: int, processes: int) -> list[range]:
    """``processes`` contiguous arcs of positions, their lengths differing by at most one."""
    bounds = [(n_ang * r) // processes for r in range(processes + 1)]
    return [range(bounds[r], bounds[r + 1]) for r in range(processes)]


def _sweep_loop(
    scene: Scene,
    model: ParametricModel,
    angles: NDArray[np.float64],
    states: Iterator[KinematicState],
    count: int,
    guard: int,
    solver: SolverName,
    warm_start: bool,
    tolerance: float,
    rng: np.random.Generator,
    progress: Progress | None,
    t0: float,
) -> SweepResult:
    comm = parallel.world()
    processes = 1 if comm is None else int(comm.Get_size())
    me = 0 if comm is None else int(comm.Get_rank())
    arc = _arcs(len(angles), processes)[me]

    def solve() -> tuple[list[_Position], Any]:
        return _solve_arc(
            scene, model, angles, states, arc, count, guard, solver, warm_start, tolerance,
            rng, progress if me == 0 else None,
        )  # fmt: skip

    solved, first_M = parallel.collectively(comm, solve)
    if comm is None:
        gathered = solved
    else:
        # the MAC across the arcs' boundaries: the last modes of the arc before, this arc's
        # first position's M
        lasts = comm.allgather(solved[-1].shapes if solved else None)
        before = next((s for s in reversed(lasts[:me]) if s is not None), None)
        if solved and before is not None:
            solved[0] = dataclasses.replace(solved[0], link=mac(before, solved[0].shapes, first_M))
        parts = comm.gather(solved, root=0)
        gathered = [p for part in parts for p in part] if me == 0 else []

    def track() -> SweepResult | None:
        return _track(scene, angles, gathered, count, solver, warm_start, t0) if me == 0 else None

    # a failure of the tracking on rank 0 ends the others too (instead of leaving them waiting)
    result = parallel.collectively(comm, track)
    if comm is not None:
        result = comm.bcast(result, root=0)
    assert result is not None
    return dataclasses.replace(result, processes=processes)


def _solve_arc(
    scene: Scene,
    model: ParametricModel,
    angles: NDArray[np.float64],
    states: Iterator[KinematicState],
    arc: range,
    count: int,
    guard: int,
    solver: SolverName,
    warm_start: bool,
    tolerance: float,
    rng: np.random.Generator,
    progress: Progress | None,
) -> tuple[list[_Position], Any]:
    """The modes and slopes of the positions ``arc`` (warm-started within it), and its first M.

    Every process runs the kinematics from the first position (the rigid solution continues
    from one position to the next, so every arc sees the serial run's branch) and the model's
    checks at the first position, as the serial run does.
    """
    out: list[_Position] = []
    first_M: Any = None
    prev_shapes: NDArray[np.float64] | None = None
    older_shapes: NDArray[np.float64] | None = None
    finite = 0
    for k in range(arc.stop):
        tk = time.perf_counter()
        state = next(states)
        tm = time.perf_counter()
        kin_seconds = tm - tk
        if k == 0:
            # the model's checks once (massless DOFs do not change when the bodies turn)
            first = configure(scene, math.radians(float(angles[0])), state)
            checked = first.matrices(check=True)
            finite = checked.n - checked.massless_dofs
            tm = time.perf_counter()
        if k < arc.start:
            continue
        mats = model.at(state)
        # without the pattern's explicit zeros (entries that vanish at this position): they
        # mislead SuperLU's pivoting (10x the fill at 1e4 DOFs, solvers.time.varying._factor)
        K, M = mats.K.copy(), mats.M.copy()
        K.eliminate_zeros()
        M.eliminate_zeros()
        p = min(count + guard, finite)
        if p < count:
            raise InputError(
                f"{scene.file}: count {count} exceeds the {finite} finite modes of the model"
            )
        te = time.perf_counter()
        model_seconds = te - tm
        start = None
        if warm_start and prev_shapes is not None:
            start = _predicted_start(prev_shapes, older_shapes, M)
        # the parametric model's K and M are sums of symmetric pieces (symmetric to rounding,
        # tests/test_sweep.py), so solve_modes' symmetry check could not fail: skipped
        modes = solve_modes(
            K, M, p, solver=solver, tolerance=tolerance, start=start, seed=rng,
            check_symmetry=False,
        )  # fmt: skip
        td = time.perf_counter()
        shapes = np.asarray(modes.shapes)
        deriv = model.derivatives(state)
        slope = frequency_slopes(modes.eigenvalues, shapes, deriv.K, deriv.M)
        model_seconds += time.perf_counter() - td
        link = None if prev_shapes is None else mac(prev_shapes, shapes, M)  # (p, p)
        if k == arc.start:
            first_M = M
        older_shapes, prev_shapes = prev_shapes, shapes
        cert = modes.certificate
        out.append(
            _Position(
                frequencies_hz=np.asarray(modes.frequencies_hz),
                slopes=np.asarray(slope),
                shapes=shapes,
                link=link,
                iterations=int(cert.iterations),
                eigen_seconds=cert.seconds + cert.certify_seconds,
                model_seconds=model_seconds,
                kinematics_seconds=kin_seconds,
                max_residual=float(cert.max_relative_residual),
                sturm_ok=bool(cert.sturm_ok),
            )
        )
        if progress is not None:
            progress(k + 1, arc.stop)
    return out, first_M


def _track(
    scene: Scene,
    angles: NDArray[np.float64],
    solved: list[_Position],
    count: int,
    solver: SolverName,
    warm_start: bool,
    t0: float,
) -> SweepResult:
    """The tracked curves, their events and the certificates of every position, in order."""
    n_ang = len(angles)
    tracked = np.full((n_ang, count), np.nan)
    sorted_f = np.full((n_ang, count), np.nan)
    slopes = np.full((n_ang, count), np.nan)
    track_mac = np.ones(n_ang)
    order = np.zeros((n_ang, count), dtype=np.int64)
    track_index = np.arange(count)  # current sorted index of each tracked curve
    history: list[NDArray[np.float64]] = []  # per angle: shapes of tracked curves
    for k, pos in enumerate(solved):
        if k > 0:
            assert pos.link is not None
            m = pos.link[track_index]  # (count, p): the tracked curves' shapes against these
            rows, cols = scipy.optimize.linear_sum_assignment(-m)
            track_index = cols[np.argsort(rows)]
            track_mac[k] = float(m[np.arange(count), track_index].min())
        order[k] = track_index
        tracked[k] = pos.frequencies_hz[track_index]
        slopes[k] = pos.slopes[track_index]
        sorted_f[k] = pos.frequencies_hz[:count]
        history.append(pos.shapes[:, track_index])

    events = _events(angles, tracked, history)
    return SweepResult(
        angles_deg=frozen(angles),
        frequencies_hz=frozen(tracked),
        sorted_frequencies_hz=frozen(sorted_f),
        track_order=frozen(order, dtype=np.int64),
        track_mac=frozen(track_mac),
        events=events,
        slopes_hz_per_deg=frozen(slopes),
        iterations=frozen([p.iterations for p in solved], dtype=np.int64),
        eigen_seconds=frozen([p.eigen_seconds for p in solved]),
        model_seconds=frozen([p.model_seconds for p in solved]),
        kinematics_seconds=frozen([p.kinematics_seconds for p in solved]),
        max_residual=frozen([p.max_residual for p in solved]),
        sturm_ok=frozen([p.sturm_ok for p in solved], dtype=bool),
        seconds=time.perf_counter() - t0,
        solver=solver,
        warm_start=warm_start,
        assumptions=f"{scene.model.describe()}; {scene.damping.describe()}",
    )


def _predicted_start(
    prev: NDArray[np.float64], older: NDArray[np.float64] | None, M: Any
) -> NDArray[np.float64]:
    """Start vectors of the next position's iteration: the secant predictor of each mode.

    Each of the previous position's modes ``a`` is matched (optimal assignment on the
    mass-weighted MAC) with a mode ``b`` of the position before; where they are one mode
    (MAC ≥ ``CROSSING_MAC``) the start is ``2a − b`` (``b`` signed like ``a``): the shape
    extrapolated to the next position (an error O(Δθ²) instead of O(Δθ)); elsewhere ``a``.
    The subspace iteration converges from any start, so a poor prediction costs iterations,
    never accuracy (every solution is certified).
    """
    if older is None or older.shape != prev.shape:
        return prev
    cross = prev.T @ np.asarray(M @ older)  # (p, p): a_iᵀ M b_j, M-normalised shapes
    rows, cols = scipy.optimize.linear_sum_assignment(-np.abs(cross))
    c = cross[rows, cols]
    out = prev.copy()
    same = c**2 >= CROSSING_MAC
    out[:, rows[same]] = 2.0 * prev[:, rows[same]] - older[:, cols[same]] * np.sign(c[same])
    return out


def _events(
    angles: NDArray[np.float64], f: NDArray[np.float64], shapes: list[NDArray[np.float64]]
) -> tuple[SweepEvent, ...]:
    """Crossings (order swaps of tracked curves) and veerings (near-misses with shape exchange)."""
    events: list[SweepEvent] = []
    n_ang, count = f.shape
    for a in range(count):
        for b in range(a + 1, count):
            d = f[:, a] - f[:, b]
            for k in range(n_ang - 1):
                if d[k] == 0.0 or np.sign(d[k]) != np.sign(d[k + 1]):
                    # linear interpolation of the crossing angle
                    s = d[k] / (d[k] - d[k + 1]) if d[k] != d[k + 1] else 0.0
                    ang = float(angles[k] + s * (angles[k + 1] - angles[k]))
                    freq = float(f[k, a] + s * (f[k + 1, a] - f[k, a]))
                    events.append(SweepEvent("crossing", (a + 1, b + 1), ang, freq))
            gap = np.abs(d) / (0.5 * (f[:, a] + f[:, b]))
            for k in range(1, n_ang - 1):
                if gap[k] < VEERING_GAP and gap[k] <= gap[k - 1] and gap[k] <= gap[k + 1]:
                    own = np.abs(np.sum(shapes[k - 1][:, a] * shapes[k + 1][:, a]))
                    norm = np.linalg.norm(shapes[k - 1][:, a]) * np.linalg.norm(shapes[k + 1][:, a])
                    if norm > 0 and (own / norm) ** 2 < VEERING_MAC:
                        freq = float(0.5 * (f[k, a] + f[k, b]))
                        events.append(SweepEvent("veering", (a + 1, b + 1), float(angles[k]), freq))
    events.sort(key=lambda e: (e.angle_deg, e.modes))
    return tuple(events)
