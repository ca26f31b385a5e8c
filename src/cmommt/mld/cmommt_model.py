"""The CMOMMT MLD model of the seed paper, eqs. (2)-(18), as one reusable MILP.

The model of ``n_R`` robots and ``n_T`` targets over horizon ``N`` is written as one
:class:`~cmommt.mld.system.MLDSystem` (:func:`cmommt_mld_system`) and transcribed by the
generic CFTOC layer (:func:`~cmommt.mld.cftoc.build_cftoc`) with a terminal stage, because
the cost (18) sums ``s`` and ``h`` over ``k = 0..N``.  It is built once
(:class:`CmommtMILPModel`); every controller call writes only the measured robot and target
states, as column bounds of ``x(0)``, into a live solver session.

One stage of the MLD system
---------------------------
``x = [x_1 .. x_nR, x_t1 .. x_tnT]`` with ``x_r = (x, y, v_x, v_y)`` (robots first);
``u = [u_1x, u_1y, .., u_nRx, u_nRy]``; ``delta = [b_11, b_12, .., b_nRnT, s_1 .. s_nT]``
(``b`` robot-major); ``z = [d_11 .. d_nRnT, h_11 .. h_nRnT]``, followed by
``g_11 .. g_nRnT`` only when the centring cost is on (``q_center > 0``).

* (1a) block-diagonal: eq. (2) for robots (:func:`cmommt.sim.dynamics.double_integrator`,
  shared with the simulator) and eq. (3) for targets (damped constant velocity).
* (1c) rows: (4) work-area polygon for robots; the optional velocity polygon; (8) distance
  polygon; (10) observation big-M; (12) any-robot logic; (14) product ``h = s d``; with
  ``q_center > 0`` the centring rows ``g >= d - M (1 - b)`` (not in the seed).
* Simple bounds: (6) for robots (positions within the circumradius of the polygon (4),
  velocities ``|v_i| <= v_max``), (7) ``|u_i| <= u_max``, ``0 <= d, h <= d_max``.

Targets are predictions, not decisions: eq. (5) and the bounds (6) are **not** imposed on
targets.  A target predicted to leave the work area is a fact about the prediction that no
robot input can change, so imposing (5) would make the whole MILP infeasible and leave the
robots without a plan.  The big-M constants are sized so that such a target stays admissible.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal, Mapping

import numpy as np
import scipy.sparse as sp

from cmommt.errors import ConfigError
from cmommt.mld.cftoc import CFTOCProblem, ColBoundSession, build_cftoc
from cmommt.solvers.milp import MILP
from cmommt.mld.system import MLDSystem
from cmommt.sim.dynamics import double_integrator, target_prediction

if TYPE_CHECKING:  # pragma: no cover
    from cmommt.solvers import SolveResult, SolverOptions

__all__ = [
    "BigM",
    "CmommtMILPModel",
    "CmommtModelParams",
    "CmommtPlan",
    "FeasibilityReport",
    "ModelCache",
    "cmommt_mld_system",
    "polygon_directions",
]

VelocityConstraint = Literal["box", "polygon"]
CenterWeighting = Literal["uniform", "terminal", "linear"]


def polygon_directions(n: int) -> np.ndarray:
    """Unit directions of the seed's polygons, eqs. (4), (5), (8).

    Row ``j-1`` is ``(sin(2 pi j / n), cos(2 pi j / n))`` for ``j = 1..n``: the seed puts
    the sine on ``x`` and the cosine on ``y``.
    """
    ang = 2.0 * np.pi * np.arange(1, n + 1) / n
    return np.column_stack([np.sin(ang), np.cos(ang)])


# --------------------------------------------------------------------------- parameters
def _real(name: str, value: Any, lo: float, hi: float = math.inf, *, lo_open: bool = True,
          hi_open: bool = False, allowed: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(name, f"must be a number {allowed}, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise ConfigError(name, f"must be a finite number {allowed}, got {value!r}")
    return v


def _int(name: str, value: Any, lo: int, hi: int) -> int:
    if (isinstance(value, bool) or not isinstance(value, (int, np.integer))
            or not lo <= value <= hi):
        raise ConfigError(name, f"must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


#: Largest polygon order of n_s, n_d, n_v: each adds rows per pair and stage, and 1024
#: already approximates a circle to 5e-6 (the controllers use the same cap).
MAX_POLYGON_SIDES = 1024


@dataclass(frozen=True)
class CmommtModelParams:
    """Parameters of the CMOMMT MLD model (eqs. (2)-(18)); defaults follow the seed.

    Hashable, so it can key the :class:`ModelCache`.  Every field is validated in
    ``__post_init__`` and raises :class:`~cmommt.errors.ConfigError` naming the field.
    """

    dt: float = 1.0
    """[s] Controller sample time ``Delta tau`` of eqs. (2), (3); > 0."""
    rho: float = 0.9
    """[-] Per-step damping of the predicted target velocity, eq. (3); in (0, 1]."""
    observation_range: float = 2600.0
    """[length] Observation range ``R1`` of eq. (9); > 0."""
    work_radius: float = 20000.0
    """[length] Radius ``R_work`` of the circular work area, eq. (4); > 0."""
    n_s: int = 16
    """[-] Edges of the work-area polygon, eq. (4); >= 3."""
    n_d: int = 8
    """[-] Directions of the distance polygon, eq. (8); >= 3."""
    u_max: float = 100.0
    """[length/s^2] Acceleration bound per component, eq. (7); > 0."""
    v_max: float = 200.0
    """[length/s] Robot speed bound; > 0.  Per component with ``"box"``, in Euclidean norm
    with ``"polygon"``."""
    velocity_constraint: VelocityConstraint = "box"
    """``"box"``: eq. (6) as written, ``|v_x|, |v_y| <= v_max`` (the speed may reach
    ``sqrt(2) v_max``).  ``"polygon"``: additionally the ``n_v``-gon inscribed in the speed
    disk of radius ``v_max``, so planned speeds never exceed ``v_max`` in norm."""
    n_v: int = 16
    """[-] Edges of the inscribed speed polygon (``"polygon"`` only); >= 3."""
    q_delta: float = 1.0
    """[-] Weight of the unobserved-target count (15) in (18); >= 0."""
    q_z: float = 1e-4
    """[1/length] Weight of the distances to unobserved targets (16) in (18); >= 0."""
    q_u: float = 1e-5
    """[s^2/length] Weight of the control effort (17) in (18); >= 0."""
    epsilon: float = 1e-6
    """[-] Tolerance ``epsilon`` of eq. (12); in (0, 1].  Any value in (0, 1] is exact for
    integral ``b``; the seed takes it close to machine precision."""
    observation_range_model: float | None = None
    """[length] Range used inside the model, eq. (10); ``None`` means ``observation_range``
    (the seed).  An improved controller may pass ``R1 * cos(pi / n_d)`` so that a planned
    observation is a true one despite the polygonal distance (8)."""
    target_speed_bound: float | None = None
    """[length/s] Largest target speed the big-M constants must cover; ``None`` means
    ``v_max`` (the seed assumes robots are faster than targets).  Faster measured targets
    are scaled down to this speed before they are written into the model."""

    q_center: float = 0.0
    """[1/length] Weight of the centring cost (not in the seed; 0 = off = the seed's model,
    without the variables).  With ``q_center > 0`` each pair gets ``g_rt(k) >= 0`` and
    ``g_rt(k) >= d_rt(k) - M (1 - b_rt(k))`` (``M = d_max``), so ``g = d`` for a pair counted
    as observing and 0 otherwise, and (18) gains ``q_center sum_k w_k sum_rt g_rt(k)``: an
    observed target costs its distance to the robot that observes it, so plans keep observed
    targets away from the rim of R1.  Keep ``q_center * R1 < q_delta``, else dropping a far
    observed target is cheaper than keeping it.  The ``k = 0`` term is a constant."""
    center_weighting: CenterWeighting = "uniform"
    """Stage weights ``w_k`` of the centring cost: ``"uniform"`` 1 for ``k = 0..N``,
    ``"terminal"`` only ``k = N``, ``"linear"`` ``k / N``."""

    # ---- exact speed-ups (issue 6); all off = the seed's plain formulation.  Each keeps the
    # optimal value of (18); see docs/results/bench_solve.md for what each one buys.
    fixed_targets: bool = False
    """Fix every predicted target state ``x_t(k)``, ``k = 0..N``, by column bounds written per
    call (eq. (3) is deterministic), instead of only ``x_t(0)``; presolve then removes the
    target columns and folds them into the rows of (8)."""
    reach_bounds: bool = False
    """Per call, bound each robot's ``x(k)`` by the set reachable in ``k`` steps from its
    measured state under ``u_max``/``v_max``, ``d_rt(k)`` and ``h_rt(k)`` by the polygonal
    distance between that set and the predicted target, and fix ``b_rt(k) = 0`` where even the
    nearest reachable point is beyond ``R1``: the work-area big-M constants become per-pair,
    per-step ones through the solver's coefficient tightening.  Column bounds only."""
    continuous_s: bool = False
    """Declare ``s_t(k)`` continuous in [0, 1].  For integral ``b`` the rows (12) and the
    minimisation put ``s`` at ``1`` if no robot observes ``t`` and at ``0`` otherwise (lowering
    ``s`` never costs: it loosens ``h >= d - M (1 - s)``), so the optimum is unchanged."""
    drop_nonbinding_rows: bool = False
    """Leave out the rows that only bound minimised variables from above and so never bind at
    an optimum: the ``epsilon`` row of (12) (an upper bound on ``s``) and ``h <= M s``,
    ``h <= d`` of (14).  :meth:`CmommtMILPModel.decode` then rebuilds ``s = [sum_r b = 0]`` and
    ``h = s d`` from ``b`` and ``d``."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("fixed_targets", "reach_bounds", "continuous_s", "drop_nonbinding_rows"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(name, f"must be true or false, got {getattr(self, name)!r}")
        set_(self, "dt", _real("dt", self.dt, 0.0, allowed="> 0 [s]"))
        set_(self, "rho", _real("rho", self.rho, 0.0, 1.0, allowed="in (0, 1]"))
        for name in ("observation_range", "work_radius", "u_max", "v_max"):
            set_(self, name, _real(name, getattr(self, name), 0.0, allowed="> 0"))
        set_(self, "n_s", _int("n_s", self.n_s, 3, MAX_POLYGON_SIDES))
        set_(self, "n_d", _int("n_d", self.n_d, 3, MAX_POLYGON_SIDES))
        set_(self, "n_v", _int("n_v", self.n_v, 3, MAX_POLYGON_SIDES))
        if self.velocity_constraint not in ("box", "polygon"):
            raise ConfigError("velocity_constraint",
                              f"must be 'box' or 'polygon', got {self.velocity_constraint!r}")
        for name in ("q_delta", "q_z", "q_u", "q_center"):
            set_(self, name, _real(name, getattr(self, name), 0.0, lo_open=False,
                                   allowed=">= 0"))
        if self.center_weighting not in ("uniform", "terminal", "linear"):
            raise ConfigError("center_weighting", "must be 'uniform', 'terminal' or 'linear', "
                              f"got {self.center_weighting!r}")
        set_(self, "epsilon", _real("epsilon", self.epsilon, 0.0, 1.0, allowed="in (0, 1]"))
        for name in ("observation_range_model", "target_speed_bound"):
            value = getattr(self, name)
            if value is not None:
                set_(self, name, _real(name, value, 0.0, allowed="> 0 or None"))

    @property
    def canonical_s_h(self) -> bool:
        """Whether decoded ``s`` and ``h`` are rebuilt from ``b`` and ``d``."""
        return self.continuous_s or self.drop_nonbinding_rows

    @property
    def centring(self) -> bool:
        """Whether the centring variables ``g`` and their cost are in the model."""
        return self.q_center > 0.0

    def center_weights(self, horizon: int) -> np.ndarray:
        """``(N+1,)`` stage weights ``w_k`` of the centring cost (see ``center_weighting``)."""
        k = np.arange(horizon + 1, dtype=float)
        if self.center_weighting == "terminal":
            return (k == horizon).astype(float)
        if self.center_weighting == "linear":
            return k / horizon
        return np.ones(horizon + 1)

    @property
    def r1_model(self) -> float:
        """Observation range used in eq. (10)."""
        return self.observation_range if self.observation_range_model is None \
            else self.observation_range_model

    @property
    def target_speed(self) -> float:
        """Target speed bound used for the big-M constants."""
        return self.v_max if self.target_speed_bound is None else self.target_speed_bound

    @property
    def polygon_radius(self) -> float:
        """Circumradius ``R_work / cos(pi / n_s)`` of the work-area polygon (4)."""
        return self.work_radius / math.cos(math.pi / self.n_s)


@dataclass(frozen=True)
class BigM:
    """Big-M constants of one model, all derived from the work-area polygon.

    Attributes
    ----------
    robot_radius : float
        Circumradius ``R_poly = R_work / cos(pi/n_s)`` of polygon (4): robots at
        ``k >= 1`` lie within it.
    target_radius : float
        ``R_T = R_poly + v_T dt sum_{i<N} rho^i``: targets measured inside the polygon and
        not faster than ``v_T`` are predicted within it over the horizon.
    d_max : float
        ``2 R_T``, an upper bound on every distance ``d_rt`` (robots measured within
        ``R_T`` at ``k = 0``, within ``R_poly`` later); the ``M`` of (14) and the bound on d, h.
    m_obs : float
        ``d_max - R1_model``, the ``M`` of (10).
    """

    robot_radius: float
    target_radius: float
    d_max: float
    m_obs: float

    @classmethod
    def for_model(cls, params: CmommtModelParams, horizon: int) -> BigM:
        r_poly = params.polygon_radius
        # Geometric sum of the damped velocity of eq. (3) over N steps.
        travel = params.target_speed * params.dt * sum(params.rho**i for i in range(horizon))
        r_t = r_poly + travel
        d_max = 2.0 * r_t
        return cls(robot_radius=r_poly, target_radius=r_t, d_max=d_max,
                   m_obs=max(d_max - params.r1_model, 0.0))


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


def cmommt_mld_system(n_robots: int, n_targets: int, params: CmommtModelParams,
                      horizon: int) -> MLDSystem:
    """One stage of the CMOMMT model as an :class:`MLDSystem` (layout in the module doc).

    ``horizon`` only sizes the big-M constants (:class:`BigM`).
    """
    nr, nt = n_robots, n_targets
    L = _Layout(nr, nt)
    p = params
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
        if not p.drop_nonbinding_rows:  # an upper bound on the minimised s: never binds
            # 1 - sum b >= eps + (m - eps)(1 - s)  <=>  sum b + (eps - m) s <= 1 - m
            rows.row(1.0 - m_low, d=[(j, 1.0) for j, _ in bs] + [(L.s(t), p.epsilon - m_low)])
    M = bm.d_max
    for r in range(nr):  # (14): h = s d
        for t in range(nt):
            jh, jd, js = L.h(r, t), L.d(r, t), L.s(t)
            if not p.drop_nonbinding_rows:  # upper bounds on the minimised h: never bind
                rows.row(0.0, z=[(jh, 1.0)], d=[(js, -M)])             # h <= M s
                rows.row(0.0, z=[(jh, 1.0), (jd, -1.0)])               # h <= d
            rows.row(M, z=[(jh, -1.0), (jd, 1.0)], d=[(js, M)])        # -h <= -d + M(1 - s)
    if p.centring:  # g >= d - M (1 - b)  <=>  d - g + M b <= M  (d <= d_max = M)
        for r in range(nr):
            for t in range(nt):
                rows.row(M, z=[(L.d(r, t), 1.0), (L.g(r, t), -1.0)], d=[(L.b(r, t), M)])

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


# --------------------------------------------------------------------------- plan
@dataclass(frozen=True, eq=False)
class CmommtPlan:
    """A decoded solution of the CMOMMT MILP.

    Attributes
    ----------
    inputs : (n_R, N, 2) array
        Accelerations ``u_r(k)``, ``k = 0..N-1``.
    robot_states : (n_R, N+1, 4) array
        ``(x, y, v_x, v_y)`` of each robot, ``k = 0..N``.
    target_states : (n_T, N+1, 4) array
        Predicted target states, eq. (3).
    b : (N+1, n_R, n_T) array
        Observation binaries of eq. (10) (0/1).
    s : (N+1, n_T) array
        Unobserved-target binaries of eq. (12) (0/1).
    d : (N+1, n_R, n_T) array
        Polygonal distances, eq. (8) (only their lower bound is tight where it matters).
    h : (N+1, n_R, n_T) array
        ``h = s d``, eq. (13).
    objective : float
        MILP objective ``c @ x`` of the solution, i.e. (18).
    g : (N+1, n_R, n_T) array or None
        Centring variables ``g = b d`` (None when the model has no centring cost).
    """

    inputs: np.ndarray
    robot_states: np.ndarray
    target_states: np.ndarray
    b: np.ndarray
    s: np.ndarray
    d: np.ndarray
    h: np.ndarray
    objective: float
    g: np.ndarray | None = None

    @property
    def first_input(self) -> np.ndarray:
        """``(n_R, 2)`` accelerations to apply now (receding horizon)."""
        return self.inputs[:, 0, :]


@dataclass(frozen=True)
class FeasibilityReport:
    """Largest scaled violation per equation of a plan.

    See :meth:`CmommtMILPModel.check_feasible`.
    """

    violations: Mapping[str, float]
    tol: float

    @property
    def ok(self) -> bool:
        return all(v <= self.tol for v in self.violations.values())

    def __bool__(self) -> bool:
        return self.ok

    def failed(self) -> dict[str, float]:
        """The equations violated beyond ``tol``."""
        return {k: v for k, v in self.violations.items() if v > self.tol}


# --------------------------------------------------------------------------- model
#: Largest n_R, n_T and N of one model (far above what solves in a control period; the cap
#: turns an absurd size into a one-line error instead of a memory blow-up).
MAX_MODEL_COUNT = 1000


def _check_count(name: str, value: Any) -> int:
    return _int(name, value, 1, MAX_MODEL_COUNT)


class CmommtMILPModel:
    """The CMOMMT MILP for ``n_R`` robots, ``n_T`` targets and horizon ``N``, built once.

    Parameters
    ----------
    n_robots, n_targets : int
        Model size, >= 1 each.
    horizon : int
        Prediction horizon ``N`` >= 1.
    params : CmommtModelParams
        Model parameters.

    Attributes
    ----------
    system : MLDSystem
        One stage of the model.
    cftoc : CFTOCProblem
        The transcription (index maps ``x_idx``, ``u_idx``, ``delta_idx``, ``z_idx``).
    milp : MILP
        The MILP; ``x(0)`` is free within the model bounds until a state is written.
    big_m : BigM
        The big-M constants.
    build_time : float
        [s] Wall time of the construction.
    """

    def __init__(self, n_robots: int, n_targets: int, horizon: int,
                 params: CmommtModelParams | None = None) -> None:
        t0 = time.perf_counter()
        self.n_robots = _check_count("n_robots", n_robots)
        self.n_targets = _check_count("n_targets", n_targets)
        self.horizon = _check_count("horizon", horizon)
        self.params = CmommtModelParams() if params is None else params
        if not isinstance(self.params, CmommtModelParams):
            raise ConfigError("params", f"must be a CmommtModelParams, got {type(params).__name__}")
        nr, nt, N, p = self.n_robots, self.n_targets, self.horizon, self.params
        self.big_m = BigM.for_model(p, N)
        self.system = cmommt_mld_system(nr, nt, p, N)
        n_aux = nr * nt
        Q2 = sp.diags(np.concatenate([np.zeros(n_aux), np.full(nt, p.q_delta)]))
        q3 = [np.zeros(n_aux), np.full(n_aux, p.q_z)]
        if p.centring:
            q3.append(np.full(n_aux, p.q_center))
        Q3 = sp.diags(np.concatenate(q3))
        Q1 = sp.identity(2 * nr) * p.q_u
        # Terminal stage: (18) sums s and h over k = 0..N; (4) then also binds x(N).
        self.cftoc: CFTOCProblem = build_cftoc(self.system, N, Q1=Q1, Q2=Q2, Q3=Q3,
                                               terminal_stage=True)
        milp = self.cftoc.milp
        na = nr * nt
        self._b_cols = self.cftoc.delta_idx[:, :na]          # (N+1, nR*nT), robot-major
        self._s_cols = self.cftoc.delta_idx[:, na:]          # (N+1, nT)
        self._d_cols = self.cftoc.z_idx[:, :na]
        self._h_cols = self.cftoc.z_idx[:, na:2 * na]
        self._g_cols = self.cftoc.z_idx[:, 2 * na:]          # empty without centring
        self._g_weights = p.center_weights(N) if p.centring else np.zeros(N + 1)
        if p.centring and p.center_weighting != "uniform":
            c = milp.c.copy()
            c[self._g_cols] = p.q_center * self._g_weights[:, None]
            milp = dataclasses.replace(milp, c=c)
            self.cftoc = dataclasses.replace(self.cftoc, milp=milp)
        self._robot_cols = self.cftoc.x_idx[:, :4 * nr]      # (N+1, 4 nR)
        self._target_cols = self.cftoc.x_idx[:, 4 * nr:]     # (N+1, 4 nT)
        if p.continuous_s:
            integrality = milp.integrality.copy()
            integrality[self._s_cols.ravel()] = 0
            milp = dataclasses.replace(milp, integrality=integrality)
            self.cftoc = dataclasses.replace(self.cftoc, milp=milp)
        self.milp: MILP = milp
        self._dirs_d = polygon_directions(p.n_d)
        self._A_r, self._B_r = double_integrator(p.dt)
        self._A_t = target_prediction(p.dt, p.rho)
        # Columns written per call: x(0) always, then what the options add (fixed order).
        cols = [self.cftoc.initial_state_columns]
        if p.fixed_targets:
            cols.append(self._target_cols[1:].ravel())
        if p.reach_bounds:
            cols += [self._robot_cols[1:].ravel(), self._d_cols.ravel(), self._h_cols.ravel(),
                     self._b_cols.ravel()]
        self._write_cols = np.concatenate(cols)
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ state
    def initial_state(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """The ``x(0)`` vector for measured ``(n_R, 4)`` robot and ``(n_T, 4)`` target states.

        Targets outside the model's domain (position beyond the polygon circumradius, or
        speed above ``target_speed``) are projected into it so that the big-M constants stay
        valid; targets inside it, including those predicted to leave the area, are unchanged.

        Raises
        ------
        ValueError
            On wrong shapes, non-finite values, or a robot farther than
            ``big_m.target_radius`` from the centre (outside every state the model covers).
        """
        robots = np.array(robots, dtype=float)
        targets = np.array(targets, dtype=float)
        for name, arr, n in (("robots", robots, self.n_robots),
                             ("targets", targets, self.n_targets)):
            if arr.shape != (n, 4):
                raise ValueError(f"{name} has shape {arr.shape}, expected ({n}, 4)")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite")
        bm = self.big_m
        r_rob = np.hypot(robots[:, 0], robots[:, 1])
        if np.any(r_rob > bm.target_radius):
            r = int(np.argmax(r_rob))
            raise ValueError(f"robot {r} is at radius {r_rob[r]:.6g}, outside the model domain "
                             f"(radius {bm.target_radius:.6g})")
        pos_r = np.hypot(targets[:, 0], targets[:, 1])
        scale = np.minimum(1.0, bm.robot_radius / np.maximum(pos_r, 1e-300))
        targets[:, 0:2] *= scale[:, None]
        speed = np.hypot(targets[:, 2], targets[:, 3])
        vmax_t = self.params.target_speed
        targets[:, 2:4] *= np.minimum(1.0, vmax_t / np.maximum(speed, 1e-300))[:, None]
        return np.concatenate([robots.ravel(), targets.ravel()])

    def predict_targets(self, x0: np.ndarray) -> np.ndarray:
        """``(n_T, N+1, 4)`` target states of eq. (3) from the ``x(0)`` vector."""
        xt = np.empty((self.n_targets, self.horizon + 1, 4))
        xt[:, 0] = x0[4 * self.n_robots:].reshape(self.n_targets, 4)
        for k in range(self.horizon):
            xt[:, k + 1] = xt[:, k] @ self._A_t.T
        return xt

    def robot_reach(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``, each ``(n_R, N+1, 4)``: per-component bounds on each robot's state.

        Per axis, ``|u| <= u_max`` and ``|v(k)| <= v_max`` (``k >= 1``) give the exact range
        ``v(k) in [max(-v_max, v0 - k u dt), min(v_max, v0 + k u dt)]``; both ends are reached
        together by full acceleration (braking) until the speed bound, so the position range
        is ``p0 + dt sum_{j<k} (v_hi(j) + v_hi(j+1)) / 2`` and its mirror.  Positions are then
        clipped to the box ``|p_i| <= R_poly`` of (6).  The work-area polygon (4) and the speed
        polygon only shrink the true set, so these are valid bounds of every feasible plan.
        """
        p, N, nr = self.params, self.horizon, self.n_robots
        xr0 = x0[:4 * nr].reshape(nr, 1, 4)
        k = np.arange(N + 1)[None, :, None]
        dv = k * p.u_max * p.dt
        v_hi = np.minimum(xr0[..., 2:4] + dv, p.v_max)
        v_lo = np.maximum(xr0[..., 2:4] - dv, -p.v_max)
        v_hi[:, 0] = v_lo[:, 0] = xr0[:, 0, 2:4]
        step_hi = 0.5 * p.dt * (v_hi[:, :-1] + v_hi[:, 1:])
        step_lo = 0.5 * p.dt * (v_lo[:, :-1] + v_lo[:, 1:])
        zero = np.zeros((nr, 1, 2))
        p_hi = xr0[..., 0:2] + np.concatenate([zero, np.cumsum(step_hi, axis=1)], axis=1)
        p_lo = xr0[..., 0:2] + np.concatenate([zero, np.cumsum(step_lo, axis=1)], axis=1)
        r_poly = self.big_m.robot_radius
        p_hi[:, 1:] = np.minimum(p_hi[:, 1:], r_poly)
        p_lo[:, 1:] = np.maximum(p_lo[:, 1:], -r_poly)
        return (np.concatenate([p_lo, v_lo], axis=2), np.concatenate([p_hi, v_hi], axis=2))

    def state_bounds(self, robots: np.ndarray, targets: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(col_idx, lo, hi)``: the only numbers that change from one call to the next.

        The seed's plain formulation writes ``x(0)`` only; ``fixed_targets`` and
        ``reach_bounds`` add their columns (always the same columns, so every call overwrites
        all bounds the previous one wrote).
        """
        x0 = self.initial_state(robots, targets)
        p = self.params
        if not (p.fixed_targets or p.reach_bounds):
            return self.cftoc.initial_state_columns, x0, x0.copy()
        lo_parts, hi_parts = [x0], [x0]
        xt = self.predict_targets(x0)
        if p.fixed_targets:
            fixed = xt[:, 1:].transpose(1, 0, 2).ravel()       # (N, nT, 4) stage-major
            lo_parts.append(fixed)
            hi_parts.append(fixed)
        if p.reach_bounds:
            bm, N = self.big_m, self.horizon
            r_lo, r_hi = self.robot_reach(x0)                   # (nR, N+1, 4)
            pad = 1e-7 * bm.d_max + 1e-6                        # round-off only
            lo_parts.append(r_lo[:, 1:].transpose(1, 0, 2).ravel() - pad)
            hi_parts.append(r_hi[:, 1:].transpose(1, 0, 2).ravel() + pad)
            centre = 0.5 * (r_lo[..., 0:2] + r_hi[..., 0:2])    # (nR, N+1, 2)
            half = 0.5 * (r_hi[..., 0:2] - r_lo[..., 0:2])
            W = self._dirs_d
            # Polygonal distance (8) between a robot box and a predicted target point.
            proj = (centre[:, None] - xt[None, :, :, 0:2]) @ W.T   # (nR, nT, N+1, n_d)
            spread = (half @ np.abs(W).T)[:, None]                 # (nR, 1, N+1, n_d)
            d_hi = np.minimum((proj + spread).max(axis=-1), bm.d_max) + pad
            d_lo = np.maximum((proj - spread).max(axis=-1) - pad, 0.0)
            d_hi = np.maximum(d_hi, d_lo)
            d_lo_s = d_lo.transpose(2, 0, 1).reshape(N + 1, -1).ravel()  # (N+1, nR*nT)
            d_hi_s = d_hi.transpose(2, 0, 1).reshape(N + 1, -1).ravel()
            lo_parts += [d_lo_s, np.zeros_like(d_hi_s)]
            hi_parts += [d_hi_s, d_hi_s]
            # b = 1 needs d <= R1 (10); beyond R1 + the integrality slack it is 0.
            far = d_lo_s > p.r1_model + 1e-6 * (bm.m_obs + 1.0)
            lo_parts.append(np.zeros(far.size))
            hi_parts.append(np.where(far, 0.0, 1.0))
        return self._write_cols, np.concatenate(lo_parts), np.concatenate(hi_parts)

    def write_state(self, session: ColBoundSession, robots: np.ndarray,
                    targets: np.ndarray) -> None:
        """Write the measured states into a live solver session (column bounds only)."""
        idx, lo, hi = self.state_bounds(robots, targets)
        session.set_col_bounds(idx, lo, hi)

    def milp_for_state(self, robots: np.ndarray, targets: np.ndarray) -> MILP:
        """A copy of :attr:`milp` with the measured states fixed (for one-off solves)."""
        return self.cftoc.with_initial_state(self.initial_state(robots, targets))

    def solve(self, session: Any, robots: np.ndarray, targets: np.ndarray,
              mip_start: np.ndarray | None = None) -> tuple[CmommtPlan | None, SolveResult]:
        """Write the state into ``session``, solve, and decode; the plan is None without x."""
        self.write_state(session, robots, targets)
        result = session.solve(mip_start=mip_start)
        plan = self.decode(result.x) if result.x is not None else None
        return plan, result

    # ------------------------------------------------------------------ decode
    def decode(self, x: np.ndarray) -> CmommtPlan:
        """Split a MILP solution vector into a :class:`CmommtPlan`."""
        sol = self.cftoc.decode(x)
        nr, nt, N = self.n_robots, self.n_targets, self.horizon
        xs = sol.x.reshape(N + 1, nr + nt, 4)
        na = nr * nt
        b = sol.delta[:, :na].reshape(N + 1, nr, nt)
        s = sol.delta[:, na:].copy()
        d = sol.z[:, :na].reshape(N + 1, nr, nt)
        h = sol.z[:, na:2 * na].reshape(N + 1, nr, nt)
        p = self.params
        g = sol.z[:, 2 * na:].reshape(N + 1, nr, nt) if p.centring else None
        objective = sol.objective
        if p.canonical_s_h:
            # s and h are only bounded from below here: rebuild (11) and (13) from b and d.
            # Never costlier than the solver's vector; the objective is that of the plan.
            s = (b.sum(axis=1) < 0.5).astype(float)
            h = s[:, None, :] * d
            objective = float(p.q_delta * s.sum() + p.q_z * h.sum()
                              + p.q_u * np.abs(sol.u).sum())
            if g is not None:
                g = np.round(b) * d
                objective += float(p.q_center * (self._g_weights[:, None, None] * g).sum())
        return CmommtPlan(
            inputs=sol.u.reshape(N, nr, 2).transpose(1, 0, 2).copy(),
            robot_states=xs[:, :nr].transpose(1, 0, 2).copy(),
            target_states=xs[:, nr:].transpose(1, 0, 2).copy(),
            b=b, s=s, d=d, h=h, objective=objective, g=g,
        )

    # ------------------------------------------------------------------ starts
    def solution_from_inputs(self, robots: np.ndarray, targets: np.ndarray,
                             inputs: np.ndarray, tol: float = 1e-9) -> np.ndarray | None:
        """A full feasible MILP vector for the measured states and planned ``(n_R, N, 2)`` inputs.

        Inputs are clipped to ``u_max`` and, per axis, to what keeps ``|v| <= v_max`` (the box
        of (6)); ``d`` is the polygonal distance (8), ``b = [d <= R1]``, ``s`` by (11),
        ``h = s d``.  Returns None when the resulting robot path leaves the work-area
        polygon (4) or the speed polygon, or the vector violates any row (checked), so a
        returned vector is always a valid MIP start for this model and the plain one.
        """
        p, N, nr, nt = self.params, self.horizon, self.n_robots, self.n_targets
        inputs = np.array(inputs, dtype=float).reshape(nr, N, 2)
        x0 = self.initial_state(robots, targets)
        xr = np.empty((nr, N + 1, 4))
        xr[:, 0] = x0[:4 * nr].reshape(nr, 4)
        u = np.empty_like(inputs)
        for k in range(N):
            v = xr[:, k, 2:4]
            lo = np.maximum(-p.u_max, (-p.v_max - v) / p.dt)
            hi = np.minimum(p.u_max, (p.v_max - v) / p.dt)
            u[:, k] = np.clip(inputs[:, k], lo, np.maximum(lo, hi))
            xr[:, k + 1] = xr[:, k] @ self._A_r.T + u[:, k] @ self._B_r.T
        xt = self.predict_targets(x0)
        diff = xr[:, None, :, 0:2] - xt[None, :, :, 0:2]          # (nR, nT, N+1, 2)
        d = (diff @ self._dirs_d.T).max(axis=-1).transpose(2, 0, 1)   # (N+1, nR, nT)
        d = np.maximum(d, 0.0)
        b = (d <= p.r1_model).astype(float)
        if p.centring:
            b = self._cheapest_b(d, b)
        s = (b.sum(axis=1) == 0).astype(float)                    # (N+1, nT)
        h = s[:, None, :] * d
        x = np.zeros(self.milp.num_cols)
        cf = self.cftoc
        x[cf.x_idx] = np.concatenate([xr.transpose(1, 0, 2).reshape(N + 1, -1),
                                      xt.transpose(1, 0, 2).reshape(N + 1, -1)], axis=1)
        x[cf.u_idx] = u.transpose(1, 0, 2).reshape(N, -1)
        x[self._b_cols] = b.reshape(N + 1, -1)
        x[self._s_cols] = s
        x[self._d_cols] = d.reshape(N + 1, -1)
        x[self._h_cols] = h.reshape(N + 1, -1)
        if p.centring:
            x[self._g_cols] = (b * d).reshape(N + 1, -1)
        # The only epigraph variables are those of |u| (19a), in u's own order.
        x[cf.epigraph_idx] = np.abs(x[cf.u_idx]).ravel()
        lo, hi = self.milp.col_lower.copy(), self.milp.col_upper.copy()
        idx, wlo, whi = self.state_bounds(robots, targets)
        lo[idx], hi[idx] = wlo, whi
        act = self.milp.A @ x
        scale = 1.0 + np.abs(x).max()
        worst = max(np.max(self.milp.row_lower - act, initial=0.0),
                    np.max(act - self.milp.row_upper, initial=0.0),
                    np.max(lo - x, initial=0.0), np.max(x - hi, initial=0.0))
        return x if worst <= tol * scale else None

    def _cheapest_b(self, d: np.ndarray, in_range: np.ndarray) -> np.ndarray:
        """The ``b`` of least cost (18) with centring for distances ``d`` (N+1, n_R, n_T).

        Per stage and target: ``b = 1`` only for the nearest robot in range (``in_range``),
        and only if its centring cost ``q_center w_k d`` is below leaving the target
        unobserved, ``q_delta + q_z sum_r d``; otherwise all ``b = 0``.
        """
        p = self.params
        d_in = np.where(in_range > 0.5, d, np.inf)
        near = d_in.argmin(axis=1)                                 # (N+1, nT)
        d_near = d_in.min(axis=1)
        found = np.isfinite(d_near)
        cost_obs = p.q_center * self._g_weights[:, None] * np.where(found, d_near, 0.0)
        keep = found & (cost_obs < p.q_delta + p.q_z * d.sum(axis=1))
        b = np.zeros_like(d)
        kk, tt = np.nonzero(keep)
        b[kk, near[kk, tt], tt] = 1.0
        return b

    def shifted_start(self, robots: np.ndarray, targets: np.ndarray,
                      previous_inputs: np.ndarray) -> np.ndarray | None:
        """MIP start from the previous call's ``(n_R, N, 2)`` plan shifted by one step.

        The last input is repeated as zero; see :meth:`solution_from_inputs`.
        """
        prev = np.asarray(previous_inputs, dtype=float)
        shifted = np.concatenate([prev[:, 1:], np.zeros_like(prev[:, :1])], axis=1)
        return self.solution_from_inputs(robots, targets, shifted)

    def known_optimum(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray | None:
        """An optimal vector found without a solve, or None.

        If coasting (``u = 0``) keeps every robot feasible and every target within ``R1`` of
        some robot at every ``k``, the plan's cost (18) is 0, a lower bound of every plan
        (all terms are nonnegative), so it is optimal.  Never with a centring cost (an
        observed target costs its distance there).
        """
        if self.params.centring:
            return None
        zero = np.zeros((self.n_robots, self.horizon, 2))
        x = self.solution_from_inputs(robots, targets, zero)
        if x is None or np.any(x[self._s_cols] > 0.5) or np.any(x[self.cftoc.u_idx] != 0.0):
            return None
        return x

    # ------------------------------------------------------------------ checks
    def polygon_distances(self, plan: CmommtPlan) -> np.ndarray:
        """``(N+1, n_R, n_T)`` smallest ``d`` satisfying (8) for the plan's positions."""
        diff = plan.robot_states[:, None, :, 0:2] - plan.target_states[None, :, :, 0:2]
        proj = diff @ self._dirs_d.T  # (nR, nT, N+1, n_d)
        return proj.max(axis=-1).transpose(2, 0, 1)

    def evaluate_cost(self, plan: CmommtPlan, *, from_states: bool = True,
                      range_tol: float | None = None) -> float:
        """Cost (18) of a plan, recomputed from the equations rather than from ``c @ x``.

        Parameters
        ----------
        plan : CmommtPlan
        from_states : bool
            True: derive ``d`` (8), ``b`` (9), ``s`` (11) and ``h`` (13) from the planned
            positions alone, the values the minimisation drives them to.  False: sum (18)
            over the plan's own ``s``, ``h`` and ``u``.
        range_tol : float, optional
            Slack on ``d <= R1`` when deriving ``b``; the solver's integrality tolerance
            (1e-6) times the big-M of (10) by default, since that is how far a reported
            ``b = 1`` may stretch ``d``.
        """
        p = self.params
        g: np.ndarray | None = None
        if from_states:
            tol = 1e-6 * (self.big_m.m_obs + 1.0) if range_tol is None else range_tol
            d = self.polygon_distances(plan)
            in_range = d <= p.r1_model + tol                   # (N+1, nR, nT)
            if p.centring:  # the binaries the minimisation picks for these positions
                b = self._cheapest_b(d, in_range.astype(float))
                observed = b.any(axis=1)
                g = b * d
            else:
                observed = in_range.any(axis=1)                # (N+1, nT)
            s = (~observed).astype(float)
            h = s[:, None, :] * d
        else:
            s, h, g = plan.s, plan.h, plan.g
        cost = float(p.q_delta * s.sum() + p.q_z * h.sum() + p.q_u * np.abs(plan.inputs).sum())
        if p.centring:
            if g is None:
                raise ValueError("the plan has no centring variables g, but the model has")
            cost += float(p.q_center * (self._g_weights[:, None, None] * g).sum())
        return cost

    def check_feasible(self, plan: CmommtPlan, tol: float = 1e-6,
                       robots: np.ndarray | None = None,
                       targets: np.ndarray | None = None) -> FeasibilityReport:
        """Check eqs. (2)-(14) directly on the plan's arrays.

        Violations of rows measured in length or speed units are divided by
        ``big_m.d_max`` (so ``tol`` is relative to the model's length scale, which covers the
        big-M slack an integrality tolerance allows); dimensionless rows (12) and
        binarity are absolute.  When ``robots``/``targets`` are given, ``x(0)`` is checked
        against them (after the same projection as :meth:`initial_state`).
        """
        p, bm = self.params, self.big_m
        L = bm.d_max
        N = self.horizon
        xr, xt, u = plan.robot_states, plan.target_states, plan.inputs
        b, s, d, h = plan.b, plan.s, plan.d, plan.h
        v: dict[str, float] = {}

        def worst(x: np.ndarray) -> float:
            return float(np.max(x, initial=0.0))

        Ar, Br = double_integrator(p.dt)
        At = target_prediction(p.dt, p.rho)
        pred_r = xr[:, :-1] @ Ar.T + u @ Br.T
        v["(2) robot dynamics"] = worst(np.abs(xr[:, 1:] - pred_r)) / L
        v["(3) target prediction"] = worst(np.abs(xt[:, 1:] - xt[:, :-1] @ At.T)) / L
        if robots is not None or targets is not None:
            if robots is None or targets is None:
                raise ValueError("give both robots and targets to check x(0), or neither")
            x0 = self.initial_state(robots, targets)
            got = np.concatenate([xr[:, 0].ravel(), xt[:, 0].ravel()])
            v["x(0) = measurement"] = worst(np.abs(got - x0)) / L
        ws = polygon_directions(p.n_s)
        v["(4) work area (robots, k>=1)"] = worst(xr[:, 1:, 0:2] @ ws.T - p.work_radius) / L
        v["(6) robot position bounds"] = worst(np.abs(xr[:, 1:, 0:2]) - bm.robot_radius) / L
        v["(6) robot velocity bounds"] = worst(np.abs(xr[:, 1:, 2:4]) - p.v_max) / L
        if p.velocity_constraint == "polygon":
            wv = polygon_directions(p.n_v)
            v["speed polygon"] = worst(xr[:, 1:, 2:4] @ wv.T
                                       - p.v_max * math.cos(math.pi / p.n_v)) / L
        v["(7) input bounds"] = worst(np.abs(u) - p.u_max) / L
        dmin = self.polygon_distances(plan)
        v["(8) distances"] = worst(dmin - d) / L
        v["(10) observation"] = worst(d - p.r1_model - bm.m_obs * (1.0 - b)) / L
        sb = b.sum(axis=1)  # (N+1, nT)
        v["(12) s upper"] = worst(1.0 - sb - s)
        m_low = 1.0 - self.n_robots
        v["(12) s lower"] = worst(p.epsilon + (m_low - p.epsilon) * (1.0 - s) - (1.0 - sb))
        S = s[:, None, :]
        v["(14) h <= M s"] = worst(h - bm.d_max * S) / L
        v["(14) h <= d"] = worst(h - d) / L
        v["(14) h >= d - M(1-s)"] = worst(d - bm.d_max * (1.0 - S) - h) / L
        v["h >= 0, d <= d_max"] = max(worst(-h), worst(d - bm.d_max), worst(-d)) / L
        if p.centring:
            if plan.g is None:
                raise ValueError("the plan has no centring variables g, but the model has")
            g = plan.g
            v["centring g >= d - M(1-b)"] = worst(d - bm.d_max * (1.0 - b) - g) / L
            v["centring g >= 0"] = worst(-g) / L
        bins = np.concatenate([b.ravel(), s.ravel()])
        v["binarity"] = max(worst(np.abs(bins - np.round(bins))), worst(-bins), worst(bins - 1))
        if xr.shape[1] != N + 1:
            raise ValueError(f"plan has {xr.shape[1]} stages, expected {N + 1}")
        return FeasibilityReport(violations=MappingProxyType(v), tol=float(tol))


# --------------------------------------------------------------------------- cache
CacheKey = tuple[int, int, int, CmommtModelParams]


@dataclass
class _Entry:
    model: CmommtMILPModel
    session: Any = None


@dataclass
class ModelCache:
    """Models and live solver sessions keyed by ``(n_R, n_T, N, params)``.

    The seed sets up one MLD model per subsystem size offline (Section 4); here each is built
    on first use and then reused, with its backend session, by every later call.

    Parameters
    ----------
    backend : str
        Name for :func:`cmommt.solvers.get_backend`.
    options : SolverOptions, optional
        Options of every session; ``SolverOptions()`` by default.

    Attributes
    ----------
    build_count : int
        Models built so far (a reuse does not count).
    session_count : int
        Backend sessions created so far.
    """

    backend: str = "highs"
    options: SolverOptions | None = None
    build_count: int = 0
    session_count: int = 0
    _entries: dict[CacheKey, _Entry] = field(default_factory=dict, repr=False)

    def _entry(self, n_robots: int, n_targets: int, horizon: int,
               params: CmommtModelParams | None) -> _Entry:
        params = CmommtModelParams() if params is None else params
        key = (int(n_robots), int(n_targets), int(horizon), params)
        entry = self._entries.get(key)
        if entry is None:
            entry = _Entry(CmommtMILPModel(n_robots, n_targets, horizon, params))
            self._entries[key] = entry
            self.build_count += 1
        return entry

    def model(self, n_robots: int, n_targets: int, horizon: int,
              params: CmommtModelParams | None = None) -> CmommtMILPModel:
        """The model of that size, built on first request."""
        return self._entry(n_robots, n_targets, horizon, params).model

    def session(self, n_robots: int, n_targets: int, horizon: int,
                params: CmommtModelParams | None = None) -> tuple[CmommtMILPModel, Any]:
        """``(model, live backend session)``, both created on first request."""
        entry = self._entry(n_robots, n_targets, horizon, params)
        if entry.session is None:
            from cmommt.solvers import SolverOptions, get_backend

            opts = SolverOptions() if self.options is None else self.options
            entry.session = get_backend(self.backend)(entry.model.milp, opts)
            self.session_count += 1
        return entry.model, entry.session

    def solve(self, robots: np.ndarray, targets: np.ndarray, horizon: int,
              params: CmommtModelParams | None = None,
              mip_start: np.ndarray | None = None) -> tuple[CmommtPlan | None, SolveResult]:
        """Plan for the measured states with the cached model of their size."""
        robots = np.asarray(robots, dtype=float)
        targets = np.asarray(targets, dtype=float)
        if robots.ndim != 2 or targets.ndim != 2:
            raise ValueError("robots and targets must be (n, 4) arrays")
        model, session = self.session(robots.shape[0], targets.shape[0], horizon, params)
        return model.solve(session, robots, targets, mip_start=mip_start)

    def __len__(self) -> int:
        return len(self._entries)
