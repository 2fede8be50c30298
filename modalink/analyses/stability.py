"""Stability and accuracy of the time integrators: SDOF characteristics and scene studies.

Two studies (issue 6, item 2):

* :func:`integrator_study` tabulates, for each Newmark-family integrator, the spectral
  radius, the period elongation and the algorithmic damping ratio against ``dt/T`` from
  the closed-form amplification matrix (:mod:`modalink.validation.integrators`; Hughes,
  *The Finite Element Method*, 1987/2000, §9.1 and §9.3; Bathe, *Finite Element
  Procedures*, 1996, §9.4; Chung & Hulbert 1993), and measures the same quantities from
  an SDOF free vibration simulated with the real integrator classes of
  :mod:`modalink.solvers.time` at a few ``dt/T`` (principal root fitted by
  :func:`~modalink.validation.integrators.fit_principal_root`). Both are kept, with
  their difference.
* :func:`scene_study` gives, for one scene and one step ``dt``, the highest frequency
  ``omega_max`` and ``omega_max dt``, and for every computed mode its ``dt/T``, period
  error and numerical damping, plus whether the integrator is stable at ``dt`` (the
  critical step of conditionally stable schemes, with the integrator's own refusal
  message).

The *measured* spectral radius is the modulus of the fitted principal root; it equals the
closed-form spectral radius wherever the principal roots dominate the spurious one (the
normal case below bifurcation), and the table also shows the closed-form principal-root
modulus, which it must match in every case.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalink.analyses.transient import integrator_from
from modalink.assembly.configuration import configure
from modalink.exceptions import InputError, StabilityError
from modalink.scene.types import Scene
from modalink.solvers.eigen import solve_modes
from modalink.solvers.time import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    LinearSystem,
    Newmark,
    NewmarkFamily,
    highest_frequency,
)
from modalink.validation.integrators import fit_principal_root, sdof_characteristics
from modalink.vocabulary import FloatArray, frozen, json_float

__all__ = [
    "DEFAULT_DT_OVER_T",
    "DEFAULT_MEASURED_DT_OVER_T",
    "IntegratorStudy",
    "MeasuredPoint",
    "SceneStudy",
    "SchemeCurve",
    "default_schemes",
    "integrator_for",
    "integrator_study",
    "measure_sdof",
    "scene_study",
]


#: default ``dt/T`` grid of the closed-form curves (log-spaced, 1e-3 .. 1e2)
DEFAULT_DT_OVER_T: FloatArray = np.logspace(-3.0, 2.0, 101)
#: default ``dt/T`` of the simulated SDOF measurements
DEFAULT_MEASURED_DT_OVER_T: tuple[float, ...] = (0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0)


def default_schemes() -> dict[str, NewmarkFamily]:
    """The integrators of the study, by label.

    Returns
    -------
    dict
        Average-acceleration Newmark; Newmark with the paper's strict condition
        ``gamma = 0.6, beta = (gamma + 1/2)^2 / 4``; HHT ``alpha = -0.05`` and ``-0.3``;
        generalized-alpha ``rho_inf = 0.8`` and ``0.5``; central difference.
    """
    gamma = 0.6
    return {
        "newmark_average_acceleration": Newmark(),
        "newmark_strict_gamma0.6": Newmark(beta=(gamma + 0.5) ** 2 / 4.0, gamma=gamma),
        "hht_alpha-0.05": HHT(-0.05),
        "hht_alpha-0.3": HHT(-0.3),
        "generalized_alpha_rho0.8": GeneralizedAlpha(0.8),
        "generalized_alpha_rho0.5": GeneralizedAlpha(0.5),
        "central_difference": CentralDifference(),
    }


def _parameters(scheme: NewmarkFamily) -> dict[str, float]:
    return {
        "beta": scheme.beta,
        "gamma": scheme.gamma,
        "alpha_m": scheme.alpha_m,
        "alpha_f": scheme.alpha_f,
    }


def _dt_over_T_cr(scheme: NewmarkFamily) -> float:
    omega_cr = scheme.critical_omega_dt(0.0)
    return math.inf if math.isinf(omega_cr) else omega_cr / (2.0 * math.pi)


def _json_array(a: ArrayLike) -> list[float | str | None]:
    return [json_float(float(x)) for x in np.asarray(a, dtype=float).ravel()]


@dataclass(frozen=True, eq=False)
class SchemeCurve:
    """Closed-form SDOF characteristics of one integrator against ``dt/T``.

    Attributes
    ----------
    label
        Key of the scheme in the study.
    integrator
        The integrator's ``repr``.
    parameters
        ``beta, gamma, alpha_m, alpha_f``.
    dt_over_T
        The grid.
    spectral_radius, period_elongation, algorithmic_damping
        ``rho``, ``(T_bar - T)/T`` and ``xi_bar`` on the grid (``nan`` where the principal
        roots are real).
    rho_infinity
        Spectral radius in the limit ``Omega -> infinity`` (``nan`` for conditionally
        stable schemes).
    critical_dt_over_T
        ``Omega_cr / (2 pi)`` (``inf`` if unconditionally stable; ``1/pi`` for the central
        difference method).
    """

    label: str
    integrator: str
    parameters: dict[str, float]
    dt_over_T: FloatArray
    spectral_radius: FloatArray
    period_elongation: FloatArray
    algorithmic_damping: FloatArray
    rho_infinity: float
    critical_dt_over_T: float

    def to_json(self) -> dict[str, Any]:
        """JSON-safe dictionary (``nan`` -> ``null``, ``inf`` -> ``"inf"``)."""
        return {
            "label": self.label,
            "integrator": self.integrator,
            "parameters": dict(self.parameters),
            "dt_over_T": _json_array(self.dt_over_T),
            "spectral_radius": _json_array(self.spectral_radius),
            "period_elongation": _json_array(self.period_elongation),
            "algorithmic_damping": _json_array(self.algorithmic_damping),
            "rho_infinity": json_float(self.rho_infinity),
            "critical_dt_over_T": json_float(self.critical_dt_over_T),
        }


@dataclass(frozen=True)
class MeasuredPoint:
    """Closed form and simulated SDOF free vibration of one integrator at one ``dt/T``.

    Attributes
    ----------
    label
        Scheme key.
    dt_over_T
        Step-to-period ratio.
    spectral_radius
        Closed-form ``rho`` (all three roots).
    closed_root_modulus, measured_root_modulus
        ``|lambda|`` of the principal root: closed form and fitted.
    closed_period_elongation, measured_period_elongation
        ``(T_bar - T)/T``.
    closed_damping, measured_damping
        ``xi_bar = -ln|lambda| / Omega_bar``.
    refused
        The integrator's refusal message (``StabilityError``) when it would not run;
        then the measured values are ``nan``. ``""`` otherwise.
    """

    label: str
    dt_over_T: float
    spectral_radius: float
    closed_root_modulus: float
    measured_root_modulus: float
    closed_period_elongation: float
    measured_period_elongation: float
    closed_damping: float
    measured_damping: float
    refused: str = ""

    @property
    def max_difference(self) -> float:
        """Largest absolute difference measured - closed form (``nan`` if refused)."""
        if self.refused:
            return math.nan
        return max(
            abs(self.measured_root_modulus - self.closed_root_modulus),
            abs(self.measured_period_elongation - self.closed_period_elongation),
            abs(self.measured_damping - self.closed_damping),
        )

    def to_json(self) -> dict[str, Any]:
        """JSON-safe dictionary, with ``max_difference``."""
        out: dict[str, Any] = {"label": self.label, "refused": self.refused}
        for key in (
            "dt_over_T",
            "spectral_radius",
            "closed_root_modulus",
            "measured_root_modulus",
            "closed_period_elongation",
            "measured_period_elongation",
            "closed_damping",
            "measured_damping",
        ):
            out[key] = json_float(getattr(self, key))
        out["max_difference"] = json_float(self.max_difference)
        return out


@dataclass(frozen=True, eq=False)
class IntegratorStudy:
    """Closed-form curves and simulated measurements of several integrators.

    Attributes
    ----------
    xi
        Physical damping ratio of the SDOF (0: the characteristics are purely numerical).
    curves
        One :class:`SchemeCurve` per scheme.
    measured
        The :class:`MeasuredPoint` of every scheme at every measured ``dt/T``.
    """

    xi: float
    curves: tuple[SchemeCurve, ...]
    measured: tuple[MeasuredPoint, ...]

    @property
    def labels(self) -> tuple[str, ...]:
        """Scheme keys, in order."""
        return tuple(c.label for c in self.curves)

    def curve(self, label: str) -> SchemeCurve:
        """The curve of scheme ``label``."""
        for c in self.curves:
            if c.label == label:
                return c
        raise KeyError(label)

    def points(self, label: str) -> tuple[MeasuredPoint, ...]:
        """The measurements of scheme ``label``."""
        return tuple(p for p in self.measured if p.label == label)

    @property
    def max_measured_difference(self) -> float:
        """Largest measured-minus-closed-form difference over the points that ran."""
        diffs = [p.max_difference for p in self.measured if not p.refused]
        return max(diffs) if diffs else math.nan

    def to_json(self) -> dict[str, Any]:
        """JSON document: ``{"xi", "curves", "measured", "max_measured_difference"}``."""
        return {
            "xi": self.xi,
            "curves": [c.to_json() for c in self.curves],
            "measured": [p.to_json() for p in self.measured],
            "max_measured_difference": json_float(self.max_measured_difference),
        }


def measure_sdof(
    scheme: NewmarkFamily, dt_over_T: float, *, xi: float = 0.0, n_steps: int = 120
) -> tuple[complex, str]:
    """Principal root of ``scheme`` measured from a simulated SDOF free vibration.

    The SDOF ``u'' + 2 xi omega u' + omega^2 u = 0`` with ``omega = 2 pi`` (``T = 1 s``)
    starts from ``u = 1, v = 0`` and is integrated by ``scheme.solve`` with
    ``dt = dt_over_T``; the principal root is fitted to the displacement history
    (order 2 for ``alpha_m = alpha_f = 0``, whose third root is 0; order 3 otherwise).

    Parameters
    ----------
    scheme
        The integrator (a real :class:`~modalink.solvers.time.NewmarkFamily` object).
    dt_over_T
        ``dt/T`` (> 0).
    xi
        Physical damping ratio.
    n_steps
        Steps simulated.

    Returns
    -------
    tuple
        ``(root, refused)``: the fitted root and ``""``, or ``(nan, message)`` when the
        integrator refuses the step (:class:`~modalink.exceptions.StabilityError`).
    """
    ratio = float(dt_over_T)
    if not math.isfinite(ratio) or ratio <= 0.0:
        raise InputError(f"dt_over_T must be finite and > 0, got {dt_over_T!r}")
    omega = 2.0 * math.pi
    K = np.array([[omega * omega]])
    M = np.array([[1.0]])
    C = np.array([[2.0 * xi * omega]]) if xi else None
    system = LinearSystem(K=K, M=M, C=C, omega_max=omega)
    try:
        hist = scheme.solve(system, np.array([1.0]), np.array([0.0]), ratio, n_steps)
    except StabilityError as exc:
        return complex(math.nan, math.nan), str(exc)
    u = np.asarray(hist.u)[:, 0]
    order = 2 if scheme.alpha_m == 0.0 and scheme.alpha_f == 0.0 else 3
    return fit_principal_root(u, order=order), ""


def _spectral_radius_at_infinity(scheme: NewmarkFamily) -> float:
    """``lim rho(Omega)`` for ``Omega -> infinity`` (``nan`` if conditionally stable).

    Dividing the equilibrium row of ``L`` and ``R`` (module docstring of
    :mod:`modalink.validation.integrators`) by ``Omega^2`` leaves, in the limit,
    ``(1 - alpha_f) u1 = -alpha_f u0``; the other two rows are unchanged.
    """
    if not scheme.unconditionally_stable:
        return math.nan
    b, g, af = scheme.beta, scheme.gamma, scheme.alpha_f
    L = np.array([[1.0, 0.0, -b], [0.0, 1.0, -g], [1.0 - af, 0.0, 0.0]])
    R = np.array([[1.0, 1.0, 0.5 - b], [0.0, 1.0, 1.0 - g], [-af, 0.0, 0.0]])
    eigs = np.linalg.eigvals(np.linalg.solve(L, R))
    # HHT's limit root is double (defective): eigvals splits it by ~sqrt(eps); the mean
    # of a cluster is accurate to round-off
    moduli = [abs(np.mean(eigs[np.abs(eigs - lam) <= 1e-6 * max(1.0, abs(lam))])) for lam in eigs]
    return float(max(moduli))


def _root_characteristics(lam: complex, Omega: float, xi: float) -> tuple[float, float, float]:
    """``(|lambda|, period elongation, xi_bar)`` of a principal root (``nan`` if real)."""
    if math.isnan(lam.real):
        return math.nan, math.nan, math.nan
    theta = math.atan2(lam.imag, lam.real)
    return (
        abs(lam),
        Omega * math.sqrt(1.0 - xi * xi) / theta - 1.0,
        -math.log(abs(lam)) / theta,
    )


def integrator_study(
    schemes: Mapping[str, NewmarkFamily] | None = None,
    dt_over_T: ArrayLike | None = None,
    *,
    measured_at: Sequence[float] = DEFAULT_MEASURED_DT_OVER_T,
    xi: float = 0.0,
    n_steps: int = 120,
) -> IntegratorStudy:
    """Spectral radius, period elongation and algorithmic damping against ``dt/T``.

    Parameters
    ----------
    schemes
        Label -> integrator (default :func:`default_schemes`).
    dt_over_T
        Grid of the closed-form curves (default :data:`DEFAULT_DT_OVER_T`), > 0.
    measured_at
        ``dt/T`` of the simulated SDOF measurements (may be empty).
    xi
        Physical damping ratio of the SDOF, in ``[0, 1)``.
    n_steps
        Steps of each simulated free vibration.

    Returns
    -------
    IntegratorStudy
        Closed forms and measurements (module docstring).

    Raises
    ------
    InputError
        An empty scheme set, a non-positive or non-finite ``dt/T``.
    """
    chosen = dict(default_schemes() if schemes is None else schemes)
    if not chosen:
        raise InputError("integrator_study needs at least one scheme")
    grid = np.asarray(DEFAULT_DT_OVER_T if dt_over_T is None else dt_over_T, dtype=float)
    grid = grid.ravel()
    if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0.0):
        raise InputError(f"dt_over_T must be a non-empty array of finite values > 0, got {grid}")
    measured_ratios = [float(r) for r in measured_at]
    curves: list[SchemeCurve] = []
    points: list[MeasuredPoint] = []
    for label, scheme in chosen.items():
        chars = [sdof_characteristics(scheme, 2.0 * math.pi * r, xi) for r in grid]
        rho_inf = _spectral_radius_at_infinity(scheme)
        curves.append(
            SchemeCurve(
                label=label,
                integrator=repr(scheme),
                parameters=_parameters(scheme),
                dt_over_T=frozen(grid),
                spectral_radius=frozen([c.spectral_radius for c in chars]),
                period_elongation=frozen([c.period_elongation for c in chars]),
                algorithmic_damping=frozen([c.algorithmic_damping for c in chars]),
                rho_infinity=rho_inf,
                critical_dt_over_T=_dt_over_T_cr(scheme),
            )
        )
        for r in measured_ratios:
            Omega = 2.0 * math.pi * r
            closed = sdof_characteristics(scheme, Omega, xi)
            c_mod, c_pe, c_xi = _root_characteristics(closed.principal_root, Omega, xi)
            lam, refused = measure_sdof(scheme, r, xi=xi, n_steps=n_steps)
            m_mod, m_pe, m_xi = _root_characteristics(lam, Omega, xi)
            points.append(
                MeasuredPoint(
                    label=label,
                    dt_over_T=r,
                    spectral_radius=closed.spectral_radius,
                    closed_root_modulus=c_mod,
                    measured_root_modulus=m_mod,
                    closed_period_elongation=c_pe,
                    measured_period_elongation=m_pe,
                    closed_damping=c_xi,
                    measured_damping=m_xi,
                    refused=refused,
                )
            )
    return IntegratorStudy(xi=float(xi), curves=tuple(curves), measured=tuple(points))


# ----------------------------------------------------------------------------- scenes


def integrator_for(scene: Scene) -> NewmarkFamily:
    """The direct-path integrator the scene's ``[analysis.transient]`` asks for.

    Average-acceleration Newmark when the scene has no transient request.
    """
    req = scene.analysis.transient
    return Newmark() if req is None else integrator_from(req)


@dataclass(frozen=True, eq=False)
class SceneStudy:
    """Stability and accuracy of one integrator at one step on the modes of a scene.

    Attributes
    ----------
    file, title
        The scene.
    integrator, parameters
        The integrator's ``repr`` and ``beta, gamma, alpha_m, alpha_f``.
    dt
        The step [s].
    dofs, massless_dofs
        Free DOFs and massless ones.
    omega_max
        Highest finite circular frequency [rad/s] (:func:`highest_frequency`, massless
        DOFs condensed).
    omega_max_dt
        ``omega_max dt``.
    critical_omega_dt, critical_dt
        ``Omega_cr`` and ``Omega_cr / omega_max`` (``inf`` if unconditionally stable).
    stable
        Whether the integrator accepts ``dt`` on this scene.
    refusal
        The integrator's message when it refuses (``StabilityError``, or ``InputError``
        for an explicit scheme with massless DOFs); ``""`` when stable.
    solver
        Eigen-solver used; ``all_modes`` whether every finite mode was computed.
    omegas, frequencies_hz
        Circular frequencies [rad/s] and frequencies [Hz] of the computed modes.
    dt_over_T
        ``dt / T_i = omega_i dt / (2 pi)``.
    spectral_radius, period_error, numerical_damping
        Closed-form ``rho``, ``(T_bar - T)/T`` and ``xi_bar`` (undamped SDOF) of each
        mode at ``dt`` (``nan`` where the principal roots are real or unstable).
    mode_stable
        ``omega_i dt < Omega_cr`` per mode.
    """

    file: str
    title: str
    integrator: str
    parameters: dict[str, float]
    dt: float
    dofs: int
    massless_dofs: int
    omega_max: float
    omega_max_dt: float
    critical_omega_dt: float
    critical_dt: float
    stable: bool
    refusal: str
    solver: str
    all_modes: bool
    omegas: FloatArray
    frequencies_hz: FloatArray
    dt_over_T: FloatArray
    spectral_radius: FloatArray
    period_error: FloatArray
    numerical_damping: FloatArray
    mode_stable: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def count(self) -> int:
        """Number of computed modes."""
        return int(self.omegas.size)

    def to_json(self) -> dict[str, Any]:
        """JSON document of the study (``nan`` -> ``null``, ``inf`` -> ``"inf"``)."""
        return {
            "file": self.file,
            "title": self.title,
            "integrator": self.integrator,
            "parameters": dict(self.parameters),
            "dt": self.dt,
            "dofs": self.dofs,
            "massless_dofs": self.massless_dofs,
            "omega_max": self.omega_max,
            "omega_max_dt": self.omega_max_dt,
            "critical_omega_dt": json_float(self.critical_omega_dt),
            "critical_dt": json_float(self.critical_dt),
            "stable": self.stable,
            "refusal": self.refusal,
            "solver": self.solver,
            "all_modes": self.all_modes,
            "count": self.count,
            "omegas": _json_array(self.omegas),
            "frequencies_hz": _json_array(self.frequencies_hz),
            "dt_over_T": _json_array(self.dt_over_T),
            "spectral_radius": _json_array(self.spectral_radius),
            "period_error": _json_array(self.period_error),
            "numerical_damping": _json_array(self.numerical_damping),
            "mode_stable": [bool(s) for s in self.mode_stable],
        }


def scene_study(
    scene: Scene,
    dt: float | None = None,
    integrator: NewmarkFamily | None = None,
    *,
    count: int = 20,
    dense_limit: int = 400,
) -> SceneStudy:
    """Stability and per-mode accuracy of ``integrator`` at step ``dt`` on ``scene`` at θ0.

    Parameters
    ----------
    scene
        The scene (the elastic model at θ0 is studied).
    dt
        Step [s]; default the scene's ``[analysis.transient] dt``.
    integrator
        Default: the scene's transient integrator (:func:`integrator_for`).
    count
        Modes computed when the model has more than ``dense_limit`` massive DOFs (the
        lowest ``count``, subspace iteration); below it every finite mode (dense solve).
    dense_limit
        Size limit of the dense eigen-solution.

    Returns
    -------
    SceneStudy
        The study.

    Raises
    ------
    InputError
        No ``dt`` given and none in the scene, or a non-positive ``dt``.
    """
    if dt is None:
        req = scene.analysis.transient
        if req is None:
            raise InputError(
                f"{scene.file}: scene_study needs dt (the scene has no [analysis.transient])"
            )
        dt = req.dt
    step = float(dt)
    if not math.isfinite(step) or step <= 0.0:
        raise InputError(f"dt must be finite and > 0, got {dt!r}")
    scheme = integrator if integrator is not None else integrator_for(scene)
    mats = configure(scene, None).matrices()
    n, massless = mats.n, mats.massless_dofs
    finite = n - massless
    all_modes = finite <= dense_limit
    if all_modes:
        modes = solve_modes(mats.K, mats.M, finite, solver="dense")
    else:
        modes = solve_modes(mats.K, mats.M, min(count, finite), solver="subspace")
    omegas = np.sqrt(np.maximum(np.asarray(modes.eigenvalues, dtype=float), 0.0))
    # every finite mode known: its top is omega_max (exactly what highest_frequency's
    # dense branch computes); otherwise the Lanczos estimate of highest_frequency
    omega_max = (
        float(omegas.max())
        if all_modes
        else highest_frequency(mats.K, mats.M, dense_limit=dense_limit)
    )
    omega_cr = scheme.critical_omega_dt(0.0)
    system = LinearSystem(K=mats.K, M=mats.M, omega_max=omega_max)
    try:
        scheme.check_time_step(system, step)
        stable, refusal = True, ""
    except InputError as exc:  # StabilityError, or explicit with massless DOFs
        stable, refusal = False, str(exc)
    chars = [sdof_characteristics(scheme, float(w) * step) for w in omegas]
    return SceneStudy(
        file=scene.file,
        title=scene.title,
        integrator=repr(scheme),
        parameters=_parameters(scheme),
        dt=step,
        dofs=n,
        massless_dofs=massless,
        omega_max=float(omega_max),
        omega_max_dt=float(omega_max) * step,
        critical_omega_dt=float(omega_cr),
        critical_dt=math.inf if math.isinf(omega_cr) else float(omega_cr) / float(omega_max),
        stable=stable,
        refusal=refusal,
        solver=modes.solver,
        all_modes=all_modes,
        omegas=frozen(omegas),
        frequencies_hz=frozen(omegas / (2.0 * math.pi)),
        dt_over_T=frozen(omegas * step / (2.0 * math.pi)),
        spectral_radius=frozen([c.spectral_radius for c in chars]),
        period_error=frozen([c.period_elongation for c in chars]),
        numerical_damping=frozen([c.algorithmic_damping for c in chars]),
        mode_stable=frozen(omegas * step < omega_cr, dtype=bool),
    )
