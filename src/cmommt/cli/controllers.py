"""``cmommt controllers``: list the registered controllers and their parameters."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from cmommt.controllers import available_controllers, get_controller


def add_parser(sub: Any) -> None:
    p = sub.add_parser("controllers", help="list registered controllers",
                       description="List the registered controllers.")
    p.add_argument("-v", "--verbose", action="store_true", help="show parameters and defaults")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for name in available_controllers():
        cls = get_controller(name)
        kind = "centralized" if cls.centralized else "decentralized"
        print(f"{name:14s} {kind:13s} {cls.description}")
        if args.verbose:
            for f in dataclasses.fields(cls.Params):
                print(f"    {f.name} = {f.default!r}")
    return 0
