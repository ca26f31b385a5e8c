"""The memory estimator (cmommt.experiments.memory) against measured peaks, and the
commands that refuse with it before starting."""

from __future__ import annotations

import os
import subprocess
import sys
import tracemalloc

import pytest

from cmommt.analysis.bound import static_bound
from cmommt.cli.main import main
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.experiments import memory
from cmommt.experiments.engines import usable_cpus
from cmommt.sim.simulator import simulate


def _peak(fn) -> int:
    """Peak bytes numpy and Python allocated while ``fn()`` ran (tracemalloc)."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# Sizes where the per-pair terms dominate (robot-target, robot-robot) and where the record
# does (many steps), for a controller that allocates per pair and for one that does not.
@pytest.mark.parametrize("controller, n_robots, n_targets, steps", [
    ("random", 100, 1000, 3), ("acmommt", 100, 1000, 3), ("acmommt", 200, 2000, 2),
    ("random", 1000, 10, 2), ("random", 5, 5, 2000), ("learned", 50, 500, 3),
])
def test_run_estimate_is_above_the_measured_peak_and_near_it(controller, n_robots,
                                                            n_targets, steps):
    sc = Scenario(n_robots=n_robots, n_targets=n_targets, steps=steps, seed=1)
    peak = _peak(lambda: simulate(sc, make_controller(controller)))
    estimate = memory.run_bytes(n_robots, n_targets, steps, controller) - memory.BASE_BYTES
    assert peak <= estimate <= 12 * peak + 5_000_000, (peak, estimate)


@pytest.mark.parametrize("n_targets, steps", [(12, 200), (100, 50), (400, 5), (1000, 2)])
def test_bound_estimate_is_above_the_measured_peak_and_near_it(n_targets, steps):
    # Targets start in the 1000 x 1000 square: every pair within 2 R1, the worst case.
    sc = Scenario(n_robots=3, n_targets=n_targets, steps=steps, seed=1)
    targets = simulate(sc, make_controller("random")).targets
    peak = _peak(lambda: static_bound(targets, 3, sc.observation_range))
    estimate = memory.bound_bytes(n_targets, steps) - memory.BASE_BYTES
    assert peak <= estimate <= 12 * peak, (peak, estimate)


def test_available_memory_is_what_the_machine_has():
    have = memory.available_bytes()
    physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    assert 0 < have <= physical


def _one_line_exit_2(args, cwd, needle):
    p = subprocess.run([sys.executable, "-m", "cmommt", *args], capture_output=True,
                       text=True, cwd=cwd, timeout=120)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and needle in lines[0], p.stderr
    assert list(cwd.iterdir()) == []
    return lines[0]


def test_run_too_large_for_any_machine_is_refused_before_it_starts(tmp_path):
    line = _one_line_exit_2(["run", "--controller", "random", "--robots", "10000",
                             "--targets", "100000", "--steps", "2", "--out", "x.npz"],
                            tmp_path, "robots/targets/steps: a run of 10000 robots")
    assert "GB of memory, this machine has" in line


@pytest.fixture
def small_machine(monkeypatch):
    """A machine with 300 MB available: the interpreter and a small run fit, no more."""
    monkeypatch.setattr(memory, "available_bytes", lambda: 300_000_000)


@pytest.mark.parametrize("args, needle", [
    (["run", "--controller", "acmommt", "--robots", "100", "--targets", "4000",
      "--steps", "2", "--out", "x.npz"], "robots/targets/steps: a run of 100 robots"),
    (["run", "--controller", "random", "--robots", "1", "--targets", "1500", "--steps", "2",
      "--bound", "--out", "x.npz"], "with its bound needs about"),
    (["run", "--controller", "random", "--robots", "1", "--targets", "1", "--steps", "2",
      "--baseline", "acmommt"], None),
])
def test_run_checks_memory_with_its_bound_and_baseline(args, needle, small_machine,
                                                       tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    status = main([*args, "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    if needle is None:
        assert status == 0
        return
    assert status == 2 and len(err) == 1 and needle in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_bound_command_checks_memory(small_machine, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--controller", "random", "--robots", "1", "--targets", "1500",
                 "--steps", "2", "--out", "big.npz", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["bound", "big.npz"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "targets: the bound of 1500 targets over 2 steps needs" in err[0]


def test_sweep_checks_memory_of_all_workers_at_once(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(memory, "available_bytes", lambda: 3 * memory.BASE_BYTES)
    assert main(["experiment", "fig3", "--controllers", "random", "--robots", "1",
                 "--work-radius", "1000", "--runs", "1", "--workers", "1", "--steps", "5",
                 "--out", "q", "--no-progress"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(memory, "available_bytes", lambda: 2 * memory.BASE_BYTES)
    assert main(["experiment", "fig3", "--controllers", "random", "--robots", "1",
                 "--work-radius", "1000", "--runs", "2", "--workers", "1", "--steps", "5",
                 "--out", "q2", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cmommt experiment: error: workers: 1 worker")
    assert not (tmp_path / "q2").exists()


@pytest.mark.parametrize("extra", [0, 1, 10**5])
def test_workers_are_at_most_the_usable_cpus(extra, tmp_path):
    n = usable_cpus() + extra
    args = ["experiment", "fig3", "--controllers", "random", "--robots", "1",
            "--work-radius", "1000", "--runs", "1", "--workers", str(n), "--dry-run",
            "--out", "q"]
    if extra == 0:
        p = subprocess.run([sys.executable, "-m", "cmommt", *args], capture_output=True,
                           text=True, cwd=tmp_path, timeout=120)
        assert p.returncode == 0, p.stderr
        return
    line = _one_line_exit_2(args, tmp_path, f"workers: must be an integer in [1, "
                                            f"{usable_cpus()}], got {n}")
    assert "the CPUs this process may use" in line
