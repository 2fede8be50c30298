"""Size limits of a request, checked before the work starts.

A scene or an argument that would take hours, or more memory than the machine has, is refused
up front with :class:`~modalink.exceptions.LimitError`: the message names the file, the key, the
estimate and the environment variable that raises the limit. The defaults suit a workstation;
raise a limit by setting its variable, e.g. ``MODALINK_MAX_MEMORY_GB=64``.

============================  ==========  ===================================================
variable                      default     what it bounds
============================  ==========  ===================================================
``MODALINK_MAX_SCENE_MB``     16          size of a scene file (read before parsing)
``MODALINK_MAX_ELEMENTS``     1 000 000   beam elements after ``subdivide``
``MODALINK_MAX_STEPS``        1 000 000   time steps of one transient (duration / dt)
``MODALINK_MAX_POSITIONS``    10 000      crank positions of one sweep
``MODALINK_MAX_MEMORY_GB``    4           estimated memory of one dense array set
                                          (dense eigen-solver: 4 n² × 8 B; transient
                                          outputs: steps × series × 8 B)
============================  ==========  ===================================================

This module is a leaf (it imports only :mod:`modalink.exceptions`), so every layer may use it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from modalink.exceptions import InputError, LimitError

__all__ = ["LIMITS", "Limit", "check_limit", "limit_value"]


@dataclass(frozen=True, slots=True)
class Limit:
    """One limit: its environment variable, default, unit scale and what it counts.

    Attributes
    ----------
    variable
        Environment variable that overrides the default.
    default
        Default value, in the variable's unit.
    scale
        Factor from the variable's unit to the counted quantity (e.g. 2**30 for GB -> bytes).
    what
        The counted quantity in words, for messages.
    """

    variable: str
    default: float
    scale: float
    what: str


LIMITS: dict[str, Limit] = {
    "scene_bytes": Limit("MODALINK_MAX_SCENE_MB", 16.0, 2.0**20, "bytes"),
    "elements": Limit("MODALINK_MAX_ELEMENTS", 1_000_000.0, 1.0, "elements"),
    "steps": Limit("MODALINK_MAX_STEPS", 1_000_000.0, 1.0, "time steps"),
    "positions": Limit("MODALINK_MAX_POSITIONS", 10_000.0, 1.0, "crank positions"),
    "memory_bytes": Limit("MODALINK_MAX_MEMORY_GB", 4.0, 2.0**30, "bytes"),
}


def limit_value(name: str) -> float:
    """The current value of limit ``name`` (environment variable, else default), counted units.

    Raises
    ------
    InputError
        If the environment variable is not a positive number.
    """
    lim = LIMITS[name]
    text = os.environ.get(lim.variable)
    if text is None or not text.strip():
        return lim.default * lim.scale
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise InputError(f"environment: {lim.variable}: expected a number > 0, got {text!r}")
    return value * lim.scale


def _human(name: str, amount: float) -> str:
    if LIMITS[name].what == "bytes":
        for unit, size in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20)):
            if amount >= size:
                return f"{amount / size:.3g} {unit}"
        return f"{amount:.0f} bytes"
    return f"{amount:.4g} {LIMITS[name].what}"


def check_limit(name: str, estimate: float, *, file: str, key: str, detail: str) -> None:
    """Refuse a request whose ``estimate`` exceeds limit ``name``.

    Parameters
    ----------
    name
        A key of :data:`LIMITS`.
    estimate
        The estimated amount, in counted units (bytes, steps, ...).
    file
        Scene file named in the message.
    key
        Key or argument that causes the amount, e.g. ``"analysis.transient.dt"``.
    detail
        How the estimate arises, e.g. ``"duration 1 s / dt 1e-07 s"``.

    Raises
    ------
    LimitError
        If ``estimate`` exceeds the limit.
    """
    limit = limit_value(name)
    if estimate > limit:
        lim = LIMITS[name]
        raise LimitError(
            file,
            key,
            f"{detail} needs about {_human(name, estimate)}, over the limit of "
            f"{_human(name, limit)}; set {lim.variable} to raise it",
            estimate=estimate,
            limit=limit,
            variable=lim.variable,
        )
