"""SLEPc backend (optional extra ``pip install modalink[slepc]``): slepc4py eigensolvers.

* ``backend_options={"method": "krylovschur"}`` (default): Krylov-Schur with
  shift-and-invert (ST ``sinvert``, KSP ``preonly``, PC ``lu`` or ``cholesky`` with PETSc's
  own factorization), the generalized Hermitian problem type ``GHEP`` (``M`` may be
  singular: SLEPc purifies the eigenvectors, ``EPSSetPurify``), eigenvalues nearest the
  target ``sigma`` (``TARGET_MAGNITUDE``).
* ``{"method": "subspace"}``: SLEPc's own subspace iteration (EPS type ``subspace``) with
  the same spectral transformation.

The default ``sigma`` (``shift=None``) is that of the ARPACK backend, ``-1e-6 mean(k_ii) /
mean(m_ii)``: see :mod:`modalink.solvers.eigen.arpack`.

petsc4py / slepc4py are imported inside :func:`_solve` (a missing extra raises
:class:`~modalink.exceptions.BackendMissingError`), initialized with an empty argument list
(never the user's ``sys.argv``); all options are set under a prefix unique to the call,
``modalink_<random hex>_``, and deleted afterwards, and every PETSc object is destroyed.
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np

from modalink.exceptions import (
    BackendMissingError,
    ConvergenceError,
    InputError,
    SingularSystemError,
)
from modalink.solvers.eigen import dense
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution

__all__ = ["METHODS", "OPTIONS", "available"]

#: Accepted ``backend_options`` keys.
OPTIONS: frozenset[str] = frozenset({"method", "ncv", "factorization"})
#: SLEPc EPS types selectable with ``backend_options["method"]``.
METHODS: tuple[str, ...] = ("krylovschur", "subspace")
_FACTORIZATIONS: tuple[str, ...] = ("lu", "cholesky")


def available() -> bool:
    """Return True if petsc4py and slepc4py can be imported."""
    try:
        _import()
    except BackendMissingError:
        return False
    return True


def _import() -> tuple[Any, Any]:
    """Import (and initialize with an empty argv) petsc4py and slepc4py."""
    try:
        import petsc4py
        import slepc4py
    except ImportError as exc:
        raise BackendMissingError(
            "solver='slepc' needs petsc4py and slepc4py: pip install modalink[slepc]"
        ) from exc
    petsc4py.init([])
    slepc4py.init([])
    from petsc4py import PETSc
    from slepc4py import SLEPc

    return PETSc, SLEPc


def _aij(PETSc: Any, A: Any) -> Any:
    """PETSc sequential AIJ matrix from a scipy CSR matrix."""
    n = A.shape[0]
    int_type = PETSc.IntType
    csr = (
        np.ascontiguousarray(A.indptr, dtype=int_type),
        np.ascontiguousarray(A.indices, dtype=int_type),
        np.ascontiguousarray(A.data, dtype=PETSc.ScalarType),
    )
    mat = PETSc.Mat().createAIJ(size=(n, n), csr=csr, comm=PETSc.COMM_SELF)
    mat.assemble()
    return mat


def _options(options: dict[str, Any], count: int, info: ProblemInfo) -> tuple[str, int | None, str]:
    method = options.get("method", "krylovschur")
    if method not in METHODS:
        raise InputError(f"unknown slepc method {method!r}, should be one of {', '.join(METHODS)}")
    factorization = options.get("factorization", "lu")
    if factorization not in _FACTORIZATIONS:
        raise InputError(
            f"unknown slepc factorization {factorization!r}, should be one of "
            f"{', '.join(_FACTORIZATIONS)}"
        )
    ncv = options.get("ncv")
    if ncv is not None:
        if isinstance(ncv, bool) or not isinstance(ncv, int | np.integer):
            raise InputError(f"backend_options['ncv'] must be an integer, got {ncv!r}")
        if not count < int(ncv) <= info.finite_size:
            raise InputError(
                f"backend_options['ncv'] = {ncv} must be > count = {count} and <= the finite "
                f"spectrum size {info.finite_size}"
            )
        ncv = int(ncv)
    return str(method), ncv, str(factorization)


def _solve(
    K: Any,
    M: Any,
    count: int,
    tolerance: float,
    shift: float | None,
    start: FloatArray | None,
    rng: np.random.Generator,
    *,
    info: ProblemInfo,
    max_iterations: int | None,
    options: dict[str, Any],
    deflate: FloatArray | None = None,
) -> RawSolution:
    """SLEPc Krylov-Schur or subspace iteration with shift-and-invert; see module notes.

    The initial space is ``start`` (if given) or one random vector from ``rng``. As for
    ARPACK, ``count >= finite_size - 1`` is delegated to the dense backend. ``deflate``:
    vectors whose span is deflated (``EPSSetDeflationSpace``), the interface's repair pass.

    Raises
    ------
    BackendMissingError
        petsc4py / slepc4py missing.
    ConvergenceError
        Fewer than ``count`` pairs converged; ``partial`` holds the converged ones.
    SingularSystemError
        The factorization of ``K - sigma M`` failed (zero pivot).
    """
    method, ncv, factorization = _options(options, count, info)
    if count >= info.finite_size - (0 if deflate is None else deflate.shape[1]) - 1:
        raw = dense._solve(
            K, M, count, tolerance, shift, start, rng,
            info=info, max_iterations=max_iterations, options={},
        )  # fmt: skip
        return RawSolution(raw.eigenvalues, raw.vectors, 1, "dense-fallback", shift)
    if factorization == "cholesky" and shift is not None and shift > 0.0:
        raise InputError(
            f"factorization 'cholesky' needs K - sigma M positive definite, not with the "
            f"positive shift {shift!r}; use 'lu'"
        )
    PETSc, SLEPc = _import()
    n = info.n
    sigma = info.suggested_shift if shift is None else float(shift)
    prefix = f"modalink_{uuid.uuid4().hex[:16]}_"
    opts = PETSc.Options()
    settings = {
        "eps_type": method,
        "st_type": "sinvert",
        "st_ksp_type": "preonly",
        "st_pc_type": factorization,
        "st_pc_factor_mat_solver_type": "petsc",
    }
    objects: list[Any] = []
    try:
        for key, value in settings.items():
            opts[prefix + key] = value
        A = _aij(PETSc, K)
        objects.append(A)
        B = _aij(PETSc, M)
        objects.append(B)
        eps = SLEPc.EPS().create(comm=PETSc.COMM_SELF)
        objects.append(eps)
        eps.setOptionsPrefix(prefix)
        eps.setOperators(A, B)
        eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
        eps.setTarget(sigma)
        if ncv is None:
            ncv = min(max(2 * count + 1, 20), info.finite_size)
        eps.setDimensions(nev=count, ncv=ncv)
        eps.setTolerances(tol=tolerance, max_it=max_iterations)
        st = eps.getST()
        st.setShift(sigma)
        eps.setFromOptions()
        space = start if start is not None else rng.standard_normal((n, 1))
        init: list[Any] = []
        for j in range(space.shape[1]):
            v = A.createVecRight()
            v.setArray(np.ascontiguousarray(space[:, j], dtype=PETSc.ScalarType))
            init.append(v)
            objects.append(v)
        eps.setInitialSpace(init)
        if deflate is not None:
            defl: list[Any] = []
            for j in range(deflate.shape[1]):
                v = A.createVecRight()
                v.setArray(np.ascontiguousarray(deflate[:, j], dtype=PETSc.ScalarType))
                defl.append(v)
                objects.append(v)
            eps.setDeflationSpace(defl)
        try:
            eps.solve()
        except PETSc.Error as exc:
            raise SingularSystemError(
                f"SLEPc failed factoring K - sigma M at sigma = {sigma:.3e} "
                f"(PETSc error {exc}); move the shift or check the supports"
            ) from exc
        nconv = int(eps.getConverged())
        iterations = int(eps.getIterationNumber())
        take = min(nconv, count)
        lam = np.empty(take)
        vec = np.empty((n, take))
        vr = A.createVecRight()
        objects.append(vr)
        for i in range(take):
            value = eps.getEigenpair(i, vr)
            lam[i] = float(np.real(value))
            vec[:, i] = np.real(vr.getArray())
        detail = str(eps.getType())  # what SLEPc really ran (the prefixed options applied)
        if take < count:
            reason = eps.getConvergedReason()
            raise ConvergenceError(
                f"SLEPc {method} converged {nconv} of {count} eigenpairs in {iterations} "
                f"iterations (reason {reason}, sigma = {sigma:.3e}, tol = {tolerance:g})",
                partial=RawSolution(lam, vec, iterations, detail, sigma),
            )
        return RawSolution(lam, vec, iterations, detail, sigma)
    finally:
        for obj in reversed(objects):
            obj.destroy()
        for key in settings:
            opts.delValue(prefix + key)
