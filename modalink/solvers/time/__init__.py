"""Time integration of linear structural dynamics: direct Newmark family and modal superposition.

Direct path on ``M U'' + C U' + K U = R(t)`` (:class:`LinearSystem`; ``M`` may be
singular with massless DOFs): :class:`Newmark` (Bathe's form), :class:`HHT`,
:class:`GeneralizedAlpha`, :class:`CentralDifference`; modal path:
:class:`ModalSuperposition`. All are :class:`TimeIntegrator` strategies with
``iterate(system, u0, v0, dt, n_steps)`` (generator of :class:`State`) and
``solve(...)`` (a :class:`TimeHistory`). Damping helpers in
:mod:`modalink.solvers.time.damping`; ``omega_max`` in
:mod:`modalink.solvers.time.spectrum`.
"""

from modalink.solvers.time.damping import modal_damping_matrix, rayleigh, rayleigh_from_ratios
from modalink.solvers.time.interface import (
    LinearSystem,
    Load,
    LoadLike,
    State,
    TimeHistory,
    TimeIntegrator,
    initial_acceleration,
)
from modalink.solvers.time.modal import ModalSuperposition, linear_load_recurrence
from modalink.solvers.time.newmark import (
    HHT,
    CentralDifference,
    GeneralizedAlpha,
    Newmark,
    NewmarkConstants,
    NewmarkFamily,
    critical_omega_dt,
)
from modalink.solvers.time.spectrum import highest_frequency

__all__ = [
    "HHT",
    "CentralDifference",
    "GeneralizedAlpha",
    "LinearSystem",
    "Load",
    "LoadLike",
    "ModalSuperposition",
    "Newmark",
    "NewmarkConstants",
    "NewmarkFamily",
    "State",
    "TimeHistory",
    "TimeIntegrator",
    "critical_omega_dt",
    "highest_frequency",
    "initial_acceleration",
    "linear_load_recurrence",
    "modal_damping_matrix",
    "rayleigh",
    "rayleigh_from_ratios",
]
