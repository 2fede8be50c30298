"""``[analysis.modes]`` and ``modalink modes``: the eigen-solution of a scene at one angle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalink.analyses._entry import (
    in_scene,
    require_choice,
    require_int,
    require_number,
    require_scene,
)
from modalink.analyses.slopes import frequency_slopes
from modalink.analyses.stresses import ModeStresses, StressRecovery, modal_stresses
from modalink.assembly.configuration import configure
from modalink.assembly.parametric import parametric_model
from modalink.exceptions import SceneError
from modalink.limits import check_limit
from modalink.scene.types import DOF_NAMES, Scene
from modalink.solvers.eigen import Modes, solve_modes
from modalink.solvers.eigen.interface import DENSE_ARRAYS
from modalink.vocabulary import (
    DEFAULT_MODE_COUNT,
    DEFAULT_SEED,
    DEFAULT_SOLVER,
    SOLVERS,
    frozen,
)

__all__ = ["ModalAnalysis", "modal_analysis"]


@dataclass(frozen=True)
class ModalAnalysis:
    """Modes of a scene's elastic model at one configuration, with their certificate.

    Attributes
    ----------
    modes
        The certified eigen-solution over the free DOFs.
    node_ids
        Node ids of :attr:`node_shapes`.
    node_shapes
        ``(count, N, 6)`` mode shapes at the nodes' global DOFs (``u = T φ``).
    theta
        Crank angle (rad) or ``None`` for a fixed structure.
    assumptions
        The modelling assumptions in words.
    slopes_hz_per_deg
        For a mechanism, df/dθ of each mode (Hz per degree of crank angle) from the
        derivatives of K(θ) and M(θ) (:mod:`modalink.analyses.slopes`); ``None`` for a fixed
        structure.
    stresses
        With ``stresses=True``: the extreme-fibre stresses of the M-normalized modes
        (:func:`modalink.analyses.stresses.modal_stresses`), else ``None``.
    """

    modes: Modes
    node_ids: NDArray[np.int64]
    node_shapes: NDArray[np.float64]
    theta: float | None
    assumptions: str
    slopes_hz_per_deg: NDArray[np.float64] | None = None
    stresses: ModeStresses | None = None

    def to_json(self, include_shapes: bool = False) -> dict[str, Any]:
        """The ``modalink modes --json`` document (docs/cli.md §2.1)."""
        doc = self.modes.to_json(include_shapes=False)
        doc["angle_deg"] = None if self.theta is None else math.degrees(self.theta)
        doc["assumptions"] = self.assumptions
        if self.slopes_hz_per_deg is not None:
            doc["slopes_hz_per_deg"] = self.slopes_hz_per_deg.tolist()
        if self.stresses is not None:
            doc["stresses"] = self.stresses.to_json()
        if include_shapes:
            doc["shapes"] = {
                str(int(nid)): {
                    dof: self.node_shapes[:, k, j].tolist() for j, dof in enumerate(DOF_NAMES)
                }
                for k, nid in enumerate(self.node_ids)
            }
        return doc

    def to_text(self) -> str:
        """A short human summary: the frequency table and the certificate."""
        m = self.modes
        c = m.certificate
        where = "" if self.theta is None else f" at crank angle {math.degrees(self.theta):g} deg"
        lines = [
            f"{len(m.eigenvalues)} modes{where} ({m.solver}; {self.assumptions})",
            f"  {'mode':>4}  {'frequency (Hz)':>16}  {'rel. residual':>13}"
            + ("" if self.slopes_hz_per_deg is None else f"  {'df/dθ (Hz/deg)':>15}"),
        ]
        for k, (f, r) in enumerate(zip(m.frequencies_hz, c.relative_residuals, strict=True)):
            slope = (
                "" if self.slopes_hz_per_deg is None else f"  {self.slopes_hz_per_deg[k]:>15.6g}"
            )
            lines.append(f"  {k + 1:>4}  {f:>16.6f}  {r:>13.2e}{slope}")
        lines.append(
            f"  certificate: max residual {c.max_relative_residual:.2e}, "
            f"M-orthogonality {c.max_orthogonality_error:.2e}, Sturm count {c.sturm_count} "
            f"({'ok' if c.sturm_ok else 'MISMATCH'}), rounding gap {c.max_rounding_gap:.1e}, "
            f"{c.iterations} iterations, {c.seconds:.3f} s"
        )
        lines.append(f"  DOFs {m.dofs}, massless {m.massless_dofs}")
        if self.stresses is not None:
            lines.append(self.stresses.to_text())
        return "\n".join(lines)


def modal_analysis(
    scene: Scene,
    *,
    count: int | None = None,
    solver: str | None = None,
    theta: float | None = None,
    tolerance: float | None = None,
    seed: int = DEFAULT_SEED,
    stresses: bool = False,
) -> ModalAnalysis:
    """Solve the eigenproblem of a scene at θ0 (or crank angle ``theta``, rad).

    Defaults come from the scene's ``[analysis.modes]``, else 10 modes by subspace iteration.
    With ``stresses`` the result also carries the extreme-fibre stresses of each
    M-normalized mode (docs/theory.md §10.1).
    """
    fn = "modal_analysis"
    require_scene(fn, scene)
    req = scene.analysis.modes
    count_key = "count" if count is not None else "analysis.modes.count"
    solver_key = "solver" if solver is not None else "analysis.modes.solver"
    count = count if count is not None else (req.count if req else DEFAULT_MODE_COUNT)
    solver = solver if solver is not None else (req.solver if req else DEFAULT_SOLVER)
    tolerance = tolerance if tolerance is not None else (req.tolerance if req else 1e-10)
    count = require_int(fn, "count", count, minimum=1)
    require_choice(fn, "solver", solver, SOLVERS)
    tolerance = require_number(fn, "tolerance", tolerance, positive=True)
    seed = require_int(fn, "seed", seed, minimum=0)
    if theta is not None:
        theta = require_number(fn, "theta", theta)
    state = None
    if scene.mechanism is not None:
        from modalink.kinematics import MechanismSolver

        # rates per unit crank rate: the angular velocities are then dR_b/dθ (the slopes)
        angle = scene.mechanism.drive.theta0 if theta is None else theta
        state = MechanismSolver(scene).solve(angle, omega=1.0, epsilon=0.0)
    config = configure(scene, theta, kinematic_state=state)
    mats = config.matrices(check=True)
    finite = mats.n - mats.massless_dofs
    if count > finite:
        raise SceneError(
            scene.file,
            count_key,
            f"count = {count} exceeds the {finite} finite modes of the model "
            f"({mats.n} DOFs, {mats.massless_dofs} massless)",
        )
    if solver == "dense":
        check_limit(
            "memory_bytes",
            DENSE_ARRAYS * 8.0 * mats.n**2,
            file=scene.file,
            key=solver_key,
            detail=f"the dense solver on {mats.n} DOFs ({DENSE_ARRAYS} n x n arrays of 8 B)",
        )
    with in_scene(scene, "analysis.modes"):
        modes = solve_modes(
            mats.K,
            mats.M,
            count,
            solver=solver,  # type: ignore[arg-type]
            tolerance=tolerance,
            seed=seed,
        )
    slopes = None
    if state is not None:
        with in_scene(scene, "analysis.modes"):
            deriv = parametric_model(scene).derivatives(state)
        slopes = frozen(frequency_slopes(modes.eigenvalues, modes.shapes, deriv.K, deriv.M))
    mode_stresses = (
        modal_stresses(StressRecovery.for_structure(config), modes.shapes) if stresses else None
    )
    n_nodes = config.mesh.n_nodes
    u = np.asarray(mats.T @ modes.shapes)[: 6 * n_nodes]  # (6N, count)
    node_shapes = u.T.reshape(len(modes.eigenvalues), n_nodes, 6)
    node_shapes.setflags(write=False)
    return ModalAnalysis(
        modes=modes,
        node_ids=config.mesh.node_ids,
        node_shapes=node_shapes,
        theta=config.theta,
        assumptions=scene.model.describe(),
        slopes_hz_per_deg=slopes,
        stresses=mode_stresses,
    )
