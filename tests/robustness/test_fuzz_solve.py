"""Fuzzed ``cmommt solve`` requests: every one ends in a valid answer or a one-line error.

In-process through :func:`cmommt.cli.solve.parse_request` and :meth:`MPCService.solve`
(hypothesis, mostly-valid requests mixed with broken ones), plus a handful of whole-process
checks of the JSON Lines service.  "Valid answer": a known status, and when a plan is
returned its arrays have the shapes the service documents ((nR, N, 2) inputs, (nR, N+1, 4)
robot states, (nT, N+1, 4) target states, (N+1, nT) unobserved) and finite entries, and the
answer serialises as strict JSON.  "One-line error": a :class:`RequestError` whose message is
one line and starts with the offending field.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cmommt.planning.service import MAX_HORIZON, MPCService, RequestError, SolveRequest, \
    parse_request
from cmommt.solvers import installed_backends

from .conftest import tried

R_WORK = 20000.0
R_POLY = R_WORK / math.cos(math.pi / 16)
FIELDS = ("robots", "targets", "horizon", "model", "solver", "weights", "id", "request",
          "json")
STATUSES = {"optimal", "time_limit", "infeasible", "unbounded", "error"}
#: Solve budget of every fuzzed request [s]: no case may take long.
BUDGET = 0.25

# ---------------------------------------------------------------- strategies
special = st.sampled_from([0.0, -0.0, 1e12, -1e12, R_WORK, -R_WORK, R_POLY, R_WORK + 1e-9,
                           1e308, -1e308, 5e-324, float("nan"), float("inf"), float("-inf")])
number = st.one_of(
    st.floats(-3e4, 3e4),                               # inside / around the work area
    special,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10**13, 10**13),
    st.sampled_from([10**400, -10**400]),               # JSON has no size limit on integers
)
junk = st.one_of(st.none(), st.booleans(), st.text(max_size=3), st.just([]), st.just({}),
                 st.lists(st.integers(), max_size=2))
row = st.one_of(
    st.lists(number, min_size=4, max_size=4),
    st.lists(number, min_size=4, max_size=4),
    st.lists(st.one_of(number, junk), min_size=0, max_size=6),
    junk,
)
team = st.one_of(
    st.lists(row, min_size=0, max_size=3),
    st.builds(lambda r, k: [r] * k, st.lists(number, min_size=4, max_size=4),
              st.integers(1, 3)),                       # duplicate positions
    junk,
)
horizon = st.one_of(st.sampled_from([0, 1, 2, 3, 100, -1, MAX_HORIZON, MAX_HORIZON + 1]),
                    st.integers(-3, 6), junk, st.floats(allow_nan=True))
model_value = st.one_of(number, junk, st.sampled_from(["box", "polygon", True, False]))
model_key = st.sampled_from(["dt", "rho", "observation_range", "work_radius", "n_s", "n_d",
                             "u_max", "v_max", "velocity_constraint", "n_v", "q_delta", "q_z",
                             "q_u", "epsilon", "observation_range_model", "target_speed_bound",
                             "fixed_targets", "reach_bounds", "continuous_s",
                             "drop_nonbinding_rows", "no_such_field"])
model = st.one_of(st.just({}), st.dictionaries(model_key, model_value, max_size=2), junk)
solver = st.one_of(
    st.just({}),
    st.fixed_dictionaries({}, optional={
        "backend": st.sampled_from(["highs", "scip", "nope", "", 3, None]),
        "time_limit": st.sampled_from([BUDGET, 0.05, 0, -1, None, float("nan"),
                                       float("inf"), "1", 10**400]),
        "mip_rel_gap": st.sampled_from([1e-4, 0, -1, float("nan"), 1.0, "x"]),
        "threads": st.sampled_from([1, 2, 0, 1.5, True]),
        "verbose": st.just(True),
        "preset": st.sampled_from(["exact", "seed", "fast", 1]),
        "tuning": st.sampled_from(["general", "one-robot", "x"]),
        "reach_bounds": st.sampled_from([True, False, 1]),
        "lp_first": st.sampled_from([True, "yes"]),
    }),
    junk,
)
request = st.one_of(
    st.fixed_dictionaries({"robots": team, "targets": team},
                          optional={"horizon": horizon, "model": model, "solver": solver,
                                    "id": st.one_of(st.integers(), st.text(max_size=3))}),
    st.dictionaries(st.sampled_from(["robots", "targets", "horizon", "extra"]), team,
                    max_size=3),
    junk,
)

# Mostly valid requests, so that most cases reach the solver: finite coordinates inside,
# on and far outside the work area (1e12), duplicates, occasional bad values.
coord = st.one_of(st.floats(-2.5e4, 2.5e4), st.sampled_from([0.0, R_WORK, -R_WORK, R_POLY,
                                                              1e12, -1e12, 1e6]))
velocity = st.one_of(st.floats(-300, 300), st.sampled_from([0.0, 200.0, -200.0, 1e12]))
good_row = st.tuples(coord, coord, velocity, velocity).map(list)
good_team = st.one_of(st.lists(good_row, min_size=1, max_size=3),
                      st.builds(lambda r, k: [r] * k, good_row, st.integers(2, 3)))
# Robots mostly inside the model's domain (a robot beyond R_T is rejected, by design).
ang = st.floats(0, 2 * math.pi)
robot_row = st.one_of(
    st.builds(lambda a, r, vx, vy: [r * math.cos(a), r * math.sin(a), vx, vy], ang,
              st.one_of(st.floats(0, R_WORK), st.just(R_WORK)), velocity, velocity),
    good_row)
robot_team = st.one_of(st.lists(robot_row, min_size=1, max_size=3),
                       st.builds(lambda r, k: [r] * k, robot_row, st.integers(2, 3)))
good_model = st.one_of(
    st.just({}),
    st.fixed_dictionaries({}, optional={
        "work_radius": st.sampled_from([1000.0, 20000.0, 50000.0, 200000.0, 1e12]),
        "velocity_constraint": st.sampled_from(["box", "polygon"]),
        "n_d": st.sampled_from([3, 8, 64]),
        "observation_range": st.sampled_from([1.0, 2600.0, 1e7]),
        "dt": st.sampled_from([0.01, 1.0, 100.0]),
    }),
)
good_request = st.fixed_dictionaries(
    {"robots": robot_team, "targets": good_team,
     "horizon": st.one_of(st.integers(1, 4), st.integers(1, 4),
                          st.sampled_from([0, 8, MAX_HORIZON, 100]))},
    optional={"model": good_model,
              "solver": st.fixed_dictionaries({}, optional={
                  "backend": st.sampled_from(["highs", "highs", "scip"]),
                  "time_limit": st.sampled_from([BUDGET, 0.01, None]),
                  "preset": st.sampled_from(["exact", "seed"]),
                  "fixed_targets": st.booleans(), "reach_bounds": st.booleans(),
                  "continuous_s": st.booleans(), "drop_nonbinding_rows": st.booleans(),
                  "lp_first": st.booleans()})})

SERVICE = MPCService()


def _assert_one_line_error(exc: RequestError) -> None:
    text = str(exc)
    assert "\n" not in text and "Traceback" not in text, text
    head = exc.field.split(".")[0].split("[")[0]
    assert head in FIELDS or text.endswith(tuple(FIELDS)) and "unknown key" in text, text
    assert text.startswith(exc.field + ": "), text


def _budgeted(req: SolveRequest) -> SolveRequest:
    """The request with its (valid) time limit cut to :data:`BUDGET`."""
    tl = req.strategy.options.time_limit
    if tl is None or tl > BUDGET:
        return dataclasses.replace(req, strategy=req.strategy.with_time_limit(BUDGET))
    return req


def check_answer(answer: dict, n_r: int, n_t: int, n: int) -> None:
    assert answer["status"] in STATUSES, answer
    json.dumps(answer, allow_nan=False)  # strict JSON: no NaN/Infinity tokens
    if answer["inputs"] is None:
        assert answer["status"] != "optimal", answer
        return
    assert answer["status"] in ("optimal", "time_limit")
    shapes = {"inputs": (n_r, n, 2), "robot_states": (n_r, n + 1, 4),
              "target_states": (n_t, n + 1, 4), "unobserved": (n + 1, n_t)}
    for key, shape in shapes.items():
        arr = np.asarray(answer[key], dtype=float)
        assert arr.shape == shape, (key, arr.shape, shape)
        assert np.isfinite(arr).all(), key
    assert math.isfinite(answer["objective"])


def answer_or_error(obj: object) -> None:
    try:
        req = parse_request(obj)
    except RequestError as exc:
        _assert_one_line_error(exc)
        tried("solve request", f"rejected by parse_request ({exc.field.split('[')[0]})")
        return
    robots, targets, n = req.robots, req.targets, req.horizon
    assert robots.shape[1:] == (4,) and targets.shape[1:] == (4,)
    assert 1 <= n <= MAX_HORIZON
    try:
        answer = SERVICE.solve(_budgeted(req))
    except RequestError as exc:
        _assert_one_line_error(exc)
        tried("solve request", f"rejected by MPCService.solve ({exc.field.split('[')[0]})")
        return
    check_answer(answer, robots.shape[0], targets.shape[0], n)
    tried("solve request", f"answered ({answer['status']})")


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(request)
def test_fuzzed_requests_answer_or_name_the_field(obj: object) -> None:
    answer_or_error(obj)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(good_request)
def test_mostly_valid_requests_answer_with_the_right_shapes(obj: object) -> None:
    answer_or_error(obj)


@st.composite
def boundary_state(draw: st.DrawFn, outside: bool) -> list[float]:
    """A state on (or, for targets, beyond) the work-area boundary, any speed up to 2 v_max."""
    ang = draw(st.floats(0, 2 * math.pi))
    radius = draw(st.sampled_from([R_WORK, R_WORK * 0.999999, R_POLY] +
                                  ([1.5 * R_WORK, 1e6, 1e9] if outside else [])))
    speed = draw(st.sampled_from([0.0, 150.0, 200.0, 400.0]))
    head = draw(st.floats(0, 2 * math.pi))
    return [radius * math.cos(ang), radius * math.sin(ang),
            speed * math.cos(head), speed * math.sin(head)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(boundary_state(False), min_size=1, max_size=3),
       st.lists(boundary_state(True), min_size=1, max_size=3), st.integers(1, 4))
def test_boundary_and_outside_states_give_plans(robots: list, targets: list, n: int) -> None:
    """Robots on the boundary (any speed) and targets on it or far outside: still a plan."""
    req = {"robots": robots, "targets": targets, "horizon": n,
           "solver": {"time_limit": BUDGET}}
    answer = SERVICE.solve(parse_request(req))
    check_answer(answer, len(robots), len(targets), n)
    # A robot at rest within R_work can stay put: there is a feasible plan.  One moving
    # outwards on the boundary, or between R_work and the polygon's circumradius (outside
    # the polygon (4) unless at a vertex), may have none: status infeasible, no inputs,
    # and the controllers fall back (tests/robustness/test_solver_faults.py).
    inside_at_rest = all(s[2] == s[3] == 0 and math.hypot(s[0], s[1]) <= R_WORK
                         for s in robots)
    if inside_at_rest:
        assert answer["status"] in ("optimal", "time_limit"), answer
    tried("solve boundary state", f"answered ({answer['status']})")


# ---------------------------------------------------------------- whole process
SUBPROCESS_INPUTS = {
    "malformed line": '{"robots": [[0,0,0,0]], "targets": [[1,1,0,0]]\n',
    "NaN literal": '{"robots": [[NaN,0,0,0]], "targets": [[1,1,0,0]]}\n',
    "Infinity literal": '{"robots": [[0,0,0,0]], "targets": [[Infinity,1,0,0]]}\n',
    "huge integer": '{"robots": [[0,0,0,0]], "targets": [[1' + "0" * 400 + ',1,0,0]]}\n',
    "array, not object": '[1, 2, 3]\n',
    "empty teams": '{"robots": [], "targets": []}\n',
    "horizon 0": '{"robots": [[0,0,0,0]], "targets": [[1,1,0,0]], "horizon": 0}\n',
    "horizon 100": '{"robots": [[0,0,0,0]], "targets": [[1,1,0,0]], "horizon": 100}\n',
    "huge polygon": '{"robots": [[0,0,0,0]], "targets": [[1,1,0,0]], "model": {"n_s": 1000000000}}\n',
    "huge team": json.dumps({"robots": [[0, 0, 0, 0]] * 3000, "targets": [[1, 1, 0, 0]] * 3000,
                             "horizon": 50}) + "\n",
    "binary garbage": "\x00\x01\xff\xfe{{{\n",
    "mixed good and bad": '{"robots": [[0,0,0,0]], "targets": [[3000,0,0,0]], "horizon": 2}\n'
                          'nonsense\n{"robots": [[0,0,0,0]], "targets": [[3000,0,0,0]], '
                          '"horizon": 2, "solver": {"time_limit": 0.5}}\n',
}


@pytest.mark.parametrize("name", list(SUBPROCESS_INPUTS))
def test_service_process_never_tracebacks(name: str) -> None:
    text = SUBPROCESS_INPUTS[name]
    p = subprocess.run([sys.executable, "-m", "cmommt", "solve", "-"], input=text,
                       capture_output=True, text=True, timeout=60, errors="replace")
    assert "Traceback" not in p.stderr, p.stderr
    assert p.returncode in (0, 2), (p.returncode, p.stderr)
    lines = p.stdout.splitlines()
    assert lines, p.stderr
    for line in lines:
        answer = json.loads(line, parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
        assert answer["status"] in STATUSES
        if answer["status"] == "error":
            assert "\n" not in answer["message"]
            assert answer["message"].startswith("line "), answer
    tried("solve process", name)


@pytest.mark.skipif("scip" not in installed_backends(), reason="SCIP not installed")
def test_service_keeps_stdout_clean_with_verbose_scip() -> None:
    req = {"robots": [[0, 0, 0, 0]], "targets": [[3000, 0, 0, 0]], "horizon": 2,
           "solver": {"backend": "scip", "time_limit": 2.0}}
    p = subprocess.run([sys.executable, "-m", "cmommt", "solve", "-"], input=json.dumps(req),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["status"] == "optimal"
    tried("solve process", "scip")
