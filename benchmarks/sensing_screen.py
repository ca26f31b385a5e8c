"""A first look at what the sensor and a breakdown cost a controller (issue 31).

Runs ``--controller`` on ``--seeds`` paired seeds (seed ``base + i`` in every setting) at
``--team`` on ``--work-radius``, under the seed's world and under one change each:
a detection range, a flat or a falling detection probability, position/velocity noise,
and robot ``n_R - 1`` broken down at step ``--fault-step``; then a detection range of
5000 over a mesh and over broadcast, the mesh with 30 % loss and a 2-step delay, and
that with the breakdown too.  Prints the mean A-metric per setting, the paired
difference to the seed's world with its standard error and the median wall time of one
run, and the machine's load average (runs share the CPU; only the A-metric and the
ratios of times within one screen mean much).

Not the knowledge frontier of the issue (``cmommt experiment knowledge`` is that
study's job); a screen that every setting runs and moves the A-metric as it should.

Run as ``python benchmarks/sensing_screen.py --controller acmommt --team 2x8 --seeds 32``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from cmommt.config import Channel, Fault, Scenario, Sensing
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate


def settings(n_robots: int, fault_step: int) -> list[tuple[str, dict]]:
    return [
        ("seed's world", {}),
        ("detection_range 5000", {"sensing": Sensing(detection_range=5000.0)}),
        ("p 0.7 flat", {"sensing": Sensing(detection_probability=0.7)}),
        ("D 5000, p 1 -> 0.3", {"sensing": Sensing(detection_range=5000.0,
                                                   detection_probability_edge=0.3)}),
        ("noise 300 / 30", {"sensing": Sensing(position_noise=300.0, velocity_noise=30.0)}),
        (f"breakdown r{n_robots - 1} @{fault_step}",
         {"faults": (Fault(n_robots - 1, fault_step),)}),
        # Sensing together with the channel (and a fault): the issue's headline setting,
        # then degraded by loss, delay and a breakdown.
        ("D 5000, mesh", {"sensing": Sensing(detection_range=5000.0),
                          "channel": Channel(topology="mesh")}),
        ("D 5000, broadcast", {"sensing": Sensing(detection_range=5000.0),
                               "channel": Channel(topology="broadcast")}),
        ("D 5000, mesh .3 / 2", {"sensing": Sensing(detection_range=5000.0),
                                 "channel": Channel(topology="mesh", loss=0.3, delay=2)}),
        (f"... + breakdown @{fault_step}",
         {"sensing": Sensing(detection_range=5000.0),
          "channel": Channel(topology="mesh", loss=0.3, delay=2),
          "faults": (Fault(n_robots - 1, fault_step),)}),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="acmommt")
    ap.add_argument("--team", default="2x8", help="NRxNT")
    ap.add_argument("--work-radius", type=float, default=20000.0)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=32)
    ap.add_argument("--base-seed", type=int, default=0)
    ap.add_argument("--fault-step", type=int, default=100)
    ap.add_argument("--knowledge", default="seed-4.2", help="the knowledge rule")
    args = ap.parse_args()
    n_r, n_t = (int(x) for x in args.team.split("x"))
    base = Scenario(n_robots=n_r, n_targets=n_t, work_radius=args.work_radius,
                    steps=args.steps, knowledge=args.knowledge)
    rows = settings(n_r, args.fault_step)
    a = np.zeros((len(rows), args.seeds))
    secs = np.zeros((len(rows), args.seeds))
    t0 = time.perf_counter()
    for s in range(args.seeds):
        for k, (_, change) in enumerate(rows):
            sc = base.replace(seed=args.base_seed + s, **change)
            c0 = time.perf_counter()
            a[k, s] = simulate(sc, make_controller(args.controller)).a_metric
            secs[k, s] = time.perf_counter() - c0
    wall = time.perf_counter() - t0
    print(f"{args.controller} {n_r}/{n_t}, {args.knowledge}, R_work {args.work_radius:g}, T {args.steps}, "
          f"seeds {args.base_seed}..{args.base_seed + args.seeds - 1}, "
          f"wall {wall:.0f} s, load {os.getloadavg()[0]:.1f}")
    print(f"{'setting':24} {'mean A':>7} {'paired diff':>12} {'s.e.':>6} {'s/run':>6}")
    for k, (name, _) in enumerate(rows):
        diff = a[k] - a[0]
        se = diff.std(ddof=1) / np.sqrt(args.seeds) if args.seeds > 1 else float("nan")
        print(f"{name:24} {a[k].mean():7.3f} {diff.mean():+12.3f} {se:6.3f} "
              f"{np.median(secs[k]):6.2f}")


if __name__ == "__main__":
    main()
