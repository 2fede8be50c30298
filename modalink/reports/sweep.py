"""Output files of a frequency sweep: CSV, JSON, a PNG plot and a markdown summary."""

from __future__ import annotations

import io
from pathlib import Path

from modalink.analyses.sweep import SweepResult
from modalink.reports.files import atomic_path, write_json, write_text

__all__ = ["plot_sweep", "sweep_csv", "sweep_markdown", "write_sweep"]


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


def write_sweep(result: SweepResult, out_dir: str | Path, title: str = "") -> dict[str, Path]:
    """Write ``sweep.csv``, ``sweep.json``, ``sweep.png`` and ``sweep.md`` into ``out_dir``."""
    out = Path(out_dir)
    return {
        "csv": write_text(out / "sweep.csv", sweep_csv(result)),
        "json": write_json(out / "sweep.json", result.to_json()),
        "png": plot_sweep(result, out / "sweep.png", title),
        "markdown": write_text(out / "sweep.md", sweep_markdown(result, title)),
    }
