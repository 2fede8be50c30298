"""Domain exceptions of modalink, all in one place.

User-input errors are :class:`ValueError` subclasses whose messages quote the bad value.
Numerical failures carry what the caller needs to act on them (the free motion, the partial
result). The CLI maps :class:`InputError` to exit status 2 and :class:`NumericalError` to 3.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "BackendMissingError",
    "CertificateError",
    "ConvergenceError",
    "InputError",
    "Interrupted",
    "KinematicsError",
    "LimitError",
    "ModalinkError",
    "NumericalError",
    "SceneError",
    "SingularSystemError",
    "StabilityError",
]


class ModalinkError(Exception):
    """Base class of every error modalink raises on purpose."""


class InputError(ModalinkError, ValueError):
    """Bad user input (arguments, options); the message quotes the bad value."""


class SceneError(InputError):
    """A scene file is malformed: names the file, the key and the bad value.

    Parameters
    ----------
    file
        Path of the scene file (or ``"<scene>"`` for an in-memory scene).
    key
        Dotted key path, e.g. ``"elements[3].vecxz"``.
    message
        What is wrong and what is expected, quoting the value.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        self.file = file
        self.key = key
        self.message = message
        super().__init__(f"{file}: {key}: {message}")


class LimitError(SceneError):
    """A request too large to start: the estimate exceeds a limit (:mod:`modalink.limits`).

    Attributes
    ----------
    estimate, limit
        The estimated amount and the limit, in the same unit (bytes, steps, ...).
    variable
        The environment variable that raises the limit.
    """

    def __init__(
        self, file: str, key: str, message: str, *, estimate: float, limit: float, variable: str
    ) -> None:
        self.estimate = estimate
        self.limit = limit
        self.variable = variable
        super().__init__(file, key, message)


class StabilityError(InputError):
    """A time step or integrator parameter outside the stable range (quotes both numbers)."""


class BackendMissingError(ModalinkError, ImportError):
    """An optional backend's packages are not installed; names the extra to install."""


class NumericalError(ModalinkError):
    """A numerical failure: no convergence, a singular system, a failed certificate."""


class SingularSystemError(NumericalError):
    """A singular (reduced) system: a mechanism, a missing support.

    Attributes
    ----------
    description
        The free motion in words.
    null_vectors
        The free motions found, shape ``(n_free_dofs, k)``, or ``None``.
    """

    def __init__(self, description: str, null_vectors: Any = None) -> None:
        self.description = description
        self.null_vectors = null_vectors
        super().__init__(description)


class ConvergenceError(NumericalError):
    """An iteration did not converge; ``partial`` holds what it had when it stopped."""

    def __init__(self, message: str, partial: Any = None) -> None:
        self.partial = partial
        super().__init__(message)


class CertificateError(NumericalError):
    """An eigen-solution failed its certificate; ``result`` holds the uncertified solution."""

    def __init__(self, message: str, result: Any = None) -> None:
        self.result = result
        super().__init__(message)


class KinematicsError(NumericalError):
    """A mechanism position that cannot be assembled, or a singular (toggle) position.

    Attributes
    ----------
    angle
        Crank angle in radians where it happened.
    sigma_min
        Smallest singular value of the constraint Jacobian there (``nan`` if unknown).
    """

    def __init__(self, message: str, angle: float, sigma_min: float) -> None:
        self.angle = angle
        self.sigma_min = sigma_min
        super().__init__(message)


class Interrupted(BaseException):
    """SIGTERM received (SIGINT is :class:`KeyboardInterrupt`); ``signum`` is the signal.

    A :class:`BaseException`, like :class:`KeyboardInterrupt`, so that ``except Exception``
    blocks do not swallow it.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"interrupted by signal {signum}")
