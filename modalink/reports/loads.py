"""Output files of the loads of a transient (``forces = true``): drive torque and joint forces.

``loads_<path>.csv`` and ``.npz`` hold the drive torque (the kineto-elastodynamic total and the
rigid-body part from the power balance) and each joint's force and moment per step;
``loads_<path>.md`` and ``.json`` the table of the peak joint forces (joint, |F|, crank angle);
``torque_<path>.png`` and ``joint_forces_<path>.png`` plot them against the crank angle.
The element stresses: ``stresses_<path>.md`` the peak extreme-fibre stress per element (where:
piece, end, fibre; when: step, crank angle), ``stresses_<path>.csv`` and ``.npz`` every step's
largest |σ| per element, ``stress_<path>.png`` the most loaded elements against crank angle.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalink.analyses.transient import SimulationResult
from modalink.reports.files import atomic_path, write_bytes, write_json, write_text
from modalink.scene.types import Drive
from modalink.vocabulary import FloatArray

__all__ = ["crank_angles_deg", "loads_text", "most_loaded", "peak_joint_forces", "write_loads"]

#: elements drawn in ``stress_<path>.png`` and listed in the report
_MOST_LOADED = 5


def most_loaded(result: SimulationResult, count: int = _MOST_LOADED) -> list[tuple[int, float]]:
    """The scene elements of the largest peak ``|σ|`` (Pa), largest first (at most ``count``)."""
    peaks = result.peak_stress_pa or {}
    return sorted(peaks.items(), key=lambda kv: -kv[1])[:count]


def _stress_series(result: SimulationResult) -> dict[int, FloatArray]:
    assert result.stress_history is not None
    return result.stress_history.per_scene_element()


def _stress_csv(result: SimulationResult, angles_deg: FloatArray) -> str:
    series = _stress_series(result)
    ids = sorted(series)
    buf = io.StringIO()
    buf.write(f"# peak |sigma| per element and step (Pa); {result.assumptions}\n")
    buf.write(",".join(["time", "theta_deg", *(f"element_{e}" for e in ids)]) + "\n")
    for k, t in enumerate(result.time):
        vals = [f"{series[e][k]:.9e}" for e in ids]
        buf.write(",".join([f"{t:.9e}", f"{angles_deg[k]:.6f}", *vals]) + "\n")
    return buf.getvalue()


def _stress_npz(result: SimulationResult, angles_deg: FloatArray) -> bytes:
    assert result.stress_history is not None
    h = result.stress_history
    buf = io.BytesIO()
    np.savez_compressed(
        buf, time=result.time, theta_deg=angles_deg, sigma=h.sigma, element=h.parent
    )
    return buf.getvalue()


def crank_angles_deg(result: SimulationResult, drive: Drive) -> FloatArray:
    """The crank angle θ(t) of every step, in degrees in [0, 360)."""
    t = result.time
    theta = drive.theta0 + drive.omega * t + 0.5 * drive.epsilon * t * t  # Drive.theta, vectorised
    return np.asarray(np.degrees(theta) % 360.0)


def peak_joint_forces(result: SimulationResult, angles_deg: FloatArray) -> list[dict[str, Any]]:
    """Per joint the largest ``|F|`` over the run, its step's crank angle and force vector.

    The drive torque's peak ``|T|`` follows as a row ``"drive torque"`` (N m) when recorded.
    """
    rows: list[dict[str, Any]] = []
    for name, force in (result.joint_forces or {}).items():
        size = np.linalg.norm(force, axis=1)
        k = int(np.nanargmax(size))
        rows.append(
            {
                "joint": name,
                "peak_N": float(size[k]),
                "angle_deg": float(angles_deg[k]),
                "time_s": float(result.time[k]),
                "force_N": [float(x) for x in force[k]],
            }
        )
    if result.drive_torque is not None:
        k = int(np.nanargmax(np.abs(result.drive_torque)))
        rows.append(
            {
                "joint": "drive torque",
                "peak_Nm": float(result.drive_torque[k]),
                "angle_deg": float(angles_deg[k]),
                "time_s": float(result.time[k]),
            }
        )
    return rows


def loads_text(result: SimulationResult, drive: Drive) -> str:
    """A short summary: the peak force per joint and the peak drive torque (empty without)."""
    if result.joint_forces is None:
        return ""
    angles_deg = crank_angles_deg(result, drive)
    lines = [f"  {'joint':>12}  {'peak |F| (N)':>13}  {'at θ (deg)':>10}"]
    for row in peak_joint_forces(result, angles_deg):
        if "peak_N" in row:
            lines.append(f"  {row['joint']:>12}  {row['peak_N']:>13.5g}  {row['angle_deg']:>10.2f}")
        else:
            lines.append(
                f"  {'drive torque':>12}  {row['peak_Nm']:>11.5g} N m  {row['angle_deg']:>8.2f}"
            )
    return "\n".join(lines)


def _csv(result: SimulationResult, angles_deg: FloatArray) -> str:
    buf = io.StringIO()
    buf.write(
        f"# {result.path} path; joint forces on each joint's second body from its first (N) and "
        "moments (N m), global axes; drive torque about the drive axis (N m)\n"
    )
    cols: list[FloatArray] = [result.time, angles_deg]
    names = ["t", "theta_deg"]
    if result.drive_torque is not None:
        cols.append(result.drive_torque)
        names.append("drive_torque")
    if result.rigid_drive_torque is not None:
        cols.append(result.rigid_drive_torque)
        names.append("rigid_drive_torque")
    for name, force in (result.joint_forces or {}).items():
        cols += [force[:, 0], force[:, 1], force[:, 2]]
        names += [f"{name}.Fx", f"{name}.Fy", f"{name}.Fz"]
        moment = (result.joint_moments or {}).get(name)
        if moment is not None:
            cols += [moment[:, 0], moment[:, 1], moment[:, 2]]
            names += [f"{name}.Mx", f"{name}.My", f"{name}.Mz"]
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, np.column_stack(cols), delimiter=",", fmt="%.10g")
    return buf.getvalue()


def _npz(result: SimulationResult, angles_deg: FloatArray) -> bytes:
    arrays: dict[str, FloatArray] = {"time": result.time, "theta_deg": angles_deg}
    if result.drive_torque is not None:
        arrays["drive_torque"] = result.drive_torque
    if result.rigid_drive_torque is not None:
        arrays["rigid_drive_torque"] = result.rigid_drive_torque
    for name, force in (result.joint_forces or {}).items():
        arrays[f"force_{name}"] = force
    for name, moment in (result.joint_moments or {}).items():
        arrays[f"moment_{name}"] = moment
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def _markdown(result: SimulationResult, rows: list[dict[str, Any]]) -> str:
    lines = [
        f"# Peak joint forces ({result.path} path)",
        "",
        "Force on each joint's second body from its first, global axes; the crank angle of the "
        "step where |F| is largest.",
        "",
        "| joint | peak \\|F\\| (N) | Fx, Fy, Fz (N) | crank angle (deg) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        if "peak_N" in r:
            vec = ", ".join(f"{x:.4g}" for x in r["force_N"])
            lines.append(f"| {r['joint']} | {r['peak_N']:.5g} | {vec} | {r['angle_deg']:.2f} |")
    torque = [r for r in rows if "peak_Nm" in r]
    if torque:
        lines += [
            "",
            f"Peak drive torque: {torque[0]['peak_Nm']:.5g} N m at a crank angle of "
            f"{torque[0]['angle_deg']:.2f} deg.",
        ]
    return "\n".join(lines) + "\n"


def _order(angles_deg: FloatArray) -> NDArray[np.int64]:
    """Steps of the last revolution (or the whole run if shorter), sorted by crank angle."""
    n = len(angles_deg)
    keep = np.arange(n)
    if n > 2:
        unwrapped = np.unwrap(np.radians(angles_deg))
        last = np.flatnonzero(np.abs(unwrapped - unwrapped[-1]) < 2.0 * math.pi - 1e-12)
        keep = last if last.size else keep
    return keep[np.argsort(angles_deg[keep], kind="stable")]


#: one curve of a crank-angle plot: values per step, line style, width, legend label
_Curve = tuple[FloatArray, str, float, str]


def _crank_plot(
    result: SimulationResult,
    angles_deg: FloatArray,
    path: Path,
    curves: list[_Curve],
    ylabel: str,
    title: str,
    ncol: int = 1,
) -> Path:
    """Curves against the crank angle over the last revolution, written atomically to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = _order(angles_deg)
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    try:
        for values, style, lw, label in curves:
            ax.plot(angles_deg[idx], values[idx], style, lw=lw, label=label)
        ax.set_xlabel("crank angle θ (deg), last revolution")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title} ({result.path} path)", fontsize=11)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=ncol)
        fig.tight_layout()
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return path


def _plot_torque(result: SimulationResult, angles_deg: FloatArray, path: Path) -> Path:
    torque = result.drive_torque
    assert torque is not None
    curves: list[_Curve] = [(torque, "-", 1.2, "total (KED)")]
    rigid = result.rigid_drive_torque
    if rigid is not None:
        curves += [
            (rigid, "--", 1.2, "rigid-body part (power balance)"),
            (torque - rigid, ":", 1.0, "elastic part"),
        ]
    title = "Drive torque over the crank cycle"
    return _crank_plot(result, angles_deg, path, curves, "drive torque (N m)", title)


def _plot_forces(result: SimulationResult, angles_deg: FloatArray, path: Path) -> Path:
    assert result.joint_forces is not None
    curves: list[_Curve] = [
        (np.linalg.norm(force, axis=1), "-", 1.1, name)
        for name, force in result.joint_forces.items()
    ]
    title = "Joint forces over the crank cycle"
    return _crank_plot(result, angles_deg, path, curves, "|joint force| (N)", title, ncol=4)


def _plot_stress(result: SimulationResult, angles_deg: FloatArray, path: Path) -> Path:
    series = _stress_series(result)
    curves: list[_Curve] = [
        (series[e] / 1e6, "-", 1.1, f"element {e}") for e, _ in most_loaded(result)
    ]
    ylabel = "largest extreme-fibre |σ| (MPa)"
    title = "The most loaded elements"
    return _crank_plot(result, angles_deg, path, curves, ylabel, title, ncol=5)


def write_loads(result: SimulationResult, out_dir: str | Path, drive: Drive) -> dict[str, Path]:
    """Write the loads files of ``result`` into ``out_dir`` (nothing without joint forces).

    Parameters
    ----------
    result
        A mechanism's transient run with ``forces = true``.
    out_dir
        The output folder.
    drive
        The scene's drive (the crank angle of each step).

    Returns
    -------
    dict
        ``loads_csv``, ``loads_npz``, ``loads_md``, ``loads_json``, ``joint_forces_png``,
        with a drive torque ``torque_png``, and with the element stresses ``stresses_md``,
        ``stresses_csv``, ``stresses_npz`` and ``stress_png``.
    """
    if result.joint_forces is None:
        return {}
    out = Path(out_dir)
    stem = f"loads_{result.path}"
    angles = crank_angles_deg(result, drive)
    rows = peak_joint_forces(result, angles)
    files = {
        "loads_csv": write_text(out / f"{stem}.csv", _csv(result, angles)),
        "loads_npz": write_bytes(out / f"{stem}.npz", _npz(result, angles)),
        "loads_md": write_text(out / f"{stem}.md", _markdown(result, rows)),
        "loads_json": write_json(out / f"{stem}.json", {"path": result.path, "peaks": rows}),
        "joint_forces_png": _plot_forces(result, angles, out / f"joint_forces_{result.path}.png"),
    }
    if result.drive_torque is not None:
        files["torque_png"] = _plot_torque(result, angles, out / f"torque_{result.path}.png")
    if result.stress_peaks is not None and result.stress_history is not None:
        st = f"stresses_{result.path}"
        files["stresses_md"] = write_text(out / f"{st}.md", result.stress_peaks.to_markdown())
        files["stresses_csv"] = write_text(out / f"{st}.csv", _stress_csv(result, angles))
        files["stresses_npz"] = write_bytes(out / f"{st}.npz", _stress_npz(result, angles))
        if most_loaded(result):
            files["stress_png"] = _plot_stress(result, angles, out / f"stress_{result.path}.png")
    return files
