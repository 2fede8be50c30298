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


def _reference_text(comparison: Comparison) -> str:
    ref = comparison.reference
    if ref.estimate_method == "conservative":
        return f"direct Newmark dt = {ref.dt:.6g} s (finest run)"
    return (
        f"Richardson extrapolation of direct Newmark dt = {ref.dt:.6g} s and {ref.check_dt:.6g} s"
    )


def compare_csv(comparison: Comparison) -> str:
    """One row per run: its settings, seconds, errors (total, time step, reduction) per DOF."""
    buf = io.StringIO()
    ref = comparison.reference
    buf.write(
        f"# reference: {_reference_text(comparison)}, estimated error "
        f"{ref.error_estimate:.4g} of the peak ({ref.estimate_method}); span "
        f"{comparison.span_text()}; {comparison.assumptions}; damping: {comparison.damping}\n"
    )
    dofs = list(comparison.outputs)
    head = [
        "family", "path", "integrator", "integration", "modes", "static_correction", "method",
        "size", "interior_modes", "dt", "dt_factor", "seconds", "offline_seconds",
        "online_seconds", "max_abs_error", "rms_error", "max_rel_error", "time_step_error",
        "reduction_error", "error_indicator", "break_even_revolutions", "vs_exact",
        "in_reference", "torque_error", "peak_stress_error", "torque_reduction_error",
        "peak_stress_reduction_error", *(f"max_rel_{d}" for d in dofs), "refused",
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
            r.method or "",
            "" if r.size is None else str(r.size),
            "" if r.interior_modes is None else str(r.interior_modes),
            f"{r.dt:.10g}",
            f"{r.dt_factor:.10g}",
            _fmt(r.seconds, ".6g"),
            _fmt(r.offline_seconds, ".6g"),
            _fmt(r.online_seconds, ".6g"),
            _fmt(r.max_abs_error, ".6e"),
            _fmt(r.rms_error, ".6e"),
            _fmt(r.max_rel_error, ".6e"),
            _fmt(r.time_step_error, ".6e"),
            _fmt(r.reduction_error, ".6e"),
            _fmt(r.error_indicator, ".6e"),
            "inf" if r.break_even_revolutions == math.inf else _fmt(r.break_even_revolutions),
            _fmt(r.vs_exact, ".6e"),
            str(r.in_reference).lower(),
            _fmt(r.torque_error, ".6e"),
            _fmt(r.peak_stress_error, ".6e"),
            _fmt(r.torque_reduction_error, ".6e"),
            _fmt(r.peak_stress_reduction_error, ".6e"),
            *(_fmt(r.per_dof[d].max_rel, ".6e") if d in r.per_dof else "" for d in dofs),
            '"' + r.refused.replace('"', "'") + '"' if r.refused else "",
        ]
        buf.write(",".join(cells) + "\n")
    return buf.getvalue()


def _assumption_text(comparison: Comparison) -> str:
    return (
        f"{comparison.assumptions}; damping: {comparison.damping}; start: {comparison.initial}; "
        f"span {comparison.span_text()}, scene dt = {comparison.base_dt:g} s; reference: "
        f"{_reference_text(comparison)}"
    )


def _what(r: CompareRun) -> str:
    if r.path == "modal":
        return "" if r.modes is None else f"k={r.modes}"
    if r.path == "reduced":
        if r.method == "craig-bampton":
            return f"k={r.interior_modes}" + ("" if r.size is None else f", r={r.size}")
        return "" if r.size is None else f"r={r.size}"
    return ""


def _breakeven(x: float | None) -> str:
    if x is None:
        return "–"
    return "never" if x == math.inf else f"{x:.3g}"


def _run_row(r: CompareRun) -> str:
    if r.refused is not None:
        dashes = " – |" * 6
        return f"| {r.family} | {r.dt:.4g} | {_what(r)} |{dashes} refused: {r.refused} |"
    extra = []
    if r.in_reference:
        extra.append("a run of the reference")
    if r.vs_exact is not None:
        extra.append(f"vs exact {r.vs_exact:.1e}")
    if r.path == "reduced":
        extra.append(
            f"offline {_fmt(r.offline_seconds, '.3f')} s + online {_fmt(r.online_seconds, '.3f')} "
            f"s; break-even {_breakeven(r.break_even_revolutions)} rev"
        )
    extra.extend(r.warnings)
    ts = "–" if r.time_step_error is None else f"{r.time_step_error:.2e}"
    red = "–" if r.reduction_error is None else f"{r.reduction_error:.2e}"
    ind = "–" if r.error_indicator is None else f"{r.error_indicator:.2e}"
    return (
        f"| {r.family} | {r.dt:.4g} | {_what(r)} | {r.seconds:.3f} | {r.max_rel_error:.2e} | "
        f"{ts} | {red} | {ind} | {r.rms_error:.2e} | {'; '.join(extra)} |"
    )


def _e2(x: float | None) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.2e}"


def _forces_section(comparison: Comparison) -> list[str]:
    """The drive-torque and peak-stress errors beside the displacement errors, if any."""
    runs = [
        r
        for r in comparison.runs
        if r.refused is None and (r.torque_error is not None or r.peak_stress_error is not None)
    ]
    if not runs:
        return []
    ref = comparison.reference
    return [
        "",
        "## Forces: drive torque and peak stress",
        "",
        "The drive torque (relative to the reference's peak torque) and the elements' peak "
        "extreme-fibre stresses (relative to the reference's largest) against the reference, "
        "extrapolated as the displacements are (estimated error: torque "
        f"{_e2(ref.torque_error_estimate)}, peak stress {_e2(ref.stress_error_estimate)}; the "
        "peak of a sampled history is not a smooth function of the step, so the latter is "
        "indicative); the reduction columns are against the direct run at the same Δt: "
        "stresses converge more slowly under truncation than displacements, and the static "
        "correction is where it shows.",
        "",
        "| method | Δt (s) | size | displacement | torque | peak stress | reduction: "
        "displacement | torque | peak stress |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        *(
            f"| {r.family} | {r.dt:.4g} | {_what(r)} | {_e2(r.max_rel_error)} | "
            f"{_e2(r.torque_error)} | {_e2(r.peak_stress_error)} | {_e2(r.reduction_error)} | "
            f"{_e2(r.torque_reduction_error)} | {_e2(r.peak_stress_reduction_error)} |"
            for r in runs
        ),
    ]


def compare_markdown(comparison: Comparison, title: str = "") -> str:
    """The runs, the cheapest method per certified error level, the reference, the assumptions."""
    ref = comparison.reference
    lines = [
        f"# Direct, modal and reduced paths{': ' + title if title else ''}",
        "",
        f"Scene `{comparison.scene_file}`; compared over {comparison.span_text()} "
        f"with the scene's Δt = {comparison.base_dt:g} s; {len(comparison.runs)} runs in "
        f"{comparison.seconds:.1f} s.",
        "",
        "## Reference",
        "",
    ]
    runs = ", ".join(f"{d:.6g} s" for d in ref.run_dts)
    if ref.estimate_method == "richardson":
        ratio = (
            ""
            if ref.extrapolation_ratio is None
            else f", successive extrapolations differ in the ratio {ref.extrapolation_ratio:.1f} "
            "(16 for fourth order)"
        )
        lines.append(
            f"Richardson extrapolation U* = U(h/2) + (U(h/2) − U(h))/3 of the direct Newmark "
            f"(average acceleration) runs at h = Δt/{ref.factor} = {ref.dt:.6g} s and h/2 = "
            f"{ref.check_dt:.6g} s. Direct Newmark runs made: {runs} ({ref.seconds:.2f} s); "
            f"observed order {ref.observed_order:.2f}{ratio}. **Estimated error of the "
            f"reference: {ref.error_estimate:.2e} of the peak**, the largest difference to the "
            "extrapolation one level coarser divided by 15 (a fourth-order extrapolation). "
            "Error levels at or below it are not certified. The finer run differs from the "
            f"reference by {ref.convergence_rel:.2e} of the peak (its own error)."
        )
    else:
        lines.append(
            f"The finest direct Newmark run, Δt/{ref.factor} = {ref.dt:.6g} s (runs made: "
            f"{runs}): the observed order {ref.observed_order:.2f} is not 2, so no "
            f"extrapolation. **Estimated error of the reference: {ref.error_estimate:.2e} of the "
            "peak**, its difference to the next coarser run. Error levels at or below it are "
            "not certified."
        )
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
        "Errors against the reference at the time points each run shares with it, the largest "
        "over the outputs " + ", ".join(f"`{o}`" for o in comparison.outputs) + ", relative to "
        "the peak of each output in the reference. *Total* is the run's error; *time step* is "
        "the direct Newmark run at the same Δt against the reference; *reduction* is the modal "
        "or reduced run against that direct run; *indicator* is the reduced path's own error "
        "indicator, beside its true error.",
        "",
        "| method | Δt (s) | size | seconds | total error | time step | reduction | indicator "
        "| RMS error | remarks |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        *(_run_row(r) for r in comparison.runs),
        "",
        "## Cheapest method per error level",
        "",
        f"A run meets a level when its total error plus the reference's estimated error "
        f"({ref.error_estimate:.1e}) is at most the level. Reduced runs: offline (the basis) and "
        "online (the integration) seconds apart, and the revolutions after which the offline "
        "cost is repaid against the direct Newmark run at the same Δt.",
        "",
        "| level | cheapest run | seconds | offline s | online s | total error "
        "| break-even (rev) |",
        "|---:|---|---:|---:|---:|---:|---:|",
    ]
    for lvl in ERROR_LEVELS:
        c = comparison.cheapest(lvl)
        if not comparison.certified(lvl):
            lines.append(f"| {lvl:g} | not certified (below the reference's error) | | | | | |")
        elif c is None:
            lines.append(f"| {lvl:g} | none of the runs | – | – | – | – | – |")
        else:
            lines.append(
                f"| {lvl:g} | {c.label} | {c.seconds:.3f} | {_fmt(c.offline_seconds, '.3f')} | "
                f"{_fmt(c.online_seconds, '.3f')} | {c.max_rel_error:.2e} | "
                f"{_breakeven(c.break_even_revolutions) if c.path == 'reduced' else ''} |"
            )
    lines += _forces_section(comparison)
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
    """Log–log total error against seconds, one series per method family.

    Reduced runs are drawn at their offline + online seconds (filled) with their online
    seconds alone (hollow) joined to it; the band below the reference's error estimate is
    shaded: errors there are not certified.
    """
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
            # joined in order of refinement: more modes or a larger basis, or a smaller step
            runs = sorted(runs, key=lambda r: (r.modes or r.size or 0, -r.dt))
            xs = [r.seconds for r in runs]
            ys = [max(r.max_rel_error, 1e-16) for r in runs]
            mk = markers[i % len(markers)]
            (line,) = ax.loglog(xs, ys, marker=mk, ls="-", lw=1.0, label=name)
            for r, x, y in zip(runs, xs, ys, strict=True):
                tag = f"Δt×{r.dt_factor:g}" if r.path == "direct" else _what(r)
                if r.path == "reduced":
                    tag += f" Δt×{r.dt_factor:g}"
                    if r.online_seconds is not None and r.online_seconds > 0:
                        ax.loglog([r.online_seconds, x], [y, y], ls=":", lw=0.8,
                                  color=line.get_color())  # fmt: skip
                        ax.loglog([r.online_seconds], [y], marker=mk, ls="none",
                                  mfc="none", color=line.get_color())  # fmt: skip
                ax.annotate(tag, (x, y), fontsize=6.5, xytext=(3, 3), textcoords="offset points")
        est = comparison.reference.error_estimate
        if math.isfinite(est) and est > 0:
            ax.axhspan(1e-16, est, color="grey", alpha=0.12, lw=0)
            label = f"reference's estimated error {est:.1e}: not certified below"
            ax.axhline(est, color="grey", ls=":", lw=1.0, label=label)
        lows = [max(r.max_rel_error, 1e-12) for rs in families.values() for r in rs]
        if lows and math.isfinite(est):
            ax.set_ylim(bottom=max(1e-16, 0.2 * min([est, *lows])))
        ax.set_xlabel("seconds of the run (reduced: offline + online filled, online hollow)")
        ax.set_ylabel("max error relative to the peak (against the Richardson reference)")
        ax.set_title(title or "Error against run time", fontsize=11)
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
