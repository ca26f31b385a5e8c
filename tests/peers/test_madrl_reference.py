"""The madrl-cmommt transcription (``benchmarks/peers/madrl_reference.py``, specified in
docs/peers.md) against closed forms: the unicycle step, the walls, the evaders' flight,
the way-point and start regions, and the observe rate against an independent recount."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmark_scripts import load_benchmark


@pytest.fixture(scope="module")
def ref():
    return load_benchmark("peers.madrl_reference")


def _env(ref, pursuers, evaders, p_heading=0.0, e_heading=0.0):
    env = ref.Env(np.random.RandomState(0))
    env.reset()
    env.pos = np.vstack([np.asarray(pursuers, float), np.asarray(evaders, float)])
    env.heading = np.array([p_heading] * ref.N_P + [e_heading] * ref.N_E, dtype=float)
    env.obs = env._observe()
    return env


def _far(ref, n, x0):
    return [(x0 + 0.0 * k, 1.0 + 2.3 * k) for k in range(n)]


def test_saturated_turn_closes_a_circle_of_the_minimum_radius(ref) -> None:
    env = _env(ref, [(10.0, 10.0)] + _far(ref, ref.N_P - 1, 3.0), _far(ref, ref.N_E, 17.0))
    start = env.pos[0].copy()
    far = []
    for _ in range(120):               # 2 pi / (pi/60): one full turn at pi/6 rad/s
        env.step([10.0] * ref.N_P)
        far.append(np.linalg.norm(env.pos[0] - start))
    step = float(np.float32(0.3)) * ref.DT
    radius = step / (2 * math.sin(math.pi / 120))
    assert np.linalg.norm(env.pos[0] - start) < 1e-9
    assert max(far) == pytest.approx(2 * radius, rel=1e-6)
    assert radius == pytest.approx(0.3 / (math.pi / 6), rel=1e-3)


def test_a_wall_clips_the_position_and_keeps_the_heading(ref) -> None:
    env = _env(ref, [(19.99, 10.0)] + _far(ref, ref.N_P - 1, 3.0), _far(ref, ref.N_E, 8.0))
    env.step([0.0] * ref.N_P)
    assert env.pos[0, 0] == 20.0 and env.pos[0, 1] == 10.0 and env.heading[0] == 0.0


def test_an_evader_turns_a_tenth_of_its_error_away_from_a_pursuer(ref) -> None:
    # Pursuer 0 one unit south of evader 0 (within 1.5, not within 1.25 of the wall
    # rule's reach); "away" is north, the evader heads east: error pi/2.
    env = _env(ref, [(10.0, 9.0)] + _far(ref, ref.N_P - 1, 1.0),
               [(10.0, 10.0)] + _far(ref, ref.N_E - 1, 19.0))
    assert env.obs.evader_sees[0] == [0]
    before = env.pos[ref.N_P].copy()
    env.step([0.0] * ref.N_P)
    assert env.heading[ref.N_P] == pytest.approx(0.1 * math.pi / 2, rel=1e-6)
    moved = env.pos[ref.N_P] - before
    assert np.linalg.norm(moved) == pytest.approx(0.1 * ref.DT, rel=1e-6)


def test_near_a_wall_a_fleeing_evader_goes_straight_out(ref) -> None:
    env = _env(ref, [(10.0, 0.2)] + _far(ref, ref.N_P - 1, 1.0),
               [(10.0, 0.5)] + _far(ref, ref.N_E - 1, 19.0), e_heading=math.pi)
    env.step([0.0] * ref.N_P)
    # Desired heading +y (pi/2) from pi: error -pi/2, a tenth of it per step.
    assert env.heading[ref.N_P] == pytest.approx(math.pi - 0.1 * math.pi / 2, rel=1e-7)


def test_way_points_are_uniform_on_0_16_squared(ref) -> None:
    rs = np.random.RandomState(3)
    g = np.array([ref.draw_goal(rs) for _ in range(20000)])
    assert g.min() >= 0.0 and g.max() < 16.0
    # Mean 8, sd 16/sqrt(12) = 4.62 per axis: 20000 draws give a standard error 0.033.
    assert np.all(np.abs(g.mean(axis=0) - 8.0) < 0.15)


def test_start_regions(ref) -> None:
    env = ref.Env(np.random.RandomState(5))
    p, e = [], []
    for _ in range(500):
        env.reset()
        p.append(env.pos[:ref.N_P].copy())
        e.append(env.pos[ref.N_P:].copy())
    p, e = np.concatenate(p), np.concatenate(e)
    assert p.min() >= 8.0 and p.max() <= 12.0
    in_band = (e[:, 0] < 6) | (e[:, 0] >= 14) | (e[:, 1] < 6) | (e[:, 1] >= 14)
    assert in_band.all()
    # A corner square lies in two bands: P(x < 6 and y < 6) = 2 * (1/4) * (6/20) = 0.15
    # (0.09 if the bands did not overlap); 4000 draws give a standard error 0.0056.
    corner = (e[:, 0] < 6) & (e[:, 1] < 6)
    assert abs(corner.mean() - 0.15) < 0.02
    west = e[:, 0] < 6
    # P(x < 6) = 1/4 (west) + 2 * (1/4)(6/20) (south and north bands) = 0.4 (s.e. 0.0077).
    assert abs(west.mean() - 0.4) < 0.03


def test_observe_rate_is_the_a_metric_recounted(ref, monkeypatch) -> None:
    monkeypatch.setattr(ref, "STEPS", 400)
    rs = np.random.RandomState(7)
    env = ref.Env(rs)
    env.reset()
    pursuers = [ref.RandomPursuer() for _ in range(ref.N_P)]
    seen = []
    done = False
    while not done:
        done = env.step([q.act(env, i) for i, q in enumerate(pursuers)])
        d = np.linalg.norm(env.pos[:ref.N_P, None] - env.pos[None, ref.N_P:], axis=2)
        seen.append((d <= ref.SEARCH_R).any(axis=0))
    a_metric = float(np.mean(seen))
    assert env.record.shape == (ref.N_E, 400)
    assert env.observe_rate() == pytest.approx(a_metric, abs=1e-12)
