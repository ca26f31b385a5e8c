"""Interruptions and unwritable outputs: nothing half-written, nothing lost silently.

* SIGINT during ``cmommt run`` exits 130 with one line, and leaves neither the output
  file nor a temporary file behind.
* SIGINT (as a terminal's Ctrl-C, to the whole process group) and SIGKILL during
  ``cmommt experiment ... --db X`` leave a consistent SQLite store that the same command
  then completes with exactly the grid's rows.
* An output location that cannot be written (under /proc or /sys, below a regular file, an
  existing directory, an empty name) is one line and exit 2 before the run starts.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cmommt.cli.main import main
from cmommt.experiments.store import stored_count

from .conftest import tried

CLI = [sys.executable, "-m", "cmommt"]


def _default_sigint() -> None:
    """In the child before exec: SIGINT as a terminal delivers it.  A test run started in
    the background by a non-interactive shell inherits SIGINT ignored, and a Python
    started with it ignored never raises KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def tiny_args(out: Path, *extra: str, runs: int) -> list[str]:
    """A random-baseline fig3 sweep: 2 teams x 2 radii x ``runs`` runs of 150 steps."""
    return ["experiment", "fig3", "--controllers", "random", "--robots", "1,2",
            "--work-radius", "1000,8000", "--runs", str(runs), "--steps", "150",
            "--out", str(out), "--no-progress", *extra]


def n_tiny(runs: int) -> int:
    return 2 * 2 * runs


def stored_rows(db: Path) -> list[tuple]:
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    try:
        return conn.execute("SELECT controller, n_robots, work_radius, run_index FROM runs"
                            ).fetchall()
    finally:
        conn.close()


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _wait_for(pred, timeout: float, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + timeout
    while not pred() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)


def _cpu_seconds(pid: int) -> float | None:
    """CPU time (user + system) a process has used, from /proc; None where there is none."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_until_running(proc: subprocess.Popen, cpu: float = 1.5, timeout: float = 60.0) -> None:
    """Wait until the child has used ``cpu`` seconds of CPU: more than its imports and
    setup take (a whole one-step run with its plot takes about 1.3 s), so it is inside
    the run however loaded the machine is.  Without /proc, a fixed 2.5 s."""
    if _cpu_seconds(proc.pid) is None:
        time.sleep(2.5)
        return
    _wait_for(lambda: (_cpu_seconds(proc.pid) or 0.0) >= cpu, timeout, proc)


@pytest.mark.parametrize("controller", ["acmommt", "mpc"])
def test_sigint_during_run_leaves_no_file(tmp_path: Path, controller: str) -> None:
    """For mpc the signal mostly lands inside a native HiGHS call."""
    out = tmp_path / "run.npz"
    proc = subprocess.Popen([*CLI, "run", "--controller", controller, "--steps", "1000000",
                             "--no-progress", "--out", str(out),
                             "--plot", str(tmp_path / "run.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)
    try:
        _wait_until_running(proc)  # imports done; the run is under way (it takes minutes)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert stderr.strip() == "cmommt run: interrupted", stderr
    assert stdout == ""
    assert _listing(tmp_path) == []  # no output, no .run.npz.* temporary, no probe file
    tried("interruption", f"SIGINT during cmommt run ({controller})")


def test_sigint_during_save_leaves_no_temp_file(tmp_path: Path, monkeypatch) -> None:
    """An interrupt inside the write itself (simulated) removes the temporary file."""
    import numpy as np

    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    res = simulate(Scenario(steps=3), make_controller("random"))

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        res.save(tmp_path / "x.npz")
    assert _listing(tmp_path) == []
    tried("interruption", "KeyboardInterrupt inside RunResult.save")


@pytest.mark.slow  # two real sweeps interrupted and rerun, 15 s of CPU each
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_signal_during_experiment_then_rerun_completes(tmp_path: Path, sig: int) -> None:
    out, db, runs = tmp_path / "out", tmp_path / "store" / "x.sqlite", 12
    db.parent.mkdir()
    args = [*CLI, *tiny_args(out, "--workers", "1", "--batch", "1", "--db", str(db), runs=runs)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_sigint)
    try:
        _wait_for(lambda: stored_count(db) >= 3, 60, proc)
        assert proc.poll() is None, "sweep finished before it could be interrupted"
        os.killpg(proc.pid, sig)  # the whole group, as Ctrl-C (or a machine crash) would
        _, stderr = proc.communicate(timeout=30)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if sig == signal.SIGINT:
        assert proc.returncode == 130, stderr
        assert "Traceback" not in stderr, stderr
    else:
        assert proc.returncode == -signal.SIGKILL
    partial = stored_count(db)
    assert 0 < partial < n_tiny(runs)
    conn = sqlite3.connect(db)
    try:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    finally:
        conn.close()
    done = subprocess.run(args, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    rows = stored_rows(db)
    assert len(rows) == n_tiny(runs)
    assert len(set(rows)) == len(rows)  # no run stored twice
    leftovers = [p for p in db.parent.iterdir() if p.name not in (db.name, f"{db.name}-wal",
                                                                  f"{db.name}-shm")]
    assert leftovers == []
    tried("interruption", f"{signal.Signals(sig).name} during cmommt experiment, resumed "
                          f"({partial} of {len(rows)} rows stored before)")


def _bad_locations(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "a-file").write_text("x")
    (tmp_path / "a-dir").mkdir()
    return {"under /proc": "/proc/x.npz", "under /sys": "/sys/x.npz",
            "below a regular file": str(tmp_path / "a-file" / "x.npz"),
            "missing folder": str(tmp_path / "missing" / "x.npz"),
            "an existing directory": str(tmp_path / "a-dir"),
            "empty name": "",
            "name too long": str(tmp_path / ("x" * 300 + ".npz"))}


@pytest.mark.parametrize("flag", ["--out", "--plot"])
@pytest.mark.parametrize("where", ["under /proc", "under /sys", "below a regular file",
                                   "missing folder", "an existing directory", "empty name",
                                   "name too long"])
def test_unwritable_output_fails_before_the_run(tmp_path: Path, capsys, flag: str,
                                                where: str) -> None:
    path = _bad_locations(tmp_path)[where]
    before = _listing(tmp_path)
    t0 = time.perf_counter()
    # 10^6 steps would take minutes: a fast exit shows the check comes first.
    code = main(["run", "--steps", "1000000", "--no-progress", flag, path])
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 5
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cmommt run: error: {flag[2:]}: "), err
    assert _listing(tmp_path) == before
    tried("unwritable output", f"{flag} {where}")


@pytest.mark.parametrize("where", ["under /proc", "below a regular file"])
def test_unwritable_experiment_store_is_one_line(tmp_path: Path, where: str) -> None:
    bad = _bad_locations(tmp_path)[where]
    p = subprocess.run([*CLI, *tiny_args(tmp_path / "out", "--db", str(Path(bad).with_suffix(
        ".sqlite")), runs=1)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "Traceback" not in p.stderr
    tried("unwritable output", f"experiment --db {where}")


def test_run_too_large_for_memory_is_one_line(capsys, monkeypatch) -> None:
    """The run record is allocated up front; when that fails the user gets one line."""
    import cmommt.sim.simulator as simulator

    real = simulator.np.empty

    def empty(shape, *args, **kwargs):
        if isinstance(shape, tuple) and shape and shape[0] > 1_000_000:
            raise MemoryError("injected: cannot allocate")
        return real(shape, *args, **kwargs)

    monkeypatch.setattr(simulator.np, "empty", empty)
    code = main(["run", "--controller", "random", "--steps", "5000000", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("cmommt run: error: steps: the record of 5000000 steps"), err
    assert len(err.strip().splitlines()) == 1
    tried("unwritable output", "run record too large for memory")
