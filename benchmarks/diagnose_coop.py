"""Where a controller loses A against the static bound, step by step (docs/mpc_coop.md).

For paired seeds ``run_seed(base, i)`` of one point, runs the controller (a variant of
``benchmarks/study_mpc.py``), computes the static bound's per-step count and prints:

* the observed count and the bound's count per time window (mean over seeds), and the
  share of the total loss (bound - observed) in each window;
* per robot-step: the share holding no target (by role), the mean held;
* duplication: the share of observed target-steps held by two or more robots;
* lost episodes: runs of unobserved steps of a target after it was observed, their
  median and mean length and the share of the target-steps lost in runs longer than
  20 and 50 steps; target-steps before a target was ever observed.

Usage::

    python -m benchmarks.diagnose_coop --variant coop --point 2x8@20000 --runs 16 \\
        --seed 1000
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np


LOCAL_REACH = (300.0, 1500.0)
WINDOWS = ((1, 25), (26, 50), (51, 100), (101, 150), (151, 200))


def one_run(name: str, point: str, index: int, base: int, steps: int) -> dict[str, Any]:
    from benchmarks.study_mpc import variant

    from cmommt.analysis.bound import scenario_bound
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.controllers.mpc_coop import CoopMPC
    from cmommt.experiments.definitions import parse_point
    from cmommt.experiments.seeding import run_seed
    from cmommt.sim.simulator import simulate

    ctrl, params = variant(name)
    n_r, n_t, radius = parse_point(point)
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=steps,
                  seed=run_seed(base, index))
    controller = make_controller(ctrl, params)
    log: list[dict[int, tuple[set[int], set[int]]]] = []
    if ctrl == "mpc-coop":
        # mpc-coop: each robot's group and model targets, from the messages of each step.
        assert isinstance(controller, CoopMPC)
        coop = controller
        compute = controller.compute

        def logged(obs: Any) -> Any:
            out = compute(obs)
            sent = [(r.robot, r.last_message) for r in coop.robots]
            log.append({i: (set(m.group_ids.tolist()), set(m.claim_ids.tolist()))
                        for i, m in sent if m is not None})
            return out

        controller.compute = logged  # type: ignore[method-assign]
    res = simulate(sc, controller)
    bound = scenario_bound(sc).covered
    r1 = sc.observation_range
    rob, tgt = res.robots[:, :, 0:2], res.targets[:, :, 0:2]
    d = np.linalg.norm(rob[:, :, None, :] - tgt[:, None, :, :], axis=3)  # (T+1, nR, nT)
    near = d <= r1
    held = near.sum(axis=2)                                            # (T+1, nR)
    obs = res.observed
    dup = (near.sum(axis=1) >= 2) & obs
    roles = res.roles if res.roles is not None else np.full((steps, n_r), "")
    lost_runs: list[int] = []
    never = 0
    for j in range(n_t):
        seen = obs[1:, j]
        first = np.flatnonzero(seen)
        if first.size == 0:
            never += steps
            continue
        never += int(first[0])
        run = 0
        for s in seen[first[0]:]:
            if s:
                if run:
                    lost_runs.append(run)
                run = 0
            else:
                run += 1
        if run:
            lost_runs.append(run)
    # Best disc of R1 whose centre lies within D of each robot (grid of centres).
    local = {}
    for reach in LOCAL_REACH:
        g = np.arange(-reach, reach + 1, 100.0)
        gx, gy = np.meshgrid(g, g)
        ok = gx**2 + gy**2 <= reach * reach
        offs = np.column_stack([gx[ok], gy[ok]])                       # (C, 2)
        best = np.zeros(held.shape)
        for t in range(rob.shape[0]):
            c = rob[t][:, None, :] + offs[None, :, :]                  # (nR, C, 2)
            dd = np.linalg.norm(c[:, :, None, :] - tgt[t][None, None, :, :], axis=3)
            best[t] = (dd <= r1).sum(axis=2).max(axis=1)
        local[str(reach)] = best.tolist()
    # Loss events: a target observed at t-1 and not at t; what the robot nearest to it at
    # t-1 still holds at t.
    events = []
    kinds: dict[str, int] = {}
    for t in range(2, steps + 1):
        for j in map(int, np.flatnonzero(obs[t - 1] & ~obs[t])):
            i = int(np.argmin(d[t - 1, :, j]))
            events.append(int(held[t, i]))
            if log:
                group, model = log[t - 1][i]  # the message of the decision t-1 -> t
                kind = "group" if j in group else "model" if j in model else "outside"
                kinds[kind] = kinds.get(kind, 0) + 1
    changes = [sum(log[t][i][0] != log[t + 1][i][0] for t in range(50, len(log) - 1))
               / max(len(log) - 51, 1) for i in range(n_r)] if log else []
    gap = np.linalg.norm(rob[:, :, None, :] - rob[:, None, :, :], axis=3)
    gap[:, np.arange(n_r), np.arange(n_r)] = np.inf
    mate = (gap.min(axis=2) <= sc.communication_range).tolist()       # (T+1, nR)
    return {"a": float(res.a_metric), "bound": bound.tolist(), "local": local, "mate": mate,
            "events": events, "kinds": kinds, "group_changes": changes,
            "observed": obs.sum(axis=1).tolist(), "held": held.tolist(),
            "roles": roles.tolist(), "dup": dup.sum(axis=1).tolist(),
            "lost_runs": lost_runs, "never": never, "n_t": n_t, "n_r": n_r}


def report(rows: list[dict[str, Any]]) -> str:
    n_t = rows[0]["n_t"]
    bound = np.array([r["bound"] for r in rows], dtype=float)     # (S, T+1)
    obs = np.array([r["observed"] for r in rows], dtype=float)
    held = np.array([r["held"] for r in rows], dtype=float)        # (S, T+1, nR)
    roles = np.array([r["roles"] for r in rows])                   # (S, T, nR)
    dup = np.array([r["dup"] for r in rows], dtype=float)
    a = np.mean([r["a"] for r in rows])
    out = [f"A = {a:.3f}, bound = {bound[:, 1:].mean() / n_t:.3f} ({len(rows)} seeds)", "",
           "| steps | observed | bound | loss share | 0 held | held/robot | dup |",
           "|---|---|---|---|---|---|---|"]
    total_loss = (bound[:, 1:] - obs[:, 1:]).sum()
    for lo, hi in WINDOWS:
        sl = slice(lo, hi + 1)
        loss = (bound[:, sl] - obs[:, sl]).sum()
        zero = (held[:, sl] == 0).mean()
        dshare = dup[:, sl].sum() / max(obs[:, sl].sum(), 1.0)
        out.append(f"| {lo}-{hi} | {obs[:, sl].mean():.2f} | {bound[:, sl].mean():.2f} | "
                   f"{loss / total_loss:.0%} | {zero:.0%} | {held[:, sl].mean():.2f} | "
                   f"{dshare:.0%} |")
    late = held[:, 101:].astype(int).ravel()
    hist = np.bincount(late, minlength=5) / late.size
    mate = np.array([r["mate"] for r in rows], dtype=bool)[:, 101:]
    out += ["", f"after step 100: robot-steps with a teammate within R3 {mate.mean():.0%}; "
            "holding 0/1/2/3/4+ targets: " + "/".join(f"{h:.0%}" for h in
                                                     [*hist[:4], hist[4:].sum()])]
    zero = held[:, 1:] == 0
    out += ["", f"robot-steps holding none: {zero.mean():.1%}; by role of that step:"]
    r = roles[zero[:, : roles.shape[1]]] if roles.size else np.array([])
    names, counts = np.unique(r, return_counts=True)
    out.append(", ".join(f"{n or '-'} {c / zero.sum():.0%}" for n, c in
                         sorted(zip(names, counts), key=lambda x: -x[1])))
    out += ["", "best disc within D of a robot minus what it holds (per robot-step), "
            "summed over robots, per step:"]
    for reach in LOCAL_REACH:
        loc = np.array([r["local"][str(reach)] for r in rows], dtype=float)
        cells = []
        for lo, hi in WINDOWS:
            sl = slice(lo, hi + 1)
            cells.append(f"{lo}-{hi}: {(loc[:, sl] - held[:, sl]).sum(axis=2).mean():.2f}")
        out.append(f"D = {reach:g}: " + ", ".join(cells))
    ev = np.concatenate([np.asarray(r["events"], dtype=int) for r in rows])
    out.append(f"loss events: {ev.size / len(rows):.1f} per run; the robot nearest to the "
               f"lost target then holds 0: {(ev == 0).mean():.0%}, 1: {(ev == 1).mean():.0%},"
               f" 2+: {(ev >= 2).mean():.0%}")
    kinds: dict[str, int] = {}
    for r in rows:
        for k, v in r.get("kinds", {}).items():
            kinds[k] = kinds.get(k, 0) + v
    if kinds:
        n = sum(kinds.values())
        out.append("the lost target was, in that robot's last message: " + ", ".join(
            f"{k} {v / n:.0%}" for k, v in sorted(kinds.items())) + "; group changes per "
            f"robot-step after step 50: "
            f"{np.mean([c for r in rows for c in r['group_changes']]):.3f}")
    runs = np.concatenate([np.asarray(r["lost_runs"], dtype=int) for r in rows])
    lost_steps = runs.sum()
    never = sum(r["never"] for r in rows)
    out += ["", f"lost episodes: {runs.size / len(rows):.1f} per run, median {np.median(runs):.0f}"
            f" steps, mean {runs.mean():.1f}; target-steps lost in episodes > 20: "
            f"{runs[runs > 20].sum() / lost_steps:.0%}, > 50: "
            f"{runs[runs > 50].sum() / lost_steps:.0%}; never yet observed: "
            f"{never / (never + lost_steps):.0%} of unobserved target-steps"]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="coop")
    ap.add_argument("--point", default="2x8@20000")
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--json", type=Path, help="also write the per-run rows here")
    args = ap.parse_args(argv)
    rows = [one_run(args.variant, args.point, i, args.seed, args.steps)
            for i in range(args.runs)]
    if args.json:
        args.json.write_text(json.dumps(rows))
    print(report(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
