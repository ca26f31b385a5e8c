"""Dynamics against closed form; limits enforced under random commands."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cmommt.sim import dynamics
from cmommt.sim.bounds import admissible_accelerations


def test_double_integrator_matches_closed_form():
    # Constant acceleration a from (p0, v0): p(t) = p0 + v0 t + a t^2 / 2, v(t) = v0 + a t.
    rng = np.random.default_rng(3)
    p0, v0, a = rng.normal(size=(5, 2)) * 100, rng.normal(size=(5, 2)) * 10, rng.normal(size=(5, 2))
    dt, n = 0.7, 13
    s = np.hstack((p0, v0))
    for _ in range(n):
        s = dynamics.step(s, a, dt)
    t = dt * n
    np.testing.assert_allclose(s[:, :2], p0 + v0 * t + 0.5 * a * t * t, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s[:, 2:], v0 + a * t, rtol=1e-12, atol=1e-12)


def test_step_equals_matrix_form():
    A, B = dynamics.double_integrator(0.5)
    rng = np.random.default_rng(0)
    s, u = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    np.testing.assert_allclose(dynamics.step(s, u, 0.5), s @ A.T + u @ B.T)


def test_target_prediction_damps_velocity():
    M = dynamics.target_prediction(1.0, 0.9)
    x = M @ np.array([0.0, 0.0, 10.0, 0.0])
    np.testing.assert_allclose(x, [10.0, 0.0, 9.0, 0.0])


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), radius=st.sampled_from([800.0, 1500.0, 20000.0]),
       scale=st.sampled_from([1.0, 100.0, 1e6]))
def test_limits_hold_under_random_commands(seed, radius, scale):
    rng = np.random.default_rng(seed)
    dt, vmax, amax = 1.0, 200.0, 100.0
    s = np.zeros((6, 4))
    s[:, :2] = rng.uniform(-350, 350, size=(6, 2))
    for _ in range(150):
        u_cmd = rng.normal(size=(6, 2)) * scale
        u = admissible_accelerations(s, u_cmd, dt, vmax, amax, radius)
        assert np.all(np.abs(u) <= amax + 1e-9)
        s = dynamics.step(s, u, dt)
        assert np.all(np.linalg.norm(s[:, 2:], axis=1) <= vmax + 1e-9)
        assert np.all(np.linalg.norm(s[:, :2], axis=1) <= radius + 1e-9)


def test_commands_inside_limits_pass_unchanged():
    s = np.array([[0.0, 0.0, 50.0, 0.0]])
    u = np.array([[20.0, -30.0]])
    np.testing.assert_array_equal(admissible_accelerations(s, u, 1.0, 200.0, 100.0, 20000.0), u)


def test_speed_limit_allows_turning_at_full_speed():
    # At full speed a perpendicular command must still turn the robot, not freeze it.
    s = np.array([[0.0, 0.0, 200.0, 0.0]])
    u = admissible_accelerations(s, np.array([[0.0, 100.0]]), 1.0, 200.0, 100.0, 20000.0)
    v = s[0, 2:] + u[0]
    assert v[1] > 50.0 and np.linalg.norm(v) == pytest.approx(200.0)


def test_non_finite_commands_are_treated_as_zero():
    s = np.array([[0.0, 0.0, 10.0, 0.0]])
    u = admissible_accelerations(s, np.array([[np.nan, np.inf]]), 1.0, 200.0, 100.0, 20000.0)
    np.testing.assert_array_equal(u, [[0.0, 0.0]])
