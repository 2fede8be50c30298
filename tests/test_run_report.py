"""``modalink run``: only the requested stages run; the report has every section and image."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from modalink import load_scene, parse_scene, run
from modalink.cli.main import main
from modalink.reports.html import SECTIONS

ROOT = Path(__file__).resolve().parents[1]
FRAME = ROOT / "tests" / "scenes" / "frame.toml"


def check_report(folder: Path, expected: set[str]) -> str:
    page = (folder / "report.html").read_text(encoding="utf-8")
    present = set(re.findall(r'<h2 id="([a-z]+)"', page))
    assert present == expected, present
    images = re.findall(r'<img src="([^"]+)"', page)
    assert images
    for name in images:
        path = folder / name
        assert path.exists(), name
        assert path.stat().st_size > 1000, name
        head = path.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" or head[:6] == b"GIF89a", name
    assert not list(folder.glob(".*.tmp"))
    return page


def test_fixed_frame_report(tmp_path):
    text = FRAME.read_text() + (
        "[analysis.transient]\ndt = 0.0005\nduration = 0.02\n"
        'outputs = [ { node = 3, dofs = ["uz", "rx"] } ]\n'
    )
    scene = parse_scene(text, file=str(FRAME))
    result = run(scene, tmp_path)
    # a fixed structure: no sweep; modes, both transient paths, compare and stability
    assert result.sweep is None
    assert list(result.seconds) == [
        "check", "modes", "transient (direct)", "transient (modal)", "compare", "stability"
    ]  # fmt: skip
    page = check_report(tmp_path, set(SECTIONS) - {"sweep", "loads"})
    assert "Rayleigh damping" in page
    assert json.dumps(result.to_json())  # serialisable


def test_only_requested_stages_run(tmp_path, capsys):
    # frame.toml asks for [analysis.modes] only: nothing else runs
    assert main(["run", str(FRAME), "-o", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stages"] == ["check", "modes"]
    check_report(tmp_path, {"model", "modes"})  # the animated mode 1 is its one image


@pytest.mark.slow
def test_paper_report(tmp_path):
    scene = load_scene(ROOT / "examples" / "paper_linkage.toml")
    result = run(scene, tmp_path)
    page = check_report(tmp_path, set(SECTIONS) - {"loads"})  # forces = false
    assert "lumped mass with rotary inertia" in page
    assert result.sweep is not None
    assert len(result.sweep.angles_deg) == 120
