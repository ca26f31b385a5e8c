"""What a PNG figure says about itself: the runs it draws and the text it prints.

A PNG written by :func:`cmommt.viz.save_run_plot` or :func:`cmommt.viz.save_frame` (and
the replay-page screenshot of ``benchmarks/screenshot_replay.py``) carries two PNG text
chunks:

``cmommt-runs``
    JSON list of the drawn runs' configurations (every scenario field, the controller
    and its parameters; the package version left out so that a figure's bytes do not
    change with every commit);
``cmommt-text``
    JSON list of every string the figure prints (titles, legend, tick labels, status
    box), in the order the figure holds them.

So a committed figure can be checked against what its command gives today without
reading pixels: rerun each configuration, redraw, and compare the strings
(:func:`same_text`; ``tests/viz/test_committed_figures.py``).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

RUNS_KEY = "cmommt-runs"
TEXT_KEY = "cmommt-text"
#: Configuration keys that describe the software, not the run.
_NOT_THE_RUN = ("cmommt_version",)
_NUMBER = re.compile(r"[-+\u2212]?\d+(?:\.(\d+))?(?:[eE][-+]?\d+)?")


def run_identity(config: Mapping[str, Any]) -> dict[str, Any]:
    """A run's configuration without the software version: what makes it that run.

    Its scenario fields are written out in full, so a configuration recorded before a
    scenario setting existed (which reads as that setting's default) is the same run as
    one that records the default.
    """
    from cmommt.config import Scenario
    from cmommt.errors import ConfigError

    out = {k: v for k, v in config.items() if k not in _NOT_THE_RUN}
    names = Scenario.field_names()
    try:
        scenario = Scenario.from_dict({k: v for k, v in out.items() if k in names})
    except ConfigError:
        return out
    out.update(json.loads(json.dumps(scenario.to_dict())))
    return out


def figure_texts(fig: Any) -> list[str]:
    """Every visible, non-empty string of a drawn matplotlib figure, in artist order.

    The figure must have been drawn (tick labels exist only after a draw).
    """
    from matplotlib.text import Text

    return [t.get_text() for t in fig.findobj(Text)
            if t.get_visible() and t.get_text().strip()]


def png_text(configs: Iterable[Mapping[str, Any]], texts: Sequence[str]) -> dict[str, str]:
    """The two text chunks (see the module docstring) as ``{key: value}``."""
    return {RUNS_KEY: json.dumps([run_identity(c) for c in configs], sort_keys=True),
            TEXT_KEY: json.dumps(list(texts), ensure_ascii=False)}


def read_png_text(path: str | Path) -> tuple[list[dict[str, Any]], list[str]]:
    """The runs and texts a PNG carries; ``ValueError`` naming the file if it has none."""
    from PIL import Image

    with Image.open(path) as im:
        chunks = dict(getattr(im, "text", {}))
    if RUNS_KEY not in chunks or TEXT_KEY not in chunks:
        raise ValueError(f"{path}: no {RUNS_KEY}/{TEXT_KEY} text chunks (made by an older "
                         "version; regenerate it with the command that documents it)")
    return ([run_identity(c) for c in json.loads(chunks[RUNS_KEY])],
            json.loads(chunks[TEXT_KEY]))


def same_text(printed: str, today: str) -> bool:
    """Whether two printed strings agree: same words, numbers within one printed unit.

    The non-numeric parts must be equal; each number may differ by at most one unit in
    the last digit printed (``0.522`` against ``0.523`` passes, against ``0.524`` not),
    the tolerance of a value that sits on a rounding boundary.
    """
    if _NUMBER.sub("#", printed) != _NUMBER.sub("#", today):
        return False
    for a, b in zip(_NUMBER.finditer(printed), _NUMBER.finditer(today)):
        decimals = max(len(a.group(1) or ""), len(b.group(1) or ""))
        x, y = (float(m.group(0).replace("\u2212", "-")) for m in (a, b))
        if abs(x - y) > 10.0 ** -decimals * (1 + 1e-9):
            return False
    return True


__all__ = ["RUNS_KEY", "TEXT_KEY", "figure_texts", "png_text", "read_png_text",
           "run_identity", "same_text"]
