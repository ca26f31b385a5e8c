"""Check shell command lines (from the docs and from ``--help``) against the real CLI.

A line is split as a POSIX shell would split it (quotes, ``#`` comments, ``&&``, ``;``
and ``|`` between commands, ``>`` and ``<`` redirections, ``NAME=value`` prefixes).
Each command is then handled by what it runs:

``cmommt ...`` / ``python -m cmommt ...``
    parsed by the real argparse parser, so unknown flags and choices fail; then run
    in-process (``execute=True``), or only validated without doing the work:
    ``experiment`` runs with ``--dry-run`` (grid, ``--param`` against each
    controller's Params, an existing store's definition), ``run`` builds its
    configuration and controller and checks its output suffixes, the file commands
    check their output suffixes.
``python SCRIPT.py ARGS``
    the script's own argparse parser reads ARGS (its ``main()`` stops right after).
``python -m pytest PATHS``, ``bash FILE``
    the paths exist in the repository.
set-up commands (``python3 -m venv``, ``.``, ``source``, ``pip``, ``cd``, ``git``, ``apt-get``)
    allowed, not run.  ``echo TEXT | cmommt ...`` feeds TEXT to standard input.

Anything else fails, so that a new kind of line gets a rule here.

File names a command reads are resolved in this order: the working directory (a
temporary one per document or help text), the named blocks of the docs (``<!--
docs-test: file=NAME -->``, see ``tests/test_docs.py``), the repository.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import os
import re
import shlex
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

#: Programs that a line may use to set up the environment; they are not run.
SETUP = {"python3 -m venv", "python -m venv", ".", "source", "pip", "pip3", "cd", "git",
         "apt-get", "apt", "sudo", "python -m pip", "python3 -m pip"}

#: pytest options that take a separate value (``-n 2``, ``-m "not slow"``).
PYTEST_VALUED = {"-n", "-m", "-k", "-p", "--durations", "--deselect", "--maxfail"}

#: Options whose value is a file or folder the command writes.
OUTPUT_FLAGS = {"--out", "-o", "--output", "--plot", "--csv", "--db"}


class LineError(AssertionError):
    """A command line that does not work, with what went wrong."""


def join_continuations(lines: Sequence[str]) -> list[str]:
    """Shell lines with ``\\``-continued lines joined into one."""
    out: list[str] = []
    buf = ""
    for line in lines:
        if line.rstrip().endswith("\\"):
            buf += line.rstrip()[:-1] + " "
            continue
        out.append(buf + line)
        buf = ""
    if buf:
        out.append(buf)
    return out


def tokens(line: str) -> list[str]:
    lx = shlex.shlex(line, posix=True, punctuation_chars=True)
    lx.whitespace_split = True
    lx.commenters = "#"
    try:
        return list(lx)
    except ValueError as exc:
        raise LineError(f"cannot split {line!r}: {exc}") from None


@dataclass
class Command:
    words: list[str]
    stdin: str | None = None
    stdout: str | None = None


def commands(line: str) -> list[Command]:
    """The commands of one shell line, with ``echo ... |`` and redirections resolved."""
    out: list[Command] = []
    cur = Command([])
    words = tokens(line)
    i = 0
    while i < len(words):
        w = words[i]
        if w == "|":
            if cur.words[:1] != ["echo"]:
                raise LineError(f"only `echo ... |` pipes are supported: {line!r}")
            cur = Command([], stdin=" ".join(cur.words[1:]) + "\n")
        elif w in ("&&", ";", "||"):
            out.append(cur)
            cur = Command([])
        elif w in (">", ">>", "<") and i + 1 < len(words):
            if w == "<":
                cur.stdin = "\0file:" + words[i + 1]
            else:
                cur.stdout = words[i + 1]
            i += 1
        else:
            cur.words.append(w)
        i += 1
    out.append(cur)
    for cmd in out:
        while cmd.words and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*=.*", cmd.words[0]):
            cmd.words.pop(0)  # NAME=value environment prefix
    return [c for c in out if c.words]


@dataclass
class Workspace:
    """Where commands run: a working directory plus files the docs define by name."""

    cwd: Path
    named: Mapping[str, str] = field(default_factory=dict)
    ran: list[str] = field(default_factory=list)

    def resolve(self, word: str, output: bool, validate: bool) -> str:
        """A file argument as it can be opened from :attr:`cwd` (see module docstring)."""
        if word.startswith("-") or word == "":
            return word
        here = self.cwd / word
        if here.exists():
            return word
        if word in self.named:
            if not output:
                here.parent.mkdir(parents=True, exist_ok=True)
                here.write_text(self.named[word], encoding="utf-8")
            return word
        # Repository paths: inputs always; outputs only to validate (nothing is written).
        if (REPO / word).exists() and (not output or validate):
            return str(REPO / word)
        return word


def _cmommt_argv(words: list[str]) -> list[str] | None:
    if words[0] == "cmommt":
        return words[1:]
    if words[:3] in (["python", "-m", "cmommt"], ["python3", "-m", "cmommt"]):
        return words[3:]
    return None


def _resolved(ws: Workspace, argv: list[str], validate: bool) -> list[str]:
    out = []
    for i, w in enumerate(argv):
        out.append(ws.resolve(w, output=i > 0 and argv[i - 1] in OUTPUT_FLAGS,
                              validate=validate))
    return out


@contextlib.contextmanager
def _in(ws: Workspace, stdin: str | None) -> Iterator[tuple[io.StringIO, io.StringIO]]:
    old_cwd, old_in = os.getcwd(), sys.stdin
    out, err = io.StringIO(), io.StringIO()
    os.chdir(ws.cwd)
    if stdin is not None:
        if stdin.startswith("\0file:"):
            data = (ws.cwd / stdin[6:]).read_bytes()
        else:
            data = stdin.encode("utf-8")
        sys.stdin = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8")
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            yield out, err
    finally:
        os.chdir(old_cwd)
        sys.stdin = old_in


def _main(argv: list[str]) -> int:
    from cmommt.cli.main import main

    try:
        return main(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0)


def _validate_cmommt(argv: list[str], line: str) -> None:
    """Check a ``cmommt`` command without doing its work (see the module docstring)."""
    from cmommt.cli.common import FIGURE_FORMATS, check_suffix
    from cmommt.cli.main import build_parser

    parser = build_parser()
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            args = parser.parse_args(argv)
    except SystemExit as exc:
        if exc.code:
            raise LineError(f"{line!r}: {err.getvalue().strip()}") from None
        return  # --help
    if args.command == "run":
        from cmommt.cli.run import build_config
        from cmommt.controllers.base import make_controller

        config = build_config(args)
        make_controller(config.controller, config.controller_params)
        if args.out is not None:
            check_suffix(args.out, "out", (".npz",))
        if args.plot is not None:
            check_suffix(args.plot, "plot", FIGURE_FORMATS)
    elif args.command == "plot":
        check_suffix(args.output, "output", FIGURE_FORMATS)
    elif args.command == "animate":
        check_suffix(args.output, "output", (".gif", ".mp4", ".png"))
    elif args.command == "replay":
        check_suffix(args.output, "output", (".html", ".htm"))
    elif args.command == "results" and args.csv is not None:
        check_suffix(args.csv, "csv", (".csv",))


def _run_script(path: Path, args: list[str], line: str) -> None:
    """Parse ``args`` with the argparse parser of the script at ``path``."""

    class Parsed(Exception):
        pass

    spec = importlib.util.spec_from_file_location(f"_docs_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[spec.name]
        raise
    if not hasattr(module, "main"):
        return
    original = argparse.ArgumentParser.parse_args

    def parse_then_stop(self, *a, **k):  # type: ignore[no-untyped-def]
        original(self, *a, **k)
        raise Parsed

    old_argv = sys.argv
    sys.argv = [str(path), *args]
    argparse.ArgumentParser.parse_args = parse_then_stop  # type: ignore[method-assign]
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            module.main()
    except Parsed:
        return
    except SystemExit as exc:
        if exc.code:
            raise LineError(f"{line!r}: {err.getvalue().strip()}") from None
        return
    finally:
        argparse.ArgumentParser.parse_args = original  # type: ignore[method-assign]
        sys.argv = old_argv
    raise LineError(f"{line!r}: {path.name} did not parse its arguments with argparse")


#: CPU seconds that one documented sweep may cost the test suite; a block that would
#: run a real study is marked parse-only (or made tiny) instead.
DOC_SWEEP_BUDGET = 60.0

_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0, "days": 86400.0}


def _check_affordable(ws: Workspace, argv: list[str], line: str, stdin: str | None) -> None:
    """Refuse to run a documented sweep whose own estimate exceeds the budget."""
    with _in(ws, stdin) as (out, err):
        code = _main([*argv, "--dry-run"])
    if code != 0:
        raise LineError(f"{line!r} --dry-run exited {code}:\n{err.getvalue()[-2000:]}")
    total = re.search(r"^total\s+\d+\s+\d+\s+\d+\s+([\d.]+) (s|min|h|days)$",
                      out.getvalue(), re.M)
    if total is None:
        raise LineError(f"{line!r}: no estimate in its --dry-run:\n{out.getvalue()[-2000:]}")
    seconds = float(total.group(1)) * _UNITS[total.group(2)]
    if seconds > DOC_SWEEP_BUDGET:
        raise LineError(f"{line!r} would cost about {seconds:.0f} CPU s (its own estimate), "
                        f"more than the {DOC_SWEEP_BUDGET:.0f} s a documented sweep may take "
                        "in the tests: mark the block parse-only or make the sweep tiny")


def _check_ray(words: list[str], line: str) -> None:
    """A documented ``ray`` command names a subcommand and options that Ray's own command
    line has (never run: it would start or change a cluster); unchecked without Ray."""
    try:
        from ray.scripts.scripts import cli
    except ImportError:
        return
    sub = cli.commands.get(words[1]) if len(words) > 1 else None
    if sub is None:
        raise LineError(f"{line!r}: ray has no command {words[1:2]}")
    options = {o for p in sub.params for o in (*p.opts, *p.secondary_opts)}
    for w in words[2:]:
        if w.startswith("--") and w.split("=")[0] not in options:
            raise LineError(f"{line!r}: ray {words[1]} has no option {w.split('=')[0]}")


def check_line(line: str, ws: Workspace, execute: bool) -> None:
    """Check every command of one shell line (see the module docstring)."""
    for cmd in commands(line):
        words = cmd.words
        argv = _cmommt_argv(words)
        if argv is not None:
            argv = _resolved(ws, argv, validate=not execute)
            if not execute and argv[:1] == ["experiment"]:
                argv = [*argv, "--dry-run"]
            elif argv[:1] == ["experiment"] and "--dry-run" not in argv:
                _check_affordable(ws, argv, line, cmd.stdin)
            elif not execute:
                _validate_cmommt(argv, line)
                continue
            with _in(ws, cmd.stdin) as (out, err):
                code = _main(argv)
            if code != 0:
                raise LineError(f"{line!r} exited {code}:\n{err.getvalue()[-2000:]}")
            if cmd.stdout:
                (ws.cwd / cmd.stdout).write_text(out.getvalue(), encoding="utf-8")
            ws.ran.append(shlex.join(["cmommt", *argv]))
            continue
        head2, head3 = " ".join(words[:2]), " ".join(words[:3])
        if words[0] in SETUP or head2 in SETUP or head3 in SETUP:
            continue
        if words[0] == "echo":
            continue
        if words[0] == "ray":
            _check_ray(words, line)
            continue
        if words[0] in ("python", "python3") and len(words) > 1:
            if words[1:3] == ["-m", "pytest"]:
                args = iter(words[3:])
                for w in args:
                    if w in PYTEST_VALUED:
                        next(args, None)  # the option's value, not a path
                    elif not w.startswith("-") and not (REPO / w).exists():
                        raise LineError(f"{line!r}: no such path {w}")
                continue
            if words[1] == "-m" and len(words) > 2 and words[2].startswith("benchmarks."):
                # A benchmark run as a module of the benchmarks package (benchmarks/__init__).
                script = (REPO / "benchmarks").joinpath(*words[2].split(".")[1:]).with_suffix(".py")
                if not script.is_file():
                    raise LineError(f"{line!r}: no such benchmark {words[2]}")
                _run_script(script, words[3:], line)
                continue
            script = REPO / words[1]
            if not script.is_file():
                raise LineError(f"{line!r}: no such script {words[1]}")
            _run_script(script, words[2:], line)
            continue
        if words[0] == "bash" and len(words) > 1:
            if not (REPO / words[1]).is_file():
                raise LineError(f"{line!r}: no such file {words[1]}")
            continue
        raise LineError(f"{line!r}: no rule for command {words[0]!r} (see tests/shell_lines.py)")


def help_text(command: str = "") -> str:
    """What ``cmommt [COMMAND] --help`` prints (at the width of the environment)."""
    from cmommt.cli.main import build_parser

    parser = build_parser()
    if not command:
        return parser.format_help()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command].format_help()
