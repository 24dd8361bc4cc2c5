"""The repository is self-contained: nothing in it cites a file outside it.

The project's model is docs/model.md. Every git-tracked text file must cite it (as
``docs/model.md §n``) and never a specification outside the repository, which users do not
have. Every such citation must name a section, subsection or erratum item that docs/model.md
has. The forbidden strings are assembled from pieces so that this file does not match itself.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODEL = "docs/model.md"

_SPEC = "SP" + "EC"
FORBIDDEN_STRINGS = (
    "../" + "shared",
    "shared/" + _SPEC,
    _SPEC + ".md",
    _SPEC + " §",
    _SPEC + " section",
)
"""Literal strings that cite the outside specification (case-sensitive)."""

FORBIDDEN_WORD = re.compile(r"\b" + _SPEC + r"\b")
"""The word itself, in any other citation form ("the ...", "... 7", "... (22)"). Identifiers
that merely contain it (SPECIAL, SPEC_TABLE2) do not match."""

SECTION_TOKEN = re.compile(r"§(\d+)(?:\.(\d+))?(?:\s+items?\s+(\d+))?")
"""A reference to docs/model.md: §n, §n.m, or §n item k."""


def _tracked_files() -> list[Path]:
    if shutil.which("git") is None:
        pytest.skip("git is not installed: cannot list the tracked files")
    proc = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=False, timeout=60)
    if proc.returncode != 0:
        pytest.skip(f"{ROOT} is not a git checkout: {proc.stderr.decode(errors='replace').strip()}")
    names = [n for n in proc.stdout.decode("utf-8", errors="surrogateescape").split("\0") if n]
    return [ROOT / n for n in names]


def _text_lines(path: Path) -> list[str] | None:
    """The lines of a text file, or None for a binary (or vanished) file."""
    try:
        data = path.read_bytes()
    except (FileNotFoundError, IsADirectoryError):
        return None  # tracked but deleted in the work tree, or a submodule
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        return None


@pytest.fixture(scope="module")
def tracked_text() -> dict[str, list[str]]:
    files: dict[str, list[str]] = {}
    for path in _tracked_files():
        lines = _text_lines(path)
        if lines is not None:
            files[path.relative_to(ROOT).as_posix()] = lines
    return files


def _model_lines(tracked_text: dict[str, list[str]]) -> list[str]:
    assert MODEL in tracked_text, f"{MODEL} is not tracked by git (or is not UTF-8 text)"
    return tracked_text[MODEL]


def test_no_file_cites_an_outside_specification(tracked_text: dict[str, list[str]]) -> None:
    hits = []
    for name, lines in sorted(tracked_text.items()):
        for number, line in enumerate(lines, start=1):
            found = [s for s in FORBIDDEN_STRINGS if s in line]
            if not found and FORBIDDEN_WORD.search(line):
                found = [FORBIDDEN_WORD.pattern]
            if found:
                hits.append(f"{name}:{number}: [{', '.join(found)}] {line.strip()}")
    assert not hits, (
        f"{len(hits)} line(s) cite a file outside the repository; cite {MODEL} §n instead:\n"
        + "\n".join(hits)
    )


def _model_anchors(lines: list[str]) -> tuple[set[int], set[tuple[int, int]], set[int]]:
    """Sections (## n.), subsections (### n.m) and the numbered items of §9 in docs/model.md."""
    sections: set[int] = set()
    subsections: set[tuple[int, int]] = set()
    errata: set[int] = set()
    current = None
    for line in lines:
        if m := re.match(r"## (\d+)\. ", line):
            current = int(m.group(1))
            sections.add(current)
        elif m := re.match(r"### (\d+)\.(\d+) ", line):
            subsections.add((int(m.group(1)), int(m.group(2))))
        elif current == 9 and (m := re.match(r"(\d+)\. ", line)):
            errata.add(int(m.group(1)))
    return sections, subsections, errata


def test_model_has_the_cited_numbering(tracked_text: dict[str, list[str]]) -> None:
    sections, subsections, errata = _model_anchors(_model_lines(tracked_text))
    assert sections == set(range(1, 15)), f"{MODEL} must keep sections 1-14, has {sorted(sections)}"
    assert {(4, i) for i in range(1, 6)} <= subsections, f"{MODEL} must keep §4.1-§4.5"
    assert errata == set(range(1, 9)), f"{MODEL} §9 must keep items 1-8, has {sorted(errata)}"


def test_every_citation_resolves(tracked_text: dict[str, list[str]]) -> None:
    sections, subsections, errata = _model_anchors(_model_lines(tracked_text))
    bad = []
    for name, lines in sorted(tracked_text.items()):
        for number, line in enumerate(lines, start=1):
            if name != MODEL and "model.md" not in line:
                continue  # a § elsewhere may be the paper's or another document's
            for m in SECTION_TOKEN.finditer(line):
                section = int(m.group(1))
                sub = int(m.group(2)) if m.group(2) else None
                item = int(m.group(3)) if m.group(3) else None
                ok = section in sections
                if ok and sub is not None:
                    ok = (section, sub) in subsections
                if ok and item is not None:
                    ok = section == 9 and item in errata
                if not ok:
                    bad.append(f"{name}:{number}: {m.group(0)!r} in: {line.strip()}")
    assert not bad, f"citations of {MODEL} that name no section of it:\n" + "\n".join(bad)
