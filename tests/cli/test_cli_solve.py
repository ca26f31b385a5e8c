"""``cmommt solve``: JSON Lines in, one answer per line out, nothing else on stdout."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cmommt.mld.cmommt_model import CmommtMILPModel, CmommtModelParams
from cmommt.solvers import installed_backends

REQ = {"robots": [[0, 0, 0, 0], [500, 0, 0, 0]],
       "targets": [[3000, 0, 50, 0], [0, 4000, 0, -30], [-2000, -2000, 10, 10]],
       "horizon": 3}


def solve(text, *args):
    return subprocess.run([sys.executable, "-m", "cmommt", "solve", "-", *args], input=text,
                          capture_output=True, text=True, timeout=120)


def test_answers_in_order_and_stdout_is_only_json():
    lines = [json.dumps(REQ), json.dumps({**REQ, "horizon": 2}), json.dumps(REQ)]
    p = solve("\n".join(lines) + "\n")
    assert p.returncode == 0, p.stderr
    out = p.stdout.strip().splitlines()
    assert len(out) == 3
    answers = [json.loads(line) for line in out]       # every stdout line is JSON
    assert [a["line"] for a in answers] == [1, 2, 3]
    for a, n in zip(answers, (3, 2, 3)):
        assert a["status"] == "optimal"
        assert np.array(a["inputs"]).shape == (2, n, 2)
        assert np.array(a["robot_states"]).shape == (2, n + 1, 4)
        assert a["solve_time_s"] > 0
    # The third request reuses the first one's model: no build time.
    assert answers[0]["build_time_s"] > 0 and answers[2]["build_time_s"] == 0
    assert answers[2]["objective"] == pytest.approx(answers[0]["objective"], rel=1e-6)


def test_the_default_exact_path_and_tighter_requests_keep_the_seed_optimum():
    seed = {**REQ, "solver": {"preset": "seed", "mip_rel_gap": 1e-6}}
    default = {**REQ, "solver": {"mip_rel_gap": 1e-6}}
    tight = {**REQ, "solver": {"call_big_m": True, "envelope_cuts": True,
                               "mip_rel_gap": 1e-6}}
    p = solve("\n".join(json.dumps(r) for r in (seed, default, tight)) + "\n")
    assert p.returncode == 0, p.stderr
    a, b, c = (json.loads(line) for line in p.stdout.strip().splitlines())
    assert a["status"] == b["status"] == c["status"] == "optimal"
    assert b["objective"] == pytest.approx(a["objective"], rel=3e-6, abs=1e-7)
    assert c["objective"] == pytest.approx(a["objective"], rel=3e-6, abs=1e-7)


def test_box_plan_is_optimal_for_the_seed_equations():
    p = solve(json.dumps(REQ))
    a = json.loads(p.stdout)
    # The answer's objective is (18) for the answer's own plan ...
    model = CmommtMILPModel(2, 3, 3, CmommtModelParams())
    # Re-evaluate (18) from the returned plan independently of the MILP objective vector.
    from cmommt.solvers import solve_milp

    res = solve_milp(model.milp_for_state(np.array(REQ["robots"], float), np.array(REQ["targets"], float)))
    plan = model.decode(res.x)
    # ... and equals an independent solve's optimum, whose cost (18) is recomputed from the
    # planned positions and inputs rather than taken from the MILP objective vector.
    assert a["objective"] == pytest.approx(model.evaluate_cost(plan), rel=1e-4, abs=1e-6)
    assert model.check_feasible(plan).ok


@pytest.mark.skipif("scip" not in installed_backends(), reason="SCIP not installed")
def cost_18_from_inputs(robots, targets, inputs, p=CmommtModelParams()):
    """Eq. (18) for given inputs, recomputed from eqs. (2), (3) and (8)-(14) by hand."""
    from cmommt.sim.dynamics import double_integrator, target_prediction

    A, B = double_integrator(p.dt)
    At = target_prediction(p.dt, p.rho)
    n = inputs.shape[1]
    xr, xt = [np.array(robots, float)], [np.array(targets, float)]
    for k in range(n):
        xr.append(xr[-1] @ A.T + inputs[:, k] @ B.T)
        xt.append(xt[-1] @ At.T)
    ang = 2 * np.pi * np.arange(1, p.n_d + 1) / p.n_d
    dirs = np.column_stack((np.sin(ang), np.cos(ang)))   # sin on x, cos on y, as eq. (8)
    cost = p.q_u * np.abs(inputs).sum()
    for r_k, t_k in zip(xr, xt):
        diff = r_k[:, None, :2] - t_k[None, :, :2]
        d = (diff @ dirs.T).max(axis=2)                  # smallest d satisfying (8)
        s = ~(d <= p.observation_range).any(axis=0)      # (10)-(12): s = 1 iff no robot observes
        cost += p.q_delta * s.sum() + p.q_z * (d * s[None, :]).sum()   # (13)
    return cost


def test_answer_cost_recomputed_by_hand():
    a = json.loads(solve(json.dumps(REQ)).stdout)
    by_hand = cost_18_from_inputs(REQ["robots"], REQ["targets"], np.array(a["inputs"]))
    assert a["objective"] == pytest.approx(by_hand, rel=1e-6, abs=1e-6)


@pytest.mark.skipif("scip" not in installed_backends(), reason="SCIP not installed")
def test_two_backends_agree():
    a = json.loads(solve(json.dumps(REQ)).stdout)
    b = json.loads(solve(json.dumps({**REQ, "solver": {"backend": "scip"}})).stdout)
    assert b["backend"] == "scip"
    assert a["objective"] == pytest.approx(b["objective"], rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("request_obj, needle", [
    ({"robots": [], "targets": [[0, 0, 0, 0]]}, "robots"),
    ({"robots": [[0, 0, 0]], "targets": [[0, 0, 0, 0]]}, "robots[0]"),
    ({"robots": [[0, 0, 0, "x"]], "targets": [[0, 0, 0, 0]]}, "robots[0]"),
    ({"robots": [[0, 0, 0, 0]]}, "targets"),
    ({**REQ, "horizon": 0}, "horizon"),
    ({**REQ, "horizon": 1000}, "horizon"),
    ({**REQ, "model": {"rho": 2.0}}, "model.rho"),
    ({**REQ, "model": {"colour": 1}}, "model.colour"),
    ({**REQ, "solver": {"backend": "nope"}}, "solver.backend"),
    ({**REQ, "solver": {"time_limit": -1}}, "solver.time_limit"),
    ({**REQ, "solver": {"tuned": "yes"}}, "solver.tuned"),
    ({**REQ, "solver": {"preset": "fast"}}, "solver.preset"),
    ({**REQ, "solver": {"tuning": "x"}}, "solver.tuning"),
    ({**REQ, "solver": {"fixed_targets": 1}}, "solver.fixed_targets"),
    ({**REQ, "model": {"fixed_targets": True}}, "put it in solver"),
    ({**REQ, "weights": {"count": [[1]], "distance": [[1]]}}, "weights"),
    ({**REQ, "extra": 1}, "extra"),
    ([1, 2], "request"),
])
def test_bad_lines_get_error_answers_and_exit_2(request_obj, needle):
    p = solve(json.dumps(REQ) + "\n" + json.dumps(request_obj) + "\n")
    assert p.returncode == 2
    first, second = (json.loads(line) for line in p.stdout.strip().splitlines())
    assert first["status"] == "optimal"
    assert second["status"] == "error" and needle in second["message"] and "line 2" in second["message"]
    assert "Traceback" not in p.stderr


def test_malformed_json_and_non_finite():
    p = solve("{not json\n" + '{"robots": [[NaN, 0, 0, 0]], "targets": [[0, 0, 0, 0]]}\n')
    assert p.returncode == 2
    a, b = (json.loads(line) for line in p.stdout.strip().splitlines())
    assert a["status"] == "error" and "malformed JSON" in a["message"]
    assert b["status"] == "error" and "robots[0]" in b["message"]


def test_unreadable_file_is_a_usage_error():
    p = subprocess.run([sys.executable, "-m", "cmommt", "solve", "/nonexistent.jsonl"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stdout == "" and len(p.stderr.strip().splitlines()) == 1


def _answers(capsys, monkeypatch, requests):
    import io

    from cmommt.cli.main import main

    text = "".join(json.dumps(r) + "\n" for r in requests)
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text.encode())))
    status = main(["solve", "-"])
    return status, [json.loads(line) for line in capsys.readouterr().out.splitlines()]


ONE = {"robots": [[0, 0, 0, 0]], "targets": [[2000, 0, 50, 0]], "horizon": 2}


@pytest.mark.parametrize("model, field", [
    ({"work_radius": 1e300, "u_max": 1e300}, "model.work_radius"),
    ({"work_radius": 1e15}, "model.work_radius"),
    ({"u_max": 2e9}, "model.u_max"),
    ({"v_max": 1e10}, "model.v_max"),
    ({"observation_range": 1e12}, "model.observation_range"),
    ({"q_center": 1e10}, "model.q_center"),
    ({"target_speed_bound": 1e10}, "model.target_speed_bound"),
    ({"dt": 1e5}, "model.dt"),
])
def test_ranges_a_solver_cannot_represent_are_refused_naming_the_field(
        model, field, capsys, monkeypatch):
    status, [answer] = _answers(capsys, monkeypatch, [{**ONE, "model": model}])
    assert status == 2 and answer["status"] == "error"
    assert answer["message"].startswith(f"line 1: {field}: must be"), answer["message"]


@pytest.mark.parametrize("where", ["robots", "targets"])
def test_states_beyond_the_cap_are_refused(where, capsys, monkeypatch):
    status, [answer] = _answers(capsys, monkeypatch, [{**ONE, where: [[1e10, 0, 0, 0]]}])
    assert status == 2 and answer["message"] == \
        f"line 1: {where}[0]: must be numbers with |value| <= 1e+09"


def test_the_largest_allowed_values_build_and_solve(capsys, monkeypatch):
    """At every cap at once (and states at the cap) the backend still builds the model:
    an answer other than `error` (the solver may well find it infeasible)."""
    model = {k: 1e9 for k in ("work_radius", "u_max", "v_max", "observation_range", "q_delta",
                              "q_z", "q_u", "q_center", "target_speed_bound")}
    req = {"robots": [[1e9, 0, 0, 0]], "targets": [[0, -1e9, 1e9, 0]], "horizon": 5,
           "model": {**model, "dt": 3600.0}, "solver": {"time_limit": 20}}
    status, [answer] = _answers(capsys, monkeypatch, [req])
    assert status == 0 and answer["status"] in ("optimal", "infeasible", "time_limit"), answer


def test_a_valid_request_the_backend_fails_on_exits_1(capsys, monkeypatch):
    from cmommt.planning import service

    def failing(self, *args, **kwargs):
        return {"status": "error", "message": "highs: building the model failed"}

    monkeypatch.setattr(service.MPCService, "solve", failing)
    status, answers = _answers(capsys, monkeypatch, [ONE, ONE])
    assert status == 1 and [a["status"] for a in answers] == ["error", "error"]
