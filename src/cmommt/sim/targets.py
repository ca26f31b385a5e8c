"""The random target model of the seed's section 4.2.

Each target draws a heading uniformly in [0, 2 pi) and a speed uniformly in
[0, target_max_speed] once, at the start.  At every step, with probability
``turn_probability``, its heading turns by an angle uniform in
[-max_turn_angle, +max_turn_angle].  A target whose straight move would leave the
circular work area is reflected at the boundary (angle of incidence = angle of
reflection about the boundary normal at the hit point) and moves on along the
reflected direction for the rest of the step, keeping its speed.
"""

from __future__ import annotations

import numpy as np


def initial_targets(rng: np.random.Generator, n: int, start_square: float,
                    max_speed: float) -> np.ndarray:
    """``(n, 4)`` target states: uniform in the centred start square, random heading and speed."""
    half = 0.5 * start_square
    pos = rng.uniform(-half, half, size=(n, 2))
    heading = rng.uniform(0.0, 2.0 * np.pi, size=n)
    speed = rng.uniform(0.0, max_speed, size=n)
    vel = speed[:, None] * np.column_stack((np.cos(heading), np.sin(heading)))
    return np.hstack((pos, vel))


def turn_draws(rng: np.random.Generator, n: int, steps: int = 1) -> np.ndarray:
    """``(steps, 2, n)`` uniforms in [0, 1): what :func:`turn` draws for ``steps`` steps.

    Row 0 of a step decides which targets turn, row 1 their angles.  The stream is read
    in order, so one call for ``steps`` steps draws what ``steps`` calls for one step do
    (a batched run pre-draws a chunk of steps per scenario this way).
    """
    return rng.random((steps, 2, n))


def turn_with(states: np.ndarray, draws: np.ndarray, probability: float | np.ndarray,
              max_angle_rad: float | np.ndarray) -> np.ndarray:
    """The heading changes of one step from its ``(2, n)`` uniforms (:func:`turn_draws`).

    A target turns where ``draws[0] < probability``, by ``max_angle_rad * (2 draws[1] - 1)``
    in effect (written as :meth:`numpy.random.Generator.uniform` computes it, so
    :func:`turn` keeps the draws of ``rng.random(n)`` then ``rng.uniform(-a, a, n)``).
    ``probability`` and ``max_angle_rad`` may be ``(n,)`` arrays (one value per target).
    """
    turns = draws[0] < probability
    lo = -max_angle_rad
    angles = (lo + (max_angle_rad - lo) * draws[1]) * turns
    c, s = np.cos(angles), np.sin(angles)
    vx, vy = states[:, 2], states[:, 3]
    out = states.copy()
    out[:, 2] = c * vx - s * vy
    out[:, 3] = s * vx + c * vy
    return out


def turn(rng: np.random.Generator, states: np.ndarray, probability: float,
         max_angle_rad: float) -> np.ndarray:
    """Apply the random heading changes of one step; returns the new ``(n, 4)`` states.

    Both random draws are made for every target every step (even those that do not turn),
    so the stream stays aligned and a run is reproducible regardless of outcomes.
    """
    return turn_with(states, turn_draws(rng, states.shape[0])[0], probability, max_angle_rad)


def move_reflecting(states: np.ndarray, dt: float, radius: float | np.ndarray,
                    max_bounces: int = 4) -> np.ndarray:
    """Move targets straight for ``dt`` with specular reflection at the circle ``|p| = radius``.

    Vectorised over targets; only those that hit the boundary take the (rare) slow path.
    Speed is preserved exactly: a reflection only rotates the velocity vector.
    ``radius`` may be an ``(n,)`` array, one work area per target (a batch of scenarios).
    """
    p = states[:, 0:2].copy()
    v = states[:, 2:4].copy()
    rad = np.broadcast_to(np.asarray(radius, dtype=float), (p.shape[0],))
    rad2 = rad * rad
    remaining = np.full(p.shape[0], float(dt))
    for _ in range(max_bounces + 1):
        cand = p + v * remaining[:, None]
        out_mask = np.einsum("ij,ij->i", cand, cand) > rad2
        if not out_mask.any():
            p = cand
            break
        inside = ~out_mask
        p[inside] = cand[inside]
        remaining[inside] = 0.0
        idx = np.flatnonzero(out_mask)
        pi, vi, ri = p[idx], v[idx], remaining[idx]
        # Solve |pi + t vi| = radius for the first t > 0 (pi is inside, so one root is positive).
        a = np.einsum("ij,ij->i", vi, vi)
        b = 2.0 * np.einsum("ij,ij->i", pi, vi)
        c = np.einsum("ij,ij->i", pi, pi) - rad2[idx]
        disc = np.maximum(b * b - 4.0 * a * c, 0.0)
        t_hit = np.clip((-b + np.sqrt(disc)) / (2.0 * a), 0.0, ri)
        hit = pi + vi * t_hit[:, None]
        normal = hit / np.linalg.norm(hit, axis=1, keepdims=True)
        vn = np.einsum("ij,ij->i", vi, normal)
        v[idx] = vi - 2.0 * vn[:, None] * normal
        # Numerically the hit point may sit a hair outside: pull it onto the circle.
        ri_rad = rad[idx]
        p[idx] = normal * np.minimum(ri_rad, ri_rad * (1.0 - 1e-12))[:, None]
        remaining[idx] = ri - t_hit
    else:  # pragma: no cover - needs a target faster than the area per step
        p = p * np.minimum(1.0, rad / np.maximum(np.linalg.norm(p, axis=1), 1e-300))[:, None]
    return np.hstack((p, v))
