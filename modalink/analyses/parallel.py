"""Work shared between MPI processes (``mpiexec -n P modalink sweep``), optional.

modalink runs in one process unless an MPI launcher started it with more than one: only then
(one of the launchers' size variables, :data:`SIZE_VARIABLES`, says more than 1) is
:mod:`mpi4py` imported and MPI initialised. A serial run never imports it, and modalink
without the ``mpi`` extra behaves exactly as before.

A failure on one process must end every process alike: :func:`collectively` runs a piece of
work on every process and then exchanges a flag, so that every process raises the same error
(the one of the lowest failing rank, rebuilt from its category and message) or none does.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import Any, TypeVar

from modalink.exceptions import BackendMissingError, InputError, ModalinkError, NumericalError

__all__ = [
    "RANK_VARIABLES",
    "SIZE_VARIABLES",
    "collectively",
    "launched_rank",
    "launched_size",
    "rank",
    "size",
    "world",
]

#: Environment variables in which MPI launchers give the number of processes (MPICH's Hydra:
#: ``PMI_SIZE`` and ``MPI_LOCALNRANKS``; Open MPI: ``OMPI_COMM_WORLD_SIZE``).
SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS")
#: Where they give the rank of a process.
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK")

T = TypeVar("T")


def launched_size(environ: Any = None) -> int:
    """The number of processes the launcher's environment announces (1 without a launcher).

    Parameters
    ----------
    environ
        The environment (default :data:`os.environ`).
    """
    env = os.environ if environ is None else environ
    sizes = [1]
    for name in SIZE_VARIABLES:
        try:
            sizes.append(int(env.get(name, "1")))
        except ValueError:
            continue
    return max(sizes)


def launched_rank(environ: Any = None) -> int:
    """The rank the launcher's environment gives this process (0 without a launcher).

    Read without initialising MPI: for what must happen before (an argument error is
    printed by rank 0 only).

    Parameters
    ----------
    environ
        The environment (default :data:`os.environ`).
    """
    env = os.environ if environ is None else environ
    for name in RANK_VARIABLES:
        try:
            return int(env[name])
        except (KeyError, ValueError):
            continue
    return 0


@functools.cache
def world() -> Any:
    """``mpi4py.MPI.COMM_WORLD`` when several processes run, else ``None`` (MPI untouched).

    Raises
    ------
    BackendMissingError
        A launcher started several processes but mpi4py is not installed.
    """
    if launched_size() <= 1:
        return None
    try:
        from mpi4py import MPI
    except ImportError as exc:
        raise BackendMissingError(
            f"started by an MPI launcher with {launched_size()} processes, but mpi4py is not "
            "installed: pip install -e '.[mpi]' (or run without mpiexec)"
        ) from exc
    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def size() -> int:
    """The number of processes sharing the work (1 in a serial run)."""
    comm = world()
    return 1 if comm is None else int(comm.Get_size())


def rank() -> int:
    """The rank of the calling process (0 in a serial run)."""
    comm = world()
    return 0 if comm is None else int(comm.Get_rank())


def collectively(comm: Any, work: Callable[[], T]) -> T:
    """Run ``work()`` on every process of ``comm``; raise the same error on all if one failed.

    Parameters
    ----------
    comm
        An mpi4py communicator, or ``None`` (serial: ``work()`` itself).
    work
        The piece of work of this process.

    Returns
    -------
    The value of ``work()`` on this process.

    Raises
    ------
    NumericalError, InputError, RuntimeError
        On every process, when ``work()`` raised on any: the lowest failing rank's error in
        its category (numerical failure, bad input, internal error) with its message.
    """
    if comm is None:
        return work()
    value: Any = None
    failure: tuple[str, str, str | None, str | None] | None = None
    origin: BaseException | None = None
    try:
        value = work()
    except Exception as exc:
        origin = exc
        failure = _describe(exc)
    failures = comm.allgather(failure)
    first = next((f for f in failures if f is not None), None)
    if first is not None:
        raise _rebuild(*first) from origin
    return value


def _describe(exc: BaseException) -> tuple[str, str, str | None, str | None]:
    """(category, message, file, key) of an error: what every process needs to rebuild it."""
    file, key = getattr(exc, "file", None), getattr(exc, "key", None)
    if isinstance(exc, NumericalError):
        return ("numerical", str(exc), file, key)
    if isinstance(exc, ModalinkError):
        return ("input", str(exc), file, key)
    return ("internal", f"{type(exc).__name__}: {exc}", None, None)


def _rebuild(category: str, message: str, file: str | None, key: str | None) -> Exception:
    """The error of :func:`_describe`, the same on every process."""
    exc: Exception
    if category == "numerical":
        exc = NumericalError(message)
    elif category == "input":
        exc = InputError(message)
    else:
        return RuntimeError(message)
    # the CLI reads them with getattr (cli.main._failure), as on the original error
    setattr(exc, "file", file)  # noqa: B010
    setattr(exc, "key", key)  # noqa: B010
    return exc
