"""Injected solver faults: the MPC controllers survive them and record every fallback.

Test-only backends (subclasses of the HiGHS backend, registered with ``register_backend``
into a copy of the registry that is restored after each test) fail in one way each:

==========================  ==================================================================
``test-raises``             ``solve()`` itself raises (a backend breaking the "never raises"
                            contract of :meth:`Backend.solve`)
``test-native-raises``      the native solve raises (the base class turns this into ERROR)
``test-build-fails``        building the native model raises MemoryError
``test-timeout-nox``        returns TIME_LIMIT without a solution
``test-timeout-x``          returns TIME_LIMIT with the (real) incumbent
``test-infeasible``         returns INFEASIBLE
``test-slow``               solves correctly but takes longer than the time budget
``test-flaky``              fails (TIME_LIMIT, no x) every second call
==========================  ==================================================================

With ``mpc-seed`` and ``mpc`` (param ``backend``) every run must finish, keep the robots
within the work area, the speed and the acceleration limits, and record in the trajectory
file (``roles``, ``solver_status``, ``deadline_missed``) and in the summary
(``fallbacks``, ``time_limit_hits``, ``deadline_missed``) exactly what happened.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import time
from pathlib import Path

import numpy as np
import pytest

from cmommt.cli.main import main
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.result import RunResult
from cmommt.sim.simulator import simulate
from cmommt.solvers import backends as solver_base
from cmommt.solvers.backends import register_backend
from cmommt.solvers.highs import HighsBackend
from cmommt.solvers.results import NativeOutcome, Status

from .conftest import tried

BUDGET = 0.5  # [s] per-solve time limit of the runs below


class _Raises(HighsBackend):
    name = "test-raises"

    def solve(self, mip_start=None, options=None):  # type: ignore[override]
        raise RuntimeError("injected: solver crashed")


class _NativeRaises(HighsBackend):
    name = "test-native-raises"

    def _native_solve(self, mip_start, opts):  # type: ignore[override]
        raise RuntimeError("injected: native solver crashed")


class _BuildFails(HighsBackend):
    name = "test-build-fails"

    def _native_build(self) -> None:
        raise MemoryError("injected: out of memory building the model")


class _TimeoutNoX(HighsBackend):
    name = "test-timeout-nox"

    def _native_solve(self, mip_start, opts):  # type: ignore[override]
        return NativeOutcome(Status.TIME_LIMIT, message="injected: time limit, no incumbent")


class _TimeoutWithX(HighsBackend):
    name = "test-timeout-x"

    def _native_solve(self, mip_start, opts):  # type: ignore[override]
        out = super()._native_solve(mip_start, opts)
        assert out.x is not None
        return dataclasses.replace(out, status=Status.TIME_LIMIT, message="injected")


class _Infeasible(HighsBackend):
    name = "test-infeasible"

    def _native_solve(self, mip_start, opts):  # type: ignore[override]
        return NativeOutcome(Status.INFEASIBLE, message="injected: infeasible")


class _Slow(HighsBackend):
    name = "test-slow"
    delay = 0.08

    def _native_solve(self, mip_start, opts):  # type: ignore[override]
        # Sleep past the budget, then solve without a limit: the answer is always optimal
        # (on a loaded machine a binding limit would make the status a matter of luck),
        # only late.
        time.sleep(self.delay)
        self._apply_options(dataclasses.replace(opts, time_limit=None))
        return super()._native_solve(mip_start, dataclasses.replace(opts, time_limit=None))


class _Flaky(HighsBackend):
    name = "test-flaky"
    _calls = itertools.count()

    def _native_solve(self, mip_start, opts):  # type: ignore[override]
        if next(self._calls) % 2:
            return NativeOutcome(Status.TIME_LIMIT, message="injected: every second call")
        return super()._native_solve(mip_start, opts)


INJECTED = (_Raises, _NativeRaises, _BuildFails, _TimeoutNoX, _TimeoutWithX, _Infeasible,
            _Slow, _Flaky)
#: backend -> (status recorded for a solve, role of that robot-step); None: either.
EXPECTED = {
    "test-native-raises": ("error", "fallback"),
    "test-build-fails": ("error", "fallback"),
    "test-timeout-nox": ("time_limit", "fallback"),
    "test-timeout-x": ("time_limit", "mpc"),
    "test-infeasible": ("infeasible", "fallback"),
    "test-slow": ("optimal", "mpc"),
    "test-flaky": (None, None),
    "test-raises": ("error", "fallback"),
}


@pytest.fixture
def injected(monkeypatch: pytest.MonkeyPatch) -> None:
    """Register the faulty backends into a copy of the registry (restored afterwards)."""
    monkeypatch.setattr(solver_base.BACKENDS, "_items", dict(solver_base.BACKENDS._items))
    for cls in INJECTED:
        register_backend(cls)


def scenario(seed: int = 3, steps: int = 10) -> Scenario:
    # Targets start within R1 of the robots, so the MPC plans (and solves) from step 0.
    return Scenario(n_robots=2, n_targets=3, steps=steps, seed=seed)


def assert_within_limits(res: RunResult, sc: Scenario) -> None:
    pos = np.hypot(res.robots[..., 0], res.robots[..., 1])
    speed = np.hypot(res.robots[..., 2], res.robots[..., 3])
    assert pos.max() <= sc.work_radius * (1 + 1e-12)
    assert speed.max() <= sc.robot_max_speed * (1 + 1e-9)
    assert np.abs(res.accelerations).max() <= sc.robot_max_accel * (1 + 1e-9)
    assert np.isfinite(res.robots).all() and np.isfinite(res.accelerations).all()


def assert_recorded(res: RunResult, backend: str) -> None:
    solved = np.isfinite(res.solve_times)
    assert solved.any(), "no solve ran: the test scenario does not exercise the solver"
    status, role = EXPECTED[backend]
    if status is not None:
        assert set(res.solver_status[solved]) == {status}
    if role is not None:
        assert set(res.roles[solved]) == {role}
    # Every robot-step without a plan is a fallback, and only those.
    no_plan = np.isin(res.solver_status, ["error", "infeasible", "unbounded"]) | (
        (res.solver_status == "time_limit") & (res.roles != "mpc"))
    assert np.array_equal(res.roles == "fallback", no_plan & solved)
    stats = res.solver_stats()
    assert stats["fallbacks"] == int(np.count_nonzero(res.roles == "fallback"))
    assert stats["time_limit_hits"] == int(np.count_nonzero(res.solver_status == "time_limit"))
    assert stats["deadline_missed"] == int(np.count_nonzero(res.deadline_missed))
    assert stats["calls"] == int(np.count_nonzero(solved))


CASES = [pytest.param(ctrl, backend, id=f"{ctrl}-{backend}")
         for ctrl in ("mpc-seed", "mpc") for backend in EXPECTED]


@pytest.mark.parametrize("controller, backend", CASES)
def test_run_survives_and_records_every_fallback(injected: None, tmp_path: Path,
                                                 controller: str, backend: str) -> None:
    sc = scenario()
    budget = 0.04 if backend == "test-slow" else BUDGET
    res = simulate(sc, make_controller(controller, {"backend": backend, "time_limit": budget,
                                                    "horizon": 3}))
    assert res.steps == sc.steps
    assert_within_limits(res, sc)
    assert_recorded(res, backend)
    if backend == "test-slow":
        assert res.deadline_missed[np.isfinite(res.solve_times)].all()
    if EXPECTED[backend][1] == "fallback":
        # No plan ever: a robot that always planned brakes from rest, so it never moves.
        always = (res.roles == "fallback").all(axis=0)
        assert always.any()
        assert np.array_equal(res.robots[:, always, 0:2],
                              np.repeat(res.robots[:1, always, 0:2], sc.steps + 1, axis=0))
    if backend == "test-flaky":
        assert (res.roles == "fallback").any() and (res.roles == "mpc").any()
    # The trajectory file carries the same record.
    path = res.save(tmp_path / "run.npz")
    back = RunResult.load(path)
    for name in ("roles", "solver_status", "deadline_missed"):
        assert np.array_equal(getattr(back, name), getattr(res, name)), name
    tried("injected solver fault", f"{controller} + {backend}: survived")


def test_flaky_fallback_is_the_previous_plan_shifted(injected: None) -> None:
    """After a failed solve the robot applies step k=1 of its last plan, not a brake."""
    sc = Scenario(n_robots=1, n_targets=2, steps=8, seed=5)
    ctrl = make_controller("mpc-seed", {"backend": "test-flaky", "time_limit": BUDGET,
                                        "horizon": 4})
    plans: list = []
    real_plan = None

    def spy(robots, targets, *args, **kwargs):
        outcome = real_plan(robots, targets, *args, **kwargs)
        plans.append(outcome.inputs)
        return outcome

    res = None
    orig_reset = ctrl.reset

    def reset(scenario, rngs):
        nonlocal real_plan
        orig_reset(scenario, rngs)
        real_plan = ctrl.planner.plan
        ctrl.planner.plan = spy

    ctrl.reset = reset  # type: ignore[method-assign]
    res = simulate(sc, ctrl)
    assert len(plans) == sc.steps
    for t in range(1, sc.steps):
        if res.roles[t, 0] == "fallback" and plans[t - 1] is not None:
            assert np.allclose(res.commanded_accelerations[t, 0], plans[t - 1][0][1])
            tried("injected solver fault", "fallback = previous plan shifted")


@pytest.mark.parametrize("backend", ["test-timeout-nox", "test-native-raises"])
def test_cli_summary_counts_the_fallbacks(injected: None, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str], backend: str) -> None:
    out = tmp_path / "r.npz"
    code = main(["run", "--controller", "mpc", "--param", f"backend={backend}", "--param",
                 f"time_limit={BUDGET}", "--param", "horizon=2", "--robots", "2", "--targets",
                 "3", "--steps", "6", "--seed", "3", "--no-progress", "--json", "--out", str(out)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    summary = json.loads(cap.out)
    back = RunResult.load(out)
    assert summary["fallbacks"] == int(np.count_nonzero(back.roles == "fallback")) > 0
    assert summary["time_limit_hits"] == int(np.count_nonzero(back.solver_status == "time_limit"))
    assert summary["roles"]["fallback"] == summary["fallbacks"]
    tried("injected solver fault", f"cmommt run summary with {backend}")


def test_central_mpc_survives_an_infeasible_backend(injected: None) -> None:
    sc = scenario(steps=5)
    res = simulate(sc, make_controller("mpc-central", {"backend": "test-infeasible",
                                                       "time_limit": BUDGET, "horizon": 2}))
    assert_within_limits(res, sc)
    assert (res.roles == "fallback").all()
    assert (res.solver_status == "infeasible").all()
    tried("injected solver fault", "mpc-central + test-infeasible: survived")
