"""The package version, in a module of its own so that any layer can import it.

``cmommt/__init__.py`` re-exports it; modules inside the package import it from here, so
that no module depends on the package's ``__init__`` (which would sit above everything).
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

__version__ = "0.3.0"


def _git(top: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["git", "-C", str(top), *args], capture_output=True, text=True,
                          timeout=5, check=False)


@functools.lru_cache(maxsize=1)
def source_version() -> str:
    """``__version__``, with the git commit when cmommt runs from a checkout of its own
    repository (an editable install): ``0.1.0+g0123456789ab``, ``.dirty`` appended when
    files under ``src/`` differ from that commit.

    Stored runs and run files record it, so that a result names the code that made it
    even between releases.  Anything unexpected (no git, not a checkout, a checkout of
    another project) gives the plain version.
    """
    package = Path(__file__).resolve().parent
    try:
        top = _git(package, "rev-parse", "--show-toplevel")
        root = Path(top.stdout.strip())
        if top.returncode != 0 or (root / "src" / "cmommt").resolve() != package:
            return __version__
        head = _git(root, "rev-parse", "--short=12", "HEAD")
        if head.returncode != 0 or not head.stdout.strip():
            return __version__
        dirty = _git(root, "diff", "--quiet", "HEAD", "--", "src").returncode == 1
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+g{head.stdout.strip()}" + (".dirty" if dirty else "")
