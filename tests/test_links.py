"""Every committed Markdown file stands alone in a clean clone: its links and images
point at committed files, the stores its reports cite are committed or said not to be,
and no path of the machine that wrote it (``/work/...``, ``/tmp/...``) is left in it."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path, PurePosixPath

import pytest

ROOT = Path(__file__).resolve().parents[1]

_LINK = re.compile(r"!?\[[^\]]*\]\(<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\)")
_MACHINE_PATH = re.compile(r"(?<![\w.])/(?:work|tmp|home|root)(?:/[\w.+-]+)+")
_STORE = re.compile(r"^- store: `([^`]+)`(.*)$", re.M)


def _tracked() -> list[str]:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: what is committed is unknown")
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True,
                         check=True).stdout.decode()
    # Files deleted in the work tree but not yet in the index are not in a clean clone.
    return [f for f in out.split("\0") if f and (ROOT / f).exists()]


TRACKED = _tracked() if (ROOT / ".git").exists() else []
MARKDOWN = [f for f in TRACKED if f.endswith(".md")]
_FILES = set(TRACKED)
_DIRS = {str(p) for f in TRACKED for p in PurePosixPath(f).parents}


def _resolves(doc: str, target: str) -> bool:
    path = os.path.normpath(str(PurePosixPath(doc).parent / target.split("#")[0]))
    return path in _FILES or path in _DIRS


def _problems(doc: str, text: str | None = None) -> list[str]:
    text = (ROOT / doc).read_text(encoding="utf-8") if text is None else text
    out = []
    for m in _LINK.finditer(text):
        target = m.group(1)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a web address or an anchor in the same file
        if not _resolves(doc, target):
            line = text.count("\n", 0, m.start()) + 1
            out.append(f"{doc}:{line}: {target} is not a committed file")
    for m in _MACHINE_PATH.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        out.append(f"{doc}:{line}: {m.group(0)} is a path of the machine that wrote it")
    for m in _STORE.finditer(text):
        if not _resolves(doc, m.group(1)) and "not committed" not in m.group(2):
            line = text.count("\n", 0, m.start()) + 1
            out.append(f"{doc}:{line}: store {m.group(1)} is neither committed nor said "
                       "not to be")
    return out


def test_there_is_markdown_to_check() -> None:
    assert "README.md" in MARKDOWN and len(MARKDOWN) > 10


@pytest.mark.parametrize("doc", MARKDOWN)
def test_markdown_stands_alone(doc: str) -> None:
    problems = _problems(doc)
    assert not problems, "\n".join(problems)


def test_the_checker_finds_what_it_should() -> None:
    # The three kinds of defect, in a document of its own, must each be reported.
    found = _problems("docs/selftest.md", "![plot](img/none.png) [ok](../README.md) "
                      "see /work/x/y\n- store: `gone.sqlite`\n")
    assert len(found) == 3, found
    assert "img/none.png" in found[0] and "/work/x/y" in found[1] and "gone.sqlite" in found[2]
