"""The receding-horizon lattice plans of ``benchmarks/foresight_dp.py`` (docs/mpc_coop.md,
"How far is half the gap"): their plumbing against the clairvoyant team and against
targets whose straight-line prediction is their future."""


import numpy as np
import pytest

from cmommt.analysis.clairvoyant import scenario_clairvoyant
from cmommt.config import Scenario

from benchmark_scripts import load_benchmark


@pytest.fixture(scope="module")
def fdp():
    return load_benchmark("foresight_dp")


def test_one_plan_over_the_whole_run_is_the_greedy_clairvoyant_team(fdp):
    sc = Scenario(n_robots=2, n_targets=5, steps=30, seed=4, work_radius=4000.0)
    res = fdp.receding(sc, horizon=30, every=30, predict="true", knowledge="global",
                       memory=20)
    assert res["calls"] == 2
    assert res["a"] == scenario_clairvoyant(sc, rounds=0).a_metric


def test_straight_lines_are_the_future_of_targets_that_never_turn(fdp):
    sc = Scenario(n_robots=2, n_targets=5, steps=30, seed=2, work_radius=3000.0,
                  turn_probability=0.0)
    kw = dict(horizon=10, every=5, knowledge="global", memory=20)
    true, line = fdp.receding(sc, predict="true", **kw), fdp.receding(sc, predict="straight", **kw)
    assert true == line and true["calls"] == 12


def test_what_a_robot_learns(fdp):
    # robot 1 is within R3 of robot 0 and sees target 0; robot 2 is beyond R3 and sees
    # target 1; robot 0 itself sees target 2; target 3 is seen by nobody
    robots = np.array([[0.0, 0.0], [4000.0, 0.0], [12000.0, 0.0]])
    targets = np.array([[4000.0, 2000.0], [12000.0, -2500.0], [0.0, 2600.0], [0.0, 9000.0]])
    got = fdp.learnt(robots, targets, r1=2600.0, r3=5000.0)
    assert got.tolist() == [[True, False, True, False],
                            [True, False, True, False],
                            [False, True, False, False]]


def test_dead_reckoned_memory_of_targets_that_never_turn_is_the_truth(fdp, monkeypatch):
    # every target starts within R1 of the robot and never turns: remembered for the whole
    # run, dead reckoning is exact and local knowledge plans exactly as global knowledge;
    # with no memory the robot plans only for what is in its R1 at the replan
    sc = Scenario(n_robots=1, n_targets=6, steps=60, seed=1, work_radius=8000.0,
                  turn_probability=0.0)
    known = []
    plan = fdp.plan_robot

    def recording(pred, weights, *args, **kw):
        known.append(int(weights[1].sum()))
        return plan(pred, weights, *args, **kw)

    monkeypatch.setattr(fdp, "plan_robot", recording)
    kw = dict(horizon=20, every=10, predict="true")
    runs = {}
    for name, knowledge, memory in [("m60", "local", 60), ("global", "global", 0),
                                    ("m0", "local", 0)]:
        known.clear()
        runs[name] = (fdp.receding(sc, knowledge=knowledge, memory=memory, **kw), list(known))
    assert runs["m60"] == runs["global"] and runs["global"][1] == [6] * 6
    assert runs["m0"][1][0] == 6 and min(runs["m0"][1]) < 6
