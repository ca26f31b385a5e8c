"""Every script of ``benchmarks/`` runs as documented (``python -m benchmarks.NAME``): its
``--help`` works, and the quick ones make a tiny real run, so that a script cannot break
unnoticed when the library under it changes (``profile_coop.py`` did, issue 30)."""

from __future__ import annotations

import contextlib
import io
import json
import runpy
import sys
from pathlib import Path

import pytest

from benchmark_scripts import BENCHMARKS

SCRIPTS = sorted(p.stem for p in BENCHMARKS.glob("*.py") if p.stem != "__init__")


def _run(stem: str, args: list[str], monkeypatch: pytest.MonkeyPatch) -> tuple[int, str]:
    """``python -m benchmarks.<stem> ARGS`` in this process: exit status and stdout."""
    monkeypatch.setattr(sys, "argv", [f"benchmarks/{stem}.py", *args])
    out = io.StringIO()
    code = 0
    with contextlib.redirect_stdout(out):
        try:
            result = runpy.run_module(f"benchmarks.{stem}", run_name="__main__", alter_sys=False)
            del result
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return code, out.getvalue()


def test_every_script_is_listed() -> None:
    assert len(SCRIPTS) >= 20 and "bench_coop" in SCRIPTS and "study_mpc" in SCRIPTS


@pytest.mark.parametrize("stem", SCRIPTS)
def test_help_works(stem: str, monkeypatch: pytest.MonkeyPatch) -> None:
    code, out = _run(stem, ["--help"], monkeypatch)
    assert code == 0 and out.startswith("usage:"), out[:200]


def test_no_script_edits_sys_path() -> None:
    for stem in SCRIPTS:
        assert "sys.path" not in (BENCHMARKS / f"{stem}.py").read_text(encoding="utf-8"), stem


@pytest.mark.parametrize("stem, args, expect", [
    ("bench_coop", ["teams", "--teams", "1/2,2/4", "--steps", "3"], "cpu x1"),
    ("bench_coop", ["long", "--short", "1/2", "--long", "2/4", "--steps", "2"], "run time"),
    ("bench_coop", ["group", "--sizes", "3,25", "--repeats", "1"], "limit 20"),
    ("profile_coop", ["--teams", "2/4", "--steps", "2"], "planning call"),
    ("bench_sim", ["teams", "--teams", "2/8", "--steps", "3", "--repeats", "1"], "x small"),
])
def test_a_tiny_real_run(stem: str, args: list[str], expect: str, tmp_path: Path,
                         monkeypatch: pytest.MonkeyPatch) -> None:
    out_json = tmp_path / "out.json"
    code, out = _run(stem, [*args, "--json", str(out_json)], monkeypatch)
    assert code == 0 and expect in out, out
    assert json.loads(out_json.read_text(encoding="utf-8"))
