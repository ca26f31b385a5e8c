"""Cooperative decentralized MPC (``mpc-coop``): own inputs only, plans exchanged within R3.

Each robot solves a MILP of the CMOMMT model with **one robot, itself**: its own inputs are
the only decisions.  Teammates enter as data, through the messages they broadcast:

* every step each robot broadcasts a :class:`PlanMessage` (its planned positions over the
  horizon, the targets its plan counts as observed at each step, and the targets it
  knows or remembers with their last sighting);
* a message reaches only the teammates within ``message_range`` (at most the scenario's
  R3) of the sender **at the time of sending**, as the knowledge rule lets robots within
  R3 share what they observe;
* a target that a teammate's plan already observes at a step brings no reward at that
  step (its weight in the receiver's MILP is ``coverage_weight``, 0 by default), so the
  robots divide the targets among themselves; when two plans claim the same target at the
  same step, the robot of lower priority (higher index) yields (``tie_rule``).

Update schemes (``update``): ``"simultaneous"`` (every robot plans at once on the
messages of the previous step, shifted by one step; one broadcast per robot and step) or
``"sequential"`` (robots plan in order of priority within a step; each uses this step's
messages of the higher-priority teammates within range now and the previous step's of
the others).  ``docs/mpc_coop.md`` gives the measured choice of every default.

A robot whose model would hold no target searches (``search``): towards the predicted
position of the nearest target it knows of (own memory, teammates' messages) that no
plan observes at the end of the horizon, else after the teammate observing the most
targets, else by random movement.

The MILP, the model bank and its sessions, the real-time budget with its fallbacks, the
roles and the per-call solver statistics are those of :mod:`cmommt.controllers.mpc`
(reused by subclassing), with the model options of ``mpc`` plus per-call target weights
(:class:`~cmommt.mld.cmommt_model.TargetWeights`).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.base import register_controller
from cmommt.controllers.baselines import velocity_tracking
from cmommt.controllers.mpc import DecentralizedMPC, ImprovedMPCParams, MPCRobot
from cmommt.errors import ConfigError
from cmommt.mld.cmommt_model import CmommtModelParams, TargetWeights
from cmommt.planning import Planner, PlanOutcome
from cmommt.sim.interface import Decision, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.solvers import SolverOptions, Status
from cmommt.validation import check_choice, check_int, check_real

__all__ = ["FAST_SOLVER_OPTIONS", "CoopMPC", "CoopMPCParams", "CoopRobot", "ModelData",
           "PlanMessage", "SEARCH_MODES", "TIE_RULES", "UPDATE_SCHEMES", "best_group"]

#: Update schemes, see :attr:`CoopMPCParams.update`.
UPDATE_SCHEMES = ("simultaneous", "sequential")
#: Rules for two plans claiming one target at one step, see :attr:`CoopMPCParams.tie_rule`.
TIE_RULES = ("priority", "nearest", "none")
#: What a robot with no target in its model does, see :attr:`CoopMPCParams.search`.
SEARCH_MODES = ("seek", "follow", "random")
#: Backend options used when ``solver_options`` is None: speed only, the optimum stays.
#: HiGHS spends most of a hard single-robot call in primal heuristics that rarely pay.
FAST_SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "highs": {"mip_heuristic_effort": 0.0, "mip_heuristic_run_feasibility_jump": False,
              "mip_allow_restart": False},
}


# --------------------------------------------------------------------------- messages
@dataclass(frozen=True, eq=False)
class PlanMessage(Message):
    """What one robot broadcasts at the end of one step (every array is a copy).

    The network (:mod:`cmommt.sim.network`) delivers it; its ``reach`` is
    ``message_range``.

    Attributes
    ----------
    sender : int
        The robot's index (also its priority: lower index, higher priority).
    step : int
        Step ``t`` of the plan's ``k = 0``.
    positions : (N+1, 2) array
        Planned positions at ``t + k``, ``k = 0..N`` (a robot without a plan sends its
        constant-velocity extrapolation).
    claim_ids : (m,) int array
        Global ids of the targets the plan counts as observed at some step.
    claims : (N+1, m) bool array
        ``claims[k, j]``: the plan counts ``claim_ids[j]`` as observed at ``t + k`` (only
        where the pair was worth something to the sender, i.e. not already covered).
    target_ids : (q,) int array
        Targets the sender knows first-hand: its view and its own memory of lost ones.
    target_states : (q, 4) array
        Their states at ``t`` (dead-reckoned for remembered ones).
    target_seen : (q,) int array
        Step of the sender's last sighting of each.
    group_ids : (g,) int array
        Global ids of the targets of the sender's group (``group_steps > 0``; empty
        otherwise).
    """

    positions: np.ndarray
    claim_ids: np.ndarray
    claims: np.ndarray
    target_ids: np.ndarray
    target_states: np.ndarray
    target_seen: np.ndarray
    group_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def positions_at(self, step: int, horizon: int) -> np.ndarray:
        """``(N+1, 2)`` planned positions at ``step + k``; beyond the plan, its last one."""
        k = np.minimum(np.arange(horizon + 1) + (step - self.step), self.positions.shape[0] - 1)
        return self.positions[k]

    def claims_at(self, ids: np.ndarray, step: int, horizon: int, persist: bool) -> np.ndarray:
        """``(N+1, len(ids))`` bool: the sender's plan observes ``ids[j]`` at ``step + k``.

        Steps beyond the sender's horizon repeat its last planned step when ``persist``
        (a target held at the end of a plan is assumed held on), else are unclaimed.
        """
        out = np.zeros((horizon + 1, len(ids)), dtype=bool)
        if self.claim_ids.size == 0 or len(ids) == 0:
            return out
        n_own = self.claims.shape[0] - 1
        k = np.arange(horizon + 1) + (step - self.step)
        col = _columns(self.claim_ids, np.asarray(ids))
        hit = col >= 0
        claimed = self.claims[np.minimum(k, n_own)][:, col[hit]]
        if not persist:
            claimed &= (k <= n_own)[:, None]
        out[:, hit] = claimed
        return out


def _columns(keys: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``(len(ids),)`` position of each id in ``keys`` (its last one), -1 where absent."""
    if len(keys) == 0:
        return np.full(len(ids), -1, dtype=int)
    order = np.argsort(keys, kind="stable")
    ordered = np.asarray(keys)[order]
    pos = np.searchsorted(ordered, ids, side="right") - 1
    found = pos >= 0
    found[found] = ordered[pos[found]] == ids[found]
    return np.where(found, order[np.maximum(pos, 0)], -1)


# --------------------------------------------------------------------------- parameters
def _coop_model() -> CmommtModelParams:
    return CmommtModelParams(velocity_constraint="polygon", q_center=1e-4,
                             center_weighting="terminal", target_weights=True,
                             fixed_targets=True, reach_bounds=True, continuous_s=True,
                             drop_nonbinding_rows=True)  # the EXACT_SPEEDUPS


@dataclass(frozen=True)
class CoopMPCParams(ImprovedMPCParams):
    """Parameters of ``mpc-coop`` (the fields of ``mpc`` plus the cooperation's own).

    ``n_robots_max`` is 1 (own inputs only) and ``model.target_weights`` is on; the
    screens that chose each default are in ``docs/mpc_coop.md``.
    """

    n_robots_max: int = 1
    """Robots per MILP: 1 (the robot itself; teammates are data, not decisions)."""
    lp_first: bool = True
    """As for ``mpc`` (an LP at the guessed observations, certified optimal, skips most
    MILP solves); on here: the same A on the tuning seeds at about 0.85x the time."""
    drop_bound: bool = True
    """As for ``mpc``; on here: about 0.9x the time at the same A (``docs/mpc_coop.md``,
    "A second certificate: the drop bound")."""
    model: CmommtModelParams = field(default_factory=_coop_model)
    """Model options: those of ``mpc`` plus per-call target weights (required)."""
    ignore_rule: bool = False
    """The seed's ignore rule on top of the coverage (targets in own R1 closer to a
    teammate are dropped); the plan exchange replaces it."""
    update: str = "simultaneous"
    """One of :data:`UPDATE_SCHEMES` (module docstring)."""
    tie_rule: str = "nearest"
    """``"priority"``: a target claimed at one step by two plans stays with the robot of
    higher priority (lower index); the other yields.  ``"nearest"``: a teammate's claim
    at a step counts only if its planned position is nearer to the target's prediction
    than the robot's own last plan (ties: priority), so targets pass to the robot best
    placed.  ``"none"``: every claim counts, so both robots may drop the target."""
    message_range: float | None = None
    """[units] Range of a message; ``None`` = the scenario's R3 (at most R3)."""
    coverage_weight: float = 0.0
    """Weight in [0, 1] of a (target, step) a teammate's plan already observes (0: no
    reward; 1: coverage ignored)."""
    plan_shared: bool = False
    """Reported targets may enter the MILP (else they only guide the search of a robot
    with nothing to plan for)."""
    pull_covered: bool = True
    """Keep the distance term (16) of a target that a teammate's plan covers at some
    step (at the steps it does not cover); off: such a target brings only its count (15)
    at uncovered steps, so it does not drag the robot away from what it holds."""
    persist: bool = True
    """A teammate's claim at the end of its plan is assumed to hold one step further (the
    receiver's last step, which the shifted plan does not reach)."""
    share_targets: bool = True
    """Targets reported in teammates' messages (their view and memory) join the
    robot's own candidates when they are fresher than what it knows itself."""
    goal_weight: float = 0.0
    """[multiple of ``q_z``] Terminal pull: the plan is charged ``goal_weight q_z`` times
    its end point's distance to the predicted position of the nearest known target that
    no plan observes and that is not in the model (0: off)."""
    search: str = "seek"
    """One of :data:`SEARCH_MODES`: what a robot with no target in its model does."""
    seek_held: bool = True
    """``"seek"`` with no free target: head for the held target whose holder's plan ends
    farthest from it (a likely handover), before following a teammate."""
    search_memory_steps: int = 60
    """[steps] Age up to which a remembered or reported target is sought by ``"seek"``."""
    reuse_steps: int = 4
    """[steps] Event-triggered replanning: for at most this many steps after a solve, the
    robot applies the rest of that plan instead of solving again, as long as the model's
    targets and weights are those of the plan (shifted) and every target is within
    ``reuse_tolerance`` of where the plan predicted it.  0: solve at every step."""
    sticky: bool = False
    """Commitment: the targets of the robot's last solved model are kept in the model
    before any other (while they stay usable), instead of the closest ones."""
    solver_options: dict[str, Any] | None = None
    """Raw options of the MILP backend (``SolverOptions.extra``); ``None`` = with
    ``solver_tuning`` those of :data:`FAST_SOLVER_OPTIONS` for the backend (HiGHS: its
    primal heuristics, the feasibility jump and restarts off, which keep the optimum and
    cut the slowest calls several-fold; these are mpc-coop's tuned settings), without it
    the backend's own defaults; ``{}`` = the backend's own defaults."""
    reuse_tolerance: float = 30.0
    """[units] Largest deviation of a target from the plan's prediction that reuses it."""
    group_steps: int = 30
    """[steps] Lookahead ``L`` of the group choice (:func:`best_group`): the model's
    targets are chosen as the group a disc of the model's R1 can hold longest over the
    next ``L`` steps (straight-line predictions, the robot's time to get there counted;
    teammates' targets left out as ``group_covered`` and ``group_yield`` say), members
    first, then the closest.
    0: the closest targets (no group)."""
    group_other_weight: float = 0.3
    """Weight in [0, 1] of both terms (15), (16) of a model target outside the group
    (``group_steps > 0`` only): below 1, the plan gives up such a target first."""
    group_covered: bool = True
    """Targets that a teammate's plan observes at the end of its horizon are left out of
    the group choice; off: only ``group_yield`` leaves teammates' targets out."""
    merge_radius: float = 0.0
    """[units] Targets whose predicted positions stay within this distance of a model
    target's over the whole horizon join it as one model target (their mean state, the
    sum of their weights), so a dense cluster takes one of the ``n_targets_max`` slots;
    a plan that observes it claims each member.  0: one model target per target."""
    group_reports: bool = False
    """Targets known only from teammates' reports may be members of the group (they
    still stay out of the MILP unless ``plan_shared``): with ``group_goal_weight`` the
    robot may leave what it holds for a larger group a teammate reports."""
    claim_radius: float = 0.0
    """[fraction of the model's R1] A message claims, besides the model's observed
    targets, every target the robot knows first-hand whose prediction lies within this
    fraction of R1 of its planned position at a step no teammate covers: a robot sitting
    on a cluster larger than its model claims its core, so a second robot does not stay
    for the rest.  0: off (only the model's targets)."""
    keep_reports: bool = False
    """Each robot keeps the last report of every target from teammates' messages (as
    the message gave it: step, state, last sighting) and dead-reckons it while the
    sighting is at most ``max(memory_steps, search_memory_steps)`` steps old, also after
    the sender is out of range; off: only this step's inbox counts (``share_targets``
    only)."""
    group_goal_weight: float = 0.0
    """[multiple of ``q_z``] Terminal term towards the group (``group_steps > 0``): a
    model row at the members' mean state (position and velocity) that counts nothing and
    is charged ``group_goal_weight q_z`` times its distance at the last step (or the
    centring cost, if cheaper, within R1): the plan ends where the group can be held,
    not only where its members are observed now.  0: off."""
    group_yield: bool = False
    """The targets of the groups that higher-priority teammates broadcast (messages
    received this step) are left out of the robot's own group choice, so the groups are
    chosen greedily in priority order (``group_steps > 0`` only)."""
    group_keep: float = 0.0
    """Commitment of the group choice, in [0, 1]: the robot keeps last step's group (its
    members it still knows, their disc) while that disc's value is at least
    ``group_keep`` times the best disc's, so it leaves a group only for a clearly better
    one.  0: off (the best disc at every step)."""
    group_assign: bool = False
    """The group comes from a greedy assignment of discs to the robot and the teammates
    whose messages it has (at their planned positions, over every target it knows of,
    own or reported, teammates' targets included): the most valuable (robot, disc) first,
    its members taken out, until the robot itself is assigned; its members it may plan
    for are its group (else the choice without teammates).  Off: each robot chooses
    its own best disc among the targets no teammate's plan holds (``group_covered``)."""
    release_others: bool = False
    """A teammate's claim covers only the targets of its group (when it broadcasts one):
    the targets its plan holds outside its group, the first it gives up, stay worth
    their full weight to the robot, which may take them over before they are lost (the
    tie rule then decides who keeps them).  Off: every claim covers."""
    group_discount: float = 1.0
    """Weight factor in (0, 1] per step ahead of a (target, step) pair in the group's
    value (:func:`best_group`): below 1, pairs soon count more than pairs late, when
    the straight-line predictions are less sure.  1: every step counts the same."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_robots_max != 1:
            raise ConfigError("n_robots_max", f"must be 1 for mpc-coop (own inputs only), "
                              f"got {self.n_robots_max!r}")
        if not self.model.target_weights:
            raise ConfigError("model.target_weights", "must be true for mpc-coop (the "
                              "division of labour is written as per-call weights)")
        blocks = self.model.input_blocks
        if blocks is not None and sum(blocks) != self.horizon:
            raise ConfigError("model.input_blocks", f"must sum to the horizon "
                              f"(horizon = {self.horizon}), got {list(blocks)!r} "
                              f"(sum {sum(blocks)})")
        check_choice("update", self.update, UPDATE_SCHEMES)
        check_choice("tie_rule", self.tie_rule, TIE_RULES)
        check_choice("search", self.search, SEARCH_MODES)
        if self.message_range is not None:
            check_real("message_range", self.message_range, 0.0)
        check_real("coverage_weight", self.coverage_weight, 0.0, 1.0, lo_open=False)
        check_real("goal_weight", self.goal_weight, 0.0, 1e6, lo_open=False)
        check_int("search_memory_steps", self.search_memory_steps, 0, 1_000_000)
        check_int("reuse_steps", self.reuse_steps, 0, self.horizon - 1)
        if self.solver_options is not None:
            if not isinstance(self.solver_options, Mapping) or \
                    not all(isinstance(k, str) and k for k in self.solver_options):
                raise ConfigError("solver_options", f"must be a table of backend option "
                                  f"names and values, got {self.solver_options!r}")
            object.__setattr__(self, "solver_options", dict(self.solver_options))
        check_real("reuse_tolerance", self.reuse_tolerance, 0.0, lo_open=False)
        check_int("group_steps", self.group_steps, 0, 1000)
        check_real("merge_radius", self.merge_radius, 0.0, lo_open=False)
        check_real("claim_radius", self.claim_radius, 0.0, 1.0, lo_open=False)
        check_real("group_other_weight", self.group_other_weight, 0.0, 1.0, lo_open=False)
        check_real("group_goal_weight", self.group_goal_weight, 0.0, 1e6, lo_open=False)
        check_real("group_keep", self.group_keep, 0.0, 1.0, lo_open=False)
        check_real("group_discount", self.group_discount, 0.0, 1.0)


# --------------------------------------------------------------------------- controller
@dataclass(frozen=True, eq=False)
class Candidates:
    """The targets one robot knows of at one step (own view, memory, messages)."""

    ids: np.ndarray      # (n,) int
    states: np.ndarray   # (n, 4) at the current step
    seen: np.ndarray     # (n,) int step of the last sighting
    in_view: np.ndarray  # (n,) bool
    reported: np.ndarray  # (n,) bool: the freshest sighting is a teammate's report
    n_own: int           # rows of own view + own memory before merging
    own: tuple[np.ndarray, np.ndarray, np.ndarray]  # (ids, states, seen) of view + memory


@dataclass(frozen=True, eq=False)
class ModelData:
    """One robot's MILP data at one step (see :meth:`CoopMPC.model_data`)."""

    candidates: Candidates
    covered: np.ndarray    # (N+1, n_cand) bool: covered by a teammate's plan
    age: np.ndarray        # (n_cand,) steps since the last sighting
    selected: np.ndarray   # (n_sel,) candidate rows of the targets in the model
    goal: int | None       # candidate row of the terminal pull's target
    group: np.ndarray      # (n_cand,) bool: the robot's group (best_group)
    ids: np.ndarray        # (n_rows [+ 1],) model target ids (first member), goal last
    targets: np.ndarray    # (n_rows [+ 1], 4) their states
    weights: TargetWeights  # (N+1, n_rows [+ 1]) per-call weights
    row_of: np.ndarray     # (n_sel,) model row of each selected target (merge_radius)
    member_weights: np.ndarray  # (N+1, n_sel) count weights of the selected targets

    @property
    def n_rows(self) -> int:
        """Model targets, the goal not counted."""
        return int(self.row_of.max()) + 1 if self.row_of.size else 0


@dataclass(frozen=True, eq=False)
class _StoredPlan:
    """A robot's last solved plan with the data it was solved for (for reuse)."""

    step: int
    target_ids: np.ndarray     # (n,) model targets, the terminal goal last if any
    weights: TargetWeights
    targets: np.ndarray        # (n, N+1, 4) predicted target states
    robot: np.ndarray          # (N+1, 4) planned robot states
    inputs: np.ndarray         # (N, 2)
    claims: np.ndarray         # (N+1, n_rows) per model row


def best_group(states: np.ndarray, eligible: np.ndarray, robot: np.ndarray, steps: int,
               radius: float, dt: float, v_max: float, *, discount: float = 1.0,
               keep: np.ndarray | None = None, keep_ratio: float = 1.0
               ) -> tuple[np.ndarray, float]:
    """The targets one disc can hold longest over ``steps`` steps ahead, and its value.

    Candidate discs move at constant velocity: for every pair ``i <= j`` of eligible
    targets, the disc centred between them and moving with their mean velocity; the
    best one is refined once to the mean position and velocity of its members.  A disc's
    value is the number of (target, step) pairs ``k = k_0 .. steps`` with an eligible
    target's straight-line prediction within ``radius`` of the centre, where ``k_0`` is
    the robot's time to reach the disc (closing at ``v_max`` minus the disc's speed, at
    least a quarter of ``v_max``).  Members: the targets inside for at least half of the
    counted steps.

    With ``discount`` below 1 a pair at step ``k`` counts ``discount**k`` (near steps
    first).  With ``keep`` (the previous group), the disc of the eligible ``keep`` members
    (their mean state) replaces the best one while its value is at least ``keep_ratio``
    times the best and it has members (commitment: a group is let go only for a clearly
    better one).

    Parameters
    ----------
    states : (n, 4) array
        Target states (position, velocity) now.
    eligible : (n,) bool array
        Targets that may count (known, not held by a teammate).
    robot : (2,) array
        The robot's position.
    steps, radius, dt, v_max
        Lookahead [steps], disc radius, step length [s], robot speed bound.
    discount : float
        Weight factor per step ahead, in (0, 1].
    keep : (n,) bool array, optional
        The group to keep if it is nearly as good.
    keep_ratio : float
        Share of the best value the kept group must reach.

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
    kk, k = _group_steps(steps, dt)
    sub = states[idx]
    pos, vel = sub[:, 0:2], sub[:, 2:4]
    ii, jj = _pairs(idx.size)
    c0 = 0.5 * (pos[ii] + pos[jj])
    vc = 0.5 * (vel[ii] + vel[jj])
    r2 = radius * radius

    def evaluate(c0: np.ndarray, vc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
        closing = np.maximum(v_max - np.linalg.norm(vc, axis=1), 0.25 * v_max)
        far = np.maximum(np.linalg.norm(c0 - robot, axis=1) - radius, 0.0)
        k0 = np.ceil(far / (closing * dt) - 1e-9)                      # (c,)
        counted = kk >= k0[:, None]                                     # (c, K)
        inside &= counted[:, None, :]
        return inside, counted

    def held(inside: np.ndarray, counted: np.ndarray) -> np.ndarray:
        # Members of one disc: inside for at least half of its counted steps.
        return inside.sum(axis=1) * 2 >= max(int(counted.sum()), 1)

    per_step = discount ** np.arange(steps + 1) if discount < 1.0 else None

    def worth(inside: np.ndarray) -> np.ndarray:
        # Value of each disc: its (target, step) pairs, near steps weighted up if discounted.
        if per_step is None:
            return inside.sum(axis=(1, 2))
        return (inside * per_step).sum(axis=(1, 2))

    inside, counted = evaluate(c0, vc)
    value = worth(inside)
    best = int(np.argmax(value))
    v_best, m_best = float(value[best]), held(inside[best], counted[best])
    if m_best.any():
        in2, cnt2 = evaluate(pos[m_best].mean(axis=0, keepdims=True),
                             vel[m_best].mean(axis=0, keepdims=True))
        v2 = float(worth(in2)[0])
        if v2 > v_best:
            v_best, m_best = v2, held(in2[0], cnt2[0])
    kept = np.zeros(idx.size, dtype=bool) if keep is None else keep[idx]
    if kept.any():
        in3, cnt3 = evaluate(pos[kept].mean(axis=0, keepdims=True),
                             vel[kept].mean(axis=0, keepdims=True))
        v3, m3 = float(worth(in3)[0]), held(in3[0], cnt3[0])
        if m3.any() and v3 >= keep_ratio * v_best:
            v_best, m_best = v3, m3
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


@functools.lru_cache(maxsize=256)
def _travel(rho: float, dt: float, k: int) -> float:
    """``dt sum_{i<k} rho^i``: the distance factor of the prediction (3), cached."""
    return dt * (sum(rho**i for i in range(k)))


def _shift(rows: np.ndarray, k: int) -> np.ndarray:
    """``rows[k:]`` padded to the original length by repeating the last row."""
    return np.concatenate([rows[k:], np.repeat(rows[-1:], k, axis=0)], axis=0)


class CoopRobot(MPCRobot):
    """One robot of ``mpc-coop`` (see the module docstring): its own view, its own memory,
    its own last message and plan, and the messages the network delivered to it."""

    params: CoopMPCParams

    def __init__(self, params: CoopMPCParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator, planner: Planner) -> None:
        super().__init__(params, scenario, robot, rng, planner)
        self._stored: _StoredPlan | None = None
        self._last_group: np.ndarray | None = None  # the last group (target ids)
        # Target id -> (message step, state then, step last seen).
        self._reports: dict[int, tuple[int, np.ndarray, int]] = {}
        self.last_message: PlanMessage | None = None  # its own, not a delivery

    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        plans = [m for m in inbox if isinstance(m, PlanMessage)]
        cmd, msg = self.decide(view, plans, self.last_message)
        self.last_message = msg
        return Decision(cmd, msg)

    # ------------------------------------------------------------------ one robot
    def candidates(self, view: LocalView, inbox: Sequence[PlanMessage]) -> Candidates:
        """Own view, own memory of lost targets and (``share_targets``) teammates' reports.

        Calling this records the view in the robot's memory.  For a target known from
        several sources the freshest sighting wins (own view first).
        """
        p, sc = self.params, self.scenario
        t = view.step
        max_age = max(p.memory_steps, p.search_memory_steps)
        self.targets_memory.record(view)
        lost = self.targets_memory.lost(view, max_age, sc.dt, sc.work_radius)
        ids = [view.target_ids, lost.ids]
        states = [view.targets, lost.states]
        seen = [np.full(view.n_targets, t), lost.seen if lost.seen is not None
                else np.full(lost.ids.size, t)]
        if p.share_targets:
            reports = [(m.step, m.target_ids, m.target_states, m.target_seen) for m in inbox]
            if p.keep_reports:
                reports = self._kept_reports(inbox, t - max_age)
            if reports:  # all messages at once, row by row as one message at a time
                r_step = np.concatenate([np.full(r[1].size, r[0]) for r in reports])
                r_ids = np.concatenate([r[1] for r in reports])
                st = np.concatenate([r[2] for r in reports]).reshape(-1, 4)
                r_seen = np.concatenate([r[3] for r in reports])
                st[:, 0:2] += st[:, 2:4] * ((t - r_step) * sc.dt)[:, None]
                keep = (t - r_seen <= max_age) & (np.hypot(st[:, 0], st[:, 1]) <= sc.work_radius)
                ids.append(r_ids[keep])
                states.append(st[keep])
                seen.append(r_seen[keep])
        all_ids = np.concatenate(ids).astype(int)
        all_states = np.vstack(states).reshape(-1, 4)
        all_seen = np.concatenate(seen).astype(int)
        n_view = view.n_targets
        # Freshest sighting per id; own view (listed first, seen now) wins ties.
        order = np.lexsort((np.arange(all_ids.size), -all_seen, all_ids))
        first = np.ones(order.size, dtype=bool)
        first[1:] = all_ids[order][1:] != all_ids[order][:-1]
        pick = np.sort(order[first])
        n_own = n_view + lost.ids.size
        own = (all_ids[:n_own].copy(), all_states[:n_own].copy(), all_seen[:n_own].copy())
        return Candidates(all_ids[pick], all_states[pick], all_seen[pick], pick < n_view,
                          pick >= n_own, n_own, own)

    def _kept_reports(self, inbox: Sequence[PlanMessage], oldest: int
                      ) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
        """This robot's kept reports after adding ``inbox``: one per target, the freshest
        sighting (ties: the later message), sightings before ``oldest`` forgotten."""
        kept = self._reports
        for m in inbox:
            for tid, st, seen in zip(m.target_ids.tolist(), m.target_states, m.target_seen.tolist()):
                old = kept.get(tid)
                if old is None or (seen, m.step) >= (old[2], old[0]):
                    kept[tid] = (m.step, st.copy(), seen)
        for tid in [k for k, v in kept.items() if v[2] < oldest]:
            del kept[tid]
        return [(step, np.array([tid]), st[None, :], np.array([seen]))
                for tid, (step, st, seen) in sorted(kept.items())]

    def coverage(self, cand: Candidates, view: LocalView, inbox: Sequence[PlanMessage],
                 own: PlanMessage | None) -> np.ndarray:
        """``(N+1, n_cand)`` bool: covered by a teammate's plan, after the tie rule."""
        p, sc = self.params, self.scenario
        N, step, robot, ids = p.horizon, view.step, view.robot, cand.ids
        cov = np.zeros((N + 1, len(ids)), dtype=bool)
        if not inbox or not len(ids):
            return cov
        if p.tie_rule == "priority":
            mine = own.claims_at(ids, step, N, p.persist) if own is not None else cov
        elif p.tie_rule == "nearest":
            # Distances of the candidates' predictions to my last plan (else my drift).
            if own is not None:
                my_pos = own.positions_at(step, N)
            else:
                my_pos = view.state[0:2] + view.state[2:4] * (np.arange(N + 1)[:, None] * sc.dt)
            pred = self._predicted_steps(cand.states, N + 1)
            d_me = np.linalg.norm(pred - my_pos[:, None, :], axis=2)
        for m in inbox:
            c = m.claims_at(ids, step, N, p.persist)
            if p.release_others and m.group_ids.size:
                c &= np.isin(ids, m.group_ids)[None, :]  # the sender lets the rest go first
            if p.tie_rule == "priority" and m.sender > robot:
                c &= ~mine  # a lower-priority teammate's claim on what I hold yields
            elif p.tie_rule == "nearest":
                d_m = np.linalg.norm(pred - m.positions_at(step, N)[:, None, :], axis=2)
                c &= (d_m < d_me) | ((d_m == d_me) & (m.sender < robot))
            cov |= c
        return cov

    def model_data(self, view: LocalView, inbox: Sequence[PlanMessage],
                   own: PlanMessage | None) -> ModelData:
        """What this robot's MILP will hold at this step (records the view in memory)."""
        p, sc = self.params, self.scenario
        N, t = p.horizon, view.step
        cand = self.candidates(view, inbox)
        cov = self.coverage(cand, view, inbox, own)
        weight = np.where(cov, p.coverage_weight, 1.0)
        age = t - cand.seen
        dist = np.linalg.norm(cand.states[:, 0:2] - view.state[0:2], axis=1)
        usable = (weight.max(axis=0, initial=0.0) > 0.0) & (age <= p.memory_steps)
        if not p.plan_shared:
            usable &= ~cand.reported  # reports guide the search only
        if p.ignore_rule and view.n_teammates and cand.ids.size:
            d_m = np.linalg.norm(cand.states[None, :, 0:2] - view.teammates[:, None, 0:2],
                                 axis=2)
            usable &= ~((dist <= sc.observation_range) & (d_m < dist[None, :]).any(axis=0))
        group = np.zeros(cand.ids.size, dtype=bool)
        if p.group_steps > 0 and usable.any():
            eligible = usable.copy()
            if p.group_reports:
                eligible |= cand.reported & (age <= p.memory_steps) & \
                    (weight.max(axis=0, initial=0.0) > 0.0)
            if p.group_covered:
                eligible &= ~cov[-1]
            if p.group_yield:
                for m in inbox:
                    if m.sender < view.robot:
                        eligible &= ~np.isin(cand.ids, m.group_ids)
            group = self.choose_group(view, cand, eligible)
            if p.group_assign and inbox:
                assigned = self._assigned_group(view, cand, age <= p.memory_steps, inbox)
                if (assigned & usable).any():
                    group = assigned & usable
            self._last_group = cand.ids[group]
            if group.any() and p.group_other_weight < 1.0:
                weight = np.where(group[None, :], weight, weight * p.group_other_weight)
                usable &= weight.max(axis=0, initial=0.0) > 0.0
        # Known targets first, then remembered and reported ones; closest first in each
        # (with ``sticky``, the targets of the robot's last model before all others).
        held = np.zeros(cand.ids.size, dtype=bool)
        last = self._stored
        if p.sticky and last is not None:
            held = np.isin(cand.ids, last.target_ids)
        order = np.lexsort((dist, ~cand.in_view, ~held, ~group))
        if p.merge_radius > 0.0:
            sel, row_of = self._merge(cand.states, order[usable[order]])
        else:
            sel = order[usable[order]][: p.n_targets_max]
            row_of = np.arange(sel.size)
        goal = self._goal(cand, cov, sel, age, view)
        w = weight[:, sel]
        count_w, dist_w = w, w.copy()
        if not p.pull_covered:
            # A target a teammate holds at some step is that teammate's to keep or hand
            # over: its distance term (16) would only drag this robot towards it.
            held_by_other = np.asarray(cov[:, sel].any(axis=0), dtype=bool)
            dist_w = np.where(held_by_other[None, :], 0.0, dist_w)
        ids, states = cand.ids[sel], cand.states[sel]
        if p.merge_radius > 0.0 and sel.size:
            n_rows = int(row_of.max()) + 1
            first = np.array([int(np.flatnonzero(row_of == r)[0]) for r in range(n_rows)])
            ids = ids[first]
            states = np.stack([states[row_of == r].mean(axis=0) for r in range(n_rows)])
            count_w = np.stack([count_w[:, row_of == r].sum(axis=1) for r in range(n_rows)], 1)
            dist_w = np.stack([dist_w[:, row_of == r].sum(axis=1) for r in range(n_rows)], 1)
        extra = [] if goal is None else [(cand.ids[goal], cand.states[goal], p.goal_weight)]
        if p.group_goal_weight > 0.0 and group.any() and sel.size:
            # The group's disc: its members' mean state (an id no target has).
            extra.append((-1, cand.states[group].mean(axis=0), p.group_goal_weight))
        for tid, state, wt in extra:
            ids = np.append(ids, tid)
            states = np.vstack([states.reshape(-1, 4), state[None, :]])
            count_w = np.column_stack([count_w, np.zeros(N + 1)])
            pull = np.zeros(N + 1)
            pull[N] = wt
            dist_w = np.column_stack([dist_w, pull])
        return ModelData(cand, cov, age, sel, goal, group, ids, states,
                         TargetWeights(count_w, dist_w), row_of, w)

    def choose_group(self, view: LocalView, cand: Candidates, eligible: np.ndarray
                     ) -> np.ndarray:
        """``(n_cand,)`` bool: the robot's group among the ``eligible`` candidates, by
        :func:`best_group` on the candidates' states (straight-line predictions)."""
        group, _ = self._best_group(cand.states, eligible, view.state[0:2],
                                    **self._group_options(view, cand))
        return group

    def _best_group(self, states: np.ndarray, eligible: np.ndarray, position: np.ndarray,
                    **options: Any) -> tuple[np.ndarray, float]:
        """:func:`best_group` for a robot at ``position`` with this controller's lookahead,
        disc radius (the in-model R1) and the scenario's step and robot speed."""
        sc = self.scenario
        return best_group(states, eligible, position, self.params.group_steps,
                          self.model_params.r1_model, sc.dt, sc.robot_max_speed, **options)

    def _group_options(self, view: LocalView, cand: Candidates) -> dict[str, Any]:
        """Keyword options of :func:`best_group`: ``group_discount`` and, with
        ``group_keep``, the robot's last group (the ids it still knows)."""
        p = self.params
        out: dict[str, Any] = {"discount": p.group_discount}
        last = self._last_group
        if p.group_keep > 0.0 and last is not None and last.size:
            out["keep"], out["keep_ratio"] = np.isin(cand.ids, last), p.group_keep
        return out

    def _assigned_group(self, view: LocalView, cand: Candidates, pool: np.ndarray,
                        inbox: Sequence[PlanMessage]) -> np.ndarray:
        """``group_assign``: this robot's group in a greedy assignment of discs to itself
        and the senders of ``inbox`` (at their planned positions now), over the targets
        of ``pool``: the (robot, disc) of the highest value (:func:`best_group`; ties:
        priority) is assigned first, its members leave the pool, and so on until this
        robot is assigned.  Empty when the pool runs out first."""
        p = self.params
        pos = {view.robot: view.state[0:2]}
        for m in inbox:
            pos[m.sender] = m.positions_at(view.step, p.horizon)[0]
        free = pool.copy()
        best: dict[int, tuple[np.ndarray, float]] = {}
        while free.any():
            for r in sorted(pos):
                if r not in best:
                    best[r] = self._best_group(cand.states, free, pos[r],
                                               discount=p.group_discount)
            r = max(sorted(best), key=lambda j: best[j][1])  # first maximum: priority
            members = best[r][0]
            if r == view.robot:
                return members
            free &= ~members
            del pos[r], best[r]
            # Only a robot whose disc lost members chooses again (a kept value may still
            # count a few steps of a taken non-member: cheap, slightly optimistic).
            best = {j: b for j, b in best.items() if not (b[0] & members).any()}
        return np.zeros(cand.ids.size, dtype=bool)

    def _merge(self, states: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Greedy merge of the usable candidates ``order`` (best first) into at most
        ``n_targets_max`` model targets: a candidate joins the first model target whose
        first member's prediction stays within ``merge_radius`` of its own over the
        horizon, else opens a new one while slots are left (else it is left out).
        Returns the selected candidate rows and the model row of each."""
        p = self.params
        pred = self._predicted_steps(states[order], p.horizon + 1).transpose(1, 0, 2)
        leaders: list[int] = []
        sel: list[int] = []
        row_of: list[int] = []
        r2 = p.merge_radius * p.merge_radius
        for j in range(order.size):
            row = -1
            if leaders:
                gap = pred[leaders] - pred[j][None, :, :]
                near = np.einsum("lkd,lkd->lk", gap, gap).max(axis=1) <= r2
                if near.any():
                    row = int(np.argmax(near))
            if row < 0 and len(leaders) < p.n_targets_max:
                row = len(leaders)
                leaders.append(j)
            if row >= 0:
                sel.append(int(order[j]))
                row_of.append(row)
        return np.array(sel, dtype=int), np.array(row_of, dtype=int)

    def decide(self, view: LocalView, inbox: Sequence[PlanMessage], own: PlanMessage | None
               ) -> tuple[RobotCommand, PlanMessage]:
        """One robot's command and the message it broadcasts."""
        N, t = self.params.horizon, view.step
        data = self.model_data(view, inbox, own)
        cand, n_sel = data.candidates, data.n_rows
        sel_ids = cand.ids[data.selected]
        if n_sel == 0:
            cmd, positions = self._search(view, cand, data.covered, data.age, inbox)
            return cmd, self._message(view, positions, sel_ids, np.zeros((N + 1, 0), bool),
                                      data)
        reused = self._reuse(view, data.ids, data.weights, data.targets)
        if reused is not None:
            return reused[0], self._message(view, reused[1], sel_ids,
                                            self._member_claims(reused[2], data), data)
        outcome = self.planner.plan(view.state[None, :], data.targets, N, self.model_params,
                                    weights=data.weights, lp_first=self.params.lp_first,
                                    drop_bound=self.params.drop_bound)
        cmd = self._command_from(view.robot, t, view.state, outcome, row=0)
        w = data.weights.count[:, :n_sel]
        positions, claims = self._plan_claims(view, outcome, w)
        self._stored = None
        if outcome.plan is not None and outcome.status is Status.OPTIMAL:
            self._stored = _StoredPlan(
                t, data.ids, data.weights, outcome.plan.target_states,
                outcome.plan.robot_states[0], outcome.plan.inputs[0], claims)
        return cmd, self._message(view, positions, sel_ids, self._member_claims(claims, data),
                                  data)

    def _member_claims(self, claims: np.ndarray, data: ModelData) -> np.ndarray:
        """``(N+1, n_sel)`` claims per selected target from the claims per model row (a
        merged row claims the members that are worth something at the step)."""
        if self.params.merge_radius == 0.0:
            return claims
        return claims[:, data.row_of] & (data.member_weights > 0.0)

    def _reuse(self, view: LocalView, ids: np.ndarray, weights: TargetWeights,
               targets: np.ndarray) -> tuple[RobotCommand, np.ndarray, np.ndarray] | None:
        """The stored plan's command, positions and claims if it may be reused now."""
        p = self.params
        old = self._stored
        if old is None or p.reuse_steps == 0:
            return None
        k = view.step - old.step
        n = p.horizon + 1 - k
        if not (1 <= k <= p.reuse_steps) or ids.size != old.target_ids.size \
                or ids[-1:].tolist() != old.target_ids[-1:].tolist() \
                or set(ids.tolist()) != set(old.target_ids.tolist()):
            return None
        # The same targets, perhaps in another order (the goal, if any, stays last).
        perm = np.argsort(old.target_ids, kind="stable")[np.argsort(np.argsort(ids))]
        # The group's terminal row (id -1) is a direction, not a target: its pull moves
        # with the horizon and its state with the members, so it does not block reuse.
        real = ids != -1
        if not np.array_equal(weights.count[:n, real], old.weights.count[k:, perm[real]]) \
                or not np.array_equal(weights.distance[:n, real],
                                      old.weights.distance[k:, perm[real]]):
            return None
        tol = p.reuse_tolerance
        if np.abs(targets[real, 0:2] - old.targets[perm[real], k, 0:2]).max(initial=0.0) > tol \
                or np.abs(view.state - old.robot[k]).max() > 1e-6 * (1.0 + tol):
            return None
        sc = self.scenario
        positions = _shift(old.robot[:, 0:2], k)
        positions[n:] = old.robot[-1, 0:2] + old.robot[-1, 2:4] * \
            (np.arange(1, k + 1)[:, None] * sc.dt)
        n_sel = old.claims.shape[1]
        claims = _shift(old.claims, k)[:, perm[:n_sel]]
        if not p.persist:
            claims[n:] = False
        return RobotCommand(accel=old.inputs[k].copy(), role="reuse"), positions, claims

    # ------------------------------------------------------------------ pieces
    def _goal(self, cand: Candidates, cov: np.ndarray, sel: np.ndarray, age: np.ndarray,
              view: LocalView) -> int | None:
        """Candidate index of the terminal pull's target, or None."""
        p = self.params
        if p.goal_weight <= 0.0 or sel.size == 0:
            return None
        free = ~cov[-1] & (age <= p.search_memory_steps)
        free[sel] = False
        if not free.any():
            return None
        pred = self._predicted(cand.states, p.horizon)
        d = np.linalg.norm(pred - view.state[0:2], axis=1)
        d[~free] = np.inf
        return int(np.argmin(d))

    def _predicted(self, states: np.ndarray, k: int) -> np.ndarray:
        """Positions ``k`` steps ahead under the model's damped prediction (3)."""
        return states[:, 0:2] + states[:, 2:4] * _travel(self.model_params.rho,
                                                         self.scenario.dt, k)

    def _predicted_steps(self, states: np.ndarray, n: int) -> np.ndarray:
        """``(n, len(states), 2)``: :meth:`_predicted` for ``k = 0..n-1`` at once."""
        rho, dt = self.model_params.rho, self.scenario.dt
        travel = np.array([_travel(rho, dt, k) for k in range(n)])
        return states[None, :, 0:2] + states[None, :, 2:4] * travel[:, None, None]

    def _search(self, view: LocalView, cand: Candidates, cov: np.ndarray, age: np.ndarray,
                inbox: Sequence[PlanMessage]) -> tuple[RobotCommand, np.ndarray]:
        """Command of a robot with no target in its model, and its extrapolated positions."""
        p, sc = self.params, self.scenario
        cmd: RobotCommand | None = None
        if p.search == "seek" and cand.ids.size:
            recent = age <= p.search_memory_steps
            free = ~cov[-1] & recent
            d = np.linalg.norm(cand.states[:, 0:2] - view.state[0:2], axis=1)
            j: int | None = None
            if free.any():
                j = int(np.argmin(np.where(free, d, np.inf)))
            elif p.seek_held and inbox:
                # Nothing is free: shadow the held target its holder is losing (the one
                # farthest from the end of its holder's plan), where a handover is likely.
                N = p.horizon
                end = self._predicted(cand.states, N)
                risk = np.full(cand.ids.size, -np.inf)
                for m in inbox:
                    held = m.claims_at(cand.ids, view.step, N, p.persist)[-1] & recent
                    gap_m = np.linalg.norm(end - m.positions_at(view.step, N)[-1], axis=1)
                    risk = np.where(held, np.maximum(risk, gap_m), risk)
                if np.isfinite(risk).any():
                    j = int(np.argmax(risk))
            if j is not None:
                # Aim at where the target will be when reached (one intercept iteration).
                lead = cand.states[j, 0:2] + cand.states[j, 2:4] * (d[j] / sc.robot_max_speed)
                gap = lead - view.state[0:2]
                norm = float(np.linalg.norm(gap))
                v_des = gap * (sc.robot_max_speed / norm) if norm > 0 else np.zeros(2)
                cmd = RobotCommand(accel=velocity_tracking(view.state, v_des, sc.dt,
                                                           sc.robot_max_accel), role="seek")
        if cmd is None:
            if p.search == "random":
                u = self.search.accel(view, self.rng, sc.dt, sc.robot_max_speed,
                                      sc.robot_max_accel, sc.work_radius)
                cmd = RobotCommand(accel=u, role="random")
            else:
                cmd = self._no_target(view)
        k = np.arange(p.horizon + 1)[:, None] * sc.dt
        return cmd, view.state[0:2] + view.state[2:4] * k

    def _plan_claims(self, view: LocalView, outcome: PlanOutcome,
                     weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Planned positions and claims ``(N+1, n_sel)`` of a solved (or failed) call."""
        N, sc = self.params.horizon, self.scenario
        n_sel = weight.shape[1]
        plan = outcome.plan
        if plan is None:
            k = np.arange(N + 1)[:, None] * sc.dt
            return view.state[0:2] + view.state[2:4] * k, np.zeros((N + 1, n_sel), bool)
        claims = (plan.b[:, 0, :n_sel] > 0.5) & (weight > 0.0)
        return plan.robot_states[0, :, 0:2].copy(), claims

    def _claim_all(self, positions: np.ndarray, claim_ids: np.ndarray, claims: np.ndarray,
                   data: ModelData) -> tuple[np.ndarray, np.ndarray]:
        """The claims plus every own-known candidate whose prediction lies within
        ``claim_radius`` R1 of the planned position at a step no teammate covers it."""
        cand = data.candidates
        own = ~cand.reported
        pred = self._predicted_steps(cand.states[own], positions.shape[0])  # (N+1, n, 2)
        gap = pred - positions[:, None, :]
        r = self.params.claim_radius * self.model_params.r1_model
        geo = (np.einsum("knd,knd->kn", gap, gap) <= r * r) \
            & ~data.covered[:, own]
        ids = cand.ids[own]
        extra = geo.any(axis=0) & ~np.isin(ids, claim_ids)
        out = np.concatenate([claims, geo[:, extra]], axis=1)
        known = {int(t): j for j, t in enumerate(np.asarray(claim_ids).tolist())}
        for j, tid in enumerate(ids.tolist()):
            if tid in known:
                out[:, known[tid]] |= geo[:, j]
        return np.concatenate([np.asarray(claim_ids, dtype=int), ids[extra]]), out

    def _message(self, view: LocalView, positions: np.ndarray, claim_ids: np.ndarray,
                 claims: np.ndarray, data: ModelData) -> PlanMessage:
        cand = data.candidates
        ids, states, seen = cand.own  # first-hand only: nothing is relayed
        if self.params.claim_radius > 0.0 and cand.ids.size:
            claim_ids, claims = self._claim_all(positions, claim_ids, claims, data)
        return PlanMessage(sender=view.robot, step=view.step, reach=self.params.message_range,
                           positions=positions.copy(),
                           claim_ids=np.asarray(claim_ids, dtype=int).copy(),
                           claims=claims.copy(), target_ids=ids, target_states=states,
                           target_seen=seen, group_ids=cand.ids[data.group].astype(int))


@register_controller
class CoopMPC(DecentralizedMPC):
    """The cooperative decentralized MPC: a team of :class:`CoopRobot` (module docstring).

    After each step :attr:`heard` maps each robot to the senders of the messages it read.
    """

    name = "mpc-coop"
    description = ("cooperative decentralized MPC: own inputs only per MILP, plans "
                   "exchanged within R3, a target a teammate's plan observes brings no reward")
    Params = CoopMPCParams
    Robot = CoopRobot

    params: CoopMPCParams
    robots: list[CoopRobot]  # type: ignore[assignment]

    @property
    def sequential(self) -> bool:
        return self.params.update == "sequential"

    @property
    def heard(self) -> dict[int, tuple[int, ...]]:
        return self.team.heard

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        p = self.params
        r3 = scenario.communication_range
        if p.message_range is not None and p.message_range > r3:
            raise ConfigError("controller.message_range", f"must be <= the scenario's "
                              f"communication_range R3 = {r3:g}, got {p.message_range:g}")
        super().reset(scenario, rngs)

    def make_planner(self, scenario: Scenario) -> Planner:
        p = self.params
        # mpc-coop's tuned settings are FAST_SOLVER_OPTIONS (one-robot models); the raw
        # solver_options, when given, replace them.
        if p.solver_options is not None:
            extra = p.solver_options
        else:
            extra = FAST_SOLVER_OPTIONS.get(p.backend, {}) if p.solver_tuning else {}
        budget = p.time_limit if p.time_limit is not None else scenario.dt
        planner = Planner(p.backend, SolverOptions(time_limit=budget, mip_rel_gap=p.mip_rel_gap,
                                                   threads=1, extra=extra))
        try:  # bad backend options: an error now, not a fallback at every call
            planner.bank.session(1, 1, p.horizon, p.model_params(scenario))
        except ConfigError as exc:
            planner.close()
            raise ConfigError("controller.solver_options", exc.message) from None
        return planner
