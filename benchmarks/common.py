"""Shared helpers of the benchmarks: refined scenes, timing, machine facts, an OpenSees peer.

* :func:`paper_scene`, :func:`refine_to_dofs`: the paper's linkage
  (``examples/paper_linkage.toml``) refined with ``subdivide`` to about a target number of
  free DOFs, each scene element split in proportion to its length (a uniform ``subdivide``
  would cut the 0.01 m pin axes as finely as the 0.25 m links and make ``K`` needlessly
  ill-conditioned).
* :func:`best_of`: best wall time of a few repetitions.
* :func:`machine_facts`: cores, Python / numpy / scipy versions, BLAS (threadpoolctl).
* :func:`build_opensees_model`, :func:`opensees_eigen`: the same finite-element model in
  OpenSeesPy, for an independent peer check of the frequencies and a speed reference.

The OpenSees model
------------------
Built from the mesh and the assembled matrices of one
:class:`modalink.assembly.configuration.Configuration`:

* one OpenSees node per mesh node (tag = mesh index + 1), coordinates as in the mesh;
* one ``geomTransf('Linear', ...)`` per distinct ``vecxz`` (OpenSees' ``vecxz`` convention
  is modalink's: local ``y = vecxz x x``, ``z = x x y``);
* ``element('elasticBeamColumn', tag, i, j, A, E, G, J, Iy, Iz, transf)`` per mesh element,
  with ``Iy`` about local ``y`` and ``Iz`` about local ``z`` as in
  :mod:`modalink.elements.beam` (Euler-Bernoulli; OpenSees' elastic beam has no shear
  deformation, so only ``beam_theory = "euler-bernoulli"`` is accepted);
* a hinged element end gets its own node at the same place, tied to the hinge node by
  ``equalDOF`` on the five DOFs other than the rotation about the hinge axis (which must be
  a global axis);
* supports become ``fix``; a guide along a global axis fixes the two other translations;
  rigid links become ``rigidLink('beam', master, slave)``;
* masses: the lumped mass of modalink is taken from its assembled raw mass matrix
  ``M_raw`` node by node (so it is exactly modalink's, point masses included). Its
  translational block is ``m I``; its rotational block ``B`` is, in global axes, a full
  symmetric 3x3 matrix wherever an element is not aligned with the global axes (the
  local ``diag(rho Ip L/2, ...)`` rotated). OpenSees' ``mass`` command takes a diagonal
  only, so with ``rotary="exact"`` every off-diagonal ``B_ij`` is represented by a
  "dumbbell": two point masses ``m = |B_ij| / r^2`` on ``rigidLink('beam')`` slave nodes at
  ``x +- r (e_i - sign(B_ij) e_j) / sqrt(2)``, whose inertia about the node has exactly
  ``B_ij`` off the diagonal, no first moment, and whose diagonal terms (``|B_ij|`` on
  ``ii``, ``jj``; ``2 |B_ij|`` on the third axis; ``2m`` on each translation) are
  subtracted from the node's diagonal mass (which may then be negative; the assembled
  mass matrix is modalink's and positive semi-definite). ``rotary="diagonal"`` keeps only
  the diagonal of ``B`` (a slightly different model, no extra nodes: the timing reference
  with the same DOFs and sparsity as modalink's).

The consistent mass matrix has no nodal representation and is rejected.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import scipy

import modalink
from modalink.assembly.configuration import Configuration, SystemMatrices
from modalink.scene.types import DOF_NAMES, Scene

__all__ = [
    "PAPER_SCENE",
    "REPO",
    "OpenSeesModel",
    "best_of",
    "build_opensees_model",
    "dofs_of",
    "machine_facts",
    "opensees_available",
    "opensees_eigen",
    "paper_scene",
    "refine",
    "refine_to_dofs",
]

REPO = Path(__file__).resolve().parents[1]
PAPER_SCENE = REPO / "examples" / "paper_linkage.toml"

T = TypeVar("T")


# --------------------------------------------------------------------------------------------
# scenes
# --------------------------------------------------------------------------------------------


def paper_scene() -> Scene:
    """Load ``examples/paper_linkage.toml`` (the paper's linkage at theta = 0)."""
    return modalink.load_scene(PAPER_SCENE)


def _element_lengths(scene: Scene) -> dict[int, float]:
    return {
        e.id: float(np.linalg.norm(np.subtract(scene.nodes[e.nodes[1]], scene.nodes[e.nodes[0]])))
        for e in scene.elements
    }


def refine(scene: Scene, subdivide: dict[int, int] | int) -> Scene:
    """Return ``scene`` with every element's ``subdivide`` replaced.

    Parameters
    ----------
    scene
        The scene.
    subdivide
        One count for every element, or element id -> count.

    Returns
    -------
    Scene
        A new scene (the input is frozen and unchanged).
    """
    if isinstance(subdivide, int):
        counts = {e.id: subdivide for e in scene.elements}
    else:
        counts = subdivide
    return dataclasses.replace(
        scene,
        elements=tuple(dataclasses.replace(e, subdivide=int(counts[e.id])) for e in scene.elements),
    )


def dofs_of(scene: Scene) -> int:
    """Number of free DOFs of ``scene`` at its reference configuration."""
    return int(scene.at().dofmap.n_free)


def refine_to_dofs(scene: Scene, target: float) -> tuple[Scene, float]:
    """Refine ``scene`` to about ``target`` free DOFs, elements split by length.

    Element ``e`` is cut into ``max(1, round(L_e / h))`` pieces, ``h`` found by bisection.
    Every interior node adds its six DOFs (they are unconstrained), so the count is exact
    without assembling anything.

    Parameters
    ----------
    scene
        The unrefined scene (every ``subdivide`` is replaced).
    target
        Wanted number of free DOFs.

    Returns
    -------
    scene, h
        The refined scene and the target element length ``h`` (m).
    """
    base = refine(scene, 1)
    n0 = dofs_of(base)
    lengths = _element_lengths(scene)

    def counts(h: float) -> dict[int, int]:
        return {eid: max(1, round(length / h)) for eid, length in lengths.items()}

    def dofs(h: float) -> int:
        return n0 + 6 * sum(c - 1 for c in counts(h).values())

    lo, hi = 1e-9, max(lengths.values()) * 2.0  # dofs(lo) huge, dofs(hi) = n0
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if dofs(mid) > target:
            lo = mid
        else:
            hi = mid
        if hi / lo < 1 + 1e-12:
            break
    h = lo if abs(dofs(lo) - target) < abs(dofs(hi) - target) else hi
    return refine(scene, counts(h)), h


# --------------------------------------------------------------------------------------------
# timing and machine facts
# --------------------------------------------------------------------------------------------


def best_of(fn: Callable[[], T], repeat: int = 1) -> tuple[float, T]:
    """Best wall time of ``repeat`` calls of ``fn`` and the result of the last call.

    Parameters
    ----------
    fn
        The work, without arguments.
    repeat
        Number of calls (>= 1).

    Returns
    -------
    seconds, result
    """
    best = math.inf
    result: Any = None
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def machine_facts() -> list[str]:
    """Lines describing the machine and the numerical stack."""
    lines = [
        f"python {platform.python_version()} on {platform.platform()}",
        f"cpu: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} logical cores"
        + (f" ({len(os.sched_getaffinity(0))} usable)" if hasattr(os, "sched_getaffinity") else ""),
        f"numpy {np.__version__}, scipy {scipy.__version__}, modalink {modalink.__version__}"
        if hasattr(modalink, "__version__")
        else f"numpy {np.__version__}, scipy {scipy.__version__}",
    ]
    try:
        from threadpoolctl import threadpool_info

        for pool in threadpool_info():
            lines.append(
                f"threadpool: {pool.get('user_api')} {pool.get('internal_api')} "
                f"{pool.get('version')} threads={pool.get('num_threads')} "
                f"({Path(str(pool.get('filepath', ''))).name})"
            )
    except ImportError:
        lines.append("threadpoolctl not installed: BLAS unknown")
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        if var in os.environ:
            lines.append(f"{var}={os.environ[var]}")
    for mod in ("openseespy", "petsc4py", "slepc4py"):
        try:
            __import__(mod)
        except ImportError:
            lines.append(f"{mod}: not installed")
        else:
            try:
                version = importlib.metadata.version(mod)
            except importlib.metadata.PackageNotFoundError:
                version = "?"
            lines.append(f"{mod} {version}")
    if hasattr(os, "getloadavg"):
        load = os.getloadavg()
        lines.append(
            f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"
            + (
                "  (MACHINE BUSY: timings are noisy)"
                if load[0] > 0.75 * (os.cpu_count() or 1)
                else ""
            )
        )
    lines.append(f"executable: {sys.executable}")
    return lines


# --------------------------------------------------------------------------------------------
# OpenSeesPy peer model
# --------------------------------------------------------------------------------------------


def opensees_available() -> bool:
    """Return True if ``openseespy.opensees`` can be imported."""
    try:
        import openseespy.opensees  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class OpenSeesModel:
    """What :func:`build_opensees_model` built (the model itself lives in OpenSees' domain).

    Attributes
    ----------
    nodes
        Number of OpenSees nodes (mesh nodes, hinge-end nodes and dumbbell nodes).
    elements
        Number of beam elements.
    hinge_nodes
        Duplicate nodes of the hinged element ends.
    dumbbell_nodes
        Extra mass nodes representing off-diagonal rotary inertia (``rotary="exact"``).
    dropped_offdiagonal
        Largest off-diagonal rotary inertia left out relative to its block's diagonal
        (``rotary="diagonal"``; 0 for ``"exact"``).
    free_dofs
        Expected number of free DOFs after the constraints (modalink's count).
    build_seconds
        Wall time of the model definition.
    notes
        Remarks on the translation.
    """

    nodes: int
    elements: int
    hinge_nodes: int
    dumbbell_nodes: int
    dropped_offdiagonal: float
    free_dofs: int
    build_seconds: float
    notes: list[str] = field(default_factory=list)


def _axis_index(v: Sequence[float], what: str) -> int:
    a = np.asarray(v, dtype=float)
    a = a / np.linalg.norm(a)
    k = int(np.argmax(np.abs(a)))
    if abs(abs(a[k]) - 1.0) > 1e-12:
        raise NotImplementedError(
            f"{what} {list(v)} is not a global axis: OpenSees' equalDOF / fix act on global DOFs"
        )
    return k


def _mass_blocks(
    M_raw: Any, n_nodes: int, triple_starts: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Split a lumped raw mass matrix into per-node 6x6 and per-hinged-end 3x3 blocks.

    Raises
    ------
    NotImplementedError
        If an entry couples two different blocks (a consistent, not lumped, mass).
    """
    n_raw = M_raw.shape[0]
    owner = np.full(n_raw, -1, dtype=np.int64)
    local = np.zeros(n_raw, dtype=np.int64)
    owner[: 6 * n_nodes] = np.arange(6 * n_nodes) // 6
    local[: 6 * n_nodes] = np.arange(6 * n_nodes) % 6
    for k, start in enumerate(triple_starts):
        owner[start : start + 3] = n_nodes + k
        local[start : start + 3] = np.arange(3)
    coo = M_raw.tocoo()
    r, c, v = coo.row, coo.col, coo.data
    same = owner[r] == owner[c]
    if np.any(owner[r] < 0):
        raise NotImplementedError("raw DOFs that are neither node DOFs nor hinge triples")
    scale = float(np.abs(v).max()) if v.size else 0.0
    if np.any(~same & (np.abs(v) > 1e-12 * scale)):
        raise NotImplementedError("the mass matrix couples different nodes (not lumped)")
    nodes = same & (owner[r] < n_nodes)
    blocks = np.zeros((n_nodes, 6, 6))
    np.add.at(blocks, (owner[r[nodes]], local[r[nodes]], local[c[nodes]]), v[nodes])
    ends = same & (owner[r] >= n_nodes)
    triples = np.zeros((len(triple_starts), 3, 3))
    np.add.at(triples, (owner[r[ends]] - n_nodes, local[r[ends]], local[c[ends]]), v[ends])
    return blocks, triples


def build_opensees_model(
    config: Configuration,
    mats: SystemMatrices | None = None,
    *,
    rotary: Literal["exact", "diagonal"] = "exact",
    arm: float = 1.0,
    ops: Any = None,
) -> OpenSeesModel:
    """Define modalink's model of ``config`` in OpenSeesPy (wiping the OpenSees domain).

    Parameters
    ----------
    config
        The configuration (its scene must use ``mass = "lumped"`` and Euler-Bernoulli beams).
    mats
        ``config.matrices()`` if already assembled (its ``M_raw`` supplies the masses).
    rotary
        ``"exact"``: off-diagonal rotary inertia through rigid dumbbells (see the module
        notes); ``"diagonal"``: only the diagonal of each nodal rotary block.
    arm
        Half-length ``r`` (m) of the dumbbells.
    ops
        The ``openseespy.opensees`` module (imported if None).

    Returns
    -------
    OpenSeesModel
        Counts and notes; run :func:`opensees_eigen` next.

    Raises
    ------
    NotImplementedError
        For a model OpenSees cannot reproduce here (consistent mass, Timoshenko beams,
        hinges or guides not along a global axis, a non-diagonal rotary block at a hinged
        element end).
    """
    if ops is None:
        import openseespy.opensees as ops
    t0 = time.perf_counter()
    scene = config.scene
    if scene.model.mass != "lumped":
        raise NotImplementedError("only the lumped mass has a nodal (OpenSees) representation")
    if scene.model.beam_theory != "euler-bernoulli":
        raise NotImplementedError("OpenSees' elasticBeamColumn is an Euler-Bernoulli element")
    if mats is None:
        mats = config.matrices()
    mesh = config.mesh
    cons = config.constraints
    edofs = config.transformation.element_dofs
    n_nodes = mesh.n_nodes
    M_raw = mats.M_raw.tocsr()
    notes: list[str] = []

    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    for i in range(n_nodes):
        x, y, z = (float(c) for c in mesh.coords[i])
        ops.node(i + 1, x, y, z)
    next_tag = n_nodes + 1

    # hinged element ends: a duplicate node per released end, tied on the other 5 DOFs
    end_node: dict[tuple[int, int], int] = {}
    hinge_ends: list[tuple[int, int, int]] = []  # (duplicate tag, raw index of its triple, node)
    for hinge in cons.hinges:
        released = _axis_index(hinge.axis, "hinge axis") + 3
        node = mesh.index(hinge.node)
        for eid in hinge.elements:
            e, end = mesh.element_end(eid, hinge.node)
            tag = next_tag
            next_tag += 1
            x, y, z = (float(c) for c in mesh.coords[node])
            ops.node(tag, x, y, z)
            tied = [d + 1 for d in range(6) if d != released]
            ops.equalDOF(node + 1, tag, *tied)
            end_node[(e, end)] = tag
            hinge_ends.append((tag, int(edofs[e, 6 * end + 3]), node))

    # elements
    transf: dict[tuple[float, float, float], int] = {}
    p = mesh.props
    for e in range(mesh.n_elements):
        key = tuple(float(c) for c in mesh.vecxz[e])
        if key not in transf:
            transf[key] = len(transf) + 1
            ops.geomTransf("Linear", transf[key], *key)
        i, j = (end_node.get((e, end), int(mesh.conn[e, end]) + 1) for end in (0, 1))
        ops.element(
            "elasticBeamColumn", e + 1, i, j,
            float(p["A"][e]), float(p["E"][e]), float(p["G"][e]), float(p["J"][e]),
            float(p["Iy"][e]), float(p["Iz"][e]), transf[key],
        )  # fmt: skip

    # supports, guides, rigid links
    fixed: dict[int, set[int]] = {}
    for s in cons.supports:
        fixed.setdefault(mesh.index(s.node), set()).update(DOF_NAMES.index(d) for d in s.fixed)
    for g in cons.guides:
        k = _axis_index(g.direction, "guide direction")
        fixed.setdefault(mesh.index(g.node), set()).update(d for d in range(3) if d != k)
    for node, dofs in sorted(fixed.items()):
        ops.fix(node + 1, *[1 if d in dofs else 0 for d in range(6)])
    for link in cons.rigid_links:
        ops.rigidLink("beam", mesh.index(link.master) + 1, mesh.index(link.slave) + 1)

    # masses, node by node from modalink's raw lumped mass matrix
    blocks, triples = _mass_blocks(M_raw, n_nodes, [raw for _, raw, _ in hinge_ends])
    dumbbells = 0
    dropped = 0.0
    for i in range(n_nodes):
        B6 = blocks[i]
        trans = np.diag(B6)[:3].copy()
        scale_t = float(np.abs(trans).max())
        if scale_t > 0 and (
            np.ptp(trans) > 1e-12 * scale_t
            or np.abs(B6[:3, :3] - np.diag(trans)).max() > 1e-12 * scale_t
            or np.abs(B6[:3, 3:]).max() > 1e-12 * max(scale_t, float(np.abs(B6[3:, 3:]).max()))
        ):
            raise NotImplementedError(f"node {int(mesh.node_ids[i])}: translational mass not m I")
        B = 0.5 * (B6[3:, 3:] + B6[3:, 3:].T)
        diag_r = np.diag(B).copy()
        scale_r = float(np.abs(diag_r).max())
        m_t = float(trans.mean())
        x0 = np.asarray(mesh.coords[i], dtype=float)
        for a, b in ((0, 1), (0, 2), (1, 2)):
            bij = float(B[a, b])
            if abs(bij) <= 1e-12 * max(scale_r, 1e-300):
                continue
            if rotary == "diagonal":
                dropped = max(dropped, abs(bij) / scale_r)
                continue
            c = 3 - a - b
            m = abs(bij) / arm**2
            d = np.zeros(3)
            d[a] = 1.0
            d[b] = -math.copysign(1.0, bij)
            d *= arm / math.sqrt(2.0)
            for sgn in (1.0, -1.0):
                tag = next_tag
                next_tag += 1
                xs = x0 + sgn * d
                ops.node(tag, float(xs[0]), float(xs[1]), float(xs[2]))
                ops.rigidLink("beam", i + 1, tag)
                ops.mass(tag, m, m, m, 0.0, 0.0, 0.0)
                dumbbells += 1
            m_t -= 2.0 * m
            diag_r[a] -= abs(bij)
            diag_r[b] -= abs(bij)
            diag_r[c] -= 2.0 * abs(bij)
        if m_t != 0.0 or np.any(diag_r != 0.0):
            ops.mass(i + 1, m_t, m_t, m_t, *(float(v) for v in diag_r))
    for (tag, _, node), B in zip(hinge_ends, triples, strict=True):
        scale_r = float(np.abs(np.diag(B)).max())
        off = np.abs(B - np.diag(np.diag(B))).max()
        if off > 1e-12 * max(scale_r, 1e-300):
            if rotary == "exact":
                raise NotImplementedError(
                    f"hinged end at node {int(mesh.node_ids[node])}: non-diagonal rotary mass"
                )
            dropped = max(dropped, float(off) / scale_r)
        ops.mass(tag, 0.0, 0.0, 0.0, *(float(v) for v in np.diag(B)))
    if dumbbells:
        notes.append(
            f"{dumbbells} dumbbell mass nodes (rigidLink) carry the off-diagonal rotary inertia"
        )
    if rotary == "diagonal" and dropped > 0:
        notes.append(
            f"off-diagonal rotary inertia dropped (up to {dropped:.3g} of its block's diagonal)"
        )
    return OpenSeesModel(
        nodes=next_tag - 1,
        elements=mesh.n_elements,
        hinge_nodes=len(hinge_ends),
        dumbbell_nodes=dumbbells,
        dropped_offdiagonal=dropped,
        free_dofs=int(mats.n),
        build_seconds=time.perf_counter() - t0,
        notes=notes,
    )


def opensees_eigen(
    count: int, solver: str = "-genBandArpack", *, ops: Any = None
) -> tuple[np.ndarray, float]:
    """Run ``ops.eigen`` on the current OpenSees model.

    Parameters
    ----------
    count
        Number of modes.
    solver
        OpenSees eigen solver flag: ``"-genBandArpack"`` (the default of OpenSees),
        ``"-fullGenLapack"``, ``"-symmBandLapack"``.
    ops
        The ``openseespy.opensees`` module (imported if None).

    Returns
    -------
    eigenvalues, seconds
        ``omega^2`` ascending, and the wall time of the ``eigen`` call (it includes
        OpenSees' own DOF numbering, constraint handling and assembly of K and M).
    """
    if ops is None:
        import openseespy.opensees as ops
    # a second eigen on the same analysis fails in OpenSees 3.7 ("no EigenSOE has been
    # set"): start every call from a fresh analysis with the same handler and numberer
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    t0 = time.perf_counter()
    lam = ops.eigen(solver, int(count))
    seconds = time.perf_counter() - t0
    return np.sort(np.asarray(lam, dtype=float)), seconds
