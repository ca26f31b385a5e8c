"""Cooperative decentralized MPC (``mpc-coop``): own inputs only, plans exchanged within R3.

Each robot solves a MILP of the CMOMMT model with **one robot, itself**: its own inputs are
the only decisions.  Teammates enter as data, through the
:class:`~cmommt.controllers.coop_messages.PlanMessage` each robot sends every step (its
planned positions, the targets its plan observes at each step, the targets it knows
first-hand), which the network delivers within ``message_range`` (at most R3) of the
sender at the time of sending.  A target that a teammate's plan observes at a step brings
no reward at that step (weight ``coverage_weight``, 0 by default), so the robots divide
the targets among themselves; ``tie_rule`` says whose claim stands when two plans claim
one target.  The model's targets are the *group* one disc of R1 can hold longest
(:func:`~cmommt.controllers.coop_group.best_group`), then the closest.  With ``update``
``"simultaneous"`` every robot plans on the previous step's messages; with
``"sequential"`` robots plan in order of priority, each on this step's messages of those
before it.  A robot with no target in its model searches (``search``): towards the
nearest target it knows of that no plan observes, else after the teammate observing the
most targets, else by random movement.

The MILP, the model bank, the real-time budget with its fallbacks, roles and solver
statistics are those of :mod:`cmommt.controllers.mpc` (by subclassing), with per-call
target weights (:class:`~cmommt.mld.cmommt_model.TargetWeights`).  ``docs/mpc_coop.md``
gives the measured choice of every default; the options screened against them and
dropped are reproducible at commit f6412a5.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.base import register_controller
from cmommt.controllers.baselines import velocity_tracking
from cmommt.controllers.coop_group import best_group
from cmommt.controllers.coop_messages import ColumnIndex, PlanMessage, claims_heard
from cmommt.controllers.mpc import (
    DecentralizedMPC,
    ImprovedMPCParams,
    MPCRobot,
    improved_model,
)
from cmommt.errors import ConfigError
from cmommt.mld.cmommt_model import CmommtModelParams, TargetWeights
from cmommt.planning import Planner, PlanOutcome, SolveStrategy
from cmommt.sim.dynamics import damped_steps
from cmommt.sim.interface import Decision, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.solvers import Status
from cmommt.validation import check_choice, check_int, check_real

__all__ = ["CoopMPC", "CoopMPCParams", "CoopRobot", "ModelData", "PlanMessage",
           "SEARCH_MODES", "TIE_RULES", "UPDATE_SCHEMES", "best_group"]

#: Update schemes, see :attr:`CoopMPCParams.update`.
UPDATE_SCHEMES = ("simultaneous", "sequential")
#: Rules for two plans claiming one target at one step, see :attr:`CoopMPCParams.tie_rule`.
TIE_RULES = ("priority", "nearest", "none")
#: What a robot with no target in its model does, see :attr:`CoopMPCParams.search`.
SEARCH_MODES = ("seek", "follow", "random")
#: Options removed after f6412a5 (they lost their screens), at the value they always have now;
#: ``warm_start`` removed in issue 30.
RETIRED: dict[str, Any] = {
    "n_robots_max": 1, "plan_shared": False, "goal_weight": 0.0, "sticky": False,
    "merge_radius": 0.0, "group_reports": False, "claim_radius": 0.0, "keep_reports": False,
    "group_goal_weight": 0.0, "group_yield": False, "group_keep": 0.0,
    "group_assign": False, "release_others": False, "group_discount": 1.0,
    # Measured in issue 30 (docs/mpc_coop.md): the same A at 1.4x the CPU time.
    "warm_start": False,
}


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class CoopMPCParams(ImprovedMPCParams):
    """Parameters of ``mpc-coop``: those of ``mpc`` a user would tune here, plus the
    cooperation's own; ``docs/mpc_coop.md`` has the screen that chose each default.

    Each MILP holds the robot alone (teammates are data, not decisions) and plans with
    per-call target weights (the division of labour): both are what the controller is,
    not options, so ``model.target_weights = false`` is refused.
    """

    n_robots_max: ClassVar[int] = 1  # type: ignore[misc]  # as a ClassVar: no field, no option
    warm_start: ClassVar[bool] = False  # type: ignore[misc]  # retired (RETIRED)
    retired: ClassVar[Mapping[str, Any]] = RETIRED
    # Runs stored before the group choice ran without one (benchmarks/results/study_coop),
    # and before its limit with every candidate.
    absent_means: ClassVar[Mapping[str, Any]] = {
        **{k: v for k, v in ImprovedMPCParams.absent_means.items() if k not in RETIRED},
        "group_steps": 0, "group_candidates": None}
    lp_first: bool = True
    """As for ``mpc``; on here: the same A on the tuning seeds at about 0.85x the time."""
    drop_bound: bool = True
    """As for ``mpc``; on here: about 0.9x the time at the same A."""
    model: CmommtModelParams = field(
        default_factory=lambda: dataclasses.replace(improved_model(), target_weights=True))
    """Model options: those of ``mpc`` with ``target_weights`` on (it must stay on)."""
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
    pull_covered: bool = True
    """Keep the distance term (16) of a target that a teammate's plan covers at some
    step (at the steps it does not cover); off: such a target brings only its count (15)
    at uncovered steps, so it does not drag the robot away from what it holds."""
    persist: bool = True
    """A teammate's claim at the end of its plan is assumed to hold one step further (the
    receiver's last step, which the shifted plan does not reach)."""
    share_targets: bool = True
    """Targets reported in teammates' messages (their view and memory) join the robot's
    candidates when fresher than what it knows itself; they guide its search (they never
    enter its MILP)."""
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
    solver_options: dict[str, Any] | None = None
    """Raw options of the MILP backend (``SolverOptions.extra``), in place of the tuned
    settings; ``None`` = with ``solver_tuning`` the backend's measured settings for
    one-robot calls (``SolverOptions(tuned=True, tuning="one-robot")``; HiGHS: its primal
    heuristics, the feasibility jump and restarts off, which keep the optimum and cut the
    slowest calls several-fold), without it the backend's own defaults; ``{}`` = the
    backend's own defaults."""
    reuse_tolerance: float = 30.0
    """[units] Largest deviation of a target from the plan's prediction that reuses it."""
    group_steps: int = 30
    """[steps] Lookahead ``L`` of the group choice (:func:`best_group`): the model's
    targets are chosen as the group a disc of the model's R1 can hold longest over the
    next ``L`` steps (straight-line predictions, the robot's time to get there counted;
    with ``group_covered`` teammates' targets left out), members first, then the closest.
    0: the closest targets (no group)."""
    group_other_weight: float = 0.3
    """Weight in [0, 1] of both terms (15), (16) of a model target outside the group
    (``group_steps > 0`` only): below 1, the plan gives up such a target first."""
    group_covered: bool = True
    """Targets a teammate's plan observes at the end of its horizon are left out of the
    group choice."""
    group_candidates: int | None = None
    """At most this many targets (the nearest eligible ones) enter the group choice,
    whose work grows with the cube of their number; ``None``: every eligible target, as
    before issue 32.  20 (the seed's largest target count) changes no run of up to 20
    targets and bounds a robot's cost on large teams; ``docs/scale.md`` measures both."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.model.target_weights:
            raise ConfigError("model.target_weights", "must be true for mpc-coop (its "
                              "per-call target weights are how the robots divide the "
                              "targets), got false")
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
        if self.group_candidates is not None:
            check_int("group_candidates", self.group_candidates, 1, 1_000_000)
        check_real("group_other_weight", self.group_other_weight, 0.0, 1.0, lo_open=False)

    def strategy(self, time_limit: float | None) -> SolveStrategy:
        """As for ``mpc``, with the tuned settings measured on one-robot calls, or the raw
        ``solver_options`` in their place."""
        base = super().strategy(time_limit)
        raw = self.solver_options if isinstance(self.solver_options, Mapping) else None
        return dataclasses.replace(base, options=dataclasses.replace(
            base.options, tuned=self.solver_tuning and raw is None, tuning="one-robot",
            extra=raw or {}))


# --------------------------------------------------------------------------- one robot
@dataclass(frozen=True, eq=False)
class Candidates:
    """The targets one robot knows of at one step (own view, memory, messages)."""
    ids: np.ndarray       # (n,) int
    states: np.ndarray    # (n, 4) at the current step
    seen: np.ndarray      # (n,) int step of the last sighting
    in_view: np.ndarray   # (n,) bool
    reported: np.ndarray  # (n,) bool: the freshest sighting is a teammate's report
    own: tuple[np.ndarray, np.ndarray, np.ndarray]  # (ids, states, seen) of view + memory


@dataclass(frozen=True, eq=False)
class ModelData:
    """One robot's MILP data at one step (see :meth:`CoopRobot.model_data`)."""
    candidates: Candidates
    covered: np.ndarray    # (N+1, n_cand) bool: covered by a teammate's plan
    age: np.ndarray        # (n_cand,) steps since the last sighting
    selected: np.ndarray   # (n_sel,) candidate rows of the targets in the model
    group: np.ndarray      # (n_cand,) bool: the robot's group (best_group)
    ids: np.ndarray        # (n_sel,) model target ids
    targets: np.ndarray    # (n_sel, 4) their states
    weights: TargetWeights  # (N+1, n_sel) per-call weights


@dataclass(frozen=True, eq=False)
class _StoredPlan:
    """A robot's last solved plan with the data it was solved for (for reuse)."""
    step: int
    target_ids: np.ndarray     # (n,) model targets
    weights: TargetWeights
    targets: np.ndarray        # (n, N+1, 4) predicted target states
    robot: np.ndarray          # (N+1, 4) planned robot states
    inputs: np.ndarray         # (N, 2)
    claims: np.ndarray         # (N+1, n)


def _shift(rows: np.ndarray, k: int) -> np.ndarray:
    """``rows[k:]`` padded to the original length by repeating the last row."""
    return np.concatenate([rows[k:], np.repeat(rows[-1:], k, axis=0)], axis=0)


class CoopRobot(MPCRobot):
    """One robot of ``mpc-coop`` (module docstring): its own view, memory, last message
    and last plan, and the messages the network delivered to it."""

    params: CoopMPCParams

    def __init__(self, params: CoopMPCParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator, planner: Planner) -> None:
        super().__init__(params, scenario, robot, rng, planner)
        self._stored: _StoredPlan | None = None
        self.last_message: PlanMessage | None = None  # its own, not a delivery
        rho, dt, n = self.model_params.rho, scenario.dt, params.horizon + 1
        # Eq. (3) in closed form, k = 0..N: the prediction moves a target by v * this.
        self._travel = np.array([dt * damped_steps(rho, k) for k in range(n)])

    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        plans = [m for m in inbox if isinstance(m, PlanMessage)]
        cmd, msg = self.decide(view, plans, self.last_message)
        self.last_message = msg
        return Decision(cmd, msg)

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
        if p.share_targets and inbox:  # all messages at once, row by row as one at a time
            r_step = np.repeat([m.step for m in inbox], [m.target_ids.size for m in inbox])
            r_ids = np.concatenate([m.target_ids for m in inbox]).astype(int)
            # A report of a target in view never wins (the view is listed first and seen
            # now): dropped here, so a crowded inbox costs what the robot cannot see.
            unseen = np.ones(int(r_ids.max(initial=-1)) + 1, dtype=bool)
            unseen[view.target_ids[view.target_ids <= r_ids.max(initial=-1)]] = False
            rows = np.flatnonzero(unseen[r_ids])
            r_step, r_ids = r_step[rows], r_ids[rows]
            st = np.concatenate([m.target_states for m in inbox]).reshape(-1, 4)[rows]
            r_seen = np.concatenate([m.target_seen for m in inbox])[rows]
            st[:, 0:2] += st[:, 2:4] * ((t - r_step) * sc.dt)[:, None]
            keep = (t - r_seen <= max_age) & (np.hypot(st[:, 0], st[:, 1]) <= sc.work_radius)
            ids.append(r_ids[keep])
            states.append(st[keep])
            seen.append(r_seen[keep])
        all_ids = np.concatenate(ids).astype(int)
        all_states = np.vstack(states).reshape(-1, 4)
        all_seen = np.concatenate(seen).astype(int)
        n_view, n_own = view.n_targets, view.n_targets + lost.ids.size
        # Freshest sighting per id; own view (listed first, seen now) wins ties.
        order = np.lexsort((np.arange(all_ids.size), -all_seen, all_ids))
        first = np.ones(order.size, dtype=bool)
        first[1:] = all_ids[order][1:] != all_ids[order][:-1]
        pick = np.sort(order[first])
        own = (all_ids[:n_own].copy(), all_states[:n_own].copy(), all_seen[:n_own].copy())
        return Candidates(all_ids[pick], all_states[pick], all_seen[pick], pick < n_view,
                          pick >= n_own, own)

    def coverage(self, cand: Candidates, view: LocalView, inbox: Sequence[PlanMessage],
                 own: PlanMessage | None) -> np.ndarray:
        """``(N+1, n_cand)`` bool: covered by a teammate's plan, after the tie rule.

        Every message's claims are read at once and only the candidates claimed are
        looked at, so the work is that of the claims heard, not of the candidates times
        the messages.
        """
        p, sc = self.params, self.scenario
        N, step, robot, ids = p.horizon, view.step, view.robot, cand.ids
        cov = np.zeros((N + 1, len(ids)), dtype=bool)
        if not inbox or not len(ids):
            return cov
        index = ColumnIndex(ids)
        heard = claims_heard(inbox, index, step, N, p.persist)
        if heard.cols.size == 0:
            return cov
        c = heard.claimed
        if p.tie_rule == "priority" and own is not None:
            mine_cols, mine = own.claims_on(index, step, N, p.persist)
            mine_full = np.zeros_like(cov)
            mine_full[:, mine_cols] = mine
            lower = heard.senders > robot  # a lower-priority teammate's claim on what I hold
            c[:, lower] &= ~mine_full[:, heard.cols[lower]]
        elif p.tie_rule == "nearest":
            # My last plan's positions (else my drift), against which a claim must be nearer.
            if own is not None:
                my_pos = own.positions_at(step, N)
            else:
                my_pos = view.state[0:2] + view.state[2:4] * (np.arange(N + 1)[:, None] * sc.dt)
            pred = self._predicted_steps(cand.states[heard.cols])
            d_me = np.linalg.norm(pred - my_pos[:, None, :], axis=2)
            d_m = np.linalg.norm(pred - heard.positions, axis=2)
            c &= (d_m < d_me) | ((d_m == d_me) & (heard.senders < robot)[None, :])
        np.logical_or.at(cov.T, heard.cols, c.T)
        return cov

    def model_data(self, view: LocalView, inbox: Sequence[PlanMessage],
                   own: PlanMessage | None) -> ModelData:
        """What this robot's MILP will hold at this step (records the view in memory)."""
        p, sc = self.params, self.scenario
        cand = self.candidates(view, inbox)
        cov = self.coverage(cand, view, inbox, own)
        weight = np.where(cov, p.coverage_weight, 1.0)
        age = view.step - cand.seen
        dist = np.linalg.norm(cand.states[:, 0:2] - view.state[0:2], axis=1)
        # Reported targets only guide the search; the MILP holds what it knows first-hand.
        usable = (weight.max(axis=0, initial=0.0) > 0.0) & (age <= p.memory_steps) & ~cand.reported
        if p.ignore_rule and view.n_teammates and cand.ids.size:
            d_m = np.linalg.norm(cand.states[None, :, 0:2] - view.teammates[:, None, 0:2], axis=2)
            usable &= ~((dist <= sc.observation_range) & (d_m < dist[None, :]).any(axis=0))
        group = np.zeros(cand.ids.size, dtype=bool)
        if p.group_steps > 0 and usable.any():
            eligible = usable & ~cov[-1] if p.group_covered else usable.copy()
            group = self.choose_group(view, cand, eligible)
            if group.any() and p.group_other_weight < 1.0:
                weight = np.where(group[None, :], weight, weight * p.group_other_weight)
                usable &= weight.max(axis=0, initial=0.0) > 0.0
        # Group members first, then known targets, then remembered ones; closest first.
        order = np.lexsort((dist, ~cand.in_view, ~group))
        sel = order[usable[order]][: p.n_targets_max]
        w = weight[:, sel]
        dist_w = w.copy()
        if not p.pull_covered:
            # A target a teammate holds at some step is that teammate's to keep or hand
            # over: its distance term (16) would only drag this robot towards it.
            held_by_other = np.asarray(cov[:, sel].any(axis=0), dtype=bool)
            dist_w = np.where(held_by_other[None, :], 0.0, dist_w)
        return ModelData(cand, cov, age, sel, group, cand.ids[sel], cand.states[sel],
                         TargetWeights(w, dist_w))

    def choose_group(self, view: LocalView, cand: Candidates, eligible: np.ndarray
                     ) -> np.ndarray:
        """``(n_cand,)`` bool: the robot's group among the ``eligible`` candidates."""
        return self._best_group(cand.states, eligible, view.state[0:2])[0]

    def _best_group(self, states: np.ndarray, eligible: np.ndarray, position: np.ndarray
                    ) -> tuple[np.ndarray, float]:
        """:func:`best_group` for a robot at ``position`` with this controller's lookahead,
        disc radius (the in-model R1) and the scenario's step and robot speed."""
        sc = self.scenario
        return best_group(states, eligible, position, self.params.group_steps,
                          self.model_params.r1_model, sc.dt, sc.robot_max_speed,
                          limit=self.params.group_candidates)

    def decide(self, view: LocalView, inbox: Sequence[PlanMessage], own: PlanMessage | None
               ) -> tuple[RobotCommand, PlanMessage]:
        """One robot's command and the message it sends."""
        N, t = self.params.horizon, view.step
        data = self.model_data(view, inbox, own)
        if data.ids.size == 0:
            cmd, positions = self._search(view, data.candidates, data.covered, data.age,
                                          inbox)
            return cmd, self._message(view, positions, data.ids, np.zeros((N + 1, 0), bool),
                                      data)
        reused = self._reuse(view, data.ids, data.weights, data.targets)
        if reused is not None:
            return reused[0], self._message(view, reused[1], data.ids, reused[2], data)
        outcome = self.planner.plan(view.state[None, :], data.targets, N, self.model_params,
                                    weights=data.weights)
        cmd = self._command_from(view.robot, t, view.state, outcome, row=0)
        positions, claims = self._plan_claims(view, outcome, data.weights.count)
        self._stored = None
        if outcome.plan is not None and outcome.status is Status.OPTIMAL:
            self._stored = _StoredPlan(
                t, data.ids, data.weights, outcome.plan.target_states,
                outcome.plan.robot_states[0], outcome.plan.inputs[0], claims)
        return cmd, self._message(view, positions, data.ids, claims, data)

    def _reuse(self, view: LocalView, ids: np.ndarray, weights: TargetWeights,
               targets: np.ndarray) -> tuple[RobotCommand, np.ndarray, np.ndarray] | None:
        """The stored plan's command, positions and claims if it may be reused now."""
        p = self.params
        old = self._stored
        if old is None or p.reuse_steps == 0:
            return None
        k = view.step - old.step
        n = p.horizon + 1 - k
        # The same targets, perhaps in another order but the same last (the rule the
        # stored runs were made with).
        if not (1 <= k <= p.reuse_steps) or ids.size != old.target_ids.size \
                or ids[-1:].tolist() != old.target_ids[-1:].tolist() \
                or set(ids.tolist()) != set(old.target_ids.tolist()):
            return None
        perm = np.argsort(old.target_ids, kind="stable")[np.argsort(np.argsort(ids))]
        if not np.array_equal(weights.count[:n], old.weights.count[k:, perm]) \
                or not np.array_equal(weights.distance[:n], old.weights.distance[k:, perm]):
            return None
        tol = p.reuse_tolerance
        if np.abs(targets[:, 0:2] - old.targets[perm, k, 0:2]).max(initial=0.0) > tol \
                or np.abs(view.state - old.robot[k]).max() > 1e-6 * (1.0 + tol):
            return None
        sc = self.scenario
        positions = _shift(old.robot[:, 0:2], k)
        positions[n:] = old.robot[-1, 0:2] + old.robot[-1, 2:4] * \
            (np.arange(1, k + 1)[:, None] * sc.dt)
        claims = _shift(old.claims, k)[:, perm]
        if not p.persist:
            claims[n:] = False
        return RobotCommand(accel=old.inputs[k].copy(), role="reuse"), positions, claims

    def _predicted_steps(self, states: np.ndarray) -> np.ndarray:
        """``(N+1, len(states), 2)``: positions ``k = 0..N`` steps ahead under eq. (3)."""
        return states[None, :, 0:2] + states[None, :, 2:4] * self._travel[:, None, None]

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
                end = cand.states[:, 0:2] + cand.states[:, 2:4] * self._travel[N]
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

    def _message(self, view: LocalView, positions: np.ndarray, claim_ids: np.ndarray,
                 claims: np.ndarray, data: ModelData) -> PlanMessage:
        cand = data.candidates
        ids, states, seen = cand.own  # first-hand only: nothing is relayed
        return PlanMessage(view.robot, view.step, reach=self.params.message_range,
                           positions=positions.copy(),
                           claim_ids=np.asarray(claim_ids, dtype=int).copy(),
                           claims=claims.copy(), target_ids=ids, target_states=states,
                           target_seen=seen, group_ids=cand.ids[data.group].astype(int))


# --------------------------------------------------------------------------- the team
@register_controller
class CoopMPC(DecentralizedMPC):
    """The cooperative decentralized MPC: a team of :class:`CoopRobot` (module docstring)."""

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

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        p, r3 = self.params, scenario.communication_range
        if p.message_range is not None and p.message_range > r3:
            raise ConfigError("controller.message_range", f"must be <= the scenario's "
                              f"communication_range R3 = {r3:g}, got {p.message_range:g}")
        super().reset(scenario, rngs)

    def make_planner(self, scenario: Scenario) -> Planner:
        p = self.params
        budget = p.time_limit if p.time_limit is not None else scenario.dt
        planner = Planner(p.strategy(budget))
        try:  # bad backend options: an error now, not a fallback at every call
            planner.bank.session(1, 1, p.horizon, p.model_params(scenario), p.formulation)
        except ConfigError as exc:
            planner.close()
            raise ConfigError("controller.solver_options", exc.message) from None
        return planner
