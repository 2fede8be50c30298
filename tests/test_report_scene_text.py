"""The HTML report says what is true of its own scene, and quotes the scene's own words.

A report once told every scene that it followed the source paper's reconstruction (damping 2 %,
Newmark). Now the model note is built from the scene (beam theory, mass, gravity, damping,
integrator as configured), and the scene's ``title``, ``description`` and ``source`` are quoted.
"""

from __future__ import annotations

import dataclasses
import html
from pathlib import Path

from modalink.analyses.run import RunResult
from modalink.analyses.summary import summarize
from modalink.assembly import load_scene, parse_scene
from modalink.reports.html import write_report
from modalink.scene import Scene
from modalink.scene.types import AnalysisRequests

ROOT = Path(__file__).resolve().parents[1]
FRAME = ROOT / "tests" / "scenes" / "frame.toml"
PAPER = ROOT / "examples" / "paper_linkage.toml"

#: Words that belong to the paper scene's assumptions, not to a scene that does not say them.
PAPER_WORDS = ("paper", "Temirbekov", "reconstruction", "2 %", "xi=0.02", "Newmark")


def report_only(scene: Scene, folder: Path) -> str:
    """The report of ``scene`` with no analysis stage run (only its model section)."""
    result = RunResult(
        scene=scene, summary=summarize(scene), modes=None, sweep=None, transients=(),
        comparison=None, stability=None, seconds={"check": 0.0},
    )  # fmt: skip
    write_report(result, folder)
    return (folder / "report.html").read_text(encoding="utf-8")


def with_top_level(path: Path, lines: str) -> str:
    """The scene text of ``path`` with ``lines`` added after its format line (top-level keys)."""
    text = path.read_text(encoding="utf-8")
    tag = 'format = "modalink-scene/1"\n'
    assert text.count(tag) == 1
    return text.replace(tag, tag + lines)


def test_frame_report_says_nothing_of_the_paper(tmp_path):
    # frame.toml: Rayleigh damping 0.5 M + 1e-5 K, lumped mass, [analysis.modes] only (no
    # transient, so no integrator), no description. The model section is the scene-specific
    # text (the modes section is the same for every scene, and its animated GIF takes 15 s).
    page = report_only(load_scene(FRAME), tmp_path)
    for word in PAPER_WORDS:
        assert word not in page, word
    assert "Rayleigh damping C = 0.5 M + 1e-05 K" in page
    assert "lumped mass with rotary inertia" in page
    assert "Time integration" not in page
    assert "<blockquote" not in page
    assert "Source:" not in page


def test_report_states_the_configured_integrator(tmp_path):
    text = FRAME.read_text(encoding="utf-8") + (
        '[analysis.transient]\ndt = 0.0005\nduration = 0.02\nintegrator = "hht"\n'
        'alpha = -0.1\npaths = ["direct"]\noutputs = [ { node = 3, dofs = ["uz"] } ]\n'
    )
    page = report_only(parse_scene(text, file=str(FRAME)), tmp_path)
    assert "Time integration: HHT-α, α = -0.1, Δt = 0.0005 s; paths: direct." in page
    assert "Newmark" not in page
    assert "modal:" not in page


def test_report_quotes_description_and_source_escaped(tmp_path):
    text = with_top_level(
        FRAME,
        'title = "Frame <A>"\n'
        'description = """\nFirst paragraph,\nwrapped.\n\nSecond & last."""\n'
        'source = "Lab notes, 2026"\n',
    )
    scene = parse_scene(text, file=str(FRAME))
    assert scene.description.startswith("First paragraph")
    assert scene.source == "Lab notes, 2026"
    page = report_only(scene, tmp_path)
    assert "<h1>Frame &lt;A&gt;</h1>" in page
    assert "<p>First paragraph, wrapped.</p><p>Second &amp; last.</p>" in page
    assert "<p>Source: Lab notes, 2026</p>" in page


def test_description_and_source_default_to_empty():
    scene = load_scene(FRAME)
    assert (scene.description, scene.source) == ("", "")


def test_paper_report_quotes_its_own_description(tmp_path):
    scene = load_scene(PAPER)
    assert "docs/paper-model.md" in scene.description
    assert "Temirbekov" in scene.source
    # only the model section: the analyses would take a minute and add nothing to the text
    page = report_only(dataclasses.replace(scene, analysis=AnalysisRequests()), tmp_path)
    assert html.escape(scene.title) in page
    for paragraph in scene.description.strip().split("\n\n"):
        assert html.escape(" ".join(paragraph.split())) in page
    assert html.escape(scene.source) in page
    # the damping is the scene's own (fitted to 2 % on modes 1 and 2), stated as configured
    assert "Rayleigh damping fitted to xi=0.02 on mode 1, xi=0.02 on mode 2" in page
