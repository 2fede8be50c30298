"""Validation at the public entries of the analyses: types, values and the scene's name.

Every public analysis function checks its arguments here first, so that a wrong type raises
:class:`~modalink.exceptions.InputError` quoting the value (never a raw ``TypeError`` or
``AttributeError`` from deep inside), and :func:`in_scene` makes an input error raised by a
lower layer that knows no file (``"count = 100 exceeds the finite spectrum size 63"``) name
the scene file and the key it came from.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Iterator
from typing import Any

import numpy as np

from modalink.exceptions import InputError, LimitError, SceneError, StabilityError
from modalink.scene.types import Scene

_KEY = re.compile(
    r"^((?:analysis|damping|model|materials|sections|elements|mechanism)"
    r"[\w.\[\]-]*): (.*)$",
    re.DOTALL,
)

__all__ = ["in_scene", "require_choice", "require_int", "require_number", "require_scene"]


def require_scene(function: str, scene: Any) -> Scene:
    """``scene`` if it is a :class:`~modalink.scene.Scene`, else an :class:`InputError`."""
    if not isinstance(scene, Scene):
        hint = " (load it first: modalink.load_scene(path))" if isinstance(scene, str) else ""
        raise InputError(
            f"{function}: scene: expected a Scene, got {scene!r} ({type(scene).__name__}){hint}"
        )
    return scene


def require_number(function: str, name: str, value: Any, *, positive: bool = False) -> float:
    """``value`` as a finite float (``> 0`` if ``positive``), else an :class:`InputError`."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(
            f"{function}: {name}: expected a number, got {value!r} ({type(value).__name__})"
        )
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{function}: {name}: expected a finite number, got {value!r}")
    if positive and x <= 0.0:
        raise InputError(f"{function}: {name}: must be > 0, got {value!r}")
    return x


def require_int(function: str, name: str, value: Any, *, minimum: int) -> int:
    """``value`` as an int ``>= minimum``, else an :class:`InputError`."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InputError(
            f"{function}: {name}: expected an integer, got {value!r} ({type(value).__name__})"
        )
    if value < minimum:
        raise InputError(f"{function}: {name}: must be >= {minimum}, got {value!r}")
    return int(value)


def require_choice(function: str, name: str, value: Any, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, else an :class:`InputError`."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(
            f"{function}: {name}: expected one of {', '.join(map(repr, choices))}, got {value!r}"
        )
    return value


@contextlib.contextmanager
def in_scene(scene: Scene, key: str) -> Iterator[None]:
    """Re-raise an input error that names no file as a :class:`SceneError` of ``scene``/``key``.

    Errors that already name their file (a :class:`SceneError`) and stability errors (their
    type matters to callers) pass through unchanged.
    """
    try:
        yield
    except LimitError as exc:  # from a layer that knows no file (e.g. solve_modes)
        if exc.file == scene.file:
            raise
        raise LimitError(
            scene.file,
            key,
            exc.message,
            estimate=exc.estimate,
            limit=exc.limit,
            variable=exc.variable,
        ) from exc
    except (SceneError, StabilityError):
        raise
    except InputError as exc:
        text = str(exc)
        prefix = f"{scene.file}: "
        if text.startswith(prefix):  # names the file already, perhaps the key too
            text = text[len(prefix) :]
            named = _KEY.match(text)
            if named is not None:
                key, text = named.group(1), named.group(2)
        raise SceneError(scene.file, key, text) from exc
