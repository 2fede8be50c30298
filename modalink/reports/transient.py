"""Output files of a transient: CSV, NPZ, JSON and a PNG plot of the time histories.

For the paper scene the plot is the reproduction of the paper's Fig. 2: the elastic linear
(ux, uz) and angular (ry) vibrations of nodes 15 and 16 relative to the rigid mechanism.
"""

from __future__ import annotations

import html
import io
from pathlib import Path

import numpy as np

from modalink.analyses.transient import SimulationResult
from modalink.reports.files import atomic_path, write_bytes, write_json, write_text

__all__ = ["plot_histories", "reduced_paragraph", "write_simulation"]


def _csv(result: SimulationResult) -> str:
    buf = io.StringIO()
    buf.write(f"# {result.path} path; {result.assumptions}; damping: {result.damping}\n")
    names = list(result.series)
    buf.write("t," + ",".join(names) + "\n")
    data = np.column_stack([result.time, *(result.series[k] for k in names)])
    np.savetxt(buf, data, delimiter=",", fmt="%.10g")
    return buf.getvalue()


def _npz(result: SimulationResult) -> bytes:
    buf = io.BytesIO()
    arrays = {"time": result.time, **{k.replace(".", "_"): v for k, v in result.series.items()}}
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def plot_histories(
    results: list[SimulationResult],
    path: str | Path,
    title: str = "",
    omega: float | None = None,
) -> Path:
    """Linear (mm) and angular (mrad) elastic displacements against time, one panel each.

    Several results (e.g. the direct and the modal path) are overlaid. With ``omega`` (the
    crank speed) the time axis also shows crank revolutions.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 7), dpi=110, sharex=True)
    try:
        styles = ["-", "--", ":", "-."]
        for r_i, res in enumerate(results):
            for key, values in res.series.items():
                dof = key.split(".")[1]
                ax = axes[0] if dof.startswith("u") else axes[1]
                ax.plot(res.time, 1e3 * values, styles[r_i % 4], lw=1.1,
                        label=f"node {key.split('.')[0]} {dof} ({res.path})")  # fmt: skip
        axes[0].set_ylabel("elastic displacement (mm)")
        axes[1].set_ylabel("elastic rotation (mrad)")
        axes[1].set_xlabel("time (s)")
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, ncol=3, loc="upper right")
        if omega is not None and omega != 0.0:
            top = axes[0].secondary_xaxis(
                "top",
                functions=(lambda t: t * abs(omega) / (2 * np.pi),
                           lambda n: n * 2 * np.pi / abs(omega)),
            )  # fmt: skip
            top.set_xlabel("crank revolutions")
        res0 = results[0]
        axes[0].set_title(
            title or "Elastic vibration relative to the rigid-body motion", fontsize=11
        )
        note = (
            f"{res0.assumptions}; damping: {res0.damping}; start: {res0.initial}; "
            f"Newmark {res0.parameters}, dt = {res0.dt:g} s"
        )
        fig.text(0.01, 0.005, note, fontsize=6.5, alpha=0.85, wrap=True)
        # fixed margins: tight_layout measured every tick label and took 0.4 s of a 0.66 s plot
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.1, top=0.9, hspace=0.08)
        target = Path(path)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return target


def write_simulation(
    result: SimulationResult, out_dir: str | Path, title: str = "", omega: float | None = None
) -> dict[str, Path]:
    """Write ``simulate_<path>.csv``, ``.npz``, ``.json`` and ``.png`` into ``out_dir``."""
    out = Path(out_dir)
    stem = f"simulate_{result.path}"
    return {
        "csv": write_text(out / f"{stem}.csv", _csv(result)),
        "npz": write_bytes(out / f"{stem}.npz", _npz(result)),
        "json": write_json(out / f"{stem}.json", result.to_json()),
        "png": plot_histories([result], out / f"{stem}.png", title, omega),
    }


def reduced_paragraph(reduced: SimulationResult, direct: SimulationResult | None) -> str:
    """The report's paragraph on the reduced path: basis, costs, indicator, true error.

    The true reduction error (against the direct path of the same run, same Δt) is shown
    beside the indicator when the direct path ran too.
    """
    basis = reduced.basis or {}
    text = (
        f"<p>Reduced path: {html.escape(str(basis.get('method', '')))} basis of size "
        f"{basis.get('size')}, offline {float(basis.get('offline_seconds', 0.0)):.2f} s, "
        f"online {reduced.online_seconds or 0.0:.2f} s; error indicator "
        f"{reduced.error_indicator if reduced.error_indicator is not None else float('nan'):.3g}"
        " (the full equations' residual at the reduced solution as a displacement, relative to "
        "the peak)"
    )
    if direct is not None and direct.dt == reduced.dt:
        errs = [
            float(np.abs(reduced.series[k] - v).max() / max(float(np.abs(v).max()), 1e-300))
            for k, v in direct.series.items()
            if k in reduced.series
        ]
        if errs:
            text += f"; true reduction error against the direct path {max(errs):.3g}"
    text += ".</p>"
    for w in reduced.warnings:
        text += f"<p><strong>Warning:</strong> {html.escape(w)}</p>"
    return text
