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
