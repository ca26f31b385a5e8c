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
import inspect
import json
import math
import sys
from collections.abc import Iterator, Mapping
from dataclasses import fields
from typing import Any, BinaryIO

import numpy as np

from cmommt.errors import ConfigError, UsageError
from cmommt.mld.cmommt_model.params import MAX_MAGNITUDE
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


#: The example of ``solve --help``: one robot, one target, the default horizon.
EXAMPLE = '{"robots": [[0,0,0,0]], "targets": [[2000,0,50,0]]}'


def request_format() -> str:
    """The request and answer fields, as ``cmommt solve --help`` lists them."""
    from cmommt.cli.common import field_docs, format_default, plain_text, wrap
    from cmommt.mld.cmommt_model import CmommtModelParams

    solver = inspect.signature(MPCService.solve).parameters
    sd = {k: format_default(solver[k].default) for k in _SOLVER_KEYS}
    docs = field_docs(CmommtModelParams)
    model = "\n".join(f"  {f.name} = {format_default(f.default)}\n"
                      + wrap(plain_text(docs.get(f.name, "")), 6, width=79)
                      for f in fields(CmommtModelParams))
    return f"""\
request (a JSON object per line; lengths in the seed's length units, times in s)
  robots   required; [[x, y, vx, vy], ...], one row per robot (>= 1), numbers in
           [-1e9, 1e9]: positions [length units], velocities [length units/s]
  targets  required; [[x, y, vx, vy], ...], one row per target (>= 1)
  horizon  prediction horizon N [steps], integer in [1, {MAX_HORIZON}] (default 5)
  model    object of model parameters, listed below (default: all defaults)
  solver   object: backend (default {sd['backend']}; installed: see docs/solvers.md),
           time_limit [s] per solve, > 0 or null for none (default {sd['time_limit']}),
           mip_rel_gap >= 0 (default {sd['mip_rel_gap']}), threads in [1, 256] (default {sd['threads']}),
           tuned: measured solver settings, true/false (default {str(sd['tuned']).lower()})
  id       any JSON value, copied into the answer
  size     n_R * n_T * (N + 1) <= {MAX_PAIR_STAGES}; model n_s, n_d, n_v <= {MAX_POLYGON}

answer (one JSON object per request, in order; non-finite numbers as null):
  status        optimal, time_limit, infeasible, unbounded or error
  message       why, for error (names the field) and for a solve without a plan
  objective     cost (18) of the plan; null without a plan
  inputs        [n_R][N][2] planned accelerations [length units/s^2]; null
                without a plan
  robot_states  [n_R][N+1][4] predicted robot states, k = 0..N; null without a
                plan
  target_states [n_T][N+1][4] predicted target states (only with a plan)
  unobserved    [N+1][n_T] 1 where target t is predicted unobserved at step k
                (only with a plan)
  mip_gap       relative MIP gap of the plan (null if the solver gives none)
  node_count    branch-and-bound nodes
  backend       the backend that solved the request
  solve_time_s  [s] writing the state into the cached model plus solving
  build_time_s  [s] building the model and solver session; 0 for a cache hit
  line          the request's line number
  id            the request's id, if it had one
  An invalid request gets only status, message, line (and id).

exit status: 0; 2 if any request was invalid; 1 if one met an internal error
or the backend failed on a valid request (status error).

model fields (name = default):
{model}

examples:
  echo '{EXAMPLE}' | cmommt solve -
  cmommt solve requests.jsonl --pretty

Reference with an example answer: docs/solve.md."""


def add_parser(sub: Any) -> None:
    from cmommt.cli.common import prose

    p = sub.add_parser("solve", help="solve CMOMMT MPC problems given as JSON (Lines)",
                       description=prose(
                           "Solve the CMOMMT MPC problem (the CFTOC (19) of the seed's "
                           "eqs. (2)-(18)) for the states in each request: JSON Lines (one "
                           "request per line, or one JSON object) from FILE or standard "
                           "input, one JSON answer per request, in order, on standard "
                           "output and nothing else there.  Requests with the same sizes "
                           "and parameters share one cached model and solver session."),
                       epilog=request_format,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="JSON or JSON Lines file, or - for stdin")
    p.add_argument("--pretty", action="store_true", help="indent each answer (then the "
                   "output is no longer one answer per line)")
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
        if any(abs(v) > MAX_MAGNITUDE for v in row):
            # As the model's own lengths and speeds: larger values reach the solvers'
            # "infinite" thresholds once written as column bounds.
            raise RequestError(f"{field}[{i}]", f"must be numbers with |value| <= "
                                                f"{MAX_MAGNITUDE:g}")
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


def _not_utf8(line: str) -> RequestError | None:
    """An error naming the first byte of ``line`` that was not UTF-8 (see _iter_requests)."""
    try:
        line.encode("utf-8")
    except UnicodeEncodeError as exc:
        byte = ord(line[exc.start]) - 0xDC00  # surrogateescape keeps a bad byte as U+DCxx
        return RequestError("json", f"not UTF-8 text (byte 0x{byte:02x} at column "
                                    f"{exc.start + 1})")
    return None


def _iter_requests(stream: BinaryIO) -> Iterator[tuple[int, Any]]:
    """Yield ``(line_number, parsed_or_exception)``; a whole-file JSON object counts as line 1."""
    # Bytes that are not UTF-8 survive decoding as lone surrogates, so that only the lines
    # holding them are refused and every other request is still answered.
    text = stream.read().decode("utf-8-sig", errors="surrogateescape")
    stripped = text.strip()
    if stripped.startswith("{") and "\n" in stripped and _not_utf8(stripped) is None:
        # Maybe one pretty-printed object spanning lines.
        try:
            yield 1, json.loads(stripped)
            return
        except json.JSONDecodeError:
            pass
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        bad = _not_utf8(line)
        if bad is not None:
            yield number, bad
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
        stream: BinaryIO = sys.stdin.buffer
    else:
        try:
            stream = open(args.file, "rb")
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
                # A valid request the backend could not handle: exit status 1, as said.
                internal = internal or answer["status"] == "error"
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
