"""The motion lattice and one robot's best lattice path: one definition for all users.

Used by the clairvoyant team (:mod:`cmommt.analysis.clairvoyant`), the receding-horizon
oracle (``benchmarks/foresight_dp.py``) and the ``lattice`` controller
(:mod:`cmommt.controllers.lattice`).  It sits below both :mod:`cmommt.planning` /
:mod:`cmommt.analysis` and :mod:`cmommt.controllers` (beside :mod:`cmommt.mld`), and
needs only the simulator's work-area invariant and target motion.

The lattice
-----------
With piecewise-constant accelerations whose components are ``-a, 0`` or ``a``, a robot
with a lattice velocity has velocities ``a dt m`` and positions ``p0 + h k`` with integer
vectors ``m, k`` and ``h = a dt^2 / 2``: eq. (2) gives ``k' = k + m + m'``.  Velocities
are those with ``|a dt m| <= v_max`` (13 of them for the seed's 100 and 200), and a state
is kept only where the simulator's work-area margin is non-negative (with a small
tolerance), so the simulator applies such a command unchanged
(:func:`cmommt.sim.bounds.admissible_accelerations`).

One robot: dynamic programming
------------------------------
For a robot alone and a weight ``w[t, j]`` per target and step, the best lattice path
maximises ``sum_t sum_j w[t, j] [|p_t - x_tj| <= R1]`` over t = 1..T.  Backward induction
over the states (cell, velocity) is exact on the lattice; at step t only the cells within
``t`` moves of the start exist.  Value and choice are packed into one integer
(``value * 16 + choice``) so that one ``numpy.maximum`` per transition finds both; the
induction over cells is whole-array, the loops are over the (at most 16) velocities.

Straight-line prediction
------------------------
:func:`straight` moves targets on from a state without turns, reflected at the rim as the
simulator reflects them (:func:`cmommt.sim.targets.move_reflecting`): what a robot can
predict of a target from one sighting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmommt.errors import UsageError
from cmommt.sim import targets as target_model
from cmommt.sim.bounds import work_area_margin  # noqa: F401  (the rule it inlines)

__all__ = ["MAX_CHOICE_BYTES", "MAX_STATES", "Lattice", "RobotPlan", "coverage",
           "plan_robot", "straight"]

#: Largest number of lattice states (cells x velocities) of one robot's last step.
MAX_STATES = 60_000_000
#: Largest memory [bytes] of one robot's stored choices (one byte per state and step).
MAX_CHOICE_BYTES = 6 * 2 ** 30
_NEG = np.int32(-(2 ** 26))
_CHOICE_BITS = 4


@dataclass(frozen=True)
class Lattice:
    """The motion lattice of one robot: step ``h``, velocities, moves between them."""

    h: float
    """Position step ``a dt^2 / 2`` [units]."""
    velocities: np.ndarray
    """``(M, 2)`` integer velocity indices ``m`` (velocity ``a dt m``)."""
    successors: tuple[tuple[int, ...], ...]
    """Per velocity index, the indices reachable in one step (``|m' - m|_inf <= 1``)."""
    reach: int
    """Largest displacement of one step per axis, in cells (``2 max |m_x|``)."""

    @classmethod
    def of(cls, dt: float, v_max: float, a_max: float) -> Lattice:
        unit = a_max * dt
        top = int(math.floor(v_max / unit + 1e-9))
        if top < 1:
            raise UsageError(f"robot_max_speed: the clairvoyant lattice needs "
                             f"robot_max_speed >= robot_max_accel * dt = {unit:g}, "
                             f"got {v_max:g}")
        vel = [(i, j) for i in range(-top, top + 1) for j in range(-top, top + 1)
               if math.hypot(i * unit, j * unit) <= v_max * (1.0 + 1e-12)]
        if len(vel) > 2 ** _CHOICE_BITS:
            raise UsageError(f"robot_max_speed: the clairvoyant lattice allows at most "
                             f"{2 ** _CHOICE_BITS} velocities, i.e. robot_max_speed < "
                             f"{2.0 * unit:g} with robot_max_accel * dt = {unit:g}; "
                             f"got {v_max:g}")
        arr = np.array(vel, dtype=np.int64)
        succ = tuple(tuple(int(b) for b in np.flatnonzero(np.abs(arr - arr[a]).max(axis=1) <= 1))
                     for a in range(len(vel)))
        return cls(h=0.5 * a_max * dt * dt, velocities=arr, successors=succ, reach=2 * top)


@dataclass(frozen=True, eq=False)
class RobotPlan:
    """One robot's lattice path."""

    cells: np.ndarray      # (T+1, 2) integer cell offsets k from the start
    velocity: np.ndarray   # (T+1, 2) integer velocity indices m
    positions: np.ndarray  # (T+1, 2) [units]
    accelerations: np.ndarray  # (T, 2) [units/s^2]
    value: int             # the weighted count the plan earns (t = 1..T)



def coverage(cell_xy: np.ndarray, targets_xy: np.ndarray, radius: float) -> np.ndarray:
    """``(T+1, n_T)`` bool: target within ``radius`` of the path, as the simulator tests it."""
    d = targets_xy - cell_xy[:, None, :]
    return np.sqrt(np.einsum("tjk,tjk->tj", d, d)) <= radius


def plan_robot(targets_xy: np.ndarray, weights: np.ndarray, start: np.ndarray, *,
               observation_range: float, work_radius: float, dt: float, v_max: float,
               a_max: float, start_velocity: tuple[int, int] = (0, 0)) -> RobotPlan:
    """The best lattice path of one robot from ``start`` (module docstring).

    Parameters
    ----------
    targets_xy : (T+1, n_T, 2) array
        Target positions at steps 0..T.
    weights : (T+1, n_T) integer array
        Reward of observing target j at step t (row 0 is ignored).
    start : (2,) array
        The robot's position at step 0 (inside the work area).
    start_velocity : (int, int)
        Its velocity at step 0 as a lattice index ``m`` (velocity ``a dt m``; default at
        rest); the state must satisfy the work-area margin.
    """
    lat = Lattice.of(dt, v_max, a_max)
    steps = targets_xy.shape[0] - 1
    weights = np.asarray(weights, dtype=np.int64)
    if weights.min(initial=0) < 0 or weights[1:].sum() >= 2 ** 22:
        raise UsageError("weights: must be integers >= 0 summing to less than 2**22")
    h, reach, n_vel = lat.h, lat.reach, lat.velocities.shape[0]
    hit = np.flatnonzero((lat.velocities == np.asarray(start_velocity)).all(axis=1))
    if hit.size == 0:
        raise UsageError(f"start_velocity: must be one of the lattice's velocity indices "
                         f"{[tuple(v) for v in lat.velocities.tolist()]}, got "
                         f"{start_velocity!r}")
    m0 = int(hit[0])
    start = np.asarray(start, dtype=float)
    # Cells beyond every target's reach and outside the work area are never useful.
    extent = min(work_radius, float(np.abs(targets_xy).max(initial=0.0)) * math.sqrt(2.0)
                 + observation_range)
    l_max = min(int(math.ceil((extent + float(np.abs(start).max())) / h)) + 1,
                steps * reach)
    side_max = 2 * l_max + 1
    if n_vel * side_max * side_max > MAX_STATES:
        raise UsageError(f"work_radius: the clairvoyant lattice would need "
                         f"{n_vel * side_max ** 2:.3g} states per step (at most "
                         f"{MAX_STATES:.3g}); use a smaller area or a larger "
                         f"robot_max_accel")

    def half(t: int) -> int:
        """Half-width in cells of the box of the cells reachable at step t."""
        return min(t * reach, l_max)

    need = sum(n_vel * (2 * half(t) + 1) ** 2 for t in range(steps))
    if need > MAX_CHOICE_BYTES:
        raise UsageError(f"steps: a clairvoyant plan of {steps} steps in this area needs "
                         f"{need / 2 ** 30:.3g} GiB (at most {MAX_CHOICE_BYTES / 2 ** 30:g}); "
                         f"use fewer steps or a smaller area")
    axis = np.arange(-l_max, l_max + 1)
    px = start[0] + h * axis
    py = start[1] + h * axis
    cells_xy = np.stack(np.meshgrid(px, py, indexing="ij"), axis=-1).reshape(-1, 2)
    tol = 1e-9 * work_radius   # the simulator's own rounding must not flip a state
    # work_area_margin per velocity, with the cells' norms computed once (the same
    # operations in the same order, so the same bits)
    norm = np.linalg.norm(cells_xy, axis=1)
    valid = []
    for vel in lat.velocities.astype(float):
        v = (a_max * dt * vel)[None, :]
        speed2 = np.einsum("ij,ij->i", v, v) / (2.0 * a_max)
        margin = work_radius - (norm + speed2 + a_max * dt * dt / 8.0)
        valid.append(margin.reshape(side_max, side_max) >= tol)

    def reward(t: int) -> np.ndarray:
        lt = half(t)
        r = np.zeros((2 * lt + 1, 2 * lt + 1), dtype=np.int32)
        span = observation_range / h
        for j in np.flatnonzero(weights[t]):
            rel = (targets_xy[t, j] - start) / h
            lo = np.maximum(np.ceil(rel - span).astype(int) - 1, -lt)
            hi = np.minimum(np.floor(rel + span).astype(int) + 1, lt)
            if lo[0] > hi[0] or lo[1] > hi[1]:
                continue
            cx = start[0] + h * np.arange(lo[0], hi[0] + 1)
            cy = start[1] + h * np.arange(lo[1], hi[1] + 1)
            dx = targets_xy[t, j, 0] - cx
            dy = targets_xy[t, j, 1] - cy
            inside = np.sqrt(dx[:, None] ** 2 + dy[None, :] ** 2) <= observation_range
            r[lo[0] + lt:hi[0] + lt + 1, lo[1] + lt:hi[1] + lt + 1] += \
                int(weights[t, j]) * inside
        return r

    choices: list[np.ndarray] = [np.empty(0, dtype=np.uint8)] * steps
    value_next = np.zeros((n_vel, 2 * half(steps) + 1, 2 * half(steps) + 1), dtype=np.int32)
    for t in range(steps - 1, -1, -1):
        l1, l0 = half(t + 1), half(t)
        off = l1 - l0 + reach
        r = reward(t + 1)
        keyed = np.full((n_vel, 2 * l1 + 1 + 2 * reach, 2 * l1 + 1 + 2 * reach), _NEG,
                        dtype=np.int32)
        for m in range(n_vel):
            ok = valid[m][l_max - l1:l_max + l1 + 1, l_max - l1:l_max + l1 + 1]
            keyed[m, reach:-reach, reach:-reach] = np.where(
                ok, ((value_next[m] + r) << _CHOICE_BITS) | m, _NEG)
        best = np.empty((n_vel, 2 * l0 + 1, 2 * l0 + 1), dtype=np.int32)
        n0 = 2 * l0 + 1
        for m in range(n_vel):
            acc = best[m]
            acc.fill(_NEG)
            for m2 in lat.successors[m]:
                dx, dy = lat.velocities[m] + lat.velocities[m2]
                np.maximum(acc, keyed[m2, off + dx:off + dx + n0, off + dy:off + dy + n0],
                           out=acc)
        choices[t] = (best & ((1 << _CHOICE_BITS) - 1)).astype(np.uint8)
        value_next = np.where(best > _NEG // 2, best >> _CHOICE_BITS, _NEG)
    cells = np.zeros((steps + 1, 2), dtype=np.int64)
    mvel = np.zeros((steps + 1, 2), dtype=np.int64)
    mvel[0] = lat.velocities[m0]   # so that accelerations[0] starts from it
    m = m0
    for t in range(steps):
        lt = half(t)
        m2 = int(choices[t][m, cells[t, 0] + lt, cells[t, 1] + lt])
        cells[t + 1] = cells[t] + lat.velocities[m] + lat.velocities[m2]
        mvel[t + 1] = lat.velocities[m2]
        m = m2
    positions = start + h * cells
    accelerations = (mvel[1:] - mvel[:-1]) * a_max
    value = int(value_next[m0, half(0), half(0)])
    if value < 0:   # every path leaves the work-area invariant (a start at its edge)
        raise UsageError("start: no lattice path from this state keeps the work-area "
                         "margin >= 0 for every step")
    earned = int((coverage(positions, targets_xy, observation_range)[1:]
                  * weights[1:]).sum())
    if earned != value:   # the path must earn what the induction promised
        raise AssertionError(f"clairvoyant DP: path earns {earned}, value says {value}")
    return RobotPlan(cells=cells, velocity=mvel, positions=positions,
                     accelerations=accelerations, value=value)



def straight(now: np.ndarray, steps: int, dt: float, radius: float) -> np.ndarray:
    """``(steps+1, n, 2)`` positions of targets moving straight on from ``now``.

    Parameters
    ----------
    now : (n, 4) array
        Target states ``(x, y, vx, vy)`` at step 0.
    steps : int
        Steps ahead (>= 0).
    dt : float
        [s] The step.
    radius : float
        [units] The work area's radius, where targets reflect.
    """
    out = np.empty((steps + 1, now.shape[0], 2))
    state = np.asarray(now, dtype=float).copy()
    out[0] = state[:, :2]
    for s in range(steps):
        state = target_model.move_reflecting(state, dt, radius)
        out[s + 1] = state[:, :2]
    return out
