"""``cmommt animate`` and :mod:`cmommt.viz.animation`."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from cmommt.errors import UsageError
from cmommt.sim.result import RunResult
from cmommt.viz.animation import (AnimationOptions, animate_run, ffmpeg_available,
                                  frame_steps, running_a_metric)

#: Steps of the ``run_file`` fixture (conftest.py).
STEPS = 12


def test_frame_steps_keep_the_last_state():
    assert frame_steps(10, 1) == list(range(11))
    assert frame_steps(10, 4) == [0, 4, 8, 10]
    assert frame_steps(10, 5) == [0, 5, 10]
    assert frame_steps(3, 50) == [0, 3]


def test_running_a_metric_ends_at_the_a_metric(run_file):
    res = RunResult.load(run_file)
    a = running_a_metric(res.observed)
    assert np.isnan(a[0])
    assert a[-1] == pytest.approx(res.a_metric, abs=1e-12)
    assert a[1] == res.observed[1].mean()


@pytest.mark.parametrize("every, frames", [(1, STEPS + 1), (5, 4)])
def test_gif_has_one_frame_per_drawn_step(cli, run_file, tmp_path, every, frames):
    out = tmp_path / "run.gif"
    status, stdout, err = cli("animate", run_file, "-o", out, "--every", every, "--fps", 20,
                              "--trail", 3, "--dpi", 40)
    assert status == 0, err
    assert stdout.strip() == str(out)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == frames
        assert im.size == (320, 240)  # FRAME_SIZE, 8 x 6 inches, at 40 dpi
        assert im.info["duration"] == 50
    # Written through a temporary name: nothing else is left in the folder.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]


def test_frames_differ_as_the_run_moves(run_file, tmp_path):
    out = tmp_path / "run.gif"
    animate_run(RunResult.load(run_file), out, AnimationOptions(dpi=40))
    with Image.open(out) as im:
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert (first != last).any()


def test_png_frame(cli, run_file, tmp_path):
    out = tmp_path / "frame.png"
    status, _, err = cli("animate", run_file, "-o", out, "--frame", 4, "--dpi", 50)
    assert status == 0, err
    with Image.open(out) as im:
        assert im.size == (400, 300)


@pytest.mark.skipif(not ffmpeg_available(), reason="ffmpeg not on PATH")
def test_mp4_with_ffmpeg(cli, run_file, tmp_path):
    out = tmp_path / "run.mp4"
    status, _, err = cli("animate", run_file, "-o", out, "--dpi", 40)
    assert status == 0, err
    assert out.stat().st_size > 0 and out.read_bytes()[4:8] == b"ftyp"


def _one_line_error(status, err, *needles):
    assert status == 2
    assert len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err


def test_mp4_without_ffmpeg_is_one_line(cli, run_file, tmp_path, monkeypatch):
    import matplotlib

    monkeypatch.setitem(matplotlib.rcParams, "animation.ffmpeg_path", "no-such-ffmpeg-binary")
    status, _, err = cli("animate", run_file, "-o", tmp_path / "run.mp4")
    _one_line_error(status, err, "ffmpeg", ".gif")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("make_bad, needle", [
    (lambda p: p.write_bytes(b"not a zip"), "not a readable .npz"),
    (lambda p: None, "not found"),
    (lambda p: np.savez(p, robots=np.zeros((3, 2, 4))), "lacks required array"),
])
def test_bad_input_file_is_one_line(cli, tmp_path, make_bad, needle):
    bad = tmp_path / "bad.npz"
    make_bad(bad)
    status, _, err = cli("animate", bad, "-o", tmp_path / "x.gif")
    _one_line_error(status, err, needle)
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("argv, needle", [
    (["-o", "{tmp}/x.avi"], "unsupported file type"),
    (["-o", "{tmp}/x.gif", "--every", "0"], "--every"),
    (["-o", "{tmp}/x.gif", "--fps", "-1"], "--fps"),
    (["-o", "{tmp}/x.gif", "--trail", "x"], "--trail"),
    (["-o", "{tmp}/x.gif", "--frame", "3"], "--frame selects"),
    (["-o", "{tmp}/x.png", "--frame", "999"], "frame: must be a step"),
    (["-o", "{tmp}/missing-folder/x.gif"], "folder does not exist"),
])
def test_bad_options_are_one_line(cli, run_file, tmp_path, argv, needle):
    status, _, err = cli("animate", run_file, *[a.format(tmp=tmp_path) for a in argv])
    _one_line_error(status, err, needle)


def test_options_are_validated():
    with pytest.raises(UsageError, match="every"):
        AnimationOptions(every=0)
    with pytest.raises(UsageError, match="fps"):
        AnimationOptions(fps=float("nan"))


def test_progress_covers_drawing_and_the_gif_encoding(run_file, tmp_path):
    calls = []
    steps = animate_run(RunResult.load(run_file), tmp_path / "run.gif",
                        AnimationOptions(dpi=40), progress=lambda k, n: calls.append((k, n)))
    total = 2 * len(steps)  # a GIF is encoded after all frames are drawn
    assert {n for _, n in calls} == {total}
    done = [k for k, _ in calls]
    assert done == sorted(done) and done[0] == 1 and done[-1] == total
    assert len(steps) in done  # drawing ends half-way


def test_progress_bar_on_a_terminal_only(tmp_path):
    """Under a pseudo-terminal `cmommt animate` draws a rich bar; on a pipe it stays quiet."""
    import os
    import pty
    import subprocess
    import sys

    run = tmp_path / "long.npz"
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    # Long enough to outlast the bar's 2 s delay (drawing plus GIF encoding).
    simulate(Scenario(n_robots=2, n_targets=5, steps=90, seed=1), make_controller("random")).save(run)
    argv = [sys.executable, "-m", "cmommt", "animate", str(run), "-o", str(tmp_path / "a.gif"),
            "--dpi", "60"]
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    assert proc.wait(timeout=120) == 0
    os.close(master)
    assert b"animating" in b"".join(chunks)
    piped = subprocess.run(argv, capture_output=True, timeout=120)  # the same, on a pipe
    assert piped.returncode == 0 and piped.stderr == b""


@pytest.mark.parametrize("command, suffix", [("animate", "x.png"), ("animate", "x.gif"),
                                             ("plot", "x.png")])
@pytest.mark.parametrize("dpi", ["9", "1201", "100000"])
def test_dpi_is_capped_alike_for_every_figure_command(command, suffix, dpi, tmp_path,
                                                      capsys, monkeypatch):
    """One resolution range (cmommt.viz.view.MIN_DPI, MAX_DPI) for plot and animate: a
    huge --dpi is one line and exit 2, not a MemoryError."""
    from cmommt.cli.main import main
    from cmommt.viz.view import MAX_DPI, MIN_DPI

    run = tmp_path / "r.npz"
    assert main(["run", "--controller", "random", "--steps", "3", "--out", str(run),
                 "--no-progress"]) == 0
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main([command, str(run), "-o", suffix, "--dpi", dpi])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert f"argument --dpi: must be in [{MIN_DPI}, {MAX_DPI}], got {dpi}" in err[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]


@pytest.mark.parametrize("dpi", [5, 5000])
def test_python_api_checks_dpi_too(dpi, tmp_path):
    from cmommt.errors import ConfigError
    from cmommt.viz import AnimationOptions, save_run_plot
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.errors import UsageError
    from cmommt.sim.simulator import simulate

    result = simulate(Scenario(n_robots=1, n_targets=1, steps=2), make_controller("random"))
    with pytest.raises(ConfigError, match="dpi: must be an integer in"):
        save_run_plot(result, tmp_path / "x.png", dpi=dpi)
    with pytest.raises(UsageError, match="dpi: must be an integer in"):
        AnimationOptions(dpi=dpi)
    assert list(tmp_path.iterdir()) == []
