"""Cross-section properties of the section shapes a scene may name.

Local axes: y along the section's width, z along its height. ``Iy`` is about local y
(``width * height**3 / 12`` for a rectangle), ``Iz`` about local z.

:func:`extreme_fibres` gives the fibre data of a shape for the stress recovery: the
half-sizes of a rectangle, the outer radius of a circle or tube, read back from the section's
own ``A``, ``Iy`` and ``Iz`` (so a scene needs to keep no more than those); a ``generic``
section has no shape and no fibres.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

__all__ = [
    "FibreGeometry",
    "circle",
    "extreme_fibres",
    "rectangle",
    "rectangle_torsion_constant",
    "tube",
]

SectionProps = dict[str, float]


def rectangle_torsion_constant(width: float, height: float) -> float:
    """Saint-Venant torsion constant of a solid rectangle by its exact series.

    J = (a b³ / 3) [1 − (192 / π⁵)(b / a) Σ_{n=1,3,5,…} tanh(n π a / (2 b)) / n⁵], with a the long
    and b the short side (Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., §109, eq. 171).
    The series is summed until its terms fall below 1e-17 of the sum.

    Parameters
    ----------
    width, height
        Side lengths (m), both > 0.

    Returns
    -------
    float
        J in m⁴.
    """
    a, b = max(width, height), min(width, height)
    total = 0.0
    n = 1
    while True:
        term = math.tanh(n * math.pi * a / (2.0 * b)) / n**5
        total += term
        if term < 1e-17 * total:
            break
        n += 2
    return a * b**3 / 3.0 * (1.0 - 192.0 / math.pi**5 * (b / a) * total)


def rectangle(width: float, height: float) -> SectionProps:
    """Solid rectangle: A, Iy, Iz, exact Saint-Venant J, Ip = Iy + Iz, shear areas 5/6 A."""
    area = width * height
    iy = width * height**3 / 12.0
    iz = height * width**3 / 12.0
    return {
        "A": area,
        "Iy": iy,
        "Iz": iz,
        "J": rectangle_torsion_constant(width, height),
        "Ip": iy + iz,
        "shear_area_y": 5.0 / 6.0 * area,
        "shear_area_z": 5.0 / 6.0 * area,
    }


def circle(diameter: float) -> SectionProps:
    """Solid circle: J = Ip = π d⁴/32, shear areas 9/10 A (Timoshenko's coefficient)."""
    area = math.pi * diameter**2 / 4.0
    i = math.pi * diameter**4 / 64.0
    return {
        "A": area,
        "Iy": i,
        "Iz": i,
        "J": 2.0 * i,
        "Ip": 2.0 * i,
        "shear_area_y": 0.9 * area,
        "shear_area_z": 0.9 * area,
    }


def tube(outer_diameter: float, thickness: float) -> SectionProps:
    """Circular tube; shear coefficient of Cowper (1966) at ν = 0.3.

    κ = 6(1 + ν)(1 + m²)² / [(7 + 6ν)(1 + m²)² + (20 + 12ν) m²], m = r_inner / r_outer
    (G. R. Cowper, J. Appl. Mech. 33 (1966) 335, Table 1). ν = 0.3 is fixed because sections do
    not know their material; give a ``generic`` section to set other shear areas.
    """
    ro = outer_diameter / 2.0
    ri = ro - thickness
    area = math.pi * (ro**2 - ri**2)
    i = math.pi * (ro**4 - ri**4) / 4.0
    m = ri / ro
    nu = 0.3
    kappa = (
        6.0 * (1 + nu) * (1 + m**2) ** 2 / ((7 + 6 * nu) * (1 + m**2) ** 2 + (20 + 12 * nu) * m**2)
    )
    return {
        "A": area,
        "Iy": i,
        "Iz": i,
        "J": 2.0 * i,
        "Ip": 2.0 * i,
        "shear_area_y": kappa * area,
        "shear_area_z": kappa * area,
    }


class FibreGeometry(NamedTuple):
    """Where a section's extreme fibres are, in local (y, z) from the centroid.

    Attributes
    ----------
    kind
        ``"rectangle"`` (the extreme fibres are the four corners ``(±cy, ±cz)``) or
        ``"round"`` (a circle or tube: every point of the outer circle of radius ``cy = cz``).
    cy, cz
        Half-width and half-height (m) of a rectangle; the outer radius twice for a round
        section.
    """

    kind: Literal["rectangle", "round"]
    cy: float
    cz: float


def extreme_fibres(shape: str, A: float, Iy: float, Iz: float) -> FibreGeometry | None:
    """The extreme-fibre geometry of a section shape, from its area and second moments.

    A rectangle ``b × h`` has ``A = b h``, ``Iy = b h³/12``, ``Iz = h b³/12``, so
    ``h = sqrt(12 Iy / A)`` and ``b = sqrt(12 Iz / A)``. A circle or tube with outer and inner
    radii ``ro``, ``ri`` has ``A = π (ro² − ri²)`` and ``Iy = Iz = π (ro⁴ − ri⁴)/4``, so
    ``ro² + ri² = 4 Iy / A`` and ``ro² = (4 Iy / A + A / π) / 2`` (a solid circle: ``ri = 0``).

    Parameters
    ----------
    shape
        The section's ``shape`` (``"rectangle"``, ``"circle"``, ``"tube"``, ``"generic"``).
    A, Iy, Iz
        The section's area (m²) and second moments about local y and z (m⁴).

    Returns
    -------
    FibreGeometry or None
        ``None`` for ``"generic"``: its outline is unknown, so no fibre stress is defined.
    """
    if shape == "rectangle":
        return FibreGeometry(
            "rectangle", 0.5 * math.sqrt(12.0 * Iz / A), 0.5 * math.sqrt(12.0 * Iy / A)
        )
    if shape in ("circle", "tube"):
        ro = math.sqrt(0.5 * (4.0 * Iy / A + A / math.pi))
        return FibreGeometry("round", ro, ro)
    return None
