"""The sensing model and the breakdown fault over every channel (issue 31).

What travels over a channel is what the sender sensed: a teammate's report carries its
own noisy estimate and its age, exactly what the sender's own view held when it sent it;
nothing arrives from beyond the channel's reach; a broken-down robot sends, relays and
receives nothing from its step on.  Runs under noise, loss and delay are functions of
their seed, the same on the dense and the neighbour-index path; over the seed's
single-hop channel at no delay the report path (:class:`~cmommt.sim.views.Sharing`) gives
the direct path's views (:func:`cmommt.sim.sensing.sensed_knowledge`), bit for bit.
"""

import numpy as np
import pytest

from cmommt.config import Channel, Fault, Scenario, Sensing
from cmommt.controllers import make_controller
from cmommt.sim import views as views_mod
from cmommt.sim.network import RangeChannel, channel_of
from cmommt.sim.simulator import simulate
from cmommt.sim.views import Geometry, Sharing, build_views
from cmommt.sim.world import CHANNEL_STREAM, SENSING_STREAM, active_robots, extra_stream
from tests.sim.test_neighbours import assert_same_views, boundary_scene

NOISY = Sensing(detection_range=5000.0, position_noise=40.0, velocity_noise=3.0)


def line_scene():
    """Robots 0, 1, 2 on a line 4000 apart (a mesh chain 0-1-2 under R3 = 5000), robot 3
    far away (no link to anyone), all at rest; target 0 near robot 0 only (3000 from it,
    beyond R1, within D = 5000; 7000 from robot 1), target 1 near robot 3 only."""
    robots = np.zeros((4, 4))
    robots[:, 0] = [0.0, 4000.0, 8000.0, 40000.0]
    targets = np.zeros((2, 4))
    targets[0, 0:2] = [-3000.0, 0.0]
    targets[1, 0:2] = [40000.0, 1000.0]
    return robots, targets


def run_views(sc, robots, targets, steps, seed=0):
    """The views of ``steps`` steps of a frozen state over the scenario's channel."""
    sharing = Sharing(sc, channel_of(sc), extra_stream(seed, CHANNEL_STREAM))
    rng = extra_stream(seed, SENSING_STREAM)
    return [build_views(sc, robots, targets, t, sharing=sharing, rng=rng,
                        active=active_robots(sc, t)) for t in range(steps)]


def held(view, target):
    """``(state, age)`` of ``target`` in ``view``, or ``None`` if it is not known."""
    k = np.flatnonzero(view.target_ids == target)
    return None if k.size == 0 else (view.targets[k[0]], int(view.target_ages[k[0]]))


@pytest.mark.parametrize("topology,delay,hop_delay", [("mesh", 1, 1), ("mesh", 0, 2),
                                                      ("broadcast", 1, 1),
                                                      ("range", 1, 1)])
def test_a_report_carries_the_senders_estimate_and_its_age(topology, delay, hop_delay):
    robots, targets = line_scene()
    sc = Scenario(n_robots=4, n_targets=2, knowledge="sensing", sensing=NOISY,
                  work_radius=1e6,
                  channel=Channel(topology=topology, delay=delay, hop_delay=hop_delay))
    views = run_views(sc, robots, targets, 8)
    # Robot 0 detects target 0 itself (D = 5000 > 3000 > R1): current, noisy.
    own = [held(v[0], 0) for v in views]
    assert all(o is not None and o[1] == 0 for o in own)
    assert not np.array_equal(own[0][0], targets[0])
    # How many steps a report of robot 0 takes to reach robot r (None: never).
    hops = {"mesh": {1: 1, 2: 2, 3: None}, "broadcast": {1: 1, 2: 1, 3: 1},
            "range": {1: 1, 2: None, 3: None}}[topology]
    for r in (1, 2, 3):
        lag = None if hops[r] is None else delay + hop_delay * (hops[r] - 1)
        for t, v in enumerate(views):
            got = held(v[r], 0)
            mates = v[r].teammate_ids.tolist()
            if lag is None or t < lag:
                assert got is None and 0 not in mates, (r, t)
                continue
            # The estimate robot 0's own view held when it sent, and its age: not the
            # truth, not robot r's own draw.
            assert got is not None and got[1] == lag, (r, t)
            assert np.array_equal(got[0], own[t - lag][0]), (r, t)
            k = mates.index(0)
            assert v[r].teammate_ages[k] == lag
            assert np.array_equal(v[r].teammates[k], robots[0])


def test_under_seed_4_2_a_reported_observation_counts_within_r2_only():
    # Target 0 within R1 of robot 0 (1000), within R2 but beyond R1 and D = R1 of robot
    # 1 (2800 from it) and far from robot 2 (6800): over a mesh robot 1 knows it from
    # robot 0's report (with robot 0's estimate and its age); robot 2 hears the report
    # but the rule leaves the target out.
    robots = np.zeros((3, 4))
    robots[:, 0] = [0.0, 3800.0, 7800.0]
    targets = np.array([[1000.0, 0.0, 0.0, 0.0]])
    sensing = Sensing(position_noise=40.0)
    sc = Scenario(n_robots=3, n_targets=1, sensing=sensing, work_radius=1e6,
                  channel=Channel(topology="mesh", delay=1))
    views = run_views(sc, robots, targets, 4)
    for t in range(1, 4):
        got, mine = held(views[t][1], 0), held(views[t - 1][0], 0)
        assert got is not None and mine is not None and mine[1] == 0
        assert got[1] == 1 and np.array_equal(got[0], mine[0])
        assert views[t][1].observed_by_teammate[0] and not views[t][1].observed_by_self[0]
        # Robot 0's report reaches robot 2 over two hops (a step later), target or not.
        assert held(views[t][2], 0) is None and (0 in views[t][2].teammate_ids) == (t >= 2)


def test_a_broken_robot_relays_nothing_over_a_mesh_from_its_step():
    robots, targets = line_scene()
    step = 3
    sc = Scenario(n_robots=4, n_targets=2, knowledge="sensing", sensing=NOISY,
                  work_radius=1e6, channel=Channel(topology="mesh"),
                  faults=(Fault(1, step),))
    views = run_views(sc, robots, targets, 8)
    for t, v in enumerate(views):
        # A report of robot 0 reaches robot 2 over robot 1 one step later (hop delay 1);
        # the last one relayed was sent at step - 1, so it arrives at step.
        relayed = t <= step
        assert (held(v[2], 0) is not None) == (t >= 1 and relayed), t
        assert (0 in v[2].teammate_ids) == (t >= 1 and relayed), t
        if t >= step:
            assert v[1].n_targets == 0 and v[1].n_teammates == 0
            assert all(1 not in w.teammate_ids for w in v)
        else:
            assert 1 in v[0].teammate_ids and 1 in v[2].teammate_ids


def test_a_report_sent_before_the_breakdown_is_not_used_after_it():
    robots, targets = line_scene()
    sc = Scenario(n_robots=4, n_targets=2, knowledge="sensing", sensing=NOISY,
                  work_radius=1e6, channel=Channel(delay=2), faults=(Fault(0, 3),))
    views = run_views(sc, robots, targets, 6)
    assert [held(v[1], 0) is not None for v in views] == [False, False, True, False,
                                                          False, False]
    assert [0 in v[1].teammate_ids for v in views] == [False, False, True, False,
                                                       False, False]


@pytest.mark.parametrize("seed_sensor", [False, True])
@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing", "global"])
@pytest.mark.parametrize("seed", range(3))
def test_reports_at_no_delay_give_the_direct_views(knowledge, seed, seed_sensor):
    # A breakdown makes the seed's channel a silent one, so the views take the report
    # path; with the same draws they are the direct path's (sim.sensing) bit for bit.
    # Under the sensing rule a target known only from a report is ordered by its
    # reported distance on the report path, by its true one on the direct path, so
    # there the sensor draws misses but adds no noise.
    rng = np.random.default_rng(500 + seed)
    n_r, n_t = [(8, 40), (30, 120), (3, 60)][seed]
    robots, targets = boundary_scene(rng, n_r, n_t, [1500.0, 9000.0, 4000.0][seed])
    sensing = (Sensing(detection_range=4500.0, detection_probability=0.9,
                       detection_probability_edge=0.4, position_noise=30.0,
                       velocity_noise=2.0) if knowledge != "sensing" else
               Sensing(detection_range=4500.0, detection_probability=0.8,
                       detection_probability_edge=0.4))
    if seed_sensor:
        sensing = Sensing()
    sc = Scenario(n_robots=n_r, n_targets=n_t, knowledge=knowledge, sensing=sensing,
                  work_radius=1e6, faults=(Fault(1, 0),))
    active = active_robots(sc, 0)
    assert active is not None
    reach = views_mod.view_reach(sc)
    for indexed in (False, True):
        geo = Geometry.of(robots, targets, reach=reach, indexed=indexed)
        shared = build_views(sc, robots, targets, 0, geo, rng=np.random.default_rng(4),
                             active=active)
        direct = build_views(sc, robots, targets, 0, geo,
                             channel=RangeChannel(sc.communication_range),
                             rng=np.random.default_rng(4), active=active)
        assert_same_views(shared, direct)
        assert all(np.all(v.target_ages == 0) for v in shared)


def headline(**changes):
    base = dict(n_robots=6, n_targets=24, work_radius=15000.0, steps=30, seed=5,
                sensing=Sensing(detection_range=5000.0, detection_probability=0.9,
                                detection_probability_edge=0.5, position_noise=60.0,
                                velocity_noise=5.0),
                channel=Channel(topology="mesh", loss=0.3, delay=2),
                faults=(Fault(2, 12),))
    base.update(changes)
    return Scenario(**base)


FIELDS = ("robots", "targets", "accelerations", "observed", "roles", "active")


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
@pytest.mark.parametrize("topology", ["mesh", "broadcast"])
def test_noise_loss_delay_runs_are_bit_identical_on_both_paths(monkeypatch, knowledge,
                                                               topology):
    sc = headline(knowledge=knowledge, channel=Channel(topology=topology, loss=0.3,
                                                       delay=2))
    monkeypatch.setattr(views_mod, "INDEX_MIN_PAIRS", 10**9)
    dense = simulate(sc, make_controller("acmommt"))
    again = simulate(sc, make_controller("acmommt"))
    monkeypatch.setattr(views_mod, "INDEX_MIN_PAIRS", 0)
    index = simulate(sc, make_controller("acmommt"))
    for name in FIELDS:
        assert np.array_equal(getattr(dense, name), getattr(again, name)), name
        assert np.array_equal(getattr(dense, name), getattr(index, name)), name
    # The settings matter: the seed's channel gives another run from the same seed.
    plain = simulate(sc.replace(channel=Channel()), make_controller("acmommt"))
    assert not np.array_equal(plain.robots, dense.robots)


def test_the_sensor_and_the_channel_draw_from_their_own_streams():
    # Changing the loss changes what arrives, not what is sensed: robot 0's own
    # detections at step 0 (before anything it hears can steer it) are the same.
    robots, targets = line_scene()
    a = headline(n_robots=4, n_targets=2, work_radius=1e6, knowledge="sensing",
                 faults=())
    b = a.replace(channel=Channel(topology="mesh", loss=0.9, delay=2))
    va, vb = run_views(a, robots, targets, 3), run_views(b, robots, targets, 3)
    for t in range(3):
        ha, hb = held(va[t][0], 0), held(vb[t][0], 0)
        assert ha is not None and hb is not None and np.array_equal(ha[0], hb[0])


@pytest.mark.parametrize("topology", ["range", "mesh", "broadcast"])
def test_a_broken_robots_messages_are_dropped_as_a_silent_robots(topology):
    # The controllers' messages (mpc-coop's plans) go through the same channel: a
    # breakdown silences its robot from its step (the earlier of it and a silent fault).
    from cmommt.sim.network import Message
    from cmommt.sim.team import network_of

    sc = Scenario(n_robots=3, channel=Channel(topology=topology),
                  faults=(Fault(1, 4), Fault(2, 6, "silent"), Fault(2, 5)))
    assert channel_of(sc).silent == ((1, 4), (2, 5))
    net = network_of(sc)
    near = np.full((3, 3), 100.0)
    np.fill_diagonal(near, 0.0)
    for step in (3, 4):
        net.send([Message(1, step), Message(2, step)], near)
    got = [(m.sender, m.step) for m in net.receive(0, 4)]
    assert got == [(1, 3), (2, 3), (2, 4)]


def test_env_runs_the_headline_setting_as_simulate_does():
    pytest.importorskip("pettingzoo")
    from cmommt.rl.env import CmommtParallelEnv
    from cmommt.rl.policy import ControllerPolicy, run_episode

    sc = headline(n_robots=4, n_targets=8, steps=20, faults=(Fault(3, 6),))
    res, _ = run_episode(CmommtParallelEnv(sc), ControllerPolicy("acmommt", {}),
                         seed=sc.seed)
    want = simulate(sc, make_controller("acmommt"))
    for name in ("robots", "targets", "accelerations", "observed", "active"):
        np.testing.assert_array_equal(getattr(res, name), getattr(want, name))
    assert res.active is not None and not res.active[6:, 3].any()
