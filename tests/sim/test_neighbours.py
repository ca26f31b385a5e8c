"""The neighbour index against brute force, and the indexed views and runs against dense.

The grid of :mod:`cmommt.sim.neighbours` must find exactly the pairs the dense distance
matrices hold, with the same distances to the bit, and the views, the A-metric and whole
runs built on it must be identical to the dense path's.  Scenes include points placed
exactly at R1, R2 and R3 (integer Pythagorean offsets, so the distances are exact).
"""

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim import views as views_mod
from cmommt.sim.neighbours import Pairs, distances, pairs_within
from cmommt.sim.simulator import simulate
from cmommt.sim.views import Geometry, build_views, observed_any

# (a, b) with a^2 + b^2 = R^2 exactly for R1 = 2600, R2 = 3000, R3 = 5000.
EXACT = {2600.0: [(2600, 0), (1000, 2400), (2400, 1000)],
         3000.0: [(3000, 0), (1800, 2400), (0, -3000)],
         5000.0: [(5000, 0), (3000, 4000), (-4000, 3000)]}


def brute_pairs(a, b, r, same=False):
    """Every pair tested: the dense matrix, then sorted by (i, d, j)."""
    d = np.sqrt(np.einsum("ijk,ijk->ij", a[:, None, 0:2] - b[None, :, 0:2],
                          a[:, None, 0:2] - b[None, :, 0:2]))
    mask = d <= r
    if same:
        np.fill_diagonal(mask, False)
    i, j = np.nonzero(mask)
    rows = sorted(zip(i.tolist(), d[i, j].tolist(), j.tolist()))
    return ([x for x, _, _ in rows], [y for _, _, y in rows], [z for _, z, _ in rows])


def boundary_scene(rng, n_r, n_t, spread):
    """Robots and targets at random, plus copies placed exactly at R1/R2/R3 of a robot."""
    robots = np.zeros((n_r, 4))
    robots[:, 0:2] = np.round(rng.uniform(-spread, spread, (n_r, 2)))
    robots[:, 2:4] = rng.normal(0.0, 100.0, (n_r, 2))
    targets = np.zeros((n_t, 4))
    targets[:, 0:2] = rng.uniform(-spread, spread, (n_t, 2))
    targets[:, 2:4] = rng.normal(0.0, 80.0, (n_t, 2))
    offsets = [o for r in (2600.0, 3000.0) for o in EXACT[r]]
    for j in range(0, n_t, 3):
        targets[j, 0:2] = robots[rng.integers(n_r), 0:2] + offsets[j % len(offsets)]
    for i in range(1, n_r, 4):
        off = EXACT[5000.0][i % 3]
        robots[i, 0:2] = robots[rng.integers(i), 0:2] + off
    return robots, targets


@pytest.mark.parametrize("seed", range(6))
def test_pairs_within_is_brute_force(seed):
    rng = np.random.default_rng(seed)
    robots, targets = boundary_scene(rng, 40, 160, 9000.0)
    for r in (2600.0, 3000.0, 5000.0, 0.0, 1e7):
        got = pairs_within(robots, targets, r)
        i, j, d = brute_pairs(robots, targets, r)
        assert got.i.tolist() == i and got.j.tolist() == j
        assert np.array_equal(got.d, np.array(d, dtype=float))   # the same floats
    for r in (5000.0, 2600.0):
        got = pairs_within(robots, robots, r, same=True)
        i, j, d = brute_pairs(robots, robots, r, same=True)
        assert got.i.tolist() == i and got.j.tolist() == j
        assert np.array_equal(got.d, np.array(d, dtype=float))


def test_pairs_within_exact_boundaries_and_edge_cases():
    a = np.array([[0.0, 0.0], [1e9, -1e9]])
    b = np.array([[3000.0, 4000.0], [3000.0, 4000.0001], [1e9 - 3000.0, -1e9 + 4000.0]])
    got = pairs_within(a, b, 5000.0)
    assert list(zip(got.i.tolist(), got.j.tolist())) == [(0, 0), (1, 2)]
    assert len(pairs_within(a, b[:0], 5000.0)) == 0
    same = np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 1.0]])
    got = pairs_within(same, same, 0.0, same=True)          # r = 0: coincident points only
    assert list(zip(got.i.tolist(), got.j.tolist())) == [(0, 1), (1, 0)]


def test_distances_equal_the_dense_matrix_bit_for_bit():
    rng = np.random.default_rng(7)
    for scale in (1.0, 3e3, 1e6, 1e9):
        a, b = rng.normal(0.0, scale, (50, 4)), rng.normal(0.0, scale, (70, 4))
        dense = Geometry.of(a, b, indexed=False).rt
        ia, ib = np.divmod(np.arange(50 * 70), 70)
        assert np.array_equal(distances(a, b, ia, ib), dense.ravel())


def test_pairs_order_breaks_distance_ties_by_index():
    i = np.array([1, 0, 0, 0, 1])
    j = np.array([4, 9, 2, 5, 0])
    d = np.array([1.0, 2.0, 2.0, 1.0, 1.0])
    p = Pairs.of(i, j, d)
    assert list(zip(p.i.tolist(), p.j.tolist())) == [(0, 5), (0, 2), (0, 9), (1, 0), (1, 4)]


def assert_same_views(a, b):
    assert len(a) == len(b)
    for va, vb in zip(a, b):
        for name in ("state", "teammate_ids", "teammates", "teammate_observed_counts",
                     "target_ids", "targets", "observed_by_self", "observed_by_teammate"):
            x, y = getattr(va, name), getattr(vb, name)
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert np.array_equal(x, y), name
        assert (va.robot, va.step) == (vb.robot, vb.step)


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing", "global"])
@pytest.mark.parametrize("seed", range(5))
def test_indexed_views_are_the_dense_views(knowledge, seed):
    rng = np.random.default_rng(100 + seed)
    # From crowded (everyone near everyone) to sparse scenes.
    spread = [1500.0, 6000.0, 20000.0, 60000.0, 9000.0][seed]
    n_r, n_t = [(30, 120), (25, 100), (60, 240), (40, 160), (3, 500)][seed]
    robots, targets = boundary_scene(rng, n_r, n_t, spread)
    sc = Scenario(n_robots=n_r, n_targets=n_t, knowledge=knowledge, work_radius=1e6)
    reach = views_mod.view_reach(sc)
    dense = Geometry.of(robots, targets, reach=reach, indexed=False)
    index = Geometry.of(robots, targets, reach=reach, indexed=True)
    assert_same_views(build_views(sc, robots, targets, 3, dense),
                      build_views(sc, robots, targets, 3, index))
    assert np.array_equal(observed_any(dense, sc.observation_range),
                          observed_any(index, sc.observation_range))


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
@pytest.mark.parametrize("spread", [800.0, 9000.0])
def test_relay_rounds_agree_on_crowded_and_sparse_scenes(knowledge, spread):
    # The relay rule tests one holder per round: crowded scenes stop after a round or two,
    # sparse ones go through many holders; both must be the dense product's answer.
    rng = np.random.default_rng(3)
    robots, targets = boundary_scene(rng, 50, 200, spread)
    sc = Scenario(n_robots=50, n_targets=200, work_radius=1e6, knowledge=knowledge)
    want = build_views(sc, robots, targets, 0, Geometry.of(robots, targets, indexed=False))
    got = build_views(sc, robots, targets, 0, Geometry.of(robots, targets, indexed=True))
    assert_same_views(want, got)
    if spread < 1000.0:
        assert np.mean([v.n_targets for v in want]) > 100   # really crowded


@pytest.mark.parametrize("controller", ["acmommt", "learned", "random"])
@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
def test_whole_runs_are_bit_identical(monkeypatch, controller, knowledge):
    # 12 robots / 48 targets on a small area: crowded at the start, spread later.
    sc = Scenario(n_robots=12, n_targets=48, work_radius=15000.0, steps=60, seed=5,
                  knowledge=knowledge)
    monkeypatch.setattr(views_mod, "INDEX_MIN_PAIRS", 10**9)
    dense = simulate(sc, make_controller(controller))
    monkeypatch.setattr(views_mod, "INDEX_MIN_PAIRS", 0)
    index = simulate(sc, make_controller(controller))
    for name in ("robots", "targets", "accelerations", "observed", "roles"):
        assert np.array_equal(getattr(dense, name), getattr(index, name)), name
    assert dense.a_metric == index.a_metric
