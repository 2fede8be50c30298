"""Scoped BLAS thread limits for loops of many small dense solves.

OpenBLAS's threads cost far more than they save on the small dense problems of a sweep or a
moving-linkage transient (projected eigenproblems, Gram matrices of a few hundred DOFs): with
two threads on two cores and anything else running, each call can be tens of times slower.
These context managers limit BLAS to one thread for such loops and restore the previous limit
afterwards; they leave large models alone. ``threadpoolctl`` does the work.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from threadpoolctl import threadpool_limits

__all__ = ["SMALL_MODEL_DOFS", "blas_threads", "small_model_threads"]

#: Below this many DOFs a loop of solves runs with one BLAS thread.
SMALL_MODEL_DOFS = 5000


@contextlib.contextmanager
def blas_threads(n: int | None) -> Iterator[None]:
    """Limit BLAS to ``n`` threads inside the block (``None``: leave it alone)."""
    if n is None:
        yield
        return
    with threadpool_limits(limits=n, user_api="blas"):
        yield


def small_model_threads(dofs: int) -> contextlib.AbstractContextManager[None]:
    """One BLAS thread for models below :data:`SMALL_MODEL_DOFS` DOFs, else no change."""
    return blas_threads(1 if dofs < SMALL_MODEL_DOFS else None)
