"""The version has one definition: the installed metadata reads it from cmommt._version."""

from __future__ import annotations

import importlib.metadata
import tomllib
from collections.abc import Mapping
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


def defaults_digest() -> str:
    """A digest of everything that decides a run when a user changes nothing: the
    scenario's defaults, every registered controller's default parameters, the solver
    options' defaults and the shipped policy weights (docs/development.md, versions)."""
    import dataclasses
    import hashlib
    import json

    from cmommt.config import Scenario
    from cmommt.controllers import available_controllers, get_controller
    from cmommt.solvers.base import SolverOptions

    def plain(obj: object) -> object:
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if isinstance(obj, Mapping):
            return {str(k): plain(v) for k, v in obj.items()}
        if isinstance(obj, list | tuple):
            return [plain(v) for v in obj]
        return obj if isinstance(obj, bool | int | float | str | None) else repr(obj)

    state = {
        "scenario": plain(Scenario()),
        "controllers": {n: plain(get_controller(n).Params()) for n in available_controllers()},
        "solver": plain(SolverOptions()),
        "data": {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in
                 sorted((Path(cmommt.__file__).parent / "controllers" / "data").glob("*"))},
    }
    text = json.dumps(state, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def test_changelog_names_this_version_and_its_defaults() -> None:
    # A change of any default (or of the shipped policy) without a new version and a
    # CHANGELOG entry would let two behaviours carry one version in stores and run files.
    import re

    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    top = re.search(r"^## (\S+) \((\d{4}-\d{2}-\d{2})\)\n+defaults digest: `([0-9a-f]{16})`",
                    text, re.M)
    assert top, "CHANGELOG.md must open with '## VERSION (DATE)' and its defaults digest line"
    version, _, digest = top.groups()
    assert version == cmommt.__version__, (
        f"CHANGELOG.md's newest entry is {version}, the package is {cmommt.__version__}")
    assert digest == defaults_digest(), (
        f"the defaults changed (digest {defaults_digest()}, CHANGELOG.md says {digest} for "
        f"{version}): bump cmommt._version.__version__ and add a CHANGELOG.md entry that "
        "says what changed, with the new digest (docs/development.md)")


def _pins() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, version = line.partition("==")
            assert version, f"constraints.txt: {line!r} is not NAME==VERSION"
            pins[name.lower().replace("_", "-")] = version
    return pins


def test_constraints_pin_every_dependency_within_its_range() -> None:
    # The pins are what the suite was proven with; they must be versions that
    # pyproject.toml's ranges admit, for the core and for every extra.
    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [*project["dependencies"],
            *(r for name, rs in project["optional-dependencies"].items() if name != "all"
              for r in rs)]
    pins = _pins()
    for text in reqs:
        req = Requirement(text)
        name = req.name.lower().replace("_", "-")
        assert name in pins, f"constraints.txt pins no version of {req.name}"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"constraints.txt pins {req.name}=={pins[name]}, outside {text!r}")


def test_every_install_uses_the_constraints() -> None:
    # The README's two commands and CI install what constraints.txt pins.
    readme = (ROOT / "README.md").read_text()
    installs = [ln for ln in readme.splitlines() if "python3 -m venv .venv &&" in ln]
    assert len(installs) == 2 and all("-c constraints.txt" in ln for ln in installs), installs
    ci = [ln for ln in (ROOT / ".ci" / "run").read_text().splitlines()
          if "pip install" in ln and not ln.lstrip().startswith("#")]
    assert ci and all("-c constraints.txt" in ln for ln in ci), ci
