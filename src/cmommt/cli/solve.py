"""``cmommt solve``: the CMOMMT MPC problem as a service to other programs.

Reads one JSON object, or JSON Lines (one request per line), from FILE or standard
input (``-``) and writes one JSON answer per request, in order, on standard output::

    {"robots": [[x, y, vx, vy], ...], "targets": [[x, y, vx, vy], ...], "horizon": 5,
     "model": {...CmommtModelParams fields...}, "solver": {"preset": "exact",
     "backend": "highs", "time_limit": 10.0, "mip_rel_gap": 0.0001, ...}}

A thin shell: the request schema and the service are :mod:`cmommt.planning.service`;
the answer fields are listed by ``cmommt solve --help`` and in ``docs/solve.md``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from typing import Any, BinaryIO

from cmommt.errors import UsageError

#: The example of ``solve --help``: one robot, one target, the default horizon.
EXAMPLE = '{"robots": [[0,0,0,0]], "targets": [[2000,0,50,0]]}'


def request_format() -> str:
    """The request and answer fields, as ``cmommt solve --help`` lists them."""
    from cmommt.cli.common import field_docs, format_default, plain_text, wrap
    from cmommt.mld.cmommt_model import CmommtModelParams, Formulation
    from cmommt.planning import PRESETS
    from cmommt.planning.service import DEFAULT_STRATEGY, MAX_HORIZON, MAX_PAIR_STAGES, \
        MAX_POLYGON

    opts = DEFAULT_STRATEGY.options
    sd = {"backend": DEFAULT_STRATEGY.backend, "time_limit": format_default(opts.time_limit),
          "mip_rel_gap": format_default(opts.mip_rel_gap), "threads": opts.threads}

    def listing(cls: type) -> str:
        docs = field_docs(cls)
        return "\n".join(f"  {f.name} = {format_default(f.default)}\n"
                         + wrap(plain_text(docs.get(f.name, "")), 6, width=79)
                         for f in fields(cls))

    model, formulation = listing(CmommtModelParams), listing(Formulation)
    return f"""\
request (a JSON object per line; lengths in the seed's length units, times in s)
  robots   required; [[x, y, vx, vy], ...], one row per robot (>= 1), numbers in
           [-1e9, 1e9]: positions [length units], velocities [length units/s]
  targets  required; [[x, y, vx, vy], ...], one row per target (>= 1)
  horizon  prediction horizon N [steps], integer in [1, {MAX_HORIZON}] (default 5)
  model    object of model parameters, listed below (default: all defaults)
  solver   object, how to solve: preset ({' or '.join(PRESETS)}; default exact:
           the exact speed-ups and tuned settings, the same optimum; seed: the
           seed's plain model), backend (default {sd['backend']}; see docs/solvers.md),
           time_limit [s] per solve, > 0 or null (default {sd['time_limit']}),
           mip_rel_gap >= 0 (default {sd['mip_rel_gap']}), threads in [1, 256] (default {sd['threads']}),
           verbose: solver log on stderr (false), presolve (true),
           tuned: measured solver settings (the preset's), tuning: general
           or one-robot, extra: raw backend options, lp_first, drop_bound,
           warm_start (false), and the formulation flags listed below
  weights  with model.target_weights: {{"count": [N+1][n_T],
           "distance": [N+1][n_T]}}, numbers >= 0 weighing (15) and (16) per
           target and step (default all 1)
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
  certified     true if lp_first's LP was proved optimal and no MILP was solved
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

formulation flags in solver (name = default of the seed preset; exact sets
fixed_targets, reach_bounds, continuous_s, drop_nonbinding_rows):
{formulation}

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


def run(args: argparse.Namespace) -> int:
    from cmommt.planning.service import serve

    if args.file == "-":
        stream: BinaryIO = sys.stdin.buffer
    else:
        try:
            stream = open(args.file, "rb")
        except OSError as exc:
            raise UsageError(f"file: cannot read {args.file}: {exc.strerror}") from None
    with stream:
        return serve(stream, sys.stdout, pretty=args.pretty)
