"""Numerics at large work radii: plans are feasible for the exact constraints, backends agree.

For ``R_work`` in {20000, 50000, 200000} and random states with robots on the boundary
(at rest or moving along it) and targets on it, just outside it and near the robots, the
CMOMMT MILP (:class:`~cmommt.mld.cmommt_model.CmommtMILPModel`) is solved with HiGHS and
SCIP, and each plan is checked against eqs. (2)-(14) by ``check_feasible``, independently of
the solver's own feasibility report.

Tolerances (see docs/robustness.md):

* ``check_feasible(plan, tol=1e-6)``: violations of rows in length or speed units are
  divided by ``big_m.d_max`` (about ``2.05 R_work``).  A solver accepts a binary within its
  integrality tolerance ``eps_int = 1e-6`` of 0 or 1 (HiGHS ``mip_feasibility_tolerance``,
  SCIP ``numerics/feastol``), so in the big-M row (10), ``d <= R1 + M (1 - b)`` with
  ``M = m_obs ~ d_max``, a reported ``b = 1`` may stretch ``d`` by up to ``eps_int * M``:
  0.04 units at R_work = 20000, 0.41 at 200000.  Relative to ``d_max`` that is ``eps_int``,
  hence ``tol = 1e-6`` (plus the solvers' own primal tolerance, also 1e-6 relative).
* Backends agree on the optimum within ``rel 1e-5`` and an absolute term of
  ``q_z * eps_int * d_max`` per (robot, target, stage): both stop at ``mip_rel_gap = 1e-6``,
  and each ``h`` may sit ``eps_int * d_max`` below ``d`` for an unobserved target.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmommt.mld.cmommt_model import CmommtMILPModel, CmommtModelParams
from cmommt.solvers import SolverOptions, installed_backends

from .conftest import tried

pytestmark = pytest.mark.skipif("scip" not in installed_backends(), reason="SCIP not installed")

EPS_INT = 1e-6
RADII = (20000.0, 50000.0, 200000.0)
N_ROBOTS, N_TARGETS, HORIZON = 2, 3, 3
STATES_PER_RADIUS = 4
OPTIONS = SolverOptions(time_limit=30.0, mip_rel_gap=1e-6)


def boundary_states(rng: np.random.Generator, radius: float, v_max: float,
                    r1: float) -> tuple[np.ndarray, np.ndarray]:
    """Robots on the circle R_work (one at rest, one moving along it); targets on it, 1%
    outside it and within a few R1 of the first robot, at up to target speed ``v_max``."""
    theta = rng.uniform(0, 2 * math.pi)
    robots = np.zeros((N_ROBOTS, 4))
    for i in range(N_ROBOTS):
        ang = theta + i * rng.uniform(0.5, 3.0) * r1 / radius
        robots[i, 0:2] = radius * np.array([math.cos(ang), math.sin(ang)])
        if i:  # tangential velocity
            robots[i, 2:4] = v_max * rng.uniform(0.2, 1.0) * np.array([-math.sin(ang), math.cos(ang)])
    targets = np.zeros((N_TARGETS, 4))
    where = [radius, 1.01 * radius, None]
    for j in range(N_TARGETS):
        if where[j % 3] is None:
            off = rng.uniform(0.3, 2.5) * r1 * np.array([math.cos(theta + 2.5), math.sin(theta + 2.5)])
            targets[j, 0:2] = robots[0, 0:2] + off
        else:
            ang = theta + rng.uniform(-2, 2) * r1 / radius
            targets[j, 0:2] = where[j % 3] * np.array([math.cos(ang), math.sin(ang)])
        head = rng.uniform(0, 2 * math.pi)
        targets[j, 2:4] = rng.uniform(0, 0.75 * v_max) * np.array([math.cos(head), math.sin(head)])
    return robots, targets


def _solve(model: CmommtMILPModel, backend: str, robots: np.ndarray, targets: np.ndarray):
    from cmommt.solvers import get_backend

    session = get_backend(backend)(model.milp, OPTIONS)
    model.write_state(session, robots, targets)
    result = session.solve()
    plan = model.decode(result.x)
    assert result.status.value == "optimal", (backend, result.status, result.message)
    return plan, result


@pytest.mark.parametrize("velocity", ["box", "polygon"])
@pytest.mark.parametrize("radius", RADII)
def test_plans_feasible_and_backends_agree(radius: float, velocity: str) -> None:
    params = CmommtModelParams(work_radius=radius, velocity_constraint=velocity)
    model = CmommtMILPModel(N_ROBOTS, N_TARGETS, HORIZON, params)
    bm = model.big_m
    rng = np.random.default_rng(int(radius) + len(velocity))
    n_terms = N_ROBOTS * N_TARGETS * (HORIZON + 1)
    abs_tol = params.q_z * EPS_INT * bm.d_max * n_terms + 1e-9
    worst_slack = 0.0
    for _ in range(STATES_PER_RADIUS):
        robots, targets = boundary_states(rng, radius, params.v_max, params.observation_range)
        objectives = {}
        for backend in ("highs", "scip"):
            plan, result = _solve(model, backend, robots, targets)
            report = model.check_feasible(plan, tol=EPS_INT, robots=robots, targets=targets)
            assert report.ok, (backend, radius, report.failed)
            # The exact, unscaled slack of (10) for reported observations, in units.
            d_true = model.polygon_distances(plan)
            seen = plan.b > 0.5
            if seen.any():
                slack = float(np.max(d_true[seen] - params.r1_model, initial=0.0))
                assert slack <= EPS_INT * bm.m_obs + 1e-6 * bm.d_max
                worst_slack = max(worst_slack, slack)
            # The reported objective is (18) of the plan, recomputed from its positions.
            assert model.evaluate_cost(plan) == pytest.approx(result.objective, rel=1e-5,
                                                              abs=abs_tol)
            objectives[backend] = result.objective
            tried("numerics", f"R_work {radius:g} {velocity}: {backend} plan feasible")
        assert objectives["highs"] == pytest.approx(objectives["scip"], rel=1e-5, abs=abs_tol)
        tried("numerics", f"R_work {radius:g} {velocity}: backends agree")
    # Documented in docs/robustness.md: the slack grows with R_work, as eps_int * M.
    assert worst_slack <= EPS_INT * bm.m_obs + 1e-6 * bm.d_max


def test_big_m_scale_and_implied_slack() -> None:
    """The slack a 1e-6 integrality tolerance allows in (10), against R1 = 2600."""
    for radius, bound in ((20000.0, 0.1), (50000.0, 0.25), (200000.0, 1.0), (1e9, 5000.0)):
        bm = CmommtMILPModel(1, 1, 5, CmommtModelParams(work_radius=radius)).big_m
        assert EPS_INT * bm.m_obs <= bound
    # At the largest radius Scenario accepts (1e9) the slack is most of R1 itself: a
    # reported observation there means little (docs/robustness.md lists this limitation).
    bm = CmommtMILPModel(1, 1, 5, CmommtModelParams(work_radius=1e9)).big_m
    assert EPS_INT * bm.m_obs > 0.5 * 2600.0
