"""The sensing model (:mod:`cmommt.sim.sensing`) against statistics and the seed's rules.

Detection frequencies must lie in a binomial interval of the configured probability
(also on its linear fall-off), the noise must have the configured mean and standard
deviation, nothing beyond the detection range is detected, the dense and the indexed
views must agree bit for bit, a shared target must carry the reporter's estimate, and
the A-metric must stay the truth.  A sensor that says what the seed's does (a detection
range equal to the rule's own, no noise, certain detection) must give the seed's views.
"""

import numpy as np
import pytest

from cmommt.config import Scenario, Sensing
from cmommt.controllers import make_controller
from cmommt.sim import views as views_mod
from cmommt.sim.simulator import simulate
from cmommt.sim.views import Geometry, build_views
from cmommt.sim.world import SENSING_STREAM, extra_stream
from tests.sim.test_neighbours import assert_same_views, boundary_scene

#: Half-width of the acceptance intervals in standard errors (a false alarm per test
#: with probability ~1e-5 per interval).
Z = 4.5


def ring(n, radius, rng):
    """``n`` targets at rest on a circle of ``radius`` around the origin."""
    ang = rng.uniform(0.0, 2.0 * np.pi, n)
    out = np.zeros((n, 4))
    out[:, 0], out[:, 1] = radius * np.cos(ang), radius * np.sin(ang)
    return out


def one_robot_detections(sensing, radius, n=4000, seed=0, knowledge="seed-4.2"):
    rng = np.random.default_rng(seed)
    targets = ring(n, radius, rng)
    sc = Scenario(n_robots=1, n_targets=n, knowledge=knowledge, sensing=sensing,
                  work_radius=1e6)
    view = build_views(sc, np.zeros((1, 4)), targets, rng=extra_stream(seed, SENSING_STREAM))[0]
    return view, targets


@pytest.mark.parametrize("frac", [0.0, 0.25, 0.5, 0.9])
def test_detection_frequency_follows_the_linear_fall_off(frac):
    d_range, p0, pe = 6000.0, 0.9, 0.3
    s = Sensing(detection_range=d_range, detection_probability=p0,
                detection_probability_edge=pe)
    n = 4000
    view, _ = one_robot_detections(s, frac * d_range, n, seed=int(frac * 100))
    p = p0 + (pe - p0) * frac
    half = Z * np.sqrt(p * (1 - p) / n)
    assert abs(view.n_targets / n - p) <= half, (view.n_targets / n, p)


def test_constant_probability_and_the_exact_edge():
    # (3000, 4000) is exactly 5000 from the origin: at the edge, detected with p_edge.
    s = Sensing(detection_range=5000.0, detection_probability=0.6,
                detection_probability_edge=0.2)
    n = 4000
    targets = np.zeros((n, 4))
    targets[:, 0:2] = (3000.0, 4000.0)
    sc = Scenario(n_robots=1, n_targets=n, sensing=s, work_radius=1e6)
    view = build_views(sc, np.zeros((1, 4)), targets, rng=np.random.default_rng(1))[0]
    assert abs(view.n_targets / n - 0.2) <= Z * np.sqrt(0.2 * 0.8 / n)
    flat = Sensing(detection_range=5000.0, detection_probability=0.6)
    view, _ = one_robot_detections(flat, 4999.0, n, seed=2)
    assert abs(view.n_targets / n - 0.6) <= Z * np.sqrt(0.6 * 0.4 / n)


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
def test_nothing_is_detected_beyond_the_detection_range(knowledge):
    s = Sensing(detection_range=4000.0)
    rng = np.random.default_rng(4)
    targets = np.concatenate([ring(300, 3999.0, rng), ring(300, 4001.0, rng),
                              ring(300, 20000.0, rng)])
    sc = Scenario(n_robots=1, n_targets=900, knowledge=knowledge, sensing=s, work_radius=1e6)
    view = build_views(sc, np.zeros((1, 4)), targets)[0]
    assert sorted(view.target_ids.tolist()) == list(range(300))


def test_noise_has_the_configured_mean_and_deviation():
    s = Sensing(detection_range=5000.0, position_noise=40.0, velocity_noise=3.0)
    n = 5000
    rng = np.random.default_rng(7)
    targets = np.zeros((n, 4))
    targets[:, 0:2] = rng.uniform(-3000.0, 3000.0, (n, 2))
    targets[:, 2:4] = rng.uniform(-100.0, 100.0, (n, 2))
    sc = Scenario(n_robots=1, n_targets=n, sensing=s, work_radius=1e6)
    # All within 5000 of the origin (|x|, |y| <= 3000 gives at most 4243).
    view = build_views(sc, np.zeros((1, 4)), targets, rng=np.random.default_rng(8))[0]
    assert view.n_targets == n
    err = view.targets - targets[view.target_ids]
    for col, sigma in enumerate((40.0, 40.0, 3.0, 3.0)):
        e = err[:, col]
        assert abs(e.mean()) <= Z * sigma / np.sqrt(n)
        assert abs(e.std(ddof=1) - sigma) <= Z * sigma / np.sqrt(2 * n)
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(4, 1)]) <= Z / np.sqrt(n))


def test_a_noiseless_sensor_without_draws_needs_no_stream():
    sc = Scenario(n_robots=1, n_targets=1, sensing=Sensing(detection_range=4000.0))
    build_views(sc, np.zeros((1, 4)), np.zeros((1, 4)))     # no rng needed
    noisy = sc.replace(sensing=Sensing(position_noise=1.0))
    with pytest.raises(ValueError, match="rng"):
        build_views(noisy, np.zeros((1, 4)), np.zeros((1, 4)))


@pytest.mark.parametrize("knowledge,sensing", [
    ("seed-4.2", Sensing(detection_range=2600.0)),       # the rule's own D = R1
    ("sensing", Sensing(detection_range=3000.0)),        # the rule's own D = R2
    ("global", Sensing(detection_range=4000.0, detection_probability=0.5)),  # ignored
])
@pytest.mark.parametrize("seed", range(3))
def test_a_sensor_equal_to_the_seeds_gives_the_seeds_views(knowledge, sensing, seed):
    # The sensor's pair-form path against the seed's own rules (dense matrices).
    rng = np.random.default_rng(200 + seed)
    n_r, n_t = [(6, 30), (20, 80), (3, 200)][seed]
    robots, targets = boundary_scene(rng, n_r, n_t, [1500.0, 6000.0, 9000.0][seed])
    sc = Scenario(n_robots=n_r, n_targets=n_t, knowledge=knowledge, work_radius=1e6)
    want = build_views(sc, robots, targets, 2, Geometry.of(robots, targets, indexed=False))
    got = build_views(sc.replace(sensing=sensing), robots, targets, 2,
                      rng=np.random.default_rng(0))
    assert_same_views(want, got)


NOISY = Sensing(detection_range=4500.0, detection_probability=0.8,
                detection_probability_edge=0.4, position_noise=30.0, velocity_noise=2.0)


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing", "global"])
@pytest.mark.parametrize("seed", range(3))
def test_indexed_views_are_the_dense_views_under_a_sensor(knowledge, seed):
    rng = np.random.default_rng(300 + seed)
    n_r, n_t = [(30, 120), (40, 160), (3, 500)][seed]
    robots, targets = boundary_scene(rng, n_r, n_t, [1500.0, 9000.0, 9000.0][seed])
    sc = Scenario(n_robots=n_r, n_targets=n_t, knowledge=knowledge, sensing=NOISY,
                  work_radius=1e6)
    reach = views_mod.view_reach(sc)
    active = np.ones(n_r, dtype=bool)
    active[::4] = False
    for act in (None, active):
        views = [build_views(sc, robots, targets, 3,
                             Geometry.of(robots, targets, reach=reach, indexed=indexed),
                             rng=np.random.default_rng(9), active=act)
                 for indexed in (False, True)]
        assert_same_views(*views)


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
def test_whole_runs_under_a_sensor_are_bit_identical_on_both_paths(monkeypatch, knowledge):
    sc = Scenario(n_robots=12, n_targets=48, work_radius=15000.0, steps=40, seed=5,
                  knowledge=knowledge, sensing=NOISY)
    monkeypatch.setattr(views_mod, "INDEX_MIN_PAIRS", 10**9)
    dense = simulate(sc, make_controller("acmommt"))
    monkeypatch.setattr(views_mod, "INDEX_MIN_PAIRS", 0)
    index = simulate(sc, make_controller("acmommt"))
    for name in ("robots", "targets", "accelerations", "observed", "roles"):
        assert np.array_equal(getattr(dense, name), getattr(index, name)), name


def test_a_shared_target_carries_the_reporters_estimate():
    # Seed-4.2: target 0 is within R1 of robot 1 only and within R2 of robot 0; robot 0
    # knows it from robot 1 and holds robot 1's noisy estimate, not the truth.
    robots = np.array([[0.0, 0, 0, 0], [3000.0, 0, 0, 0], [-3000.0, 0, 0, 0]])
    targets = np.array([[2800.0, 0, 10, 0], [-2900.0, 0, 0, 5]])
    sc = Scenario(n_robots=3, n_targets=2, sensing=Sensing(position_noise=20.0,
                                                           velocity_noise=1.0))
    v0, v1, v2 = build_views(sc, robots, targets, rng=np.random.default_rng(3))
    assert v0.target_ids.tolist() == [0, 1]
    assert np.array_equal(v0.targets[0], v1.targets[v1.target_ids.tolist().index(0)])
    assert np.array_equal(v0.targets[1], v2.targets[v2.target_ids.tolist().index(1)])
    assert not np.array_equal(v0.targets, targets)
    assert v0.observed_by_self.tolist() == [False, False]
    assert v0.observed_by_teammate.tolist() == [True, True]
    # A target no teammate detected (probability 0 everywhere) is told by nobody.
    blind = sc.replace(sensing=Sensing(detection_probability=0.0))
    assert all(v.n_targets == 0 for v in build_views(blind, robots, targets,
                                                     rng=np.random.default_rng(3)))


def test_own_detection_wins_and_the_sensing_rule_shares_every_detection():
    # Sensing rule, D = 4000: robot 1 detects target 0 at 3500 (beyond R1); robot 0, 7000
    # away but within R3 of robot 1, knows it with robot 1's estimate.
    robots = np.array([[0.0, 0, 0, 0], [4500.0, 0, 0, 0]])
    targets = np.array([[8000.0, 0, 0, 0], [500.0, 0, 0, 0]])
    sc = Scenario(n_robots=2, n_targets=2, knowledge="sensing",
                  sensing=Sensing(detection_range=4000.0, position_noise=10.0))
    v0, v1 = build_views(sc, robots, targets, rng=np.random.default_rng(5))
    assert v0.target_ids.tolist() == [1, 0] and v1.target_ids.tolist() == [0, 1]
    assert np.array_equal(v0.targets[1], v1.targets[0])       # robot 1's estimate
    assert not np.array_equal(v0.targets[0], v1.targets[1])   # both sensed target 1
    assert v0.observed_by_self.tolist() == [True, False]


def test_the_a_metric_is_the_truth_under_noise_and_misses():
    sc = Scenario(n_robots=3, n_targets=10, steps=60, seed=2,
                  sensing=Sensing(detection_range=4000.0, detection_probability=0.5,
                                  position_noise=300.0, velocity_noise=20.0))
    res = simulate(sc, make_controller("acmommt"))
    d = np.linalg.norm(res.robots[:, :, None, 0:2] - res.targets[:, None, :, 0:2], axis=-1)
    assert np.array_equal(res.observed, (d <= sc.observation_range).any(axis=1))
    assert res.a_metric == float(np.mean(res.observed[1:]))
    again = simulate(sc, make_controller("acmommt"))
    assert np.array_equal(res.robots, again.robots)


def test_the_sensor_draws_only_from_its_own_stream():
    # The targets move by their own stream: a noisy run leaves them exactly as the seed's.
    base = Scenario(n_robots=2, n_targets=6, steps=30, seed=11)
    seed_run = simulate(base, make_controller("acmommt"))
    noisy = simulate(base.replace(sensing=NOISY), make_controller("acmommt"))
    assert np.array_equal(seed_run.targets, noisy.targets)
    assert not np.array_equal(seed_run.robots, noisy.robots)
