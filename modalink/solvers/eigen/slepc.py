"""SLEPc backend (optional extra ``pip install modalink[slepc]``): slepc4py eigensolvers.

* ``backend_options={"method": "krylovschur"}`` (default): Krylov-Schur with
  shift-and-invert (ST ``sinvert``, KSP ``preonly``, PC ``lu`` or ``cholesky`` with PETSc's
  own factorization), the generalized Hermitian problem type ``GHEP`` (``M`` may be
  singular: SLEPc purifies the eigenvectors, ``EPSSetPurify``), eigenvalues nearest the
  target ``sigma`` (``TARGET_MAGNITUDE``).
* ``{"method": "subspace"}``: SLEPc's own subspace iteration (EPS type ``subspace``) with
  the same spectral transformation.

Default shift (``shift=None``): ``sigma = 0``, as for ARPACK (see
:mod:`modalink.solvers.eigen.arpack`): the former default ``-1e-6 mean(k_ii) / mean(m_ii)``
lies far below the wanted eigenvalues of refined models, near or above the lowest ones on
fine meshes, and Krylov-Schur then needs many more iterations or converges to other modes.
A singular ``K`` (rigid-body modes, a mechanism) is refused with a
:class:`~modalink.exceptions.SingularSystemError` suggesting a negative ``shift``
(``info.suggested_shift``, which then finds them as modes), by the same tests as ARPACK's
:func:`~modalink.solvers.eigen._linalg.factorize`, applied to PETSc's own pivots:

* an exactly zero pivot: PETSc's factorization raises ``PETSC_ERR_MAT_LU_ZRPVT`` (the ST's
  KSP errors on failure) and it is translated. PETSc's zero-pivot test is *absolute*,
  ``|pivot| <= zeropivot`` with default ``100 eps = 2.2e-14`` whatever the scale of ``K``:
  a rounding-level pivot of a steel beam (``k_ii`` up to 1e9-1e10, pivot ~1e-12) passes it
  and the rigid-body modes come back as eigenvalues ~1e-7, while a model in small units
  would have genuine pivots refused. So for ``sigma = 0`` the tolerance is set to 0
  (``st_pc_factor_zeropivot``, only exact zeros) with no pivot shift
  (``st_pc_factor_shift_type none``), and
* after the factorization (``EPSSetUp``, before any iteration) the pivots (the diagonal of
  PETSc's factor, ``MatGetDiagonal``) are checked for the smallest/largest ratio
  ``< SINGULAR_PIVOT_RATIO`` (or non-finite): the scale-free test of ARPACK, at the cost of
  one pass over ``n`` numbers. The pivots differ from SuperLU's only through the ordering
  (PETSc's ``nd`` against SuperLU's minimum degree): for beam models with a null space the
  ratio is ~1e-20 either way and for supported ones the two agree within a factor 2, so
  only a ``K`` within a factor ~2 of the bound is judged differently. Where SuperLU's
  cancellation is exact and PETSc's is not (a long chain of identical springs: SuperLU pivot
  exactly 0, PETSc's ``nd`` ratio up to ~1e-12 at 4e4 DOFs) the backend does not refuse;
  with ``shift=None`` the interface's zero-eigenvalue check still does.

For ``sigma != 0`` PETSc's defaults stay (a pivot ``<= 2.2e-14`` is reported as "sigma is an
eigenvalue"); ARPACK has no pivot-ratio test there either.

With ``sigma = 0`` the transformed spectrum ``1 / lambda`` spreads as ``lambda_count /
lambda_1``. For a nearly singular ``K`` that passes the test (e.g. a free beam held by
springs of 1e-10 of its stiffness: pivot ratio ~1e-10, ``lambda_8 / lambda_1`` ~1e7) the LU
path returns the upper modes with relative residuals ~1e-7, which the certificate rejects,
while Cholesky gives ~1e-11 there. So the default ``factorization="auto"`` is Cholesky for
``sigma <= 0`` (``K - sigma M`` positive semi-definite; the same speed as LU on the refined
paper linkage, 0.17-0.19 s against 0.20-0.25 s at 1e4 DOFs, 2.9-3.1 s for both at 1e5) and LU
for a positive shift (an indefinite ``K - sigma M``).

petsc4py / slepc4py are imported inside :func:`_solve` (a missing extra raises
:class:`~modalink.exceptions.BackendMissingError`), initialized with an empty argument list
(never the user's ``sys.argv``); all options are set under a prefix unique to the call,
``modalink_<random hex>_``, and deleted afterwards, and every PETSc object is destroyed.
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
import scipy.sparse as sp

from modalink.exceptions import (
    BackendMissingError,
    ConvergenceError,
    InputError,
    SingularSystemError,
)
from modalink.solvers.eigen import dense
from modalink.solvers.eigen._linalg import SINGULAR_PIVOT_RATIO, singular_k_advice
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution

__all__ = ["METHODS", "OPTIONS", "available"]

#: Accepted ``backend_options`` keys.
OPTIONS: frozenset[str] = frozenset({"method", "ncv", "factorization"})
#: SLEPc EPS types selectable with ``backend_options["method"]``.
METHODS: tuple[str, ...] = ("krylovschur", "subspace")
_FACTORIZATIONS: tuple[str, ...] = ("lu", "cholesky")
#: ``PETSC_ERR_MAT_LU_ZRPVT``: the error code of a zero pivot in a PETSc factorization.
_ZERO_PIVOT_ERROR = 71


def _petsc_error(PETSc: Any, exc: BaseException) -> Any:
    """The ``PETSc.Error`` behind ``exc``, or None.

    slepc4py 3.26 can surface an error raised inside ``EPSSetUp`` (e.g. the zero pivot) as
    ``SystemError: ... returned a result with an exception set`` whose cause is the
    ``PETSc.Error``; follow the chain.
    """
    seen: set[int] = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, PETSc.Error):
            return cur
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return None


def _factor_failure(
    PETSc: Any, exc: BaseException, sigma: float, info: ProblemInfo
) -> SingularSystemError | None:
    """The SingularSystemError for a failed ``K - sigma M`` factorization, or None."""
    err = _petsc_error(PETSc, exc)
    if err is None:
        return None
    ierr = getattr(err, "ierr", None)
    if ierr == _ZERO_PIVOT_ERROR:
        if sigma == 0.0:
            return SingularSystemError(
                f"K is singular (the factorization found a zero pivot): "
                f"{singular_k_advice(info.suggested_shift)}"
            )
        return SingularSystemError(
            f"K - sigma M is singular at shift sigma={sigma!r} (sigma is an eigenvalue); "
            "move the shift slightly"
        )
    return SingularSystemError(
        f"SLEPc failed factoring K - sigma M at sigma = {sigma:.3e} "
        f"(PETSc error {ierr}); move the shift or check the supports"
    )


def _check_pivots(pivots: FloatArray, info: ProblemInfo) -> None:
    """ARPACK's pivot-ratio test (``sigma = 0``) on the pivots of PETSc's factor of ``K``.

    Raises
    ------
    SingularSystemError
        Smallest/largest ``|pivot|`` below ``SINGULAR_PIVOT_RATIO``, or a non-finite pivot.
    """
    d = np.abs(np.asarray(pivots, dtype=float))
    if d.size == 0:
        return
    if not np.all(np.isfinite(d)):
        raise SingularSystemError(
            f"K is singular (the factorization has a non-finite pivot): "
            f"{singular_k_advice(info.suggested_shift)}"
        )
    top = float(d.max())
    ratio = float(d.min() / top) if top > 0.0 else 0.0
    if ratio < SINGULAR_PIVOT_RATIO:
        raise SingularSystemError(
            f"K is numerically singular or too ill-conditioned for double precision "
            f"(smallest/largest pivot {ratio:.2e} < {SINGULAR_PIVOT_RATIO:g}): "
            f"{singular_k_advice(info.suggested_shift)}"
        )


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


def _with_diagonal(A: Any) -> sp.csr_matrix:
    """``A`` (CSR) with every diagonal entry stored, explicit zeros where it had none.

    PETSc's factorizations need the diagonal in the nonzero structure: without it a DOF with
    no stiffness at all fails with "Matrix is missing diagonal entries" (an error of the
    wrong kind) instead of the zero pivot that it is.
    """
    A = sp.csr_matrix(A)
    n = A.shape[0]
    rows = np.repeat(np.arange(n), np.diff(A.indptr))
    if np.count_nonzero(A.indices == rows) == n:
        return A
    coo = sp.coo_matrix(
        (
            np.r_[A.data, np.zeros(n)],
            (np.r_[rows, np.arange(n)], np.r_[A.indices, np.arange(n)]),
        ),
        shape=A.shape,
    )
    out = coo.tocsr()  # sums the duplicates, keeps the explicit zeros
    out.sort_indices()
    return out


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


def _vecs(PETSc: Any, A: Any, X: FloatArray, objects: list[Any]) -> list[Any]:
    """The columns of ``X`` as PETSc vectors of ``A``'s layout (registered in ``objects``)."""
    out: list[Any] = []
    for j in range(X.shape[1]):
        v = A.createVecRight()
        v.setArray(np.ascontiguousarray(X[:, j], dtype=PETSc.ScalarType))
        out.append(v)
        objects.append(v)
    return out


def _options(options: dict[str, Any], count: int, info: ProblemInfo) -> tuple[str, int | None, str]:
    method = options.get("method", "krylovschur")
    if method not in METHODS:
        raise InputError(f"unknown slepc method {method!r}, should be one of {', '.join(METHODS)}")
    factorization = options.get("factorization", "auto")
    if factorization not in (*_FACTORIZATIONS, "auto"):
        raise InputError(
            f"unknown slepc factorization {factorization!r}, should be one of "
            f"{', '.join(_FACTORIZATIONS)} or 'auto'"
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
        The factorization of ``K - sigma M`` failed (zero pivot), or for ``sigma = 0``
        (the default) its pivots show ``K`` singular (see the module notes).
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
    sigma = 0.0 if shift is None else float(shift)
    if factorization == "auto":  # K - sigma M is positive (semi)definite for sigma <= 0
        factorization = "cholesky" if sigma <= 0.0 else "lu"
    prefix = f"modalink_{uuid.uuid4().hex[:16]}_"
    opts = PETSc.Options()
    settings = {
        "eps_type": method,
        "st_type": "sinvert",
        "st_ksp_type": "preonly",
        "st_pc_type": factorization,
        "st_pc_factor_mat_solver_type": "petsc",
        "st_pc_factor_shift_type": "none",
    }
    if sigma == 0.0:  # exact zeros only; the scale-free pivot-ratio test follows the setup
        settings["st_pc_factor_zeropivot"] = "0"
    objects: list[Any] = []
    try:
        for key, value in settings.items():
            opts[prefix + key] = value
        A = _aij(PETSc, _with_diagonal(K))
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
        eps.setInitialSpace(_vecs(PETSc, A, space, objects))
        if deflate is not None:
            eps.setDeflationSpace(_vecs(PETSc, A, deflate, objects))
        try:
            eps.setUp()  # the factorization of K - sigma M
        except (PETSc.Error, SystemError) as exc:
            failure = _factor_failure(PETSc, exc, sigma, info)
            if failure is None:
                raise
            raise failure from exc
        pc = st.getKSP().getPC()
        objects.append(pc)
        if pc.getFailedReason() != PETSc.PC.FailedReason.NOERROR:
            raise SingularSystemError(
                f"SLEPc failed factoring K - sigma M at sigma = {sigma:.3e} (PETSc PC "
                f"failed reason {pc.getFailedReason()}); move the shift or check the supports"
            )
        if sigma == 0.0:
            factor = pc.getFactorMatrix()
            objects.append(factor)
            pivots = factor.getDiagonal()
            objects.append(pivots)
            _check_pivots(np.array(pivots.getArray(), dtype=float), info)
        try:
            eps.solve()
        except (PETSc.Error, SystemError) as exc:
            failure = _factor_failure(PETSc, exc, sigma, info)
            if failure is None:
                raise
            raise failure from exc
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
