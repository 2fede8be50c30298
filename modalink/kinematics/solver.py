"""Position, velocity and acceleration analysis of a closed-loop mechanism.

Method
------
Positions: Newton–Raphson on Φ(q, θ) = 0 (:mod:`modalink.kinematics.constraints`) with
incremental rotation vectors, ``R ← exp([δφ]×) R``. Every solve is a continuation from a known
position (θ0 or a previous state) along the straight path in θ, in steps of at most
``max_step``; each step starts from the second-order predictor
``q(θ + h) ≈ q + q' h + q'' h² / 2`` (q', q'' from the velocity and acceleration equations with
θ̇ = 1), so the assembly branch is kept. A step is halved when Newton fails, when the predicted
change exceeds ``max_predicted_change`` or when Newton moves farther than ``max_correction``
from the prediction (a jump to another branch). A step below ``min_step`` means the position
cannot be reached: the drive is at or past a toggle position.

Each step first tries the quick Newton (``SolverOptions.quick``, what a transient's steps of a
few degrees use): the Jacobian at the prediction is factored once (QR without pivoting) and
reused by every correction until one is at the round-off level, or the next one, extrapolated
from the chord iteration's linear contraction, would be (so the position is converged to
rounding, as the full Newton's); corrections below 1e-4 rad turn the bodies by the
second-order exponential, orthogonal to rounding there. Then the Jacobian at the converged
position is factored for the rates. Conditioning is screened by LAPACK's O(n²) condition
estimate of the triangular factor; the singular values are computed only when the screen
cannot rule out the warning or singular thresholds, or when asked for
(``KinematicState.sigma_min``, ``condition``). A rank-deficient factor, a correction that
does not shrink or too many iterations fall back to the full Newton of the step, below.

Redundant constraints (a planar loop written in 3-D gives more equations than unknowns) are
handled by rank-revealing least squares: QR with column pivoting (LAPACK ``dgeqp3``) of the
scaled Jacobian (rows: lengths divided by the characteristic length L; columns: translations
times L). Pivots with ``|R_ii| ≤ rcond · |R_00|`` (``rcond = 1e-12``) count as rank-deficient
and are dropped from every solve; in an admissible position the Jacobian with the driver row
has full column rank, so redundant rows cost nothing and the least-squares solutions of the
consistent velocity and acceleration systems are exact. The singular values that decide
singular positions are computed from the triangular factor (they equal those of Φ_q).

Velocities: Φ_q q̇ = −Φ_θ θ̇, so q̇ = q' θ̇. Accelerations: Φ_q q̈ = γ; γ is a quadratic form
in (q̇, θ̇) plus −Φ_θ θ̈, hence q̈ = q'' θ̇² + q' θ̈, with q'' solving Φ_q q'' = γ(q', 1, 0).

Singular positions: the conditioning is that of the scaled Jacobian with the driver row,
``condition = σ_max / σ_min``. At or above ``singular_condition`` (1e9) a position is singular
(:class:`~modalink.exceptions.KinematicsError`); at or above ``warn_condition`` (1e6) it is
nearly singular and a :class:`NearSingularWarning` is issued (rates lose about
``log10(condition)`` digits there).

Whole turns: the configuration of a mechanism whose crank turns fully is 2π-periodic in θ,
so a target more than one turn away from the start of a continuation is reduced by whole turns
(the remainder keeps the direction of travel, and its cosine and sine are those of the
requested θ − θ0). Periodicity is checked once per direction, by continuing one full turn from
θ0 and comparing with the start; a mechanism that does not return to its start after one turn
(a double cover, or a crank that cannot turn fully) is continued along the whole path, up to
``max_turns`` turns, and a crank that cannot turn stops at its toggle position as before. No
continuation takes more than ``max_steps`` steps (:class:`~modalink.exceptions.KinematicsError`).
Non-finite angles and rates are refused (:class:`~modalink.exceptions.InputError`).

Drive rates: θ(t) = θ0 + ω t + ε t²/2. A state at angle θ uses by default θ̈ = ε and
θ̇ = ω for ε = 0 (t = (θ − θ0)/ω), or θ̇ = ±sqrt(ω² + 2 ε (θ − θ0)) for ε ≠ 0 (sign of ω, or of
ε when ω = 0; exact before any reversal of the drive). Pass ``omega``/``epsilon`` explicitly,
or use :meth:`MechanismSolver.at_time`, for anything else.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
import weakref
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from modalink.exceptions import InputError, KinematicsError
from modalink.kinematics.constraints import (
    ConstraintStructure,
    _Geometry,
    body_nodes,
    build_constraints,
)
from modalink.kinematics.rotations import orthonormalize, rotation_vector_to_matrix
from modalink.kinematics.state import KinematicState, MechanismLayout
from modalink.scene.types import Scene
from modalink.vocabulary import FloatArray

__all__ = ["MechanismSolver", "NearSingularWarning", "SolverOptions", "kinematics"]

_TURN = 2.0 * math.pi

#: A Newton correction this small (scaled coordinates) is at the round-off level of
#: coordinates of order one: after it the position is converged to rounding.
_ROUND_OFF = 1e-14


class NearSingularWarning(RuntimeWarning):
    """A mechanism position close to a singular (toggle) one; the message gives θ and σ_min."""


@dataclass(frozen=True, slots=True)
class SolverOptions:
    """Tolerances of :class:`MechanismSolver` (dimensionless unless stated).

    Attributes
    ----------
    max_step
        Largest continuation step in θ (rad).
    min_step
        Smallest step (rad) before the position is declared unreachable.
    max_iterations
        Newton iterations per step.
    tolerance
        Convergence: largest scaled residual ``|Φ|`` (lengths in units of L).
    max_predicted_change
        Largest predicted change of any scaled coordinate in one step.
    max_correction
        Largest total Newton correction from the prediction before the step counts as a
        jump to another branch.
    rcond
        Relative rank cutoff of the least-squares solves (pivots of the column-pivoted QR
        with ``|R_ii| ≤ rcond · |R_00|`` are dropped).
    warn_condition
        Condition number from which a position warns (:class:`NearSingularWarning`).
    singular_condition
        Condition number from which a position is singular (:class:`KinematicsError`).
    max_steps
        Largest number of continuation steps of one solve (bounds the work).
    max_turns
        Largest number of whole crank turns continued along the path when the configuration
        is not 2π-periodic (a periodic one is reduced by whole turns instead).
    period_tolerance
        Largest scaled difference of the coordinates after one full turn for the configuration
        to count as 2π-periodic.
    quick
        Take each continuation step by the quick Newton (one Jacobian factorization for the
        corrections, one at the converged position for the rates, no SVD; see the module
        docstring), falling back to the full Newton when it misbehaves. ``False``: every step
        by the full Newton (pivoted QR per iteration, SVD per position), as before.
    quick_iterations
        Corrections of the quick Newton before it gives up (and falls back).
    """

    max_step: float = math.radians(10.0)
    min_step: float = 1e-9
    max_iterations: int = 25
    tolerance: float = 1e-13
    max_predicted_change: float = 0.25
    max_correction: float = 0.1
    rcond: float = 1e-12
    warn_condition: float = 1e6
    singular_condition: float = 1e9
    max_steps: int = 100_000
    max_turns: int = 8
    period_tolerance: float = 1e-8
    quick: bool = True
    quick_iterations: int = 8


#: Safety factor of the conditioning screen (:meth:`_Point.condition_at_least`) on LAPACK's
#: 1-norm condition estimate, which is a lower bound and in practice within a factor of 3
#: of the true 1-norm condition (Higham, *Accuracy and Stability of Numerical Algorithms*,
#: 2nd ed., §15.3).
_SCREEN_SAFETY = 10.0


@dataclass(frozen=True, eq=False)
class _Point:
    """A converged position, its Jacobian's triangular factor and q' = dq/dθ, q''.

    ``factor`` is the triangular factor of a QR factorization of the scaled Jacobian (its
    singular values are the Jacobian's); ``rcond1`` LAPACK's estimate of its reciprocal
    1-norm condition number (``dtrcon``, O(n²)). The singular values are computed only when
    asked for (:attr:`sigma`), which the conditioning screen avoids in well-conditioned
    positions.
    """

    theta: float
    p: FloatArray
    R: FloatArray
    factor: FloatArray
    rcond1: float
    t1: FloatArray
    t2: FloatArray

    @functools.cached_property
    def sigma(self) -> FloatArray:
        """Singular values of the scaled Jacobian, descending (one SVD, on first use)."""
        _, sigma, _, info = lapack.dgesdd(self.factor, compute_uv=0)
        assert info == 0, f"dgesdd failed (info = {info})"
        out: FloatArray = np.array(sigma)
        return out

    @property
    def sigma_min(self) -> float:
        return float(self.sigma[-1])

    @property
    def condition(self) -> float:
        smin = self.sigma[-1]
        return math.inf if smin == 0.0 else float(self.sigma[0] / smin)

    def condition_at_least(self, threshold: float) -> bool:
        """Whether ``condition >= threshold``, without an SVD when clearly not.

        κ₂ ≤ n κ₁ for an n × n matrix; ``rcond1`` under-estimates κ₁ by rarely more than a
        factor of 3, so ``n κ₁_est · _SCREEN_SAFETY < threshold`` means well below it. Else
        the SVD decides.
        """
        n = self.factor.shape[0]
        if self.rcond1 > 0.0 and n * _SCREEN_SAFETY < threshold * self.rcond1:
            return False
        return self.condition >= threshold


class MechanismSolver:
    """Kinematics of one scene's mechanism, prepared once and reused over a sweep.

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]`` (as returned by :func:`modalink.load_scene`,
        which has already run :func:`~modalink.kinematics.check_assembly`).
    options
        Tolerances; the defaults suit mechanisms of any size (everything is scaled).

    Raises
    ------
    InputError
        If the scene has no ``[mechanism]``.
    KinematicsError
        If the scene's own coordinates cannot be assembled at θ0.

    Notes
    -----
    The solver holds no state that changes its results: :meth:`solve` and :meth:`sweep`
    return new :class:`~modalink.kinematics.KinematicState` objects. It remembers (weakly) the
    converged position behind each state it returned, so that continuing from one of them
    (``previous=``, e.g. :meth:`at_time` step by step) starts at once from that position
    instead of converging it again; the result is the same.
    """

    def __init__(self, scene: Scene, options: SolverOptions | None = None) -> None:
        if not isinstance(scene, Scene):
            raise InputError(
                f"scene: expected a Scene (from modalink.load_scene), got {scene!r} "
                f"({type(scene).__name__})"
            )
        if scene.mechanism is None:
            raise InputError(f"{scene.file}: the scene has no [mechanism]; nothing moves")
        self.scene = scene
        self.options = options or SolverOptions()
        self.drive = scene.mechanism.drive
        self.constraints: ConstraintStructure = build_constraints(scene)
        self.layout = _layout(scene, self.constraints)
        cs = self.constraints
        start = self._newton(
            cs.reference0.copy(),
            np.broadcast_to(np.eye(3), (cs.n_bodies, 3, 3)).copy(),
            cs.theta0,
        )
        if isinstance(start, _Failure):
            raise KinematicsError(
                f"{scene.file}: the mechanism cannot be assembled at theta0 = "
                f"{math.degrees(cs.theta0):g} deg ({start.describe(cs)})",
                cs.theta0,
                start.sigma_min,
            )
        self._start = start
        self._periodic: dict[float, bool] = {}  # direction (+1/-1) -> one turn returns
        self._points: weakref.WeakKeyDictionary[KinematicState, _Point] = (
            weakref.WeakKeyDictionary()
        )

    # ------------------------------------------------------------------ public API

    def drive_rates(self, theta: float) -> tuple[float, float]:
        """θ̇ and θ̈ of the scene's drive when it passes through ``theta``.

        Parameters
        ----------
        theta
            Crank angle (rad).

        Returns
        -------
        tuple of float
            ``(θ̇, θ̈)``; see the module docstring for the convention.

        Raises
        ------
        InputError
            If an accelerating drive never reaches ``theta``.
        """
        d = self.drive
        if d.epsilon == 0.0:
            return d.omega, 0.0
        v2 = d.omega**2 + 2.0 * d.epsilon * (theta - d.theta0)
        if v2 < 0.0:
            raise InputError(
                f"{self.scene.file}: the drive (omega = {d.omega:g} rad/s, epsilon = "
                f"{d.epsilon:g} rad/s^2 from theta0 = {math.degrees(d.theta0):g} deg) never "
                f"reaches theta = {math.degrees(theta):g} deg; pass omega explicitly"
            )
        sign = math.copysign(1.0, d.omega if d.omega != 0.0 else d.epsilon)
        return sign * math.sqrt(v2), d.epsilon

    def solve(
        self,
        theta: float,
        previous: KinematicState | None = None,
        *,
        omega: float | None = None,
        epsilon: float | None = None,
    ) -> KinematicState:
        """The mechanism at crank angle ``theta``.

        Parameters
        ----------
        theta
            Crank angle θ (rad), not θ − θ0.
        previous
            A state of this mechanism to continue from (keeps its assembly branch); by default
            the scene's configuration at θ0.
        omega, epsilon
            θ̇ and θ̈ at ``theta``; by default the drive's (:meth:`drive_rates`).

        Returns
        -------
        KinematicState

        Raises
        ------
        KinematicsError
            If the position cannot be reached (toggle) or is singular.
        """
        theta = self._finite("theta", theta)
        omega = None if omega is None else self._finite("omega", omega)
        epsilon = None if epsilon is None else self._finite("epsilon", epsilon)
        start = self._start if previous is None else self._from_state(previous)
        point = self._continue(start, theta)
        return self._state(point, omega, epsilon)

    def sweep(
        self,
        thetas: Iterable[float],
        *,
        omega: float | None = None,
        epsilon: float | None = None,
        previous: KinematicState | None = None,
    ) -> Iterator[KinematicState]:
        """States at successive angles, each continued from the one before.

        Parameters
        ----------
        thetas
            Crank angles (rad), in the order the mechanism passes through them.
        omega, epsilon
            θ̇ and θ̈ for every state; by default the drive's at each angle.
        previous
            Where the first continuation starts (default: θ0).

        Yields
        ------
        KinematicState
        """
        omega = None if omega is None else self._finite("omega", omega)
        epsilon = None if epsilon is None else self._finite("epsilon", epsilon)
        point = self._start if previous is None else self._from_state(previous)
        for theta in thetas:
            point = self._continue(point, self._finite("theta", theta))
            yield self._state(point, omega, epsilon)

    def at_time(self, t: float, previous: KinematicState | None = None) -> KinematicState:
        """The mechanism at time ``t`` of the drive: θ(t), θ̇ = ω + ε t, θ̈ = ε.

        Parameters
        ----------
        t
            Time (s) since the drive was at θ0.
        previous
            A state to continue from (default: θ0).

        Returns
        -------
        KinematicState
        """
        d = self.drive
        t = self._finite("t", t)
        return self.solve(d.theta(t), previous, omega=d.omega + d.epsilon * t, epsilon=d.epsilon)

    # ------------------------------------------------------------------ internals

    def _finite(self, name: str, value: object) -> float:
        """``value`` as a finite float, else an :class:`InputError` quoting it."""
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise InputError(
                f"{self.scene.file}: {name}: expected a number, got {value!r} "
                f"({type(value).__name__})"
            )
        x = float(value)
        if not math.isfinite(x):
            raise InputError(f"{self.scene.file}: {name}: expected a finite number, got {value!r}")
        return x

    def _from_state(self, state: KinematicState) -> _Point:
        known = self._points.get(state)
        if known is not None:
            return known  # this solver's own converged position: nothing to redo
        lay = state.layout
        if lay is not self.layout and (
            lay.body_names != self.layout.body_names or lay.node_ids != self.layout.node_ids
        ):
            raise InputError("previous state belongs to another mechanism")
        point = self._newton(np.array(state.origins), np.array(state.rotations), state.theta)
        if isinstance(point, _Failure):
            raise KinematicsError(
                f"the previous state at theta = {math.degrees(state.theta):g} deg is not an "
                f"assembled position ({point.describe(self.constraints)})",
                state.theta,
                point.sigma_min,
            )
        return point

    def _state(self, point: _Point, omega: float | None, epsilon: float | None) -> KinematicState:
        o = self.options
        deg = math.degrees(point.theta)
        if point.condition_at_least(o.singular_condition):
            raise KinematicsError(
                f"{self.scene.file}: singular (toggle) position at theta = {deg:.9g} deg: "
                f"sigma_min = {point.sigma_min:.3e} (condition number {point.condition:.3e} of "
                "the scaled constraint Jacobian); velocities are undetermined there",
                point.theta,
                point.sigma_min,
            )
        if point.condition_at_least(o.warn_condition):
            warnings.warn(
                NearSingularWarning(
                    f"{self.scene.file}: nearly singular position at theta = {deg:.9g} deg: "
                    f"sigma_min = {point.sigma_min:.3e} (condition number "
                    f"{point.condition:.3e}); rates lose accuracy"
                ),
                stacklevel=3,
            )
        th_dot = self.drive_rates(point.theta)[0] if omega is None else float(omega)
        th_ddot = self.drive.epsilon if epsilon is None else float(epsilon)
        L = self.constraints.length
        nb = self.constraints.n_bodies
        qd = (point.t1 * th_dot).reshape(nb, 6)
        qdd = (point.t2 * th_dot**2 + point.t1 * th_ddot).reshape(nb, 6)
        state = KinematicState.from_bodies(
            theta=point.theta,
            omega=th_dot,
            epsilon=th_ddot,
            layout=self.layout,
            origins=point.p,
            rotations=point.R,
            origin_velocities=qd[:, :3] * L,
            angular_velocities=qd[:, 3:],
            origin_accelerations=qdd[:, :3] * L,
            angular_accelerations=qdd[:, 3:],
            conditioning=lambda: (point.sigma_min, point.condition),
        )
        self._points[state] = point
        return state

    def _newton(self, p: FloatArray, R: FloatArray, theta: float) -> _Point | _Failure:
        cs, o = self.constraints, self.options
        L = cs.length
        nb = cs.n_bodies
        moved = 0.0
        previous = math.inf
        for iteration in range(o.max_iterations + 1):
            ev = cs.evaluate(p, R, theta)
            assert ev.jacobian is not None
            res = float(np.max(np.abs(ev.phi)))
            if not math.isfinite(res):
                return _Failure("the iteration overflowed", ev.phi, math.nan)
            ls = _LeastSquares(ev.jacobian, o.rcond)
            if res <= o.tolerance:
                return self._point(theta, p, R, ev.phi_theta, ls)
            reason = ""
            if iteration == o.max_iterations:
                reason = f"Newton did not converge in {o.max_iterations} iterations"
            elif iteration >= 2 and res > previous:
                reason = f"Newton diverged (residual {previous:.2e}, then {res:.2e})"
            dq = -ls.solve(ev.phi).reshape(nb, 6)
            moved += float(np.max(np.abs(dq)))
            if not reason and moved > o.max_correction:
                reason = f"Newton moved {moved:.3g} from the prediction (a jump to another branch)"
            if reason:
                return _Failure(f"{reason}; scaled residual {res:.2e}", ev.phi, ls.sigma_min())
            previous = res
            p = p + dq[:, :3] * L
            R = rotation_vector_to_matrix(dq[:, 3:]) @ R
        raise AssertionError("unreachable")  # pragma: no cover

    def _point(
        self,
        theta: float,
        p: FloatArray,
        R: FloatArray,
        phi_theta: FloatArray,
        ls: _LeastSquares | _QR,
        geometry: _Geometry | None = None,
    ) -> _Point:
        cs = self.constraints
        t1 = ls.solve(-phi_theta)
        t2 = ls.solve(cs.gamma(p, R, t1, theta, 1.0, 0.0, geometry))
        return _Point(theta=theta, p=p, R=R, factor=ls.R, rcond1=ls.rcond1(), t1=t1, t2=t2)

    def _quick(self, p: FloatArray, R: FloatArray, theta: float) -> _Point | None:
        """Newton from a close prediction with one factorization, or ``None`` if it misbehaves.

        The Jacobian at the prediction is factored once (QR without pivoting: full column rank
        is checked on the diagonal of its factor) and reused by every correction (a chord
        iteration: each correction shrinks the error by about the prediction's error, 1e-5
        for the 3-degree steps of a transient). The iteration stops after a correction at the
        round-off level (``≤ _ROUND_OFF``), or one whose successor, extrapolated from the
        contraction ``size / last`` of the two latest corrections, would be (usually the
        second correction, so one residual evaluation fewer); the position is then converged
        to rounding, and the residual there must pass ``tolerance``. The rates are solved with
        the Jacobian at the converged position (a second factorization), so they are the full
        Newton's. Anything else (a rank-deficient factor, a growing or too large correction,
        no convergence in ``quick_iterations``) returns ``None`` and the caller runs the full
        Newton.
        """
        cs, o = self.constraints, self.options
        if cs.n_rows < cs.n_coordinates:
            return None
        L = cs.length
        ev = cs.evaluate(p, R, theta)
        assert ev.jacobian is not None
        qr = _QR.of(ev.jacobian, o.rcond)
        if qr is None:
            return None
        phi = ev.phi
        moved = 0.0
        last = math.inf
        for _ in range(o.quick_iterations):
            dq = qr.solve(phi)
            size = float(np.max(np.abs(dq)))
            moved += size
            if not size < 0.5 * last or moved > o.max_correction:
                return None  # not contracting (or NaN), or a jump to another branch
            dq6 = dq.reshape(-1, 6)
            p = p - dq6[:, :3] * L
            if size <= _SMALL_ANGLE:
                R = _small_rotation(-dq6[:, 3:], R)
            else:
                R = _rotation(-dq6[:, 3:]) @ R
            # converged to rounding when this correction, or the next one extrapolated from
            # the chord's linear contraction (size / last), is at the round-off level
            if size <= _ROUND_OFF or (last < math.inf and size * (size / last) <= _ROUND_OFF):
                break
            last = size
            phi = cs.evaluate(p, R, theta, jacobian=False).phi
        else:
            return None
        ev = cs.evaluate(p, R, theta)
        assert ev.jacobian is not None
        if not float(np.max(np.abs(ev.phi))) <= o.tolerance:
            return None
        final = _QR.of(ev.jacobian, o.rcond)
        if final is None:
            return None
        return self._point(theta, p, R, ev.phi_theta, final, ev.geometry)

    def _predict(self, point: _Point, h: float) -> tuple[FloatArray, FloatArray, float]:
        nb = self.constraints.n_bodies
        dq = (point.t1 * h + 0.5 * point.t2 * h * h).reshape(nb, 6)
        p = point.p + dq[:, :3] * self.constraints.length
        R = orthonormalize(_rotation(dq[:, 3:]) @ point.R)
        return p, R, float(np.max(np.abs(dq)))

    def _continue(self, start: _Point, target: float) -> _Point:
        """Continue from ``start`` to ``target``, by whole turns fewer when that is exact."""
        span = target - start.theta
        if abs(span) < _TURN:
            return self._path(start, target)
        direction = math.copysign(1.0, span)
        if self._turn_returns(direction):
            # cos/sin of the remainder are those of target − θ0 to rounding, whatever |span|
            rel = target - self.constraints.theta0
            start_rel = start.theta - self.constraints.theta0
            r = math.atan2(math.sin(rel), math.cos(rel)) - math.atan2(
                math.sin(start_rel), math.cos(start_rel)
            )
            r = r % _TURN if direction > 0 else -((-r) % _TURN)
            point = self._path(start, start.theta + r)
            return dataclasses.replace(point, theta=target)
        turns = abs(span) / _TURN
        if turns > self.options.max_turns:
            raise KinematicsError(
                f"{self.scene.file}: theta = {math.degrees(target):.9g} deg is {turns:.3g} "
                f"crank turns from {math.degrees(start.theta):.9g} deg and this mechanism does "
                "not return to the same configuration after one turn, so the turns cannot be "
                f"skipped; give an angle within {self.options.max_turns} turns",
                target,
                start.sigma_min,
            )
        return self._path(start, target)

    def _turn_returns(self, direction: float) -> bool:
        """Whether one full crank turn from θ0 (in ``direction``) returns to the θ0 state."""
        if direction not in self._periodic:
            start = self._start
            try:
                end = self._path(start, start.theta + direction * _TURN)
            except KinematicsError:
                returns = False  # a toggle within the turn: the crank cannot turn fully
            else:
                L = self.constraints.length
                gap = max(
                    float(np.max(np.abs(end.p - start.p))) / L,
                    float(np.max(np.abs(end.R - start.R))),
                )
                returns = gap <= self.options.period_tolerance
            self._periodic[direction] = returns
        return self._periodic[direction]

    def _path(self, start: _Point, target: float) -> _Point:
        o = self.options
        point = start
        h = math.copysign(min(o.max_step, abs(target - start.theta)), target - start.theta)
        failure: _Failure | None = None
        steps = 0
        while point.theta != target:
            steps += 1
            if steps > o.max_steps:
                raise KinematicsError(
                    f"{self.scene.file}: the continuation from theta = "
                    f"{math.degrees(start.theta):.9g} deg to {math.degrees(target):.9g} deg "
                    f"took more than {o.max_steps} steps (stopped at "
                    f"{math.degrees(point.theta):.9g} deg)",
                    point.theta,
                    point.sigma_min,
                )
            remaining = target - point.theta
            h = math.copysign(min(abs(h), o.max_step), remaining)
            if abs(remaining) <= abs(h) * (1.0 + 1e-9):
                h = remaining  # the last step lands on the target exactly
            if abs(h) < o.min_step and abs(remaining) > abs(h):
                raise self._unreachable(point, target, failure)
            p, R, change = self._predict(point, h)
            if change > o.max_predicted_change:
                h *= max(0.25, 0.9 * o.max_predicted_change / change)
                failure = _Failure(
                    f"the predicted motion ({change:.3g} per step) grows without bound",
                    None,
                    point.sigma_min,
                )
                if abs(h) < o.min_step:
                    raise self._unreachable(point, target, failure)
                continue
            theta = target if h == remaining else point.theta + h
            quick = self._quick(p, R, theta) if o.quick else None
            trial = quick if quick is not None else self._newton(p, R, theta)
            if isinstance(trial, _Failure):
                failure = trial
                h *= 0.5
                if abs(h) < o.min_step:
                    raise self._unreachable(point, target, failure)
                continue
            if theta != target and trial.condition_at_least(o.singular_condition):
                raise KinematicsError(
                    f"{self.scene.file}: the path from theta = "
                    f"{math.degrees(start.theta):.9g} deg to {math.degrees(target):.9g} deg "
                    f"passes through a singular position at theta = "
                    f"{math.degrees(theta):.9g} deg (sigma_min = {trial.sigma_min:.3e})",
                    theta,
                    trial.sigma_min,
                )
            point = trial
            h *= 2.0
        return point

    def _unreachable(
        self, point: _Point, target: float, failure: _Failure | None
    ) -> KinematicsError:
        why = f"; {failure.describe(self.constraints)}" if failure is not None else ""
        deg = math.degrees(point.theta)
        return KinematicsError(
            f"{self.scene.file}: the mechanism cannot be assembled beyond theta = {deg:.9g} deg "
            f"on the way to {math.degrees(target):.9g} deg (a toggle position of the drive: the "
            f"crank cannot turn further); sigma_min = {point.sigma_min:.3e} there{why}",
            point.theta,
            point.sigma_min,
        )


@dataclass(frozen=True)
class _Failure:
    """Why a Newton solve or a step failed."""

    reason: str
    phi: FloatArray | None
    sigma_min: float

    def describe(self, cs: ConstraintStructure) -> str:
        if self.phi is None or cs.n_rows == 0:
            return self.reason
        worst = int(np.argmax(np.abs(self.phi)))
        for name, (a, b) in zip(cs.joint_names, cs.joint_rows, strict=True):
            if a <= worst < b:
                return f"{self.reason}; largest residual in joint {name!r}"
        return f"{self.reason}; largest residual in the driver equation"


class _LeastSquares:
    """Rank-revealing least squares ``min |J x − b|`` by QR with column pivoting.

    ``J P = Q R`` (LAPACK ``dgeqp3``); the numerical rank ``r`` counts the diagonal entries of
    ``R`` above ``rcond · |R_00|``, and :meth:`solve` returns the basic solution on those
    ``r`` pivot columns (the exact solution of a consistent system of full column rank). The
    singular values of ``J`` are those of ``R``. A Jacobian with fewer rows than columns is
    padded with zero rows (its missing singular values are zero).
    """

    def __init__(self, J: FloatArray, rcond: float) -> None:
        m, n = J.shape
        self.n = n
        if m < n:
            J = np.vstack([J, np.zeros((n - m, n))])
        qr, jpvt, tau, _, info = lapack.dgeqp3(J, lwork=max(64 * (n + 1), 1))
        assert info == 0, f"dgeqp3 failed (info = {info})"
        q, _, info = lapack.dorgqr(qr[:, :n], tau, lwork=max(64 * n, 1))
        assert info == 0, f"dorgqr failed (info = {info})"
        self.Q = q
        self.R = np.triu(qr[:n])
        self.perm = jpvt - 1
        diag = np.abs(np.diag(self.R))
        self.rank = int(np.count_nonzero(diag > rcond * diag[0])) if diag[0] > 0.0 else 0

    def solve(self, rhs: FloatArray) -> FloatArray:
        """The basic least-squares solution (zero on the dropped pivot columns)."""
        r = self.rank
        x = np.zeros(self.n)
        if r:
            y = self.Q[: rhs.shape[0], :r].T @ rhs
            z, info = lapack.dtrtrs(self.R[:r, :r], y)
            assert info == 0, f"dtrtrs failed (info = {info})"
            x[self.perm[:r]] = z
        return x

    def rcond1(self) -> float:
        """LAPACK's estimate of the reciprocal 1-norm condition number of ``R``."""
        return _rcond1(self.R)

    def singular_values(self) -> FloatArray:
        """Singular values of ``J``, descending."""
        _, sigma, _, info = lapack.dgesdd(self.R, compute_uv=0)
        assert info == 0, f"dgesdd failed (info = {info})"
        out: FloatArray = np.array(sigma)
        return out

    def sigma_min(self) -> float:
        """The smallest singular value of ``J``."""
        return float(self.singular_values()[-1])


class _QR:
    """Least squares ``min |J x − b|`` for a Jacobian of full column rank: QR, no pivoting.

    ``J = Q R`` (LAPACK ``dgeqrf``, ``dorgqr``); built by :meth:`of`, which refuses (``None``)
    a factor with a diagonal entry ``≤ rcond · max |R_ii|`` (numerically rank-deficient:
    the pivoted :class:`_LeastSquares` handles it).
    """

    __slots__ = ("Q", "R")

    def __init__(self, Q: FloatArray, R: FloatArray) -> None:
        self.Q = Q
        self.R = R

    @classmethod
    def of(cls, J: FloatArray, rcond: float) -> _QR | None:
        n = J.shape[1]
        qr, tau, _, info = lapack.dgeqrf(J)
        if info != 0:
            return None
        R = qr[:n] * _upper(n)
        diag = np.abs(np.diagonal(R))
        if not diag.min() > rcond * diag.max():
            return None
        q, _, info = lapack.dorgqr(qr, tau)
        if info != 0:
            return None
        return cls(q[:, :n], R)

    def solve(self, rhs: FloatArray) -> FloatArray:
        """The least-squares solution."""
        z, info = lapack.dtrtrs(self.R, self.Q.T @ rhs)
        assert info == 0, f"dtrtrs failed (info = {info})"
        out: FloatArray = z
        return out

    def rcond1(self) -> float:
        """LAPACK's estimate of the reciprocal 1-norm condition number of ``R``."""
        return _rcond1(self.R)


@functools.cache
def _upper(n: int) -> FloatArray:
    """The 0/1 mask of the upper triangle of an ``(n, n)`` matrix (read-only, cached)."""
    out: FloatArray = np.triu(np.ones((n, n)))
    out.setflags(write=False)
    return out


def _rcond1(R: FloatArray) -> float:
    """``dtrcon`` of an upper triangular ``R`` (0 for a singular one)."""
    if R.shape[0] == 0 or not np.all(np.isfinite(R)):
        return 0.0
    rcond, info = lapack.dtrcon(R, norm="1", uplo="U")
    return float(rcond) if info == 0 else 0.0


_SKEW_SOURCE = np.array([0, 2, 1, 2, 0, 0, 1, 0, 0])
_SKEW_SIGN = np.array([0.0, -1.0, 1.0, 1.0, 0.0, -1.0, -1.0, 1.0, 0.0])


def _rotation(phi: FloatArray) -> FloatArray:
    """``exp([φ]×)`` of rotation vectors ``(k, 3)`` in a few numpy calls (Rodrigues' formula).

    The matrices of :func:`~modalink.kinematics.rotations.rotation_vector_to_matrix` to
    rounding: ``cos t I + (sin t / t) [φ]× + ((1 − cos t) / t²) φ φᵀ`` with
    ``(1 − cos t) / t² = 2 (sin(t/2) / t)²`` (no cancellation at small angles) and
    ``cos t = 1 − t² (1 − cos t) / t²``; ``t = 0`` gives the limits 1 and 1/2 exactly.
    """
    t2 = (phi * phi).sum(axis=1)
    t = np.sqrt(t2)
    zero = t == 0.0
    ts = t + zero
    a = np.sin(t) / ts + zero
    h = np.sin(0.5 * t) / ts
    b = 2.0 * h * h + 0.5 * zero
    out: FloatArray = (b[:, None, None] * phi[:, :, None]) * phi[:, None, :]
    out += ((a[:, None] * phi)[:, _SKEW_SOURCE] * _SKEW_SIGN).reshape(-1, 3, 3)
    out += (1.0 - b * t2)[:, None, None] * _EYE3
    return out


_EYE3 = np.eye(3)

#: Largest rotation correction (rad) turned by :func:`_small_rotation`.
_SMALL_ANGLE = 1e-4


def _small_rotation(phi: FloatArray, R: FloatArray) -> FloatArray:
    """``E R`` with ``E = I + [φ]× + [φ]×² / 2`` for small rotation vectors ``φ`` ``(k, 3)``.

    ``Eᵀ E = I + [φ]×⁴ / 4`` exactly, so for ``|φ| ≤ _SMALL_ANGLE`` = 1e-4 the result is
    orthogonal to 2.5e-17 (below rounding); it differs from ``exp([φ]×) R`` by ``|φ|³ / 6``,
    which only changes the next Newton correction, not the converged position.
    """
    S = (phi[:, _SKEW_SOURCE] * _SKEW_SIGN).reshape(-1, 3, 3)
    SR = S @ R
    out: FloatArray = R + SR + 0.5 * (S @ SR)
    return out


def _layout(scene: Scene, cs: ConstraintStructure) -> MechanismLayout:
    node_ids = tuple(sorted(scene.nodes))
    rows = {n: k for k, n in enumerate(node_ids)}
    nb = cs.n_bodies
    first = np.full(len(node_ids), nb, dtype=np.intp)
    inc_rows: list[int] = []
    inc_bodies: list[int] = []
    pairs = sorted((rows[n], k) for k, ids in enumerate(body_nodes(scene).values()) for n in ids)
    for r, k in pairs:
        if first[r] == nb:
            first[r] = k
        inc_rows.append(r)
        inc_bodies.append(k)
    for orphan in np.flatnonzero(first == nb):
        inc_rows.append(int(orphan))
        inc_bodies.append(nb)
    order = np.argsort(np.asarray(inc_rows), kind="stable")
    return MechanismLayout(
        body_names=cs.body_names,
        reference0=cs.reference0,
        node_ids=node_ids,
        node_positions0=np.array([scene.nodes[n] for n in node_ids], dtype=float),
        node_body=first,
        incidence_rows=np.asarray(inc_rows, dtype=np.intp)[order],
        incidence_bodies=np.asarray(inc_bodies, dtype=np.intp)[order],
    )


def kinematics(
    scene: Scene,
    theta: float,
    *,
    omega: float | None = None,
    epsilon: float | None = None,
) -> KinematicState:
    """Rigid-body positions, velocities and accelerations of every node at crank angle θ.

    The position is continued from the scene's θ0 configuration along θ0 → θ. For many angles
    build one :class:`MechanismSolver` and use :meth:`MechanismSolver.sweep`.

    Parameters
    ----------
    scene
        A scene with a ``[mechanism]``.
    theta
        Crank angle θ (rad).
    omega, epsilon
        θ̇ and θ̈; by default the drive's at θ (see :meth:`MechanismSolver.drive_rates`).

    Returns
    -------
    KinematicState

    Raises
    ------
    InputError
        If the scene has no ``[mechanism]`` or θ, ω or ε is not a finite number.
    KinematicsError
        If θ cannot be reached (toggle position) or is singular.
    """
    return MechanismSolver(scene).solve(theta, omega=omega, epsilon=epsilon)
