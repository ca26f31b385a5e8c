"""Wrong output suffixes and unreadable input files: one line naming the option, exit 2.

Suffixes are checked before any work: a run of a million steps with a bad ``--plot``
returns at once and writes nothing.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cmommt.cli.main import main

CLI = [sys.executable, "-m", "cmommt"]


@pytest.fixture(scope="module")
def run_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "run.npz"
    assert main(["run", "--controller", "random", "--steps", "5", "--out", str(out),
                 "--no-progress"]) == 0
    return out


def one_line_exit_2(args: list[str], cwd: Path, needle: str, stdin: bytes | None = None) -> None:
    before = sorted(p.name for p in cwd.iterdir())
    t0 = time.perf_counter()
    p = subprocess.run([*CLI, *args], capture_output=True, cwd=cwd, input=stdin, timeout=120)
    err = p.stderr.decode()
    assert p.returncode == 2, (p.returncode, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    assert time.perf_counter() - t0 < 30  # no run of 10^6 steps happened
    assert sorted(p.name for p in cwd.iterdir()) == before  # nothing written


@pytest.mark.parametrize("args, needle", [
    (["plot", "{run}", "-o", "out.xyz"], "output: unsupported file type '.xyz'"),
    (["plot", "{run}", "-o", "noext"], "output: unsupported file type '(none)'"),
    (["run", "--steps", "1000000", "--plot", "out.xyz"], "plot: unsupported file type '.xyz'"),
    (["run", "--steps", "1000000", "--out", "out.txt"], "out: unsupported file type '.txt'"),
    (["animate", "{run}", "-o", "out.xyz"], "output: unsupported file type '.xyz'"),
    (["replay", "{run}", "-o", "out.txt"], "output: unsupported file type '.txt'"),
    (["results", "store.sqlite", "--csv", "points.txt"], "csv: unsupported file type '.txt'"),
], ids=["plot", "plot-noext", "run-plot", "run-out", "animate", "replay", "results-csv"])
def test_output_suffix_is_checked_first(args: list[str], needle: str, run_file: Path,
                                        tmp_path: Path) -> None:
    args = [a.replace("{run}", str(run_file)) for a in args]
    one_line_exit_2(args, tmp_path, needle)


def test_plot_accepts_every_listed_format(run_file: Path, tmp_path: Path) -> None:
    for name in ("a.pdf", "b.svg", "c.PNG"):
        assert main(["plot", str(run_file), "-o", str(tmp_path / name)]) == 0
    assert (tmp_path / "a.pdf").read_bytes()[:4] == b"%PDF"


@pytest.fixture
def garbage(tmp_path: Path) -> Path:
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "latin1.toml").write_bytes(b'[scenario]\nn_robots = 2 # caf\xe9\n')
    (folder / "bad.npz").write_bytes(b"\xff\xfe not a zip")
    (folder / "bad.sqlite").write_bytes(b"\xff\xfe not sqlite" * 100)
    (folder / "adir").mkdir()
    return folder


@pytest.mark.parametrize("args, needle", [
    (["run", "--config", "{in}/latin1.toml"], "config: {in}/latin1.toml is not UTF-8 text"),
    (["run", "--config", "{in}/adir"], "config: cannot read"),
    (["plot", "{in}/bad.npz", "-o", "x.png"], "file: {in}/bad.npz is not a readable .npz"),
    (["animate", "{in}/bad.npz", "-o", "x.gif"], "file: {in}/bad.npz is not a readable .npz"),
    (["replay", "{in}/bad.npz", "-o", "x.html"], "file: {in}/bad.npz is not a readable .npz"),
    (["results", "{in}/bad.sqlite"], "db: {in}/bad.sqlite is not a cmommt results store"),
    (["results", "{in}/adir"], "db: no such store"),
    (["experiment", "fig3", "--db", "{in}/bad.sqlite", "--dry-run"], "is not a cmommt results"),
    (["solve", "{in}/adir"], "file: cannot read"),
], ids=["toml-latin1", "toml-dir", "plot-npz", "animate-npz", "replay-npz", "results-db",
        "results-dir", "experiment-db", "solve-dir"])
def test_unreadable_inputs(args: list[str], needle: str, garbage: Path, tmp_path: Path) -> None:
    args = [a.replace("{in}", str(garbage)) for a in args]
    one_line_exit_2(args, tmp_path, needle.replace("{in}", str(garbage)))


def test_solve_answers_a_non_utf8_line_with_an_error_and_the_others_normally(
        tmp_path: Path) -> None:
    good = json.dumps({"robots": [[0, 0, 0, 0]], "targets": [[2000, 0, 50, 0]], "horizon": 2})
    data = (good + "\n" + '{"robots": "caf\xe9"}'.encode("latin-1").decode("latin-1") + "\n"
            + good + "\n").encode("latin-1")
    for source, stdin in (("-", data), (str(tmp_path / "r.jsonl"), None)):
        (tmp_path / "r.jsonl").write_bytes(data)
        p = subprocess.run([*CLI, "solve", source], capture_output=True, input=stdin,
                           timeout=120)
        assert p.returncode == 2 and p.stderr == b""
        answers = [json.loads(line) for line in p.stdout.decode().splitlines()]
        assert [a["status"] for a in answers] == ["optimal", "error", "optimal"]
        assert answers[1] == {"status": "error", "line": 2,
                              "message": "line 2: json: not UTF-8 text (byte 0xe9 at column 16)"}


def test_solve_reads_a_file_with_a_byte_order_mark(tmp_path: Path) -> None:
    req = json.dumps({"robots": [[0, 0, 0, 0]], "targets": [[2000, 0, 50, 0]], "horizon": 1})
    (tmp_path / "r.jsonl").write_bytes(b"\xef\xbb\xbf" + req.encode() + b"\n")
    p = subprocess.run([*CLI, "solve", str(tmp_path / "r.jsonl")], capture_output=True,
                       timeout=120)
    assert p.returncode == 0 and json.loads(p.stdout)["status"] == "optimal"


def _damaged(run_file: Path, folder: Path, name: str, change) -> Path:
    """A copy of ``run_file`` with its arrays changed by ``change(arrays)``."""
    with np.load(run_file) as d:
        arrays = {k: d[k] for k in d.files}
    change(arrays)
    out = folder / f"{name}.npz"
    np.savez(out, **arrays)
    return out


def _set(key, index, value):
    def change(a):
        arr = a[key].astype(float) if a[key].dtype.kind in "iu" else a[key].copy()
        arr[index] = value
        a[key] = arr
    return change


def _config(**changes):
    def change(a):
        cfg = json.loads(str(a["config"]))
        cfg.update(changes)
        a["config"] = np.array(json.dumps(cfg))  # json writes NaN as NaN, as Python reads it
    return change


def _put(key, value):
    def change(a):
        a[key] = np.asarray(value)
    return change


# Every kind of damage a reader of a trajectory file met; each must be one line naming
# the array or field, from every reader (plot, animate, replay, bound), checked once in
# RunResult.load.
DAMAGE = {
    "robots-nan": (_set("robots", (2, 0, 0), float("nan")), "robots: must be finite"),
    "robots-inf": (_set("robots", (1, 0, 3), float("inf")), "robots: must be finite"),
    "targets-nan": (_set("targets", (0, 1, 1), float("nan")), "targets: must be finite"),
    "accel-nan": (_set("accelerations", (0, 0, 0), float("nan")),
                  "accelerations: must be finite"),
    "robots-str": (lambda a: a.update(robots=a["robots"].astype(str)),
                   "robots: expected numbers"),
    "a-metric-nan": (_put("a_metric", float("nan")), "a_metric: must be in [0, 1]"),
    "a-metric-2": (_put("a_metric", 2.0), "a_metric: must be in [0, 1]"),
    "a-metric-vector": (_put("a_metric", [0.5, 0.5]), "a_metric: expected a number"),
    "R1-nan": (_config(observation_range=float("nan")), "config.observation_range"),
    "R1-negative": (_config(observation_range=-5.0), "config.observation_range"),
    "work-radius-str": (_config(work_radius="big"), "config.work_radius"),
    "dt-zero": (_config(dt=0.0), "config.dt"),
    "roles-shape": (_put("roles", [["mpc"]]), "roles: expected str shape (5, 2)"),
    "solve-times-negative": (_put("solve_times", -np.ones((5, 2))), "solve_times: must be"),
    "solve-times-shape": (_put("solve_times", np.zeros(3)), "solve_times: expected float"),
    "commanded-nan": (_put("commanded_accelerations", np.full((5, 2, 2), np.nan)),
                      "commanded_accelerations: must be finite"),
    "deadline-int": (_put("deadline_missed", np.zeros((5, 2), dtype=int)),
                     "deadline_missed: expected bool"),
    "a-bound-3": (_put("a_bound", 3.0), "a_bound: must be in [0, 1]"),
    "covered-too-many": (_put("covered_bound", np.full(6, 99)), "covered_bound: counts"),
}


@pytest.fixture(scope="module")
def two_robot_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run2") / "run.npz"
    assert main(["run", "--controller", "random", "--robots", "2", "--steps", "5",
                 "--out", str(out), "--no-progress"]) == 0
    return out


@pytest.mark.parametrize("damage", sorted(DAMAGE))
@pytest.mark.parametrize("command", [["plot", "-o", "x.png"], ["animate", "-o", "x.gif"],
                                     ["replay", "-o", "x.html"], ["bound"]],
                         ids=["plot", "animate", "replay", "bound"])
def test_damaged_trajectory_file_is_one_line_from_every_reader(
        damage: str, command: list[str], two_robot_run: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    change, needle = DAMAGE[damage]
    src = tmp_path / "in"
    src.mkdir()
    bad = _damaged(two_robot_run, src, damage, change)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main([command[0], str(bad), *command[1:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert list(work.iterdir()) == []
