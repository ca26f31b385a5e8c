"""A numpy transcription of madrl-cmommt's environment and rule-based pursuers, for statistics.

madrl-cmommt (github.com/blakcapple/madrl-cmommt, commit 1372ff4) cannot run here: its
environment imports ``gym`` 0.23 and ``easydict``, which the shared venv does not have.
This script re-implements, line for line, what ``docs/peers.md`` specifies from its code:
``Package/SAT_ENV/satenv`` (``base.py``, ``env_utils/start.py``,
``dynamics/UnicycleDynamics.py``, ``policies/escape.py``), the pursuers ``algos/policy/
random.py`` and ``algos/policy/acmommt.py`` (with and without the probability-matrix
exploration of ``env_wrapper/env_utils/matrix.py`` and ``env_wrapper/popenv.py``), and the
evaluation loop of ``eval/eval_random.py`` / ``eval/eval_acmommt.py``.  It is the
independent reference the ``Scenario`` preset of issue 34 is to be tested against; it is
not part of ``cmommt``.

It draws from one legacy ``numpy.random.RandomState`` in their order (placement, then per
step the pursuers' goals, then the evaders' goals).  It omits the random draws of their
``matrix_computation = "sample"`` (which ``eval_random.py`` uses for a matrix its random
pursuers never read), so its streams are not theirs bit for bit; its statistics are.

Usage::

    python benchmarks/peers/madrl_reference.py --policy random --episodes 20 --seed 1
    python benchmarks/peers/madrl_reference.py --policy acmommt --episodes 20 --seed 1
    python benchmarks/peers/madrl_reference.py --policy acmommt-nomatrix --episodes 20
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

# base_cfg.py
N_P, N_E = 8, 8
DT, STEPS = 0.1, 3000
V_P, V_E = 0.3, 0.1
SEARCH_R, COMM_R, EVADER_SENSE_R = 1.25, 2.5, 1.5
MAX_TURN_STEP = DT * math.pi / 6          # start.py: dt * max_angular_v, per step
LO, HI = 0.0, 20.0                        # env_range [[0, 20], [0, 20]]
EVADER_GOAL_REACHED = 0.5                 # NEAR_GOAL_THRESHOLD
LOCAL_GRID = 0.5                          # the explore-rate grid
# common_config.yml: the probability matrix
GAMMA, GRID, LOCAL_SHAPE = 0.995, 2.5, (3, 10, 10)
MATRIX_EVERY = 10                         # eval_*.py: env_step % 10 == 0
# algos/policy/acmommt.py
D1, D2, SENSE, PREDICT = 0.5, 0.8, 1.25, 2.0
DR1, DR2 = 1.25, 2.0


def wrap(angle: float) -> float:
    """``satenv.env_utils.utils.wrap``: into [-pi, pi)."""
    while angle >= np.pi:
        angle -= 2 * np.pi
    while angle < -np.pi:
        angle += 2 * np.pi
    return angle


def wall_vector(pos: np.ndarray) -> np.ndarray:
    """The vector from the nearest wall to ``pos`` along one axis (their four copies)."""
    dx = [pos[0] - LO, pos[0] - HI]
    vx = dx[0] if abs(dx[0]) < abs(dx[1]) else dx[1]
    dy = [pos[1] - LO, pos[1] - HI]
    vy = dy[0] if abs(dy[0]) < abs(dy[1]) else dy[1]
    return np.array([vx, 0.0]) if abs(vx) < abs(vy) else np.array([0.0, vy])


def draw_goal(rs: np.random.RandomState) -> np.ndarray:
    """A way-point: ``0.8 * range * rand + min`` per axis, i.e. uniform in [0, 16)^2."""
    return np.array([(HI - LO) * 0.8 * rs.rand() + LO, (HI - LO) * 0.8 * rs.rand() + LO])


def target_force(d: float) -> float:
    """Their A-CMOMMT attraction to a target at distance ``d``."""
    if d <= D1:
        return -1 + d / D1
    if d <= D2:
        return (d - D1) / (D2 - D1)
    if d <= SENSE:
        return 1.0
    if d <= PREDICT:
        return 1 - (d - SENSE) / (PREDICT - SENSE)
    return 0.0


def robot_force(d: float) -> float:
    """Their A-CMOMMT force towards a teammate at distance ``d`` (negative: repulsion)."""
    if d <= DR1:
        return -1.0
    if d <= DR2:
        return -1 + (d - DR1) / (DR2 - DR1)
    return 0.0


@dataclass
class Obs:
    """``BaseEnv.get_obs``'s lists (evader ids are ``N_P + j`` as in their agent list)."""

    evader_sees: list[list[int]]       # evader j: pursuers within 1.5 (strict)
    pursuer_sees: list[list[int]]      # pursuer i: evader ids, own within 1.25, then relayed
    friends: list[list[int]]           # pursuer i: other pursuers within 2.5 (strict)
    observed: np.ndarray               # (N_E,) bool: some pursuer within 1.25 (strict)


class Env:
    """``BaseEnv`` with 8 pursuers, 8 escape evaders, the metric and the explore record."""

    def __init__(self, rs: np.random.RandomState, single_hop: bool = False) -> None:
        self.rs = rs
        self.single_hop = single_hop

    def reset(self) -> Obs:
        rs = self.rs
        p = np.zeros((N_P, 2))
        for i in range(N_P):                    # start.py: y drawn before x
            y = LO + (HI - LO) * (rs.rand() * 0.2 + 0.4)
            x = LO + (HI - LO) * (rs.rand() * 0.2 + 0.4)
            p[i] = (x, y)
        ph = np.array([rs.uniform(-np.pi, np.pi) for _ in range(N_P)])
        e = np.zeros((N_E, 2))
        L = HI - LO
        for j in range(N_E):
            u = rs.rand()
            if u < 0.25:
                y = LO + L * rs.rand()
                x = LO + L * (rs.rand() * 0.3)
            elif u < 0.5:
                y = LO + L * rs.rand()
                x = LO + L * (rs.rand() * 0.3 + 0.7)
            elif u < 0.75:
                x = LO + L * rs.rand()
                y = LO + L * (rs.rand() * 0.3)
            else:
                x = LO + L * rs.rand()
                y = LO + L * (rs.rand() * 0.3 + 0.7)
            e[j] = (x, y)
        eh = np.array([rs.uniform(-np.pi, np.pi) for _ in range(N_E)])
        self.pos = np.vstack([p, e])
        self.heading = np.concatenate([ph, eh])
        self.evader_goal: list[np.ndarray | None] = [None] * N_E
        self.env_step = 0
        self.record = np.zeros((N_E, STEPS))
        n = int(HI / LOCAL_GRID)
        self.explore = np.zeros((n, n))
        self.obs = self._observe()
        return self.obs

    def _observe(self) -> Obs:
        pp, ee = self.pos[:N_P], self.pos[N_P:]
        d_pe = np.sqrt((pp[:, None, 0] - ee[None, :, 0]) ** 2
                       + (pp[:, None, 1] - ee[None, :, 1]) ** 2)
        d_pp = np.sqrt((pp[:, None, 0] - pp[None, :, 0]) ** 2
                       + (pp[:, None, 1] - pp[None, :, 1]) ** 2)
        for i in range(N_P):
            self._mark_explored(pp[i])
        sees = d_pe < SEARCH_R
        self.record[np.nonzero(sees.any(axis=0))[0], self.env_step] = 1
        evader_sees = [[int(i) for i in np.nonzero(d_pe[:, j] < EVADER_SENSE_R)[0]]
                       for j in range(N_E)]
        pursuer_sees = [[N_P + int(j) for j in np.nonzero(sees[i])[0]] for i in range(N_P)]
        friends = [[int(k) for k in np.nonzero(d_pp[i] < COMM_R)[0] if k != i]
                   for i in range(N_P)]
        own = [list(s) for s in pursuer_sees]
        for i in range(N_P):                    # relayed in place: order-dependent
            for k in friends[i]:
                for t in (own[k] if self.single_hop else pursuer_sees[k]):
                    if t not in pursuer_sees[i]:
                        pursuer_sees[i].append(t)
        return Obs(evader_sees, pursuer_sees, friends, np.asarray(sees.any(axis=0)))

    def _mark_explored(self, pos: np.ndarray) -> None:
        """``BaseEnv._update_observed_env_record``: last step each 0.5 cell was seen."""
        g, rec = LOCAL_GRID, self.explore
        ox, oy, r = int(pos[0] // g), int(pos[1] // g), int(SEARCH_R // g)
        for i in range(ox - r, ox + r + 1):
            for j in range(oy - r, oy + r + 1):
                if i < 0 or i >= rec.shape[0] or j < 0 or j >= rec.shape[1]:
                    continue
                if (i * g - pos[0]) ** 2 + (j * g - pos[1]) ** 2 <= SEARCH_R ** 2:
                    rec[i, j] = self.env_step
                    if j - 1 >= 0:
                        rec[i, j - 1] = self.env_step
                    if i - 1 >= 0:
                        rec[i - 1, j] = self.env_step
                    if i - 1 >= 0 and j - 1 >= 0:
                        rec[i - 1, j - 1] = self.env_step

    def _escape(self, j: int) -> float:
        """``policies/escape.py``: the evader's heading error (the env scales it by dt)."""
        me = self.pos[N_P + j]
        seen = self.obs.evader_sees[j]
        if seen:
            vec = np.zeros(2)
            for i in seen:
                r = me - self.pos[i]
                s = np.sum(r ** 2)
                vec += r / s if s != 0 else np.zeros(2)
            wall = wall_vector(me)
            v = wall if np.sum(wall ** 2) < 1 else vec
        else:
            goal = self.evader_goal[j]
            if goal is None or math.dist(me, goal) <= EVADER_GOAL_REACHED:
                goal = self.evader_goal[j] = draw_goal(self.rs)
            v = goal - me
        return wrap(math.atan2(v[1], v[0]) - self.heading[N_P + j])

    def step(self, pursuer_turn: list[float]) -> bool:
        """One step; ``pursuer_turn[i]`` is pursuer i's action (rad/s before dt)."""
        acts = np.zeros((N_P + N_E, 2), dtype=np.float32)   # base.py: float32 actions
        for i in range(N_P):
            acts[i] = (V_P, pursuer_turn[i])
        for j in range(N_E):
            acts[N_P + j] = (V_E, self._escape(j))
        for k in range(N_P + N_E):                           # UnicycleDynamics.step
            limit = MAX_TURN_STEP if k < N_P else np.pi
            dh = min(max(float(acts[k, 1]) * DT, -limit), limit)
            h = wrap(dh + self.heading[k])
            v = float(acts[k, 0])
            self.pos[k] += (v * np.cos(h) * DT, v * np.sin(h) * DT)
            self.pos[k] = np.clip(self.pos[k], LO, HI)
            self.heading[k] = h
        self.obs = self._observe()
        self.env_step += 1
        return self.env_step >= STEPS

    def observe_rate(self) -> float:
        """``compute_metrix``'s ``average_tracking_ratio``: mean over evaders and steps."""
        return float(np.mean(self.record))

    def explore_rate(self) -> float:
        """``average_certainty_ratio``: mean last-seen step of the 0.5 cells over T."""
        return float(np.mean(self.explore) / self.env_step)


class RandomPursuer:
    """``algos/policy/random.py``: way-points, a 1.3 arrival and 2.5 spacing, walls."""

    def __init__(self) -> None:
        self.goal: np.ndarray | None = None

    def update_goal(self, pos: np.ndarray, rs: np.random.RandomState) -> None:
        if self.goal is None:
            self.goal = draw_goal(rs)
        elif math.dist(pos, self.goal) <= 1.3:
            old = self.goal
            while math.dist(self.goal, old) < 2.5:
                self.goal = draw_goal(rs)

    def act(self, env: Env, i: int) -> float:
        pos = env.pos[i]
        wall = wall_vector(pos)
        self.update_goal(pos, env.rs)
        assert self.goal is not None
        v = wall if np.sum(wall ** 2) < 1 else self.goal - pos
        return wrap(math.atan2(v[1], v[0]) - env.heading[i])


class AcmommtPursuer(RandomPursuer):
    """``algos/policy/acmommt.py``: normalized robot + 2 target + explore vectors."""

    def __init__(self, use_matrix: bool) -> None:
        super().__init__()
        self.use_matrix = use_matrix

    def act_with(self, env: Env, i: int, local: np.ndarray | None) -> float:
        pos, obs = env.pos[i], env.obs
        explore = np.zeros(2)
        if self.use_matrix:
            assert local is not None
            m = np.mean(local, axis=0)
            w = 1 / (np.abs(m - 0.5) / 0.5 + 1)
            ii, jj = np.meshgrid(np.arange(m.shape[0]), np.arange(m.shape[1]), indexing="ij")
            centroid = np.array([np.sum(w * ii), np.sum(w * jj)]) / np.sum(w)
            explore = centroid - np.array([(m.shape[0] - 1) / 2, (m.shape[1] - 1) / 2])
        tv = np.zeros(2)
        for t in obs.pursuer_sees[i]:
            weight = 1.0
            for k in obs.friends[i]:
                if math.dist(env.pos[t], env.pos[k]) < SENSE:
                    weight -= 0.2
            weight = max(weight, 0)
            vec = env.pos[t] - pos
            d = float(np.linalg.norm(vec))
            tv += target_force(d) * (vec / d if d != 0 else vec) * weight
        rv = np.zeros(2)
        for k in obs.friends[i]:
            vec = env.pos[k] - pos
            d = float(np.linalg.norm(vec))
            rv += robot_force(d) * (vec / d if d != 0 else vec)

        def unit(x: np.ndarray) -> np.ndarray:
            n = np.linalg.norm(x)
            return x / n if n != 0 else x

        motion = unit(rv) + 2 * unit(tv) + unit(explore)
        wall = wall_vector(pos)
        self.update_goal(pos, env.rs)
        assert self.goal is not None
        if np.sum(wall ** 2) < 1:
            motion = wall
        elif np.sum(motion ** 2) == 0:
            motion = self.goal - pos
        return wrap(math.atan2(motion[1], motion[0]) - env.heading[i])


class Matrices:
    """The pursuers' local probability matrices (``popenv.py``, ``matrix.py`` "geometry")."""

    def __init__(self) -> None:
        n = len(np.mgrid[GRID:HI:GRID]) + 1        # create_matrix: 8 cells of 2.5
        self.m = [np.full((n, n), 0.5) for _ in range(N_P)]
        self.frames: np.ndarray | None = None

    @staticmethod
    def _update(mat: np.ndarray, pursuers: list[np.ndarray], evaders: list[np.ndarray]) -> None:
        mat[mat < 0.5] = 1 - (1 - mat[mat < 0.5]) * GAMMA
        mat[mat > 0.5] = mat[mat > 0.5] * GAMMA
        offsets = np.array([[-1, 1], [1, 1], [-1, -1], [1, -1]]) * (GRID / 2)
        cells: dict[tuple[int, int], list[tuple[float, int, int]]] = {}
        for pos in pursuers:
            pts = np.clip(pos + offsets, 0, HI)
            idx = (pts // GRID).astype(int)
            gx, gy = idx[1, 0] * GRID, idx[1, 1] * GRID
            for c in range(4):
                px, py = pts[c]
                if px == 0 or py == 0 or px == HI or py == HI:
                    continue
                area = abs(px - gx) * abs(py - gy)
                cells.setdefault((int(idx[c, 0]), int(idx[c, 1])), []).append(
                    (area, 1 if px - gx > 0 else -1, 1 if py - gy > 0 else -1))
        for (x, y), entries in cells.items():
            seen: set[tuple[int, int]] = set()
            for n, (area, dx, dy) in enumerate(entries):
                p = area / GRID ** 2 * 0.5
                if n > 0 and (dx, dy) in seen:
                    p /= 2
                mat[x, y] = max(0.0, mat[x, y] - p * 0.13)
                seen.add((dx, dy))
        top = int(HI // GRID) - 1
        for pos in evaders:
            mat[min(int(pos[0] // GRID), top), min(int(pos[1] // GRID), top)] = 1.0

    def update(self, env: Env) -> None:
        """``POPEnv._get_local_matrix``: update, merge with friends, sample 10 x 10."""
        obs = env.obs
        for i in range(N_P):
            group = [env.pos[k] for k in obs.friends[i]] + [env.pos[i]]
            self._update(self.m[i], group, [env.pos[t] for t in obs.pursuer_sees[i]])
        before = [mat.copy() for mat in self.m]
        for i in range(N_P):
            cur = before[i]
            for k in obs.friends[i]:
                cur = np.where(np.abs(cur - 0.5) > np.abs(before[k] - 0.5), cur, before[k])
            self.m[i] = cur
        local = np.zeros((N_P, LOCAL_SHAPE[1], LOCAL_SHAPE[2]))
        half = LOCAL_SHAPE[1] // 2
        for i in range(N_P):
            for a in range(LOCAL_SHAPE[1]):
                for b in range(LOCAL_SHAPE[2]):
                    lx = (a - half) * LOCAL_GRID + env.pos[i, 0]
                    ly = (b - half) * LOCAL_GRID + env.pos[i, 1]
                    if lx < 0 or lx > HI or ly < 0 or ly > HI:
                        continue
                    cx, cy = np.clip([lx, ly], 0, HI - 0.01)
                    local[i, a, b] = self.m[i][int(cx // GRID), int(cy // GRID)]
        if self.frames is None:
            self.frames = np.repeat(local[:, None], LOCAL_SHAPE[0], axis=1)
        else:
            self.frames = np.concatenate([self.frames[:, 1:], local[:, None]], axis=1)


def run_episodes(policy: str, episodes: int, seed: int,
                 single_hop: bool = False) -> list[dict[str, float]]:
    """``eval_*.py``'s loop: one stream seeded once, policies kept across episodes.

    ``single_hop``: relay only what a teammate itself observes (not their in-place,
    index-order-dependent relay of relayed targets).
    """
    rs = np.random.RandomState(seed)
    env = Env(rs, single_hop)
    use_matrix = policy == "acmommt"
    pursuers = ([RandomPursuer() for _ in range(N_P)] if policy == "random"
                else [AcmommtPursuer(use_matrix) for _ in range(N_P)])
    out = []
    for _ in range(episodes):
        env.reset()
        mats = Matrices()
        mats.update(env)
        speeds, turns = [], []
        done = False
        while not done:
            before = env.pos[N_P:].copy()
            turn = [p.act_with(env, i, None if mats.frames is None else mats.frames[i])
                    if isinstance(p, AcmommtPursuer) else p.act(env, i)
                    for i, p in enumerate(pursuers)]
            h0 = env.heading[:N_P].copy()
            done = env.step(turn)
            speeds.append(np.linalg.norm(env.pos[N_P:] - before, axis=1) / DT)
            turns.append(np.abs([wrap(a) for a in env.heading[:N_P] - h0]))
            if env.env_step % MATRIX_EVERY == 0 and use_matrix:
                mats.update(env)
        sp = np.concatenate(speeds)
        out.append({"observe_rate": env.observe_rate(), "explore_rate": env.explore_rate(),
                    "evader_speed_mean": float(sp.mean()),
                    "evader_speed_below_0.099": float(np.mean(sp < 0.099)),
                    "pursuer_turn_max": float(np.max(np.concatenate(turns)))})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", choices=("random", "acmommt", "acmommt-nomatrix"),
                    default="random")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1,
                    help="their --seed; the stream is RandomState(10 * seed) as in eval_*.py")
    ap.add_argument("--single-hop", action="store_true",
                    help="relay only a teammate's own observations (not their code's rule)")
    ap.add_argument("--json", action="store_true", help="one JSON line per episode")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        print("error: --episodes: must be >= 1", file=sys.stderr)
        return 2
    t0 = time.process_time()
    rows = run_episodes(args.policy, args.episodes, 10 * args.seed, args.single_hop)
    cpu = time.process_time() - t0
    if args.json:
        for r in rows:
            print(json.dumps(r))
    rates = np.array([r["observe_rate"] for r in rows])
    sd = rates.std(ddof=1) if len(rates) > 1 else float("nan")
    print(f"{args.policy}: {len(rates)} episodes of {STEPS} steps, seed {args.seed}: "
          f"observe rate mean {rates.mean():.4f}, sd {sd:.4f}, "
          f"explore rate {np.mean([r['explore_rate'] for r in rows]):.4f}, "
          f"evader speed {np.mean([r['evader_speed_mean'] for r in rows]):.4f}, "
          f"max pursuer turn/step {max(r['pursuer_turn_max'] for r in rows):.5f}, "
          f"{cpu:.1f} CPU s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
