"""Exact speed-ups of the CMOMMT MILP (issue 6) give the plain formulation's optimum.

For a few dozen seeded random states of small sizes, every option of
:class:`CmommtModelParams` that claims exactness (alone and all together, with and without
a MIP start) must return the plain formulation's optimal objective within the MIP gap, and
its decoded plan must satisfy the plain model's equations (2)-(14).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cmommt.errors import ConfigError
from cmommt.mld import CmommtMILPModel, CmommtModelParams

import cmommt.solvers as solvers

FLAGS = ("fixed_targets", "reach_bounds", "continuous_s", "drop_nonbinding_rows")
ALL = {f: True for f in FLAGS}
GAP = 1e-6
# The seed's defaults, and a small arena where observing or not is decided within a step.
ARENAS = {
    "seed": CmommtModelParams(),
    "small": CmommtModelParams(work_radius=3000.0, observation_range=600.0, q_z=1e-3,
                               u_max=60.0, v_max=150.0),
}
SIZES = [(1, 2, 3), (2, 3, 2), (2, 2, 3), (3, 3, 2)]
STATES_PER_SIZE = 4


def states(params: CmommtModelParams, nr: int, nt: int, count: int, seed: int):
    """Robots in a disc of radius R_work/4 with speeds up to v_max; targets within 2 R1 of a
    robot, speeds up to 0.75 v_max (the benchmark's generator, scaled to the arena)."""
    rng = np.random.default_rng([seed, nr, nt])
    rad = params.work_radius / 4.0
    out = []
    for _ in range(count):
        def disc(n, r):
            rr = r * np.sqrt(rng.uniform(size=n))
            a = rng.uniform(0, 2 * np.pi, n)
            return np.column_stack([rr * np.cos(a), rr * np.sin(a)])
        robots = np.column_stack([disc(nr, rad), disc(nr, params.v_max)])
        pos = robots[rng.integers(0, nr, nt), :2] + disc(nt, 2 * params.observation_range)
        targets = np.column_stack([pos, disc(nt, 0.75 * params.v_max)])
        out.append((robots, targets))
    return out


def session(model):
    return solvers.get_backend("highs")(model.milp,
                                        solvers.SolverOptions(mip_rel_gap=GAP, threads=1))


CASES = [(arena, size, i) for arena in ARENAS for size in SIZES for i in range(STATES_PER_SIZE)]


@pytest.fixture(scope="module")
def models():
    """Models and sessions per (arena, size, variant), built once for the module."""
    cache = {}

    def get(arena, size, variant):
        key = (arena, size, variant)
        if key not in cache:
            params = dataclasses.replace(ARENAS[arena], **VARIANTS[variant])
            m = CmommtMILPModel(*size, params)
            cache[key] = (m, session(m))
        return cache[key]
    return get


VARIANTS = {"plain": {}, **{f: {f: True} for f in FLAGS}, "all": ALL}


@pytest.mark.parametrize("arena, size, i", CASES,
                         ids=[f"{a}-{'x'.join(map(str, s))}-{i}" for a, s, i in CASES])
def test_exact_options_keep_the_plain_optimum(models, arena, size, i):
    robots, targets = states(ARENAS[arena], size[0], size[1], STATES_PER_SIZE, seed=7)[i]
    plain, ps = models(arena, size, "plain")
    plain.write_state(ps, robots, targets)
    ref = ps.solve()
    assert ref.status is solvers.Status.OPTIMAL
    ref_plan = plain.decode(ref.x)
    tol = 2 * GAP * max(1.0, abs(ref.objective)) + 1e-7
    for variant in VARIANTS:
        if variant == "plain":
            continue
        m, s = models(arena, size, variant)
        starts = [None]
        if variant == "all":
            starts.append(m.shifted_start(robots, targets, ref_plan.inputs))
            starts.append(m.solution_from_inputs(robots, targets, ref_plan.inputs))
            assert starts[-1] is not None, "the plain optimum must be a valid start"
        for start in starts:
            m.write_state(s, robots, targets)
            res = s.solve(mip_start=start)
            assert res.status is solvers.Status.OPTIMAL, (variant, res.message)
            plan = m.decode(res.x)
            assert plan.objective == pytest.approx(ref.objective, abs=tol), variant
            report = plain.check_feasible(plan, robots=robots, targets=targets)
            assert report.ok, (variant, report.failed())
            # The objective is that of the plan's own s, h, u under the plain cost (18).
            assert plain.evaluate_cost(plan, from_states=False) == pytest.approx(
                plan.objective, rel=1e-9, abs=1e-9)
            # and never above the solver's vector (canonical s, h only lower the cost).
            assert plan.objective <= m.milp.objective_value(res.x) + 1e-9


def test_reach_bounds_contain_the_plain_optimum():
    """The per-call bounds of ``reach_bounds`` hold for the plain model's optimal plans."""
    p = ARENAS["small"]
    plain = CmommtMILPModel(2, 3, 3, p)
    tight = CmommtMILPModel(2, 3, 3, dataclasses.replace(p, reach_bounds=True,
                                                         fixed_targets=True))
    s = session(plain)
    for robots, targets in states(p, 2, 3, 6, seed=11):
        plain.write_state(s, robots, targets)
        x = s.solve().x
        idx, lo, hi = tight.state_bounds(robots, targets)
        xs = x.copy()
        # d of the plain vector may exceed the polygonal distance where it costs nothing.
        plan = plain.decode(x)
        xs[tight._d_cols] = plain.polygon_distances(plan).reshape(plain.horizon + 1, -1)
        xs[tight._h_cols] = (plan.s[:, None, :] * plain.polygon_distances(plan)).reshape(
            plain.horizon + 1, -1)
        assert np.all(xs[idx] >= lo - 1e-6) and np.all(xs[idx] <= hi + 1e-6)


def test_known_optimum_when_coasting_observes_everything():
    p = ARENAS["seed"]
    m = CmommtMILPModel(2, 3, 4, dataclasses.replace(p, **ALL))
    robots = np.array([[0.0, 0.0, 50.0, 0.0], [5000.0, 0.0, -30.0, 20.0]])
    targets = np.array([[100.0, 0.0, 50.0, 0.0], [5200.0, 100.0, -30.0, 20.0],
                        [-300.0, 200.0, 40.0, 0.0]])
    x = m.known_optimum(robots, targets)
    assert x is not None and m.milp.objective_value(x) == 0.0
    s = session(m)
    m.write_state(s, robots, targets)
    assert s.solve().objective == pytest.approx(0.0, abs=1e-9)
    # A target out of reach: no known optimum.
    far = targets.copy()
    far[2, 0:2] = [15000.0, 0.0]
    assert m.known_optimum(robots, far) is None


def test_defaults_are_the_seed_formulation():
    p = CmommtModelParams()
    assert not any(getattr(p, f) for f in FLAGS)
    m = CmommtMILPModel(2, 2, 2, p)
    idx, _, _ = m.state_bounds(np.zeros((2, 4)), np.zeros((2, 4)))
    np.testing.assert_array_equal(idx, m.cftoc.initial_state_columns)
    relaxed = CmommtMILPModel(2, 2, 2, dataclasses.replace(p, continuous_s=True))
    assert relaxed.milp.num_integer == m.milp.num_integer - 2 * 3
    dropped = CmommtMILPModel(2, 2, 2, dataclasses.replace(p, drop_nonbinding_rows=True))
    # Per stage: one (12) row per target and two (14) rows per pair; 3 stages.
    assert dropped.milp.num_rows == m.milp.num_rows - 3 * (2 + 2 * 4)


@pytest.mark.parametrize("field", FLAGS)
def test_flags_must_be_bool(field):
    with pytest.raises(ConfigError) as err:
        CmommtModelParams(**{field: 1})
    assert err.value.field == field
