"""One stage of the CMOMMT model as an :class:`~cmommt.mld.system.MLDSystem`, eqs. (2)-(14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cmommt.mld.cmommt_model.formulation import Formulation
from cmommt.mld.cmommt_model.params import BigM, CmommtModelParams, polygon_directions
from cmommt.mld.system import MLDSystem
from cmommt.sim.dynamics import double_integrator, target_prediction


# --------------------------------------------------------------------------- MLD system
@dataclass(frozen=True)
class _Layout:
    """Positions of the named quantities inside one stage's x, u, delta, z."""

    n_r: int
    n_t: int

    def robot(self, r: int) -> int:
        return 4 * r

    def target(self, t: int) -> int:
        return 4 * self.n_r + 4 * t

    def b(self, r: int, t: int) -> int:
        return r * self.n_t + t

    def s(self, t: int) -> int:
        return self.n_r * self.n_t + t

    def d(self, r: int, t: int) -> int:
        return r * self.n_t + t

    def h(self, r: int, t: int) -> int:
        return self.n_r * self.n_t + r * self.n_t + t

    def g(self, r: int, t: int) -> int:
        return 2 * self.n_r * self.n_t + r * self.n_t + t


class _Rows:
    """Rows ``Gd delta + Gz z + Gx x <= g`` gathered as COO triplets per block."""

    def __init__(self) -> None:
        self.trip: dict[str, tuple[list[int], list[int], list[float]]] = {
            k: ([], [], []) for k in ("d", "z", "x")
        }
        self.rhs: list[float] = []

    def row(self, rhs: float, **entries: list[tuple[int, float]]) -> None:
        i = len(self.rhs)
        for block, pairs in entries.items():
            rows, cols, vals = self.trip[block]
            for col, val in pairs:
                rows.append(i)
                cols.append(col)
                vals.append(val)
        self.rhs.append(rhs)

    def matrix(self, block: str, width: int) -> sp.csr_matrix:
        rows, cols, vals = self.trip[block]
        return sp.csr_matrix((vals, (rows, cols)), shape=(len(self.rhs), width))


def row_blocks(n_robots: int, n_targets: int, params: CmommtModelParams,
               formulation: Formulation | None = None) -> dict[str, tuple[int, int]]:
    """``name -> (first row, count)`` of each block of rows of :func:`cmommt_mld_system`.

    Blocks: ``area`` (4), ``speed`` (the speed polygon), ``dist`` (8), ``obs`` (10),
    ``any`` (12), ``h14`` (14), ``centring``, ``env_h`` / ``env_g`` (``envelope_cuts``),
    ``one_observer``; absent blocks have count 0.  Rows run robot-major over pairs
    (``r n_T + t``), per target for ``any`` and ``one_observer``, with the polygon edge
    innermost for ``area``, ``speed`` and ``dist``.  Per target, ``any`` holds the row
    ``1 - sum b <= s`` and then, unless ``drop_nonbinding_rows``, the ``epsilon`` row; per pair,
    ``h14`` holds ``h <= M s``, ``h <= d`` and ``h >= d - M (1 - s)``, or only the last.
    """
    nr, nt, p = n_robots, n_targets, params
    f = Formulation() if formulation is None else formulation
    na = nr * nt
    keep_h = not f.drop_nonbinding_rows
    sizes = [
        ("area", nr * p.n_s),
        ("speed", nr * p.n_v if p.velocity_constraint == "polygon" else 0),
        ("dist", na * p.n_d),
        ("obs", na),
        ("any", nt * (1 if f.drop_nonbinding_rows else 2)),
        ("h14", na * (3 if keep_h else 1)),
        ("centring", na if p.centring else 0),
        ("env_h", na if f.envelope_cuts else 0),
        ("env_g", na if f.envelope_cuts and p.centring else 0),
        ("one_observer", nt if f.one_observer and nr > 1 else 0),
    ]
    out, q = {}, 0
    for name, n in sizes:
        out[name] = (q, n)
        q += n
    return out


def cmommt_mld_system(n_robots: int, n_targets: int, params: CmommtModelParams,
                      horizon: int, formulation: Formulation | None = None) -> MLDSystem:
    """One stage of the CMOMMT model as an :class:`MLDSystem` (layout in the module doc).

    ``horizon`` only sizes the big-M constants (:class:`BigM`); ``formulation`` (the
    seed's plain one by default) leaves rows out or adds cuts.
    """
    nr, nt = n_robots, n_targets
    L = _Layout(nr, nt)
    p = params
    f = Formulation() if formulation is None else formulation
    bm = BigM.for_model(p, horizon)
    n_x, n_u, r_b = 4 * (nr + nt), 2 * nr, nr * nt + nt
    r_c = (3 if p.centring else 2) * nr * nt

    Ar, Br = double_integrator(p.dt)
    At = target_prediction(p.dt, p.rho)
    A = sp.block_diag([Ar] * nr + [At] * nt, format="csr")
    B1 = sp.vstack([sp.block_diag([Br] * nr), sp.csr_matrix((4 * nt, n_u))], format="csr")

    rows = _Rows()
    ws = polygon_directions(p.n_s)
    for r in range(nr):  # (4): robots inside the work-area polygon
        i = L.robot(r)
        for sj, cj in ws:
            rows.row(p.work_radius, x=[(i, sj), (i + 1, cj)])
    if p.velocity_constraint == "polygon":
        # Inscribed n_v-gon of the speed disk: vertices on radius v_max, so |v| <= v_max.
        wv = polygon_directions(p.n_v)
        v_in = p.v_max * math.cos(math.pi / p.n_v)
        for r in range(nr):
            i = L.robot(r)
            for sj, cj in wv:
                rows.row(v_in, x=[(i + 2, sj), (i + 3, cj)])
    wd = polygon_directions(p.n_d)
    for r in range(nr):  # (8): (p_r - p_t) . w_j - d_rt <= 0
        for t in range(nt):
            ir, it, jd = L.robot(r), L.target(t), L.d(r, t)
            for sj, cj in wd:
                rows.row(0.0, z=[(jd, -1.0)],
                         x=[(ir, sj), (ir + 1, cj), (it, -sj), (it + 1, -cj)])
    for r in range(nr):  # (10): d_rt - R1 <= M (1 - b_rt)
        for t in range(nt):
            rows.row(p.r1_model + bm.m_obs, z=[(L.d(r, t), 1.0)], d=[(L.b(r, t), bm.m_obs)])
    m_low = 1.0 - nr
    for t in range(nt):  # (12) with M = 1, m = 1 - n_R
        bs = [(L.b(r, t), -1.0) for r in range(nr)]
        # 1 - sum b <= s
        rows.row(-1.0, d=bs + [(L.s(t), -1.0)])
        if not f.drop_nonbinding_rows:  # an upper bound on the minimised s: never binds
            # 1 - sum b >= eps + (m - eps)(1 - s)  <=>  sum b + (eps - m) s <= 1 - m
            rows.row(1.0 - m_low, d=[(j, 1.0) for j, _ in bs] + [(L.s(t), p.epsilon - m_low)])
    M = bm.d_max
    for r in range(nr):  # (14): h = s d
        for t in range(nt):
            jh, jd, js = L.h(r, t), L.d(r, t), L.s(t)
            if not f.drop_nonbinding_rows:  # upper bounds on the minimised h: never bind
                rows.row(0.0, z=[(jh, 1.0)], d=[(js, -M)])             # h <= M s
                rows.row(0.0, z=[(jh, 1.0), (jd, -1.0)])               # h <= d
            rows.row(M, z=[(jh, -1.0), (jd, 1.0)], d=[(js, M)])        # -h <= -d + M(1 - s)
    if p.centring:  # g >= d - M (1 - b)  <=>  d - g + M b <= M  (d <= d_max = M)
        for r in range(nr):
            for t in range(nt):
                rows.row(M, z=[(L.d(r, t), 1.0), (L.g(r, t), -1.0)], d=[(L.b(r, t), M)])
    # Rows of the options below come last, so the rows above keep their positions.
    if f.envelope_cuts:
        # h >= c s (and g >= c b): c is the per-call lower bound of d, written by each call;
        # the explicit 0 keeps the entry in the matrix until then (h >= 0 is valid).
        for r in range(nr):
            for t in range(nt):
                rows.row(0.0, z=[(L.h(r, t), -1.0)], d=[(L.s(t), 0.0)])
        if p.centring:
            for r in range(nr):
                for t in range(nt):
                    rows.row(0.0, z=[(L.g(r, t), -1.0)], d=[(L.b(r, t), 0.0)])
    if f.one_observer and nr > 1:  # sum_r b_rt <= 1
        for t in range(nt):
            rows.row(1.0, d=[(L.b(r, t), 1.0) for r in range(nr)])

    r_poly = bm.robot_radius
    robot_lo = np.array([-r_poly, -r_poly, -p.v_max, -p.v_max])
    x_lo = np.concatenate([np.tile(robot_lo, nr), np.full(4 * nt, -np.inf)])
    x_hi = -x_lo
    return MLDSystem(
        n_c=n_x, m_c=n_u, r_b=r_b, r_c=r_c,
        A=A, B1=B1,
        E2=rows.matrix("d", r_b), E3=rows.matrix("z", r_c), E4=-rows.matrix("x", n_x),
        E5=np.asarray(rows.rhs),
        x_lower=x_lo, x_upper=x_hi,
        u_lower=np.full(n_u, -p.u_max), u_upper=np.full(n_u, p.u_max),
        # h >= 0 is a valid cut (h = s d, d >= 0); it lets (18) use h linearly (g alike).
        z_lower=np.zeros(r_c), z_upper=np.full(r_c, bm.d_max),
    )
