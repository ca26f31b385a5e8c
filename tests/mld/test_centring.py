"""The centring cost of the CMOMMT model (``q_center``; not in the seed, docs/mpc.md).

* ``q_center = 0`` leaves the MILP bit-identical to the model before the option existed
  (hashes of every array, taken from the code before the change).
* With ``q_center > 0`` the optimum of a one-robot, one-target instance equals the cost
  computed by hand, for each stage weighting and for the exact speed flags.
* On random tiny instances the MILP optimum equals a brute-force enumeration of the
  binaries ``b`` (``s`` follows from (12)) with the remaining LP solved by scipy's linprog,
  and :meth:`evaluate_cost` / :meth:`check_feasible` agree with the solver.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools

import numpy as np
import pytest

from cmommt.errors import ConfigError
from cmommt.mld import CmommtMILPModel, CmommtModelParams
from cmommt.mld.cmommt_model import Formulation
from _mld_helpers import solve_lp_with_fixed, solve_scipy_milp

FLAGS = dict(fixed_targets=True, reach_bounds=True, continuous_s=True, drop_nonbinding_rows=True)
SMALL = CmommtModelParams(work_radius=3000.0, observation_range=600.0, q_z=1e-3)


def milp_hash(model: CmommtMILPModel) -> str:
    m = model.milp
    A = m.A.tocsr()
    A.sort_indices()
    h = hashlib.sha256()
    for a in (m.c, A.data, A.indices, A.indptr, m.row_lower, m.row_upper, m.col_lower,
              m.col_upper, m.integrality, np.array([m.offset])):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


# Hashes of the 2-robot, 3-target, N = 3 MILP built by the model before q_center existed
# (commit 172c618), for the seed's plain formulation, all exact flags, and the `mpc` options.
BEFORE = {
    "plain": ({}, "b681812d14dbbc09382669eb7860384e0fcba6831de24443de813631519c3683"),
    "flags": (FLAGS, "3b6dc1ba77061e762d65f1633d5b9f18fc74e21659a335f30d715d7a4ac449a0"),
    "mpc": (dict(velocity_constraint="polygon", observation_range_model=2400.0, **FLAGS),
            "9cc3ed066748191a5075c7a0c3a1802bc23af8d7096e0c09826cdc5188a3ced8"),
}


@pytest.mark.parametrize("name", BEFORE)
def test_q_center_zero_is_bit_identical_to_the_model_before(name):
    kw, digest = BEFORE[name]
    form = {k: v for k, v in kw.items() if k in FLAGS}
    meaning = {k: v for k, v in kw.items() if k not in FLAGS}
    model = CmommtMILPModel(2, 3, 3, CmommtModelParams(q_center=0.0, **meaning),
                            Formulation(**form))
    assert model.system.r_c == 2 * 2 * 3          # no g variables at all
    assert milp_hash(model) == digest


def test_centring_adds_one_variable_and_one_row_per_pair_and_stage():
    nr, nt, N = 2, 3, 3
    plain = CmommtMILPModel(nr, nt, N, SMALL)
    cent = CmommtMILPModel(nr, nt, N, dataclasses.replace(SMALL, q_center=1e-4))
    assert cent.milp.num_cols - plain.milp.num_cols == nr * nt * (N + 1)
    assert cent.milp.A.shape[0] - plain.milp.A.shape[0] == nr * nt * (N + 1)


@pytest.mark.parametrize("field, value", [("q_center", -1e-4), ("q_center", float("nan")),
                                          ("center_weighting", "last")])
def test_centring_params_validated(field, value):
    with pytest.raises(ConfigError) as err:
        CmommtModelParams(**{field: value})
    assert err.value.field == field


# ----------------------------------------------------------------------------- by hand
@pytest.mark.parametrize("weighting, expected", [
    # robot at rest at the origin, target at rest at (500, 0), R1 = 600, N = 1, dt = 1:
    # b = 1 at k = 0, 1; full thrust u_x = u_max = 100 moves the robot 50 towards it, since
    # q_center * 50 = 0.05 > q_u * 100 = 0.001.  g = d(0) = 500 and g = d(1) = 450.
    ("uniform", 1e-3 * (500 + 450) + 1e-5 * 100),
    ("terminal", 1e-3 * 450 + 1e-5 * 100),
    ("linear", 1e-3 * 450 + 1e-5 * 100),        # w = (0, 1) for N = 1
])
@pytest.mark.parametrize("flags", [False, True], ids=["plain", "flags"])
def test_optimum_equals_hand_computed_cost(weighting, expected, flags):
    params = dataclasses.replace(SMALL, q_center=1e-3, center_weighting=weighting)
    model = CmommtMILPModel(1, 1, 1, params, Formulation(**(FLAGS if flags else {})))
    robots = np.array([[0.0, 0.0, 0.0, 0.0]])
    targets = np.array([[500.0, 0.0, 0.0, 0.0]])
    milp = model.milp_for_state(robots, targets)
    if flags:  # the per-call bounds of the speed flags, as a session would receive them
        idx, lo, hi = model.state_bounds(robots, targets)
        milp = dataclasses.replace(milp, col_lower=milp.col_lower.copy(),
                                   col_upper=milp.col_upper.copy())
        milp.col_lower[idx], milp.col_upper[idx] = lo, hi
    opt, x = solve_scipy_milp(milp)
    assert opt == pytest.approx(expected, rel=1e-9)
    plan = model.decode(x)
    np.testing.assert_allclose(plan.first_input, [[100.0, 0.0]], atol=1e-6)
    assert plan.objective == pytest.approx(expected, rel=1e-9)
    assert model.evaluate_cost(plan) == pytest.approx(expected, rel=1e-9)
    assert model.evaluate_cost(plan, from_states=False) == pytest.approx(expected, rel=1e-9)
    assert model.check_feasible(plan, robots=robots, targets=targets).ok


def test_far_observation_is_dropped_when_centring_outweighs_q_delta():
    # q_center * d > q_delta + q_z d: leaving the target unobserved is the cheaper plan.
    params = dataclasses.replace(SMALL, q_center=5e-3, q_u=0.0)
    model = CmommtMILPModel(1, 1, 1, params)
    robots = np.array([[0.0, 0.0, 0.0, 0.0]])
    targets = np.array([[590.0, 0.0, 590.0, 0.0]])        # runs away at 590 per step
    opt, x = solve_scipy_milp(model.milp_for_state(robots, targets))
    plan = model.decode(x)
    assert plan.s[0, 0] == 1.0                         # unobserved at k = 0 although d < R1
    assert opt == pytest.approx(model.evaluate_cost(plan), rel=1e-9)


# ----------------------------------------------------------------------------- brute force
def brute_force(model, robots, targets):
    milp = model.milp_for_state(robots, targets)
    nr, nt, N = model.n_robots, model.n_targets, model.horizon
    didx = model.cftoc.delta_idx
    b_cols = didx[:, : nr * nt].ravel()
    s_cols = didx[:, nr * nt:].ravel()
    best = np.inf
    for bits in itertools.product((0.0, 1.0), repeat=b_cols.size):
        b = np.array(bits).reshape(N + 1, nr, nt)
        fixed = dict(zip(b_cols.tolist(), bits))
        fixed.update(zip(s_cols.tolist(), (b.sum(axis=1) == 0).astype(float).ravel()))
        best = min(best, solve_lp_with_fixed(milp, fixed))
    return best


@pytest.mark.parametrize("nr, nt, N, weighting, seed", [
    (1, 1, 2, "uniform", 0), (2, 1, 2, "uniform", 1), (1, 2, 2, "terminal", 2),
    (2, 2, 1, "linear", 3), (2, 2, 1, "uniform", 4),
])
def test_milp_matches_brute_force_with_centring(nr, nt, N, weighting, seed):
    rng = np.random.default_rng(seed)
    params = dataclasses.replace(SMALL, q_center=1e-3, center_weighting=weighting)
    model = CmommtMILPModel(nr, nt, N, params)
    fast = CmommtMILPModel(nr, nt, N, params, Formulation(**FLAGS))
    for _ in range(2):
        robots = np.column_stack([rng.uniform(-500, 500, (nr, 2)), rng.uniform(-100, 100, (nr, 2))])
        targets = np.column_stack([rng.uniform(-700, 700, (nt, 2)), rng.uniform(-100, 100, (nt, 2))])
        ref = brute_force(model, robots, targets)
        opt, x = solve_scipy_milp(model.milp_for_state(robots, targets))
        assert opt == pytest.approx(ref, rel=1e-7, abs=1e-7)
        plan = model.decode(x)
        assert model.check_feasible(plan, robots=robots, targets=targets).ok
        assert model.evaluate_cost(plan) == pytest.approx(opt, rel=1e-7, abs=1e-9)
        assert model.evaluate_cost(plan, from_states=False) == pytest.approx(opt, rel=1e-7,
                                                                             abs=1e-9)
        # The exact speed flags keep the optimum with centring too.
        milp = fast.milp_for_state(robots, targets)
        idx, lo, hi = fast.state_bounds(robots, targets)
        milp = dataclasses.replace(milp, col_lower=milp.col_lower.copy(),
                                   col_upper=milp.col_upper.copy())
        milp.col_lower[idx], milp.col_upper[idx] = lo, hi
        opt_f, x_f = solve_scipy_milp(milp)
        assert opt_f == pytest.approx(ref, rel=1e-7, abs=1e-7)
        plan_f = fast.decode(x_f)
        assert plan_f.objective == pytest.approx(ref, rel=1e-7, abs=1e-7)
        assert model.check_feasible(plan_f, robots=robots, targets=targets).ok
        # A MIP start built from the plan's inputs is feasible and costs what evaluate_cost says.
        start = model.solution_from_inputs(robots, targets, plan.inputs)
        assert start is not None
        c = model.milp.c @ start + model.milp.offset
        # (range_tol=0: the start decides b by d <= R1 exactly, and optimal plans put
        # targets on the rim, where round-off decides.)
        assert c == pytest.approx(model.evaluate_cost(model.decode(start), range_tol=0.0),
                                  rel=1e-9, abs=1e-9)
        assert model.known_optimum(robots, targets) is None
