"""Atomic output files and folders.

A file is written to a temporary file in the same folder, then renamed; a report folder is
written into a staging folder beside it, then swapped in as a whole (:func:`staged_folder`). A
reader never sees a half-written file, and an interrupted run never destroys the previous
output nor leaves a folder that mixes two runs.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from modalink.exceptions import InputError

__all__ = [
    "REPORT_MARKER",
    "atomic_path",
    "check_report_folder",
    "staged_folder",
    "write_bytes",
    "write_json",
    "write_text",
]

REPORT_MARKER = "report.html"
"""The file that marks a folder as a modalink report (which a new report may replace)."""


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path
        The final file. Its folder is created if missing.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; outputs get the usual mode
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def check_report_folder(path: str | Path, name: str = "out_dir") -> None:
    """Refuse a report folder that :func:`staged_folder` must not replace as a whole.

    A missing folder, an empty one or an earlier report (it holds :data:`REPORT_MARKER`) may
    be replaced; a folder with other content, or one that contains the current folder, not.

    Parameters
    ----------
    path
        The report folder.
    name
        The argument or option named in the message.

    Raises
    ------
    InputError
        If the folder may not be replaced.
    """
    target = Path(path)
    if not str(path).strip():
        raise InputError(f"{name}: expected a folder path, got {str(path)!r}")
    if target.exists() and not target.is_dir():
        raise InputError(f"{name}: {str(path)!r} is not a folder")
    if not target.is_dir():
        return
    here = Path.cwd().resolve()
    resolved = target.resolve()
    if resolved == here or resolved in here.parents:
        raise InputError(
            f"{name}: {str(path)!r} contains the current folder; a report folder is replaced "
            "as a whole, give a subfolder"
        )
    if any(target.iterdir()) and not (target / REPORT_MARKER).is_file():
        raise InputError(
            f"{name}: folder {str(path)!r} is not empty and holds no {REPORT_MARKER}; a report "
            "folder is replaced as a whole, give a new or empty folder or an earlier report"
        )


@contextlib.contextmanager
def staged_folder(path: str | Path) -> Iterator[Path]:
    """Yield an empty staging folder beside ``path``; on success it replaces ``path`` whole.

    The swap (rename the old folder aside, rename the staging folder in, delete the old one)
    runs with SIGINT and SIGTERM blocked, so an interruption comes before it (the old folder
    stays as it was, the staging folder is deleted) or after it (the new folder is complete).

    Parameters
    ----------
    path
        The final folder (see :func:`check_report_folder` for what may be replaced).

    Raises
    ------
    InputError
        If ``path`` may not be replaced.
    """
    check_report_folder(path)
    target = Path(path)
    parent = target.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.staging-", dir=parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(staging, 0o777 & ~umask)  # mkdtemp creates 0700; folders get the usual mode
        yield staging
        old = staging.with_name(staging.name.replace(".staging-", ".old-", 1))
        with _signals_blocked():
            if target.is_dir():
                os.rename(target, old)
            os.rename(staging, target)
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """SIGINT and SIGTERM held back (delivered on exit) where the platform can block them."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - Windows
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write bytes atomically (flushed to disk before the rename)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Write text (UTF-8) atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, document: Any) -> Path:
    """Write one JSON document atomically (numpy arrays and scalars become lists and floats)."""
    return write_text(path, json.dumps(document, default=json_default, indent=1) + "\n")


def json_default(obj: Any) -> Any:
    """``json.dumps`` fallback for numpy arrays and scalars."""
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot serialise {type(obj).__name__}")
