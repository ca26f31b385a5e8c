"""The replay page: one self-contained HTML file that plays a saved run in a browser.

The page (template ``replay.html`` and script ``replay.js``, package data beside this
module) draws the scene on a canvas with play/pause, a time slider, a speed control,
toggles for the range circles and trails, and the running A-metric curve.  Everything it
needs is inlined: CSS, script and the run's data as JSON, so the file works offline and
can be mailed or attached as it is.

The embedded data (:func:`replay_data`) holds positions only, rounded to
``decimals`` places: a 200-step run of 2 robots and 8 targets is about 50 KB.
"""

from __future__ import annotations

import html
import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.errors import UsageError
from cmommt.fileio import atomic_write
from cmommt.sim.result import RunResult
from cmommt.viz.animation import running_a_metric
from cmommt.viz.view import LENGTH_UNIT, choose_view, config_number

_PLACEHOLDER = re.compile(r"__REPLAY_(TITLE|DATA|JS)__")


def _flat(positions: np.ndarray, decimals: int) -> list[float]:
    """``(T+1, n, 4)`` states -> flat ``[x, y, x, y, ...]`` in step-major order."""
    xy = np.round(positions[..., :2], decimals).reshape(-1)
    if not np.isfinite(xy).all():
        raise UsageError("file: positions contain NaN or infinite values; cannot replay")
    return xy.tolist()


def replay_data(result: RunResult, decimals: int = 1) -> dict[str, Any]:
    """The JSON-ready data the page draws from.

    Keys: ``steps``, ``n_robots``, ``n_targets``, ``dt``, the ranges and ``work_radius``,
    ``full_area`` (whether the page opens on the whole work area, as the static figure
    would: :func:`~cmommt.viz.view.choose_view`), ``length_unit``,
    ``robots``/``targets`` (flat ``x, y`` lists, step-major), ``observed`` (one string
    of ``0``/``1`` per step, a character per target), ``fraction_observed`` and
    ``running_a_metric`` per step (the latter 0 at step 0, where it is undefined),
    ``a_metric``, ``roles`` (per step and robot, or ``None``), ``title``, ``subtitle``
    and the run's ``config``.
    """
    cfg = result.config
    R1, R2, R3 = (config_number(cfg, k, d) for k, d in (
        ("observation_range", 2600.0), ("sensing_range", 3000.0),
        ("communication_range", 5000.0)))
    Rw = config_number(cfg, "work_radius", float("nan"))
    if not np.isfinite(Rw):
        # Old or foreign files without a work radius: enclose every position.
        Rw = float(np.max(np.abs(np.concatenate([result.robots[..., :2].ravel(),
                                                 result.targets[..., :2].ravel()])))) or 1.0
    running = running_a_metric(result.observed)
    running[0] = 0.0
    # The page opens on the view the static figure would choose; the checkbox toggles it.
    full_area = not choose_view(result).cropped
    roles = None
    if result.roles is not None and result.roles.size and (result.roles != "").any():
        roles = [[str(s) for s in row] for row in result.roles]
    controller = str(cfg.get("controller", "?"))
    return {
        "steps": result.steps, "n_robots": result.n_robots, "n_targets": result.n_targets,
        "dt": config_number(cfg, "dt", 1.0),
        "observation_range": R1, "sensing_range": R2, "communication_range": R3,
        "work_radius": Rw, "full_area": bool(full_area), "length_unit": LENGTH_UNIT,
        "robots": _flat(result.robots, decimals),
        "targets": _flat(result.targets, decimals),
        "observed": ["".join("1" if o else "0" for o in row) for row in result.observed],
        "fraction_observed": np.round(result.observed_fraction(), 6).tolist(),
        "running_a_metric": np.round(running, 6).tolist(),
        "a_metric": float(result.a_metric),
        "roles": roles,
        "title": f"{controller}: {result.n_robots} robots, {result.n_targets} targets, "
                 f"{result.steps} steps",
        "subtitle": f"R_work = {Rw:g}, R1/R2/R3 = {R1:g}/{R2:g}/{R3:g} [{LENGTH_UNIT}], "
                    f"dt = {config_number(cfg, 'dt', 1.0):g} s, seed {cfg.get('seed', '?')}, "
                    f"A-metric of the whole run {result.a_metric:.3f}",
        "config": cfg,
    }


def _script_safe_json(data: Any) -> str:
    """JSON that cannot end the ``<script>`` element it sits in.

    ``<``, ``>`` and ``&`` occur in JSON only inside strings, where ``\\u003c`` etc.
    decode to the same text; non-ASCII is escaped by ``json.dumps`` already.
    """
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _package_text(name: str) -> str:
    return resources.files("cmommt.viz").joinpath(name).read_text(encoding="utf-8")


def render_replay(result: RunResult, decimals: int = 1) -> str:
    """The complete replay page for ``result`` as a string."""
    data = replay_data(result, decimals)
    script = _package_text("replay.js")
    if "</script" in script.lower():  # would end the inline script early
        raise RuntimeError("replay.js must not contain '</script'")
    values = {"TITLE": html.escape(data["title"]), "DATA": _script_safe_json(data),
              "JS": script}
    # One pass, so text substituted for one placeholder is never scanned for another.
    return _PLACEHOLDER.sub(lambda m: values[m.group(1)], _package_text("replay.html"))


def write_replay(result: RunResult, path: str | Path, decimals: int = 1) -> Path:
    """Write the replay page of ``result`` to ``path`` atomically."""
    page = render_replay(result, decimals)

    def write(tmp: str) -> None:
        Path(tmp).write_text(page, encoding="utf-8")

    return atomic_write(path, write, suffix=".html")
