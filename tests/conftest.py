"""Shared pytest configuration: skip ``@pytest.mark.slepc`` tests without the slepc extra."""

from __future__ import annotations

import importlib.util

import pytest


def slepc_available() -> bool:
    """Return True if petsc4py and slepc4py are importable (the ``slepc`` extra)."""
    return all(importlib.util.find_spec(m) is not None for m in ("petsc4py", "slepc4py"))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if slepc_available():
        return
    skip = pytest.mark.skip(
        reason="slepc extra not installed (petsc4py/slepc4py): pip install modalink[slepc]"
    )
    for item in items:
        if item.get_closest_marker("slepc") is not None:
            item.add_marker(skip)
