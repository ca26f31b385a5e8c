"""The ``cmommt`` console script: one subcommand per module of this package.

Each subcommand lives in its own module of this package and exposes
``add_parser(subparsers)``, which registers an :class:`argparse.ArgumentParser` whose
``func`` default takes the parsed namespace and returns an exit status.  Add a
subcommand by adding its module name to :data:`COMMANDS`; nothing else needs editing.

Errors meant for the user (:class:`cmommt.errors.UsageError`) become one line on
standard error and exit status 2; argparse's own usage errors exit 2 as well.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Sequence
from typing import Any

from cmommt.cli.common import prose
from cmommt.errors import CmommtError, UsageError

#: Subcommand modules, in the order ``cmommt --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "run",
    "plot",
    "controllers",
    "solve",
    "experiment",
    "results",
    "bound",
    "animate",
    "replay",
    "train",
)


#: What ``cmommt --help`` says the program is.
DESCRIPTION = prose(
    "Cooperative multi-robot observation of multiple moving targets (CMOMMT): simulate "
    "robot teams with A-CMOMMT, baselines or MILP model-predictive controllers, score runs "
    "with the A-metric (the fraction of targets within observation range R1 of some robot, "
    "averaged over the steps of a run), and rerun the seed paper's experiments.")

EPILOG = """\
examples:
  cmommt controllers -v
  cmommt run --controller acmommt --robots 2 --targets 8 --seed 1 --out run.npz
  cmommt plot run.npz -o run.png

Run `cmommt COMMAND --help` for the options of a command."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage dump) and exit with 2.

    An ``epilog`` may be a function returning the text, called only when help is shown:
    help built from the model's field docstrings need not import the model on every run.
    """

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")

    def format_help(self) -> str:
        if callable(self.epilog):
            self.epilog = self.epilog()
        return super().format_help()


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Lists every command on one line: argparse measures the command names without the
    indent it then draws them with, and so wraps the longest ones."""

    def add_argument(self, action: argparse.Action) -> None:
        super().add_argument(action)
        if isinstance(action, argparse._SubParsersAction):
            longest = max(len(c.dest) for c in action._choices_actions)
            self._action_max_length = max(self._action_max_length, longest
                                          + self._current_indent + self._indent_increment)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cmommt", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=_Formatter)
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser,
                                title="commands")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"cmommt.cli.{name}").add_parser(sub)
    return parser


def _usage_and_commands(parser: argparse.ArgumentParser) -> str:
    """What a bare ``cmommt`` prints: the usage line and one line per command."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    width = max(len(c.dest) for c in sub._choices_actions)
    lines = [parser.format_usage().rstrip(), "", "commands:"]
    lines += [f"  {c.dest:{width}s}  {c.help}" for c in sub._choices_actions]
    lines += ["", "Run `cmommt --help` for more, `cmommt COMMAND --help` for a command."]
    return "\n".join(lines) + "\n"


class _VersionAction(argparse.Action):
    """``--version``: the release, and the git commit when run from a checkout (asked only
    when the flag is given: it runs git)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the version (with the git commit in a checkout) and exit")

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        from cmommt._version import source_version

        print(f"cmommt {source_version()}")
        parser.exit()


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that ``finally`` blocks remove temporary files."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit status (also used by ``python -m cmommt``)."""
    parser = build_parser()
    if not (sys.argv[1:] if argv is None else list(argv)):
        sys.stderr.write(_usage_and_commands(parser))
        return 2
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"cmommt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except CmommtError as exc:
        print(f"cmommt {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except _Terminated as exc:
        print(f"cmommt {args.command}: terminated", *getattr(exc, "__notes__", ()),
              sep="\n", file=sys.stderr)
        return 143
    except KeyboardInterrupt as exc:
        # A command may add notes on what is kept and how to resume.
        print(f"cmommt {args.command}: interrupted", *getattr(exc, "__notes__", ()),
              sep="\n", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (`cmommt controllers -v | head`): stop
        # quietly; point stdout at /dev/null so the interpreter's final flush is silent.
        import os

        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file (captured, closed)
            pass
        return 141
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
