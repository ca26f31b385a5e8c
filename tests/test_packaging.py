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
