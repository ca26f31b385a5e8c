"""``cmommt controllers``: list the registered controllers and their parameters."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from cmommt.cli.common import field_docs, format_default, plain_text, prose, wrap
from cmommt.controllers import available_controllers, get_controller

EPILOG = """\
examples:
  cmommt controllers
  cmommt controllers -v

""" + prose("Lengths are in the seed's length unit (R1 = 2600, R2 = 3000, R3 = 5000 by "
            "default), times in seconds.  Set a parameter with `cmommt run --param "
            "KEY=VALUE`, in the [controller] table of a TOML file, or with `cmommt "
            "experiment --param NAME.KEY=VALUE`.")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("controllers", help="list the registered controllers",
                       description=prose("List the registered controllers: name, kind "
                                         "(decentralized: each robot decides from its own "
                                         "view; centralized: one decision from the global "
                                         "state) and what each does."),
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-v", "--verbose", action="store_true",
                   help="also list every parameter: default, meaning and units")
    p.set_defaults(func=run)


def describe(name: str, verbose: bool = False) -> str:
    """The listing of one controller, as ``cmommt controllers [-v]`` prints it."""
    cls = get_controller(name)
    kind = "centralized" if cls.centralized else "decentralized"
    head = f"{name:12s} {kind:13s} "
    lines = [wrap(cls.description, len(head))[len(head):]]
    lines[0] = head + lines[0]
    if verbose:
        docs = field_docs(cls.Params)
        params = dataclasses.fields(cls.Params)
        if not params:
            lines.append("    (no parameters)")
        for f in params:
            default = f.default if f.default_factory is dataclasses.MISSING \
                else f.default_factory()
            table = dataclasses.is_dataclass(default) and not isinstance(default, type)
            head, *keys = _table_lines(f.name, default) if table else \
                [f"    {f.name} = {format_default(default)}"]
            lines.append(head)
            lines.append(wrap(plain_text(docs.get(f.name, "(undocumented)")), 8))
            lines.extend(keys)
    return "\n".join(lines)


def _table_lines(name: str, default: Any) -> list[str]:
    """A nested table of options (the MPC's ``model``): the keys whose defaults differ
    from the table's own, one per line as ``--param`` takes them, instead of one
    ``repr`` hundreds of characters long."""
    plain = type(default)()
    changed = [f.name for f in dataclasses.fields(default)
               if getattr(default, f.name) != getattr(plain, f.name)]
    head = f"    {name} = {type(default).__name__}: "
    if not changed:
        return [head + "all its defaults"]
    lines = [head + "its defaults, except"]
    lines += [f"        {name}.{key} = {format_default(getattr(default, key))}"
              for key in changed]
    return lines


def run(args: argparse.Namespace) -> int:
    for name in available_controllers():
        print(describe(name, args.verbose))
    return 0
