"""The fenced code blocks of README.md and docs/**/*.md, with their test markers.

See ``tests/test_docs.py`` for the languages and the ``<!-- docs-test: ... -->`` markers.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from shell_lines import REPO

DOCS = sorted([REPO / "README.md", *(REPO / "docs").rglob("*.md")])
_MARKER = re.compile(r"<!--\s*docs-test:(.*?)-->")


@dataclass
class Block:
    path: Path
    line: int
    lang: str
    text: str
    markers: dict[str, str] = field(default_factory=dict)

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(REPO)}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown file, with the markers of the comment above each."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = re.match(r"^```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(1)
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        markers: dict[str, str] = {}
        k = start - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        if k >= 0 and (mm := _MARKER.search(lines[k])):
            for item in mm.group(1).split():
                key, _, value = item.partition("=")
                markers[key] = value
        out.append(Block(path, start + 1, lang, "\n".join(lines[i + 1:j]) + "\n", markers))
        i = j + 1
    return out


def named_files() -> dict[str, str]:
    """``{NAME: text}`` of every block marked ``file=NAME`` in any document."""
    files: dict[str, str] = {}
    for path in DOCS:
        for b in blocks(path):
            if "file" in b.markers:
                assert b.markers["file"] not in files, f"{b.where}: file= defined twice"
                files[b.markers["file"]] = b.text
    return files
