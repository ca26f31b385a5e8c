"""``cmommt solve``: the CMOMMT MPC problem as a service to other programs.

Reads one JSON object, or JSON Lines (one request per line), from FILE or standard
input (``-``) and writes one JSON answer per request, in order, on standard output::

    {"robots": [[x, y, vx, vy], ...], "targets": [[x, y, vx, vy], ...], "horizon": 5,
     "model": {...CmommtModelParams fields...}, "solver": {"backend": "highs",
     "time_limit": 10.0, "mip_rel_gap": 0.0001, "threads": 1, "tuned": false}}

Answers carry ``status`` (``optimal``, ``time_limit``, ``infeasible`` or ``error`` with
``message``), ``objective`` (eq. (18) as written), ``inputs`` (per robot, N planned
accelerations), ``robot_states`` (per robot, N+1 predicted states), ``target_states``,
``unobserved`` (per step k = 0..N, the predicted s_t), ``mip_gap``, ``backend``,
``solve_time_s`` (writing the state into the cached model plus solving; the one-time
build is reported separately as ``build_time_s`` and is 0 for a cache hit) and ``line``.
Requests with the same sizes and parameters share one cached model and solver session.
Requests are limited to ``n_s, n_d, n_v <= MAX_POLYGON`` and ``n_R n_T (N + 1) <=
MAX_PAIR_STAGES``, so that no request can exhaust memory.  Non-finite numbers in an
answer are written as ``null`` (standard output is strict JSON).  Standard output carries
the answers and nothing else; the exit status is 2 if any request failed to parse or
validate, 1 if one met an internal error (answered with status ``error``, and the service
goes on with the next request).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator, Mapping
from dataclasses import fields
from typing import Any, TextIO

import numpy as np

from cmommt.errors import ConfigError, UsageError
from cmommt.planning import Planner, PlanStage
from cmommt.solvers import SolverOptions, get_backend
from cmommt.validation import is_finite_number, is_number, short

MAX_HORIZON = 50
#: Largest polygon sizes (``n_s``, ``n_d``, ``n_v``) a request may ask for, as the MPC
#: controllers allow; the model holds one row per edge, robot, target and step.
MAX_POLYGON = 1024
#: Largest ``n_R * n_T * (N + 1)`` (robot-target pairs times stages: the binaries b of (9))
#: a request may ask for; a model this size builds in seconds and fits in memory.
MAX_PAIR_STAGES = 200_000
_SOLVER_KEYS = ("backend", "time_limit", "mip_rel_gap", "threads", "tuned")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("solve", help="solve CMOMMT MPC problems given as JSON (Lines)",
                       description=__doc__.splitlines()[0])
    p.add_argument("file", metavar="FILE", help="JSON or JSON Lines file, or - for stdin")
    p.add_argument("--pretty", action="store_true", help="indent single answers")
    p.set_defaults(func=run)


class RequestError(Exception):
    """A request that cannot be answered: names the field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field






def _states(value: Any, field: str, allow_empty: bool) -> np.ndarray:
    if not isinstance(value, list):
        raise RequestError(field, "must be a list of [x, y, vx, vy] lists")
    if not value and not allow_empty:
        raise RequestError(field, "must contain at least one [x, y, vx, vy] entry")
    rows = []
    for i, row in enumerate(value):
        if (not isinstance(row, list) or len(row) != 4
                or not all(is_number(v) for v in row)):
            raise RequestError(f"{field}[{i}]", "must be a list of 4 numbers [x, y, vx, vy]")
        if not all(is_finite_number(v) for v in row):
            raise RequestError(f"{field}[{i}]", "must be finite numbers")
        rows.append([float(v) for v in row])
    return np.array(rows, dtype=float).reshape(len(rows), 4)


def parse_request(obj: Any) -> tuple[np.ndarray, np.ndarray, int, Any, dict[str, Any]]:
    """Validate one request; returns ``(robots, targets, horizon, model_params, solver)``."""
    from cmommt.mld.cmommt_model import CmommtModelParams

    if not isinstance(obj, Mapping):
        raise RequestError("request", "must be a JSON object")
    allowed = {"robots", "targets", "horizon", "model", "solver", "id"}
    for key in obj:
        if key not in allowed:
            raise RequestError(key, f"unknown field; allowed: {', '.join(sorted(allowed))}")
    if "robots" not in obj:
        raise RequestError("robots", "is required")
    if "targets" not in obj:
        raise RequestError("targets", "is required")
    robots = _states(obj["robots"], "robots", allow_empty=False)
    targets = _states(obj["targets"], "targets", allow_empty=False)
    horizon = obj.get("horizon", 5)
    if isinstance(horizon, bool) or not isinstance(horizon, int) or not 1 <= horizon <= MAX_HORIZON:
        raise RequestError("horizon", f"must be an integer in [1, {MAX_HORIZON}], got {horizon!r}")
    model = obj.get("model", {})
    if not isinstance(model, Mapping):
        raise RequestError("model", "must be a JSON object")
    known = {f.name for f in fields(CmommtModelParams)}
    for key, value in model.items():
        if key not in known:
            raise RequestError(f"model.{key}", f"unknown field; allowed: {', '.join(sorted(known))}")
        if is_number(value) and not is_finite_number(value):
            raise RequestError(f"model.{key}", f"must be a finite number, got {short(value)}")
        if key in ("n_s", "n_d", "n_v") and is_number(value) and value > MAX_POLYGON:
            raise RequestError(f"model.{key}", f"must be <= {MAX_POLYGON}, got {short(value)}")
    try:
        params = CmommtModelParams(**dict(model))
    except ConfigError as exc:
        raise RequestError(f"model.{exc.field}", exc.message) from None
    except TypeError as exc:
        raise RequestError("model", str(exc)) from None
    size = robots.shape[0] * targets.shape[0] * (horizon + 1)
    if size > MAX_PAIR_STAGES:
        raise RequestError("request", f"too large: {robots.shape[0]} robots x {targets.shape[0]} "
                           f"targets x {horizon + 1} stages = {size} > {MAX_PAIR_STAGES}")
    solver = obj.get("solver", {})
    if not isinstance(solver, Mapping):
        raise RequestError("solver", "must be a JSON object")
    for key, value in solver.items():
        if key not in _SOLVER_KEYS:
            raise RequestError(f"solver.{key}", f"unknown field; allowed: {', '.join(_SOLVER_KEYS)}")
        if is_number(value) and not is_finite_number(value):
            raise RequestError(f"solver.{key}", f"must be a finite number, got {short(value)}")
    return robots, targets, horizon, params, dict(solver)




def _strict_json(value: Any) -> Any:
    """``value`` with non-finite floats as None, so the answer is strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _strict_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_strict_json(v) for v in value]
    return value


def _iter_requests(stream: TextIO) -> Iterator[tuple[int, Any]]:
    """Yield ``(line_number, parsed_or_exception)``; a whole-file JSON object counts as line 1."""
    text = stream.read()
    stripped = text.strip()
    if stripped.startswith("{") and "\n" in stripped:
        # Maybe one pretty-printed object spanning lines.
        try:
            yield 1, json.loads(stripped)
            return
        except json.JSONDecodeError:
            pass
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            yield number, json.loads(line)
        except json.JSONDecodeError as exc:
            yield number, RequestError("json", f"malformed JSON ({exc.msg} at column {exc.colno})")


class MPCService:
    """Answers solve requests, reusing one model and solver session per size and parameters."""

    def __init__(self) -> None:
        self._planners: dict[tuple[str, int], Planner] = {}

    def solve(self, robots: np.ndarray, targets: np.ndarray, horizon: int, params: Any,
              backend: str = "highs", time_limit: float | None = 10.0,
              mip_rel_gap: float = 1e-4, threads: int = 1, tuned: bool = False) -> dict[str, Any]:
        if not isinstance(backend, str):
            raise RequestError("solver.backend", f"must be a backend name, got {backend!r}")
        try:
            get_backend(backend)
            options = SolverOptions(time_limit=time_limit, mip_rel_gap=mip_rel_gap,
                                    threads=threads, tuned=tuned)
        except ConfigError as exc:
            raise RequestError(f"solver.{exc.field}", exc.message) from None
        except UsageError as exc:
            raise RequestError("solver.backend", str(exc).split(": ", 1)[-1]) from None
        planner = self._planners.get((backend, threads))
        if planner is None:
            planner = self._planners[(backend, threads)] = Planner(backend)
        outcome = planner.plan(robots, targets, horizon, params, options=options)
        if outcome.failed_stage is PlanStage.BUILD and isinstance(outcome.error, ValueError):
            raise RequestError("request", str(outcome.error))
        if outcome.failed_stage is PlanStage.STATE and isinstance(outcome.error, ValueError):
            raise RequestError("robots", str(outcome.error))
        if outcome.error is not None:
            raise outcome.error
        result = outcome.result
        assert result is not None  # a solve ran: no error above
        answer: dict[str, Any] = {"status": outcome.status.value, "backend": backend,
                                  "solve_time_s": outcome.solve_time,
                                  "build_time_s": outcome.build_time,
                                  "mip_gap": result.mip_gap, "node_count": result.node_count}
        plan = outcome.plan
        if plan is None:
            answer.update(objective=None, inputs=None, robot_states=None)
            if outcome.message:
                answer["message"] = outcome.message
            return answer
        answer.update(
            objective=float(result.objective) if result.objective is not None else None,
            inputs=plan.inputs.tolist(),
            robot_states=plan.robot_states.tolist(),
            target_states=plan.target_states.tolist(),
            unobserved=np.round(plan.s).astype(int).tolist(),
        )
        return answer

    def close(self) -> None:
        for planner in self._planners.values():
            planner.close()
        self._planners.clear()


def run(args: argparse.Namespace) -> int:
    if args.file == "-":
        stream: TextIO = sys.stdin
    else:
        try:
            stream = open(args.file, encoding="utf-8")
        except OSError as exc:
            raise UsageError(f"file: cannot read {args.file}: {exc.strerror}") from None
    service = MPCService()
    failed = internal = False
    out = sys.stdout
    with stream:
        for number, obj in _iter_requests(stream):
            answer: dict[str, Any]
            try:
                if isinstance(obj, Exception):
                    raise obj
                robots, targets, horizon, params, solver = parse_request(obj)
                answer = service.solve(robots, targets, horizon, params, **solver)
            except RequestError as exc:
                failed = True
                answer = {"status": "error", "message": f"line {number}: {exc}"}
            except UsageError as exc:
                failed = True
                answer = {"status": "error", "message": f"line {number}: {exc}"}
            except Exception as exc:  # noqa: BLE001 - one bad request must not end the service
                internal = True
                text = " ".join(str(exc).split())[:200]
                answer = {"status": "error", "message": f"line {number}: internal error "
                          f"({type(exc).__name__}: {text}); please report it"}
            answer = _strict_json(answer)
            answer["line"] = number
            if isinstance(obj, Mapping) and "id" in obj:
                answer["id"] = obj["id"]
            out.write(json.dumps(answer, indent=2 if args.pretty else None, allow_nan=False)
                      + "\n")
            out.flush()
    service.close()
    return 1 if internal else 2 if failed else 0
