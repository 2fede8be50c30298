"""The resonance map of a frequency sweep: tracked curves against the crank-order lines.

A crank turning at ω (rad/s) excites the elastic mechanism at the crank frequency
f₀ = |ω|/2π and its multiples: the inertia load of a closed cycle is periodic in θ, so its
Fourier series has the orders k·f₀, k = 1, 2, …. A tracked natural-frequency curve f_i(θ)
(:mod:`modalink.analyses.sweep`) that meets an order line is a resonance risk at that crank
angle (docs/theory.md §7.1):

* **crossing** — f_i(θ) = k·f₀ at some θ (``margin`` 0). Between two computed positions the
  curve is the cubic Hermite interpolant of the frequencies and of their slopes df/dθ (the
  sweep's ``slopes_hz_per_deg``, from the derivatives of K(θ) and M(θ)), so the crossing angle
  has the interpolation error O(Δθ⁴) instead of the O(Δθ²) of a straight line between the
  positions, and a curve that crosses a line twice between two positions is seen;
* **approach** — a local minimum of the relative distance |f_i(θ) − k·f₀| / (k·f₀) that is not
  a crossing, within ``margin`` (default 0.05): a stationary point of the interpolant that turns
  back before reaching the line (a maximum below it or a minimum above it), or an end of a sweep
  that does not cover the whole revolution when the curve heads towards the line there.

The orders run from 1 to the highest that a swept frequency reaches within the margin,
``floor(max f / (f₀ (1 − margin)))``. A drive with ω = 0 has no order lines: the map is empty
and says so.

For a range of crank speeds, :func:`campbell` gives the Campbell diagram: in this linear model
the frequencies depend on θ and not on the speed, so each mode is the band
[min_θ f_i, max_θ f_i] at every speed, and the order lines k·n/60 (n in rpm) meet it over a
range of speeds (docs/theory.md §7.2).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from modalink.exceptions import InputError
from modalink.scene.types import Scene

__all__ = [
    "DEFAULT_RESONANCE_MARGIN",
    "MAX_CAMPBELL_ORDERS",
    "CampbellMap",
    "CriticalSpeeds",
    "Resonance",
    "ResonanceMap",
    "campbell",
    "crank_frequency_hz",
    "resonance_map",
    "sweep_resonance",
]

DEFAULT_RESONANCE_MARGIN = 0.05
# relative tolerance on the sweep's span when deciding that it covers one whole revolution
_TURN_TOL = 1e-9
# an interval whose interpolant varies less than this (relative to the frequency) is flat
_FLAT = 1e-13
# order lines of a Campbell diagram at most (the lowest; a note says when more would meet a band)
MAX_CAMPBELL_ORDERS = 100


@dataclass(frozen=True, slots=True)
class Resonance:
    """One resonance risk: a tracked curve meeting or approaching a crank-order line.

    Attributes
    ----------
    mode
        The tracked curve, numbered from 1 (the sweep's column ``mode - 1``).
    order
        The order k of the line k·f₀.
    angle_deg
        Crank angle of the crossing, or of the closest approach.
    frequency_hz
        The curve's frequency there (for a crossing, k·f₀).
    margin
        |f − k·f₀| / (k·f₀) at that angle: 0 for a crossing.
    """

    mode: int
    order: int
    angle_deg: float
    frequency_hz: float
    margin: float

    @property
    def kind(self) -> Literal["crossing", "approach"]:
        """``"crossing"`` when the curve meets the line (``margin`` 0), else ``"approach"``."""
        return "crossing" if self.margin == 0.0 else "approach"

    def to_json(self) -> dict[str, Any]:
        """JSON form (docs/cli.md §2.3)."""
        return {
            "mode": self.mode,
            "order": self.order,
            "angle_deg": self.angle_deg,
            "frequency_hz": self.frequency_hz,
            "margin": self.margin,
            "kind": self.kind,
        }

    def describe(self) -> str:
        """One line in words."""
        if self.margin == 0.0:
            return (
                f"mode {self.mode} crosses {self.order}x the crank frequency at "
                f"{self.angle_deg:.4g} deg ({self.frequency_hz:.4g} Hz)"
            )
        return (
            f"mode {self.mode} within {100 * self.margin:.2f} % of {self.order}x the crank "
            f"frequency near {self.angle_deg:.4g} deg ({self.frequency_hz:.4g} Hz)"
        )


@dataclass(frozen=True, slots=True)
class CriticalSpeeds:
    """The crank speeds at which one order line meets one mode's frequency band.

    Attributes
    ----------
    mode, order
        The tracked curve (from 1) and the order k.
    rpm
        ``(low, high)``: the speeds n (rpm) with k·n/60 inside [min_θ f, max_θ f], clipped to
        the speed range; ``None`` when the line passes the band outside the range.
    rpm_margin
        ``(low, high)``: the same, with the band widened by the margin
        (f/(1 + m) ≤ k·n/60 ≤ f/(1 − m)), clipped to the speed range.
    """

    mode: int
    order: int
    rpm: tuple[float, float] | None
    rpm_margin: tuple[float, float]

    def to_json(self) -> dict[str, Any]:
        """JSON form (docs/cli.md §2.3)."""
        return {
            "mode": self.mode,
            "order": self.order,
            "rpm": list(self.rpm) if self.rpm is not None else None,
            "rpm_margin": list(self.rpm_margin),
        }


@dataclass(frozen=True, slots=True)
class CampbellMap:
    """The Campbell diagram of a sweep over a range of crank speeds.

    Attributes
    ----------
    speeds_rpm
        ``(low, high)`` crank speeds, rpm.
    bands_hz
        Per tracked curve ``(min_θ f, max_θ f)``, Hz: the same at every speed.
    max_order
        The highest order line k·n/60 that meets a band (within the margin) in the range.
    critical
        Per mode and order whose line meets its band in the range, the speeds; ordered by
        mode, then order.
    margin
        The relative margin.
    note
        What was left out, if anything.
    """

    speeds_rpm: tuple[float, float]
    bands_hz: tuple[tuple[float, float], ...]
    max_order: int
    critical: tuple[CriticalSpeeds, ...]
    margin: float
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        """The ``campbell`` object of the sweep document (docs/cli.md §2.3)."""
        doc: dict[str, Any] = {
            "speeds_rpm": list(self.speeds_rpm),
            "bands_hz": [list(b) for b in self.bands_hz],
            "max_order": self.max_order,
            "critical": [c.to_json() for c in self.critical],
        }
        if self.note:
            doc["note"] = self.note
        return doc


@dataclass(frozen=True, slots=True)
class ResonanceMap:
    """The resonance risks of a sweep.

    Attributes
    ----------
    crank_hz
        The crank frequency f₀ = |ω|/2π (0 when the crank stands still).
    margin
        The relative margin of an approach.
    max_order
        The highest order line considered (0 without order lines).
    resonances
        The risks, sorted by margin (crossings first), then order, mode and angle.
    note
        Why the map is empty or what it assumes (empty when nothing needs saying).
    campbell
        The Campbell diagram, when a range of crank speeds was asked for.
    """

    crank_hz: float
    margin: float
    max_order: int
    resonances: tuple[Resonance, ...]
    note: str = ""
    campbell: CampbellMap | None = None

    @property
    def orders(self) -> tuple[int, ...]:
        """The order lines k = 1 … ``max_order``."""
        return tuple(range(1, self.max_order + 1))

    def to_json(self) -> list[dict[str, Any]]:
        """The ``resonances`` list of the sweep document (docs/cli.md §2.3)."""
        return [r.to_json() for r in self.resonances]

    def text_lines(self, shown: int = 10) -> list[str]:
        """The risks in words for the sweep's summary (the ``shown`` closest)."""
        if self.crank_hz == 0.0:
            lines = [f"  resonances: {self.note}"]
        else:
            head = (
                f"  resonances (crank {self.crank_hz:.4g} Hz, orders 1..{self.max_order}, "
                f"margin {100 * self.margin:g} %): {len(self.resonances) or 'none'}"
            )
            lines = [head + (f"; {self.note}" if self.note else "")]
            lines += [f"    {x.describe()}" for x in self.resonances[:shown]]
            if len(self.resonances) > shown:
                lines.append(f"    ... and {len(self.resonances) - shown} more (--json, -o DIR)")
        if self.campbell is not None:
            c = self.campbell
            lines.append(
                f"  Campbell diagram {c.speeds_rpm[0]:g}..{c.speeds_rpm[1]:g} rpm: "
                f"{sum(x.rpm is not None for x in c.critical)} mode/order pairs cross in the "
                f"range (orders 1..{c.max_order})"
            )
        return lines


def sweep_resonance(
    scene: Scene,
    angles_deg: ArrayLike,
    frequencies_hz: ArrayLike,
    slopes_hz_per_deg: ArrayLike,
    margin: float,
) -> ResonanceMap:
    """The resonance map of a scene's sweep against its drive's crank-order lines.

    With ``[analysis.sweep] speeds_rpm`` it carries the Campbell diagram of that range.
    """
    if scene.mechanism is None:
        raise InputError(f"{scene.file}: a resonance map needs a [mechanism] (a crank)")
    drive = scene.mechanism.drive
    note = ""
    if drive.epsilon != 0.0 and drive.omega != 0.0:
        note = f"the crank accelerates (epsilon = {drive.epsilon:g}): orders of omega"
    f0 = crank_frequency_hz(drive.omega)
    found = resonance_map(angles_deg, frequencies_hz, slopes_hz_per_deg, f0, margin, note=note)
    req = scene.analysis.sweep
    if req is not None and req.speeds_rpm is not None:
        diagram = campbell(frequencies_hz, req.speeds_rpm, margin)
        found = dataclasses.replace(found, campbell=diagram)
    return found


def crank_frequency_hz(omega: float) -> float:
    """The crank frequency |ω|/2π in Hz of a drive turning at ``omega`` rad/s."""
    if isinstance(omega, bool) or not isinstance(omega, (int, float)) or not math.isfinite(omega):
        raise InputError(f"crank_frequency_hz: omega: expected a finite number, got {omega!r}")
    return abs(float(omega)) / (2.0 * math.pi)


def resonance_map(
    angles_deg: ArrayLike,
    frequencies_hz: ArrayLike,
    slopes_hz_per_deg: ArrayLike,
    crank_hz: float,
    margin: float = DEFAULT_RESONANCE_MARGIN,
    *,
    note: str = "",
) -> ResonanceMap:
    """Crossings and approaches of tracked frequency curves with the crank-order lines.

    Parameters
    ----------
    angles_deg
        ``(n,)`` crank angles, strictly increasing (degrees).
    frequencies_hz
        ``(n, count)`` tracked curves (Hz), one column per mode.
    slopes_hz_per_deg
        ``(n, count)`` df/dθ of each curve (Hz per degree); non-finite entries are replaced by
        differences between the positions.
    crank_hz
        The crank frequency f₀ (Hz, ≥ 0); 0 gives an empty map with a note.
    margin
        Relative margin of an approach, in [0, 1).
    note
        Added to the map's note (e.g. what the crank frequency assumes).

    Returns
    -------
    ResonanceMap
    """
    fn = "resonance_map"
    a = np.asarray(angles_deg, dtype=np.float64)
    f = np.asarray(frequencies_hz, dtype=np.float64)
    s = np.array(slopes_hz_per_deg, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"{fn}: angles_deg: expected a non-empty 1-D array, got shape {a.shape}")
    if f.ndim != 2 or f.shape[0] != a.size:
        raise InputError(f"{fn}: frequencies_hz: expected shape ({a.size}, count), got {f.shape}")
    if s.shape != f.shape:
        raise InputError(f"{fn}: slopes_hz_per_deg: expected shape {f.shape}, got {s.shape}")
    if not np.isfinite(a).all() or (a.size > 1 and not (np.diff(a) > 0.0).all()):
        raise InputError(f"{fn}: angles_deg must be finite and strictly increasing")
    if isinstance(crank_hz, bool) or not isinstance(crank_hz, (int, float)):
        raise InputError(f"{fn}: crank_hz: expected a number, got {crank_hz!r}")
    if not (math.isfinite(crank_hz) and crank_hz >= 0.0):
        raise InputError(f"{fn}: crank_hz: expected a finite number >= 0, got {crank_hz!r}")
    if isinstance(margin, bool) or not isinstance(margin, (int, float)):
        raise InputError(f"{fn}: margin: expected a number, got {margin!r}")
    if not 0.0 <= margin < 1.0:
        raise InputError(f"{fn}: margin: expected a number in [0, 1), got {margin!r}")
    crank_hz, margin = float(crank_hz), float(margin)
    notes = [note] if note else []
    if crank_hz == 0.0:
        notes.insert(0, "the drive has omega = 0: no crank-order lines, no resonance map")
        return ResonanceMap(0.0, margin, 0, (), "; ".join(notes))
    finite = f[np.isfinite(f)]
    top = float(finite.max()) if finite.size else 0.0
    max_order = int(math.floor(top / (crank_hz * (1.0 - margin)))) if top > 0.0 else 0
    if max_order < 1:
        notes.insert(0, "every swept frequency lies below the crank frequency and its margin")
        return ResonanceMap(crank_hz, margin, 0, (), "; ".join(notes))
    _fill_slopes(a, f, s)
    kind = _periodicity(a)
    # the step from the last angle back to the first closes a curve only if it is the same
    # mode at both ends, i.e. it holds the same rank among the curves there
    same_rank = np.argsort(np.argsort(f[0])) == np.argsort(np.argsort(f[-1]))
    found: dict[tuple[int, int, float], Resonance] = {}
    for j in range(f.shape[1]):
        curve_kind = "open" if kind == "wrap" and not same_rank[j] else kind
        for r in _curve_risks(a, f[:, j], s[:, j], crank_hz, margin, max_order, curve_kind):
            r = Resonance(j + 1, r.order, r.angle_deg, r.frequency_hz, r.margin)
            key = (r.mode, r.order, round(r.angle_deg, 9))
            if key not in found or r.margin < found[key].margin:
                found[key] = r
    ranked = sorted(found.values(), key=lambda r: (r.margin, r.order, r.mode, r.angle_deg))
    return ResonanceMap(crank_hz, margin, max_order, tuple(ranked), "; ".join(notes))


def campbell(
    frequencies_hz: ArrayLike,
    speeds_rpm: tuple[float, float],
    margin: float = DEFAULT_RESONANCE_MARGIN,
) -> CampbellMap:
    """The Campbell diagram of tracked curves over a range of crank speeds.

    The natural frequencies of the linear model depend on the crank angle, not on the crank
    speed (the inertia load grows with the speed, the stiffness and mass do not change), so
    mode ``i`` occupies the band [min_θ f_i, max_θ f_i] at every speed; order ``k``'s line
    k·n/60 meets it for 60·min f/k ≤ n ≤ 60·max f/k.

    Parameters
    ----------
    frequencies_hz
        ``(n, count)`` tracked curves (Hz).
    speeds_rpm
        ``(low, high)`` crank speeds, 0 < low < high (rpm).
    margin
        Relative margin, in [0, 1).

    Returns
    -------
    CampbellMap
        Orders run from 1 to the highest whose line meets a band within the margin at the
        lowest speed, ``floor(60 max f / (low (1 − margin)))``, at most
        ``MAX_CAMPBELL_ORDERS``.
    """
    fn = "campbell"
    f = np.asarray(frequencies_hz, dtype=np.float64)
    if f.ndim != 2 or f.size == 0:
        raise InputError(f"{fn}: frequencies_hz: expected shape (n, count), got {f.shape}")
    if not np.isfinite(f).any(axis=0).all():
        raise InputError(f"{fn}: frequencies_hz: a curve without any finite frequency")
    try:
        lo, hi = (float(v) for v in speeds_rpm)
    except (TypeError, ValueError):
        raise InputError(f"{fn}: speeds_rpm: expected (low, high), got {speeds_rpm!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise InputError(f"{fn}: speeds_rpm: expected 0 < low < high, got {speeds_rpm!r}")
    if isinstance(margin, bool) or not isinstance(margin, (int, float)):
        raise InputError(f"{fn}: margin: expected a number, got {margin!r}")
    if not 0.0 <= margin < 1.0:
        raise InputError(f"{fn}: margin: expected a number in [0, 1), got {margin!r}")
    fmin, fmax = np.nanmin(f, axis=0), np.nanmax(f, axis=0)
    reach = int(math.floor(60.0 * float(fmax.max()) / (lo * (1.0 - margin))))
    max_order = min(reach, MAX_CAMPBELL_ORDERS)
    note = ""
    if reach > MAX_CAMPBELL_ORDERS:
        note = (
            f"orders {MAX_CAMPBELL_ORDERS + 1}..{reach} also meet a band at the lowest speeds; "
            f"only 1..{MAX_CAMPBELL_ORDERS} are listed"
        )
    critical = []
    for i in range(f.shape[1]):
        for k in range(1, max_order + 1):
            a, b = 60.0 * fmin[i] / k, 60.0 * fmax[i] / k
            wa, wb = a / (1.0 + margin), b / (1.0 - margin)
            if wb < lo or wa > hi:
                continue
            inside = (max(a, lo), min(b, hi)) if b >= lo and a <= hi else None
            critical.append(CriticalSpeeds(i + 1, k, inside, (max(wa, lo), min(wb, hi))))
    bands = tuple((float(x), float(y)) for x, y in zip(fmin, fmax, strict=True))
    return CampbellMap((lo, hi), bands, max_order, tuple(critical), float(margin), note)


def _fill_slopes(a: NDArray[np.float64], f: NDArray[np.float64], s: NDArray[np.float64]) -> None:
    """Replace non-finite slopes by differences between positions (in place)."""
    bad = ~np.isfinite(s)
    if not bad.any():
        return
    diff = np.gradient(f, a, axis=0) if a.size > 1 else np.zeros_like(f)
    s[bad] = diff[bad]


def _periodicity(a: NDArray[np.float64]) -> Literal["open", "wrap", "closed"]:
    """How a grid of crank angles covers the revolution.

    ``"wrap"``: all of it but for its last step (0..357 by 3); ``"closed"``: its last angle is
    the first plus 360°; ``"open"``: any other range.
    """
    if a.size < 2:
        return "open"
    span, step = float(a[-1] - a[0]), float(a[1] - a[0])
    if abs(span - 360.0) <= _TURN_TOL * 360.0:
        return "closed"
    if abs(span + step - 360.0) <= _TURN_TOL * 360.0:
        return "wrap"
    return "open"


def _curve_risks(
    a: NDArray[np.float64],
    f: NDArray[np.float64],
    s: NDArray[np.float64],
    f0: float,
    margin: float,
    max_order: int,
    kind: Literal["open", "wrap", "closed"],
) -> Iterator[Resonance]:
    """The risks of one curve (``mode`` 0: the caller numbers it)."""
    intervals = [(a[k], a[k + 1], f[k], f[k + 1], s[k], s[k + 1]) for k in range(a.size - 1)]
    if kind == "wrap":
        # the curve returns to its start after one revolution: the step from the last angle
        # to the first (+360°) closes it
        intervals.append((a[-1], a[0] + 360.0, f[-1], f[0], s[-1], s[0]))
    last = len(intervals) - 1
    for i, (ta, tb, fa, fb, sa, sb) in enumerate(intervals):
        if not all(map(math.isfinite, (fa, fb, sa, sb))):
            continue
        include_end = kind == "open" and i == last
        yield from _interval_risks(ta, tb, fa, fb, sa, sb, f0, margin, max_order, include_end)
    if kind == "open" and math.isfinite(f[0]) and math.isfinite(f[-1]):
        # the ends of a partial range: the distance to the line the curve leaves (first) or
        # heads to (last) is smallest at the end itself
        if a.size == 1:
            yield from _near(a[0], f[0], +1, f0, margin, max_order)
            yield from _near(a[0], f[0], -1, f0, margin, max_order)
        else:
            if s[0] != 0.0:
                yield from _near(a[0], f[0], -1 if s[0] > 0 else +1, f0, margin, max_order)
            if s[-1] != 0.0:
                yield from _near(a[-1], f[-1], +1 if s[-1] > 0 else -1, f0, margin, max_order)


def _near(
    angle: float, freq: float, side: int, f0: float, margin: float, max_order: int
) -> Iterator[Resonance]:
    """The order line just above (``side`` +1) or below (−1) ``freq``, if within the margin."""
    k = math.ceil(freq / f0) if side > 0 else math.floor(freq / f0)
    if side > 0 and k * f0 == freq:
        return  # on the line: a crossing, found by the interval search
    if not 1 <= k <= max_order:
        return
    m = abs(freq - k * f0) / (k * f0)
    if 0.0 < m <= margin:
        yield Resonance(0, int(k), float(angle), float(freq), float(m))


def _interval_risks(
    ta: float,
    tb: float,
    fa: float,
    fb: float,
    sa: float,
    sb: float,
    f0: float,
    margin: float,
    max_order: int,
    include_end: bool,
) -> Iterator[Resonance]:
    """Crossings and stationary approaches on one interval of the Hermite interpolant.

    With t = (θ − θa)/h ∈ [0, 1], H(t) = c0 + c1 t + c2 t² + c3 t³ takes the values and slopes
    of both ends. Its stationary points split [0, 1] into monotone pieces; each order line
    within a piece's range is crossed once there (found by Brent's method). A piece owns its
    left end and not its right (so a crossing exactly at a position is counted once), except
    the last piece of an open range.
    """
    h = tb - ta
    c0, c1 = fa, h * sa
    c2 = 3.0 * (fb - fa) - 2.0 * h * sa - h * sb
    c3 = 2.0 * (fa - fb) + h * sa + h * sb

    def H(t: float) -> float:
        return c0 + t * (c1 + t * (c2 + t * c3))

    scale = max(abs(fa), abs(fb))
    if max(abs(c1), abs(c2), abs(c3)) <= _FLAT * scale:
        # flat: the curve runs along a constant; it crosses a line only by lying on it, and
        # its distance to the neighbouring lines is the same all along (reported at θa)
        k = round(fa / f0)
        if k * f0 == fa and 1 <= k <= max_order:
            yield Resonance(0, int(k), float(ta), float(k * f0), 0.0)
        else:
            yield from _near(ta, fa, +1, f0, margin, max_order)
            yield from _near(ta, fa, -1, f0, margin, max_order)
        return
    stationary = [t for t in _quadratic_roots(3.0 * c3, 2.0 * c2, c1) if 0.0 < t < 1.0]
    cuts = [0.0, *sorted(stationary), 1.0]
    for p in range(len(cuts) - 1):
        tl, tr = cuts[p], cuts[p + 1]
        hl, hr = H(tl), H(tr)
        closed_right = include_end and p == len(cuts) - 2
        lo, hi = min(hl, hr), max(hl, hr)
        for k in range(max(1, math.ceil(lo / f0)), min(max_order, math.floor(hi / f0)) + 1):
            c = k * f0
            if c == hr and not closed_right and hl != hr:
                continue  # the next piece's left end
            if not lo <= c <= hi:
                continue
            if c == hl:
                t = tl
            elif c == hr:
                t = tr
            else:
                t = scipy.optimize.brentq(lambda x, c=c: H(x) - c, tl, tr, xtol=1e-15)
            yield Resonance(0, k, float(ta + t * h), float(c), 0.0)
    for t in [0.0, *stationary] if c1 == 0.0 else stationary:
        curvature = 2.0 * c2 + 6.0 * c3 * t
        if curvature == 0.0:
            continue
        # a maximum approaches the line above, a minimum the line below
        yield from _near(ta + t * h, H(t), +1 if curvature < 0 else -1, f0, margin, max_order)


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a x² + b x + c, computed without cancellation (any of a, b may vanish)."""
    if a == 0.0:
        return [-c / b] if b != 0.0 else []
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    roots = [q / a]
    if q != 0.0:
        roots.append(c / q)
    return roots
