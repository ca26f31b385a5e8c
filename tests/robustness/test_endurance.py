"""Reduced endurance run (the full one is ``benchmarks/endurance.py``; figures in
docs/robustness.md): memory stays flat over repeated MPC and A-CMOMMT calls in one process,
and a long 5-robot, 20-target run completes."""

from __future__ import annotations

import pytest

from benchmark_scripts import load_benchmark

from .conftest import tried


@pytest.fixture(scope="module")
def endurance():
    return load_benchmark("endurance")


@pytest.mark.slow
def test_memory_flat_over_repeated_controller_calls(endurance) -> None:
    from cmommt.config import Scenario

    mpc = endurance.hammer("mpc", "mpc", Scenario(n_robots=1, n_targets=1), {"horizon": 1},
                           calls=600, chunk=100)
    ac = endurance.hammer("acmommt", "acmommt", Scenario(n_robots=5, n_targets=20), {},
                          calls=3000, chunk=500)
    assert mpc.calls == 600 and ac.calls == 3000
    assert mpc.solver_calls > 0
    # A leak of even 10 kB per call would show as > 5 MiB here.
    assert mpc.growth_after_first_mb < 5.0, mpc.rss_mb
    assert ac.growth_after_first_mb < 5.0, ac.rss_mb
    tried("endurance", f"{mpc.calls + ac.calls} controller calls, memory flat")


@pytest.mark.slow
def test_long_run_completes(endurance) -> None:
    r = endurance.long_run("acmommt", 2000)
    assert r["steps"] == 2000 and 0.0 <= r["a_metric"] <= 1.0
    tried("endurance", "acmommt 5x20 2000-step run")
