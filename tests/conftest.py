"""Shared pytest configuration: Hypothesis profiles; skip ``@pytest.mark.slepc`` without the extra;
the OpenSeesPy peer fixtures (``ops``, ``common``) of the peer tests.

Hypothesis runs derandomized by default (profile ``repeatable``: the same examples on every
machine and every run, so the README's test command cannot fail by chance on a user's first
try, and CI is reproducible). ``HYPOTHESIS_PROFILE=explore python -m pytest`` draws new random
examples, for developers hunting counterexamples.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from hypothesis import settings

settings.register_profile("repeatable", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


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


@pytest.fixture(scope="module")
def ops() -> Iterator[Any]:
    """OpenSeesPy (the independent peer), or the test skips with a reason; wiped afterwards."""
    module = pytest.importorskip(
        "openseespy.opensees",
        reason="openseespy is not installed (pip install openseespy): no peer to compare with",
    )
    yield module
    module.wipe()


@pytest.fixture(scope="module")
def common() -> ModuleType:
    """``benchmarks/common.py`` (the OpenSeesPy model builder shared with the benchmarks)."""
    benchmarks = str(Path(__file__).resolve().parents[1] / "benchmarks")
    sys.path.insert(0, benchmarks)
    try:
        import common as module
    finally:
        sys.path.remove(benchmarks)
    return module
