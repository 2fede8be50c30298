"""Load and validate scene files (docs/scene-format.md §1) into frozen :class:`Scene` objects.

Parsing is ``tomllib``; everything after that is validation. Every problem raises
:class:`~modalink.exceptions.SceneError` naming the file, the dotted key and the bad value.
Unknown keys are errors at every level: a typo is never silently ignored.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np

from modalink.exceptions import InputError, LimitError, SceneError
from modalink.limits import LIMITS, check_limit, limit_value
from modalink.scene import sections as section_shapes
from modalink.scene.types import (
    DOF_NAMES,
    AnalysisRequests,
    Body,
    Damping,
    DofName,
    Drive,
    Element,
    Guide,
    Hinge,
    Joint,
    Load,
    Material,
    Mechanism,
    ModalOptions,
    ModelOptions,
    ModesAnalysis,
    OutputRequest,
    PointMass,
    ReducedOptions,
    RigidLink,
    Scene,
    Section,
    Support,
    SweepAnalysis,
    TimeFunction,
    TransientAnalysis,
)
from modalink.vocabulary import (
    BEAM_THEORIES,
    DEFAULT_INTEGRATOR,
    DEFAULT_MODAL_COUNT,
    DEFAULT_MODE_COUNT,
    DEFAULT_PATHS,
    DEFAULT_SOLVER,
    INTEGRATORS,
    MASS_TYPES,
    MODAL_INTEGRATIONS,
    PATHS,
    REDUCTION_METHODS,
    SOLVERS,
)

__all__ = ["FORMAT", "read_scene", "read_scene_text"]

FORMAT = "modalink-scene/1"
T = TypeVar("T")


def read_scene(path: str | Path) -> Scene:
    """Read, parse and validate a scene file into plain data (no assembly check).

    The public :func:`modalink.load_scene` (:func:`modalink.assembly.checked.load_scene`)
    calls this and then checks that the mechanism assembles; use that one.

    Parameters
    ----------
    path
        Path of a TOML scene file.

    Returns
    -------
    Scene
        The validated, frozen scene.

    Raises
    ------
    SceneError
        If the file cannot be read or any key is missing, unknown or invalid.
    """
    if not isinstance(path, str | os.PathLike):
        raise InputError(
            f"load_scene: path: expected a file path (str or Path), got {path!r} "
            f"({type(path).__name__})"
        )
    p = Path(path)
    cap = int(limit_value("scene_bytes"))
    try:
        if p.is_dir():
            raise SceneError(str(p), "<file>", "is a folder, not a scene file")
        with open(p, "rb") as fh:  # at most cap + 1 bytes: /dev/zero or a huge file stops here
            data = fh.read(cap + 1)
    except OSError as exc:
        raise SceneError(str(p), "<file>", f"cannot read the scene file ({exc.strerror})") from exc
    if len(data) > cap:
        raise LimitError(
            str(p),
            "<file>",
            f"is larger than {cap / 2**20:g} MiB, the limit of a scene file; set "
            f"{LIMITS['scene_bytes'].variable} to raise it",
            estimate=float(len(data)),
            limit=float(cap),
            variable=LIMITS["scene_bytes"].variable,
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(str(p), "<file>", "is not UTF-8 text") from exc
    return read_scene_text(text, file=str(p))


def read_scene_text(text: str, file: str = "<scene>") -> Scene:
    """Parse and validate scene text (TOML) into plain data (no assembly check).

    The public :func:`modalink.parse_scene` calls this and then checks the mechanism.

    Parameters
    ----------
    text
        The scene in TOML.
    file
        Name used in error messages.

    Returns
    -------
    Scene
        The validated, frozen scene.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(file, "<toml>", f"not valid TOML: {exc}") from exc
    return _SceneBuilder(file).build(data)


def _fmt(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class _Table:
    """A TOML table being read: typed getters that quote file, key and value on error."""

    def __init__(self, file: str, path: str, data: Any) -> None:
        if not isinstance(data, dict):
            raise SceneError(file, path or "<root>", f"expected a table, got {_fmt(data)}")
        self.file = file
        self.path = path
        self.data: dict[str, Any] = data
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> SceneError:
        return SceneError(self.file, self.key(name), message)

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = ..., *, required: bool = False) -> Any:
        self.used.add(name)
        if name not in self.data:
            if required or default is ...:
                raise self.error(name, "is required but missing")
            return default
        return self.data[name]

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            name = unknown[0]
            allowed = ", ".join(sorted(self.used)) or "none"
            raise self.error(name, f"unknown key (allowed here: {allowed})")

    def number(
        self,
        name: str,
        default: Any = ...,
        *,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float:
        value = self.raw(name, default)
        return _number(self, name, value, positive=positive, nonnegative=nonnegative)

    def integer(self, name: str, default: Any = ..., *, minimum: int | None = None) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {_fmt(value)}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        return value

    def boolean(self, name: str, default: Any = ...) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {_fmt(value)}")
        return value

    def string(self, name: str, default: Any = ..., *, choices: tuple[str, ...] = ()) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_fmt(value)}")
        if choices and value not in choices:
            raise self.error(name, f"{value!r} is not one of {', '.join(map(repr, choices))}")
        return value

    def vec3(self, name: str, default: Any = ..., *, nonzero: bool = False) -> tuple[float, ...]:
        value = self.raw(name, default)
        if not isinstance(value, list) or len(value) != 3:
            raise self.error(name, f"expected a list of 3 numbers, got {_fmt(value)}")
        vec = tuple(_number(self, name, v) for v in value)
        if nonzero and math.fsum(v * v for v in vec) == 0.0:
            raise self.error(name, f"must be a nonzero vector, got {_fmt(value)}")
        return vec

    def table(self, name: str) -> _Table:
        return _Table(self.file, self.key(name), self.raw(name))

    def tables(self, name: str) -> list[_Table]:
        value = self.raw(name, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(name, f"expected an array of tables [[{name}]], got {_fmt(value)}")
        return [_Table(self.file, f"{self.key(name)}[{i}]", v) for i, v in enumerate(value)]

    def int_list(self, name: str, default: Any = ...) -> tuple[int, ...]:
        value = self.raw(name, default)
        if not isinstance(value, list) or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in value
        ):
            raise self.error(name, f"expected a list of integers, got {_fmt(value)}")
        return tuple(value)


def _number(
    t: _Table, name: str, value: Any, *, positive: bool = False, nonnegative: bool = False
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise t.error(name, f"expected a number, got {_fmt(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise t.error(name, f"must be a finite number, got {_fmt(value)}")
    if positive and x <= 0.0:
        raise t.error(name, f"must be > 0, got {_fmt(value)}")
    if nonnegative and x < 0.0:
        raise t.error(name, f"must be >= 0, got {_fmt(value)}")
    return x


def _unit(v: tuple[float, ...]) -> tuple[float, float, float]:
    n = math.sqrt(math.fsum(c * c for c in v))
    return (v[0] / n, v[1] / n, v[2] / n)


SCALE_RANGE = (1e-100, 1e100)
"""Range of the stiffness and mass scales (SI) an element or point mass may have.

The solvers square matrix entries (norms, residuals, the certificate); outside this range the
squares under- or overflow double precision (about 1e-308 .. 1e308) and the answer is noise.
Physical models sit far inside it (a steel bar of 1 cm: about 1e9 N/m and 1e-3 kg).
"""


def _check_scales(
    file: str,
    nodes: Mapping[int, tuple[float, float, float]],
    elements: Mapping[int, Element],
    materials: Mapping[str, Material],
    sections: Mapping[str, Section],
    masses: tuple[PointMass, ...],
) -> None:
    """Refuse sections, materials and masses whose matrix entries the solvers cannot square."""
    lo, hi = SCALE_RANGE
    for name, sec in sections.items():
        for prop in ("A", "Iy", "Iz", "J", "Ip"):
            value = float(getattr(sec, prop))
            if not (math.isfinite(value) and value > 0.0):
                raise SceneError(
                    file,
                    f"sections.{name}",
                    f"the dimensions give {prop} = {value!r} (under- or overflow); "
                    "section properties must be finite and > 0",
                )
    for k, el in enumerate(elements.values()):
        mat, sec = materials[el.material], sections[el.section]
        length = math.dist(nodes[el.nodes[0]], nodes[el.nodes[1]]) / el.subdivide
        with np.errstate(all="ignore"):
            stiffness = np.array(
                [
                    mat.E * sec.A / length,
                    12.0 * mat.E * max(sec.Iy, sec.Iz) / length**3,
                    mat.G * sec.J / length,
                ]
            )
            mass = np.array([mat.rho * sec.A * length, mat.rho * sec.Ip * length])
        for key, scale, what in (
            (f"materials.{el.material}.E", stiffness, "stiffness (N/m, N m/rad)"),
            (f"materials.{el.material}.rho", mass, "mass (kg, kg m^2)"),
        ):
            if not bool(np.all((scale >= lo) & (scale <= hi))):
                raise SceneError(
                    file,
                    key,
                    f"with section {el.section!r} and element {el.id} (elements[{k}]) it gives "
                    f"{what} scales {', '.join(f'{x:.3g}' for x in scale)}, outside "
                    f"{lo:g} .. {hi:g}, where the solvers' squares stay finite",
                )
    for k, pm in enumerate(masses):
        for key, value in (("mass", pm.mass), *zip(("inertia",) * 3, pm.inertia, strict=True)):
            if value > hi:
                raise SceneError(
                    file,
                    f"masses[{k}].{key}",
                    f"{value!r} exceeds {hi:g}, where the solvers' squares stay finite",
                )


class _SceneBuilder:
    """Reads one scene document; holds the file name and the pieces already read."""

    def __init__(self, file: str) -> None:
        self.file = file

    def build(self, data: dict[str, Any]) -> Scene:
        root = _Table(self.file, "", data)
        fmt = root.string("format") if root.has("format") else None
        if fmt is None:
            root.used.add("format")
            raise root.error("format", f'is required: write format = "{FORMAT}"')
        if fmt != FORMAT:
            raise root.error("format", f'{fmt!r} is not supported; expected "{FORMAT}"')
        title = root.string("title", "")
        description = root.string("description", "")
        source = root.string("source", "")
        model = self._model(root)
        materials = self._materials(root)
        sections = self._sections(root)
        nodes = self._nodes(root)
        elements = self._elements(root, nodes, materials, sections)
        supports = self._supports(root, nodes)
        guides = self._guides(root, nodes)
        hinges = self._hinges(root, nodes, elements)
        rigid_links = self._rigid_links(root, nodes)
        masses = self._masses(root, nodes)
        _check_scales(self.file, nodes, elements, materials, sections, masses)
        loads = self._loads(root, nodes)
        damping = self._damping(root)
        mechanism = self._mechanism(root, nodes, elements)
        analysis = self._analysis(root, nodes, mechanism)
        root.finish()
        scene = Scene(
            file=self.file,
            title=title,
            model=model,
            materials=MappingProxyType(materials),
            sections=MappingProxyType(sections),
            nodes=MappingProxyType(nodes),
            elements=tuple(elements.values()),
            supports=supports,
            guides=guides,
            hinges=hinges,
            rigid_links=rigid_links,
            masses=masses,
            loads=loads,
            damping=damping,
            mechanism=mechanism,
            analysis=analysis,
            description=description,
            source=source,
        )
        # The mechanism's assembly check needs the kinematics, a layer above: it is run by
        # modalink.load_scene (modalink.assembly.checked), never skipped on the public path.
        return scene

    # -- structure -------------------------------------------------------------------------

    def _model(self, root: _Table) -> ModelOptions:
        if not root.has("model"):
            root.used.add("model")
            return ModelOptions()
        t = root.table("model")
        opts = ModelOptions(
            beam_theory=t.string(  # type: ignore[arg-type]
                "beam_theory", BEAM_THEORIES[0], choices=BEAM_THEORIES
            ),
            mass=t.string("mass", MASS_TYPES[0], choices=MASS_TYPES),  # type: ignore[arg-type]
            rotary_inertia=t.boolean("rotary_inertia", True),
            gravity=t.vec3("gravity", [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
        )
        t.finish()
        return opts

    def _materials(self, root: _Table) -> dict[str, Material]:
        out: dict[str, Material] = {}
        mats = root.table("materials") if root.has("materials") else None
        if mats is None:
            raise root.error("materials", "is required: at least one [materials.NAME] table")
        for name in mats.data:
            t = mats.table(name)
            e_mod = t.number("E", positive=True)
            rho = t.number("rho", positive=True)
            nu = t.number("nu") if t.has("nu") else None
            g_mod = t.number("G", positive=True) if t.has("G") else None
            if nu is not None and not -1.0 < nu < 0.5:
                raise t.error("nu", f"must lie in (-1, 0.5), got {nu!r}")
            if nu is None and g_mod is None:
                raise t.error("nu", "is required (or give G directly)")
            if nu is not None and g_mod is not None:
                g_nu = e_mod / (2.0 * (1.0 + nu))
                if abs(g_nu - g_mod) > 1e-6 * g_mod:
                    raise t.error(
                        "G", f"{g_mod!r} contradicts E/(2(1+nu)) = {g_nu!r}; give nu or G"
                    )
            if g_mod is None:
                assert nu is not None
                g_mod = e_mod / (2.0 * (1.0 + nu))
            t.finish()
            out[name] = Material(name=name, E=e_mod, G=g_mod, rho=rho, nu=nu)
        if not out:
            raise root.error("materials", "is empty: define at least one [materials.NAME]")
        return out

    def _sections(self, root: _Table) -> dict[str, Section]:
        out: dict[str, Section] = {}
        if not root.has("sections"):
            raise root.error("sections", "is required: at least one [sections.NAME] table")
        secs = root.table("sections")
        for name in secs.data:
            t = secs.table(name)
            shape = t.string("shape", choices=("rectangle", "circle", "tube", "generic"))
            if shape == "rectangle":
                props = section_shapes.rectangle(
                    t.number("width", positive=True), t.number("height", positive=True)
                )
            elif shape == "circle":
                props = section_shapes.circle(t.number("diameter", positive=True))
            elif shape == "tube":
                d = t.number("outer_diameter", positive=True)
                thick = t.number("thickness", positive=True)
                if thick > d / 2.0:
                    raise t.error(
                        "thickness", f"{thick!r} exceeds half the outer diameter {d / 2.0!r}"
                    )
                props = section_shapes.tube(d, thick)
            else:
                area = t.number("A", positive=True)
                iy = t.number("Iy", positive=True)
                iz = t.number("Iz", positive=True)
                props = {
                    "A": area,
                    "Iy": iy,
                    "Iz": iz,
                    "J": t.number("J", positive=True),
                    "Ip": t.number("Ip", iy + iz, positive=True),
                    "shear_area_y": t.number("shear_area_y", 5.0 / 6.0 * area, positive=True),
                    "shear_area_z": t.number("shear_area_z", 5.0 / 6.0 * area, positive=True),
                }
            t.finish()
            out[name] = Section(name=name, shape=shape, **props)
        if not out:
            raise root.error("sections", "is empty: define at least one [sections.NAME]")
        return out

    def _nodes(self, root: _Table) -> dict[int, tuple[float, float, float]]:
        if not root.has("nodes"):
            raise root.error("nodes", "is required: a [nodes] table of id = [x, y, z]")
        t = root.table("nodes")
        out: dict[int, tuple[float, float, float]] = {}
        for key in t.data:
            try:
                nid = int(key)
            except ValueError:
                raise t.error(key, f"node ids are positive integers, got {key!r}") from None
            if nid < 1 or str(nid) != key.strip():
                raise t.error(key, f"node ids are positive integers, got {key!r}")
            if nid in out:
                raise t.error(key, f"duplicate node id {nid}")
            out[nid] = t.vec3(key)  # type: ignore[assignment]
        t.finish()
        if not out:
            raise root.error("nodes", "is empty")
        return out

    def _node_ref(self, t: _Table, name: str, nodes: Mapping[int, Any], value: Any = ...) -> int:
        nid = t.integer(name) if value is ... else value
        if isinstance(nid, bool) or not isinstance(nid, int):
            raise t.error(name, f"expected a node id, got {_fmt(nid)}")
        if nid not in nodes:
            raise t.error(name, f"node {nid} is not defined in [nodes]")
        return nid

    def _elements(
        self,
        root: _Table,
        nodes: Mapping[int, tuple[float, float, float]],
        materials: Mapping[str, Material],
        sections: Mapping[str, Section],
    ) -> dict[int, Element]:
        out: dict[int, Element] = {}
        tables = root.tables("elements")
        if not tables:
            raise root.error("elements", "is required: at least one [[elements]] entry")
        total = 0
        for t in tables:
            eid = t.integer("id", minimum=1)
            if eid in out:
                raise t.error("id", f"duplicate element id {eid}")
            pair = t.int_list("nodes")
            if len(pair) != 2:
                raise t.error("nodes", f"expected two node ids, got {list(pair)}")
            for k, n in enumerate(pair):
                if n not in nodes:
                    raise SceneError(
                        self.file, f"{t.key('nodes')}[{k}]", f"node {n} is not defined in [nodes]"
                    )
            if pair[0] == pair[1]:
                raise t.error("nodes", f"element {eid} connects node {pair[0]} to itself")
            xi, xj = np.array(nodes[pair[0]]), np.array(nodes[pair[1]])
            length = float(np.linalg.norm(xj - xi))
            if length == 0.0:
                raise t.error(
                    "nodes",
                    f"element {eid} has zero length (nodes {pair[0]} and {pair[1]} coincide)",
                )
            section = t.string("section")
            if section not in sections:
                raise t.error("section", f"section {section!r} is not defined in [sections]")
            material = t.string("material")
            if material not in materials:
                raise t.error("material", f"material {material!r} is not defined in [materials]")
            vecxz = t.vec3("vecxz", nonzero=True) if t.has("vecxz") else None
            if vecxz is not None:
                axis = (xj - xi) / length
                v = np.array(vecxz) / np.linalg.norm(vecxz)
                if np.linalg.norm(np.cross(axis, v)) < 1e-9:
                    raise t.error("vecxz", f"{list(vecxz)} is parallel to element {eid}'s axis")
            subdivide = t.integer("subdivide", 1, minimum=1)
            total += subdivide
            check_limit(
                "elements",
                total,
                file=self.file,
                key=t.key("subdivide"),
                detail=f"subdivide = {subdivide} ({total} elements so far)",
            )
            t.finish()
            out[eid] = Element(
                id=eid,
                nodes=(pair[0], pair[1]),
                section=section,
                material=material,
                vecxz=vecxz,  # type: ignore[arg-type]
                subdivide=subdivide,
            )
        return out

    def _supports(self, root: _Table, nodes: Mapping[int, Any]) -> tuple[Support, ...]:
        merged: dict[int, set[DofName]] = {}
        for t in root.tables("supports"):
            nid = self._node_ref(t, "node", nodes)
            fixed = t.raw("fixed")
            if fixed == "all":
                fixed = ["all"]
            if not isinstance(fixed, list) or not fixed:
                raise t.error("fixed", f"expected a list of DOF names, got {_fmt(fixed)}")
            dofs: set[DofName] = set()
            for name in fixed:
                if name == "all":
                    dofs.update(DOF_NAMES)
                elif name in DOF_NAMES:
                    dofs.add(name)
                else:
                    raise t.error(
                        "fixed", f"{name!r} is not a DOF name ({', '.join(DOF_NAMES)} or 'all')"
                    )
            t.finish()
            merged.setdefault(nid, set()).update(dofs)
        return tuple(
            Support(node=n, fixed=tuple(d for d in DOF_NAMES if d in s)) for n, s in merged.items()
        )

    def _guides(self, root: _Table, nodes: Mapping[int, Any]) -> tuple[Guide, ...]:
        out = []
        for t in root.tables("guides"):
            nid = self._node_ref(t, "node", nodes)
            direction = _unit(t.vec3("direction", nonzero=True))
            t.finish()
            out.append(Guide(node=nid, direction=direction))
        return tuple(out)

    def _hinges(
        self, root: _Table, nodes: Mapping[int, Any], elements: Mapping[int, Element]
    ) -> tuple[Hinge, ...]:
        out = []
        seen: dict[tuple[int, int], int] = {}
        for k, t in enumerate(root.tables("hinges")):
            nid = self._node_ref(t, "node", nodes)
            axis = _unit(t.vec3("axis", nonzero=True))
            elems = t.int_list("elements")
            if not elems:
                raise t.error("elements", "must list at least one element id")
            for e in elems:
                if e not in elements:
                    raise t.error("elements", f"element {e} is not defined in [[elements]]")
                if nid not in elements[e].nodes:
                    raise t.error(
                        "elements",
                        f"element {e} (nodes {list(elements[e].nodes)}) does not touch "
                        f"hinge node {nid}",
                    )
                if (nid, e) in seen:
                    raise t.error(
                        "elements",
                        f"element {e} at node {nid} is already released by hinges[{seen[nid, e]}]",
                    )
                seen[nid, e] = k
            t.finish()
            out.append(Hinge(node=nid, axis=axis, elements=elems))
        return tuple(out)

    def _rigid_links(self, root: _Table, nodes: Mapping[int, Any]) -> tuple[RigidLink, ...]:
        out = []
        slaves: set[int] = set()
        for t in root.tables("rigid_links"):
            master = self._node_ref(t, "master", nodes)
            slave = self._node_ref(t, "slave", nodes)
            if master == slave:
                raise t.error("slave", f"node {slave} cannot follow itself")
            if slave in slaves:
                raise t.error("slave", f"node {slave} already follows another master")
            slaves.add(slave)
            t.finish()
            out.append(RigidLink(master=master, slave=slave))
        for link in out:
            if link.master in slaves:
                raise SceneError(
                    self.file,
                    "rigid_links",
                    f"master node {link.master} is itself a slave; chain links to one master",
                )
        return tuple(out)

    def _masses(self, root: _Table, nodes: Mapping[int, Any]) -> tuple[PointMass, ...]:
        out = []
        for t in root.tables("masses"):
            nid = self._node_ref(t, "node", nodes)
            mass = t.number("mass", positive=True)
            inertia = t.vec3("inertia", [0.0, 0.0, 0.0])
            for c in inertia:
                if c < 0.0:
                    raise t.error("inertia", f"entries must be >= 0, got {list(inertia)}")
            t.finish()
            out.append(PointMass(node=nid, mass=mass, inertia=inertia))  # type: ignore[arg-type]
        return tuple(out)

    def _time_function(self, t: _Table, name: str) -> TimeFunction:
        value = t.raw(name, "constant")
        if isinstance(value, str):
            if value not in ("constant", "step", "ramp"):
                raise t.error(
                    name,
                    f"{value!r} is not 'constant', 'step', 'ramp', {{ table = ... }} or "
                    "{ harmonic = ... }",
                )
            return TimeFunction(kind=value)  # type: ignore[arg-type]
        sub = t.table(name)
        if sub.has("table"):
            rows = sub.raw("table")
            if not isinstance(rows, list) or len(rows) < 2:
                raise sub.error("table", f"expected at least two [t, f] pairs, got {_fmt(rows)}")
            pairs: list[tuple[float, float]] = []
            for row in rows:
                if not isinstance(row, list) or len(row) != 2:
                    raise sub.error("table", f"each row is [t, f], got {_fmt(row)}")
                pairs.append((_number(sub, "table", row[0]), _number(sub, "table", row[1])))
            times = [p[0] for p in pairs]
            if any(b <= a for a, b in zip(times, times[1:], strict=False)):
                raise sub.error("table", f"times must increase strictly, got {times}")
            sub.finish()
            return TimeFunction(kind="table", table=tuple(pairs))
        if sub.has("harmonic"):
            h = sub.table("harmonic")
            tf = TimeFunction(
                kind="harmonic",
                frequency_hz=h.number("frequency_hz", positive=True),
                phase_deg=h.number("phase_deg", 0.0),
            )
            h.finish()
            sub.finish()
            return tf
        sub.finish()
        raise t.error(name, "an inline table must hold 'table' or 'harmonic'")

    def _loads(self, root: _Table, nodes: Mapping[int, Any]) -> tuple[Load, ...]:
        out = []
        for t in root.tables("loads"):
            nid = self._node_ref(t, "node", nodes)
            load = Load(
                node=nid,
                force=t.vec3("force", [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
                moment=t.vec3("moment", [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
                time=self._time_function(t, "time"),
            )
            t.finish()
            out.append(load)
        return tuple(out)

    def _damping(self, root: _Table) -> Damping:
        if not root.has("damping"):
            root.used.add("damping")
            return Damping()
        t = root.table("damping")
        given = [k for k in ("rayleigh", "ratios", "modal") if t.has(k)]
        if len(given) > 1:
            raise t.error(given[1], f"give one damping model, not {given}")
        if not given:
            t.finish()
            return Damping()
        kind = given[0]
        sub = t.table(kind)
        if kind == "rayleigh":
            d = Damping(
                kind="rayleigh",
                alpha=sub.number("alpha", 0.0, nonnegative=True),
                beta=sub.number("beta", 0.0, nonnegative=True),
            )
        elif kind == "ratios":
            xi_raw = sub.raw("xi")
            modes = sub.int_list("modes")
            if not isinstance(xi_raw, list) or len(xi_raw) != 2:
                raise sub.error("xi", f"expected two damping ratios, got {_fmt(xi_raw)}")
            xi = tuple(_number(sub, "xi", x, nonnegative=True) for x in xi_raw)
            if len(modes) != 2 or modes[0] == modes[1] or min(modes) < 1:
                raise sub.error("modes", f"expected two distinct mode numbers >= 1, got {modes}")
            d = Damping(kind="ratios", xi=xi, modes=modes)
        else:
            xi1 = sub.number("xi", nonnegative=True)
            d = Damping(kind="modal", xi=(xi1,))
        for x in d.xi:
            if x >= 1.0:
                raise sub.error("xi", f"damping ratios must be < 1, got {x!r}")
        sub.finish()
        t.finish()
        return d

    # -- mechanism ---------------------------------------------------------------------------

    def _mechanism(
        self, root: _Table, nodes: Mapping[int, Any], elements: Mapping[int, Element]
    ) -> Mechanism | None:
        if not root.has("mechanism"):
            root.used.add("mechanism")
            return None
        m = root.table("mechanism")
        bt = m.table("bodies")
        bodies: list[Body] = []
        owner: dict[int, str] = {}
        for name in bt.data:
            if name == "ground":
                raise bt.error(name, "'ground' is the fixed frame and cannot be a body")
            elems = bt.int_list(name)
            if not elems:
                raise bt.error(name, "a body needs at least one element")
            for e in elems:
                if e not in elements:
                    raise bt.error(name, f"element {e} is not defined in [[elements]]")
                if e in owner:
                    raise bt.error(name, f"element {e} already belongs to body {owner[e]!r}")
                owner[e] = name
            bodies.append(Body(name=name, elements=elems))
        bt.finish()
        missing = sorted(set(elements) - set(owner))
        if missing:
            raise m.error("bodies", f"elements {missing} belong to no body")
        body_nodes = {b.name: {n for e in b.elements for n in elements[e].nodes} for b in bodies}
        names = {b.name for b in bodies} | {"ground"}
        joints: list[Joint] = []
        for k, t in enumerate(m.tables("joints")):
            jname = t.string("name", f"joint{k + 1}")
            if any(j.name == jname for j in joints):
                raise t.error("name", f"duplicate joint name {jname!r}")
            jtype = t.string("type", choices=("revolute", "prismatic"))
            pair = t.raw("bodies")
            if (
                not isinstance(pair, list)
                or len(pair) != 2
                or not all(isinstance(p, str) for p in pair)
            ):
                raise t.error("bodies", f"expected two body names, got {_fmt(pair)}")
            for p in pair:
                if p not in names:
                    raise t.error("bodies", f"body {p!r} is not defined in [mechanism.bodies]")
            if pair[0] == pair[1]:
                raise t.error("bodies", f"a joint needs two different bodies, got {pair}")
            if jtype == "revolute":
                rev_nodes: tuple[int, ...] = ()
                node: int | None
                if t.has("nodes"):
                    if t.has("node"):
                        raise t.error(
                            "nodes",
                            "give node (shared by both bodies) or nodes = [a, b] (one per body), "
                            "not both",
                        )
                    t.used.add("node")
                    rev_nodes = t.int_list("nodes")
                    if len(rev_nodes) != 2:
                        raise t.error(
                            "nodes",
                            f"a revolute joint takes two coincident nodes [a, b] (a on "
                            f"{pair[0]!r}, b on {pair[1]!r}), got {list(rev_nodes)}",
                        )
                    for n, p in zip(rev_nodes, pair, strict=True):
                        self._node_ref(t, "nodes", nodes, n)
                        if p != "ground" and n not in body_nodes[p]:
                            raise t.error("nodes", f"node {n} is not touched by body {p!r}")
                    node = None
                else:
                    node = self._node_ref(t, "node", nodes)
                    for p in pair:
                        if p != "ground" and node not in body_nodes[p]:
                            raise t.error("node", f"node {node} is not touched by body {p!r}")
                axis = _unit(t.vec3("axis", nonzero=True))
                joint = Joint(
                    name=jname,
                    type="revolute",
                    bodies=(pair[0], pair[1]),
                    node=node,
                    nodes=rev_nodes,
                    axis=axis,
                )
            else:
                cnodes = t.int_list("nodes")
                if not cnodes:
                    raise t.error("nodes", "a prismatic joint needs at least one contact node")
                for n in cnodes:
                    self._node_ref(t, "nodes", nodes, n)
                    if pair[1] != "ground" and n not in body_nodes[pair[1]]:
                        raise t.error("nodes", f"node {n} is not touched by body {pair[1]!r}")
                direction = _unit(t.vec3("direction", nonzero=True))
                joint = Joint(
                    name=jname,
                    type="prismatic",
                    bodies=(pair[0], pair[1]),
                    nodes=cnodes,
                    direction=direction,
                )
            t.finish()
            joints.append(joint)
        if not joints:
            raise m.error("joints", "a mechanism needs at least one [[mechanism.joints]] entry")
        d = m.table("drive")
        jname = d.string("joint")
        match = [j for j in joints if j.name == jname]
        if not match:
            raise d.error("joint", f"joint {jname!r} is not defined in [[mechanism.joints]]")
        if match[0].type != "revolute":
            raise d.error("joint", f"the driven joint {jname!r} must be revolute")
        drive = Drive(
            joint=jname,
            omega=d.number("omega"),
            epsilon=d.number("epsilon", 0.0),
            theta0=d.number("theta0", 0.0),
            locked=d.boolean("locked", True),
        )
        d.finish()
        m.finish()
        return Mechanism(bodies=tuple(bodies), joints=tuple(joints), drive=drive)

    # -- analyses ----------------------------------------------------------------------------

    def _analysis(
        self, root: _Table, nodes: Mapping[int, Any], mechanism: Mechanism | None
    ) -> AnalysisRequests:
        if not root.has("analysis"):
            root.used.add("analysis")
            return AnalysisRequests()
        a = root.table("analysis")
        modes = self._optional(a, "modes", self._modes)
        sweep = self._optional(a, "sweep", self._sweep)
        if sweep is not None and mechanism is None:
            raise a.error("sweep", "needs a [mechanism] (frequencies per crank position)")
        transient = self._optional(a, "transient", lambda t: self._transient(t, nodes, mechanism))
        a.finish()
        return AnalysisRequests(modes=modes, sweep=sweep, transient=transient)

    @staticmethod
    def _optional(a: _Table, name: str, reader: Callable[[_Table], T]) -> T | None:
        if not a.has(name):
            a.used.add(name)
            return None
        t = a.table(name)
        value = reader(t)
        t.finish()
        return value

    def _modes(self, t: _Table) -> ModesAnalysis:
        return ModesAnalysis(
            count=t.integer("count", DEFAULT_MODE_COUNT, minimum=1),
            solver=t.string("solver", DEFAULT_SOLVER, choices=SOLVERS),  # type: ignore[arg-type]
            tolerance=t.number("tolerance", 1e-10, positive=True),
        )

    def _sweep(self, t: _Table) -> SweepAnalysis:
        s = SweepAnalysis(
            start_deg=t.number("start_deg", 0.0),
            stop_deg=t.number("stop_deg", 357.0),
            step_deg=t.number("step_deg", 3.0, positive=True),
            count=t.integer("count", DEFAULT_MODE_COUNT, minimum=1),
            resonance_margin=t.number("resonance_margin", 0.05, nonnegative=True),
            speeds_rpm=self._speed_range(t) if t.has("speeds_rpm") else None,
        )
        if s.stop_deg < s.start_deg:
            raise t.error("stop_deg", f"{s.stop_deg!r} is below start_deg {s.start_deg!r}")
        if s.resonance_margin >= 1.0:
            raise t.error(
                "resonance_margin", f"must be < 1 (a relative distance), got {s.resonance_margin!r}"
            )
        return s

    @staticmethod
    def _speed_range(t: _Table) -> tuple[float, float]:
        raw = t.raw("speeds_rpm")
        if (
            not isinstance(raw, list)
            or len(raw) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in raw)
            or not all(math.isfinite(v) for v in raw)
            or not 0 < raw[0] < raw[1]
        ):
            raise t.error("speeds_rpm", f"expected [low, high] rpm with 0 < low < high, got "
                                        f"{_fmt(raw)}")  # fmt: skip
        return (float(raw[0]), float(raw[1]))

    def _transient(
        self, t: _Table, nodes: Mapping[int, Any], mechanism: Mechanism | None
    ) -> TransientAnalysis:
        dt = t.number("dt", positive=True)
        duration = t.number("duration", positive=True) if t.has("duration") else None
        revolutions = t.number("revolutions", positive=True) if t.has("revolutions") else None
        if duration is not None and revolutions is not None:
            raise t.error("revolutions", "give duration or revolutions, not both")
        if revolutions is not None and mechanism is None:
            raise t.error("revolutions", "needs a [mechanism]; give duration instead")
        if revolutions is not None and mechanism is not None and mechanism.drive.omega == 0.0:
            raise t.error("revolutions", "the drive has omega = 0; give duration instead")
        if duration is None and revolutions is None:
            if mechanism is None:
                raise t.error("duration", "is required (seconds)")
            if mechanism.drive.omega == 0.0:
                raise t.error(
                    "duration",
                    "is required when the drive has omega = 0 (the default of 5 revolutions "
                    "needs a turning crank)",
                )
            revolutions = 5.0  # the reconstruction's default (docs/paper-model.md §2.4)
        integrator = t.string("integrator", DEFAULT_INTEGRATOR, choices=INTEGRATORS)
        gamma = t.number("gamma", 0.5)
        beta = t.number("beta", 0.25, nonnegative=True)
        alpha = t.number("alpha", -0.05)
        rho_inf = t.number("rho_inf", 0.8)
        if gamma < 0.5:
            raise t.error("gamma", f"gamma < 1/2 gives an unstable Newmark scheme, got {gamma!r}")
        if not -1.0 / 3.0 <= alpha <= 0.0:
            raise t.error("alpha", f"HHT alpha must lie in [-1/3, 0], got {alpha!r}")
        if not 0.0 <= rho_inf <= 1.0:
            raise t.error("rho_inf", f"rho_inf must lie in [0, 1], got {rho_inf!r}")
        paths_raw = t.raw("paths", list(DEFAULT_PATHS))
        if (
            not isinstance(paths_raw, list)
            or not paths_raw
            or any(p not in PATHS for p in paths_raw)
        ):
            raise t.error(
                "paths", f"expected a list of 'direct'/'modal'/'reduced', got {_fmt(paths_raw)}"
            )
        modal = ModalOptions()
        if t.has("modal"):
            mt = t.table("modal")
            count_raw = mt.raw("count", DEFAULT_MODAL_COUNT)
            if count_raw != "all" and (
                isinstance(count_raw, bool) or not isinstance(count_raw, int) or count_raw < 1
            ):
                raise mt.error("count", f"expected an integer >= 1 or 'all', got {_fmt(count_raw)}")
            modal = ModalOptions(
                count=count_raw,
                static_correction=mt.boolean("static_correction", True),
                integration=mt.string(  # type: ignore[arg-type]
                    "integration", MODAL_INTEGRATIONS[0], choices=MODAL_INTEGRATIONS
                ),
            )
            mt.finish()
        else:
            t.used.add("modal")
        reduced = self._reduced(t) if t.has("reduced") else ReducedOptions()
        t.used.add("reduced")
        if "reduced" in paths_raw and mechanism is None:
            raise t.error(
                "paths",
                "the 'reduced' path reduces a moving mechanism and needs a [mechanism]; a fixed "
                "structure's reduced model is the 'modal' path",
            )
        forces = t.boolean("forces", False)
        outputs = []
        for ot in t.tables("outputs"):
            nid = self._node_ref(ot, "node", nodes)
            dofs = ot.raw("dofs", list(DOF_NAMES))
            if not isinstance(dofs, list) or not dofs or any(d not in DOF_NAMES for d in dofs):
                raise ot.error(
                    "dofs", f"expected DOF names from {list(DOF_NAMES)}, got {_fmt(dofs)}"
                )
            ot.finish()
            outputs.append(OutputRequest(node=nid, dofs=tuple(dofs)))
        return TransientAnalysis(
            dt=dt,
            duration=duration,
            revolutions=revolutions,
            integrator=integrator,  # type: ignore[arg-type]
            gamma=gamma,
            beta=beta,
            alpha=alpha,
            rho_inf=rho_inf,
            paths=tuple(dict.fromkeys(paths_raw)),
            modal=modal,
            outputs=tuple(outputs),
            reduced=reduced,
            forces=forces,
        )

    def _reduced(self, t: _Table) -> ReducedOptions:
        rt = t.table("reduced")
        method = rt.string("method", REDUCTION_METHODS[0], choices=REDUCTION_METHODS)
        size_raw = rt.raw("size", None if rt.has("tolerance") else 50)
        if (
            size_raw is not None
            and size_raw != "all"
            and (isinstance(size_raw, bool) or not isinstance(size_raw, int) or size_raw < 1)
        ):
            raise rt.error("size", f"expected an integer >= 1 or 'all', got {_fmt(size_raw)}")
        tolerance = rt.number("tolerance", 1e-6, positive=True)
        if tolerance >= 1.0:
            raise rt.error("tolerance", f"a relative POD cut must lie in (0, 1), got {tolerance!r}")
        samples = rt.integer("samples", 24, minimum=2)
        interior_raw = rt.raw("interior_modes", 8)
        if interior_raw != "all" and (
            isinstance(interior_raw, bool) or not isinstance(interior_raw, int) or interior_raw < 0
        ):
            raise rt.error(
                "interior_modes", f"expected an integer >= 0 or 'all', got {_fmt(interior_raw)}"
            )
        indicator = rt.number("indicator_tolerance", 1e-2, positive=True)
        rt.finish()
        return ReducedOptions(
            method=method,  # type: ignore[arg-type]
            size=size_raw,
            tolerance=tolerance,
            samples=samples,
            interior_modes=interior_raw,
            indicator_tolerance=indicator,
        )
