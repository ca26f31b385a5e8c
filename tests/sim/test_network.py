"""The channel models of issue 31 (range, mesh, broadcast; loss, delay, max_items, silent
robots): statistics against their closed forms, delays and reach against an independent
breadth-first search, and the views' teammate reports carried over the same channel."""

from __future__ import annotations

import subprocess
import sys
from collections import deque

import numpy as np
import pytest

from cmommt.config import Channel, Fault, Scenario
from cmommt.sim.network import (BroadcastChannel, LinkDraws, LinkLoss, MeshChannel,
                                Message, Network, RangeChannel, channel_of)
from cmommt.sim.views import Geometry, Sharing, build_views
from cmommt.sim.world import CHANNEL_STREAM, extra_stream

#: Width of the acceptance intervals [standard errors]: a correct model fails one of the
#: statistical checks below with probability ~1e-5 per check, and the draws are fixed by
#: the seeds, so a pass is reproducible.
Z = 4.5


def _distances(xy):
    xy = np.asarray(xy, dtype=float)
    d = xy[:, None, :] - xy[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", d, d))


def _delivered(net, n, step):
    return {r: [(m.sender, m.step) for m in net.receive(r, step)] for r in range(n)}


# --------------------------------------------------------------------------- settings
def test_channel_of_maps_every_setting():
    sc = Scenario(n_robots=3, communication_range=4000.0, sensing_range=3000.0,
                  channel=Channel(topology="mesh", delay=2, hop_delay=3, loss=0.1,
                                  burst_enter=0.2, burst_exit=0.5, burst_loss=0.9,
                                  max_items=7),
                  faults=(Fault(2, 9, "silent"), Fault(2, 4, "silent")))
    assert channel_of(sc) == MeshChannel(4000.0, 2, 3, LinkLoss(0.1, 0.2, 0.5, 0.9), 7,
                                         ((2, 4),))   # the earliest per robot
    bc = channel_of(sc.replace(channel=Channel(topology="broadcast", delay=1)))
    assert bc == BroadcastChannel(1, silent=((2, 4),))
    assert channel_of(Scenario()) == RangeChannel(5000.0)


def test_stationary_loss_closed_form():
    lo = LinkLoss(loss=0.1, burst_enter=0.2, burst_exit=0.3, burst_loss=0.8)
    assert lo.bad_fraction == pytest.approx(0.4)
    assert lo.stationary_loss == pytest.approx(0.6 * 0.1 + 0.4 * 0.8)
    assert LinkLoss().lossless and LinkLoss(burst_enter=0.5, burst_loss=0.0).lossless


# --------------------------------------------------------------------------- loss
def _links(n):
    a, b = np.divmod(np.arange(n * n), n)
    keep = a != b
    return a[keep], b[keep]


@pytest.mark.parametrize("loss", [0.05, 0.3, 0.7])
def test_independent_loss_is_binomial(loss):
    n, steps = 40, 50
    draws = LinkDraws(LinkLoss(loss), n, extra_stream(3, CHANNEL_STREAM))
    a, b = _links(n)
    up = np.array([draws.up(t, a, b) for t in range(steps)])
    p, trials = 1.0 - loss, up.size
    assert abs(up.mean() - p) <= Z * np.sqrt(p * (1 - p) / trials)
    # Independent across steps: the same link's consecutive draws agree as often as
    # two independent ones would.
    agree = np.mean(up[1:] == up[:-1])
    q = p * p + (1 - p) * (1 - p)
    assert abs(agree - q) <= Z * np.sqrt(q * (1 - q) / (up[1:].size))


def test_gilbert_elliott_rate_and_burst_length():
    n, steps = 40, 300
    lo = LinkLoss(loss=0.0, burst_enter=0.05, burst_exit=0.25, burst_loss=1.0)
    draws = LinkDraws(lo, n, extra_stream(5, CHANNEL_STREAM))
    a, b = _links(n)
    down = ~np.array([draws.up(t, a, b) for t in range(steps)])
    # At one step the links are independent, each in the stationary distribution.
    p = lo.stationary_loss
    for t in (0, 150, 299):
        assert abs(down[t].mean() - p) <= Z * np.sqrt(p * (1 - p) / down[t].size)
    # With burst_loss 1 and loss 0 a link is down exactly while bad: a bad spell lasts a
    # geometric number of steps with mean 1 / burst_exit.
    runs = []
    for col in down.T:
        edges = np.flatnonzero(np.diff(np.concatenate([[0], col.astype(int), [0]])))
        starts, ends = edges[::2], edges[1::2]
        inner = (starts > 0) & (ends < steps)     # spells seen from start to end
        runs.extend((ends - starts)[inner].tolist())
    runs_a = np.array(runs, dtype=float)
    mean, sd = 1.0 / lo.burst_exit, np.sqrt(1.0 - lo.burst_exit) / lo.burst_exit
    assert abs(runs_a.mean() - mean) <= Z * sd / np.sqrt(runs_a.size)


def test_loss_through_the_network_and_shared_fate():
    """Messages over a lossy range channel arrive with probability 1 - loss; a report and
    a message over one link at one step share their fate (the same draws)."""
    n, steps, loss = 12, 60, 0.4
    ch = RangeChannel(5000.0, loss=LinkLoss(loss))
    net = Network(ch, n, rng=extra_stream(9, CHANNEL_STREAM))
    draws = LinkDraws(ch.loss, n, extra_stream(9, CHANNEL_STREAM))
    dist = _distances(np.zeros((n, 2)))          # everybody within range
    got = 0
    for t in range(steps):
        net.send([Message(k, t) for k in range(n)], dist)
        for r in range(n):
            heard = {m.sender for m in net.receive(r, t)}
            want = {k for k in range(n) if k != r
                    and draws.up(t, np.array([k]), np.array([r]))[0]}
            assert heard == want
            got += len(heard)
    p, trials = 1 - loss, steps * n * (n - 1)
    assert abs(got / trials - p) <= Z * np.sqrt(p * (1 - p) / trials)


def test_no_draw_when_nothing_can_be_lost():
    class Refuses:
        def __getattr__(self, name):
            raise AssertionError("a lossless channel must not draw")
    net = Network(RangeChannel(5000.0, delay=2), 2, rng=Refuses())  # type: ignore[arg-type]
    net.send([Message(0, 0)], _distances([(0, 0), (1, 0)]))
    assert [m.sender for m in net.receive(1, 2)] == [0]


# --------------------------------------------------------------------------- delays, reach
def _bfs_hops(adj, src):
    hops = {src: 0}
    todo = deque([src])
    while todo:
        u = todo.popleft()
        for v in np.flatnonzero(adj[u]).tolist():
            if v not in hops:
                hops[v] = hops[u] + 1
                todo.append(v)
    return hops


def test_delays_are_exact():
    net = Network(RangeChannel(5000.0, delay=3), 2)
    d = _distances([(0, 0), (100, 0)])
    net.send([Message(0, 4)], d)
    for t in (4, 5, 6):
        assert net.receive(1, t) == ()
    assert [m.step for m in net.receive(1, 7)] == [4]
    bc = Network(BroadcastChannel(delay=2), 3)
    bc.send([Message(1, 0)], _distances([(0, 0), (1e6, 0), (-1e6, 0)]))  # any distance
    assert bc.receive(0, 1) == () and bc.receive(2, 1) == ()
    assert [m.sender for m in bc.receive(0, 2)] == [1] == [m.sender for m in bc.receive(2, 2)]


def test_mesh_relays_within_the_component_with_hop_delays():
    # A chain 0-1-2-3 at 4000 apart (R3 = 5000), robot 4 far away.
    xy = [(0, 0), (4000, 0), (8000, 0), (12000, 0), (50000, 0)]
    ch = MeshChannel(5000.0, delay=1, hop_delay=2)
    net = Network(ch, 5)
    net.send([Message(0, 10)], _distances(xy))
    arrivals = {}
    for t in range(10, 30):
        for r, got in _delivered(net, 5, t).items():
            if got:
                arrivals[r] = t
    # h hops: delay + hop_delay * (h - 1) after sending; 4 is in no component of 0's.
    assert arrivals == {1: 11, 2: 13, 3: 15}


@pytest.mark.parametrize("seed", range(6))
def test_nothing_arrives_beyond_the_topology(seed):
    rng = np.random.default_rng(seed)
    n = 25
    xy = rng.uniform(-15000, 15000, (n, 2))
    dist = _distances(xy)
    adj = dist <= 5000.0
    np.fill_diagonal(adj, False)
    for ch in (RangeChannel(5000.0), MeshChannel(5000.0, hop_delay=1)):
        net = Network(ch, n)
        net.send([Message(k, 0) for k in range(n)], dist)
        heard = {r: set() for r in range(n)}
        for t in range(n + 1):
            for r, got in _delivered(net, n, t).items():
                heard[r] |= {k for k, _ in got}
        for k in range(n):
            if isinstance(ch, MeshChannel):
                want = set(_bfs_hops(adj, k)) - {k}
            else:
                want = set(np.flatnonzero(adj[k]).tolist())
            assert {r for r in range(n) if k in heard[r]} == want


def test_mesh_hops_match_breadth_first_search():
    rng = np.random.default_rng(11)
    n = 30
    xy = rng.uniform(-12000, 12000, (n, 2))
    dist = _distances(xy)
    adj = (dist <= 5000.0) & ~np.eye(n, dtype=bool)
    ch = MeshChannel(5000.0, delay=0, hop_delay=1)
    i, k = np.nonzero(adj)
    snd, rcv, due = ch.deliveries(np.arange(n), (i, k), n, 0, None)
    got = {(int(s), int(r)): int(d) for s, r, d in zip(snd, rcv, due, strict=True)}
    want = {(s, r): h - 1 for s in range(n) for r, h in _bfs_hops(adj, s).items() if r != s}
    assert got == want


# --------------------------------------------------------------------------- max_items
class _Listing(Message):
    """A message with ``items`` entries, cut by keeping the first ones."""

    def __init__(self, sender, step, items, cuttable=True):
        super().__init__(sender, step)
        object.__setattr__(self, "items", tuple(items))
        object.__setattr__(self, "cuttable", cuttable)

    @property
    def size(self):
        return len(self.items)

    def truncated(self, max_items):
        return _Listing(self.sender, self.step, self.items[:max_items]) if self.cuttable \
            else None


def test_max_items_truncates_or_refuses():
    net = Network(RangeChannel(5000.0, max_items=2), 2)
    d = _distances([(0, 0), (10, 0)])
    net.send([_Listing(0, 0, [1, 2, 3]), _Listing(0, 0, [4, 5, 6], cuttable=False),
              _Listing(0, 0, [7])], d)
    got = net.receive(1, 0)
    assert [m.items for m in got] == [(1, 2), (7,)]
    assert Message(0, 0).size == 0 and Message(0, 0).truncated(1) is not None


# --------------------------------------------------------------------------- silent
def test_silent_robot_sends_nothing_from_its_step_on():
    ch = RangeChannel(5000.0, silent=((1, 3),))
    net = Network(ch, 3)
    d = _distances([(0, 0), (10, 0), (20, 0)])
    for t in range(6):
        net.send([Message(k, t) for k in range(3)], d)
        got = _delivered(net, 3, t)
        assert (1 in {k for k, _ in got[0]}) == (t < 3)
        assert {k for k, _ in got[1]} == {0, 2}       # it still hears


def test_silent_robot_relays_nothing_over_a_mesh():
    xy = [(0, 0), (4000, 0), (8000, 0)]       # 0 - 1 - 2: robot 1 is the only relay
    net = Network(MeshChannel(5000.0, hop_delay=0, silent=((1, 2),)), 3)
    for t in range(4):
        net.send([Message(0, t)], _distances(xy))
        got = _delivered(net, 3, t)
        assert [k for k, _ in got[1]] == [0]                 # it still hears
        assert [k for k, _ in got[2]] == ([0] if t < 2 else [])


# --------------------------------------------------------------------------- views
_ROBOTS = np.array([[0.0, 0, 10, 0], [4000.0, 0, 0, 5], [8000.0, 0, 0, 0]])
_TARGETS = np.array([[0.0, 100, 0, 0], [4000.0, 2000, 0, 0], [8000.0, 2500, 0, 0]])


def _views_over(sc, frames):
    sharing = Sharing(sc, rng=extra_stream(sc.seed, CHANNEL_STREAM))
    return [build_views(sc, r, t, step=s, sharing=sharing)
            for s, (r, t) in enumerate(frames)]


def _moving(steps):
    """Frames where robots and targets move by (10 * step) in x."""
    return [(_ROBOTS + [10.0 * s, 0, 0, 0], _TARGETS + [10.0 * s, 0, 0, 0])
            for s in range(steps)]


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing", "global"])
@pytest.mark.parametrize("indexed", [False, True])
def test_seed_channel_through_sharing_is_the_direct_rule(knowledge, indexed):
    """The report path with the seed's channel gives the direct rule's views bit for bit
    (so the two paths define the same thing); ages are all 0."""
    rng = np.random.default_rng(4)
    n_r, n_t = 30, 90
    sc = Scenario(n_robots=n_r, n_targets=n_t, knowledge=knowledge)
    robots = np.column_stack([rng.normal(0, 6000, (n_r, 2)), rng.normal(0, 100, (n_r, 2))])
    targets = np.column_stack([rng.normal(0, 6000, (n_t, 2)), rng.normal(0, 90, (n_t, 2))])
    geo = Geometry.of(robots, targets, indexed=indexed)
    direct = build_views(sc, robots, targets, 2, geo)
    geo = Geometry.of(robots, targets, indexed=indexed)
    shared = build_views(sc, robots, targets, 2, geo, sharing=Sharing(sc))
    for a, b in zip(direct, shared, strict=True):
        for f in ("teammate_ids", "teammates", "teammate_observed_counts", "target_ids",
                  "targets", "observed_by_self", "observed_by_teammate", "teammate_ages",
                  "target_ages"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
        assert not b.teammate_ages.any() and not b.target_ages.any()


def test_delayed_reports_carry_the_sent_state_and_its_age():
    sc = Scenario(n_robots=3, n_targets=3, channel=Channel(delay=2))
    frames = _moving(6)
    views = _views_over(sc, frames)
    assert all(v.n_teammates == 0 for v in views[0] + views[1])
    for s in range(2, 6):
        v0 = views[s][0]
        assert v0.teammate_ids.tolist() == [1]
        np.testing.assert_array_equal(v0.teammates[0], frames[s - 2][0][1])
        assert v0.teammate_ages.tolist() == [2]


def test_mesh_reports_are_relayed_with_hop_delay():
    sc = Scenario(n_robots=3, n_targets=3, knowledge="sensing",
                  channel=Channel(topology="mesh", delay=1, hop_delay=2))
    frames = _moving(8)
    views = _views_over(sc, frames)
    v0 = views[7][0]
    # Robot 2 is 8000 away (two hops): its state is 1 + 2 steps old.
    assert v0.teammate_ids.tolist() == [1, 2] and v0.teammate_ages.tolist() == [1, 3]
    np.testing.assert_array_equal(v0.teammates[1], frames[4][0][2])
    # Target 2, sensed only by robot 2, is known to robot 0 from that report, aged.
    j = v0.target_ids.tolist().index(2)
    assert v0.target_ages[j] == 3 and not v0.observed_by_self[j]
    np.testing.assert_array_equal(v0.targets[j], frames[4][1][2])
    assert v0.observed_by_teammate[j]


def test_silent_robot_drops_out_of_the_views():
    sc = Scenario(n_robots=3, n_targets=3, faults=(Fault(1, 3, "silent"),))
    views = _views_over(sc, _moving(6))
    for s in range(6):
        assert (1 in views[s][0].teammate_ids.tolist()) == (s < 3)
        assert views[s][1].teammate_ids.tolist() == [0, 2]   # it still hears


def test_report_max_items_keeps_the_closest_targets():
    targets = np.array([[4000.0, 300, 0, 0], [4000.0, 100, 0, 0], [4000.0, 200, 0, 0]])
    sc = Scenario(n_robots=3, n_targets=3, knowledge="sensing", channel=Channel(max_items=2))
    v0 = build_views(sc, _ROBOTS, targets, 0, sharing=Sharing(sc))[0]
    # Robot 1 senses all three; its report carries the two closest (targets 1 and 2).
    assert sorted(v0.target_ids.tolist()) == [1, 2]


def test_lossy_views_lose_what_the_links_lose():
    sc = Scenario(n_robots=3, n_targets=3, seed=7, channel=Channel(loss=0.5))
    views = _views_over(sc, _moving(40))
    draws = LinkDraws(LinkLoss(0.5), 3, extra_stream(7, CHANNEL_STREAM))
    for s in range(40):
        up = draws.up(s, np.array([1]), np.array([0]))[0]
        assert (1 in views[s][0].teammate_ids.tolist()) == bool(up)


# --------------------------------------------------------------------------- runs
CHANNELS = {
    "mesh": Channel(topology="mesh", delay=1),
    "broadcast": Channel(topology="broadcast", delay=2),
    "lossy": Channel(loss=0.3, delay=2),
    "burst": Channel(topology="mesh", loss=0.1, burst_enter=0.1, burst_exit=0.3),
    "max_items": Channel(max_items=1),
}


@pytest.mark.parametrize("channel", list(CHANNELS), ids=list(CHANNELS))
@pytest.mark.parametrize("name", ["acmommt", "local", "random", "learned", "mpc-coop"])
def test_every_controller_runs_deterministically_under_every_channel(name, channel):
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate
    sc = Scenario(n_robots=4, n_targets=6, work_radius=9000.0, steps=12, seed=3,
                  channel=CHANNELS[channel], faults=(Fault(1, 5, "silent"),))
    a = simulate(sc, make_controller(name))
    b = simulate(sc, make_controller(name))
    np.testing.assert_array_equal(a.robots, b.robots)
    assert a.config["channel"] == CHANNELS[channel].__dict__


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mpc-seed", "mpc", "mpc-central"])
def test_mpc_controllers_run_under_a_lossy_delayed_mesh(name):
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate
    sc = Scenario(n_robots=3, n_targets=4, work_radius=9000.0, steps=4, seed=2,
                  channel=Channel(topology="mesh", loss=0.3, delay=2),
                  faults=(Fault(0, 2, "silent"),))
    a = simulate(sc, make_controller(name))
    b = simulate(sc, make_controller(name))
    np.testing.assert_array_equal(a.robots, b.robots)


@pytest.mark.parametrize("override, field", [
    ("channel.topology=star", "scenario.channel.topology"),
    ("channel.delay=-1", "scenario.channel.delay"),
    ("channel.burst_exit=1.5", "scenario.channel.burst_exit"),
    ('faults=[{"robot": 5, "step": 1, "kind": "silent"}]', "scenario.faults[0].robot"),
])
def test_cli_bad_channel_input_is_one_line(tmp_path, override, field):
    out = tmp_path / "run.npz"
    proc = subprocess.run([sys.executable, "-m", "cmommt", "run", "--steps", "3",
                           "--scenario", override, "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], lines
    assert not out.exists()


def test_cli_runs_a_mesh_with_a_silent_robot(tmp_path):
    out = tmp_path / "run.npz"
    proc = subprocess.run([sys.executable, "-m", "cmommt", "run", "--steps", "5",
                           "--robots", "3", "--scenario", "channel.topology=mesh",
                           "--scenario", "channel.loss=0.2", "--scenario",
                           'faults=[{"robot": 1, "step": 2, "kind": "silent"}]',
                           "--no-progress", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert out.exists() and "A-metric" in proc.stdout


@pytest.mark.slow
def test_lossy_runs_are_the_same_on_one_and_two_local_workers():
    """Losses are drawn from the run's seed, never from a process: a small sweep on the
    local engine gives the same trajectories with 1 and 2 workers, and as in-process."""
    from functools import partial

    from cmommt.controllers import make_controller
    from cmommt.experiments.engines import make_engine
    from cmommt.sim.simulator import simulate
    scenarios = [Scenario(n_robots=4, n_targets=6, work_radius=9000.0, steps=20, seed=s,
                          channel=Channel(topology="mesh", loss=0.3, burst_enter=0.1,
                                          burst_exit=0.4, delay=1),
                          faults=(Fault(2, 7, "silent"),)) for s in range(4)]
    fn = partial(simulate, controller=make_controller("acmommt"))
    want = {sc.seed: fn(sc).robots for sc in scenarios}
    for workers in (1, 2):
        with make_engine("local", workers) as engine:
            got = {r.config["seed"]: r.robots for r in engine.imap_unordered(fn, scenarios)}
        assert got.keys() == want.keys()
        for seed, robots in got.items():
            np.testing.assert_array_equal(robots, want[seed])


def test_channel_benchmark_runs(capsys):
    from benchmark_scripts import load_benchmark
    bench = load_benchmark("bench_channel")
    bench.main(["--robots", "6", "--steps", "2"])
    out = capsys.readouterr().out
    assert "load average" in out and out.count("\n    6  ") == len(bench.CHANNELS)


def test_env_carries_reports_over_the_channel_as_simulate_does():
    pytest.importorskip("pettingzoo")
    from cmommt.controllers import make_controller
    from cmommt.rl.env import CmommtParallelEnv
    from cmommt.rl.policy import ControllerPolicy, run_episode
    from cmommt.sim.simulator import simulate
    sc = Scenario(n_robots=4, n_targets=6, work_radius=9000.0, steps=15, seed=6,
                  channel=Channel(topology="mesh", loss=0.3, delay=1),
                  faults=(Fault(3, 4, "silent"),))
    res, _ = run_episode(CmommtParallelEnv(sc), ControllerPolicy("acmommt", {}), seed=sc.seed)
    np.testing.assert_array_equal(res.robots, simulate(sc, make_controller("acmommt")).robots)
