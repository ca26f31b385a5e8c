"""Pure double-integrator dynamics, eq. (2) of the seed paper.

The simulator and the MPC prediction model share these definitions, so the plans an
MPC controller computes and the motion the simulator produces follow the same law.
"""

from __future__ import annotations

import numpy as np


def double_integrator(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Matrices ``(A, B)`` of eq. (2) for one point mass, state ``(x, y, vx, vy)``.

    Exact discretisation of ``x'' = u`` under piecewise-constant input over ``dt`` seconds.
    """
    A = np.array(
        [[1.0, 0.0, dt, 0.0], [0.0, 1.0, 0.0, dt], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )
    B = np.array([[0.5 * dt * dt, 0.0], [0.0, 0.5 * dt * dt], [dt, 0.0], [0.0, dt]])
    return A, B


def target_prediction(dt: float, rho: float) -> np.ndarray:
    """Matrix of eq. (3): constant-velocity prediction with velocity damped by ``rho`` per step."""
    return np.array(
        [[1.0, 0.0, dt, 0.0], [0.0, 1.0, 0.0, dt], [0.0, 0.0, rho, 0.0], [0.0, 0.0, 0.0, rho]]
    )


def damped_steps(rho: float, k: int) -> float:
    """``sum_{i<k} rho^i``: eq. (3) applied ``k`` times moves a target by ``v dt`` times
    this (its predicted position is ``p + v dt damped_steps(rho, k)``, :func:`target_prediction`
    in closed form)."""
    return sum(rho**i for i in range(k))


def step(states: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
    """Advance ``(n, 4)`` robot states by one step under ``(n, 2)`` accelerations (eq. (2))."""
    out = np.empty_like(states)
    v = states[:, 2:4]
    out[:, 0:2] = states[:, 0:2] + v * dt + 0.5 * dt * dt * accel
    out[:, 2:4] = v + dt * accel
    return out
