"""Keeping native solvers' printing off standard output (reserved for JSON answers)."""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["stdout_to_stderr"]


_redirect_lock = threading.Lock()


_redirect_depth = 0


_redirect_saved_fd: int | None = None


_redirect_saved_stdout: Any = None


def _flush_c_stdio() -> None:
    # Native solvers write through C stdio; its buffer must be emptied while fd 1 still
    # points at stderr, or the text would come out on the real stdout later.
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # pragma: no cover - non-POSIX
        pass


@contextmanager
def stdout_to_stderr(active: bool = True) -> Iterator[None]:
    """Point file descriptor 1 at standard error for the duration of the block.

    Native solver libraries print with ``printf``, past ``sys.stdout``; the only
    reliable way to keep their text off standard output is at the descriptor level.
    ``sys.stdout`` is swapped for ``sys.stderr`` as well, because some Python bindings
    (gurobipy) print their log through it.  Nested and concurrent uses share one
    redirection.
    """
    global _redirect_depth, _redirect_saved_fd, _redirect_saved_stdout
    if not active:
        yield
        return
    with _redirect_lock:
        if _redirect_depth == 0:
            try:
                sys.stdout.flush()
            except (OSError, ValueError):
                pass
            try:
                _redirect_saved_fd = os.dup(1)
                os.dup2(2, 1)
            except OSError:  # no fd 1/2 (embedded interpreters): nothing to protect
                _redirect_saved_fd = None
            _redirect_saved_stdout = sys.stdout
            sys.stdout = sys.stderr
        _redirect_depth += 1
    try:
        yield
    finally:
        with _redirect_lock:
            _redirect_depth -= 1
            if _redirect_depth == 0:
                sys.stdout = _redirect_saved_stdout
                _redirect_saved_stdout = None
                if _redirect_saved_fd is not None:
                    _flush_c_stdio()
                    os.dup2(_redirect_saved_fd, 1)
                    os.close(_redirect_saved_fd)
                    _redirect_saved_fd = None
