"""The single entry point of the modal path: :func:`solve_modes` and its result :class:`Modes`.

``K phi = omega^2 M phi`` with ``K``, ``M`` sparse symmetric over the free DOFs, ``K``
positive (semi-)definite and ``M`` positive semi-definite (massless DOFs are zero rows).
The inputs are validated here, a backend hook ``_solve`` of one of the modules
``dense``, ``subspace``, ``arpack``, ``slepc`` computes raw eigenpairs, and
:mod:`modalink.solvers.eigen.certificate` normalizes and certifies them.
"""

from __future__ import annotations

import importlib
import math
import numbers
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp

from modalink.exceptions import (
    CertificateError,
    ConvergenceError,
    InputError,
    SingularSystemError,
)
from modalink.limits import check_limit
from modalink.solvers.eigen._linalg import factorize, m_orthonormalize, shifted
from modalink.solvers.eigen._types import FloatArray, ProblemInfo, RawSolution, RngLike
from modalink.solvers.eigen.certificate import Certificate, certify, normalize
from modalink.vocabulary import DEFAULT_SEED, DEFAULT_SOLVER, SOLVERS, SolverName, frozen

__all__ = ["DEFAULT_SEED", "SOLVERS", "SYMMETRY_RTOL", "Modes", "problem_info", "solve_modes"]

DENSE_ARRAYS = 4
"""n x n arrays of 8 B the dense backend holds at once (K, M, the eigenvectors, LAPACK work)."""
#: Relative tolerance of the symmetry check, ``max|A - A^T| <= rtol * max|A|``.
SYMMETRY_RTOL = 1e-10
#: Repair passes (backend run deflated against the modes found) when modes were missed.
MAX_DEFLATION_PASSES = 2


@dataclass(frozen=True)
class Modes:
    """Certified natural modes of ``(K, M)``.

    Attributes
    ----------
    eigenvalues
        ``lambda = omega^2``, ascending, shape ``(count,)``.
    frequencies_hz
        ``sqrt(max(lambda, 0)) / (2 pi)``.
    shapes
        M-orthonormal mode shapes ``(n, count)``, largest-magnitude component positive.
    certificate
        The checks (residuals, M-orthogonality, Sturm count, rounding check) and run data.
    massless_dofs
        Number of massless DOFs (zero rows of ``M``).
    dofs
        Number of DOFs ``n``.
    solver
        Backend name.
    massless_index
        Indices of the massless DOFs.
    """

    eigenvalues: FloatArray
    frequencies_hz: FloatArray
    shapes: FloatArray
    certificate: Certificate
    massless_dofs: int
    dofs: int
    solver: str
    massless_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    def __post_init__(self) -> None:
        object.__setattr__(self, "eigenvalues", frozen(self.eigenvalues))
        object.__setattr__(self, "frequencies_hz", frozen(self.frequencies_hz))
        object.__setattr__(self, "shapes", frozen(self.shapes))
        object.__setattr__(self, "massless_index", frozen(self.massless_index, np.intp))

    @property
    def count(self) -> int:
        """Number of modes."""
        return int(self.eigenvalues.size)

    def to_json(self, include_shapes: bool = False) -> dict[str, Any]:
        """Return the result in the JSON format of docs/cli.md §2.1.

        Parameters
        ----------
        include_shapes
            Add ``"shapes"``: a list of ``count`` lists of ``n`` numbers (one per mode).

        Returns
        -------
        dict
            ``{"solver", "count", "frequencies_hz", "eigenvalues", "certificate",
            "massless_dofs", "dofs"}`` (+ ``"shapes"``).
        """
        out: dict[str, Any] = {
            "solver": self.solver,
            "count": self.count,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "eigenvalues": [float(v) for v in self.eigenvalues],
            "certificate": self.certificate.to_json(),
            "massless_dofs": int(self.massless_dofs),
            "dofs": int(self.dofs),
        }
        if include_shapes:
            out["shapes"] = [[float(x) for x in col] for col in self.shapes.T]
        return out


def _as_csr(A: Any, name: str) -> sp.csr_matrix:
    dtype = getattr(A, "dtype", None)
    if dtype is not None and not (
        np.issubdtype(dtype, np.floating) or np.issubdtype(dtype, np.integer)
    ):
        raise InputError(
            f"{name} must be a real matrix (the eigenproblem is real symmetric), got dtype "
            f"{dtype}; an imaginary part would be dropped"
        )
    if sp.issparse(A):
        out = sp.csr_matrix(A, dtype=float)
    elif isinstance(A, np.ndarray):
        if A.ndim != 2:
            raise InputError(f"{name} must be a 2-D matrix, got an array of shape {A.shape}")
        out = sp.csr_matrix(np.asarray(A, dtype=float))
    else:
        raise InputError(
            f"{name} must be a scipy.sparse matrix or a 2-D numpy array, got {type(A).__name__}"
        )
    if not np.all(np.isfinite(out.data)):
        bad = out.data[~np.isfinite(out.data)][0]
        raise InputError(f"{name} has non-finite entries (e.g. {bad!r})")
    out.sum_duplicates()
    return out


def _check_symmetric(A: sp.csr_matrix, name: str) -> None:
    scale = float(abs(A).max()) if A.nnz else 0.0
    diff = A - A.T
    asym = float(abs(diff).max()) if diff.nnz else 0.0
    if asym > SYMMETRY_RTOL * scale:
        raise InputError(
            f"{name} is not symmetric: max |{name} - {name}^T| = {asym:.3e} exceeds "
            f"{SYMMETRY_RTOL:g} * max |{name}| = {SYMMETRY_RTOL * scale:.3e}"
        )


def problem_info(K: Any, M: Any) -> ProblemInfo:
    """Massless DOFs, finite spectrum size and eigenvalue scales of a validated pencil.

    Parameters
    ----------
    K, M
        Sparse CSR matrices of the same square shape.

    Returns
    -------
    ProblemInfo
        See :class:`modalink.solvers.eigen._types.ProblemInfo`.
    """
    n = K.shape[0]
    row_abs = np.asarray(abs(M).sum(axis=1)).ravel()
    massless = row_abs == 0.0
    k_diag = np.asarray(K.diagonal(), dtype=float)
    m_diag = np.asarray(M.diagonal(), dtype=float)
    pos = m_diag > 0
    if pos.any():
        lambda_ref = float(np.max(k_diag[pos] / m_diag[pos]))
        lambda_mean = float(np.mean(k_diag[pos]) / np.mean(m_diag[pos]))
    else:
        lambda_ref = lambda_mean = 0.0
    if not lambda_ref > 0.0:
        lambda_ref = lambda_mean = 1.0
    return ProblemInfo(
        n=n,
        massless=massless,
        finite_size=int(n - np.count_nonzero(massless)),
        lambda_ref=lambda_ref,
        lambda_mean=lambda_mean if lambda_mean > 0 else lambda_ref,
        # a rigid-body mode's computed eigenvalue is rounding, ~1e-16 lambda_ref; genuine modes
        # of fine or stiff models reach 1e-13 lambda_ref (a 1e4-DOF frame), so only
        # eigenvalues at the limit of double precision count as zero
        zero_tolerance=1e-14 * lambda_ref,
    )


def _resolve_seed(seed: RngLike) -> tuple[np.random.Generator, int | None]:
    if seed is None:
        return np.random.default_rng(DEFAULT_SEED), DEFAULT_SEED
    if isinstance(seed, np.random.Generator):
        return seed, None
    if isinstance(seed, numbers.Integral) and not isinstance(seed, bool):
        if int(seed) < 0:
            raise InputError(f"seed must be non-negative, got {seed!r}")
        return np.random.default_rng(int(seed)), int(seed)
    raise InputError(f"seed must be a numpy Generator, an int or None, got {seed!r}")


def _validate_scalar_args(
    count: Any,
    solver: Any,
    tolerance: Any,
    shift: Any,
    on_failure: Any,
    max_iterations: Any,
    backend_options: Any,
) -> None:
    if isinstance(count, bool) or not isinstance(count, numbers.Integral):
        raise InputError(f"count must be an integer, got {count!r}")
    if int(count) < 1:
        raise InputError(f"count must be >= 1, got {count!r}")
    if not isinstance(solver, str) or solver not in SOLVERS:
        raise InputError(f"unknown solver {solver!r}, should be one of {', '.join(SOLVERS)}")
    if (
        isinstance(tolerance, bool)
        or not isinstance(tolerance, numbers.Real)
        or not 0.0 < float(tolerance) < 1.0
    ):
        raise InputError(f"tolerance must be a number in (0, 1), got {tolerance!r}")
    if shift is not None and (
        isinstance(shift, bool)
        or not isinstance(shift, numbers.Real)
        or not math.isfinite(float(shift))
    ):
        raise InputError(f"shift must be a finite number or None, got {shift!r}")
    if on_failure not in ("raise", "warn"):
        raise InputError(f"on_failure must be 'raise' or 'warn', got {on_failure!r}")
    if max_iterations is not None and (
        isinstance(max_iterations, bool)
        or not isinstance(max_iterations, numbers.Integral)
        or int(max_iterations) < 1
    ):
        raise InputError(
            f"max_iterations must be a positive integer or None, got {max_iterations!r}"
        )
    if backend_options is not None and not isinstance(backend_options, dict):
        raise InputError(f"backend_options must be a dict or None, got {backend_options!r}")


def _validate_start(start: Any, n: int, finite_size: int) -> FloatArray | None:
    if start is None:
        return None
    S = np.array(start, dtype=float)
    if S.ndim == 1:
        S = S[:, None]
    if S.ndim != 2 or S.shape[0] != n or not 1 <= S.shape[1] <= finite_size:
        raise InputError(
            f"wrong start dimensions {np.shape(start)}, should be ({n}, m) with "
            f"1 <= m <= {finite_size}"
        )
    if not np.all(np.isfinite(S)):
        raise InputError("start has non-finite entries")
    return S


def _build(
    K: Any,
    M: Any,
    raw: RawSolution,
    *,
    info: ProblemInfo,
    solver: str,
    shift: float | None,
    seed: int | None,
    t0: float,
    deflation_passes: int = 0,
) -> Modes:
    lam, shapes = normalize(K, M, raw.eigenvalues, raw.vectors)
    operator, sigma = _flexibility_operator(K, M, raw, info)
    seconds = time.perf_counter() - t0
    backend = solver if not raw.detail else f"{solver}:{raw.detail}"
    cert = certify(
        K,
        M,
        lam,
        shapes,
        zero_tolerance=info.zero_tolerance,
        shift=shift,
        iterations=raw.iterations,
        seconds=seconds,
        backend=backend,
        seed=seed,
        shift_used=raw.shift,
        deflation_passes=deflation_passes,
        operator=operator,
        operator_shift=sigma,
    )
    return Modes(
        eigenvalues=lam,
        frequencies_hz=np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi),
        shapes=shapes,
        certificate=cert,
        massless_dofs=int(np.count_nonzero(info.massless)),
        dofs=info.n,
        solver=solver,
        massless_index=np.flatnonzero(info.massless),
    )


def _missed(cert: Certificate) -> bool:
    """True if the Sturm count shows eigenvalues below the bound that were not returned."""
    return (not cert.sturm_ok) and cert.sturm_count > cert.sturm_expected >= 0


def _flexibility_operator(
    K: Any, M: Any, raw: RawSolution, info: ProblemInfo
) -> tuple[Callable[[FloatArray], FloatArray] | None, float]:
    """``(K - sigma M)^{-1}`` for the certificate's rounding check, and ``sigma``.

    The backend's own factorization when it passes one (ARPACK, subspace); otherwise one
    SuperLU factorization here (SLEPc, dense). ``None`` if ``K - sigma M`` is singular (the
    check is then skipped, and says so).
    """
    sigma = 0.0 if raw.shift is None else float(raw.shift)
    if raw.operator is not None:
        return raw.operator, sigma
    try:
        lu = factorize(shifted(K, M, sigma), sigma=sigma, suggested_shift=info.suggested_shift)
    except SingularSystemError:
        return None, sigma
    return lu.solve, sigma


def _merge(
    K: Any,
    M: Any,
    modes: Modes,
    first: RawSolution,
    extra: RawSolution,
    count: int,
    shift: float | None,
) -> RawSolution:
    """Rayleigh-Ritz on the union of the modes found and a deflated pass; the wanted ones."""
    Z = m_orthonormalize(np.column_stack([modes.shapes, extra.vectors]), M, drop=1e-10)
    Kr = Z.T @ (K @ Z)
    theta, Q = np.linalg.eigh(0.5 * (Kr + Kr.T))
    if shift is None or shift <= 0.0:
        idx = np.arange(min(count, theta.size))
    else:
        idx = np.sort(np.argsort(np.abs(theta - shift), kind="stable")[:count])
    return RawSolution(
        theta[idx],
        Z @ Q[:, idx],
        modes.certificate.iterations + extra.iterations,
        first.detail,
        first.shift,
        first.operator,
    )


def solve_modes(
    K: Any,
    M: Any,
    count: int,
    *,
    solver: SolverName = DEFAULT_SOLVER,
    tolerance: float = 1e-10,
    shift: float | None = None,
    start: Any = None,
    seed: RngLike = None,
    on_failure: Literal["raise", "warn"] = "raise",
    max_iterations: int | None = None,
    backend_options: dict[str, Any] | None = None,
    check_symmetry: bool = True,
) -> Modes:
    """Lowest natural modes of ``K phi = lambda M phi``, certified.

    Parameters
    ----------
    K
        Stiffness matrix ``(n, n)``, sparse (any format) or dense, symmetric, positive
        definite (positive semi-definite with rigid-body modes: then pass a negative
        ``shift``).
    M
        Mass matrix ``(n, n)``, symmetric positive semi-definite; zero rows are massless
        DOFs (lumped masses without rotary inertia) and have no finite mode.
    count
        Number of modes, ``1 <= count <= n - massless DOFs``.
    solver
        ``"subspace"`` (Bathe-Wilson subspace iteration, ours), ``"arpack"`` (scipy
        ``eigsh`` shift-invert), ``"slepc"`` (Krylov-Schur or subspace of SLEPc; needs
        ``pip install modalink[slepc]``) or ``"dense"`` (LAPACK, small models).
    tolerance
        Relative eigenvalue tolerance of the iterative backends (Bathe's criterion for
        ``subspace``, ``tol`` of ARPACK / SLEPc).
    shift
        Spectral shift ``sigma``: the backends factor ``K - sigma M``. ``None``: the
        structure is supported, ``sigma = 0`` (every backend). Negative: also the rigid-body
        modes (``lambda = 0``) are computed. Positive: the ``count`` modes nearest ``sigma``
        (an interior window; the Sturm check then counts the skipped modes below it).
    start
        Warm-start basis ``(n, m)`` (e.g. the modes at the previous crank position): the
        first ``m`` iteration vectors of ``subspace`` (``m <= q = min(2 count, count + 8)``),
        the initial space of SLEPc, the sum of its columns is ARPACK's ``v0``; ignored by
        ``dense``.
    seed
        Int seed or Generator of the random start vectors; ``None`` means seed 0, so
        results are reproducible by default.
    on_failure
        ``"raise"``: a failed certificate raises :class:`CertificateError`; ``"warn"``:
        a ``RuntimeWarning`` and the uncertified result.
    max_iterations
        Iteration limit (subspace: iterations, default 500; ARPACK: restarts; SLEPc:
        ``max_it``).
    backend_options
        Backend specific: subspace ``{"vectors": q, "residual_tolerance": 1e-9}``;
        arpack ``{"ncv": ...}``; slepc ``{"method": "krylovschur" | "subspace",
        "ncv": ..., "factorization": "lu" | "cholesky"}``.
    check_symmetry
        Check that ``K`` and ``M`` are symmetric (``|A - A^T| <= 1e-10 max |A|``, two sparse
        transposes and differences). ``False`` only for matrices symmetric by construction
        (e.g. the parametric model's, sums of symmetric pieces), where the check cannot fail;
        the certificate's residual and orthogonality checks run either way.

    Returns
    -------
    Modes
        Ascending, M-orthonormal, sign-normalized, with the certificate.

    Raises
    ------
    InputError
        Bad arguments (the message quotes the value).
    BackendMissingError
        ``solver="slepc"`` without petsc4py / slepc4py.
    SingularSystemError
        ``shift=None`` and ``K`` singular (rigid-body modes or a mechanism): either its
        factorization has a zero pivot or the solution contains eigenvalues
        ``|lambda| <= 1e-14 max(k_ii / m_ii)``; ``null_vectors`` then holds those modes.
    ConvergenceError
        The iteration did not converge; ``partial`` is a :class:`Modes` of what it had.
    CertificateError
        The certificate failed (``on_failure="raise"``); ``result`` is the :class:`Modes`.
    """
    _validate_scalar_args(
        count, solver, tolerance, shift, on_failure, max_iterations, backend_options
    )
    Kc = _as_csr(K, "K")
    if Kc.shape[0] != Kc.shape[1]:
        raise InputError(f"K must be square, got shape {Kc.shape}")
    n = Kc.shape[0]
    Mc = _as_csr(M, "M")
    if Mc.shape != (n, n):
        raise InputError(f"wrong M dimensions {Mc.shape}, should be ({n}, {n})")
    if check_symmetry:
        _check_symmetric(Kc, "K")
        _check_symmetric(Mc, "M")
    m_diag = Mc.diagonal()
    if np.any(m_diag < 0):
        i = int(np.flatnonzero(m_diag < 0)[0])
        raise InputError(f"M is not positive semi-definite: M[{i}, {i}] = {m_diag[i]!r} < 0")
    k_diag = Kc.diagonal()
    if np.any(k_diag < 0):
        i = int(np.flatnonzero(k_diag < 0)[0])
        raise InputError(f"K is not positive semi-definite: K[{i}, {i}] = {k_diag[i]!r} < 0")
    if solver == "dense":
        check_limit(
            "memory_bytes",
            DENSE_ARRAYS * 8.0 * n**2,
            file="solve_modes",
            key="solver",
            detail=f"the dense solver on {n} DOFs ({DENSE_ARRAYS} n x n arrays of 8 B)",
        )
    info = problem_info(Kc, Mc)
    count = int(count)
    if info.finite_size == 0:
        raise InputError(f"M is zero: no finite eigenvalues (n = {n})")
    if count > info.finite_size:
        raise InputError(
            f"count = {count} exceeds the finite spectrum size {info.finite_size} "
            f"(n = {n} DOFs, {n - info.finite_size} massless)"
        )
    start_arr = _validate_start(start, n, info.finite_size)
    generator, seed_used = _resolve_seed(seed)
    module = importlib.import_module(f"modalink.solvers.eigen.{solver}")
    options = dict(backend_options or {})
    unknown = sorted(set(options) - set(module.OPTIONS))
    if unknown:
        raise InputError(
            f"unknown backend_options {unknown} for solver {solver!r}, accepted: "
            f"{sorted(module.OPTIONS)}"
        )
    sigma = None if shift is None else float(shift)
    t0 = time.perf_counter()
    try:
        raw = module._solve(
            Kc,
            Mc,
            count,
            float(tolerance),
            sigma,
            start_arr,
            generator,
            info=info,
            max_iterations=max_iterations,
            options=options,
        )
    except ConvergenceError as exc:
        partial = exc.partial
        if isinstance(partial, RawSolution) and partial.vectors.shape[1] > 0:
            modes = _build(
                Kc, Mc, partial, info=info, solver=solver, shift=sigma, seed=seed_used, t0=t0
            )
            raise ConvergenceError(str(exc), partial=modes) from exc
        raise ConvergenceError(str(exc), partial=None) from exc
    modes = _build(Kc, Mc, raw, info=info, solver=solver, shift=sigma, seed=seed_used, t0=t0)
    passes = 0
    while solver != "dense" and passes < MAX_DEFLATION_PASSES and _missed(modes.certificate):
        found = np.array(modes.shapes)
        count_d = min(count, info.finite_size - found.shape[1])
        if count_d < 1:
            break
        try:
            extra = module._solve(
                Kc,
                Mc,
                count_d,
                float(tolerance),
                sigma,
                None,
                generator,
                info=info,
                max_iterations=max_iterations,
                options=options,
                deflate=found,
            )
        except ConvergenceError:
            break  # keep the result; its certificate reports the missed modes
        passes += 1
        merged = _merge(Kc, Mc, modes, raw, extra, count, sigma)
        modes = _build(
            Kc, Mc, merged, info=info, solver=solver, shift=sigma, seed=seed_used, t0=t0,
            deflation_passes=passes,
        )  # fmt: skip
    if shift is None:
        zero = np.abs(modes.eigenvalues) <= info.zero_tolerance
        if zero.any():
            k = int(np.count_nonzero(zero))
            raise SingularSystemError(
                f"K is singular or too ill-conditioned for double precision: {k} "
                f"eigenvalue(s) with |lambda| <= {info.zero_tolerance:.3e} = 1e-14 max(k_ii/m_ii) "
                "(rigid-body modes, a mechanism, or stiffness contrasts/element sizes beyond "
                "what can be resolved); to compute rigid-body modes pass a negative shift, e.g. "
                f"shift={info.suggested_shift:.3e}, or add supports, or soften the stiffest parts",
                null_vectors=np.array(modes.shapes[:, zero]),
            )
    cert = modes.certificate
    if not cert.passed:
        msg = f"eigen-solution ({modes.certificate.backend}) failed its certificate: " + "; ".join(
            cert.failures
        )
        if on_failure == "raise":
            raise CertificateError(msg, result=modes)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    return modes
