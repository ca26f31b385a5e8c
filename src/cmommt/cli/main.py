"""Entry point of the ``cmommt`` console script.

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

from cmommt import __version__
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
)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage dump) and exit with 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cmommt", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"cmommt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"cmommt.cli.{name}").add_parser(sub)
    return parser


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that ``finally`` blocks remove temporary files."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit status (also used by ``python -m cmommt``)."""
    parser = build_parser()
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
    except _Terminated:
        print(f"cmommt {args.command}: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"cmommt {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
