"""The static A-metric bound against brute force, the simulator and every controller."""

from __future__ import annotations

import functools
import itertools
import math
import operator

import numpy as np
import pytest

from cmommt.analysis.bound import (
    BoundResult,
    max_coverage,
    maximal_sets,
    proven_bound,
    scenario_bound,
    scenario_target_trajectory,
    static_bound,
)
from cmommt.config import Scenario
from cmommt.controllers import available_controllers, make_controller
from cmommt.errors import UsageError
from cmommt.sim.simulator import simulate

R = 2600.0


# ----------------------------------------------------------------------------- references

def _candidates(points: np.ndarray, radius: float) -> list[tuple[float, float]]:
    """Every candidate centre, by the definition: on a target, or two targets on the rim."""
    out = [(float(x), float(y)) for x, y in points]
    for (x1, y1), (x2, y2) in itertools.combinations(points, 2):
        d = math.hypot(x2 - x1, y2 - y1)
        if d > 2 * radius * (1 + 1e-9):
            continue
        h = math.sqrt(max(radius * radius - d * d / 4, 0.0))
        mx, my = (x1 + x2) / 2, (y1 + y2) / 2
        ux, uy = ((y1 - y2) / d, (x2 - x1) / d) if d > 0 else (0.0, 0.0)
        out += [(mx + h * ux, my + h * uy), (mx - h * ux, my - h * uy)]
    return out


def _mask(centre: tuple[float, float], points: np.ndarray, radius: float) -> int:
    d = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    return sum(1 << int(j) for j in np.flatnonzero(d <= radius))


def _best_of(masks: set[int], k: int) -> int:
    """Exhaustive: the most elements any k of ``masks`` cover together."""
    masks = sorted(masks)
    return max(functools.reduce(operator.or_, c, 0).bit_count()
               for c in itertools.combinations_with_replacement(masks, min(k, len(masks))))


def _maximal(masks: set[int]) -> set[int]:
    return {m for m in masks if not any(m != o and m & o == m for o in masks)}


def _exhaustive(points: np.ndarray, k: int, radius: float = R) -> int:
    """The bound by exhaustive search over all k-combinations of candidate discs (the
    coverage test 1e-7 wider than R, as the module's numerical slack is)."""
    masks = {_mask(c, points, radius * (1 + 1e-7)) for c in _candidates(points, radius)}
    return _best_of(masks, k)


def _scenes(rng: np.random.Generator, count: int, n: int, side: float) -> np.ndarray:
    return rng.uniform(0.0, side, size=(count, n, 2))


# ----------------------------------------------------------------------------- brute force

@pytest.mark.parametrize("n_targets", [1, 2, 3, 5, 8])
def test_equals_exhaustive_search_over_candidate_discs(n_targets: int) -> None:
    rng = np.random.default_rng(100 + n_targets)
    scenes = _scenes(rng, 40, n_targets, 4 * R)
    for k in (1, 2, 3):
        got = static_bound(scenes, k, R).covered
        want = [_exhaustive(p, k) for p in scenes]
        assert got.tolist() == want


@pytest.mark.parametrize("n_robots", [1, 2, 3])
def test_no_grid_placement_beats_the_bound(n_robots: int) -> None:
    rng = np.random.default_rng(7 + n_robots)
    scenes = _scenes(rng, 12, 7, 3.5 * R)
    bound = static_bound(scenes, n_robots, R).covered
    for points, b in zip(scenes, bound):
        lo, hi = points.min(axis=0) - R, points.max(axis=0) + R
        gx = np.arange(lo[0], hi[0], R / 12)
        gy = np.arange(lo[1], hi[1], R / 12)
        masks = {_mask((x, y), points, R) for x in gx for y in gy}
        assert _best_of(_maximal(masks), n_robots) <= b


def test_degenerate_scenes_have_their_known_bounds() -> None:
    far = 50 * R
    cases = [
        # coincident targets: one disc takes them all
        (np.array([[0.0, 0.0]] * 5 + [[far, 0.0]]), 1, 5),
        (np.array([[0.0, 0.0]] * 5 + [[far, 0.0]]), 2, 6),
        # a pair exactly 2 R1 apart: only the midpoint disc holds both (on its rim)
        (np.array([[0.0, 0.0], [2 * R, 0.0]]), 1, 2),
        (np.array([[1e4, -3e4], [1e4 + 2 * R, -3e4]]), 1, 2),
        # a pair just beyond 2 R1: never both
        (np.array([[0.0, 0.0], [2 * R * (1 + 1e-5), 0.0]]), 1, 1),
        # collinear at spacing R1: a disc centred on the 2nd holds 1st to 3rd
        (np.array([[i * R, 0.0] for i in range(5)]), 1, 3),
        (np.array([[i * R, 0.0] for i in range(5)]), 2, 5),
        # three on a circle of radius R1 (rim of the disc at the origin), none inside
        (np.array([[R * math.cos(a), R * math.sin(a)] for a in (0.3, 2.0, 4.1)]), 1, 3),
        # a square of side 2 R1 / sqrt 2 (diagonal 2 R1): all four on one rim
        (np.array([[0.0, 0.0], [R * math.sqrt(2), 0.0], [0.0, R * math.sqrt(2)],
                   [R * math.sqrt(2), R * math.sqrt(2)]]), 1, 4),
    ]
    for points, k, want in cases:
        traj = np.stack([points, points])
        assert static_bound(traj, k, R).covered.tolist() == [want, want], (points, k)
        assert _exhaustive(points, k) == want


def test_large_coordinates_and_clusters_far_apart() -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        centres = rng.uniform(-4e5, 4e5, size=(3, 2))
        pts = np.concatenate([c + rng.normal(0, R, size=(3, 2)) for c in centres])
        for k in (1, 2, 3):
            assert static_bound(np.stack([pts, pts]), k, R).covered[0] == _exhaustive(pts, k)


def test_maximal_sets_are_the_maximal_candidate_masks() -> None:
    rng = np.random.default_rng(11)
    scenes = _scenes(rng, 25, 6, 3 * R)
    for points, got in zip(scenes, maximal_sets(scenes, R)):
        masks = {_mask(c, points, R * (1 + 1e-7)) for c in _candidates(points, R)}
        assert sorted(got) == sorted(_maximal(masks))


def test_many_targets_use_several_words() -> None:
    """More than 64 targets: bitmasks span several words; compare with 1 disc exactly."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 30 * R, size=(70, 2))
    pts[65:] = pts[0] + rng.uniform(-R / 3, R / 3, size=(5, 2))   # a clump with target 0
    traj = np.stack([pts, pts])
    masks = {_mask(c, pts, R * (1 + 1e-7)) for c in _candidates(pts, R)}
    assert static_bound(traj, 1, R).covered[0] == max(m.bit_count() for m in masks)
    assert static_bound(traj, 2, R).covered[0] == _best_of(_maximal(masks), 2)


# ----------------------------------------------------------------------------- max coverage

def test_max_coverage_matches_brute_force_on_both_exact_methods() -> None:
    rng = np.random.default_rng(0)
    stats: dict[str, int] = {}
    for _ in range(60):
        n_el, n_sets = int(rng.integers(3, 13)), int(rng.integers(1, 12))
        sets = [int(rng.integers(1, 2 ** n_el)) & int(rng.integers(1, 2 ** n_el))
                for _ in range(n_sets)]
        for k in range(5):
            want = _best_of({s for s in sets if s}, k) if k else 0
            assert max_coverage(sets, k, stats=stats) == want
            assert max_coverage(sets, k, node_limit=0) == want        # the MILP fallback
            assert max_coverage(sets, k, node_limit=2) == want        # budget mid-search
    assert stats.get("bb", 0) > 0


def test_max_coverage_rejects_negative_k() -> None:
    with pytest.raises(ValueError, match="k must be"):
        max_coverage([1, 2], -1)


# ----------------------------------------------------------------------------- trajectories

TRAJECTORY_CASES = [
    Scenario(n_robots=2, n_targets=8, work_radius=1000.0, steps=80, seed=1,
             turn_probability=0.3),
    Scenario(n_robots=3, n_targets=3, work_radius=20000.0, steps=40, seed=2),
    Scenario(n_robots=1, n_targets=5, work_radius=5000.0, steps=50, seed=3, dt=0.5,
             max_turn_angle_deg=180.0, target_max_speed=400.0),
]


@pytest.mark.parametrize("scenario", TRAJECTORY_CASES)
@pytest.mark.parametrize("controller", ["acmommt", "random", "local"])
def test_target_trajectory_equals_the_simulator_bit_for_bit(scenario: Scenario,
                                                            controller: str) -> None:
    sim = simulate(scenario, make_controller(controller)).targets
    mine = scenario_target_trajectory(scenario)
    assert mine.dtype == sim.dtype and mine.shape == sim.shape
    assert np.array_equal(mine, sim)
    assert mine.tobytes() == sim.tobytes()


@pytest.mark.parametrize("controller", available_controllers())
def test_bound_holds_at_every_step_of_every_controller(controller: str,
                                                       tmp_path) -> None:
    from cmommt.sim.result import RunResult

    sc = Scenario(n_robots=2, n_targets=6, work_radius=3000.0, steps=12, seed=4,
                  start_square=1000.0)
    path = simulate(sc, make_controller(controller)).save(tmp_path / "run.npz")
    run = RunResult.load(path)
    b = static_bound(run.targets, run.n_robots, run.config["observation_range"])
    assert (b.covered >= run.observed.sum(axis=1)).all()
    assert b.a_bound >= run.a_metric
    assert scenario_bound(sc).covered.tolist() == b.covered.tolist()


def test_cached_structures_give_the_per_step_values() -> None:
    """Values reused across steps (identical cluster structures) equal a fresh computation."""
    sc = Scenario(n_robots=5, n_targets=20, work_radius=5000.0, steps=60, seed=9)
    traj = scenario_target_trajectory(sc)
    whole = static_bound(traj, 5, R).covered
    fresh = [static_bound(traj[[t, t]], 5, R).covered[0] for t in range(traj.shape[0])]
    assert whole.tolist() == fresh


def test_as_many_robots_as_targets_cover_all() -> None:
    sc = Scenario(n_robots=4, n_targets=4, work_radius=50000.0, steps=30, seed=1)
    b = scenario_bound(sc)
    assert b.covered.tolist() == [4] * 31 and b.a_bound == 1.0


# ----------------------------------------------------------------------------- bad input

def test_bad_input_is_one_line_usage_error() -> None:
    traj = np.zeros((5, 3, 2))
    with pytest.raises(UsageError, match="no targets"):
        static_bound(np.zeros((5, 0, 4)), 2, R)
    with pytest.raises(UsageError, match="n_robots"):
        static_bound(traj, 0, R)
    with pytest.raises(UsageError, match="observation_range"):
        static_bound(traj, 1, 0.0)
    with pytest.raises(UsageError, match="T >= 1"):
        static_bound(traj[:1], 1, R)
    bad = traj.copy()
    bad[2, 1, 0] = np.nan
    with pytest.raises(UsageError, match="finite"):
        static_bound(bad, 1, R)
    with pytest.raises(UsageError, match="shape"):
        static_bound(np.zeros((5, 3)), 1, R)


def test_bound_result_is_validated_and_frozen() -> None:
    b = BoundResult(covered=np.array([3, 2, 1]), n_robots=1, n_targets=3, radius=R)
    assert b.a_bound == pytest.approx(0.5) and b.steps == 2
    with pytest.raises(ValueError):
        b.covered[0] = 1
    with pytest.raises(ValueError, match="counts"):
        BoundResult(covered=np.array([4, 1]), n_robots=1, n_targets=3, radius=R)
    with pytest.raises(ValueError, match="int array"):
        BoundResult(covered=np.array([1.0, 1.0]), n_robots=1, n_targets=3, radius=R)


# ----------------------------------------------------------------------------- proven bound

def _random_trajectory(rng, steps, n, spread):
    """Targets drifting from clumps (crowded clusters) to spread-out scenes."""
    base = rng.uniform(-spread, spread, (n, 2))
    base[: n // 2] = rng.normal(0.0, 1500.0, (n // 2, 2))     # a crowded clump
    drift = rng.normal(0.0, 120.0, (n, 2))
    return np.stack([base + drift * t for t in range(steps + 1)])


@pytest.mark.parametrize("seed", range(8))
def test_proven_bound_is_at_least_the_exact_bound(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(6, 30)), int(rng.integers(1, 6))
    xy = _random_trajectory(rng, 6, n, float(rng.choice([4000.0, 12000.0, 30000.0])))
    exact = static_bound(xy, k, 2600.0)
    for exact_max in (1, 4, 48):           # 1: every cluster of 2+ targets loose
        proven = proven_bound(xy, k, 2600.0, exact_max=exact_max)
        assert proven.method == "proven"
        assert np.all(proven.covered >= exact.covered)
        assert proven.a_bound >= exact.a_bound
    # With every cluster small enough, the proven bound is the exact one.
    full = proven_bound(xy, k, 2600.0, exact_max=n)
    assert np.array_equal(full.covered, exact.covered) and full.exact_steps == xy.shape[0]


def test_loose_cluster_values_are_upper_bounds_against_brute_force() -> None:
    from scipy.sparse import csr_matrix

    from cmommt.analysis.bound import _loose_values
    from cmommt.sim.neighbours import pairs_within

    rng = np.random.default_rng(4)
    for _ in range(6):
        xy = rng.normal(0.0, 3000.0, (12, 2))
        sets = maximal_sets(xy[None], 2600.0)[0]
        close = pairs_within(xy, xy, 2.0 * 2600.0 * (1 + 1e-6), same=True)
        g = csr_matrix((np.ones(len(close)), (close.i, close.j)), shape=(12, 12))
        vals = _loose_values(np.arange(12), g.indptr, g.indices, 5)
        for k in range(len(vals)):
            best = max((bin(sum_or(c)).count("1") for c in
                        itertools.combinations(sets, min(k, len(sets)))), default=0)
            assert vals[k] >= best


def sum_or(masks):
    out = 0
    for m in masks:
        out |= m
    return out


def test_proven_bound_costs_no_quadratic_masks_on_a_crowd() -> None:
    # 300 targets in one clump: the exact bound builds ~45000 candidate masks per step;
    # the proven one bounds the clump from its close pairs alone.
    rng = np.random.default_rng(1)
    xy = rng.normal(0.0, 800.0, (2, 300, 2))
    b = proven_bound(xy, 3, 2600.0)
    assert b.covered.tolist() == [300, 300] and b.exact_steps == 0
