"""The CMOMMT MPC problem as a service: the request schema and :class:`MPCService`.

``cmommt solve`` (:mod:`cmommt.cli.solve`) is a thin shell over :func:`serve`: one JSON
object, or JSON Lines, in; one JSON answer per request out, in order.  A request carries
the measured states, the horizon, the model's content (``model``:
:class:`~cmommt.mld.cmommt_model.CmommtModelParams` fields), how to solve it (``solver``: a
:class:`~cmommt.planning.SolveStrategy` mapping, read by :func:`~cmommt.planning.parse_strategy`;
the fast exact path by default, ``"preset": "seed"`` for the seed's plain model) and, for a
model with ``target_weights``, the per-call weights: everything a controller's planning
call uses, so any controller's call can be sent as a request.  Requests are limited to
``n_s, n_d, n_v <= MAX_POLYGON`` and ``n_R n_T (N + 1) <= MAX_PAIR_STAGES``, so that no
request can exhaust memory.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from typing import IO, Any, BinaryIO

import numpy as np

from cmommt.errors import ConfigError, UsageError
from cmommt.mld.cmommt_model import CmommtModelParams, TargetWeights
from cmommt.mld.cmommt_model.params import MAX_MAGNITUDE
from cmommt.planning.planner import Planner, PlanStage
from cmommt.planning.strategy import SolveStrategy, parse_strategy
from cmommt.solvers import SolverOptions
from cmommt.validation import is_finite_number, is_number, key_text, short, unknown_key_message

__all__ = ["DEFAULT_STRATEGY", "MAX_HORIZON", "MAX_PAIR_STAGES", "MAX_POLYGON", "MPCService",
           "RequestError", "SolveRequest", "parse_request", "serve"]

MAX_HORIZON = 50
#: Largest polygon sizes (``n_s``, ``n_d``, ``n_v``) a request may ask for, as the MPC
#: controllers allow; the model holds one row per edge, robot, target and step.
MAX_POLYGON = 1024
#: Largest ``n_R * n_T * (N + 1)`` (robot-target pairs times stages: the binaries b of (9))
#: a request may ask for; a model this size builds in seconds and fits in memory.
MAX_PAIR_STAGES = 200_000
#: What a request's ``solver`` keys leave out: HiGHS, 10 s per solve, gap 1e-4, one thread
#: (the ``"exact"`` preset then sets the formulation and the tuned settings).
DEFAULT_STRATEGY = SolveStrategy(options=SolverOptions(time_limit=10.0, mip_rel_gap=1e-4,
                                                       threads=1))


class RequestError(ConfigError):
    """A request that cannot be answered: names the field (``field: message``)."""


@dataclass(frozen=True, eq=False)
class SolveRequest:
    """One validated request: what :meth:`MPCService.solve` answers."""

    robots: np.ndarray
    targets: np.ndarray
    horizon: int
    params: CmommtModelParams
    strategy: SolveStrategy
    weights: TargetWeights | None = None


#: Formulation and solver keys that a request names in ``solver``, not in ``model``.
_SOLVER_ONLY = frozenset(("fixed_targets", "reach_bounds", "continuous_s",
                          "drop_nonbinding_rows", "call_big_m", "envelope_cuts",
                          "one_observer", "compact_model"))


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


def _weights(value: Any, horizon: int, n_targets: int, params: CmommtModelParams
             ) -> TargetWeights:
    if not params.target_weights:
        raise RequestError("weights", "needs model.target_weights = true")
    if not isinstance(value, Mapping) or set(value) != {"count", "distance"}:
        raise RequestError("weights", "must be an object with count and distance, each "
                           "[N+1][n_T] numbers >= 0")
    arrays = {}
    for name in ("count", "distance"):
        try:
            arr = np.array(value[name], dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != (horizon + 1, n_targets) or not np.isfinite(arr).all() \
                or arr.min(initial=0.0) < 0.0:
            raise RequestError(f"weights.{name}", f"must be [N+1][n_T] = [{horizon + 1}]"
                               f"[{n_targets}] finite numbers >= 0")
        arrays[name] = arr
    return TargetWeights(arrays["count"], arrays["distance"])


def parse_request(obj: Any) -> SolveRequest:
    """Validate one request (raises :class:`RequestError` naming the field)."""
    if not isinstance(obj, Mapping):
        raise RequestError("request", "must be a JSON object")
    allowed = {"robots", "targets", "horizon", "model", "solver", "weights", "id"}
    for key in obj:
        if key not in allowed:
            raise RequestError(key_text(key), unknown_key_message(key, allowed))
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
            hint = f" ({key} says how to solve: put it in solver)" if key in _SOLVER_ONLY else ""
            raise RequestError(f"model.{key_text(key)}", unknown_key_message(key, known) + hint)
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
    try:
        strategy = parse_strategy(obj.get("solver", {}), field="solver", base=DEFAULT_STRATEGY)
    except ConfigError as exc:
        raise RequestError(exc.field, exc.message) from None
    weights = None if "weights" not in obj else \
        _weights(obj["weights"], horizon, targets.shape[0], params)
    return SolveRequest(robots, targets, horizon, params, strategy, weights)


def strict_json(value: Any) -> Any:
    """``value`` with non-finite floats as None, so the answer is strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [strict_json(v) for v in value]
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


def iter_requests(stream: BinaryIO) -> Iterator[tuple[int, Any]]:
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
    """Answers solve requests, reusing one model and solver session per size, parameters
    and formulation (one planner per backend and thread count)."""

    def __init__(self) -> None:
        self._planners: dict[tuple[str, int], Planner] = {}

    def solve(self, request: SolveRequest) -> dict[str, Any]:
        """The answer to one request (fields: ``cmommt solve --help``)."""
        how = request.strategy
        key = (how.backend, how.options.threads)
        planner = self._planners.get(key)
        if planner is None:
            planner = self._planners[key] = Planner(how)
        outcome = planner.plan(request.robots, request.targets, request.horizon,
                               request.params, how, weights=request.weights)
        if outcome.failed_stage is PlanStage.BUILD and isinstance(outcome.error, UsageError):
            raise RequestError("solver.backend", str(outcome.error).split(": ", 1)[-1])
        if outcome.failed_stage is PlanStage.BUILD and isinstance(outcome.error, ValueError):
            raise RequestError("request", str(outcome.error))
        if outcome.failed_stage is PlanStage.STATE and isinstance(outcome.error, ValueError):
            raise RequestError("robots", str(outcome.error))
        if outcome.error is not None:
            raise outcome.error
        result = outcome.result
        assert result is not None  # a solve ran: no error above
        answer: dict[str, Any] = {"status": outcome.status.value, "backend": how.backend,
                                  "solve_time_s": outcome.solve_time,
                                  "build_time_s": outcome.build_time,
                                  "mip_gap": result.mip_gap, "node_count": result.node_count,
                                  "certified": outcome.certified}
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


def serve(stream: BinaryIO, out: IO[str], pretty: bool = False) -> int:
    """Answer every request of ``stream`` on ``out``, in order; the exit status: 0, 2 if
    any request was invalid, 1 if one met an internal error or the backend failed on a
    valid request (answered with status ``error``; the service goes on with the next
    request)."""
    service = MPCService()
    failed = internal = False
    for number, obj in iter_requests(stream):
        answer: dict[str, Any]
        try:
            if isinstance(obj, Exception):
                raise obj
            answer = service.solve(parse_request(obj))
            # A valid request the backend could not handle: exit status 1, as said.
            internal = internal or answer["status"] == "error"
        except UsageError as exc:
            failed = True
            answer = {"status": "error", "message": f"line {number}: {exc}"}
        except Exception as exc:  # noqa: BLE001 - one bad request must not end the service
            internal = True
            text = " ".join(str(exc).split())[:200]
            answer = {"status": "error", "message": f"line {number}: internal error "
                      f"({type(exc).__name__}: {text}); please report it"}
        answer = strict_json(answer)
        answer["line"] = number
        if isinstance(obj, Mapping) and "id" in obj:
            answer["id"] = obj["id"]
        out.write(json.dumps(answer, indent=2 if pretty else None, allow_nan=False) + "\n")
        out.flush()
    service.close()
    return 1 if internal else 2 if failed else 0
