"""What the README's commands write in a clone stays out of git's way.

A newcomer runs the README's commands in the repository root; every file they write there
(``--out``, ``--plot``, ``-o``, ``--csv``, ``--db``) must be covered by ``.gitignore``,
unless it is a committed figure or result the command is documented to remake
(``docs/``, ``benchmarks/results/``).
"""

from __future__ import annotations

import shlex
import shutil
import subprocess

import pytest

from doc_blocks import blocks
from shell_lines import REPO, join_continuations

OUTPUT_FLAGS = ("--out", "--plot", "-o", "--csv", "--db")
COMMITTED = ("docs/", "benchmarks/results/")


def _outputs() -> list[str]:
    found = []
    for block in blocks(REPO / "README.md"):
        if block.lang not in ("bash", "sh", "shell"):
            continue
        for line in join_continuations(block.text.splitlines()):
            words = shlex.split(line, comments=True)
            for i, w in enumerate(words[:-1]):
                if w in OUTPUT_FLAGS and "cmommt" in words[:i]:
                    found.append(words[i + 1])
    return sorted(set(found))


def test_the_readme_writes_outputs():
    outs = _outputs()
    assert "run.npz" in outs and "run.png" in outs, outs


@pytest.mark.parametrize("path", _outputs())
def test_readme_outputs_are_ignored_by_git(path):
    if path.startswith(COMMITTED):
        return
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    p = subprocess.run(["git", "check-ignore", "-q", "--no-index", path], cwd=REPO)
    assert p.returncode == 0, f"`{path}`, written by a README command, is not in .gitignore"
