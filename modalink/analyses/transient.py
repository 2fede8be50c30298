"""``[analysis.transient]`` and ``modalink simulate``: the direct, modal or reduced path in time.

Fixed structures use the integrators of :mod:`modalink.solvers.time` on constant matrices.
A mechanism is integrated as the paper does (kineto-elastodynamics): at every time step the
rigid-body kinematics is solved at θ(t), the elastic model rebuilt at that configuration and
loaded by gravity and the rigid-body inertia forces, and the elastic displacements relative to
the rigid motion advanced (:mod:`modalink.solvers.time.varying`). The reduced path integrates
the same equations projected on a reduced basis (:mod:`modalink.reduction`, docs/theory.md §9).

Damping: ``ratios`` damping is Rayleigh damping fitted once, to the modes of the scene at θ0
(the reconstruction's choice, docs/paper-model.md §2.4); ``modal`` damping is classical modal
damping, with its equivalent full C on the direct path.

Initial state: a fixed structure starts at rest (U0 = 0, U̇0 = 0); a mechanism starts in static
equilibrium under its θ0 load (U0 = K⁻¹R0, U̇0 = 0), which avoids the start-up transient of a
suddenly applied inertia load. Both can be chosen with ``initial``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from modalink.analyses._entry import in_scene, require_choice, require_scene
from modalink.analyses.loads import LoadRecorder, load_recovery
from modalink.analyses.stresses import PeakStresses, StressHistory, StressRecovery
from modalink.assembly.configuration import Configuration, SystemMatrices, configure
from modalink.assembly.parametric import parametric_model
from modalink.exceptions import InputError, SceneError
from modalink.limits import check_limit
from modalink.scene.types import OutputRequest, Scene, TransientAnalysis
from modalink.solvers.eigen import solve_modes
from modalink.solvers.threads import small_model_threads
from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    ModalSuperposition,
    Newmark,
    initial_acceleration,
    modal_damping_matrix,
    rayleigh_from_ratios,
)
from modalink.solvers.time.newmark import NewmarkConstants, NewmarkFamily
from modalink.solvers.time.varying import (
    DENSE_MAX_DOFS,
    ModalBasis,
    StepMatrices,
    dense_step_modes,
    direct_varying,
    modal_varying,
)
from modalink.vocabulary import PATHS, FloatArray, PathName, frozen, json_float

__all__ = ["DampingModel", "SimulationResult", "damping_model", "integrator_from", "simulate"]

Path = PathName


@dataclass(frozen=True)
class DampingModel:
    """The damping actually used: Rayleigh coefficients or one modal ratio."""

    kind: Literal["none", "rayleigh", "modal"]
    alpha: float = 0.0
    beta: float = 0.0
    xi: float = 0.0
    description: str = "no damping"

    def coefficients(self) -> tuple[float, float] | None:
        """``(alpha, beta)`` of ``C = alpha M + beta K``; ``None`` without damping.

        Raises
        ------
        InputError
            For modal damping (it has no such coefficients).
        """
        if self.kind == "none":
            return None
        if self.kind == "rayleigh":
            return (self.alpha, self.beta)
        raise InputError(
            f"damping: {self.description}: the reduced path needs Rayleigh damping "
            "(rayleigh or ratios) or none; modal damping needs the full model's modes"
        )

    def matrix(self, K: sp.csr_matrix, M: sp.csr_matrix) -> sp.csr_matrix | None:
        """C for the direct path (``None`` for the modal kind: it needs the modes)."""
        if self.kind == "none":
            return None
        if self.kind == "rayleigh":
            return (self.alpha * M + self.beta * K).tocsr()
        return None

    def ratios(self, omegas: NDArray[np.float64]) -> NDArray[np.float64]:
        """Damping ratio of each mode."""
        w = np.asarray(omegas, dtype=float)
        if self.kind == "rayleigh":
            return self.alpha / (2.0 * w) + self.beta * w / 2.0
        return np.full_like(w, self.xi)


def damping_model(scene: Scene) -> DampingModel:
    """Resolve the scene's damping into Rayleigh coefficients or a modal ratio.

    ``ratios`` damping is fitted to the requested modes of the model at θ0.
    """
    d = scene.damping
    if d.kind == "none":
        return DampingModel("none")
    if d.kind == "rayleigh":
        if d.alpha != 0.0 or d.beta != 0.0:
            mats = configure(scene, None).matrices()
            with np.errstate(all="ignore"):
                c_max = abs(d.alpha) * abs(mats.M).max() + abs(d.beta) * abs(mats.K).max()
            if not math.isfinite(float(c_max)):
                raise SceneError(
                    scene.file,
                    "damping.rayleigh",
                    f"alpha = {d.alpha!r}, beta = {d.beta!r} give a damping matrix "
                    "C = alpha M + beta K with non-finite entries",
                )
        return DampingModel("rayleigh", alpha=d.alpha, beta=d.beta, description=d.describe())
    if d.kind == "modal":
        return DampingModel("modal", xi=d.xi[0], description=d.describe())
    mats = configure(scene, None).matrices()
    top = max(d.modes)
    modes = solve_modes(mats.K, mats.M, top, solver="subspace" if mats.n > 200 else "dense")
    w = np.sqrt(np.asarray(modes.eigenvalues))
    i, j = d.modes[0] - 1, d.modes[1] - 1
    alpha, beta = rayleigh_from_ratios(float(w[i]), float(w[j]), d.xi[0], d.xi[1])
    text = (
        f"{d.describe()} at theta0 ({w[i] / (2 * math.pi):.4g} Hz and "
        f"{w[j] / (2 * math.pi):.4g} Hz): C = {alpha:.6g} M + {beta:.6g} K"
    )
    return DampingModel("rayleigh", alpha=alpha, beta=beta, description=text)


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of the requested outputs (elastic displacements).

    Attributes
    ----------
    path
        ``"direct"``, ``"modal"`` or ``"reduced"``.
    integrator
        Integrator name; ``parameters`` its parameters.
    dt
        Time step.
    time
        ``(n_steps + 1,)`` times from 0.
    series
        ``"node.dof"`` -> ``(n_steps + 1,)`` elastic displacement (relative to the rigid
        motion for a mechanism).
    seconds
        Wall time of the integration.
    modes
        Modes used by the modal path (0 for the direct path).
    static_correction, modal_integration
        Modal-path options.
    assumptions, damping
        Model assumptions and damping, in words.
    timings
        Seconds per phase where measured.
    basis
        The reduced path's basis (``method``, ``size``, ``offline_seconds`` and what the
        method reports of itself), else ``None``.
    online_seconds
        The reduced path's integration time (``seconds`` less the offline basis), else ``None``.
    error_indicator
        The reduced path's a-posteriori error indicator (docs/theory.md), else ``None``.
    warnings
        What the run flags (e.g. an error indicator above its tolerance); empty when silent.
    drive_torque
        With ``forces = true`` on a mechanism: ``(n_steps + 1,)`` the moment about the drive
        axis that the drive applies to its second body (N m), else ``None``.
    joint_forces
        With ``forces = true``: joint name -> ``(n_steps + 1, 3)`` force on the joint's second
        body from its first, global axes (N), else ``None``.
    peak_stress_pa
        With ``forces = true``: element id -> the largest extreme-fibre ``|σ|`` over the run
        (elements of a ``generic`` section, which has no fibres, are left out).
    stress_peaks, stress_history
        With ``forces = true``: where and when each element's peak stress occurs (piece, end,
        fibre, step, crank angle) and every step's stresses (the files of ``simulate -o``).
    joint_moments
        With ``forces = true``: joint name -> ``(n_steps + 1, 3)`` moment on the joint's second
        body (N m, global axes; about a released hinge axis it vanishes), else ``None``.
    rigid_drive_torque
        With ``forces = true`` and a locked drive: the drive torque of the rigid mechanism by
        the power balance (:mod:`modalink.validation.power`), else ``None``.
    """

    path: Path
    integrator: str
    parameters: dict[str, Any]
    dt: float
    time: NDArray[np.float64]
    series: dict[str, NDArray[np.float64]]
    seconds: float
    modes: int
    static_correction: bool
    modal_integration: str
    assumptions: str
    damping: str
    initial: str
    timings: dict[str, float]
    basis: dict[str, Any] | None = None
    online_seconds: float | None = None
    error_indicator: float | None = None
    warnings: tuple[str, ...] = ()
    drive_torque: NDArray[np.float64] | None = None
    joint_forces: dict[str, NDArray[np.float64]] | None = None
    peak_stress_pa: dict[int, float] | None = None
    stress_peaks: PeakStresses | None = None
    stress_history: StressHistory | None = None
    joint_moments: dict[str, NDArray[np.float64]] | None = None
    rigid_drive_torque: NDArray[np.float64] | None = None

    def to_json(self) -> dict[str, Any]:
        """The ``modalink simulate --json`` document (docs/cli.md §2.4)."""
        doc = {
            "path": self.path,
            "integrator": self.integrator,
            "dt": self.dt,
            "time": self.time.tolist(),
            "series": {k: v.tolist() for k, v in self.series.items()},
            "seconds": self.seconds,
            "parameters": self.parameters,
            "modes": self.modes,
            "static_correction": self.static_correction,
            "modal_integration": self.modal_integration,
            "assumptions": self.assumptions,
            "damping": self.damping,
            "initial": self.initial,
            "timings": self.timings,
        }
        if self.basis is not None:
            doc["basis"] = dict(self.basis)
        if self.online_seconds is not None:
            doc["online_seconds"] = self.online_seconds
        if self.error_indicator is not None:
            doc["error_indicator"] = json_float(self.error_indicator)
        if self.warnings:
            doc["warnings"] = list(self.warnings)
        if self.drive_torque is not None:
            doc["drive_torque"] = self.drive_torque.tolist()
        if self.joint_forces is not None:
            doc["joint_forces"] = {k: v.tolist() for k, v in self.joint_forces.items()}
        if self.peak_stress_pa is not None:
            doc["peak_stress_pa"] = {str(k): v for k, v in self.peak_stress_pa.items()}
        if self.joint_moments is not None:
            doc["joint_moments"] = {k: v.tolist() for k, v in self.joint_moments.items()}
        if self.rigid_drive_torque is not None:
            doc["rigid_drive_torque"] = self.rigid_drive_torque.tolist()
        return doc

    def to_text(self) -> str:
        """A short human summary: per series its extreme values."""
        lines = [
            f"{self.path} path, {self.integrator} {self.parameters}, dt = {self.dt:g} s, "
            f"{len(self.time) - 1} steps to t = {self.time[-1]:.6g} s, {self.seconds:.2f} s"
            + (f", {self.modes} modes" if self.path == "modal" else ""),
            f"  model: {self.assumptions}; damping: {self.damping}; start: {self.initial}",
        ]
        if self.basis is not None:
            lines.append(
                f"  basis: {self.basis.get('method')}, size {self.basis.get('size')}; offline "
                f"{float(self.basis.get('offline_seconds', 0.0)):.2f} s, online "
                f"{self.online_seconds or 0.0:.2f} s; error indicator "
                f"{self.error_indicator if self.error_indicator is not None else math.nan:.3g}"
            )
        lines += [f"  warning: {w}" for w in self.warnings]
        lines += [
            f"  {'output':>10}  {'min':>13}  {'max':>13}  {'final':>13}",
        ]
        for key, values in self.series.items():
            lines.append(
                f"  {key:>10}  {values.min():>13.5e}  {values.max():>13.5e}  {values[-1]:>13.5e}"
            )
        return "\n".join(lines)


def _steps(scene: Scene, req: TransientAnalysis) -> int:
    if req.duration is not None:
        total = req.duration
    else:
        assert scene.mechanism is not None
        assert req.revolutions is not None
        total = req.revolutions * 2.0 * math.pi / abs(scene.mechanism.drive.omega)
    check_limit(
        "steps",
        total / req.dt,
        file=scene.file,
        key="analysis.transient.dt",
        detail=f"duration {total:g} s / dt {req.dt:g} s",
    )
    n = int(round(total / req.dt))
    if n < 1:
        raise InputError(f"{scene.file}: analysis.transient: duration {total:g} s is below dt")
    return n


def _selector(
    config: Configuration, mats: SystemMatrices, outputs: tuple[OutputRequest, ...]
) -> tuple[sp.csr_matrix, list[str]]:
    rows: list[sp.csr_matrix] = []
    names: list[str] = []
    for req in outputs:
        for dof in req.dofs:
            rows.append(mats.selector(req.node, dof))
            names.append(f"{req.node}.{dof}")
    if not rows:
        raise InputError(
            f"{config.scene.file}: analysis.transient.outputs: no outputs requested; add "
            'outputs = [ { node = N, dofs = ["ux"] } ]'
        )
    return sp.vstack(rows).tocsr(), names


def integrator_from(req: TransientAnalysis) -> NewmarkFamily:
    """The direct-path integrator a ``[analysis.transient]`` request asks for."""
    if req.integrator == "newmark":
        return Newmark(beta=req.beta, gamma=req.gamma)
    if req.integrator == "hht":
        return HHT(req.alpha)
    if req.integrator == "generalized-alpha":
        return GeneralizedAlpha(req.rho_inf)
    return CentralDifference()


def _modal_count(req: TransientAnalysis, finite: int, file: str) -> int:
    count = req.modal.count
    if count == "all":
        return finite
    if count > finite:
        raise InputError(
            f"{file}: analysis.transient.modal.count: {count} modes asked, the model has "
            f"{finite} finite modes"
        )
    return count


def _modes(
    K: sp.csr_matrix, M: sp.csr_matrix, count: int, start: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n = K.shape[0]
    solver: Literal["dense", "subspace"] = "dense" if (n <= 600 or count > n // 3) else "subspace"
    modes = solve_modes(K, M, count, solver=solver, start=start if solver == "subspace" else None)
    return np.asarray(modes.shapes), np.sqrt(np.asarray(modes.eigenvalues))


def simulate(
    scene: Scene,
    path: Path | None = None,
    *,
    request: TransientAnalysis | None = None,
    initial: Literal["rest", "static"] | None = None,
    assembly: Literal["parametric", "per-step"] = "parametric",
) -> SimulationResult:
    """Integrate the scene's transient by the direct, the modal or the reduced path.

    Parameters
    ----------
    scene
        The scene; its ``[analysis.transient]`` gives dt, duration, integrator and outputs.
    path
        ``"direct"``, ``"modal"`` or ``"reduced"`` (a mechanism only: the Galerkin-projected
        equations on the basis of ``[analysis.transient] reduced``, docs/theory.md §9; default:
        the first of the scene's ``paths``).
    request
        Overrides the scene's ``[analysis.transient]`` (e.g. another dt or modal count).
    initial
        ``"rest"`` or ``"static"`` (default: rest for a fixed structure, static equilibrium
        under the θ0 load for a mechanism).
    assembly
        How a mechanism's model is built at each step: ``"parametric"`` (default: the
        :mod:`~modalink.assembly.parametric` model, K̂ by dense Cholesky for small models) or
        ``"per-step"`` (``scene.at(θ).matrices()`` and SuperLU at every step, as before; the
        reference of the tests). The reduced path always projects the parametrised model.

    Returns
    -------
    SimulationResult
    """
    fn = "simulate"
    require_scene(fn, scene)
    if request is not None and not isinstance(request, TransientAnalysis):
        raise InputError(
            f"{fn}: request: expected a TransientAnalysis or None, got {request!r} "
            f"({type(request).__name__})"
        )
    req = request if request is not None else scene.analysis.transient
    if req is None:
        raise InputError(f"{scene.file}: simulate needs an [analysis.transient] table")
    chosen: Path = path if path is not None else req.paths[0]
    if chosen not in PATHS:
        raise InputError(f"{fn}: path: expected 'direct', 'modal' or 'reduced', got {chosen!r}")
    if chosen == "reduced" and scene.mechanism is None:
        raise InputError(
            f"{scene.file}: path 'reduced': the reduced path reduces a moving mechanism; a fixed "
            "structure's reduced model is the 'modal' path"
        )
    if initial is not None:
        require_choice(fn, "initial", initial, ("rest", "static"))
    require_choice(fn, "assembly", assembly, ("parametric", "per-step"))
    start_kind = initial or ("static" if scene.mechanism is not None else "rest")
    n_steps = _steps(scene, req)
    n_series = sum(len(o.dofs) for o in req.outputs)
    check_limit(
        "memory_bytes",
        8.0 * (n_steps + 1) * (n_series + 1),
        file=scene.file,
        key="analysis.transient.outputs",
        detail=f"{n_steps + 1} steps x {n_series} series and the time column of 8 B",
    )
    with in_scene(scene, "analysis.transient"):
        return _simulate(scene, req, chosen, start_kind, n_steps, assembly)


def _simulate(
    scene: Scene,
    req: TransientAnalysis,
    chosen: Path,
    start_kind: str,
    n_steps: int,
    assembly: Literal["parametric", "per-step"],
) -> SimulationResult:
    damping = damping_model(scene)
    # with forces = true: drive_torque, joint_forces, peak_stress_pa, ... (analyses/loads.py,
    # analyses/stresses.py), filled by _moving / _reduced_path; the reduced path's fields
    loads: dict[str, Any] = {}
    extras: dict[str, Any] = {}
    config0 = configure(scene, None)
    if req.forces and scene.mechanism is not None:
        check_limit(
            "memory_bytes",
            8.0 * (n_steps + 1) * (config0.mesh.n_elements + 6 * len(scene.mechanism.joints)),
            file=scene.file,
            key="analysis.transient.forces",
            detail=f"{n_steps + 1} steps x ({config0.mesh.n_elements} element stresses and the "
            "joint forces) of 8 B",
        )
    mats0 = config0.matrices()
    S, names = _selector(config0, mats0, req.outputs)
    with small_model_threads(mats0.n):
        if scene.mechanism is None:
            hist_t, hist_u, seconds, modes_used, params, timings = _fixed(
                config0, mats0, req, chosen, damping, S, n_steps, start_kind
            )
            exact = chosen == "modal" and req.modal.integration == "exact"
            integrator = "exact" if exact else req.integrator
        elif chosen == "reduced":
            (hist_t, hist_u, seconds, modes_used, params, timings), extras = _reduced_path(
                scene, config0, mats0, req, damping, S, n_steps, start_kind, loads
            )
            integrator = req.integrator
        else:
            hist_t, hist_u, seconds, modes_used, params, timings = _moving(
                scene, config0, mats0, req, chosen, damping, S, n_steps, start_kind, assembly,
                loads,
            )  # fmt: skip
            integrator = req.integrator  # both paths of a mechanism use the chosen method
    series = {}
    for k, name in enumerate(names):
        series[name] = frozen(hist_u[:, k])
    t = frozen(hist_t)
    return SimulationResult(
        path=chosen,
        integrator=integrator,
        parameters=params,
        dt=req.dt,
        time=t,
        series=series,
        seconds=seconds,
        modes=modes_used,
        static_correction=req.modal.static_correction if chosen == "modal" else False,
        modal_integration=req.modal.integration if chosen == "modal" else "",
        assumptions=scene.model.describe(),
        damping=damping.description,
        initial=start_kind,
        timings=timings,
        drive_torque=loads.get("drive_torque"),
        joint_forces=loads.get("joint_forces"),
        joint_moments=loads.get("joint_moments"),
        rigid_drive_torque=loads.get("rigid_drive_torque"),
        peak_stress_pa=loads.get("peak_stress_pa"),
        stress_peaks=loads.get("stress_peaks"),
        stress_history=loads.get("stress_history"),
        warnings=tuple(loads.get("warnings", ())) + tuple(extras.pop("warnings", ())),
        **extras,
    )


class _Forces:
    """``forces = true``: joint forces, drive torque and peak stresses, fed by ``observe``.

    The loads come from :mod:`modalink.analyses.loads`, the stresses from
    :mod:`modalink.analyses.stresses`; both read the full-space state ``(U, U̇, Ü)`` of each
    step and its kinematic state ``state_at(t)``.
    """

    def __init__(
        self,
        scene: Scene,
        model: Any,
        damping: DampingModel,
        n_steps: int,
        state_at: Callable[[float], Any],
    ) -> None:
        rayleigh = None if damping.kind == "modal" else (damping.alpha, damping.beta)
        self.loads = LoadRecorder(load_recovery(scene, model, rayleigh), state_at, n_steps)
        self.stresses = StressRecovery.for_mechanism(model).tracker(record=True)
        self.state_at = state_at

    def __call__(self, step: int, t: float, u: FloatArray, v: FloatArray, a: FloatArray) -> None:
        self.loads(step, t, u, v, a)
        self.stresses.observe(step, t, u, self.state_at(t))

    def results(self) -> dict[str, Any]:
        out = dict(self.loads.results())
        # elements of a "generic" section have no fibres, hence no stress: left out
        peaks = self.stresses.peaks()
        per_element = peaks.per_scene_element()
        out["peak_stress_pa"] = {e: v for e, v in per_element.items() if v is not None}
        out["stress_peaks"] = peaks
        out["stress_history"] = self.stresses.history()
        if self.loads.recovery.note:
            out["warnings"] = (self.loads.recovery.note,)
        return out


def _state_at(kin: Any, t: float, last: Any) -> Any:
    """The stepper's last kinematic state if it is the one at ``t``, else a new solve."""
    return last if last.theta == kin.drive.theta(t) else kin.at_time(t, last)


def _initial_state(K: sp.csr_matrix, R0: NDArray[np.float64], kind: str) -> NDArray[np.float64]:
    if kind == "rest":
        return np.zeros(K.shape[0])
    return np.asarray(spla.splu(sp.csc_matrix(K)).solve(R0))


def _fixed(
    config: Configuration,
    mats: SystemMatrices,
    req: TransientAnalysis,
    path: Path,
    damping: DampingModel,
    S: sp.csr_matrix,
    n_steps: int,
    start_kind: str,
) -> tuple[Any, Any, float, int, dict[str, Any], dict[str, float]]:
    K, M = mats.K, mats.M

    def load(t: float) -> NDArray[np.float64]:
        return config.load_vector(mats, t)

    u0 = _initial_state(K, load(0.0), start_kind)
    v0 = np.zeros(mats.n)
    finite = mats.n - mats.massless_dofs
    if path == "direct":
        C = damping.matrix(K, M)
        if damping.kind == "modal":
            phi, w = _modes(K, M, finite, None)
            C = modal_damping_matrix(M, phi, w, damping.xi)
        integrator = integrator_from(req)
        system = LinearSystem(K=K, M=M, C=C, load=load)
        hist = integrator.solve(system, u0, v0, req.dt, n_steps, outputs=S)
        return hist.t, hist.u, hist.seconds, 0, dict(hist.parameters), {}
    count = _modal_count(req, finite, config.scene.file)
    t0 = time.perf_counter()
    phi, w = _modes(K, M, count, None)
    t_modes = time.perf_counter() - t0
    stepper = integrator_from(req)  # the modal equations step with the chosen integrator
    modal = ModalSuperposition(
        phi,
        w,
        damping.ratios(w),
        integration=req.modal.integration,
        static_correction=req.modal.static_correction,
        newmark=stepper,
    )
    system = LinearSystem(K=K, M=M, C=None, load=load)
    hist = modal.solve(system, u0, v0, req.dt, n_steps, outputs=S)
    params = dict(stepper.parameters())
    return hist.t, hist.u, hist.seconds + t_modes, count, params, {"modes": t_modes}


def _moving(
    scene: Scene,
    config0: Configuration,
    mats0: SystemMatrices,
    req: TransientAnalysis,
    path: Path,
    damping: DampingModel,
    S: sp.csr_matrix,
    n_steps: int,
    start_kind: str,
    assembly: Literal["parametric", "per-step"] = "parametric",
    loads: dict[str, Any] | None = None,
) -> tuple[Any, Any, float, int, dict[str, Any], dict[str, float]]:
    from modalink.kinematics import MechanismSolver

    if req.integrator == "central-difference":
        raise InputError(
            f"{scene.file}: analysis.transient.integrator: {req.integrator!r} is explicit and "
            "only conditionally stable, which the moving-mechanism stepper does not support; "
            "use 'newmark', 'hht' or 'generalized-alpha'"
        )
    integrator = integrator_from(req)
    beta, gamma = integrator.beta, integrator.gamma
    alpha_m, alpha_f = integrator.alpha_m, integrator.alpha_f
    kin = MechanismSolver(scene)
    previous: list[Any] = [config0.kinematic_state]
    finite = mats0.n - mats0.massless_dofs
    count = _modal_count(req, finite, scene.file) if path == "modal" else finite
    kin_seconds = [0.0]
    model = parametric_model(scene) if assembly == "parametric" else None
    # small models: dense K, M, C (the direct step's Cholesky; the modal step's LAPACK modes
    # and the static correction's Cholesky)
    dense = mats0.n <= DENSE_MAX_DOFS and (path == "direct" or not mats0.massless_dofs)

    def system_at(t: float) -> StepMatrices:
        t0 = time.perf_counter()
        state = kin.at_time(t, previous[-1])
        previous[-1] = state
        kin_seconds[0] += time.perf_counter() - t0
        if model is None:
            config = configure(scene, state.theta, state)
            mats = config.matrices(check=False)
            C = damping.matrix(mats.K, mats.M)
            if damping.kind == "modal" and path == "direct":
                phi, w = _modes(mats.K, mats.M, finite, None)
                C = modal_damping_matrix(mats.M, phi, w, damping.xi)
            return StepMatrices(K=mats.K, M=mats.M, C=C, R=config.load_vector(mats, t))
        pm = model.at(state, t)
        if damping.kind == "modal" and path == "direct":
            K, M = pm.K, pm.M
            phi, w = _modes(K, M, finite, None)
            return StepMatrices(K=K, M=M, C=modal_damping_matrix(M, phi, w, damping.xi), R=pm.R)
        cd = damping.alpha * pm.m_data + damping.beta * pm.k_data
        pat = pm.pattern
        if dense:
            C_d = pat.dense(cd) if damping.kind == "rayleigh" else None
            return StepMatrices(K=pat.dense(pm.k_data), M=pat.dense(pm.m_data), C=C_d, R=pm.R)
        C_s = pat.csr(cd) if damping.kind == "rayleigh" else None
        if path == "direct":
            return StepMatrices(K=pm.K, M=pm.M, C=C_s, R=pm.R)
        # the eigen solvers get K and M without the pattern's explicit zeros (they mislead
        # SuperLU's pivoting, see solvers.time.varying._factor)
        K_m, M_m = pm.K.copy(), pm.M.copy()
        K_m.eliminate_zeros()
        M_m.eliminate_zeros()
        return StepMatrices(K=K_m, M=M_m, C=C_s, R=pm.R)

    R0 = config0.load_vector(mats0, 0.0)
    u0 = _initial_state(mats0.K, R0, start_kind)
    v0 = np.zeros(mats0.n)
    C0 = damping.matrix(mats0.K, mats0.M)
    a0 = initial_acceleration(LinearSystem(K=mats0.K, M=mats0.M, C=C0, load=lambda t: R0), u0, v0)
    params = dict(integrator.parameters())
    recorder = None
    if req.forces and loads is not None:
        recorder = _Forces(
            scene, model or parametric_model(scene), damping, n_steps,
            lambda t: _state_at(kin, t, previous[-1]),
        )  # fmt: skip
    if path == "direct":
        hist = direct_varying(
            system_at, u0, v0, a0, req.dt, n_steps, S, beta, gamma,
            alpha_m=alpha_m, alpha_f=alpha_f, r0=R0,
            dense_below=DENSE_MAX_DOFS if model is not None else 0, observe=recorder,
        )  # fmt: skip
        modes_used = 0
    else:
        if req.modal.integration != "newmark":
            raise InputError(
                f"{scene.file}: analysis.transient.modal.integration: 'exact' modal "
                "integration is for fixed structures; a moving mechanism uses 'newmark'"
            )

        def modes_at(m: StepMatrices, prev: ModalBasis | None) -> ModalBasis:
            quick = dense_step_modes(m.K, m.M, count) if isinstance(m.K, np.ndarray) else None
            if quick is None:
                K_s, M_s = (sp.csr_matrix(x) for x in (m.K, m.M))
                phi, w = _modes(K_s, M_s, count, None if prev is None else prev.shapes)
            else:
                phi, w = quick
            return ModalBasis(shapes=phi, omegas=w, xi=damping.ratios(w))

        hist = modal_varying(
            system_at, modes_at, u0, v0, a0, req.dt, n_steps, S, beta, gamma,
            static_correction=req.modal.static_correction,
            alpha_m=alpha_m, alpha_f=alpha_f, r0=R0,
            dense_below=DENSE_MAX_DOFS if dense else 0, observe=recorder,
        )  # fmt: skip
        modes_used = hist.modes_used
    if recorder is not None and loads is not None:
        loads.update(recorder.results())
    timings = dict(hist.timings)
    timings["kinematics"] = kin_seconds[0]
    timings["matrices"] = timings.get("matrices", 0.0) - kin_seconds[0]
    return hist.t, hist.u, hist.seconds, modes_used, params, timings


def _reduced_path(
    scene: Scene,
    config0: Configuration,
    mats0: SystemMatrices,
    req: TransientAnalysis,
    damping: DampingModel,
    S: sp.csr_matrix,
    n_steps: int,
    start_kind: str,
    loads: dict[str, Any] | None = None,
) -> tuple[tuple[Any, Any, float, int, dict[str, Any], dict[str, float]], dict[str, Any]]:
    """The reduced path of a mechanism (docs/theory.md §9): offline model, online r × r steps.

    Returns the history tuple of :func:`_moving` and the result's reduced-path fields
    (``basis``, ``online_seconds``, ``error_indicator``, ``warnings``).
    """
    from modalink.kinematics import MechanismSolver
    from modalink.reduction import reduced_model
    from modalink.reduction.indicator import (
        BalanceState,
        indicator_steps,
        residual_displacement,
    )

    if req.integrator == "central-difference":
        raise InputError(
            f"{scene.file}: analysis.transient.integrator: {req.integrator!r} is explicit and "
            "only conditionally stable, which the moving-mechanism stepper does not support; "
            "use 'newmark', 'hht' or 'generalized-alpha'"
        )
    try:
        rayleigh = damping.coefficients()
    except InputError as exc:
        raise InputError(f"{scene.file}: {exc}") from None
    start = time.perf_counter()
    model = parametric_model(scene)
    rm = reduced_model(scene, req.reduced, model, rayleigh=rayleigh)
    offline = time.perf_counter() - start
    integrator = integrator_from(req)
    beta, gamma = integrator.beta, integrator.gamma
    alpha_m, alpha_f = integrator.alpha_m, integrator.alpha_f
    kin = MechanismSolver(scene)
    state0 = config0.kinematic_state
    assert state0 is not None
    states: list[Any] = [state0, state0]  # [previous step's, current]
    kin_seconds = [0.0]

    def system_at(t: float) -> StepMatrices:
        t0 = time.perf_counter()
        state = kin.at_time(t, states[-1])
        states[0], states[1] = states[1], state
        kin_seconds[0] += time.perf_counter() - t0
        return rm.at(state, t)

    V0 = rm.basis(state0)
    r = V0.shape[1]
    m0 = rm.at(state0, 0.0)
    q0 = np.zeros(r) if start_kind == "rest" else _dense_or_sparse_solve(m0.K, m0.R)
    v0 = np.zeros(r)
    rhs = m0.R - m0.K @ q0
    a0 = _dense_or_sparse_solve(m0.M, rhs)
    # a basis that turns with the configuration has a transfer (Craig–Bampton); the cycle
    # basis has none
    varying = rm.transfer(state0, state0) is not None
    S_dense = S.toarray()
    # the indicator at sampled steps, from the full model at the reduced states (and the
    # outputs S V(θ) q when the basis turns with the configuration)
    sampled = indicator_steps(n_steps)
    newmark = NewmarkConstants.of(beta, gamma, req.dt)
    worst = np.zeros(S.shape[0])
    outputs: list[FloatArray] = []
    last: list[Any] = [None]
    ind_seconds = [0.0]

    def end(
        V: FloatArray, state: Any, t: float, q: FloatArray, qd: FloatArray, qdd: FloatArray
    ) -> BalanceState:
        return BalanceState(model.at(state, t), V @ q, V @ qd, V @ qdd)

    forces = None
    if req.forces and loads is not None:
        forces = _Forces(scene, model, damping, n_steps, lambda t: _state_at(kin, t, states[1]))

    def observe(step: int, t: float, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> None:
        state = states[1] if step else state0
        # the basis at this position, formed once per step (only a turning basis changes)
        V = rm.basis(state) if varying else V0
        if varying:
            outputs.append(S_dense @ (V @ q))
        if forces is not None:
            forces(step, t, V @ q, V @ qd, V @ qdd)
        prev = last[0]
        last[0] = (V, state, t, q, qd, qdd)
        if step in sampled and prev is not None:
            t0 = time.perf_counter()
            new = end(V, state, t, q, qd, qdd)
            if varying:
                # the full discrete equations link the new state to the previous FULL state
                # (the direct path carries U, U̇, Ü unchanged), not to its transfer into the new
                # basis: U̇₁, Ü₁ from Newmark's relations with U₀ = V(θ₀) q₀, so the residual
                # also sees what the transfer does not carry (Newmark only, as the transfer)
                Vo, _, _, p_q, p_qd, p_qdd = prev
                v1, a1 = newmark.advance(Vo @ p_q, Vo @ p_qd, Vo @ p_qdd, new.u)
                new = BalanceState(new.matrices, new.u, v1, a1)
            old = end(*prev) if (alpha_f or alpha_m) else None
            e = residual_displacement(new, old, alpha_m, alpha_f, rayleigh)
            np.maximum(worst, np.abs(S_dense @ e), out=worst)
            ind_seconds[0] += time.perf_counter() - t0

    transfer = None
    if varying:

        def transfer(step: int, t: float) -> FloatArray | None:
            return rm.transfer(states[0], states[1])

    hist = direct_varying(
        system_at, q0, v0, a0, req.dt, n_steps, S_dense @ V0, beta, gamma,
        alpha_m=alpha_m, alpha_f=alpha_f, r0=m0.R, observe=observe, transfer=transfer,
    )  # fmt: skip
    u = np.array(outputs) if varying else hist.u
    peak = np.abs(u).max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(peak > 0.0, worst / peak, np.where(worst > 0.0, np.inf, 0.0))
    indicator = float(rel.max()) if rel.size else 0.0
    warnings: list[str] = []
    tol = req.reduced.indicator_tolerance
    if not indicator <= tol:
        warnings.append(
            f"{scene.file}: the reduced path's error indicator {indicator:.3g} exceeds "
            f"analysis.transient.reduced.indicator_tolerance = {tol:g}: the basis "
            f"({rm.method}, size {rm.size}) does not represent this response to that accuracy"
        )
    timings = dict(hist.timings)
    timings["kinematics"] = kin_seconds[0]
    timings["matrices"] = timings.get("matrices", 0.0) - kin_seconds[0]
    timings["indicator"] = ind_seconds[0]
    timings["offline"] = offline
    basis = dict(rm.describe())
    basis["offline_seconds"] = offline
    extras: dict[str, Any] = {
        "basis": basis,
        "online_seconds": hist.seconds,
        "error_indicator": indicator,
        "warnings": tuple(warnings),
    }
    params = dict(integrator.parameters())
    if forces is not None and loads is not None:
        loads.update(forces.results())
    history = (hist.t, u, offline + hist.seconds, 0, params, timings)
    return history, extras


def _dense_or_sparse_solve(A: Any, b: NDArray[np.float64]) -> NDArray[np.float64]:
    if isinstance(A, np.ndarray):
        return np.asarray(np.linalg.solve(A, b))
    return np.asarray(spla.splu(sp.csc_matrix(A)).solve(b))
