"""Every code block of docs/bound.md runs as written."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "bound.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.DOTALL | re.MULTILINE)


def _blocks(lang: str) -> list[str]:
    return [body for kind, body in BLOCK.findall(DOC.read_text()) if kind == lang]


def test_doc_has_blocks() -> None:
    assert _blocks("bash") and _blocks("python")


def test_shell_blocks_run(tmp_path: Path) -> None:
    for block in _blocks("bash"):
        for line in block.strip().splitlines():
            args = shlex.split(line)
            assert args[0] == "cmommt", line
            p = subprocess.run([sys.executable, "-m", "cmommt", *args[1:]], cwd=tmp_path,
                               capture_output=True, text=True, timeout=300, check=False)
            assert p.returncode == 0, (line, p.stderr)


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_python_blocks_run(index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                           capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    exec(compile(_blocks("python")[index], f"{DOC.name} block {index}", "exec"), {})
    assert capsys.readouterr().out
