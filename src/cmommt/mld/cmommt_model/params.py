"""Parameters and big-M constants of the CMOMMT MLD model (see :mod:`cmommt.mld.cmommt_model`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from cmommt.errors import ConfigError
from cmommt.sim.dynamics import damped_steps
from cmommt.validation import check_bool_fields, check_int, check_real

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
def check_input_blocks(blocks: object) -> tuple[int, ...] | None:
    """``blocks`` as a tuple of block lengths >= 1, or None; ConfigError otherwise."""
    if blocks is None:
        return None
    if isinstance(blocks, (str, bytes)) or not hasattr(blocks, "__iter__"):
        raise ConfigError("input_blocks", f"must be a list of block lengths (integers "
                          f">= 1), got {blocks!r}")
    out = tuple(blocks)
    if not out:
        raise ConfigError("input_blocks", "must hold at least one block length, got []")
    for b in out:
        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or b < 1:
            raise ConfigError("input_blocks", f"block lengths must be integers >= 1, "
                              f"got {list(out)!r}")
    return tuple(int(b) for b in out)


#: Largest polygon order of n_s, n_d, n_v: each adds rows per pair and stage, and 1024
#: already approximates a circle to 5e-6 (the controllers use the same cap).
MAX_POLYGON_SIDES = 1024
#: Largest length, speed, acceleration and cost weight of the model [length units, /s,
#: /s^2]: the work radius's cap in :class:`cmommt.config.Scenario`.  Big-M constants and
#: bounds are sums and products of these; larger values reach the backends' "infinite"
#: thresholds (HiGHS rejects a model whose coefficients reach 1e15) and fail the build.
MAX_MAGNITUDE = 1e9
#: Largest control period [s], as :class:`cmommt.config.Scenario` allows.
MAX_DT = 3600.0


@dataclass(frozen=True)
class CmommtModelParams:
    """Parameters of the CMOMMT MLD model (eqs. (2)-(18)); defaults follow the seed.

    What the model means: its dynamics, limits, cost and cooperation terms.  How it is
    written for the solver (the exact speed-ups) is a
    :class:`~cmommt.mld.cmommt_model.formulation.Formulation`, set apart.  Hashable, so
    it can key the model bank.  Every field is validated in ``__post_init__`` and raises :class:`~cmommt.errors.ConfigError` naming the field.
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

    # ---- cooperative planning (see cmommt.mld.cmommt_model.coop); off = the seed's model.
    target_weights: bool = False
    """Weigh each target's terms (15) and (16) per step with weights >= 0 written
    into the objective at every call (``Planner.plan(..., weights=...)``; all ones when a
    call gives none): a pair ``(t, k)`` of weight 0 brings no reward.  With canonical
    ``s``/``h`` the decoded plan's ``objective`` is the unweighted (18)."""
    input_blocks: tuple[int, ...] | None = None
    """Move blocking: lengths [steps] of consecutive blocks over which the input is held
    constant; they must sum to the horizon.  ``None``: one input per step (the seed)."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        check_bool_fields(self)
        set_(self, "input_blocks", check_input_blocks(self.input_blocks))
        set_(self, "dt", check_real("dt", self.dt, 0.0, MAX_DT))
        set_(self, "rho", check_real("rho", self.rho, 0.0, 1.0))
        for name in ("observation_range", "work_radius", "u_max", "v_max"):
            set_(self, name, check_real(name, getattr(self, name), 0.0, MAX_MAGNITUDE))
        set_(self, "n_s", check_int("n_s", self.n_s, 3, MAX_POLYGON_SIDES))
        set_(self, "n_d", check_int("n_d", self.n_d, 3, MAX_POLYGON_SIDES))
        set_(self, "n_v", check_int("n_v", self.n_v, 3, MAX_POLYGON_SIDES))
        if self.velocity_constraint not in ("box", "polygon"):
            raise ConfigError("velocity_constraint",
                              f"must be 'box' or 'polygon', got {self.velocity_constraint!r}")
        for name in ("q_delta", "q_z", "q_u", "q_center"):
            set_(self, name, check_real(name, getattr(self, name), 0.0, MAX_MAGNITUDE,
                                        lo_open=False))
        if self.center_weighting not in ("uniform", "terminal", "linear"):
            raise ConfigError("center_weighting", "must be 'uniform', 'terminal' or 'linear', "
                              f"got {self.center_weighting!r}")
        set_(self, "epsilon", check_real("epsilon", self.epsilon, 0.0, 1.0))
        for name in ("observation_range_model", "target_speed_bound"):
            value = getattr(self, name)
            if value is not None:
                set_(self, name, check_real(name, value, 0.0, MAX_MAGNITUDE))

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
        travel = params.target_speed * params.dt * damped_steps(params.rho, horizon)
        r_t = r_poly + travel
        d_max = 2.0 * r_t
        return cls(robot_radius=r_poly, target_radius=r_t, d_max=d_max,
                   m_obs=max(d_max - params.r1_model, 0.0))
