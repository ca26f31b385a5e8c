"""Loading a script of ``benchmarks/`` as a module, for the tests of its functions."""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(stem: str) -> ModuleType:
    """``benchmarks/<stem>.py`` as the module ``benchmarks.<stem>``, as a user runs it
    (``python -m benchmarks.<stem>``; pytest puts the repository root on the path)."""
    return importlib.import_module(f"benchmarks.{stem}")
