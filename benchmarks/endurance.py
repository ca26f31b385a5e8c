"""Endurance: many controller calls in one process, with resident memory sampled throughout.

Run as ``python -m benchmarks.endurance`` (full: 100,000 controller calls, then a
10,000-step A-CMOMMT run with 5 robots and 20 targets) or with smaller numbers, e.g.
``python -m benchmarks.endurance --mpc-calls 2000 --acmommt-calls 2000 --long-steps 500``.

Phase 1 drives one controller instance through back-to-back runs of ``--chunk`` steps
(every run resets it, so its model bank and solver session are rebuilt each time, as in a
sweep) and records the resident set size after each run:

* ``mpc`` with 1 robot, 1 target and horizon ``--horizon`` (default 1): one MILP solve per
  call, the cheapest configuration that still exercises the solver every step;
* ``acmommt`` with 5 robots and 20 targets: the simulator and views at a realistic size.

Phase 2 is one long run (``--long-steps``, default 10,000) of ``acmommt`` with 5 robots and
20 targets, and, with ``--long-mpc-steps N``, of ``mpc`` at that size too.

Memory comes from ``/proc/self/statm`` (current RSS) and ``resource.getrusage`` (peak).
"Flat" is judged after the first chunk (imports, first model builds and allocator pools
are one-time costs): growth from the end of chunk 1 to the end is what a leak would show.
``--json FILE`` writes every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate

_PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """Current resident set size of this process [MiB] (``/proc/self/statm``)."""
    with open("/proc/self/statm", encoding="ascii") as fh:
        return int(fh.read().split()[1]) * _PAGE / 2**20


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far [MiB] (``getrusage``; Linux: KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


@dataclass
class Endurance:
    """Figures of one phase-1 series."""

    label: str
    calls: int = 0              # controller.compute calls (one per step)
    solver_calls: int = 0       # MILP solves recorded (finite solve_times)
    fallbacks: int = 0
    wall_s: float = 0.0
    rss_mb: list[float] = field(default_factory=list)  # after each chunk

    @property
    def growth_after_first_mb(self) -> float:
        return self.rss_mb[-1] - self.rss_mb[0] if self.rss_mb else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "calls": self.calls, "solver_calls": self.solver_calls,
                "fallbacks": self.fallbacks, "wall_s": self.wall_s,
                "us_per_call": 1e6 * self.wall_s / max(self.calls, 1),
                "rss_first_chunk_mb": self.rss_mb[0] if self.rss_mb else None,
                "rss_end_mb": self.rss_mb[-1] if self.rss_mb else None,
                "growth_after_first_mb": self.growth_after_first_mb,
                "rss_samples_mb": self.rss_mb}


def hammer(label: str, controller: str, scenario: Scenario, params: dict[str, Any],
           calls: int, chunk: int) -> Endurance:
    """Run one controller instance for ``calls`` steps in runs of ``chunk`` steps."""
    ctrl = make_controller(controller, params)
    out = Endurance(label)
    t0 = time.perf_counter()
    run = 0
    while out.calls < calls:
        steps = min(chunk, calls - out.calls)
        res = simulate(scenario.replace(steps=steps, seed=run), ctrl)
        stats = res.solver_stats()
        out.calls += steps
        out.solver_calls += stats.get("calls", 0)
        out.fallbacks += stats.get("fallbacks", 0)
        out.rss_mb.append(rss_mb())
        run += 1
        del res
    out.wall_s = time.perf_counter() - t0
    return out


def long_run(controller: str, steps: int) -> dict[str, Any]:
    sc = Scenario(n_robots=5, n_targets=20, steps=steps, seed=1)
    before = rss_mb()
    t0 = time.perf_counter()
    res = simulate(sc, make_controller(controller))
    wall = time.perf_counter() - t0
    summary = res.summary()
    return {"controller": controller, "robots": 5, "targets": 20, "steps": res.steps,
            "a_metric": res.a_metric, "wall_s": wall, "ms_per_step": 1e3 * wall / steps,
            "rss_before_mb": before, "rss_after_mb": rss_mb(),
            "fallbacks": summary.get("fallbacks"), "roles": summary.get("roles")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mpc-calls", type=int, default=30_000,
                    help="phase 1: mpc (1 robot, 1 target) controller calls (default 30000)")
    ap.add_argument("--acmommt-calls", type=int, default=70_000,
                    help="phase 1: acmommt (5 robots, 20 targets) calls (default 70000)")
    ap.add_argument("--horizon", type=int, default=1, help="phase 1 mpc horizon N (default 1)")
    ap.add_argument("--chunk", type=int, default=1000, help="steps per run (default 1000)")
    ap.add_argument("--long-steps", type=int, default=10_000,
                    help="phase 2: acmommt 5x20 run length (default 10000; 0 skips)")
    ap.add_argument("--long-mpc-steps", type=int, default=0,
                    help="phase 2: also an mpc 5x20 run of this length (default 0: skip)")
    ap.add_argument("--json", metavar="FILE", help="write all figures as JSON")
    args = ap.parse_args(argv)

    report: dict[str, Any] = {"rss_start_mb": rss_mb(), "series": [], "long": []}
    series = [
        ("mpc 1x1 N=%d" % args.horizon, "mpc", Scenario(n_robots=1, n_targets=1),
         {"horizon": args.horizon}, args.mpc_calls),
        ("acmommt 5x20", "acmommt", Scenario(n_robots=5, n_targets=20), {}, args.acmommt_calls),
    ]
    for label, name, sc, params, calls in series:
        if calls <= 0:
            continue
        e = hammer(label, name, sc, params, calls, args.chunk)
        report["series"].append(e.to_dict())
        print(f"{label}: {e.calls} calls ({e.solver_calls} solves, {e.fallbacks} fallbacks) in "
              f"{e.wall_s:.1f} s ({1e6 * e.wall_s / e.calls:.0f} us/call); RSS after first "
              f"chunk {e.rss_mb[0]:.1f} MiB, at end {e.rss_mb[-1]:.1f} MiB "
              f"(growth {e.growth_after_first_mb:+.1f} MiB)", flush=True)
    total = sum(s["calls"] for s in report["series"])
    report["total_calls"] = total
    report["rss_after_phase1_mb"] = rss_mb()
    print(f"phase 1: {total} controller calls; RSS at start {report['rss_start_mb']:.1f} MiB, "
          f"after {report['rss_after_phase1_mb']:.1f} MiB", flush=True)
    for name, steps in (("acmommt", args.long_steps), ("mpc", args.long_mpc_steps)):
        if steps > 0:
            r = long_run(name, steps)
            report["long"].append(r)
            print(f"{name} 5x20, {r['steps']} steps: completed in {r['wall_s']:.1f} s "
                  f"({r['ms_per_step']:.2f} ms/step), A = {r['a_metric']:.4f}, RSS "
                  f"{r['rss_before_mb']:.1f} -> {r['rss_after_mb']:.1f} MiB", flush=True)
    report["rss_end_mb"] = rss_mb()
    report["peak_rss_mb"] = peak_rss_mb()
    print(f"RSS at start {report['rss_start_mb']:.1f} MiB, at end {report['rss_end_mb']:.1f} "
          f"MiB, peak {report['peak_rss_mb']:.1f} MiB")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
