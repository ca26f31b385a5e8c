"""Writing files so that a failure leaves nothing half-written.

Every file the package writes (trajectory files, plots, replay pages, tables, reports)
goes through :func:`atomic_write`; commands that run for long first call
:func:`check_writable` so that an unwritable destination fails before the work, as one
:class:`~cmommt.errors.UsageError` line naming the flag.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from cmommt.errors import UsageError


def _folder_error(folder: Path, exc: OSError, field: str) -> UsageError:
    # mkstemp reports ENOENT both for a missing folder and for pseudo file systems that
    # refuse new files (/proc); only the first is "does not exist".
    if isinstance(exc, FileNotFoundError) and not folder.exists():
        return UsageError(f"{field}: folder does not exist: {folder}")
    reason = exc.strerror or type(exc).__name__
    if isinstance(exc, FileNotFoundError):
        reason = "cannot create files there"
    return UsageError(f"{field}: cannot write to {folder}: {reason}")


def _target_error(path: Path, field: str) -> UsageError | None:
    """An existing directory where the file should go cannot be replaced by it."""
    try:
        is_dir = path.is_dir()
    except OSError as exc:  # e.g. a name too long for the file system
        return UsageError(f"{field}: cannot write {_clip(str(path))}: {exc.strerror}")
    if is_dir:
        return UsageError(f"{field}: {path} is a directory; give a file name")
    return None


def _clip(text: str, width: int = 60) -> str:
    return text if len(text) <= width else f"{text[:width // 2]}...{text[-width // 2:]}"


def _checked_folder(path: Path, field: str) -> Path:
    """The folder a file at ``path`` goes into, after the checks both writers share."""
    bad = _target_error(path, field)
    if bad is not None:
        raise bad
    return path.parent if str(path.parent) else Path(".")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable[[str], object], suffix: str = "",
                 field: str = "out") -> Path:
    """Write a file through ``write(tmp_path)`` to a temporary name, then rename it.

    An interrupted write never leaves a truncated file at ``path``, nor the temporary
    file.  Errors creating the temporary file (missing folder, read-only location) or a
    directory at ``path`` are raised as :class:`UsageError` (naming ``field``) before any
    work is written.  The file gets the mode a plain ``open()`` would give it.
    """
    path = Path(path)
    folder = _checked_folder(path, field)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or ".tmp", dir=folder)
    except OSError as exc:
        raise _folder_error(folder, exc, field) from None
    os.close(fd)
    try:
        write(tmp)
        # mkstemp creates 0600, which made shared plots and replay pages unreadable to others.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def check_writable(path: str | Path, field: str = "out") -> None:
    """Fail early, before a long run, if ``path`` cannot be written (see :func:`atomic_write`)."""
    path = Path(path)
    folder = _checked_folder(path, field)
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=f".{path.name}.probe."):
            pass
    except OSError as exc:
        raise _folder_error(folder, exc, field) from None


def progress_wanted(enabled: bool = True) -> bool:
    """Whether to draw a progress bar: asked for, and standard error is a terminal.

    The one rule for every bar (``run``, ``experiment``, ``train``, the bounds): redirected
    to a file or a pipe, a bar's redraws would be log lines.
    """
    import sys

    try:
        return bool(enabled) and sys.stderr.isatty()
    except (AttributeError, ValueError):  # closed or replaced by an object without it
        return False
