"""The version has one definition: the installed metadata reads it from cmommt._version."""

from __future__ import annotations

import importlib.metadata
import tomllib
from pathlib import Path

import cmommt

ROOT = Path(__file__).resolve().parents[1]


def test_version_is_defined_once() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"]
    assert project["project"]["dynamic"] == ["version"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "cmommt._version.__version__"
    assert importlib.metadata.version("cmommt") == cmommt.__version__


def _commit(short: int = 12) -> str:
    import subprocess

    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", f"--short={short}", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()


def test_source_version_names_the_commit_of_a_checkout() -> None:
    import re
    import shutil

    from cmommt import _version

    if shutil.which("git") is None or not (ROOT / ".git").exists() \
            or Path(_version.__file__).resolve().parent != (ROOT / "src" / "cmommt").resolve():
        import pytest

        pytest.skip("not running from a git checkout of cmommt")
    _version.source_version.cache_clear()
    v = _version.source_version()
    assert re.fullmatch(r"\d+\.\d+\.\d+\+g[0-9a-f]{12}(\.dirty)?", v), v
    assert v.startswith(f"{cmommt.__version__}+g{_commit()}")


def test_source_version_is_the_release_without_git(monkeypatch) -> None:
    import subprocess

    from cmommt import _version

    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")

    monkeypatch.setattr(subprocess, "run", no_git)
    _version.source_version.cache_clear()
    try:
        assert _version.source_version() == cmommt.__version__
    finally:
        _version.source_version.cache_clear()


def test_source_version_ignores_a_checkout_of_another_project(monkeypatch, tmp_path) -> None:
    import subprocess

    from cmommt import _version

    def other_repo(cmd, **kwargs):
        return subprocess.CompletedProcess(cmd, 0, stdout=f"{tmp_path}\n", stderr="")

    monkeypatch.setattr(_version, "_git", lambda top, *a: other_repo(["git", *a]))
    _version.source_version.cache_clear()
    try:
        assert _version.source_version() == cmommt.__version__
    finally:
        _version.source_version.cache_clear()
