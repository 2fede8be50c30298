"""Output files of ``modalink compare``: CSV, JSON, a Pareto PNG and a markdown summary."""

from __future__ import annotations

import io
import math
from pathlib import Path

from modalink.analyses.compare import ERROR_LEVELS, CompareRun, Comparison
from modalink.reports.files import atomic_path, write_json, write_text

__all__ = ["compare_csv", "compare_markdown", "plot_pareto", "write_compare"]


def _fmt(x: float | None, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    return format(x, spec)


def compare_csv(comparison: Comparison) -> str:
    """One row per run: its settings, wall time, overall errors and per-DOF relative errors."""
    buf = io.StringIO()
    ref = comparison.reference
    buf.write(
        f"# reference: direct newmark dt = {ref.dt:.10g} s (convergence vs dt = "
        f"{ref.check_dt:.10g} s: max rel difference {ref.convergence_rel:.4g}); span "
        f"{comparison.span_text()}; {comparison.assumptions}; damping: {comparison.damping}\n"
    )
    dofs = list(comparison.outputs)
    head = [
        "family", "path", "integrator", "integration", "modes", "static_correction", "dt",
        "dt_factor", "seconds", "max_abs_error", "rms_error", "max_rel_error",
        "vs_direct_same_dt", "vs_exact", *(f"max_rel_{d}" for d in dofs), "refused",
    ]  # fmt: skip
    buf.write(",".join(head) + "\n")
    for r in comparison.runs:
        cells = [
            r.family,
            r.path,
            r.integrator,
            r.integration or "",
            "" if r.modes is None else str(r.modes),
            "" if r.static_correction is None else str(r.static_correction).lower(),
            f"{r.dt:.10g}",
            f"{r.dt_factor:.10g}",
            _fmt(r.seconds, ".6g"),
            _fmt(r.max_abs_error, ".6e"),
            _fmt(r.rms_error, ".6e"),
            _fmt(r.max_rel_error, ".6e"),
            _fmt(r.vs_direct_same_dt, ".6e"),
            _fmt(r.vs_exact, ".6e"),
            *(_fmt(r.per_dof[d].max_rel, ".6e") if d in r.per_dof else "" for d in dofs),
            '"' + r.refused.replace('"', "'") + '"' if r.refused else "",
        ]
        buf.write(",".join(cells) + "\n")
    return buf.getvalue()


def _assumption_text(comparison: Comparison) -> str:
    return (
        f"{comparison.assumptions}; damping: {comparison.damping}; start: {comparison.initial}; "
        f"span {comparison.span_text()}, scene dt = {comparison.base_dt:g} s; reference: direct "
        f"Newmark dt = {comparison.reference.dt:g} s"
    )


def _run_row(r: CompareRun) -> str:
    if r.refused is not None:
        return (
            f"| {r.family} | {r.dt:.4g} | {'' if r.modes is None else r.modes} | – | – | – | "
            f"refused: {r.refused} |"
        )
    extra = []
    if r.vs_direct_same_dt is not None:
        extra.append(f"vs direct same Δt {r.vs_direct_same_dt:.1e}")
    if r.vs_exact is not None:
        extra.append(f"vs exact {r.vs_exact:.1e}")
    return (
        f"| {r.family} | {r.dt:.4g} | {'' if r.modes is None else r.modes} | {r.seconds:.3f} | "
        f"{r.max_rel_error:.2e} | {r.rms_error:.2e} | {'; '.join(extra)} |"
    )


def compare_markdown(comparison: Comparison, title: str = "") -> str:
    """The runs, the cheapest method per error level, the reference and the assumptions."""
    ref = comparison.reference
    own = 4.0 / 3.0 * ref.convergence_rel
    lines = [
        f"# Modal versus direct path{': ' + title if title else ''}",
        "",
        f"Scene `{comparison.scene_file}`; compared over {comparison.span_text()} "
        f"with the scene's Δt = {comparison.base_dt:g} s; {len(comparison.runs)} runs in "
        f"{comparison.seconds:.1f} s.",
        "",
        "## Reference",
        "",
        f"Direct path, Newmark (average acceleration), Δt/{ref.factor} = {ref.dt:.6g} s "
        f"({ref.seconds:.2f} s). Convergence check against Δt/{2 * ref.factor} = "
        f"{ref.check_dt:.6g} s: largest difference {ref.convergence_abs:.3e} "
        f"({ref.convergence_rel:.3e} of the peak); for a second-order method the reference's own "
        f"error is about 4/3 of it, {own:.1e}. Errors below that are not resolved by the "
        "reference.",
    ]
    if ref.exact_vs_reference is not None:
        lines += [
            "",
            f"Second reference (fixed structure): modal superposition of all "
            f"{ref.exact_modes} modes with exact integration at Δt = {ref.exact_dt:.6g} s; its "
            f"largest relative difference to the reference is {ref.exact_vs_reference:.3e}.",
        ]
    lines += [
        "",
        "## Runs",
        "",
        "Errors against the reference at each run's own time points, the largest over the "
        "outputs " + ", ".join(f"`{o}`" for o in comparison.outputs) + " (relative: to the "
        "peak of each output in the reference).",
        "",
        "| method | Δt (s) | modes | seconds | max rel error | RMS error | remarks |",
        "|---|---:|---:|---:|---:|---:|---|",
        *(_run_row(r) for r in comparison.runs),
        "",
        "## Cheapest method per error level (max relative error)",
        "",
        "| level | cheapest run | seconds | max rel error |",
        "|---:|---|---:|---:|",
    ]
    for lvl in ERROR_LEVELS:
        c = comparison.cheapest(lvl)
        flag = " (below the reference's own error)" if lvl < own else ""
        if c is None:
            lines.append(f"| {lvl:g}{flag} | none of the runs | – | – |")
        else:
            lines.append(f"| {lvl:g}{flag} | {c.label} | {c.seconds:.3f} | {c.max_rel_error:.2e} |")
    lines += [
        "",
        "## Model assumptions",
        "",
        f"{comparison.assumptions}. Damping: {comparison.damping}. Initial state: "
        f"{comparison.initial}.",
    ]
    if comparison.notes:
        lines += ["", "## Notes", "", *(f"- {n}" for n in comparison.notes)]
    return "\n".join(lines) + "\n"


def plot_pareto(comparison: Comparison, path: str | Path, title: str = "") -> Path:
    """Log–log maximum relative error against wall time, one series per method family."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 6.5), dpi=110)
    try:
        families: dict[str, list[CompareRun]] = {}
        for r in comparison.runs:
            if r.refused is None and math.isfinite(r.max_rel_error) and r.seconds > 0:
                families.setdefault(r.family, []).append(r)
        markers = "osD^v<>ph*"
        for i, (name, runs) in enumerate(sorted(families.items())):
            # joined in order of refinement: more modes, or a smaller time step
            runs = sorted(runs, key=lambda r: (r.modes or 0, -r.dt))
            xs = [r.seconds for r in runs]
            ys = [max(r.max_rel_error, 1e-16) for r in runs]
            ax.loglog(xs, ys, marker=markers[i % len(markers)], ls="-", lw=1.0, label=name)
            for r, x, y in zip(runs, xs, ys, strict=True):
                tag = f"k={r.modes}" if r.path == "modal" else f"Δt×{r.dt_factor:g}"
                ax.annotate(tag, (x, y), fontsize=6.5, xytext=(3, 3), textcoords="offset points")
        ref = comparison.reference
        if ref.convergence_rel > 0:
            ax.axhline(
                4.0 / 3.0 * ref.convergence_rel, color="grey", ls=":", lw=1.0,
                label="reference's own error (≈ 4/3 Δt/8–Δt/16 difference)",
            )  # fmt: skip
        ax.set_xlabel("wall time of the run (s)")
        ax.set_ylabel("max error relative to the peak (reference: direct Newmark Δt/8)")
        ax.set_title(title or "Modal vs direct path: error against run time", fontsize=11)
        ax.grid(True, which="both", alpha=0.3)
        if families:
            ax.legend(fontsize=7.5, loc="best")
        fig.text(0.01, 0.005, _assumption_text(comparison), fontsize=6.5, alpha=0.85, wrap=True)
        fig.tight_layout(rect=(0, 0.05, 1, 1))
        target = Path(path)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return target


def write_compare(comparison: Comparison, out_dir: str | Path, title: str = "") -> dict[str, Path]:
    """Write ``compare.csv``, ``compare.json``, ``compare_pareto.png`` and ``compare.md``.

    Parameters
    ----------
    comparison
        The result of :func:`modalink.analyses.compare.compare`.
    out_dir
        Folder (created if missing); every file is written atomically.
    title
        Title of the figure and the markdown summary.

    Returns
    -------
    dict
        ``"csv"``, ``"json"``, ``"png"``, ``"md"`` -> path written.
    """
    out = Path(out_dir)
    return {
        "csv": write_text(out / "compare.csv", compare_csv(comparison)),
        "json": write_json(out / "compare.json", comparison.to_json()),
        "png": plot_pareto(comparison, out / "compare_pareto.png", title),
        "md": write_text(out / "compare.md", compare_markdown(comparison, title)),
    }
