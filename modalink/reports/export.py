"""Export for the tools users already have: VTK files for ParaView, an animated mode shape.

* :func:`write_modes_vtk` — the mesh as VTK line cells with one point-data field per mode
  (``mode_k_displacement``, 3 components, and ``mode_k_rotation``); ParaView's *Warp By Vector*
  shows it (the frequencies are in the ``modes`` JSON).
* :func:`write_history_vtk` — a time history (the node displacements of every step) as a
  series of VTK files (``name_0000.vtu``, …) with a ParaView ``.pvd`` collection.
* :func:`write_mode_gif` — one mode shape, scaled and animated as a GIF (matplotlib draws the
  frames, Pillow writes the GIF).

VTK writing uses ``meshio`` (the ``export`` extra); a missing package raises
:class:`~modalink.exceptions.BackendMissingError` naming it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalink.analyses.modes import ModalAnalysis
from modalink.assembly.mesh import Mesh
from modalink.exceptions import BackendMissingError, InputError
from modalink.reports.files import atomic_path, write_text

__all__ = ["write_history_vtk", "write_mode_gif", "write_modes_vtk"]


def _meshio() -> Any:
    try:
        import meshio
    except ImportError as exc:
        raise BackendMissingError(
            "VTK export needs meshio: pip install modalink[export] (or pip install meshio)"
        ) from exc
    return meshio


def _write_vtu(path: Path, mesh: Mesh, point_data: dict[str, NDArray[np.float64]]) -> Path:
    meshio = _meshio()
    m = meshio.Mesh(
        points=np.asarray(mesh.coords, dtype=float),
        cells=[("line", np.asarray(mesh.conn, dtype=np.int64))],
        point_data=point_data,
    )
    with atomic_path(path) as tmp:
        meshio.write(tmp, m, file_format="vtu")
    return path


def write_modes_vtk(analysis: ModalAnalysis, mesh: Mesh, path: str | Path) -> Path:
    """Write the mesh with every mode shape as point data (VTK unstructured grid, ``.vtu``).

    Parameters
    ----------
    analysis
        The modes (:func:`modalink.analyses.modes.modal_analysis`).
    mesh
        The mesh of the same configuration (``scene.at(theta).mesh``).
    path
        Output file (``.vtu``).
    """
    shapes = np.asarray(analysis.node_shapes)
    if shapes.shape[1] != mesh.n_nodes:
        raise InputError(
            f"the modes have {shapes.shape[1]} nodes but the mesh {mesh.n_nodes}: use the mesh "
            "of the configuration the modes were computed at"
        )
    data: dict[str, NDArray[np.float64]] = {}
    for k in range(shapes.shape[0]):
        data[f"mode_{k + 1}_displacement"] = shapes[k, :, :3]
        data[f"mode_{k + 1}_rotation"] = shapes[k, :, 3:]
    return _write_vtu(Path(path), mesh, data)


def write_history_vtk(
    mesh: Mesh, times: NDArray[np.float64], displacements: NDArray[np.float64], folder: str | Path,
    name: str = "history",
) -> Path:  # fmt: skip
    """Write node displacements over time as ``name_NNNN.vtu`` files and a ``name.pvd`` index.

    Parameters
    ----------
    mesh
        The mesh (one configuration; for a mechanism the elastic displacements are drawn on it).
    times
        ``(n_t,)`` times.
    displacements
        ``(n_t, N, 6)`` node displacements (translations, rotations) in global axes.
    folder
        Output folder.
    name
        File stem.
    """
    d = np.asarray(displacements, dtype=float)
    if d.shape != (len(times), mesh.n_nodes, 6):
        raise InputError(
            f"displacements must have shape ({len(times)}, {mesh.n_nodes}, 6), got {d.shape}"
        )
    out = Path(folder)
    entries = []
    for k, t in enumerate(times):
        file = f"{name}_{k:04d}.vtu"
        _write_vtu(out / file, mesh, {"displacement": d[k, :, :3], "rotation": d[k, :, 3:]})
        entries.append(f'    <DataSet timestep="{float(t)!r}" file="{file}"/>')
    pvd = (
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        + "\n".join(entries)
        + "\n  </Collection>\n</VTKFile>\n"
    )
    return write_text(out / f"{name}.pvd", pvd)


def write_mode_gif(
    analysis: ModalAnalysis,
    mesh: Mesh,
    mode: int,
    path: str | Path,
    frames: int = 24,
    scale: float | None = None,
) -> Path:
    """Animate mode ``mode`` (1-based) as a GIF: the undeformed mesh and the mode at cos(2πk/n).

    ``scale`` (default: 10 % of the model size over the largest translation) multiplies the
    M-normalised shape.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    count = analysis.node_shapes.shape[0]
    if not 1 <= mode <= count:
        raise InputError(f"mode must be between 1 and {count}, got {mode!r}")
    if frames < 2:
        raise InputError(f"frames must be >= 2, got {frames!r}")
    x = np.asarray(mesh.coords)
    u = np.asarray(analysis.node_shapes[mode - 1, :, :3])
    size = float(np.ptp(x, axis=0).max())
    peak = float(np.abs(u).max())
    s = scale if scale is not None else (0.1 * size / peak if peak > 0 else 1.0)
    fig = plt.figure(figsize=(6, 5), dpi=80)
    ax = fig.add_subplot(projection="3d")
    conn = np.asarray(mesh.conn)

    def polyline(p: Any) -> Any:
        """Every element as one segment of a single line, NaN between them (one artist to draw)."""
        seg = np.full((conn.shape[0], 3, 3), np.nan)
        seg[:, 0], seg[:, 1] = p[conn[:, 0]], p[conn[:, 1]]
        return seg.reshape(-1, 3).T

    try:
        ax.plot(*polyline(x), color="0.75", lw=1)
        (line,) = ax.plot(*polyline(x), color="tab:blue", lw=2)
        f = float(analysis.modes.frequencies_hz[mode - 1])
        ax.set_title(f"mode {mode}: {f:.4g} Hz (scale {s:.3g})", fontsize=10)
        lim = x.mean(axis=0)
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lim, strict=True):
            setter(c - 0.6 * size, c + 0.6 * size)
        # The view never changes: the axes, panes, ticks and the grey undeformed mesh are
        # rendered once, and each frame only restores that background and draws the mode's
        # line on it (the full 3-D redraw of every frame was most of the time).
        canvas = fig.canvas
        line.set_visible(False)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
        line.set_visible(True)
        images = []
        for k in range(frames):
            line.set_data_3d(*polyline(x + s * math.cos(2 * math.pi * k / frames) * u))
            canvas.restore_region(background)  # type: ignore[attr-defined]
            ax.draw_artist(line)
            rgba = np.asarray(canvas.buffer_rgba())  # type: ignore[attr-defined]
            images.append(Image.fromarray(rgba.copy()).convert("RGB"))
        target = Path(path)
        with atomic_path(target) as tmp:
            with tmp.open("wb") as fh:
                images[0].save(
                    fh,
                    format="GIF",
                    save_all=True,
                    append_images=images[1:],
                    duration=round(1000 / 12),
                    loop=0,
                )
    finally:
        plt.close(fig)
    return target
