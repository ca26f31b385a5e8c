"""The vectorized hot paths of ``mpc-coop`` and the target memory equal the loops they
replaced, exactly (bit for bit), on random inputs.

Each ``_reference_*`` function below is the earlier implementation, kept verbatim as the
independent reference.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.memory import TargetMemory
from cmommt.controllers.coop_group import best_group
from cmommt.controllers.coop_messages import (ColumnIndex, PlanMessage, _columns,
                                              claims_heard)
from cmommt.controllers.mpc_coop import Candidates, CoopRobot
from cmommt.sim.views import LocalView, build_views
from cmommt.solvers import get_backend
from cmommt.solvers.milp import MILP


# --------------------------------------------------------------------------- references
def _reference_best_group(states, eligible, robot, steps, radius, dt, v_max):
    n = states.shape[0]
    members = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(eligible)
    if idx.size == 0:
        return members, 0.0
    k = np.arange(steps + 1) * dt
    pos, vel = states[idx, 0:2], states[idx, 2:4]
    ii, jj = np.triu_indices(idx.size)
    c0 = 0.5 * (pos[ii] + pos[jj])
    vc = 0.5 * (vel[ii] + vel[jj])

    def evaluate(c0, vc):
        dp = pos[None, :, :] - c0[:, None, :]
        dv = vel[None, :, :] - vc[:, None, :]
        a0 = np.einsum("cmd,cmd->cm", dp, dp)[:, :, None]
        a1 = 2.0 * np.einsum("cmd,cmd->cm", dp, dv)[:, :, None]
        a2 = np.einsum("cmd,cmd->cm", dv, dv)[:, :, None]
        inside = a0 + k * (a1 + k * a2) <= radius * radius
        closing = np.maximum(v_max - np.linalg.norm(vc, axis=1), 0.25 * v_max)
        far = np.maximum(np.linalg.norm(c0 - robot, axis=1) - radius, 0.0)
        k0 = np.ceil(far / (closing * dt) - 1e-9)
        counted = np.arange(steps + 1)[None, :] >= k0[:, None]
        inside &= counted[:, None, :]
        return inside.sum(axis=(1, 2)).astype(float), inside.sum(axis=2) * 2 >= \
            np.maximum(counted.sum(axis=1), 1)[:, None]

    value, member = evaluate(c0, vc)
    best = int(np.argmax(value))
    v_best, m_best = float(value[best]), member[best]
    if m_best.any():
        v2, m2 = evaluate(pos[m_best].mean(axis=0, keepdims=True),
                          vel[m_best].mean(axis=0, keepdims=True))
        if v2[0] > v_best:
            v_best, m_best = float(v2[0]), m2[0]
    if not m_best.any():
        m_best = np.zeros(idx.size, dtype=bool)
        m_best[[ii[best], jj[best]]] = True
    members[idx[m_best]] = True
    return members, v_best


def _reference_claims_at(msg, ids, step, horizon, persist):
    out = np.zeros((horizon + 1, len(ids)), dtype=bool)
    if msg.claim_ids.size == 0 or len(ids) == 0:
        return out
    n_own = msg.claims.shape[0] - 1
    k = np.arange(horizon + 1) + (step - msg.step)
    valid = k <= n_own if not persist else np.ones(k.size, dtype=bool)
    k = np.minimum(k, n_own)
    col = {int(t): j for j, t in enumerate(msg.claim_ids.tolist())}
    for j, tid in enumerate(np.asarray(ids).tolist()):
        c = col.get(int(tid))
        if c is not None:
            out[:, j] = msg.claims[k, c] & valid
    return out


def _reference_lost(mem, view, max_age, dt, radius, center=None):
    ids, states, shared, seen_steps = [], [], [], []
    seen = set(view.target_ids.tolist())
    for tid in list(mem):
        if tid in seen:
            continue
        m = mem[tid]
        age = view.step - m.step
        pred = m.state[0:2] + m.state[2:4] * (age * dt)
        off = pred if center is None else pred - center
        if age > max_age or np.hypot(off[0], off[1]) > radius:
            del mem[tid]
            continue
        ids.append(tid)
        states.append(np.concatenate([pred, m.state[2:4]]))
        shared.append(m.shared)
        seen_steps.append(m.step)
    return (np.array(ids, dtype=int), np.array(states, dtype=float).reshape(-1, 4),
            np.array(shared, dtype=bool), np.array(seen_steps, dtype=int))


def _reference_reports(t, reports, max_age, dt, work_radius):
    ids, states, seen = [], [], []
    for step, r_ids, r_states, r_seen in reports:
        age_ok = t - r_seen <= max_age
        st = r_states.copy()
        st[:, 0:2] += st[:, 2:4] * ((t - step) * dt)
        inside = np.hypot(st[:, 0], st[:, 1]) <= work_radius
        keep = age_ok & inside
        ids.append(r_ids[keep])
        states.append(st[keep])
        seen.append(r_seen[keep])
    return np.concatenate(ids), np.vstack(states).reshape(-1, 4), np.concatenate(seen)


# The candidate list and the coverage of mpc-coop before issue 32 (they read every
# report and every candidate once per message).
def _reference_candidates(self, view: LocalView, inbox: Sequence[PlanMessage]) -> Any:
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
        r_step = np.concatenate([np.full(m.target_ids.size, m.step) for m in inbox])
        r_ids = np.concatenate([m.target_ids for m in inbox])
        st = np.concatenate([m.target_states for m in inbox]).reshape(-1, 4)
        r_seen = np.concatenate([m.target_seen for m in inbox])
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

def _reference_coverage(self, cand: Candidates, view: LocalView, inbox: Sequence[PlanMessage],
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
        pred = self._predicted_steps(cand.states)
        d_me = np.linalg.norm(pred - my_pos[:, None, :], axis=2)
    for m in inbox:
        c = m.claims_at(ids, step, N, p.persist)
        if p.tie_rule == "priority" and m.sender > robot:
            c &= ~mine  # a lower-priority teammate's claim on what I hold yields
        elif p.tie_rule == "nearest":
            d_m = np.linalg.norm(pred - m.positions_at(step, N)[:, None, :], axis=2)
            c &= (d_m < d_me) | ((d_m == d_me) & (m.sender < robot))
        cov |= c
    return cov


# --------------------------------------------------------------------------- tests
def _random_states(rng, n):
    return np.column_stack([rng.normal(0.0, 3000.0, (n, 2)), rng.normal(0.0, 120.0, (n, 2))])


def test_best_group_equals_the_reference_bit_for_bit():
    rng = np.random.default_rng(7)
    for _ in range(600):
        n = int(rng.integers(0, 13))
        states = _random_states(rng, n)
        if n > 2 and rng.random() < 0.3:   # clusters, where discs tie
            states[1:3] = states[0] + rng.normal(0.0, 50.0, (2, 4))
        eligible = rng.random(n) < 0.75
        robot = rng.normal(0.0, 4000.0, 2)
        steps, radius = int(rng.integers(0, 45)), float(rng.uniform(300.0, 3000.0))
        got = best_group(states, eligible, robot, steps, radius, 1.0, 200.0)
        ref = _reference_best_group(states, eligible, robot, steps, radius, 1.0, 200.0)
        assert np.array_equal(got[0], ref[0]) and got[1] == ref[1]


@pytest.mark.parametrize("chunk", [1, 7, 200])
def test_best_group_in_chunks_equals_the_reference(monkeypatch, chunk):
    # Scored a few discs at a time (and unreachable discs skipped), the choice and its
    # value are those of scoring every disc at once, ties included.
    monkeypatch.setattr("cmommt.controllers.coop_group.CHUNK_ENTRIES", chunk)
    rng = np.random.default_rng(11 + chunk)
    for _ in range(300):
        n = int(rng.integers(0, 11))
        states = _random_states(rng, n)
        if n > 3 and rng.random() < 0.4:
            states[1:4] = states[0] + rng.normal(0.0, 50.0, (3, 4))
        eligible = rng.random(n) < 0.8
        robot = rng.normal(0.0, rng.choice([2000.0, 20000.0]), 2)  # some out of reach
        steps, radius = int(rng.integers(0, 40)), float(rng.uniform(300.0, 3000.0))
        got = best_group(states, eligible, robot, steps, radius, 1.0, 200.0)
        ref = _reference_best_group(states, eligible, robot, steps, radius, 1.0, 200.0)
        assert np.array_equal(got[0], ref[0]) and got[1] == ref[1]


def test_best_group_limit_is_the_reference_on_the_nearest_targets():
    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 14))
        states = _random_states(rng, n)
        eligible = rng.random(n) < 0.8
        robot = rng.normal(0.0, 3000.0, 2)
        limit = int(rng.integers(1, 16))
        got = best_group(states, eligible, robot, 25, 2000.0, 1.0, 200.0, limit=limit)
        # Independently: the limit nearest eligible targets, by a sort of (distance, id).
        d = np.hypot(states[:, 0] - robot[0], states[:, 1] - robot[1])
        near = sorted(np.flatnonzero(eligible).tolist(), key=lambda i: (d[i], i))[:limit]
        keep = np.zeros(n, dtype=bool)
        keep[near] = True
        ref = _reference_best_group(states, keep, robot, 25, 2000.0, 1.0, 200.0)
        assert np.array_equal(got[0], ref[0]) and got[1] == ref[1]
        if limit >= eligible.sum():  # no restriction: today's choice
            full = _reference_best_group(states, eligible, robot, 25, 2000.0, 1.0, 200.0)
            assert np.array_equal(got[0], full[0])


def test_columns_finds_the_last_position_of_each_id():
    rng = np.random.default_rng(3)
    for _ in range(300):
        keys = rng.integers(0, 12, int(rng.integers(0, 9)))
        ids = rng.integers(0, 15, int(rng.integers(0, 9)))
        col = {int(t): j for j, t in enumerate(keys.tolist())}
        want = np.array([col.get(int(t), -1) for t in ids.tolist()], dtype=int)
        assert np.array_equal(_columns(keys, ids), want)


@pytest.mark.parametrize("persist", [True, False])
def test_claims_at_equals_the_reference(persist):
    rng = np.random.default_rng(11)
    for _ in range(300):
        n_own = int(rng.integers(1, 8))
        m = int(rng.integers(0, 6))
        claim_ids = rng.choice(20, size=m, replace=False)
        msg = PlanMessage(sender=1, step=int(rng.integers(0, 5)),
                          positions=rng.normal(size=(n_own + 1, 2)), claim_ids=claim_ids,
                          claims=rng.random((n_own + 1, m)) < 0.5,
                          target_ids=np.zeros(0, int), target_states=np.zeros((0, 4)),
                          target_seen=np.zeros(0, int))
        ids = rng.choice(20, size=int(rng.integers(0, 10)), replace=False)
        step, horizon = msg.step + int(rng.integers(0, 4)), int(rng.integers(1, 9))
        assert np.array_equal(msg.claims_at(ids, step, horizon, persist),
                              _reference_claims_at(msg, ids, step, horizon, persist))


def _view(rng, robot, step, ids, observed):
    n = len(ids)
    return LocalView(robot=robot, state=np.zeros(4), teammate_ids=np.zeros(0, int),
                     teammates=np.zeros((0, 4)), teammate_observed_counts=np.zeros(0, int),
                     target_ids=np.asarray(ids, dtype=int), targets=_random_states(rng, n),
                     observed_by_self=np.asarray(observed, dtype=bool),
                     observed_by_teammate=rng.random(n) < 0.3, step=step)


@pytest.mark.parametrize("rule", ["known", "observed"])
@pytest.mark.parametrize("centred", [False, True])
def test_memory_lost_equals_the_reference(rule, centred):
    rng = np.random.default_rng(5)
    memory = TargetMemory(record=rule)
    center = np.array([300.0, -200.0]) if centred else None
    for step in range(120):
        ids = np.flatnonzero(rng.random(15) < 0.4)
        view = _view(rng, 0, step, ids, rng.random(ids.size) < 0.6)
        memory.record(view)
        reference_mem = memory.sightings(0)
        ref = _reference_lost(reference_mem, view, 12, 1.0, 6000.0, center)
        got = memory.lost(view, 12, 1.0, 6000.0, center)
        for a, b in zip((got.ids, got.states, got.shared, got.seen), ref):
            assert a.dtype == b.dtype and np.array_equal(a, b)
        assert list(memory.remembered(0)) == list(reference_mem)   # the same ones forgotten


def test_reports_merged_at_once_equal_one_message_at_a_time():
    sc = Scenario(n_robots=3, n_targets=12, work_radius=5000.0, steps=10, seed=4)
    ctrl = make_controller("mpc-coop", {})
    ctrl.reset(sc, [np.random.default_rng(i) for i in range(3)])
    rng = np.random.default_rng(9)
    robots = np.column_stack([rng.normal(0.0, 500.0, (3, 2)), np.zeros((3, 2))])
    views = build_views(sc, robots, np.column_stack([rng.normal(0.0, 3000.0, (12, 2)),
                                                    rng.normal(0.0, 80.0, (12, 2))]), step=8)
    inbox = []
    for sender, step in ((1, 7), (2, 6)):
        q = int(rng.integers(1, 9))
        inbox.append(PlanMessage(sender=sender, step=step, positions=np.zeros((6, 2)),
                                 claim_ids=np.zeros(0, int), claims=np.zeros((6, 0), bool),
                                 target_ids=rng.choice(30, size=q, replace=False) + 100 * sender,
                                 target_states=_random_states(rng, q) * 1.8,
                                 target_seen=step - rng.integers(0, 90, q)))
    cand = ctrl.robots[0].candidates(views[0], inbox)
    max_age = max(ctrl.params.memory_steps, ctrl.params.search_memory_steps)
    ids, states, seen = _reference_reports(8, [(m.step, m.target_ids, m.target_states,
                                                m.target_seen) for m in inbox],
                                           max_age, sc.dt, sc.work_radius)
    reported = cand.reported
    assert ids.size > 0 and np.array_equal(cand.ids[reported], ids)
    assert np.array_equal(cand.states[reported], states)
    assert np.array_equal(cand.seen[reported], seen)


def test_repeated_update_indices_are_still_refused():
    milp = MILP(c=np.ones(4), A=np.zeros((1, 4)), row_lower=np.zeros(1), row_upper=np.ones(1),
                col_lower=np.zeros(4), col_upper=np.ones(4), integrality=np.zeros(4, np.int8))
    with get_backend("highs")(milp) as session:
        with pytest.raises(ValueError, match="must not repeat"):
            session.set_col_bounds(np.array([0, 2, 0]), 0.0, 1.0)
        with pytest.raises(ValueError, match="must not repeat"):
            session.set_objective(np.array([3, 3]), np.ones(2))
        session.set_col_bounds(np.array([3, 0, 2]), 0.0, 2.0)   # a permutation is fine
        assert session.solve().status.value == "optimal"


@pytest.mark.parametrize("persist", [True, False])
def test_claims_heard_equals_claims_at_message_by_message(persist):
    rng = np.random.default_rng(23)
    for _ in range(300):
        horizon, step = int(rng.integers(1, 7)), int(rng.integers(2, 6))
        uniform = rng.random() < 0.5  # one horizon for all, or mixed (the loop)
        inbox = []
        for sender in range(int(rng.integers(0, 6))):
            n_own = horizon if uniform else int(rng.integers(1, 8))
            m = int(rng.integers(0, 6))
            claim_ids = rng.integers(0, 15, size=m)  # repeats: the last listing counts
            inbox.append(PlanMessage(sender=sender, step=step - int(rng.integers(0, 3)),
                                     positions=rng.normal(size=(n_own + 1, 2)),
                                     claim_ids=claim_ids,
                                     claims=rng.random((n_own + 1, m)) < 0.5,
                                     target_ids=np.zeros(0, int),
                                     target_states=np.zeros((0, 4)),
                                     target_seen=np.zeros(0, int)))
        ids = rng.choice(15, size=int(rng.integers(0, 12)), replace=False)
        heard = claims_heard(inbox, ColumnIndex(ids), step, horizon, persist)
        got = np.zeros((len(inbox), horizon + 1, ids.size), dtype=bool)
        seen = np.zeros((len(inbox), ids.size), dtype=bool)
        owner = {s: i for i, s in enumerate(m.sender for m in inbox)}
        for j in range(heard.cols.size):
            i, c = owner[int(heard.senders[j])], int(heard.cols[j])
            assert not seen[i, c]  # one column per (message, target)
            seen[i, c] = True
            got[i, :, c] = heard.claimed[:, j]
            assert np.array_equal(heard.positions[:, j],
                                  inbox[i].positions_at(step, horizon))
        for i, m in enumerate(inbox):
            want = _reference_claims_at(m, ids, step, horizon, persist)
            assert np.array_equal(got[i], want)
            assert np.array_equal(seen[i], want.any(axis=0) | np.isin(ids, m.claim_ids))


@pytest.mark.parametrize("params", [{}, {"update": "sequential", "tie_rule": "priority"},
                                    {"tie_rule": "none", "persist": False}])
def test_candidates_and_coverage_equal_the_reference_on_a_crowded_run(monkeypatch, params):
    # Every robot's candidate list and coverage, at every step of a crowded run (a dozen
    # robots hearing each other, dozens of targets each), equal the earlier code's.
    calls = {"candidates": 0, "coverage": 0}
    new_cand, new_cov = CoopRobot.candidates, CoopRobot.coverage

    def candidates(self, view, inbox):
        mem = copy.deepcopy(self.targets_memory)
        got = new_cand(self, view, inbox)
        self.targets_memory, after = mem, self.targets_memory
        ref = _reference_candidates(self, view, inbox)
        self.targets_memory = after
        for a, b in zip((got.ids, got.states, got.seen, got.in_view, got.reported, *got.own),
                        (ref.ids, ref.states, ref.seen, ref.in_view, ref.reported, *ref.own)):
            assert a.dtype == b.dtype and np.array_equal(a, b)
        calls["candidates"] += 1
        return got

    def coverage(self, cand, view, inbox, own):
        got = new_cov(self, cand, view, inbox, own)
        assert np.array_equal(got, _reference_coverage(self, cand, view, inbox, own))
        calls["coverage"] += 1
        return got

    monkeypatch.setattr(CoopRobot, "candidates", candidates)
    monkeypatch.setattr(CoopRobot, "coverage", coverage)
    sc = Scenario(n_robots=12, n_targets=40, work_radius=30000.0, steps=12, seed=3)
    make = make_controller("mpc-coop", {"time_limit": 30.0, **params})
    from cmommt.sim.simulator import simulate
    simulate(sc, make)
    assert calls["candidates"] == calls["coverage"] == 12 * 12
