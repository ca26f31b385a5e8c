"""CFTOC transcription checked on the PWA example of Bemporad and Morari (1999).

    x(k+1) = 0.8 R(a) x(k) + [0, 1]^T u(k),  a = +pi/3 if x1 >= 0 else -pi/3,
    |u| <= 1, |x_i| <= 10.

The MLD form uses delta = [x1 >= 0] and z = delta * (A1 - A2) x with big-M.  The reference
optimum enumerates every mode sequence and solves one LP per sequence, written directly
from the PWA equations (no MLD, no big-M), with :func:`scipy.optimize.linprog`.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog

from cmommt.mld import MLDSystem, build_cftoc
from cmommt.mld.examples import bemporad_morari_pwa, pwa_matrices
from _mld_helpers import solve_scipy_milp

EPS = 1e-6
XMAX = 10.0

A1, A2, B = pwa_matrices()
P = np.array([[1.0, 1.0], [0.0, 2.0]])  # not diagonal: exercises the general epigraph
Q1 = np.array([[0.5]])
Q2 = np.array([[0.3]])  # on a binary: becomes a plain linear cost
Q4 = np.eye(2)


def pwa_mld() -> MLDSystem:
    return bemporad_morari_pwa(XMAX, EPS)


def enumerate_pwa(x0: np.ndarray, N: int) -> float:
    """min over mode sequences of the LP for that sequence; inf if none is feasible."""
    best = np.inf
    # variables: x(1..N) [2N], u(0..N-1) [N], tP [2], tu [N], tx [2(N-1)]
    nx, nu, ntp, ntu, ntx = 2 * N, N, 2, N, 2 * (N - 1)
    nv = nx + nu + ntp + ntu + ntx
    ox, ou, otp, otu, otx = 0, nx, nx + nu, nx + nu + ntp, nx + nu + ntp + ntu
    for seq in itertools.product((0, 1), repeat=N):
        if (seq[0] == 1 and x0[0] < 0) or (seq[0] == 0 and x0[0] > -EPS):
            continue  # the mode at k = 0 is fixed by the measured state
        A_eq, b_eq, A_ub, b_ub = [], [], [], []
        for k in range(N):
            Ak = A1 if seq[k] else A2
            for i in range(2):  # x(k+1)_i - Ak x(k) - B u(k) = 0
                row = np.zeros(nv)
                row[ox + 2 * k + i] = 1.0
                row[ou + k] = -B[i]
                rhs = 0.0
                if k == 0:
                    rhs = Ak[i] @ x0
                else:
                    row[ox + 2 * (k - 1): ox + 2 * k] -= Ak[i]
                A_eq.append(row)
                b_eq.append(rhs)
            if k >= 1:  # mode condition on x1(k)
                row = np.zeros(nv)
                if seq[k]:
                    row[ox + 2 * (k - 1)] = -1.0
                    b_ub.append(0.0)
                else:
                    row[ox + 2 * (k - 1)] = 1.0
                    b_ub.append(-EPS)
                A_ub.append(row)

        def abs_rows(t_col: int, coeffs: np.ndarray, cols: np.ndarray,
                     A_ub: list = A_ub, b_ub: list = b_ub) -> None:
            for sgn in (1.0, -1.0):  # sgn * coeffs @ v - t <= 0
                row = np.zeros(nv)
                row[cols] = sgn * coeffs
                row[t_col] = -1.0
                A_ub.append(row)
                b_ub.append(0.0)

        xN = np.arange(ox + 2 * (N - 1), ox + 2 * N)
        for i in range(2):
            abs_rows(otp + i, P[i], xN)
        for k in range(N):
            abs_rows(otu + k, np.ones(1), np.array([ou + k]))
        for k in range(1, N):
            for i in range(2):
                abs_rows(otx + 2 * (k - 1) + i, Q4[i], np.arange(ox + 2 * (k - 1), ox + 2 * k))
        c = np.zeros(nv)
        c[otp:] = 1.0
        c[otu:otu + ntu] = Q1[0, 0]
        const = np.abs(Q4 @ x0).sum() + Q2[0, 0] * sum(seq)
        bounds = [(-XMAX, XMAX)] * nx + [(-1.0, 1.0)] * nu + [(0, None)] * (ntp + ntu + ntx)
        res = linprog(c, A_ub=np.array(A_ub), b_ub=np.array(b_ub), A_eq=np.array(A_eq),
                      b_eq=np.array(b_eq), bounds=bounds, method="highs")
        if res.status == 0:
            best = min(best, res.fun + const)
    return best


@pytest.mark.parametrize("N", [1, 2, 3, 4])
def test_cftoc_matches_enumeration(N):
    rng = np.random.default_rng(100 + N)
    problem = build_cftoc(pwa_mld(), N, P=P, Q1=Q1, Q2=Q2, Q4=Q4)
    feasible = 0
    for _ in range(4):
        x0 = rng.uniform(-8.0, 8.0, size=2)
        ref = enumerate_pwa(x0, N)
        opt, sol = solve_scipy_milp(problem.with_initial_state(x0))
        if np.isinf(ref):
            assert np.isinf(opt)
            continue
        assert opt == pytest.approx(ref, rel=1e-6, abs=1e-6)
        feasible += 1
        traj = problem.decode(sol)
        assert traj.objective == pytest.approx(opt, abs=1e-9)
        np.testing.assert_allclose(traj.x[0], x0)
        # The decoded trajectory follows the PWA law and the MLD one.
        for k in range(N):
            Ak = A1 if traj.x[k, 0] >= 0 else A2
            np.testing.assert_allclose(traj.x[k + 1], Ak @ traj.x[k] + B * traj.u[k, 0], atol=1e-6)
            assert traj.delta[k, 0] == float(traj.x[k, 0] >= 0)
            assert problem.system.satisfies(traj.x[k], traj.u[k], traj.delta[k], traj.z[k], 1e-6)
    assert feasible >= 3  # the comparison must not pass vacuously


def test_layout_and_linear_cost_shortcut():
    N = 3
    problem = build_cftoc(pwa_mld(), N, P=P, Q1=Q1, Q2=Q2, Q4=Q4)
    m = problem.milp
    assert problem.x_idx.shape == (N + 1, 2) and problem.u_idx.shape == (N, 1)
    assert problem.delta_idx.shape == (N, 1) and problem.z_idx.shape == (N, 2)
    np.testing.assert_array_equal(problem.initial_state_columns, problem.x_idx[0])
    all_idx = np.concatenate([problem.x_idx.ravel(), problem.u_idx.ravel(),
                              problem.delta_idx.ravel(), problem.z_idx.ravel(),
                              problem.epigraph_idx])
    assert np.array_equal(np.sort(all_idx), np.arange(m.num_cols))
    # Epigraph variables for P (2), Q1 (N), Q4 (2N); none for Q2 on the binaries.
    assert problem.epigraph_idx.size == 2 + N + 2 * N
    np.testing.assert_allclose(m.c[problem.delta_idx.ravel()], 0.3)
    assert m.integrality[problem.delta_idx.ravel()].all()
    assert m.num_integer == N
    assert len(m.col_names) == m.num_cols and len(m.row_names) == m.num_rows


def test_terminal_stage_and_bad_arguments():
    sys_ = pwa_mld()
    problem = build_cftoc(sys_, 2, Q2=Q2, terminal_stage=True)
    assert problem.delta_idx.shape == (3, 1)
    x0 = np.array([1.0, 2.0])
    opt, sol = solve_scipy_milp(problem.with_initial_state(x0))
    traj = problem.decode(sol)
    assert traj.delta.shape == (3, 1)
    # delta(N) is tied to x1(N) by the input-free rows of (1c) at k = N.
    assert traj.delta[2, 0] == float(traj.x[2, 0] >= 0)
    with pytest.raises(ValueError, match="horizon must be an integer >= 1"):
        build_cftoc(sys_, 0)
    with pytest.raises(ValueError, match="cost matrix Q1 has 2 columns, expected 1"):
        build_cftoc(sys_, 2, Q1=np.eye(2))
    with pytest.raises(ValueError, match="x0 has length 3, expected 2"):
        problem.with_initial_state(np.zeros(3))


def test_write_initial_state_uses_column_bounds_only():
    class Recorder:
        def __init__(self):
            self.calls = []

        def set_col_bounds(self, idx, lo, hi):
            self.calls.append((np.asarray(idx), np.asarray(lo), np.asarray(hi)))

    problem = build_cftoc(pwa_mld(), 2, Q1=Q1)
    rec = Recorder()
    problem.write_initial_state(rec, [3.0, -4.0])
    (idx, lo, hi), = rec.calls
    np.testing.assert_array_equal(idx, problem.x_idx[0])
    np.testing.assert_array_equal(lo, [3.0, -4.0])
    np.testing.assert_array_equal(hi, [3.0, -4.0])
