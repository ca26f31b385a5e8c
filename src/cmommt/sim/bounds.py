"""Enforcing the robots' physical limits on a commanded acceleration.

The simulator never applies a command as given.  It applies the closest command (in a
simple, documented sense) that respects, in this order,

1. the per-component acceleration bound ``|u_x|, |u_y| <= a_max`` (clipping);
2. the speed limit in Euclidean norm ``|v + u dt| <= v_max``;
3. the work area: robots never leave the disc ``|p| <= R_work``.

For 3, stopping in time must always remain possible, so the simulator keeps every robot
in the invariant set ``|p| + |v|^2 / (2 a_max) + a_max dt^2 / 8 <= R_work``: from there,
braking along ``-v`` at ``a_max`` (a vector of norm ``a_max`` satisfies the component
bound) stops the robot inside the disc.  The set of admissible commands is convex and
contains the braking command, so when the (clipped, speed-limited) request leaves it, we
apply the point ``(1 - lam) u_brake + lam u_req`` with the largest admissible ``lam``
(found by vectorised bisection).  The cost: a robot at full speed (200) keeps about 212
units from the boundary; far from the boundary nothing changes.

The applied accelerations are returned, so stored states obey eq. (2) exactly.
"""

from __future__ import annotations

import numpy as np

_BISECTION_STEPS = 40


def _speed_limited(v: np.ndarray, u: np.ndarray, dt: float, v_max: float,
                   a_max: float) -> np.ndarray:
    """Scale the part of ``u`` that pushes the speed beyond ``v_max`` (keeps the box)."""
    v_new = v + u * dt
    speed = np.linalg.norm(v_new, axis=1)
    over = speed > v_max
    if not over.any():
        return u
    u = u.copy()
    # Project the new velocity radially onto the speed disc, then shrink towards zero
    # until the component bound holds again (0 is admissible since |v| <= v_max).
    proj = v_new[over] * (v_max / speed[over])[:, None]
    u_over = (proj - v[over]) / dt
    peak = np.max(np.abs(u_over), axis=1)
    scale = np.minimum(1.0, a_max / np.maximum(peak, 1e-300))
    u[over] = u_over * scale[:, None]
    return u


def work_area_margin(p: np.ndarray, v: np.ndarray, a_max: float, dt: float,
                     radius: float | np.ndarray) -> np.ndarray:
    """``R - (|p| + |v|^2/(2a) + a dt^2/8)`` per row: >= 0 inside the invariant set.

    A robot state with a non-negative margin can always stop inside the work area; the
    simulator changes a command only where the next state's margin would be negative.
    """
    return radius - (np.linalg.norm(p, axis=1) + np.einsum("ij,ij->i", v, v) / (2.0 * a_max)
                     + a_max * dt * dt / 8.0)


def admissible_accelerations(states: np.ndarray, u_cmd: np.ndarray, dt: float, v_max: float,
                             a_max: float, radius: float | np.ndarray) -> np.ndarray:
    """The accelerations the simulator applies for commands ``u_cmd`` at ``states``.

    Parameters
    ----------
    states : (n, 4) array
        Robot states ``(x, y, vx, vy)``; assumed to satisfy the limits already.
    u_cmd : (n, 2) array
        Requested accelerations; NaN or infinite entries count as 0 (a broken command
        must not crash a run or send a robot away).
    radius : float or (n,) array
        The work area's radius R_work [units], or one per row (a batch of scenarios).
    """
    u = np.where(np.isfinite(u_cmd), u_cmd, 0.0)
    u = np.clip(u, -a_max, a_max)
    p, v = states[:, 0:2], states[:, 2:4]
    rad = np.broadcast_to(np.asarray(radius, dtype=float), (states.shape[0],))
    u = _speed_limited(v, u, dt, v_max, a_max)

    def margin_of(uu: np.ndarray, rows: np.ndarray) -> np.ndarray:
        pn = p[rows] + v[rows] * dt + 0.5 * dt * dt * uu
        vn = v[rows] + uu * dt
        return work_area_margin(pn, vn, a_max, dt, rad[rows])

    rows = np.arange(states.shape[0])
    bad = margin_of(u, rows) < 0.0
    if not bad.any():
        return u
    rows = np.flatnonzero(bad)
    speed = np.linalg.norm(v[rows], axis=1)
    brake_mag = np.minimum(a_max, speed / dt)
    direction = np.where(speed[:, None] > 0, v[rows] / np.maximum(speed, 1e-300)[:, None], 0.0)
    u_brake = -brake_mag[:, None] * direction
    u_req = u[rows]
    lo = np.zeros(rows.size)   # admissible
    hi = np.ones(rows.size)    # not admissible
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        ok = margin_of((1.0 - mid)[:, None] * u_brake + mid[:, None] * u_req, rows) >= 0.0
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    u = u.copy()
    u[rows] = (1.0 - lo)[:, None] * u_brake + lo[:, None] * u_req
    return u
