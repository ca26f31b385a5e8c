"""Cost of the channel models per step: the views' reports (``sim.views.Sharing``) on
the seed's start, for teams of growing size, against the direct rule of the seed's
channel, all measured in one run (medians and p90 of the per-step time of
``build_views``, and each channel's ratio to the direct rule at the same size).

    python benchmarks/bench_channel.py --robots 20 200 800 --steps 30

The world is the seed's start spread over a square of side ``4 * R3 * sqrt(n_R / 20)``
(so a robot's neighbours within R3 stay about as many as the team grows), targets four
per robot, moving as the world steps them under zero commands.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from cmommt.config import Channel, Scenario
from cmommt.sim.views import Geometry, build_views, view_reach
from cmommt.sim.world import sharing_of

CHANNELS: dict[str, Channel] = {
    "seed (direct)": Channel(),
    "range delay 1": Channel(delay=1),
    "range loss 0.3": Channel(loss=0.3),
    "mesh": Channel(topology="mesh"),
    "burst": Channel(loss=0.1, burst_enter=0.05, burst_exit=0.3),
    "broadcast": Channel(topology="broadcast"),
}


def _world(n_r: int, seed: int) -> tuple[Scenario, np.ndarray, np.ndarray]:
    side = 4 * 5000.0 * np.sqrt(n_r / 20)
    sc = Scenario(n_robots=n_r, n_targets=4 * n_r, work_radius=side, seed=seed)
    rng = np.random.default_rng(seed)
    robots = np.zeros((n_r, 4))
    robots[:, :2] = rng.uniform(-side / 2, side / 2, (n_r, 2))
    targets = np.zeros((4 * n_r, 4))
    targets[:, :2] = rng.uniform(-side / 2, side / 2, (4 * n_r, 2))
    targets[:, 2:] = rng.normal(0.0, 80.0, (4 * n_r, 2))
    return sc, robots, targets


def measure(n_r: int, steps: int, channel: Channel) -> np.ndarray:
    """Per-step seconds of ``build_views`` over ``steps`` steps (targets drifting)."""
    sc, robots, targets = _world(n_r, 1)
    sc = sc.replace(channel=channel)
    sharing = sharing_of(sc)
    out = np.empty(steps)
    for t in range(steps):
        tg = targets.copy()
        tg[:, :2] += t * tg[:, 2:]
        geo = Geometry.of(robots, tg, reach=view_reach(sc))
        t0 = time.perf_counter()
        build_views(sc, robots, tg, step=t, geometry=geo, sharing=sharing)
        out[t] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[20, 200, 800])
    ap.add_argument("--steps", type=int, default=30)
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} cores; {args.steps} steps each")
    print(f"{'n_R':>5}  {'channel':<16}{'median ms':>10}{'p90 ms':>9}{'x direct':>9}")
    for n_r in args.robots:
        base = None
        for name, ch in CHANNELS.items():
            if name == "broadcast" and n_r > 200:
                continue        # n_R^2 reports by definition
            times = measure(n_r, args.steps, ch)
            med = float(np.median(times))
            base = med if base is None else base
            print(f"{n_r:>5}  {name:<16}{1e3 * med:>10.2f}"
                  f"{1e3 * float(np.percentile(times, 90)):>9.2f}{med / base:>9.2f}")


if __name__ == "__main__":
    main()
