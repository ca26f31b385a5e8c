"""The committed figures of a run show what their documented commands give today.

Each PNG in ``docs/img`` that draws a run carries the run's configuration and the text
it prints (:mod:`cmommt.viz.provenance`).  Here the documented commands are run again
into a temporary directory and every printed string of today's figure is compared with
the committed one: same words, numbers within one unit of the last printed digit
(:func:`cmommt.viz.provenance.same_text`).  A figure regenerated from another run, or a
run that changed, fails here; so does a figure made before it carried its text.  The
replay page's screenshot needs a browser to remake, so its recorded page texts are
compared with what the page shows for today's run (:func:`cmommt.viz.replay.replay_data`).
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shlex
from functools import cache
from pathlib import Path

import pytest

from cmommt.cli.main import main
from cmommt.viz.provenance import read_png_text, run_identity, same_text

REPO = Path(__file__).resolve().parents[2]
#: ``time_limit=30`` keeps a loaded machine from cutting a solve short (the run stays
#: the documented one bit for bit); the README's figure commands use it too.
DEMO = ("run --controller mpc-coop --robots 3 --targets 12 --work-radius 30000 --seed 1 "
        "--param time_limit=30")
MPC = ("run --controller mpc --robots 3 --targets 12 --work-radius 30000 --seed 1 "
       "--param time_limit=30")
#: figure -> (document that shows it, the run command, the figure's own command)
FIGURES = {
    "run_plot.png": ("README.md", DEMO, "plot run.npz -o docs/img/run_plot.png --dpi 100"),
    "animation_frame.png": ("README.md", DEMO,
                            "animate run.npz -o docs/img/animation_frame.png --frame 120"),
    "run_plot_mpc.png": ("docs/mpc.md", MPC,
                         "plot run.npz -o docs/img/run_plot_mpc.png --dpi 100"),
}


def _cli(line: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([*shlex.split(line), "--no-progress"] if line.startswith("run ")
                    else shlex.split(line)) == 0
    return out.getvalue()


@cache
def _run_file(run_line: str, folder: str) -> Path:
    path = Path(folder) / f"run_{abs(hash(run_line))}.npz"
    _cli(f"{run_line} --out {path}")
    return path


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return str(tmp_path_factory.mktemp("figures"))


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_committed_figure_prints_what_its_command_gives_today(name, folder):
    doc, run_line, figure_line = FIGURES[name]
    text = (REPO / doc).read_text(encoding="utf-8")
    # The test's commands are the documented ones (in the doc, flags in this order).
    assert f"cmommt {figure_line}" in text, f"{doc} no longer documents `{figure_line}`"
    documented_run = run_line.replace(" --param time_limit=30", "")
    assert f"cmommt {documented_run}" in text, f"{doc} no longer documents `{run_line}`"

    runs, printed = read_png_text(REPO / "docs" / "img" / name)
    run = _run_file(run_line, folder)
    fresh = Path(folder) / name
    _cli(figure_line.replace("run.npz", str(run)).replace(f"docs/img/{name}", str(fresh)))
    runs_today, printed_today = read_png_text(fresh)
    assert runs == runs_today, f"docs/img/{name} draws another run than `{run_line}`"
    assert len(printed) == len(printed_today), (printed, printed_today)
    for old, new in zip(printed, printed_today):
        assert same_text(old, new), f"docs/img/{name} prints {old!r}, today {new!r}"


def test_committed_replay_screenshot_shows_todays_run(folder):
    from cmommt.sim.result import RunResult
    from cmommt.viz.replay import replay_data

    doc = (REPO / "docs" / "replay.md").read_text(encoding="utf-8")
    assert "benchmarks.screenshot_replay run.html docs/img/replay_page.png --step 120" in doc
    runs, shown = read_png_text(REPO / "docs" / "img" / "replay_page.png")
    result = RunResult.load(_run_file(DEMO, folder))
    data = replay_data(result)
    assert runs == [run_identity(json.loads(json.dumps(data["config"])))]
    step = 120
    today = {"step": str(step), "steps": str(result.steps), "time": f"{step * data['dt']:g}",
             "observed": str(data["observed"][step].count("1")),
             "n-targets": str(result.n_targets),
             "ametric": f"{data['running_a_metric'][step]:.3f}",
             "ametric-final": f"{data['a_metric']:.3f}"}
    recorded = dict(re.match(r"#([\w-]+)=(.*)", s, re.S).groups() for s in shown)
    assert set(recorded) == set(today)
    for key, value in today.items():
        assert same_text(recorded[key], value), f"replay_page.png #{key}: {recorded[key]!r}, " \
                                                f"today {value!r}"


def test_readme_demo_numbers_are_todays(folder):
    """The README's sentence on what one seed shows quotes the demo's three A-metrics."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    demo = re.search(r"&& cmommt (run [^\n]*--baseline acmommt --bound)", readme)
    assert demo, "the README demo no longer runs with --baseline acmommt --bound"
    line = re.sub(r" --(out|plot) \S+", "", demo.group(1))
    s = json.loads(_cli(f"{line} --param time_limit=30 --json"))
    quoted = (f"(A = {s['a_metric']:.4f}) is below A-CMOMMT ({s['a_baseline']:.4f}; "
              f"bound {s['a_bound']:.4f})")
    assert quoted in " ".join(readme.split()), f"README should say {quoted!r}"


@pytest.mark.parametrize("chunks", [{}, {"cmommt-runs": "[]"}])
def test_a_figure_without_its_text_is_reported(tmp_path, chunks):
    from PIL import Image
    from PIL.PngImagePlugin import PngInfo

    info = PngInfo()
    for k, v in chunks.items():
        info.add_text(k, v)
    Image.new("RGB", (4, 4)).save(tmp_path / "x.png", pnginfo=info)
    with pytest.raises(ValueError, match="x.png: no cmommt-runs/cmommt-text"):
        read_png_text(tmp_path / "x.png")


@pytest.mark.parametrize("printed, today, same", [
    ("A = 0.522", "A = 0.522", True),
    ("A = 0.522", "A = 0.523", True),      # one unit in the last digit
    ("A = 0.522", "A = 0.524", False),
    ("A = 0.522", "A = 0.5220", True),
    ("A = 0.526", "B = 0.526", False),
    ("\u221220000", "\u221220000", True),
    ("\u221220000", "20000", False),
    ("step 120 of 200", "step 121 of 200", True),
    ("step 120 of 200", "step 122 of 200", False),
])
def test_same_text(printed, today, same):
    assert same_text(printed, today) is same
