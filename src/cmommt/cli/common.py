"""Helpers shared by the CLI subcommands."""

from __future__ import annotations

import argparse
import ast
import inspect
import json
import re
import shutil
import textwrap
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cmommt.errors import UsageError
from cmommt.fileio import progress_wanted


def int_arg(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse ``type`` for integers in ``[lo, hi]`` (``hi=None``: no upper bound)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {value}"
                                             if hi is None else
                                             f"must be in [{lo}, {hi}], got {value}")
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo}, {hi}], got {value}")
        return value

    return parse


def parse_key_values(items: list[str] | None, field: str = "param") -> dict[str, Any]:
    """``["a=1", "b=x"]`` -> ``{"a": 1, "b": "x"}`` (values parsed as JSON when possible)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise UsageError(f"{field}: expected KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw
    return out


class DelayedProgress:
    """A rich progress bar on stderr that appears only once a job has run ``delay`` seconds.

    Short runs stay quiet; long ones show progress, rate and time remaining.
    """

    def __init__(self, description: str, delay: float = 2.0, enabled: bool = True) -> None:
        self.description = description
        self.delay = delay
        self.enabled = progress_wanted(enabled)
        self.start = time.perf_counter()
        self._progress: Any = None
        self._task: Any = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self._progress is None:
            if time.perf_counter() - self.start < self.delay:
                return
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                      MofNCompleteColumn(), TimeRemainingColumn(),
                                      console=Console(stderr=True), transient=True)
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=total)
        self._progress.update(self._task, completed=done)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def __enter__(self) -> Callable[[int, int], None]:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


#: Figure formats ``--plot`` / ``plot -o`` accept (matplotlib's Agg writers; by suffix).
FIGURE_FORMATS = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".webp", ".tif",
                  ".tiff", ".eps", ".ps")


def check_suffix(path: str | Path, field: str, formats: Sequence[str]) -> str:
    """The lower-case suffix of ``path`` if it is one of ``formats``, else a UsageError.

    Called before any work is done, so a typo in an output name costs nothing.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in formats:
        raise UsageError(f"{field}: unsupported file type {suffix or '(none)'!r} for "
                         f"{str(path)!r}; use one of {', '.join(formats)}")
    return suffix


# ---- help texts built from the dataclasses' attribute docstrings ----------------------

def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}`` of a dataclass, read from the attribute docstrings in its source.

    A field's docstring is the string literal right after its annotated assignment (the
    convention of this package).  Base classes are searched too, so a subclass that only
    changes defaults inherits the meaning.  Fields without one (or classes whose source is
    not available) are simply absent.
    """
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object:
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for stmt, nxt in zip(body, body[1:]):
            if (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)
                    and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                    and isinstance(nxt.value.value, str)):
                docs[stmt.target.id] = inspect.cleandoc(nxt.value.value)
    return docs


_ROLE = re.compile(r":(?:class|func|meth|data|attr|mod|obj):`~?([^`]+)`")
_LENGTH_UNIT = re.compile(r"\[([^\]\s]*?)\b(?:units|length)\b([^\]\s]*)\]")


def plain_text(doc: str) -> str:
    """A docstring as one line of terminal text: no reST markup, units spelled out.

    Lengths are in the seed's abstract length unit, written ``[units]`` or ``[length]``
    in the source; on screen that reads like a placeholder, so it becomes
    ``[length units]`` (``[units/s]`` -> ``[length units/s]``).  ``None``/``True``/
    ``False`` become ``null``/``true``/``false``, as ``--param`` and JSON spell them.
    """
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1], doc)
    text = text.replace("``", "")
    text = _LENGTH_UNIT.sub(lambda m: f"[{m.group(1)}length units{m.group(2)}]", text)
    text = text.replace("[-] ", "")
    # Values as the user types them (--param, JSON, TOML), not as Python spells them.
    text = re.sub(r"\b(None|True|False)\b",
                  lambda m: {"None": "null", "True": "true", "False": "false"}[m.group(1)], text)
    return " ".join(text.split())


def format_default(value: Any) -> str:
    """A default as the user would write it in ``--param KEY=VALUE`` (JSON-like)."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def wrap(text: str, indent: int, width: int | None = None) -> str:
    """``text`` wrapped to the terminal (at most 100 columns), every line indented."""
    if width is None:
        width = min(100, shutil.get_terminal_size((80, 24)).columns)
    pad = " " * indent
    return textwrap.fill(text, width=max(40, width), initial_indent=pad, subsequent_indent=pad)


def prose(*paragraphs: str, width: int = 79) -> str:
    """Paragraphs filled to ``width`` columns, for a RawDescriptionHelpFormatter text.

    argparse either fills every text (and mangles example blocks) or none; commands fill
    their prose here and keep example lines as written.
    """
    return "\n\n".join(textwrap.fill(" ".join(p.split()), width=width) for p in paragraphs)
