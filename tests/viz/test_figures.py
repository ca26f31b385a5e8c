"""What a reader of the run figures needs: every mark in the legend, units on the axes,
tick labels apart, the whole work area (or a view that says it is cropped), and frames
that show only what is true at their step."""

from __future__ import annotations

from itertools import combinations

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.text import Text  # noqa: E402

from cmommt.config import Scenario  # noqa: E402
from cmommt.controllers import make_controller  # noqa: E402
from cmommt.sim.result import RunResult  # noqa: E402
from cmommt.sim.simulator import simulate  # noqa: E402
from cmommt.viz.animation import AnimationOptions, Scene, running_a_metric  # noqa: E402
from cmommt.viz.plot import plot_run, plot_runs, run_legend_handles  # noqa: E402
from cmommt.viz.replay import replay_data  # noqa: E402
from cmommt.viz.view import CROP_BELOW, LENGTH_UNIT, choose_view  # noqa: E402


def _run(steps: int, work_radius: float, n_robots: int = 2, n_targets: int = 6,
         controller: str = "acmommt", seed: int = 1) -> RunResult:
    sc = Scenario(n_robots=n_robots, n_targets=n_targets, steps=steps, seed=seed,
                  work_radius=work_radius)
    return simulate(sc, make_controller(controller))


@pytest.fixture(scope="module")
def wide_run() -> RunResult:
    """Spreads over most of a 20000-radius area: the whole area is shown."""
    return _run(200, 20000.0)


@pytest.fixture(scope="module")
def small_run() -> RunResult:
    """20 steps in a 50000-radius area: a whole-area view would be a dot, so cropped."""
    return _run(20, 50000.0)


def _texts(fig) -> list[Text]:
    """Every visible non-empty text of a drawn figure (ticks, labels, titles, legends)."""
    fig.canvas.draw()
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def _overlapping(texts: list[Text], renderer) -> list[tuple[str, str]]:
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts]
    return [(a, b) for (a, ba), (b, bb) in combinations(boxes, 2) if ba.overlaps(bb)]


def _axis_texts(fig) -> list[Text]:
    """Tick labels inside the view, axis labels and titles of every axes of ``fig``."""
    fig.canvas.draw()
    out: list[Text] = []
    for ax in fig.axes:
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            for tick in axis.get_major_ticks():
                if lo <= tick.get_loc() <= hi and tick.label1.get_visible() \
                        and tick.label1.get_text():
                    out.append(tick.label1)
            out.append(axis.label)
        out += [t for t in (ax.title, ax._left_title, ax._right_title) if t.get_text()]
    return out


def test_legend_names_every_mark(wide_run):
    ax = plot_run(wide_run)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    text = "\n".join(labels)
    for needle in ("robot trajectory", "robot start", "robot at t = 200 s",
                   "R1 = 2600, observation range", "R2 = 3000, sensing range",
                   "R3 = 5000, communication range", "target trajectory", "target start",
                   "target at t = 200 s, observed", "target at t = 200 s, not observed",
                   "work area, R_work = 20000"):
        assert needle in text, (needle, labels)
    # Every marker and line style drawn has its legend entry.
    handles = ax.get_legend().legend_handles
    legend_markers = {h.get_marker() for h in handles if h.get_linestyle() == "None"}
    drawn_markers = {ln.get_marker() for ln in ax.lines if ln.get_linestyle() == "None"}
    assert drawn_markers <= legend_markers and {"s", "D", "x", "o"} <= legend_markers
    legend_styles = {h.get_linestyle() for h in handles if h.get_linestyle() != "None"}
    drawn_styles = {ln.get_linestyle() for ln in ax.lines if ln.get_linestyle() != "None"}
    drawn_styles |= {p.get_linestyle() for p in ax.patches}  # circles: "solid", "dashed", ...
    name = {"solid": "-", "dashed": "--", "dotted": ":"}
    assert {name.get(s, s) for s in drawn_styles} <= legend_styles
    # The legend stands outside the data.
    fig = ax.figure
    fig.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    matplotlib.pyplot.close(fig)


def test_legend_without_ranges_has_no_circles(wide_run):
    labels = [h.get_label() for h in run_legend_handles(wide_run, show_ranges=False)]
    assert not any(lab.startswith(("R1", "R2", "R3")) for lab in labels)


def test_axes_carry_units(wide_run):
    ax = plot_run(wide_run)
    assert ax.get_xlabel() == f"x [{LENGTH_UNIT}]" and ax.get_ylabel() == f"y [{LENGTH_UNIT}]"
    matplotlib.pyplot.close(ax.figure)


@pytest.mark.parametrize("radii", [(20000.0, 20000.0), (50000.0, 8000.0), (30000.0,)])
def test_tick_labels_and_titles_do_not_collide(radii):
    runs = [_run(200, r, n_robots=3, n_targets=6, seed=k) for k, r in enumerate(radii)]
    fig = plot_runs(runs, full_area=True)
    texts = _axis_texts(fig)
    assert len(texts) >= 8 * len(radii)
    assert not _overlapping(texts, fig.canvas.get_renderer())
    matplotlib.pyplot.close(fig)


def test_whole_area_unless_the_run_is_small(wide_run, small_run):
    view = choose_view(wide_run)
    assert not view.cropped and view.xlim[1] >= 20000.0 and view.xlim[0] <= -20000.0
    ax = plot_run(wide_run)
    assert "cropped" not in ax.get_title()
    matplotlib.pyplot.close(ax.figure)

    view = choose_view(small_run)
    assert view.cropped and 2 * view.half < CROP_BELOW * 2 * 1.05 * 50000.0
    ax = plot_run(small_run)
    assert "view cropped to the run" in ax.get_title() and "radius 50000" in ax.get_title()
    # Forced either way, and a forced fit of the wide run says it is cropped.
    assert not choose_view(small_run, full_area=True).cropped
    assert choose_view(wide_run, full_area=False).half < choose_view(wide_run).half
    matplotlib.pyplot.close(ax.figure)


def test_frames_show_no_later_state(wide_run):
    """No text of a frame gives the run's final A-metric; the running one is labelled."""
    final = f"{wide_run.a_metric:.3f}"
    a_run = running_a_metric(wide_run.observed)
    t = next(t for t in range(10, wide_run.steps) if f"{a_run[t]:.3f}" != final)
    scene = Scene(wide_run, AnimationOptions(dpi=40))
    scene.render(t)
    texts = [x.get_text() for x in _texts(scene.fig)]
    assert not any(final in x for x in texts), texts
    assert any(f"A over steps 1..{t}: {a_run[t]:.3f}" in x for x in texts)
    assert any(f"observed now: {int(wide_run.observed[t].sum())}/" in x for x in texts)
    assert scene.status(0).endswith("A: - (no step yet)")


def test_frame_legend_and_status_stay_off_the_scene(wide_run):
    scene = Scene(wide_run, AnimationOptions(dpi=50))
    scene.render(5)
    renderer = scene.canvas.get_renderer()
    scene_box = scene.ax.get_window_extent(renderer)
    fig_box = scene.fig.bbox
    legend = scene.fig.legends[0].get_window_extent(renderer)
    status = scene.label.get_window_extent(renderer)
    for box in (legend, status):
        assert box.x0 >= scene_box.x1 and box.x1 <= fig_box.x1 + 1  # right of it, in frame
    assert not legend.overlaps(status)
    labels = [t.get_text() for t in scene.fig.legends[0].get_texts()]
    assert any(lab.startswith("R1 = 2600") for lab in labels)
    assert any("trail (last 30 steps)" in lab for lab in labels)
    assert scene.ax.get_xlabel() == f"x [{LENGTH_UNIT}]"


def test_replay_page_opens_on_the_same_view(wide_run, small_run):
    assert replay_data(wide_run)["full_area"] is True
    assert replay_data(small_run)["full_area"] is False
    data = replay_data(wide_run)
    assert f"[{data['length_unit']}]" in data["subtitle"]
    assert "whole run" in data["subtitle"]


def test_cli_plot_draws_several_files_side_by_side(tmp_path, wide_run, small_run):
    from PIL import Image

    from cmommt.cli.main import main

    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    wide_run.save(a)
    small_run.save(b)
    one, two, fine = tmp_path / "one.png", tmp_path / "two.png", tmp_path / "fine.png"
    assert main(["plot", str(a), "-o", str(one), "--dpi", "40"]) == 0
    assert main(["plot", str(a), str(b), "-o", str(two), "--dpi", "40"]) == 0
    assert main(["plot", str(a), str(b), "-o", str(fine), "--dpi", "80"]) == 0
    with Image.open(one) as im1, Image.open(two) as im2, Image.open(fine) as im3:
        assert im2.size[0] > 1.3 * im1.size[0]  # two panels side by side
        assert im3.size[0] / im2.size[0] == pytest.approx(2.0, rel=0.05)  # --dpi


def test_view_is_validated():
    from cmommt.viz.view import View

    with pytest.raises(ValueError, match="half"):
        View((0.0, 0.0), 0.0, False)
    with pytest.raises(ValueError, match="half"):
        View((0.0, 0.0), float("nan"), False)
    assert np.allclose(View((1.0, 2.0), 3.0, False).xlim, (-2.0, 4.0))
