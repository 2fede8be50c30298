"""Common interface of the time integrators: the linear system, states and histories.

A time integrator advances the semi-discrete equations of motion

``M U'' + C U' + K U = R(t)``

over the free DOFs from ``t = 0`` with a constant step ``dt``. Every
integrator of :mod:`modalink.solvers.time` (:class:`~modalink.solvers.time.Newmark`,
:class:`~modalink.solvers.time.HHT`, :class:`~modalink.solvers.time.GeneralizedAlpha`,
:class:`~modalink.solvers.time.CentralDifference`,
:class:`~modalink.solvers.time.ModalSuperposition`) is a :class:`TimeIntegrator`:

* :meth:`TimeIntegrator.iterate` returns a generator of :class:`State` (one per step,
  the first one at ``t = 0``); the effective matrix is factored once, eagerly, when
  ``iterate`` is called (so bad arguments and unstable steps raise at the call);
* :meth:`TimeIntegrator.solve` collects the states into a :class:`TimeHistory`,
  optionally only for selected DOFs (``outputs``) so that big models store little.

Massless DOFs
-------------
The mass matrix may be singular when lumped masses carry no rotary inertia. A DOF is
*massless* when its row of ``M`` is entirely zero (``M`` is symmetric, so its column is
zero too). The massless DOFs obey the algebraic (quasi-static) equations
``C_z. U' + K_z. U = R_z``; :func:`initial_acceleration` documents how the initial
acceleration is obtained for them.
"""

from __future__ import annotations

import json
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any, Literal, Protocol, TypeAlias, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError, NumericalError, StabilityError
from modalink.solvers.time._linalg import (
    Factorized,
    as_finite_float,
    as_nonnegative_int,
    as_positive_float,
    as_sparse_matrix,
    as_vector,
    check_symmetric,
    massless_rows,
    read_only,
)
from modalink.solvers.time.spectrum import highest_frequency
from modalink.vocabulary import FloatArray

__all__ = [
    "LinearSystem",
    "Load",
    "LoadLike",
    "State",
    "TimeHistory",
    "TimeIntegrator",
    "initial_acceleration",
]


@runtime_checkable
class Load(Protocol):
    """A load history: anything with ``at(t)`` returning the load vector ``R(t)`` (shape (n,))."""

    def at(self, t: float) -> ArrayLike:
        """Load vector at time ``t``."""
        ...


#: What :class:`LinearSystem` accepts as a load: a :class:`Load`, a callable ``R(t)`` or
#: ``None`` (no load).
LoadLike: TypeAlias = Load | Callable[[float], ArrayLike] | None


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """The linear equations of motion ``M U'' + C U' + K U = R(t)`` over the free DOFs.

    Parameters
    ----------
    K
        Stiffness matrix, symmetric, shape ``(n, n)`` (any scipy.sparse format or dense;
        stored as a CSR copy whose arrays are read-only).
    M
        Mass matrix, symmetric, may be singular: rows that are entirely zero are massless
        DOFs (:attr:`massless_dofs`).
    C
        Damping matrix, symmetric, or ``None`` for no damping.
    load
        ``R(t)``: a :class:`Load` (``load.at(t)``), a callable ``load(t)``, or ``None``
        for free vibration. Must return a finite vector of shape ``(n,)``.
    omega_max
        Optional known highest circular frequency [rad/s] of ``(K, M)``; when given the
        stability checks of the conditionally stable integrators use it instead of
        computing it (:attr:`highest_frequency`).

    Raises
    ------
    InputError
        Non-square, mismatched, non-finite or non-symmetric matrices, a load that is
        neither callable nor a :class:`Load`, a bad ``omega_max``.
    """

    K: sp.csr_array
    M: sp.csr_array
    C: sp.csr_array | None = None
    load: LoadLike = None
    omega_max: float | None = None

    def __post_init__(self) -> None:
        K = as_sparse_matrix(self.K, "K")
        M = as_sparse_matrix(self.M, "M")
        C = None if self.C is None else as_sparse_matrix(self.C, "C")
        n = K.shape[0]
        for name, mat in (("M", M), ("C", C)):
            if mat is not None and mat.shape != K.shape:
                raise InputError(f"{name} must have the shape of K {K.shape}, got {mat.shape}")
        check_symmetric(K, "K")
        check_symmetric(M, "M")
        if C is not None:
            check_symmetric(C, "C")
            if C.nnz == 0:
                C = None
        if n == 0:
            raise InputError("the system has no DOF (K has shape (0, 0))")
        if self.load is not None and not (isinstance(self.load, Load) or callable(self.load)):
            raise InputError(
                f"load must be a callable R(t), an object with at(t) or None, got {self.load!r}"
            )
        if self.omega_max is not None:
            as_positive_float(self.omega_max, "omega_max")
        for name, mat in (("K", K), ("M", M), ("C", C)):
            if mat is not None:
                for arr in (mat.data, mat.indices, mat.indptr):
                    arr.flags.writeable = False
            object.__setattr__(self, name, mat)

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return int(self.K.shape[0])

    @cached_property
    def massless_dofs(self) -> NDArray[np.intp]:
        """Indices of the massless DOFs (rows of ``M`` entirely zero), read-only."""
        idx = massless_rows(self.M)
        idx.flags.writeable = False
        return idx

    @cached_property
    def massive_dofs(self) -> NDArray[np.intp]:
        """Indices of the DOFs with mass (complement of :attr:`massless_dofs`), read-only."""
        mask = np.ones(self.n, dtype=bool)
        mask[self.massless_dofs] = False
        idx = np.flatnonzero(mask)
        idx.flags.writeable = False
        return idx

    def load_at(self, t: float) -> FloatArray:
        """Load vector ``R(t)``, validated (fresh array of shape ``(n,)``).

        Raises
        ------
        InputError
            If the load returns a wrong shape or non-finite values.
        """
        fn = self._load_function
        if fn is None:
            return np.zeros(self.n)
        return as_vector(fn(t), self.n, "R(t)", t)

    @cached_property
    def _load_function(self) -> Callable[[float], ArrayLike] | None:
        """The load as a plain callable, resolved once (protocol checks are slow)."""
        if self.load is None:
            return None
        if isinstance(self.load, Load):
            return self.load.at
        return self.load

    @cached_property
    def highest_frequency(self) -> float:
        """Highest circular frequency ``omega_max`` [rad/s] of ``(K, M)``.

        ``omega_max`` if it was given, else computed once (and cached) by
        :func:`modalink.solvers.time.spectrum.highest_frequency` (massless DOFs
        condensed out).
        """
        if self.omega_max is not None:
            return float(self.omega_max)
        return highest_frequency(self.K, self.M)


def _rows(mat: sp.csr_array, rows: NDArray[np.intp]) -> sp.csr_array:
    return sp.csr_array(mat[rows])


def _block(mat: sp.csr_array, rows: NDArray[np.intp], cols: NDArray[np.intp]) -> sp.csr_array:
    return sp.csr_array(mat[rows][:, cols])


def initial_acceleration(
    system: LinearSystem, u0: ArrayLike | None, v0: ArrayLike | None, t: float = 0.0
) -> FloatArray:
    """Initial acceleration from the equations of motion at ``t``.

    Without massless DOFs, solves ``M A0 = R(t) - C V0 - K U0``.

    With massless DOFs ``z`` (rows of ``M`` entirely zero) and massive DOFs ``m``, the
    massless DOFs are *statically condensed* (their equations carry no inertia):

    1. their displacement is taken in quasi-static equilibrium with the given massive
       displacements, ``K_zz u_z* = R_z - K_zm U0_m - C_z. V0``;
    2. the massive accelerations solve
       ``M_mm A0_m = R_m - K_mm U0_m - K_mz u_z* - C_m. V0``, i.e. the equations of motion
       of the condensed (Guyan) system;
    3. the massless accelerations follow the massive ones through the twice
       differentiated constraint, ``A0_z = -K_zz^-1 K_zm A0_m`` (exact for undamped
       massless rows under a load that varies at most linearly at ``t``; the damping
       term would need the jerk and is neglected).

    The given ``U0_z`` is *not* used for the massive accelerations: supply ``U0`` with its
    massless part in equilibrium (``U0_z = u_z*``), otherwise the massless DOFs jump to
    equilibrium in the first step and their velocity/acceleration histories start with a
    transient.

    Parameters
    ----------
    system
        The equations of motion.
    u0, v0
        Initial displacement and velocity, shape ``(n,)`` (``None`` for zeros).
    t
        Time at which the load is evaluated.

    Returns
    -------
    numpy.ndarray
        ``A0``, shape ``(n,)``.

    Raises
    ------
    SingularSystemError
        If ``M`` restricted to the massive DOFs, or ``K`` restricted to the massless DOFs,
        is singular.
    """
    u = as_vector(u0, system.n, "u0")
    v = as_vector(v0, system.n, "v0")
    t = as_finite_float(t, "t")
    r = system.load_at(t)
    z = system.massless_dofs
    m = system.massive_dofs
    if m.size == 0:
        raise InputError("M is entirely zero: no DOF has mass")
    damping = np.zeros(system.n) if system.C is None else system.C @ v
    if z.size == 0:
        mfac = Factorized(system.M, "the mass matrix M")
        return mfac.solve(r - damping - system.K @ u)
    kzz = Factorized(
        _block(system.K, z, z),
        "K restricted to the massless DOFs (a massless DOF without stiffness?)",
    )
    kzm = _block(system.K, z, m)
    kmz = _block(system.K, m, z)
    kmm = _block(system.K, m, m)
    u_m = u[m]
    u_z = kzz.solve(r[z] - kzm @ u_m - damping[z])
    mmm = Factorized(_block(system.M, m, m), "M restricted to the massive DOFs")
    a = np.empty(system.n)
    a[m] = mmm.solve(r[m] - kmm @ u_m - kmz @ u_z - damping[m])
    a[z] = -kzz.solve(kzm @ a[m])
    return a


@dataclass(frozen=True, eq=False)
class State:
    """The state at one step (arrays read-only).

    Attributes
    ----------
    step
        Step number ``k`` (0 for the initial state).
    t
        Time ``k dt`` [s].
    u, v, a
        Displacement, velocity and acceleration, shape ``(n,)``.
    """

    step: int
    t: float
    u: FloatArray
    v: FloatArray
    a: FloatArray


class _OutputSelector:
    """Which DOFs (or combinations) a :class:`TimeHistory` stores.

    ``outputs`` is ``None`` (all DOFs), a 1-D integer index array (or boolean mask of
    length ``n``), or a ``(k, n)`` dense or sparse selector matrix.
    """

    def __init__(self, outputs: Any, n: int) -> None:
        self.n = n
        self.indices: NDArray[np.intp] | None = None
        self.matrix: Any = None
        self.kind: Literal["all", "indices", "matrix"]
        if outputs is None:
            self.kind = "all"
            self.size = n
            return
        if sp.issparse(outputs):
            mat = sp.csr_array(outputs, dtype=float)
            self._set_matrix(mat, outputs)
            return
        try:
            arr = np.asarray(outputs)
        except (TypeError, ValueError) as exc:
            raise InputError(
                f"outputs must be indices or a (k, {n}) matrix, got {outputs!r}"
            ) from exc
        if arr.ndim == 1 and arr.dtype == bool:
            if arr.shape != (n,):
                raise InputError(f"a boolean outputs mask must have shape ({n},), got {arr.shape}")
            arr = np.flatnonzero(arr)
        if arr.ndim == 1 and (arr.size == 0 or np.issubdtype(arr.dtype, np.integer)):
            idx = arr.astype(np.intp)
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                bad = idx[(idx < 0) | (idx >= n)][0]
                raise InputError(f"output DOF index {int(bad)} outside [0, {n})")
            self.kind = "indices"
            self.indices = read_only(idx.copy())
            self.size = int(idx.size)
            return
        if arr.ndim == 2 and np.issubdtype(arr.dtype, np.number):
            self._set_matrix(np.array(arr, dtype=float), outputs)
            return
        raise InputError(
            f"outputs must be a 1-D index array or a (k, {n}) selector matrix, got {outputs!r}"
        )

    def _set_matrix(self, mat: Any, original: Any) -> None:
        if mat.ndim != 2 or mat.shape[1] != self.n:
            raise InputError(f"an outputs matrix must have shape (k, {self.n}), got {mat.shape}")
        data = mat.data if sp.issparse(mat) else mat
        if not np.all(np.isfinite(data)):
            raise InputError("the outputs matrix has non-finite entries")
        self.kind = "matrix"
        self.matrix = mat
        self.size = int(mat.shape[0])

    def apply(self, x: FloatArray) -> FloatArray:
        """Select from ``x`` of shape ``(n,)`` or ``(n, m)``."""
        if self.kind == "all":
            return x
        if self.kind == "indices":
            return x[self.indices]
        out: FloatArray = np.asarray(self.matrix @ x)
        return out


@dataclass(frozen=True, eq=False)
class TimeHistory:
    """A collected time history (arrays read-only).

    Attributes
    ----------
    t
        Times, shape ``(n_steps + 1,)``, ``t[k] = k dt``.
    u
        Displacements of the outputs, shape ``(n_steps + 1, k)``.
    v, a
        Velocities and accelerations of the outputs (same shape) or ``None`` when not
        stored.
    dofs
        The output DOF indices when ``outputs`` was an index array (or mask), else
        ``None`` (all DOFs, or combinations given by a selector matrix; see
        :attr:`outputs`).
    outputs
        ``"all"``, ``"indices"`` or ``"matrix"``.
    dt
        Time step [s].
    integrator
        Integrator name, e.g. ``"newmark"``.
    parameters
        Integrator parameters (read-only mapping of JSON-friendly values).
    seconds
        Wall-clock time of :meth:`TimeIntegrator.solve`, factorization included [s].
    """

    t: FloatArray
    u: FloatArray
    v: FloatArray | None
    a: FloatArray | None
    dofs: NDArray[np.intp] | None
    outputs: str
    dt: float
    integrator: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        for name in ("t", "u", "v", "a", "dofs"):
            arr = getattr(self, name)
            if arr is not None:
                arr.flags.writeable = False

    @property
    def n_steps(self) -> int:
        """Number of steps (``len(t) - 1``)."""
        return int(self.t.size - 1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (lists and plain numbers) of the whole history."""
        return {
            "integrator": self.integrator,
            "parameters": dict(self.parameters),
            "dt": self.dt,
            "n_steps": self.n_steps,
            "seconds": self.seconds,
            "outputs": self.outputs,
            "dofs": None if self.dofs is None else self.dofs.tolist(),
            "t": self.t.tolist(),
            "u": self.u.tolist(),
            "v": None if self.v is None else self.v.tolist(),
            "a": None if self.a is None else self.a.tolist(),
        }

    def to_json(self, **kwargs: Any) -> str:
        """:meth:`to_dict` serialised with :func:`json.dumps` (``kwargs`` passed on)."""
        return json.dumps(self.to_dict(), **kwargs)


#: What an integrator's internal march yields per step: (u, v, a), fresh arrays.
RawStates: TypeAlias = Iterator[tuple[FloatArray, FloatArray, FloatArray]]


def _guarded(raw: RawStates) -> RawStates:
    """Advance ``raw`` with floating-point overflow warnings silenced, step by step.

    A diverging state is reported as :class:`NumericalError` by the caller; the
    ``errstate`` is entered around each ``next`` only, so it does not leak into the code
    that consumes the generator.
    """
    while True:
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                item = next(raw)
            except StopIteration:
                return
        yield item


class TimeIntegrator(ABC):
    """Base class of the time integrators (strategy interface).

    Subclasses implement :attr:`name`, :meth:`parameters` and :meth:`_march`; the
    conditionally stable ones also :meth:`critical_time_step`.
    """

    @property
    @abstractmethod
    def name(self) -> str:
        """Short integrator name, e.g. ``"newmark"``."""

    @abstractmethod
    def parameters(self) -> dict[str, Any]:
        """The integrator's parameters as a JSON-friendly dict."""

    def critical_time_step(self, system: LinearSystem) -> float:
        """Largest stable time step for ``system`` [s] (``inf``: unconditionally stable)."""
        return math.inf

    def check_time_step(self, system: LinearSystem, dt: float) -> None:
        """Raise :class:`~modalink.exceptions.StabilityError` if ``dt`` is not below the limit.

        Raises
        ------
        StabilityError
            If ``dt >= critical_time_step(system)``; the message quotes both numbers.
        """
        dt_cr = float(self.critical_time_step(system))
        if math.isfinite(dt_cr) and dt >= dt_cr:
            raise StabilityError(
                f"time step dt = {float(dt)!r} s is not below the stability limit "
                f"dt_cr = {dt_cr!r} s of {self!r} (highest frequency "
                f"omega_max = {self._governing_frequency(system)!r} rad/s)"
            )

    def _governing_frequency(self, system: LinearSystem) -> float:
        """The ``omega_max`` quoted by :meth:`check_time_step`."""
        return float(system.highest_frequency)

    @abstractmethod
    def _march(
        self, system: LinearSystem, u0: FloatArray, v0: FloatArray, dt: float, n_steps: int
    ) -> RawStates:
        """Prepare eagerly (factor), then return an iterator of ``(u, v, a)`` for steps 0..n."""

    def iterate(
        self,
        system: LinearSystem,
        u0: ArrayLike | None,
        v0: ArrayLike | None,
        dt: float,
        n_steps: int,
    ) -> Iterator[State]:
        """States from ``t = 0`` to ``t = n_steps dt``, one at a time.

        Arguments are checked, the step checked against the stability limit and the
        effective matrix factored when this is *called*; the returned generator then
        yields ``n_steps + 1`` :class:`State` objects (the first is the initial state).

        Parameters
        ----------
        system
            The equations of motion.
        u0, v0
            Initial displacement and velocity, shape ``(n,)`` (``None`` for zeros).
        dt
            Time step [s], finite and > 0.
        n_steps
            Number of steps, integer >= 0.

        Returns
        -------
        Iterator[State]
            Generator of the states.

        Raises
        ------
        InputError
            Bad arguments (the message quotes the value).
        StabilityError
            ``dt`` not below the stability limit of a conditionally stable integrator.
        NumericalError
            (from the generator) if the state becomes non-finite.
        """
        u, v, dt, n_steps = self._checked_arguments(system, u0, v0, dt, n_steps)
        raw = self._march(system, u, v, dt, n_steps)
        return self._states(raw, dt)

    def _checked_arguments(
        self,
        system: LinearSystem,
        u0: ArrayLike | None,
        v0: ArrayLike | None,
        dt: float,
        n_steps: int,
    ) -> tuple[FloatArray, FloatArray, float, int]:
        """Validate the arguments of :meth:`iterate` and check the step's stability."""
        if not isinstance(system, LinearSystem):
            raise InputError(f"system must be a LinearSystem, got {system!r}")
        dt = as_positive_float(dt, "dt")
        n_steps = as_nonnegative_int(n_steps, "n_steps")
        u = as_vector(u0, system.n, "u0")
        v = as_vector(v0, system.n, "v0")
        self.check_time_step(system, dt)
        return u, v, dt, n_steps

    def _states(self, raw: RawStates, dt: float) -> Iterator[State]:
        for k, (u, v, a) in enumerate(_guarded(raw)):
            # a NaN or inf anywhere makes the sum non-finite (three reductions, no temporaries);
            # only then are the entries checked one by one (the sum may also overflow)
            if not math.isfinite(float(u.sum()) + float(v.sum()) + float(a.sum())) and not (
                np.isfinite(u).all() and np.isfinite(v).all() and np.isfinite(a).all()
            ):
                raise NumericalError(
                    f"{self!r}: the state became non-finite at step {k} (t = {k * dt!r} s)"
                )
            yield State(step=k, t=k * dt, u=read_only(u), v=read_only(v), a=read_only(a))

    def _collect(
        self,
        system: LinearSystem,
        u0: ArrayLike | None,
        v0: ArrayLike | None,
        dt: float,
        n_steps: int,
        selector: _OutputSelector,
        velocities: bool,
        accelerations: bool,
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        states = self.iterate(system, u0, v0, dt, n_steps)
        U = np.empty((n_steps + 1, selector.size))
        V = np.empty_like(U) if velocities else None
        A = np.empty_like(U) if accelerations else None
        for s in states:
            U[s.step] = selector.apply(s.u)
            if V is not None:
                V[s.step] = selector.apply(s.v)
            if A is not None:
                A[s.step] = selector.apply(s.a)
        return U, V, A

    def solve(
        self,
        system: LinearSystem,
        u0: ArrayLike | None,
        v0: ArrayLike | None,
        dt: float,
        n_steps: int,
        outputs: Any = None,
        *,
        velocities: bool = True,
        accelerations: bool = True,
    ) -> TimeHistory:
        """Integrate and collect a :class:`TimeHistory`.

        Parameters
        ----------
        system, u0, v0, dt, n_steps
            As for :meth:`iterate`.
        outputs
            ``None`` (store all DOFs), a 1-D integer index array or boolean mask of the
            DOFs to store, or a ``(k, n)`` dense/sparse selector matrix (stores
            ``outputs @ u`` etc.).
        velocities, accelerations
            Whether to store ``v`` and ``a`` (else ``None`` in the history).

        Returns
        -------
        TimeHistory
            ``u`` (and ``v``, ``a``) of shape ``(n_steps + 1, k)``.

        Raises
        ------
        InputError, StabilityError, NumericalError
            As for :meth:`iterate`; :class:`InputError` for bad ``outputs``.
        """
        start = time.perf_counter()
        if not isinstance(system, LinearSystem):
            raise InputError(f"system must be a LinearSystem, got {system!r}")
        selector = _OutputSelector(outputs, system.n)
        n_steps_checked = as_nonnegative_int(n_steps, "n_steps")
        U, V, A = self._collect(
            system, u0, v0, dt, n_steps_checked, selector, velocities, accelerations
        )
        dt_f = float(dt)
        t: FloatArray = np.asarray(np.arange(n_steps_checked + 1) * dt_f, dtype=np.float64)
        return TimeHistory(
            t=t,
            u=U,
            v=V,
            a=A,
            dofs=selector.indices,
            outputs=selector.kind,
            dt=dt_f,
            integrator=self.name,
            parameters=self.parameters(),
            seconds=time.perf_counter() - start,
        )

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.parameters().items())
        return f"{type(self).__name__}({params})"
