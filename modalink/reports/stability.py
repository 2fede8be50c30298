"""Output files of the integrator stability study: PNG figures, CSV/JSON tables, markdown.

:func:`write_stability` writes, for an :class:`~modalink.analyses.stability.IntegratorStudy`
and (optionally) a :class:`~modalink.analyses.stability.SceneStudy`:

* ``integrators_spectral_radius.png``, ``integrators_period_elongation.png``,
  ``integrators_damping.png``: the closed-form curves against ``dt/T`` (log axis) with the
  simulated SDOF measurements as markers;
* ``scene_modes.png``: period error and numerical damping of every computed mode of the
  scene against its frequency, with the chosen step marked;
* ``integrators_closed_form.csv``, ``integrators_measured.csv``, ``scene_modes.csv``,
  ``stability.json`` and ``stability.md`` (a markdown section for a report).

Every file is written atomically (:mod:`modalink.reports.files`).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from modalink.analyses.stability import IntegratorStudy, SceneStudy
from modalink.reports.files import write_bytes, write_json, write_text
from modalink.validation.integrators import sdof_characteristics

__all__ = ["stability_markdown", "write_stability"]


@dataclass(frozen=True)
class _Scheme:
    """The four parameters of a Newmark-family scheme (for the closed forms)."""

    beta: float
    gamma: float
    alpha_m: float
    alpha_f: float


def _fmt(x: float) -> str:
    v = float(x)
    if math.isnan(v):
        return ""
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.10g}"


def _closed_csv(study: IntegratorStudy) -> str:
    lines = [
        f"# closed-form SDOF characteristics (xi = {study.xi:g}); Hughes FEM 1987 §9.1",
        "scheme,dt_over_T,spectral_radius,period_elongation,algorithmic_damping",
    ]
    for c in study.curves:
        for r, rho, pe, xb in zip(
            c.dt_over_T, c.spectral_radius, c.period_elongation, c.algorithmic_damping, strict=True
        ):
            lines.append(f"{c.label},{_fmt(r)},{_fmt(rho)},{_fmt(pe)},{_fmt(xb)}")
    return "\n".join(lines) + "\n"


_MEASURED_KEYS = (
    "dt_over_T",
    "spectral_radius",
    "closed_root_modulus",
    "measured_root_modulus",
    "closed_period_elongation",
    "measured_period_elongation",
    "closed_damping",
    "measured_damping",
    "max_difference",
)


def _measured_csv(study: IntegratorStudy) -> str:
    lines = [
        "# simulated SDOF free vibration (real integrator classes) vs closed form",
        "scheme," + ",".join(_MEASURED_KEYS) + ",refused",
    ]
    for p in study.measured:
        values = ",".join(_fmt(getattr(p, k)) for k in _MEASURED_KEYS)
        refused = '"' + p.refused.replace('"', "'") + '"' if p.refused else ""
        lines.append(f"{p.label},{values},{refused}")
    return "\n".join(lines) + "\n"


def _scene_csv(study: SceneStudy) -> str:
    lines = [
        f"# {study.title} ({study.file}); {study.integrator}; dt = {study.dt:g} s; "
        f"omega_max dt = {study.omega_max_dt:.6g}",
        "mode,frequency_hz,omega,dt_over_T,spectral_radius,period_error,numerical_damping,stable",
    ]
    for i in range(study.count):
        lines.append(
            f"{i + 1},{_fmt(study.frequencies_hz[i])},{_fmt(study.omegas[i])},"
            f"{_fmt(study.dt_over_T[i])},{_fmt(study.spectral_radius[i])},"
            f"{_fmt(study.period_error[i])},{_fmt(study.numerical_damping[i])},"
            f"{bool(study.mode_stable[i])}"
        )
    return "\n".join(lines) + "\n"


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _integrator_figure(study: IntegratorStudy, field: str, ylabel: str, symlog: bool) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    measured_field = {
        "spectral_radius": "measured_root_modulus",
        "period_elongation": "measured_period_elongation",
        "algorithmic_damping": "measured_damping",
    }[field]
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    try:
        for i, c in enumerate(study.curves):
            color = f"C{i % 10}"
            ax.plot(c.dt_over_T, getattr(c, field), "-", color=color, lw=1.2, label=c.label)
            pts = [p for p in study.points(c.label) if not p.refused]
            if pts:
                ax.plot(
                    [p.dt_over_T for p in pts],
                    [getattr(p, measured_field) for p in pts],
                    "o",
                    color=color,
                    ms=4,
                    mfc="none",
                )
        ax.set_xscale("log")
        if symlog:
            ax.set_yscale("symlog", linthresh=1e-3)
        if field == "spectral_radius":
            ax.set_ylim(0.0, 1.5)
            ax.axvline(1.0 / math.pi, color="0.6", ls=":", lw=1)
        ax.set_xlabel("dt / T")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{ylabel} (lines: closed form; circles: simulated SDOF)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        # fixed margins: tight_layout measures every (minor) tick label of the log axes, and
        # was most of this figure's time (0.7 of 0.8 s)
        fig.subplots_adjust(left=0.11, right=0.97, bottom=0.1, top=0.93)
        return _png(fig)
    finally:
        plt.close(fig)


def _scene_figure(study: SceneStudy) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = study.parameters
    scheme = _Scheme(p["beta"], p["gamma"], p["alpha_m"], p["alpha_f"])
    f = np.asarray(study.frequencies_hz)
    positive = f > 0.0
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), dpi=110, sharex=True)
    try:
        if np.any(positive):
            lo, hi = float(f[positive].min()), float(f[positive].max())
            grid = np.logspace(math.log10(lo) - 0.2, math.log10(hi) + 0.2, 200)
            chars = [sdof_characteristics(scheme, 2.0 * math.pi * g * study.dt) for g in grid]
            pe = np.array([c.period_elongation for c in chars])
            xb = np.array([c.algorithmic_damping for c in chars])
            axes[0].plot(grid, np.abs(pe), "-", color="0.6", lw=1, label="closed form")
            axes[1].plot(grid, xb, "-", color="0.6", lw=1, label="closed form")
            axes[0].plot(
                f[positive], np.abs(study.period_error[positive]), "o", ms=4, label="modes"
            )
            axes[1].plot(f[positive], study.numerical_damping[positive], "o", ms=4, label="modes")
        f_unit = 1.0 / (2.0 * math.pi * study.dt)  # omega dt = 1
        f_tenth = 0.1 / study.dt  # dt/T = 0.1
        for ax in axes:
            ax.axvline(
                f_unit, color="C3", ls="--", lw=1, label=f"omega dt = 1 (dt = {study.dt:g} s)"
            )
            ax.axvline(f_tenth, color="C2", ls=":", lw=1, label="dt/T = 0.1")
            if math.isfinite(study.critical_omega_dt):
                ax.axvline(
                    study.critical_omega_dt / (2.0 * math.pi * study.dt),
                    color="k",
                    ls="-.",
                    lw=1,
                    label="stability limit",
                )
            ax.set_xscale("log")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        axes[0].set_yscale("log")
        axes[0].set_ylabel("|period error| (T_bar - T)/T")
        axes[1].set_ylabel("numerical damping ratio xi_bar")
        axes[1].set_xlabel("mode frequency [Hz]")
        top = np.nanmax(np.concatenate([[0.0], np.asarray(study.numerical_damping)]))
        axes[1].set_ylim(-0.005, max(0.05, 1.1 * float(top)))
        axes[0].set_title(
            f"{study.title}\n{study.integrator}, omega_max dt = {study.omega_max_dt:.4g}",
            fontsize=9,
        )
        fig.tight_layout()
        return _png(fig)
    finally:
        plt.close(fig)


def stability_markdown(integrator_study: IntegratorStudy, scene_study: SceneStudy | None) -> str:
    """A markdown section summarising both studies.

    Parameters
    ----------
    integrator_study
        The SDOF study.
    scene_study
        The scene study, or ``None``.

    Returns
    -------
    str
        Markdown text (ends with a newline).
    """
    lines = [
        "## Time-integrator stability and accuracy",
        "",
        "Closed forms from the amplification matrix (Hughes, *The Finite Element Method*, §9.1; "
        "Bathe, *Finite Element Procedures*, §9.4; Chung & Hulbert 1993), measured values from "
        "a simulated SDOF free vibration with the real integrators "
        f"(xi = {integrator_study.xi:g}).",
        "",
        "| scheme | rho_inf | critical dt/T |",
        "|---|---|---|",
    ]
    for c in integrator_study.curves:
        lines.append(
            f"| {c.label} | {_fmt(c.rho_infinity) or '-'} | {_fmt(c.critical_dt_over_T)} |"
        )
    lines += [
        "",
        "| scheme | dt/T | rho (closed) | period elong. closed | measured | xi_bar closed "
        "| measured | max diff |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in integrator_study.measured:
        if p.refused:
            lines.append(
                f"| {p.label} | {p.dt_over_T:g} | {p.spectral_radius:.6g} | refused: "
                f"{p.refused} | | | | |"
            )
            continue
        lines.append(
            f"| {p.label} | {p.dt_over_T:g} | {p.spectral_radius:.8f} | "
            f"{p.closed_period_elongation:.8g} | {p.measured_period_elongation:.8g} | "
            f"{p.closed_damping:.8g} | {p.measured_damping:.8g} | {p.max_difference:.2e} |"
        )
    lines.append("")
    lines.append(
        f"Largest measured - closed-form difference: "
        f"{integrator_study.max_measured_difference:.3e}."
    )
    if scene_study is not None:
        s = scene_study
        lines += [
            "",
            f"### Scene: {s.title}",
            "",
            f"- file: `{s.file}`; {s.dofs} free DOFs, {s.massless_dofs} massless",
            f"- integrator: {s.integrator}, dt = {s.dt:g} s",
            f"- omega_max = {s.omega_max:.6g} rad/s, **omega_max dt = {s.omega_max_dt:.4g}**",
            f"- critical omega dt = {_fmt(s.critical_omega_dt)}, critical dt = "
            f"{_fmt(s.critical_dt)} s",
            f"- stable at dt: **{'yes' if s.stable else 'no'}**"
            + (f" — {s.refusal}" if s.refusal else ""),
            f"- modes: {s.count} ({'all finite modes' if s.all_modes else 'lowest'}), "
            f"solver {s.solver}",
            "",
            "| mode | f [Hz] | dt/T | period error | numerical damping |",
            "|---|---|---|---|---|",
        ]
        for i in range(min(s.count, 10)):
            lines.append(
                f"| {i + 1} | {s.frequencies_hz[i]:.6g} | {s.dt_over_T[i]:.4g} | "
                f"{_fmt(s.period_error[i])} | {_fmt(s.numerical_damping[i])} |"
            )
        if s.count > 10:
            lines.append(f"| ... | ({s.count - 10} more modes in scene_modes.csv) | | | |")
    return "\n".join(lines) + "\n"


def write_stability(
    integrator_study: IntegratorStudy,
    scene_study: SceneStudy | None,
    out_dir: str | Path,
) -> dict[str, Path]:
    """Write the figures, tables and markdown section of the stability study.

    Parameters
    ----------
    integrator_study
        From :func:`~modalink.analyses.stability.integrator_study`.
    scene_study
        From :func:`~modalink.analyses.stability.scene_study`, or ``None`` (then the
        scene files are not written).
    out_dir
        Output folder (created if missing).

    Returns
    -------
    dict
        Kind -> path of every file written.
    """
    out = Path(out_dir)
    files: dict[str, Path] = {}
    for key, field, ylabel, symlog in (
        ("spectral_radius_png", "spectral_radius", "spectral radius", False),
        ("period_elongation_png", "period_elongation", "period elongation", True),
        ("damping_png", "algorithmic_damping", "algorithmic damping ratio", False),
    ):
        name = f"integrators_{field if field != 'algorithmic_damping' else 'damping'}.png"
        files[key] = write_bytes(
            out / name, _integrator_figure(integrator_study, field, ylabel, symlog)
        )
    files["closed_form_csv"] = write_text(
        out / "integrators_closed_form.csv", _closed_csv(integrator_study)
    )
    files["measured_csv"] = write_text(
        out / "integrators_measured.csv", _measured_csv(integrator_study)
    )
    doc: dict[str, Any] = {"integrators": integrator_study.to_json()}
    if scene_study is not None:
        files["scene_png"] = write_bytes(out / "scene_modes.png", _scene_figure(scene_study))
        files["scene_csv"] = write_text(out / "scene_modes.csv", _scene_csv(scene_study))
        doc["scene"] = scene_study.to_json()
    files["json"] = write_json(out / "stability.json", doc)
    files["markdown"] = write_text(
        out / "stability.md", stability_markdown(integrator_study, scene_study)
    )
    return files
