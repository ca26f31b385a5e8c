"""Checks of user-given values, one message style for every configuration in the package.

Each check returns the value in its canonical type (``int``, ``float``, ``bool``) or raises
:class:`~cmommt.errors.ConfigError` naming the field and the allowed range, e.g.
``n_robots: must be an integer in [1, 10000], got 0``.  Dataclasses call them from
``__post_init__``; a caller that nests a dataclass prefixes the field name
(``controller.model.q_center``).
"""

from __future__ import annotations

import dataclasses

import difflib
import math
from collections.abc import Collection, Iterable
from typing import Any

import numpy as np

from cmommt.errors import ConfigError

__all__ = [
    "check_bool",
    "check_bool_fields",
    "check_choice",
    "check_int",
    "check_real",
    "is_finite_number",
    "is_number",
    "key_text",
    "short",
    "unknown_key_message",
]


def short(value: Any) -> str:
    """``repr(value)`` cut to at most 40 characters, for one-line messages."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...{text[-10:]}"


def key_text(key: Any) -> str:
    """A key as it may appear in a one-line message (quoted if it is not a plain name)."""
    return key if isinstance(key, str) and key.isidentifier() else repr(key)


def unknown_key_message(key: Any, known: Iterable[str]) -> str:
    """``unknown key (did you mean 'x'?); allowed keys: ...`` for a mapping's bad key."""
    known = sorted(known)
    close = difflib.get_close_matches(key, known, n=1) if isinstance(key, str) else []
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown key{hint}; allowed keys: {', '.join(known)}"


def is_number(value: Any) -> bool:
    """A real number (Python or numpy), not a bool."""
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def is_finite_number(value: Any) -> bool:
    """A number that is finite as a float (an integer too large for a float is not)."""
    if not is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer in ``[lo, hi]`` (``hi=None``: no upper bound)."""
    allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer))
            or value < lo or (hi is not None and value > hi)):
        raise ConfigError(name, f"must be an integer {allowed}, got {short(value)}")
    return int(value)


def check_real(name: str, value: Any, lo: float = -math.inf, hi: float = math.inf, *,
               lo_open: bool = True, hi_open: bool = False, unit: str = "") -> float:
    """A finite real number between ``lo`` and ``hi`` (open or closed ends).

    ``unit`` is appended to the allowed range in the message (``"> 0 [s]"``).
    """
    parts = []
    if lo > -math.inf:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi < math.inf:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    allowed = " and ".join(parts)
    allowed = f"a finite number {allowed}".rstrip() + (f" {unit}" if unit else "")
    if not is_finite_number(value):
        raise ConfigError(name, f"must be {allowed}, got {short(value)}")
    v = float(value)
    if (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi):
        raise ConfigError(name, f"must be {allowed}, got {v:g}")
    return v


def check_bool(name: str, value: Any) -> bool:
    """``True`` or ``False`` (not 0/1)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(name, f"must be true or false, got {short(value)}")
    return bool(value)


def check_bool_fields(obj: Any) -> None:
    """:func:`check_bool` on every field of the dataclass ``obj`` declared ``bool``."""
    for f in dataclasses.fields(obj):
        if f.type in ("bool", bool):
            check_bool(f.name, getattr(obj, f.name))


def check_choice(name: str, value: Any, choices: Collection[str]) -> str:
    """One of the names in ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(name, f"must be one of {', '.join(map(repr, choices))}, "
                          f"got {short(value)}")
    return value
