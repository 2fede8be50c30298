"""The HTML report of ``modalink run``: one self-contained page, its figures beside it."""

from __future__ import annotations

import dataclasses
import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from modalink.analyses.run import RunResult
from modalink.analyses.sweep import SweepResult
from modalink.assembly.configuration import configure
from modalink.reports.files import staged_folder, write_text
from modalink.reports.loads import crank_angles_deg, most_loaded, peak_joint_forces, write_loads
from modalink.reports.sweep import write_sweep
from modalink.reports.transient import plot_histories, reduced_paragraph, write_simulation
from modalink.scene.types import Scene

__all__ = ["SECTIONS", "write_report"]

#: Section ids of the report, in order (those whose stage did not run are left out).
SECTIONS = ("model", "modes", "sweep", "transient", "loads", "compare", "stability")

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .92em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
img { max-width: 100%; border: 1px solid #ddd; margin: .5em 0; }
.note { background: #f7f7f2; border-left: 4px solid #b9b37a; padding: .5em .9em; }
code { background: #f3f3f3; padding: 0 .2em; }
blockquote { border-left: 4px solid #ccc; margin: 1em 0; padding: 0 1em; color: #444; }
"""


def _e(text: Any) -> str:
    return html.escape(str(text))


def _table(head: list[str], rows: list[list[Any]], left: int = 1) -> str:
    th = "".join(
        f'<th class="l">{_e(h)}</th>' if i < left else f"<th>{_e(h)}</th>"
        for i, h in enumerate(head)
    )
    body = "".join(
        "<tr>"
        + "".join(
            f'<td class="l">{_e(c)}</td>' if i < left else f"<td>{_e(c)}</td>"
            for i, c in enumerate(r)
        )
        + "</tr>"
        for r in rows
    )
    return f"<table><tr>{th}</tr>{body}</table>"


def _img(name: str, alt: str) -> str:
    return f'<img src="{_e(name)}" alt="{_e(alt)}">'


def _model(scene: Scene, result: RunResult) -> str:
    s = result.summary
    rows = [
        ["nodes (mesh / scene)", f"{s.nodes} / {s.scene_nodes}"],
        ["elements (mesh / scene)", f"{s.elements} / {s.scene_elements}"],
        ["free DOFs (massless)", f"{s.dofs} ({s.massless_dofs})"],
        ["total mass", f"{s.mass_kg:.6g} kg"],
        ["beam theory, mass, gravity", s.assumptions],
        ["damping", s.damping],
        ["mechanism", "yes" if s.mechanism else "no (fixed structure)"],
        ["analyses run", ", ".join(result.seconds)],
    ]
    mech = ""
    if scene.mechanism is not None:
        d = scene.mechanism.drive
        mech = (
            f"<p>Mechanism: {len(scene.mechanism.bodies)} bodies, "
            f"{len(scene.mechanism.joints)} joints; drive at joint <code>{_e(d.joint)}</code>, "
            f"ω = {d.omega:g} rad/s, ε = {d.epsilon:g} rad/s², θ0 = {math.degrees(d.theta0):g}°"
            f"{', locked (the crank is a cantilever in the elastic model)' if d.locked else ''}."
            " At every crank position the rigid-body kinematics is solved first; the elastic "
            "displacements are relative to the rigid motion and loaded by gravity and the "
            "rigid-body inertia forces R = M (g − a<sub>rigid</sub>).</p>"
        )
    cons = "".join(f"<li>{_e(c)}</li>" for c in s.constraints)
    return (
        '<h2 id="model">Model and assumptions</h2>'
        + _table(["quantity", "value"], rows, left=2)
        + mech
        + f"<details><summary>{len(s.constraints)} constraints at θ0</summary><ul>{cons}</ul>"
        "</details>"
        + f'<p class="note">Model assumptions of this scene: {_e(s.assumptions)}; damping: '
        f"{_e(s.damping)}.{_e(_integration(scene))}</p>"
    )


def _integration(scene: Scene) -> str:
    """The time integration the scene configures, in words (``""`` when it asks for none)."""
    req = scene.analysis.transient
    if req is None:
        return ""
    if req.integrator == "newmark":
        method = f"Newmark, γ = {req.gamma:g}, β = {req.beta:g}"
        if req.gamma == 0.5 and req.beta == 0.25:
            method += " (average acceleration)"
    elif req.integrator == "hht":
        method = f"HHT-α, α = {req.alpha:g}"
    elif req.integrator == "generalized-alpha":
        method = f"generalized-α, ρ∞ = {req.rho_inf:g}"
    else:
        method = "central difference (explicit)"
    paths = ", ".join(req.paths)
    text = f" Time integration: {method}, Δt = {req.dt:g} s; paths: {paths}"
    if "modal" in req.paths:
        m = req.modal
        text += (
            f" (modal: {m.count} modes, static correction {'on' if m.static_correction else 'off'}"
            f", {m.integration} integration)"
        )
    return text + "."


def _about(scene: Scene) -> str:
    """The scene's own ``description`` and ``source``, quoted (empty when it has neither)."""
    parts = []
    if scene.description.strip():
        paras = [p.strip() for p in scene.description.strip().split("\n\n") if p.strip()]
        parts.append(
            '<blockquote class="description">'
            + "".join(f"<p>{_e(' '.join(p.split()))}</p>" for p in paras)
            + "</blockquote>"
        )
    if scene.source.strip():
        parts.append(f"<p>Source: {_e(scene.source.strip())}</p>")
    return "".join(parts)


def _modes(result: RunResult, files: dict[str, Path]) -> str:
    m = result.modes
    if m is None:
        return ""
    extra = ""
    if "mode_gif" in files:
        extra += _img(files["mode_gif"].name, "mode 1, animated")
    if "modes_vtu" in files:
        extra += (
            f"<p>Mode shapes for ParaView: <code>{_e(files['modes_vtu'].name)}</code> (point "
            "data <code>mode_k_displacement</code>; use <em>Warp By Vector</em>).</p>"
        )
    c = m.modes.certificate
    rows = [
        [k + 1, f"{f:.6f}", f"{r:.2e}"]
        for k, (f, r) in enumerate(zip(m.modes.frequencies_hz, c.relative_residuals, strict=True))
    ]
    where = "" if m.theta is None else f" at θ = {math.degrees(m.theta):g}°"
    return (
        f'<h2 id="modes">Natural frequencies{_e(where)}</h2>'
        + _table(["mode", "frequency (Hz)", "relative residual"], rows)
        + f"<p>Certificate ({_e(m.modes.solver)}): max relative residual "
        f"{c.max_relative_residual:.2e}, M-orthogonality {c.max_orthogonality_error:.2e}, "
        f"Sturm count {c.sturm_count} ({'ok' if c.sturm_ok else 'MISMATCH'}), "
        f"rounding gap {c.max_rounding_gap:.1e} (the digits double precision leaves; "
        f"threshold {c.rounding_threshold:g}), {c.iterations} iterations.</p>" + extra
    )


def _sweep(result: RunResult, files: dict[str, Path]) -> str:
    s = result.sweep
    if s is None:
        return ""
    rows = [
        [e["mode"], f"{e['min_hz']:.4f}", f"{e['min_angle_deg']:g}", f"{e['max_hz']:.4f}",
         f"{e['max_angle_deg']:g}"]
        for e in s.extremes()
    ]  # fmt: skip
    events = "".join(
        f"<li>{_e(ev.kind)} of modes {ev.modes[0]} and {ev.modes[1]} near θ = "
        f"{ev.angle_deg:.4g}° ({ev.frequency_hz:.4g} Hz)</li>"
        for ev in s.events
    )
    return (
        '<h2 id="sweep">Frequencies per crank position</h2>'
        + _img(files["sweep_png"].name, "frequency against crank angle")
        + _table(["mode", "min (Hz)", "at θ (°)", "max (Hz)", "at θ (°)"], rows)
        + (f"<p>Crossings and veerings:</p><ul>{events}</ul>" if events else "")
        + f"<p>{len(s.angles_deg)} positions; curves tracked by mass-weighted MAC "
        f"(smallest {s.track_mac.min():.3f}); {int(s.iterations.sum())} subspace iterations "
        f"({'warm-started' if s.warm_start else 'cold'}); max residual "
        f"{s.max_residual.max():.2e}; Sturm checks "
        f"{'all passed' if s.sturm_ok.all() else 'FAILED'}. Data: "
        f"<code>{_e(files['sweep_csv'].name)}</code>, <code>{_e(files['sweep_json'].name)}"
        "</code>.</p>" + _resonances(s, files)
    )


def _resonances(s: SweepResult, files: dict[str, Path], shown: int = 10) -> str:
    """The sweep's resonance risks: the ``shown`` closest to a crank-order line."""
    r = s.resonance
    if r is None:
        return ""
    if r.crank_hz == 0.0:
        return f"<h3>Resonance risks</h3><p>None computed: {_e(r.note)}.</p>"
    rows = [
        [x.mode, f"{x.order}×", x.kind, f"{x.angle_deg:.4g}", f"{x.frequency_hz:.4f}",
         f"{100 * x.margin:.2f} %"]
        for x in r.resonances[:shown]
    ]  # fmt: skip
    more = len(r.resonances) - len(rows)
    where = f"<code>{_e(files['sweep_resonances'].name)}</code>" if more > 0 else ""
    return (
        "<h3>Resonance risks</h3>"
        f"<p>Crank frequency f₀ = {r.crank_hz:.4f} Hz; the dashed lines of the plot are its "
        f"orders k·f₀ (k = 1..{r.max_order}). Curves crossing a line (margin 0) or within "
        f"{100 * r.margin:g} % of one{_e('; ' + r.note) if r.note else ''}:</p>"
        + (
            _table(["mode", "order", "kind", "at θ (°)", "frequency (Hz)", "margin"], rows)
            if rows
            else "<p>none.</p>"
        )
        + (f"<p>{more} more in {where}.</p>" if more > 0 else "")
        + (
            _img(files["sweep_campbell"].name, "Campbell diagram: frequency bands against speed")
            if "sweep_campbell" in files
            else ""
        )
    )


def _transient(result: RunResult, files: dict[str, Path]) -> str:
    if not result.transients:
        return ""
    parts = ['<h2 id="transient">Elastic vibration</h2>']
    first = result.transients[0]
    parts.append(
        _img(files[f"simulate_{first.path}_png"].name, "time histories")
        + f"<p>{_e(first.path)} path: {len(first.time) - 1} steps of Δt = {first.dt:g} s; "
        f"damping: {_e(first.damping)}; initial state: {_e(first.initial)}.</p>"
    )
    by_path = {r.path: r for r in result.transients}
    if "direct" in by_path and "modal" in by_path:
        d, m = by_path["direct"], by_path["modal"]
        errs = [
            float(np.abs(m.series[k] - d.series[k]).max() / max(np.abs(d.series[k]).max(), 1e-300))
            for k in d.series
        ]
        parts.append(
            _img(files["overlay_png"].name, "modal against direct path")
            + f"<p>Modal path ({m.modes} modes, static correction "
            f"{'on' if m.static_correction else 'off'}) against the direct path: max difference "
            f"{max(errs):.3e} of the peak. Both solve the same equations; with every mode they "
            "agree to round-off (a test checks it; <code>modalink compare</code> runs it).</p>"
        )
    if "reduced" in by_path:
        parts.append(reduced_paragraph(by_path["reduced"], by_path.get("direct")))
    rows = [
        [r.path, k, f"{v.min():.4e}", f"{v.max():.4e}"]
        for r in result.transients
        for k, v in r.series.items()
    ]
    parts.append(_table(["path", "output", "min", "max"], rows, left=2))
    return "".join(parts)


def _loads(scene: Scene, result: RunResult, files: dict[str, Path]) -> str:
    """The drive torque and joint forces of the first transient with ``forces = true``."""
    runs = [r for r in result.transients if r.joint_forces is not None]
    if not runs or scene.mechanism is None:
        return ""
    r = runs[0]
    angles = crank_angles_deg(r, scene.mechanism.drive)
    rows = [
        [p["joint"], f"{p['peak_N']:.5g}", f"{p['angle_deg']:.2f}"]
        for p in peak_joint_forces(r, angles)
        if "peak_N" in p
    ]
    parts = ['<h2 id="loads">Joint forces and drive torque</h2>']
    torque = files.get(f"torque_png_{r.path}")
    if torque is not None and r.drive_torque is not None:
        parts.append(_img(torque.name, "drive torque against crank angle"))
        if r.rigid_drive_torque is not None:
            peak = float(np.nanmax(np.abs(r.rigid_drive_torque)))
            gap = float(np.nanmax(np.abs(r.drive_torque - r.rigid_drive_torque)))
            parts.append(
                f"<p>The drive torque ({_e(r.path)} path) against the rigid-body torque from the "
                f"power balance: their largest difference, the elastic part, is "
                f"{gap / max(peak, 1e-300):.3g} of the rigid peak {peak:.4g} N m.</p>"
            )
    parts.append(_img(files[f"joint_forces_png_{r.path}"].name, "joint forces"))
    parts.append(_table(["joint", "peak |F| (N)", "at θ (°)"], rows))
    stress = files.get(f"stress_png_{r.path}")
    if stress is not None:
        top = most_loaded(r)
        parts.append("<h3>Stresses</h3>" + _img(stress.name, "most loaded elements"))
        parts.append(
            _table(
                ["element", "peak extreme-fibre |σ| (MPa)"],
                [[str(e), f"{v / 1e6:.4g}"] for e, v in top],
            )
            + f"<p>Where and when each element peaks: "
            f"<code>{_e(files[f'stresses_md_{r.path}'].name)}</code>.</p>"
        )
    parts.append(
        f"<p>Data: <code>{_e(files[f'loads_csv_{r.path}'].name)}</code>, "
        f"<code>{_e(files[f'loads_md_{r.path}'].name)}</code>.</p>"
    )
    return "".join(parts)


def _compare(result: RunResult, files: dict[str, Path]) -> str:
    c = result.comparison
    if c is None:
        return ""
    md = files.get("compare_md")
    rows = []
    est = c.reference.error_estimate
    for level in (1e-2, 1e-3, 1e-4):
        best = c.cheapest(level)
        if not c.reference.certified(level):
            what = f"not certified (the reference is good to {est:.1e})"
        else:
            what = best.label if best else "no run of the grid"
        rows.append([f"{level:g}", what, f"{best.seconds:.3f}" if best else ""])
    return (
        '<h2 id="compare">The paths against each other: error against run time</h2>'
        + _img(files["compare_png"].name, "Pareto plot of error against run time")
        + "<p>Reference: direct Newmark, "
        + (
            f"the Richardson extrapolation of the runs at Δt = {c.reference.dt:g} s and "
            f"{c.reference.check_dt:g} s"
            if c.reference.estimate_method == "richardson"
            else f"the run at Δt = {c.reference.check_dt:g} s"
        )
        + f"; its own estimated error is {est:.2e} of the peak, so levels at or below it are "
        "not certified.</p>"
        + _table(["error level (of the peak)", "cheapest method", "seconds"], rows, left=2)
        + (
            f"<p>Full table: <code>{_e(md.name)}</code>, "
            f"<code>{_e(files['compare_csv'].name)}</code>.</p>"
            if md
            else ""
        )  # fmt: skip
    )


def _stability(result: RunResult, files: dict[str, Path]) -> str:
    if result.stability is None:
        return ""
    imgs = "".join(
        _img(p.name, key) for key, p in files.items() if key.startswith("stability_") and
        p.suffix == ".png"
    )  # fmt: skip
    _, scene_study = result.stability
    text = scene_study.to_text() if hasattr(scene_study, "to_text") else ""
    return (
        '<h2 id="stability">Stability and accuracy of the time integration</h2>'
        + imgs
        + (f"<pre>{_e(text)}</pre>" if text else "")
    )


def write_report(result: RunResult, out_dir: str | Path) -> RunResult:
    """Write every figure and table of ``result`` and ``report.html`` into ``out_dir``.

    The folder is a unit: everything is written into a staging folder beside ``out_dir``,
    which then replaces ``out_dir`` as a whole (:func:`~modalink.reports.files.staged_folder`);
    an interrupted or failed write leaves the previous folder as it was.

    Parameters
    ----------
    result
        From :func:`modalink.analyses.run.run_analyses`.
    out_dir
        Output folder (created if missing).

    Returns
    -------
    RunResult
        ``result`` with ``files``: the written files by name (``report`` is the HTML page).
    """
    target = Path(out_dir)
    with staged_folder(target) as staging:
        written = _write_files(result.scene, result, staging)
    files = {k: target / p.relative_to(staging) for k, p in written.items()}
    return dataclasses.replace(result, files=files)


def _write_files(scene: Scene, result: RunResult, out_dir: Path) -> dict[str, Path]:
    files: dict[str, Path] = {}
    if result.modes is not None:
        from modalink.exceptions import BackendMissingError
        from modalink.reports.export import write_mode_gif, write_modes_vtk

        mesh = configure(scene, result.modes.theta).mesh
        files["mode_gif"] = write_mode_gif(result.modes, mesh, 1, out_dir / "mode1.gif")
        try:
            files["modes_vtu"] = write_modes_vtk(result.modes, mesh, out_dir / "modes.vtu")
        except BackendMissingError:
            pass  # meshio (the export extra) not installed: no VTK file
    if result.sweep is not None:
        for k, p in write_sweep(result.sweep, out_dir, title=scene.title).items():
            files[f"sweep_{k}"] = p
    omega = scene.mechanism.drive.omega if scene.mechanism is not None else None
    for r in result.transients:
        for k, p in write_simulation(r, out_dir, title=scene.title, omega=omega).items():
            files[f"simulate_{r.path}_{k}"] = p
        if scene.mechanism is not None:  # forces = true: drive torque and joint forces
            for k, p in write_loads(r, out_dir, scene.mechanism.drive).items():
                files[f"{k}_{r.path}"] = p
    if {"direct", "modal"} <= {r.path for r in result.transients}:
        pair = [r for r in result.transients if r.path in ("direct", "modal")]
        files["overlay_png"] = plot_histories(
            pair, out_dir / "overlay.png",
            title="Modal (dashed) against direct (solid) path", omega=omega,
        )  # fmt: skip
    if result.comparison is not None:
        from modalink.reports.compare import write_compare

        for k, p in write_compare(result.comparison, out_dir, title=scene.title).items():
            files[f"compare_{k}"] = p
    if result.stability is not None:
        from modalink.reports.stability import write_stability

        integrators, at_scene = result.stability
        for k, p in write_stability(integrators, at_scene, out_dir).items():
            files[f"stability_{k}"] = Path(p)
    body = "".join(
        [
            f"<h1>{_e(scene.title or scene.file)}</h1>",
            f"<p>Scene <code>{_e(scene.file)}</code>, analysed by modalink.</p>",
            _about(scene),
            _model(scene, result),
            _modes(result, files),
            _sweep(result, files),
            _transient(result, files),
            _loads(scene, result, files),
            _compare(result, files),
            _stability(result, files),
        ]
    )
    page = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(scene.title or 'modalink report')}</title><style>{_CSS}</style></head>"
        f"<body>{body}</body></html>\n"
    )
    files["report"] = write_text(out_dir / "report.html", page)
    return files
