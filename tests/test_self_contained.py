"""The repository is self-contained: no file points outside it, and every docs citation resolves.

Two checks over the tracked files (``git ls-files``; skipped outside a git checkout):

* no text file names a path outside the repository: the project's former design notes lived
  beside it, and a user of modalink has none of them;
* every citation ``docs/<name>.md §N.M`` (in code, tests, scenes, README, the docs themselves)
  names an existing file of ``docs/`` with a heading that starts with ``N.M``; inside a doc,
  a bare ``§N.M`` (not following another file's name) must be a heading of that same doc.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Strings that only a reference to a file outside the repository contains. Built by
#: concatenation so that this test file does not contain them itself.
FORBIDDEN = ("../" + "shared", "shared" + "/paper", "shared" + "/spec", "INTER" + "FACE.md",
             "NOT" + "ES.md")  # fmt: skip

#: A citation of a docs section: the file and the dotted section number.
CITATION = re.compile(r"docs/([A-Za-z0-9_-]+\.md)`?\)?\s*§\s*(\d+(?:\.\d+)*)")
#: Inside a doc: a citation of another doc as ``[name.md §N](name.md)`` or ``name.md §N``.
DOC_CITATION = re.compile(r"(?<![/\w-])([A-Za-z0-9_-]+\.md)\)?`?\s*§\s*(\d+(?:\.\d+)*)")
#: Inside a doc: any ``§N.M``, with up to 40 characters before it to see whose it is.
SECTION_MARK = re.compile(r"§\s*(\d+(?:\.\d+)*)")
HEADING = re.compile(r"^#{1,6}\s+(.*)$", re.MULTILINE)


def tracked_text_files() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout (git ls-files is the list of the repository's files)")
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout.decode("utf-8")
    files = []
    for name in filter(None, out.split("\0")):
        path = ROOT / name
        if not path.is_file():
            continue  # deleted in the work tree, not yet committed
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary
        files.append(path)
    assert files, "git ls-files listed no text files"
    return files


def section_numbers(doc: Path) -> set[str]:
    """Section numbers of a doc's headings (``## 1. Scene`` -> ``1``, ``### 1.2 X`` -> ``1.2``)."""
    numbers = set()
    for title in HEADING.findall(doc.read_text(encoding="utf-8")):
        m = re.match(r"(\d+(?:\.\d+)*)\.?(?:\s|$)", title)
        if m:
            numbers.add(m.group(1))
    return numbers


def test_no_file_refers_outside_the_repository():
    bad = []
    for path in tracked_text_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            for s in FORBIDDEN:
                if s in line:
                    bad.append(f"{path.relative_to(ROOT)}:{lineno}: {s!r}")
    assert not bad, "references to files outside the repository:\n" + "\n".join(bad)


def test_docs_citations_resolve():
    docs = {p.name: section_numbers(p) for p in (ROOT / "docs").glob("*.md")}
    assert {"scene-format.md", "cli.md", "paper-model.md", "theory.md"} <= set(docs)
    cited = 0
    bad = []
    for path in tracked_text_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        rel = path.relative_to(ROOT)
        found = [(m.group(1), m.group(2), m.start()) for m in CITATION.finditer(text)]
        if rel.parts[0] == "docs" and path.suffix == ".md":
            found += [(m.group(1), m.group(2), m.start()) for m in DOC_CITATION.finditer(text)]
            for m in SECTION_MARK.finditer(text):
                before = text[max(0, m.start() - 40) : m.start()]
                if not re.search(r"[A-Za-z0-9_-]+\.md\)?`?\s*$", before):
                    found.append((path.name, m.group(1), m.start()))
        for name, number, pos in found:
            cited += 1
            lineno = text.count("\n", 0, pos) + 1
            if name not in docs:
                bad.append(f"{rel}:{lineno}: docs/{name} does not exist")
            elif number not in docs[name]:
                bad.append(f"{rel}:{lineno}: docs/{name} has no section {number}")
    assert cited > 40, f"only {cited} citations found: is the pattern still right?"
    assert not bad, "citations that do not resolve:\n" + "\n".join(bad)


def code_text(markdown: str) -> str:
    """The code blocks and inline code spans of a markdown text, joined."""
    blocks = re.findall(r"```[a-z]*\n(.*?)```", markdown, re.DOTALL)
    rest = re.sub(r"```[a-z]*\n.*?```", "", markdown, flags=re.DOTALL)
    return "\n".join(blocks + re.findall(r"`([^`\n]+)`", rest))


def test_scene_format_documents_every_loader_key():
    # every key name the loader reads literally (t.number("E"), t.string("shape"), ...) appears
    # as code in docs/scene-format.md: a key added to the loader without docs fails here
    source = (ROOT / "modalink" / "scene" / "load.py").read_text(encoding="utf-8")
    getters = r"number|integer|boolean|string|vec3|raw|int_list|table|tables|has|_optional"
    keys = set(re.findall(rf'\.(?:{getters})\(\s*(?:a,\s*)?"([A-Za-z_]+)"', source))
    keys |= set(re.findall(r'_node_ref\(\s*\w+,\s*"([A-Za-z_]+)"', source))
    assert {"format", "description", "source", "vecxz", "rho_inf", "phase_deg"} <= keys
    code = code_text((ROOT / "docs" / "scene-format.md").read_text(encoding="utf-8"))
    missing = sorted(k for k in keys if not re.search(rf"\b{re.escape(k)}\b", code))
    assert not missing, f"loader keys not documented in docs/scene-format.md: {missing}"


def test_scene_format_example_is_a_valid_scene():
    from modalink.assembly import parse_scene

    text = (ROOT / "docs" / "scene-format.md").read_text(encoding="utf-8")
    example = re.findall(r"```toml\n(.*?)```", text, re.DOTALL)[0]
    scene = parse_scene(example, file="docs/scene-format.md")
    assert scene.title == "Three-member frame"
    assert scene.description
    assert scene.analysis.modes is not None
    assert scene.analysis.transient is not None
