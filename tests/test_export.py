"""VTK export (ParaView) and the animated mode shape."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modalink import load_scene
from modalink.analyses.modes import modal_analysis
from modalink.exceptions import InputError
from modalink.reports.export import write_history_vtk, write_mode_gif, write_modes_vtk

meshio = pytest.importorskip("meshio", reason="VTK export needs the export extra (meshio)")

FRAME = Path(__file__).resolve().parent / "scenes" / "frame.toml"


@pytest.fixture(scope="module")
def frame():
    scene = load_scene(FRAME)
    return scene.at().mesh, modal_analysis(scene, count=3, solver="dense")


def test_modes_round_trip_through_vtu(tmp_path, frame):
    mesh, modes = frame
    path = write_modes_vtk(modes, mesh, tmp_path / "modes.vtu")
    back = meshio.read(path)
    np.testing.assert_array_equal(back.points, mesh.coords)
    np.testing.assert_array_equal(back.cells_dict["line"], mesh.conn)
    for k in range(3):
        np.testing.assert_array_equal(back.point_data[f"mode_{k + 1}_displacement"],
                                      modes.node_shapes[k, :, :3])  # fmt: skip
        np.testing.assert_array_equal(back.point_data[f"mode_{k + 1}_rotation"],
                                      modes.node_shapes[k, :, 3:])  # fmt: skip


def test_history_series_with_pvd_index(tmp_path, frame):
    mesh, modes = frame
    d = np.stack([np.sin(t) * modes.node_shapes[0] for t in (0.0, 0.5, 1.0)])
    pvd = write_history_vtk(mesh, np.array([0.0, 0.5, 1.0]), d, tmp_path, name="h")
    assert pvd.read_text().count("<DataSet") == 3
    back = meshio.read(tmp_path / "h_0002.vtu")
    np.testing.assert_allclose(back.point_data["displacement"], d[2, :, :3])
    with pytest.raises(InputError, match="shape"):
        write_history_vtk(mesh, np.array([0.0]), d, tmp_path)


def test_mode_gif_has_every_frame(tmp_path, frame):
    from PIL import Image

    mesh, modes = frame
    path = write_mode_gif(modes, mesh, 2, tmp_path / "mode2.gif", frames=6)
    with Image.open(path) as img:
        assert img.format == "GIF"
        assert img.n_frames == 6
    assert not list(tmp_path.glob(".*"))  # no temporary files left
    with pytest.raises(InputError, match="mode must be"):
        write_mode_gif(modes, mesh, 9, tmp_path / "x.gif")
