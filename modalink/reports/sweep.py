"""Output files of a frequency sweep: CSV, JSON, a PNG plot and a markdown summary.

The resonance map (:mod:`modalink.analyses.resonance`) adds ``resonances.csv``, a section of
the markdown and the crank-order lines with the risks on the plot.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from modalink.analyses.resonance import CampbellMap, ResonanceMap
from modalink.analyses.sweep import SweepResult
from modalink.reports.files import atomic_path, write_json, write_text

__all__ = [
    "campbell_markdown",
    "plot_campbell",
    "plot_sweep",
    "resonance_csv",
    "resonance_markdown",
    "sweep_csv",
    "sweep_markdown",
    "write_sweep",
]

# order lines drawn on the plot at most (the lowest), and labelled at most
MAX_DRAWN_ORDERS = 60
MAX_LABELLED_ORDERS = 20
# rows of the resonance table in the markdown (the closest; all of them are in the CSV)
MARKDOWN_RESONANCES = 20


def sweep_csv(result: SweepResult) -> str:
    """One row per angle: the angle, the tracked frequencies, then their slopes df/dθ."""
    buf = io.StringIO()
    buf.write(f"# {result.assumptions}\n")
    names = [f"mode{j + 1}_hz" for j in range(result.count)]
    names += [f"mode{j + 1}_slope_hz_per_deg" for j in range(result.count)]
    buf.write("angle_deg," + ",".join(names) + "\n")
    for a, row, slope in zip(
        result.angles_deg, result.frequencies_hz, result.slopes_hz_per_deg, strict=True
    ):
        buf.write(f"{a:.10g}," + ",".join(f"{v:.10g}" for v in (*row, *slope)) + "\n")
    return buf.getvalue()


def sweep_markdown(result: SweepResult, title: str = "") -> str:
    """A markdown summary: per mode its minimum and maximum and where they occur, the events."""
    lines = [
        f"# Natural frequencies per crank position{': ' + title if title else ''}",
        "",
        f"Model: {result.assumptions}.",
        "",
        f"{len(result.angles_deg)} positions from {result.angles_deg[0]:g}° to "
        f"{result.angles_deg[-1]:g}°; curves tracked by mass-weighted MAC "
        f"(smallest assigned MAC {result.track_mac.min():.3f}); solver {result.solver}"
        f"{' warm-started from the previous position' if result.warm_start else ''}; "
        f"{int(result.iterations.sum())} iterations, {result.seconds:.2f} s. "
        f"Certificates: max relative residual {result.max_residual.max():.2e}, Sturm checks "
        f"{'all passed' if result.sturm_ok.all() else 'FAILED at some positions'}.",
        "",
        "The steepest slope of each curve is df/dθ from the derivatives of K(θ) and M(θ) at "
        "the computed positions.",
        "",
        "| mode | min (Hz) | at θ (°) | max (Hz) | at θ (°) | variation "
        "| steepest (Hz/°) | at θ (°) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for e in result.extremes():
        var = (e["max_hz"] - e["min_hz"]) / e["min_hz"]
        lines.append(
            f"| {e['mode']} | {e['min_hz']:.4f} | {e['min_angle_deg']:g} | {e['max_hz']:.4f} | "
            f"{e['max_angle_deg']:g} | {100 * var:.2f} % | {e['steepest_hz_per_deg']:+.4g} | "
            f"{e['steepest_angle_deg']:g} |"
        )
    lines.append("")
    if result.events:
        lines.append("Crossings and veerings:")
        lines.append("")
        for ev in result.events:
            lines.append(
                f"- {ev.kind} of modes {ev.modes[0]} and {ev.modes[1]} near θ = "
                f"{ev.angle_deg:.4g}° ({ev.frequency_hz:.4g} Hz)"
            )
    else:
        lines.append("No crossings or veerings among the tracked curves.")
    lines.append("")
    if result.resonance is not None:
        lines.append(resonance_markdown(result.resonance))
        if result.resonance.campbell is not None:
            lines.append(campbell_markdown(result.resonance.campbell))
    return "\n".join(lines)


def campbell_markdown(c: CampbellMap, rows: int = 2 * MARKDOWN_RESONANCES) -> str:
    """The markdown section of a Campbell diagram: the speeds at which an order meets a mode.

    The first ``rows`` mode/order pairs (by mode, then order); all of them are in the JSON.
    """
    lo, hi = c.speeds_rpm
    lines = [
        "## Campbell diagram",
        "",
        f"Crank speeds {lo:g}..{hi:g} rpm. The frequencies of this linear model depend on the "
        "crank angle, not on the speed, so each mode is its band min..max over the revolution "
        f"at every speed; the order lines are k·n/60 (k = 1..{c.max_order}). Speeds at which "
        f"an order line passes through a band (and within {100 * c.margin:g} % of it)"
        f"{'; ' + c.note if c.note else ''}:",
        "",
    ]
    if not c.critical:
        return "\n".join([*lines, "None in the range.", ""])
    lines += ["| mode | order | band (Hz) | crossing (rpm) | within the margin (rpm) |",
              "|---:|---:|---:|---:|---:|"]  # fmt: skip
    for x in c.critical[:rows]:
        band = c.bands_hz[x.mode - 1]
        inside = f"{x.rpm[0]:.5g}..{x.rpm[1]:.5g}" if x.rpm is not None else "–"
        lines.append(
            f"| {x.mode} | {x.order}× | {band[0]:.4g}..{band[1]:.4g} | {inside} | "
            f"{x.rpm_margin[0]:.5g}..{x.rpm_margin[1]:.5g} |"
        )
    lines.append("")
    if len(c.critical) > rows:
        lines += [f"{len(c.critical) - rows} more in `sweep.json` (`campbell`).", ""]
    return "\n".join(lines)


def resonance_csv(r: ResonanceMap, assumptions: str = "") -> str:
    """One row per resonance risk, closest first: mode, order, kind, angle, frequency, margin."""
    buf = io.StringIO()
    if assumptions:
        buf.write(f"# {assumptions}\n")
    buf.write(
        f"# crank frequency {r.crank_hz:.10g} Hz, orders 1..{r.max_order}, margin {r.margin:g}"
        f"{'; ' + r.note if r.note else ''}\n"
    )
    buf.write("mode,order,kind,angle_deg,frequency_hz,margin\n")
    for x in r.resonances:
        buf.write(
            f"{x.mode},{x.order},{x.kind},{x.angle_deg:.10g},{x.frequency_hz:.10g},{x.margin:.6g}\n"
        )
    return buf.getvalue()


def resonance_markdown(r: ResonanceMap, rows: int = MARKDOWN_RESONANCES) -> str:
    """The markdown section of the resonance risks (the ``rows`` closest)."""
    lines = ["## Resonance risks", ""]
    if r.crank_hz == 0.0:
        lines += [f"None computed: {r.note}.", ""]
        return "\n".join(lines)
    lines += [
        f"Crank frequency f₀ = {r.crank_hz:.4f} Hz; order lines k·f₀ for k = 1..{r.max_order}; "
        f"a curve within {100 * r.margin:g} % of a line (relative to k·f₀) is listed with its "
        f"margin, a crossing with margin 0{'; ' + r.note if r.note else ''}.",
        "",
    ]
    if not r.resonances:
        lines += ["No tracked curve crosses or approaches an order line.", ""]
        return "\n".join(lines)
    lines += [
        "| mode | order | kind | at θ (°) | frequency (Hz) | margin |",
        "|---:|---:|---|---:|---:|---:|",
    ]
    for x in r.resonances[:rows]:
        lines.append(
            f"| {x.mode} | {x.order}× | {x.kind} | {x.angle_deg:.4g} | {x.frequency_hz:.4f} | "
            f"{100 * x.margin:.2f} % |"
        )
    lines.append("")
    if len(r.resonances) > rows:
        lines += [f"{len(r.resonances) - rows} more in `resonances.csv`.", ""]
    return "\n".join(lines)


def plot_sweep(result: SweepResult, path: str | Path, title: str = "") -> Path:
    """Frequency against crank angle, one line per tracked mode, events marked (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 5.5), dpi=110)
    try:
        for j in range(result.count):
            ax.plot(result.angles_deg, result.frequencies_hz[:, j], lw=1.4, label=f"mode {j + 1}")
        crossings = [(e.angle_deg, e.frequency_hz) for e in result.events if e.kind == "crossing"]
        veerings = [(e.angle_deg, e.frequency_hz) for e in result.events if e.kind == "veering"]
        if crossings:
            xs, ys = zip(*crossings, strict=True)
            ax.scatter(xs, ys, marker="x", s=40, color="black", zorder=5, label="crossing")
        if veerings:
            xs, ys = zip(*veerings, strict=True)
            ax.scatter(xs, ys, marker="o", s=60, facecolors="none", edgecolors="red", zorder=5,
                       label="veering")  # fmt: skip
        ax.set_xlabel("crank angle θ (°)")
        ax.set_ylabel("natural frequency (Hz)")
        ax.set_xlim(result.angles_deg[0], result.angles_deg[-1])
        if result.resonance is not None:
            _draw_resonance(ax, result.resonance)
        ax.set_title(title or "Natural frequencies per crank position", fontsize=11)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.text(0.01, 0.01, result.assumptions, fontsize=7, alpha=0.8)
        fig.tight_layout(rect=(0, 0.03, 1, 1))
        target = Path(path)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return target


def _draw_resonance(ax: Any, r: ResonanceMap) -> None:
    """The crank-order lines (dashed, labelled k×) and the resonance risks on a sweep plot."""
    ax.autoscale(enable=False)  # the lines must not stretch the axes
    lo, hi = ax.get_ylim()
    left, right = ax.get_xlim()
    if r.resonances:  # a crossing in the step from the last angle back to the first
        ax.set_xlim(left, right := max(right, max(x.angle_deg for x in r.resonances)))
    visible = [k for k in r.orders if lo <= k * r.crank_hz <= hi][:MAX_DRAWN_ORDERS]
    every = max(1, -(-len(visible) // MAX_LABELLED_ORDERS))
    for i, k in enumerate(visible):
        ax.axhline(k * r.crank_hz, ls="--", lw=0.7, color="0.45", zorder=1)
        if i % every == 0:
            ax.text(right - 0.005 * (right - left), k * r.crank_hz, f"{k}×", fontsize=7,
                    color="0.3", va="bottom", ha="right")  # fmt: skip
    cross = [(x.angle_deg, x.frequency_hz) for x in r.resonances if x.margin == 0.0]
    near = [(x.angle_deg, x.frequency_hz) for x in r.resonances if x.margin > 0.0]
    if cross:
        xs, ys = zip(*cross, strict=True)
        ax.scatter(xs, ys, marker="D", s=28, color="darkorange", edgecolors="black",
                   linewidths=0.5, zorder=6, label="on an order line")  # fmt: skip
    if near:
        xs, ys = zip(*near, strict=True)
        ax.scatter(xs, ys, marker="D", s=28, facecolors="none", edgecolors="darkorange",
                   zorder=6, label=f"within {100 * r.margin:g} % of one")  # fmt: skip


def plot_campbell(
    c: CampbellMap, path: str | Path, title: str = "", crank_rpm: float | None = None
) -> Path:
    """Frequency bands against crank speed with the order lines k·n/60 (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = c.speeds_rpm
    fig, ax = plt.subplots(figsize=(9, 5.5), dpi=110)
    try:
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for i, (fmin, fmax) in enumerate(c.bands_hz):
            color = colors[i % len(colors)]
            ax.axhspan(fmin, fmax, color=color, alpha=0.35, lw=0, label=f"mode {i + 1}")
            ax.axhline(fmin, color=color, lw=0.8)
            ax.axhline(fmax, color=color, lw=0.8)
        top = 1.08 * max(b[1] for b in c.bands_hz)
        ax.set_xlim(lo, hi)
        ax.set_ylim(0.0, top)
        n = [lo, hi]
        every = max(1, -(-c.max_order // MAX_LABELLED_ORDERS))
        for k in range(1, c.max_order + 1):
            ax.plot(n, [k * lo / 60.0, k * hi / 60.0], ls="--", lw=0.7, color="0.45")
            if (k - 1) % every == 0:
                # label where the line leaves the plot: at the right edge or below the top
                x_end = min(hi, 60.0 * 0.97 * top / k)
                ax.text(x_end, k * x_end / 60.0, f"{k}×", fontsize=7, color="0.3",
                        ha="right", va="bottom" if x_end == hi else "center")  # fmt: skip
        for x in c.critical:
            if x.rpm is not None:
                ax.plot(x.rpm, [x.order * x.rpm[0] / 60.0, x.order * x.rpm[1] / 60.0],
                        color="darkorange", lw=2.2, solid_capstyle="butt", zorder=5)  # fmt: skip
        if crank_rpm is not None and lo <= crank_rpm <= hi:
            ax.axvline(crank_rpm, color="black", lw=1.0, label=f"scene's speed {crank_rpm:.4g}")
        ax.set_xlabel("crank speed n (rpm)")
        ax.set_ylabel("natural frequency (Hz)")
        ax.set_title(title or "Campbell diagram", fontsize=11)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.text(0.01, 0.01, "bands: min..max over the crank revolution (the frequencies do "
                 "not depend on the speed); orange: an order line inside a band", fontsize=7,
                 alpha=0.8)  # fmt: skip
        fig.tight_layout(rect=(0, 0.03, 1, 1))
        target = Path(path)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return target


def write_sweep(result: SweepResult, out_dir: str | Path, title: str = "") -> dict[str, Path]:
    """Write ``sweep.csv``, ``sweep.json``, ``sweep.png`` and ``sweep.md`` into ``out_dir``.

    With a resonance map also ``resonances.csv``, and ``campbell.png`` for a speed range.
    """
    out = Path(out_dir)
    files = {
        "csv": write_text(out / "sweep.csv", sweep_csv(result)),
        "json": write_json(out / "sweep.json", result.to_json()),
        "png": plot_sweep(result, out / "sweep.png", title),
        "markdown": write_text(out / "sweep.md", sweep_markdown(result, title)),
    }
    if result.resonance is not None:
        files["resonances"] = write_text(
            out / "resonances.csv", resonance_csv(result.resonance, result.assumptions)
        )
        if result.resonance.campbell is not None:
            rpm = 60.0 * result.resonance.crank_hz or None
            files["campbell"] = plot_campbell(
                result.resonance.campbell, out / "campbell.png", title, crank_rpm=rpm
            )
    return files
