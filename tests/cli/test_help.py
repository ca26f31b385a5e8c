"""Help texts: every example in them works, and they say what a newcomer needs.

Examples are collected from what ``cmommt [COMMAND] --help`` prints: the lines of its
``examples:`` section (run in order in a fresh directory, through
:func:`shell_lines.check_line`, so each help's examples must be cheap and
self-contained), and every ``e.g. ...`` in an option's help (parsed and validated,
``--param`` against the controller's Params, by ``--dry-run`` for experiments).
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from cmommt.cli.common import field_docs, plain_text
from cmommt.cli.main import COMMANDS, build_parser
from cmommt.config import Scenario
from cmommt.controllers.base import available_controllers, get_controller
from doc_blocks import named_files
import shell_lines
from shell_lines import Workspace, check_line, tokens


def subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {"": parser, **sub.choices}


def help_text(name: str, monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setenv("COLUMNS", "80")
    return shell_lines.help_text(name)


def examples(text: str) -> list[str]:
    """The lines of the ``examples:`` section of a help text."""
    lines = text.splitlines()
    if "examples:" not in lines:
        return []
    out = []
    for line in lines[lines.index("examples:") + 1:]:
        if not line.strip():
            break
        out.append(line.strip())
    return out


def test_every_command_has_examples(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("", *COMMANDS):
        lines = examples(help_text(name, monkeypatch))
        assert lines, f"`cmommt {name} --help` has no examples: section"
        assert all(ln.split()[0] in ("cmommt", "echo") for ln in lines), lines


@pytest.mark.parametrize("name", ["", *COMMANDS], ids=["cmommt", *COMMANDS])
def test_help_examples_run(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    ws = Workspace(tmp_path, named_files())
    for line in examples(help_text(name, monkeypatch)):
        check_line(line, ws, execute=True)
    assert ws.ran, "no cmommt command ran"


#: A command line that the option examples of each command are appended to.
BASE = {"run": "cmommt run", "experiment": "cmommt experiment fig3"}


def option_examples() -> list[tuple[str, str]]:
    """``(command line, option help)`` for every ``e.g. ...`` of every option's help."""
    out = []
    for name, parser in subparsers().items():
        for action in parser._actions:
            for m in re.finditer(r"e\.g\. ([^;)]+)", action.help or ""):
                fragment = m.group(1).strip()
                assert name in BASE, f"add a base command for `cmommt {name}` to BASE"
                words = fragment if fragment.startswith("-") else \
                    f"{action.option_strings[-1]} {fragment}"
                out.append((f"{BASE[name]} {words}", action.help))
    return out


def test_option_examples_are_found() -> None:
    found = [line for line, _ in option_examples()]
    assert "cmommt experiment fig3 --param acmommt.memory_steps=10" in found
    assert "cmommt experiment fig3 --robots 1,2,3" in found
    assert any(line.startswith("cmommt run --param") for line in found)


@pytest.mark.parametrize("line, text", option_examples())
def test_option_examples_validate(line: str, text: str, tmp_path: Path,
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    check_line(line, Workspace(tmp_path), execute=False)


def test_the_old_param_example_is_caught(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The check is real: the example `--help` used to give fails it."""
    from shell_lines import LineError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(LineError, match="controller.k: unknown key"):
        check_line("cmommt experiment fig3 --param acmommt.k=2", Workspace(tmp_path),
                   execute=False)


# ---- what the help texts say -----------------------------------------------------------

def test_bare_cmommt_prints_usage_and_the_commands() -> None:
    p = subprocess.run([sys.executable, "-m", "cmommt"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.startswith("usage: cmommt")
    for name in COMMANDS:
        assert re.search(rf"^  {re.escape(name)} +\S", p.stderr, re.M), p.stderr


def test_top_help_describes_the_program_and_lists_commands_on_one_line(
        monkeypatch: pytest.MonkeyPatch) -> None:
    text = help_text("", monkeypatch)
    assert "Entry point" not in text and "A-metric" in text
    for name in COMMANDS:
        assert re.search(rf"^    {re.escape(name)} +\S", text, re.M), f"{name} wraps:\n{text}"


@pytest.mark.parametrize("name", ["", *COMMANDS], ids=["cmommt", *COMMANDS])
def test_help_fits_80_columns_and_spells_out_units(name: str,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    text = help_text(name, monkeypatch)
    assert max(len(line) for line in text.splitlines()) <= 80, text
    assert "[units" not in text


def test_run_help_shows_defaults_and_units(monkeypatch: pytest.MonkeyPatch) -> None:
    text = " ".join(help_text("run", monkeypatch).split("options:")[1].split())
    sc = Scenario()
    for flag, value in (("--robots", sc.n_robots), ("--targets", sc.n_targets),
                        ("--work-radius", f"{sc.work_radius:g}"), ("--steps", sc.steps),
                        ("--dt", f"{sc.dt:g}"), ("--seed", sc.seed),
                        ("--knowledge", sc.knowledge), ("--controller", "acmommt")):
        m = re.search(rf"{re.escape(flag)} \S+ (.*?)\(default: ([^)]*)\)", text)
        assert m and m.group(2) == str(value), (flag, text)
    assert "R_work of the circular work area [length units]" in text
    assert "[steps]" in text and "[s]" in text


def controllers_verbose() -> str:
    p = subprocess.run([sys.executable, "-m", "cmommt", "controllers", "-v"],
                       capture_output=True, text=True, timeout=60, env={
                           **__import__("os").environ, "COLUMNS": "100"})
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_controllers_verbose_explains_every_parameter() -> None:
    out = controllers_verbose()
    assert "[units" not in out and "(undocumented)" not in out
    for name in available_controllers():
        cls = get_controller(name)
        kind = "centralized" if cls.centralized else "decentralized"
        assert not cls.description.lower().startswith(("centralized", "decentralized")), \
            f"{name}: the kind column already says {kind}"
        block = re.search(rf"^{re.escape(name)} .*?(?=^\S|\Z)", out, re.M | re.S).group(0)
        docs = field_docs(cls.Params)
        for f in dataclasses.fields(cls.Params):
            assert f.name in docs, f"{name}.{f.name} has no attribute docstring"
            first = plain_text(docs[f.name]).split()[:3]
            assert re.search(rf"\n    {f.name} = .*\n        {re.escape(' '.join(first))}",
                             block), (name, f.name)


def test_controllers_verbose_gives_units_and_defaults() -> None:
    out = " ".join(controllers_verbose().split())
    assert "horizon = 5 Prediction horizon N [steps]" in out
    assert "wander_speed = 200 Speed [length units/s]" in out
    assert "do3 = null End of full attraction [length units]; null uses the scenario's R1" in out
    assert "decentralized decentralized" not in out and "centralized centralized" not in out


# ---- the docstring extraction itself ------------------------------------------------------

@dataclass(frozen=True)
class _Base:
    a: float = 1.0
    """Length of a [units]; uses :class:`~cmommt.config.Scenario` and ``None``."""
    b: int = 2  # a comment, not a docstring


@dataclass(frozen=True)
class _Child(_Base):
    a: float = 3.0
    c: str = "x"
    """Speed [units/s^2] or [1/length]."""


def test_field_docs_reads_attribute_docstrings_through_the_bases() -> None:
    docs = field_docs(_Child)
    assert set(docs) == {"a", "c"}
    assert plain_text(docs["a"]) == "Length of a [length units]; uses Scenario and null."
    assert plain_text(docs["c"]) == "Speed [length units/s^2] or [1/length units]."


def test_every_example_word_is_shell_splittable(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("", *COMMANDS):
        for line in examples(help_text(name, monkeypatch)):
            assert tokens(line)


def test_controllers_verbose_fits_80_columns_and_lists_tables_by_key() -> None:
    """`controllers -v` lists a nested table (the MPC's model) key by key, only where it
    differs from the table's defaults, so no line runs to hundreds of characters and what
    it calls the seed's plain model is the plain model."""
    from cmommt.cli.controllers import describe
    from cmommt.controllers import available_controllers, get_controller

    for name in available_controllers():
        text = describe(name, verbose=True)
        assert max(len(line) for line in text.splitlines()) <= 80, name
        assert "CmommtModelParams(" not in text
    seed = describe("mpc-seed", verbose=True)
    assert "model = CmommtModelParams: all its defaults" in seed
    mpc = describe("mpc", verbose=True)
    assert "model.velocity_constraint = polygon" in mpc
    model = get_controller("mpc").Params().model
    assert "model.q_center = 0.0001" in mpc and model.q_center == 1e-4
    assert "the seed's plain model by default" not in mpc


def test_readme_says_what_the_tuned_settings_turn_off() -> None:
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    assert "no feasibility jump, RINS/RENS, restart" not in readme
    assert "no feasibility jump, no RINS/RENS, no restart" in readme
