"""The group choice of ``mpc-coop``: which targets one disc can hold longest.

A robot of :mod:`cmommt.controllers.mpc_coop` puts into its MILP, first, the targets
of its *group*: those a disc of the model's observation range, moving at constant
velocity, keeps inside for the most (target, step) pairs over a lookahead, the way
there counted.  :func:`best_group` is that choice, in numpy over every candidate disc at
once; it knows nothing of robots' messages or MILPs.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["CHUNK_ENTRIES", "best_group"]

#: Largest number of (disc, target, step) entries :func:`best_group` scores at once: its
#: memory stays a few tens of MB whatever the number of targets.
CHUNK_ENTRIES = 1 << 21


def best_group(states: np.ndarray, eligible: np.ndarray, robot: np.ndarray, steps: int,
               radius: float, dt: float, v_max: float, limit: int | None = None
               ) -> tuple[np.ndarray, float]:
    """The targets one disc can hold longest over ``steps`` steps ahead, and its value.

    Candidate discs move at constant velocity: for every pair ``i <= j`` of eligible
    targets, the disc centred between them and moving with their mean velocity; the
    best one is refined once to the mean position and velocity of its members.  A disc's
    value is the number of (target, step) pairs ``k = k_0 .. steps`` with an eligible
    target's straight-line prediction within ``radius`` of the centre, where ``k_0`` is
    the robot's time to reach the disc (closing at ``v_max`` minus the disc's speed, at
    least a quarter of ``v_max``).  Members: the targets inside for at least half of the
    counted steps.  Ties go to the first pair in the order ``(i, j)``.

    The discs are scored in chunks of at most ``CHUNK_ENTRIES`` (disc, target, step)
    entries, and a disc the robot cannot reach within ``steps`` (``k_0 > steps``, value
    0) is not scored at all: both leave the result unchanged.

    Parameters
    ----------
    states : (n, 4) array
        Target states (position, velocity) now.
    eligible : (n,) bool array
        Targets that may count (known, not held by a teammate).
    robot : (2,) array
        The robot's position.
    steps, radius, dt, v_max
        Lookahead [steps], disc radius [units], step length [s], robot speed bound
        [units/s].
    limit : int, optional
        At most this many eligible targets take part: the ``limit`` nearest to the
        robot (ties: the lower index); ``None``: all.  The work grows with the cube
        of the number taking part; with ``limit`` it is bounded whatever the robot knows.

    Returns
    -------
    members : (n,) bool array
        The group (all False when no target is eligible).
    value : float
        Its value (0 when none).
    """
    n = states.shape[0]
    members = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(eligible)
    if idx.size == 0:
        return members, 0.0
    if limit is not None and idx.size > limit:
        d = np.linalg.norm(states[idx, 0:2] - robot, axis=1)
        idx = idx[np.sort(np.argsort(d, kind="stable")[:limit])]
    kk, k = _group_steps(steps, dt)
    sub = states[idx]
    pos, vel = sub[:, 0:2], sub[:, 2:4]
    ii, jj = _pairs(idx.size)
    c0 = 0.5 * (pos[ii] + pos[jj])
    vc = 0.5 * (vel[ii] + vel[jj])
    r2 = radius * radius

    def start(c0: np.ndarray, vc: np.ndarray) -> np.ndarray:
        # k_0 per disc: the first step counted.
        closing = np.maximum(v_max - np.linalg.norm(vc, axis=1), 0.25 * v_max)
        far = np.maximum(np.linalg.norm(c0 - robot, axis=1) - radius, 0.0)
        return np.ceil(far / (closing * dt) - 1e-9)                     # (c,)

    def evaluate(c0: np.ndarray, vc: np.ndarray, k0: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        # |dp + dv k|^2 as a quadratic in k, per (disc, target): inside (c, m, K) and the
        # steps counted (c, K).  In place, in the order a0 + k (a1 + k a2).
        dp = pos[None, :, :] - c0[:, None, :]                           # (c, m, 2)
        dv = vel[None, :, :] - vc[:, None, :]
        a0 = np.einsum("cmd,cmd->cm", dp, dp)
        a1 = 2.0 * np.einsum("cmd,cmd->cm", dp, dv)
        q = np.einsum("cmd,cmd->cm", dv, dv)[:, :, None] * k
        q += a1[:, :, None]
        q *= k
        q += a0[:, :, None]
        inside = q <= r2
        counted = kk >= k0[:, None]                                     # (c, K)
        inside &= counted[:, None, :]
        return inside, counted

    def held(inside: np.ndarray, counted: np.ndarray) -> np.ndarray:
        # Members of one disc: inside for at least half of its counted steps.
        return inside.sum(axis=1) * 2 >= max(int(counted.sum()), 1)

    k0 = start(c0, vc)
    live = np.flatnonzero(k0 <= steps)   # the others count no step: value 0
    best, v_best = 0, 0.0
    chunk = max(1, CHUNK_ENTRIES // (idx.size * kk.size))
    for lo in range(0, live.size, chunk):
        rows = live[lo:lo + chunk]
        value = evaluate(c0[rows], vc[rows], k0[rows])[0].sum(axis=(1, 2))
        j = int(np.argmax(value))
        if value[j] > v_best:
            best, v_best = int(rows[j]), float(value[j])
    if v_best == 0.0:  # no disc holds anything: the first pair, (0, 0)
        members[idx[0]] = True
        return members, 0.0
    inside, counted = evaluate(c0[best:best + 1], vc[best:best + 1], k0[best:best + 1])
    m_best = held(inside[0], counted[0])
    if m_best.any():
        c2 = pos[m_best].mean(axis=0, keepdims=True)
        v2_ = vel[m_best].mean(axis=0, keepdims=True)
        in2, cnt2 = evaluate(c2, v2_, start(c2, v2_))
        v2 = float(in2[0].sum())
        if v2 > v_best:
            v_best, m_best = v2, held(in2[0], cnt2[0])
    if not m_best.any():  # reached too late to hold anything for half the time
        m_best = np.zeros(idx.size, dtype=bool)
        m_best[[ii[best], jj[best]]] = True
    members[idx[m_best]] = True
    return members, v_best


@functools.lru_cache(maxsize=256)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n)``, read-only and cached (the group choice asks for it often)."""
    ii, jj = np.triu_indices(n)
    ii.flags.writeable = jj.flags.writeable = False
    return ii, jj


@functools.lru_cache(maxsize=64)
def _group_steps(steps: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(k, k dt)`` for ``k = 0..steps``, read-only and cached."""
    kk = np.arange(steps + 1)
    k = kk * dt
    kk.flags.writeable = k.flags.writeable = False
    return kk, k
