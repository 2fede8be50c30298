"""Normalization and certification of eigen-solutions, shared by every backend.

Every backend of :func:`modalink.solvers.eigen.solve_modes` returns raw approximate
eigenpairs; this module turns them into M-orthonormal, ascending, sign-normalized modes
(:func:`normalize`) and checks them (:func:`certify`):

* the relative residual ``||K phi - lambda M phi|| / max(||K phi||, |lambda| ||M phi||)``
  of every mode (with a rounding floor for rigid-body modes, see
  :func:`relative_residuals`),
* the M-orthogonality error ``max |Phi^T M Phi - I|``,
* the **Sturm count**: the number of eigenvalues below a bound ``sigma_s`` just above the
  highest returned eigenvalue, from the inertia of ``K - sigma_s M``, which must equal the
  number of returned modes below ``sigma_s`` (no mode was skipped),
* the **rounding check**: the gap between each eigenvalue and its flexibility Rayleigh
  quotient (:func:`rounding_gaps`), which shows when the model is too ill-conditioned (too
  fine a mesh, too stiff a part) for double precision to resolve the eigenvalue, something
  the residuals cannot see.

Choice of the Sturm bound
-------------------------
The returned eigenvalues are Rayleigh-Ritz values, so (Cauchy interlacing) each is an upper
bound of the true eigenvalue of the same index: a bound ``sigma_s > lambda_max`` has at least
as many eigenvalues below it as modes were returned if nothing was skipped, and more if a
mode is missing. The first bound is ``lambda_max + max(1e-6 |lambda_max|, z)`` with ``z``
the zero tolerance of the problem (it keeps the bound above rounding noise when only
rigid-body modes were requested: the bound is then ``lambda_max + z``); 1e-6 is far above
the eigenvalue error of a mode with a residual below 1e-8. If the count there is too large
the bound may sit on a cluster just above ``lambda_max`` (an eigenvalue not requested,
within 1e-6 relative), so the bound is moved down to ``lambda_max + max(1e-9 |lambda_max|,
z)``. If the count is still too large, either a mode is missing or ``count`` splits a
(numerically) repeated eigenvalue, whose other copies are legitimately not returned. The
bound is then moved *below* the top cluster of returned eigenvalues (those within 1e-6
relative of each other at the top): there the count must equal the number of returned modes
below it, which certifies every mode except the top cluster's completeness (reported in
``sturm_note``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla

from modalink.solvers.eigen._linalg import inertia_below
from modalink.solvers.eigen._types import FloatArray
from modalink.vocabulary import frozen, json_float

__all__ = [
    "FLEXIBILITY_SPREAD",
    "ROUNDING_THRESHOLD",
    "ORTHOGONALITY_THRESHOLD",
    "RESIDUAL_FLOOR",
    "RESIDUAL_THRESHOLD",
    "STURM_MARGIN",
    "Certificate",
    "certify",
    "normalize",
    "relative_residuals",
    "residuals_from_products",
    "rounding_gaps",
]

#: The rounding check (:func:`rounding_gaps`) covers the modes with ``lambda - sigma`` up to
#: this multiple of the lowest one's (beyond, the flexibility quotient loses digits itself).
FLEXIBILITY_SPREAD = 1e3
#: Largest accepted rounding gap (relative, in lambda) of a mode. The gap overestimates the
#: rounding error (20x to 200x on a refined cantilever, tests/test_eigen.py), so a passing
#: eigenvalue is good to about 1e-6 or better.
ROUNDING_THRESHOLD = 1e-5
#: Largest accepted relative residual of a mode.
RESIDUAL_THRESHOLD = 1e-8
#: Rounding floor of the residual denominator, relative to ``||K||_1 ||phi||``.
RESIDUAL_FLOOR = 1e-6
#: Largest accepted entry of ``|Phi^T M Phi - I|``.
ORTHOGONALITY_THRESHOLD = 1e-10
#: Relative distance of the first Sturm bound above the highest returned eigenvalue.
STURM_MARGIN = 1e-6
#: Relative distance of the tightened Sturm bound (cluster just above).
STURM_TIGHT_MARGIN = 1e-9


@dataclass(frozen=True)
class Certificate:
    """The checks of an eigen-solution.

    Attributes
    ----------
    relative_residuals
        ``||K phi - lambda M phi|| / max(||K phi||, |lambda| ||M phi||)`` per mode.
    max_relative_residual
        Their maximum (0 for no modes).
    max_orthogonality_error
        ``max |Phi^T M Phi - I|``.
    sturm_count
        Number of eigenvalues below ``sturm_bound`` (negative pivots of
        ``K - sturm_bound M``); -1 if it could not be obtained reliably.
    sturm_expected
        Number of returned eigenvalues below the bound plus ``skipped_below``.
    sturm_bound
        The bound ``sigma_s`` finally used (see the module notes on how it moves).
    sturm_ok
        ``sturm_count == sturm_expected`` (and the upper count is not smaller than the
        number of returned modes).
    sturm_method
        ``"splu"`` (sparse LDL^T pivots), ``"ldl"`` (dense) or ``"unreliable"``.
    sturm_note
        How the bound was chosen (``""`` in the normal case).
    skipped_below
        Eigenvalues below the lowest returned one that were legitimately not requested
        (only with a positive shift, an interior window; 0 otherwise).
    iterations
        Backend iterations.
    seconds
        Wall time of the backend solve and normalization (not the certification).
    backend
        Backend name with detail, e.g. ``"slepc:krylovschur"``.
    seed
        The integer seed of the start vectors, or ``None`` if a Generator was passed.
    shift
        The spectral shift the backend used (``None``: none; ARPACK and SLEPc use 0 by
        default).
    certify_seconds
        Wall time of the certification (the Sturm factorization dominates).
    residual_threshold, orthogonality_threshold
        The thresholds the solution was checked against.
    failures
        Messages of the failed checks (empty: passed).
    deflation_passes
        Repair passes of :func:`~modalink.solvers.eigen.solve_modes`: when the Sturm count
        showed missed modes (an iterative method can miss copies of a repeated eigenvalue,
        e.g. of a symmetric structure), the backend was run again deflated against the
        modes found and the union Rayleigh-Ritz projected.
    rounding_gaps
        Per mode, the relative gap between the eigenvalue and its flexibility Rayleigh
        quotient (:func:`rounding_gaps`): how many digits rounding leaves (NaN: not checked,
        for modes far above the lowest).
    max_rounding_gap
        The largest of them (0 when none was checked).
    rounding_threshold
        The largest accepted gap.
    rounding_note
        Why the check was skipped (``""`` when it ran).
    """

    relative_residuals: FloatArray
    max_relative_residual: float
    max_orthogonality_error: float
    sturm_count: int
    sturm_expected: int
    sturm_bound: float
    sturm_ok: bool
    sturm_method: str
    sturm_note: str = ""
    skipped_below: int = 0
    iterations: int = 0
    seconds: float = 0.0
    backend: str = ""
    seed: int | None = None
    shift: float | None = None
    certify_seconds: float = 0.0
    residual_threshold: float = RESIDUAL_THRESHOLD
    orthogonality_threshold: float = ORTHOGONALITY_THRESHOLD
    failures: tuple[str, ...] = field(default=())
    deflation_passes: int = 0
    rounding_gaps: FloatArray = field(default_factory=lambda: np.zeros(0))
    max_rounding_gap: float = 0.0
    rounding_threshold: float = ROUNDING_THRESHOLD
    rounding_note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "relative_residuals", frozen(self.relative_residuals))
        object.__setattr__(self, "rounding_gaps", frozen(self.rounding_gaps))

    @property
    def passed(self) -> bool:
        """True when residual, orthogonality and Sturm checks all pass."""
        return not self.failures

    def to_json(self) -> dict[str, Any]:
        """Return the certificate as a JSON-serializable dict (non-finite values -> None)."""
        return {
            "max_relative_residual": json_float(self.max_relative_residual),
            "max_orthogonality_error": json_float(self.max_orthogonality_error),
            "sturm_count": int(self.sturm_count),
            "sturm_ok": bool(self.sturm_ok),
            "iterations": int(self.iterations),
            "seconds": float(self.seconds),
            "relative_residuals": [json_float(float(r)) for r in self.relative_residuals],
            "sturm_expected": int(self.sturm_expected),
            "sturm_bound": json_float(self.sturm_bound),
            "sturm_method": self.sturm_method,
            "sturm_note": self.sturm_note,
            "skipped_below": int(self.skipped_below),
            "backend": self.backend,
            "seed": self.seed,
            "shift": None if self.shift is None else float(self.shift),
            "certify_seconds": float(self.certify_seconds),
            "residual_threshold": self.residual_threshold,
            "orthogonality_threshold": self.orthogonality_threshold,
            "passed": self.passed,
            "failures": list(self.failures),
            "deflation_passes": int(self.deflation_passes),
            "max_rounding_gap": json_float(self.max_rounding_gap),
            "rounding_gaps": [json_float(float(g)) for g in self.rounding_gaps],
            "rounding_threshold": self.rounding_threshold,
            "rounding_note": self.rounding_note,
        }


def _sign_normalize(Phi: FloatArray) -> FloatArray:
    """Flip each column so that its largest-magnitude component is positive.

    Ties within 1e-8 relative (symmetric mode shapes) go to the lowest index, so the choice
    does not depend on rounding.
    """
    out = Phi.copy()
    for j in range(out.shape[1]):
        a = np.abs(out[:, j])
        top = float(a.max()) if a.size else 0.0
        if top == 0.0:
            continue
        i = int(np.flatnonzero(a >= top * (1.0 - 1e-8))[0])
        if out[i, j] < 0:
            out[:, j] = -out[:, j]
    return out


def normalize(
    K: Any, M: Any, eigenvalues: FloatArray, vectors: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """M-orthonormalize, Rayleigh-Ritz polish, sort ascending and sign-normalize modes.

    The vectors are scaled to unit M-norm, M-orthonormalized (``W = G^{-1/2}``,
    ``G = Phi^T M Phi``), and the projected ``Phi^T K Phi`` is diagonalized (an M-orthonormal
    basis of each eigenspace for repeated eigenvalues; the Ritz values are the eigenvalue
    estimates). If ``G`` is
    numerically singular (duplicated or zero-mass vectors) the columns are only scaled to
    unit M-norm, so the certificate sees the defect instead of it being repaired.

    Parameters
    ----------
    K, M
        The pencil.
    eigenvalues
        Raw eigenvalues, shape ``(m,)`` (used only if the polish is impossible).
    vectors
        Raw eigenvectors, shape ``(n, m)``.

    Returns
    -------
    eigenvalues, shapes
        Ascending eigenvalues ``(m,)`` and M-orthonormal shapes ``(n, m)``.
    """
    lam = np.asarray(eigenvalues, dtype=float).ravel()
    Phi = np.asarray(vectors, dtype=float)
    m = Phi.shape[1]
    if m == 0:
        return lam[:0].copy(), Phi.copy()
    mnorm = np.sqrt(np.maximum(np.einsum("ij,ij->j", Phi, M @ Phi), 0.0))
    mnorm[mnorm == 0.0] = 1.0
    Phi = Phi / mnorm  # unit M-norm first: column scale is not linear dependence
    G = Phi.T @ (M @ Phi)
    G = 0.5 * (G + G.T)
    g, V = np.linalg.eigh(G)
    if g[0] > 1e-10 * g[-1] and g[-1] > 0:
        W = V / np.sqrt(g)
        Psi = Phi @ W
        Kr = Psi.T @ (K @ Psi)
        Mr = Psi.T @ (M @ Psi)
        theta, Q = sla.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T))
        lam_out = np.asarray(theta, dtype=float)
        Phi_out = Psi @ Q
    else:
        Phi_out = Phi
        lam_out = lam.copy()
        order = np.argsort(lam_out, kind="stable")
        lam_out, Phi_out = lam_out[order], Phi_out[:, order]
    return lam_out, _sign_normalize(Phi_out)


def rounding_gaps(
    M: Any,
    eigenvalues: FloatArray,
    shapes: FloatArray,
    operator: Callable[[FloatArray], FloatArray],
    sigma: float,
) -> FloatArray:
    """Relative gap between each eigenvalue and its flexibility Rayleigh quotient.

    ``lambda_f = sigma + phi^T M phi / (phi^T M (K - sigma M)^{-1} M phi)`` is an estimate of
    the same eigenvalue that involves no product with ``K``; the returned eigenvalues (and the
    residuals) come from products with ``K``. In exact arithmetic both agree to second order
    in the vector error; in floating point they differ by the rounding error of the model:
    on very fine meshes or large stiffness contrasts ``K phi`` is the small difference of huge
    terms, and the factorization of ``K`` is as ill-conditioned. The gap measures this
    (the paper linkage refined to 1e5 DOFs: 7e-3 in lambda_1, where a mesh-convergence study
    shows both estimates off by 1e-3 to 5e-3 while the residuals are 1e-10; at 1e4 DOFs:
    6e-7). It is an estimate of the envelope, not of the error itself: on a refined
    cantilever it lies 20x to 200x above the rounding error observed.

    Parameters
    ----------
    M
        Mass matrix.
    eigenvalues, shapes
        The modes (M-orthonormal shapes).
    operator
        ``B -> (K - sigma M)^{-1} B``.
    sigma
        Its shift.

    Returns
    -------
    numpy.ndarray
        ``|lambda - lambda_f| / |lambda - sigma|`` for the modes with ``lambda - sigma``
        within ``FLEXIBILITY_SPREAD`` times the smallest (where ``lambda_f`` is itself
        accurate); NaN for the others and for ``lambda <= sigma``.
    """
    lam = np.asarray(eigenvalues, dtype=float)
    gaps = np.full(lam.shape, np.nan)
    dist = lam - sigma
    if not lam.size or not dist.min() > 0.0:
        return gaps
    near = dist <= FLEXIBILITY_SPREAD * float(dist.min())
    P = shapes[:, near]
    MP = M @ P
    flex = np.einsum("ij,ij->j", P, MP) / np.einsum("ij,ij->j", MP, np.asarray(operator(MP)))
    gaps[near] = np.abs(dist[near] - flex) / dist[near]
    return gaps


def relative_residuals(
    K: Any, M: Any, eigenvalues: FloatArray, shapes: FloatArray, *, k_norm: float | None = None
) -> FloatArray:
    """Relative residual of each eigenpair.

    ``||K phi - lambda M phi|| / max(||K phi||, |lambda| ||M phi||, f ||K||_1 ||phi||)`` with
    ``f = RESIDUAL_FLOOR = 1e-6``; ``inf`` for a zero vector. The first two terms are the
    relative residual (the second guards ``K phi`` about zero); the third is a rounding floor:
    ``K phi`` cannot be computed better than about ``eps ||K|| ||phi||``, so for rigid-body
    modes (``K phi`` about 0) the residual is measured against ``1e-6 ||K|| ||phi||``, and the
    1e-8 threshold then asks for a normwise backward error of 1e-14. The floor is active only
    for modes with ``lambda`` below about ``1e-6 lambda_max``.

    Parameters
    ----------
    K, M
        The pencil.
    eigenvalues
        Eigenvalues ``(m,)``.
    shapes
        Eigenvectors ``(n, m)``.
    k_norm
        ``||K||_1`` if already known (computed otherwise).

    Returns
    -------
    numpy.ndarray
        Residuals ``(m,)``.
    """
    if shapes.shape[1] == 0:
        return np.zeros(0)
    if k_norm is None:
        k_norm = float(abs(K).sum(axis=0).max()) if K.nnz else 0.0
    return residuals_from_products(K @ shapes, M @ shapes, eigenvalues, shapes, k_norm=k_norm)


def residuals_from_products(
    KP: FloatArray, MP: FloatArray, eigenvalues: FloatArray, shapes: FloatArray, *, k_norm: float
) -> FloatArray:
    """:func:`relative_residuals` from the products ``K Phi`` and ``M Phi`` already formed.

    Parameters
    ----------
    KP, MP
        ``K @ shapes`` and ``M @ shapes``, ``(n, m)``.
    eigenvalues, shapes
        The pairs, ``(m,)`` and ``(n, m)``.
    k_norm
        ``||K||_1``.

    Returns
    -------
    numpy.ndarray
        Residuals ``(m,)``, as :func:`relative_residuals`.
    """
    if shapes.shape[1] == 0:
        return np.zeros(0)
    num = np.linalg.norm(KP - MP * eigenvalues, axis=0)
    den = np.maximum(np.linalg.norm(KP, axis=0), np.abs(eigenvalues) * np.linalg.norm(MP, axis=0))
    den = np.maximum(den, RESIDUAL_FLOOR * k_norm * np.linalg.norm(shapes, axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        res = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)
    return np.asarray(res, dtype=float)


def _sturm(
    K: Any,
    M: Any,
    lam: FloatArray,
    zero_tolerance: float,
    window: bool,
) -> tuple[int, int, float, bool, str, str, int]:
    """Sturm check; returns count, expected, bound, ok, method, note, skipped_below."""
    p = lam.size
    if p == 0:
        return 0, 0, math.nan, True, "none", "no modes", 0
    lam_max = float(lam[-1])
    lam_min = float(lam[0])

    def delta(margin: float, value: float) -> float:
        return max(margin * abs(value), zero_tolerance)

    skipped = 0
    methods: list[str] = []
    if window:
        below = lam_min - delta(STURM_MARGIN, lam_min)
        inert = inertia_below(K, M, below)
        methods.append(inert.method)
        if not inert.reliable:
            return -1, p, below, False, "unreliable", "lower window count unreliable", 0
        skipped = inert.negative

    def count_at(bound: float) -> tuple[int, int, bool]:
        inert = inertia_below(K, M, bound)
        methods.append(inert.method)
        expected = int(np.count_nonzero(lam < bound)) + skipped
        return inert.negative, expected, inert.reliable

    def method() -> str:
        return (
            "unreliable"
            if "unreliable" in methods
            else ("ldl" if "ldl" in methods else methods[-1])
        )

    bound_hi = lam_max + delta(STURM_MARGIN, lam_max)
    c_hi, e_hi, rel = count_at(bound_hi)
    if not rel:
        return -1, e_hi, bound_hi, False, "unreliable", "sparse LDL^T pivots unreliable", skipped
    if c_hi == e_hi:
        return c_hi, e_hi, bound_hi, True, method(), "", skipped
    if c_hi < e_hi:
        note = (
            f"only {c_hi - skipped} eigenvalue(s) below {bound_hi:.6g} but {e_hi - skipped} "
            "returned: spurious or duplicated modes"
        )
        return c_hi, e_hi, bound_hi, False, method(), note, skipped

    bound_t = lam_max + delta(STURM_TIGHT_MARGIN, lam_max)
    c_t, e_t, rel = count_at(bound_t) if bound_t < bound_hi else (c_hi, e_hi, True)
    if rel and c_t == e_t:
        note = (
            f"bound moved from {bound_hi:.9g} to {bound_t:.9g}: {c_hi - c_t} eigenvalue(s) "
            "within 1e-6 relative above the highest returned one (cluster)"
        )
        return c_t, e_t, bound_t, True, method(), note, skipped

    # top cluster of returned eigenvalues: chain downwards with gaps <= margin
    gap = delta(STURM_MARGIN, lam_max)
    lo = p - 1
    while lo > 0 and lam[lo - 1] > lam[lo] - gap:
        lo -= 1
    bound_lo = float(lam[lo]) - gap
    c_lo, e_lo, rel = count_at(bound_lo)
    if not rel:
        return -1, e_lo, bound_lo, False, "unreliable", "sparse LDL^T pivots unreliable", skipped
    ok = c_lo == e_lo
    cluster = p - lo
    note = (
        f"{c_hi - e_hi} more eigenvalue(s) than returned below {bound_hi:.9g}; bound moved "
        f"below the top cluster of {cluster} returned eigenvalue(s) at {lam_max:.9g}"
    )
    if ok:
        note += ": count splits a repeated eigenvalue (its other copies not requested)"
    else:
        note += f": {c_lo - e_lo:+d} eigenvalue(s) below {bound_lo:.9g} not returned (missed)"
    return c_lo, e_lo, bound_lo, ok, method(), note, skipped


def certify(
    K: Any,
    M: Any,
    eigenvalues: FloatArray,
    shapes: FloatArray,
    *,
    zero_tolerance: float,
    shift: float | None = None,
    iterations: int = 0,
    seconds: float = 0.0,
    backend: str = "",
    seed: int | None = None,
    certify_seconds: float | None = None,
    shift_used: float | None = None,
    deflation_passes: int = 0,
    operator: Callable[[FloatArray], FloatArray] | None = None,
    operator_shift: float = 0.0,
) -> Certificate:
    """Check normalized eigenpairs: residuals, M-orthogonality, Sturm count, rounding gap.

    Parameters
    ----------
    K, M
        The pencil (sparse, symmetric).
    eigenvalues
        Ascending eigenvalues ``(m,)``.
    shapes
        Their eigenvectors ``(n, m)``, M-normalized.
    zero_tolerance
        Eigenvalues below it in magnitude are zero (rigid-body); keeps the Sturm bound
        above rounding noise.
    shift
        The backend's spectral shift; a positive shift is an interior window, and the
        eigenvalues below the lowest returned one are then counted as skipped.
    iterations, seconds, backend, seed
        Recorded as given.
    shift_used
        The shift the backend actually used, recorded (default: ``shift``).
    deflation_passes
        Recorded as given.
    certify_seconds
        Recorded as given; measured here if ``None``.
    operator, operator_shift
        ``B -> (K - s M)^{-1} B`` and its ``s``, for the rounding check
        (:func:`rounding_gaps`); without it the check is skipped and the note says so.

    Returns
    -------
    Certificate
        With ``failures`` listing every failed check (empty when it passes).
    """
    t0 = time.perf_counter()
    lam = np.asarray(eigenvalues, dtype=float)
    Phi = np.asarray(shapes, dtype=float)
    res = relative_residuals(K, M, lam, Phi)
    max_res = float(res.max()) if res.size else 0.0
    m = Phi.shape[1]
    if m:
        ortho = float(np.abs(Phi.T @ (M @ Phi) - np.eye(m)).max())
    else:
        ortho = 0.0
    window = shift is not None and shift > 0.0
    count, expected, bound, ok, method, note, skipped = _sturm(K, M, lam, zero_tolerance, window)
    failures: list[str] = []
    if not max_res <= RESIDUAL_THRESHOLD:
        worst = int(np.nanargmax(np.where(np.isnan(res), np.inf, res)))
        failures.append(
            f"relative residual {max_res:.3e} of mode {worst + 1} exceeds {RESIDUAL_THRESHOLD:g}"
        )
    if not ortho <= ORTHOGONALITY_THRESHOLD:
        failures.append(f"M-orthogonality error {ortho:.3e} exceeds {ORTHOGONALITY_THRESHOLD:g}")
    if not ok:
        failures.append(
            f"Sturm check failed: {count} eigenvalue(s) below {bound:.9g}, expected "
            f"{expected}" + (f" ({note})" if note else "")
        )
    if operator is None:
        gaps = np.full(lam.shape, np.nan)
        rounding_note = "not checked: K - sigma M could not be factored"
    else:
        gaps = rounding_gaps(M, lam, Phi, operator, operator_shift)
        rounding_note = (
            ""
            if np.isfinite(gaps).any() or not lam.size
            else "not checked: modes on both sides of the shift (an interior window)"
        )
    max_gap = float(np.nanmax(gaps)) if np.isfinite(gaps).any() else 0.0
    if not max_gap <= ROUNDING_THRESHOLD:
        worst = int(np.nanargmax(gaps))
        failures.append(
            f"eigenvalue {worst + 1} is not resolved in double precision: its stiffness and "
            f"flexibility Rayleigh quotients differ by {max_gap:.3e} (relative, threshold "
            f"{ROUNDING_THRESHOLD:g}); the mesh is too fine or the stiffness contrast too large "
            "for the frequencies to be trusted to more digits than this"
        )
    elapsed = time.perf_counter() - t0 if certify_seconds is None else certify_seconds
    return Certificate(
        relative_residuals=res,
        max_relative_residual=max_res,
        max_orthogonality_error=ortho,
        sturm_count=count,
        sturm_expected=expected,
        sturm_bound=bound,
        sturm_ok=ok,
        sturm_method=method,
        sturm_note=note,
        skipped_below=skipped,
        iterations=int(iterations),
        seconds=float(seconds),
        backend=backend,
        seed=seed,
        shift=shift if shift_used is None else shift_used,
        certify_seconds=float(elapsed),
        failures=tuple(failures),
        deflation_passes=int(deflation_passes),
        rounding_gaps=gaps,
        max_rounding_gap=max_gap,
        rounding_note=rounding_note,
    )
