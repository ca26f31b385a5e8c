"""Knowledge rules on hand-built scenes, the A-metric, determinism and the npz schema."""

import json

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.errors import UsageError
from cmommt.sim.result import RunResult
from cmommt.sim.simulator import simulate
from cmommt.sim.world import a_metric
from cmommt.sim.views import build_views


def _robot(x, y):
    return [x, y, 0.0, 0.0]


def _target(x, y):
    return [x, y, 10.0, 0.0]


# Robot 0 at the origin; robot 1 at 4000 (within R3 = 5000); robot 2 at -20000 (out of reach).
ROBOTS = np.array([_robot(0, 0), _robot(4000, 0), _robot(-20000, 0)])
TARGETS = np.array([
    _target(1000, 0),     # 0: observed by robot 0 (and by 1: 3000 > R1, so no)
    _target(2800, 0),     # 1: in robot 0's R2 only (2800 > R1); observed by robot 1 (1200)
    _target(0, 2900),     # 2: in robot 0's R2, observed by nobody
    _target(6500, 0),     # 3: robot 1 observes it (2500); far from robot 0
    _target(-20500, 0),   # 4: observed by robot 2, who talks to nobody
])


def test_seed_42_rule():
    sc = Scenario(n_robots=3, n_targets=5, knowledge="seed-4.2")
    v0, v1, v2 = build_views(sc, ROBOTS, TARGETS)
    # Robot 0: observes target 0; target 1 is in its R2 and observed by teammate 1.
    assert list(v0.target_ids) == [0, 1]
    assert list(v0.observed_by_self) == [True, False]
    assert list(v0.observed_by_teammate) == [False, True]
    # Robot 1 observes 1 and 3; target 0 (3000 away) is in its R2 and observed by robot 0.
    assert sorted(v1.target_ids) == [0, 1, 3]
    assert list(v2.target_ids) == [4]
    assert list(v0.teammate_ids) == [1] and list(v2.teammate_ids) == []
    assert list(v0.teammate_observed_counts) == [2]


def test_sensing_rule():
    sc = Scenario(n_robots=3, n_targets=5, knowledge="sensing")
    v0, v1, v2 = build_views(sc, ROBOTS, TARGETS)
    # Robot 0 senses 0, 1, 2 itself; teammate 1 senses 0 (3000), 1 and 3.
    assert sorted(v0.target_ids) == [0, 1, 2, 3]
    assert list(v0.target_ids[:3]) == [0, 1, 2]  # closest first
    assert list(v2.target_ids) == [4]


def test_global_rule_knows_every_target_and_keeps_the_rest():
    local = build_views(Scenario(n_robots=3, n_targets=5), ROBOTS, TARGETS)
    views = build_views(Scenario(n_robots=3, n_targets=5, knowledge="global"), ROBOTS, TARGETS)
    for v, lv in zip(views, local):
        assert sorted(v.target_ids) == [0, 1, 2, 3, 4]
        d = np.linalg.norm(TARGETS[v.target_ids, :2] - v.state[:2], axis=1)
        assert np.all(np.diff(d) >= 0)  # closest first
        np.testing.assert_array_equal(v.observed_by_self, d <= 2600.0)
        # Teammates, and the observation flags of the targets both rules know, are the same.
        np.testing.assert_array_equal(v.teammate_ids, lv.teammate_ids)
        both = np.isin(v.target_ids, lv.target_ids)
        np.testing.assert_array_equal(v.observed_by_teammate[both], lv.observed_by_teammate)


def test_a_metric_hand_built():
    observed = np.array([[True, True], [True, False], [False, False], [True, True]])
    # Step 0 is excluded: (1 + 0 + 2) / (3 * 2).
    assert a_metric(observed) == pytest.approx(0.5)


def test_a_metric_matches_record_and_small_area_is_fully_observed():
    res = simulate(Scenario(n_robots=1, n_targets=6, work_radius=1000.0, steps=60, seed=4),
                   make_controller("random"))
    r, t = res.robots, res.targets
    d = np.linalg.norm(r[:, :, None, :2] - t[:, None, :, :2], axis=3)
    np.testing.assert_array_equal(res.observed, (d <= 2600.0).any(axis=1))
    # R1 = 2600 covers a disc of radius 1000 from anywhere inside it.
    assert res.a_metric == 1.0


def test_same_seed_identical_different_seed_differs():
    sc = Scenario(n_robots=3, n_targets=7, steps=80, seed=11)
    a, b = simulate(sc, make_controller("random")), simulate(sc, make_controller("random"))
    for name in ("robots", "targets", "accelerations", "observed"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = simulate(sc.replace(seed=12), make_controller("random"))
    assert not np.array_equal(a.targets, c.targets)


def test_targets_do_not_depend_on_the_controller():
    # Separate random streams: the robots' behaviour never shifts the targets' motion.
    sc = Scenario(n_robots=2, n_targets=5, steps=50, seed=5)
    a = simulate(sc, make_controller("random"))
    b = simulate(sc, make_controller("random", {"turn_probability": 0.5}))
    np.testing.assert_array_equal(a.targets, b.targets)
    assert not np.array_equal(a.robots, b.robots)


def test_stored_states_obey_eq2_and_limits():
    sc = Scenario(n_robots=4, n_targets=4, steps=300, seed=2, work_radius=1500.0)
    res = simulate(sc, make_controller("random"))
    r, u = res.robots, res.accelerations
    np.testing.assert_allclose(r[1:, :, :2], r[:-1, :, :2] + r[:-1, :, 2:] + 0.5 * u, atol=1e-9)
    np.testing.assert_allclose(r[1:, :, 2:], r[:-1, :, 2:] + u, atol=1e-9)
    assert np.abs(u).max() <= 100.0 + 1e-9
    assert np.linalg.norm(r[..., 2:], axis=2).max() <= 200.0 + 1e-9
    assert np.linalg.norm(r[..., :2], axis=2).max() <= 1500.0
    assert np.linalg.norm(res.targets[..., :2], axis=2).max() <= 1500.0 + 1e-9


def test_npz_schema_roundtrip(tmp_path):
    res = simulate(Scenario(n_robots=2, n_targets=3, steps=20, seed=1), make_controller("random"))
    path = res.save(tmp_path / "run.npz")
    with np.load(path) as data:
        assert data["robots"].shape == (21, 2, 4) and data["robots"].dtype == float
        assert data["targets"].shape == (21, 3, 4)
        assert data["accelerations"].shape == (20, 2, 2)
        assert data["observed"].shape == (21, 3) and data["observed"].dtype == bool
        assert data["a_metric"].shape == ()
        cfg = json.loads(str(data["config"]))
    for key in ("dt", "steps", "observation_range", "sensing_range", "communication_range",
                "work_radius", "robot_max_speed", "robot_max_accel", "target_max_speed",
                "turn_probability", "max_turn_angle_deg", "knowledge", "controller", "seed"):
        assert key in cfg
    back = RunResult.load(path)
    np.testing.assert_array_equal(back.robots, res.robots)
    assert back.a_metric == res.a_metric
    assert list(tmp_path.iterdir()) == [path]  # no temporary left behind


def test_load_rejects_wrong_schema(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, robots=np.zeros((3, 2, 4)))
    with pytest.raises(UsageError, match="lacks required"):
        RunResult.load(bad)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(UsageError, match="not a readable"):
        RunResult.load(tmp_path / "junk.npz")


def test_saved_files_get_the_umask_mode(tmp_path):
    import os

    res = simulate(Scenario(n_robots=1, n_targets=1, steps=3, seed=1), make_controller("random"))
    old = os.umask(0o022)
    try:
        path = res.save(tmp_path / "run.npz")
    finally:
        os.umask(old)
    assert oct(path.stat().st_mode & 0o777) == oct(0o644)
