"""The predictive target memory shared by A-CMOMMT and the MPC (cmommt.controllers.memory)."""

from __future__ import annotations

import numpy as np
import pytest

from cmommt.controllers.memory import TargetMemory
from cmommt.sim.views import LocalView


def view(step, targets, own=None, shared=None, state=(0.0, 0.0, 0.0, 0.0), robot=0):
    """A view of targets given as {id: (x, y, vx, vy)}; ``own``/``shared`` list ids."""
    ids = np.array(sorted(targets), dtype=int)
    tg = np.array([targets[i] for i in ids], dtype=float).reshape(-1, 4)
    own = set(ids.tolist()) if own is None else set(own)
    shared = set() if shared is None else set(shared)
    return LocalView(
        robot=robot, state=np.asarray(state, float), teammate_ids=np.zeros(0, int),
        teammates=np.zeros((0, 4)), teammate_observed_counts=np.zeros(0, int),
        target_ids=ids, targets=tg,
        observed_by_self=np.array([i in own for i in ids], bool),
        observed_by_teammate=np.array([i in shared for i in ids], bool), step=step)


EMPTY = {}


def test_dead_reckoning_and_forgetting_by_age():
    mem = TargetMemory("known")
    mem.record(view(0, {3: (100.0, 0.0, 10.0, -5.0)}))
    for step in (1, 4):
        v = view(step, EMPTY)
        mem.record(v)
        lost = mem.lost(v, max_age=4, dt=2.0, radius=1e9)
        assert lost.ids.tolist() == [3]
        # p + v * age * dt, velocity kept
        assert lost.states.tolist() == [[100.0 + 10.0 * 2 * step, -5.0 * 2 * step, 10.0, -5.0]]
    assert mem.lost(view(5, EMPTY), max_age=4, dt=2.0, radius=1e9).ids.size == 0
    assert mem.remembered(0) == ()  # forgotten for good


@pytest.mark.parametrize("center, kept", [(None, [1]), ((900.0, 0.0), [2])])
def test_forgetting_outside_the_disc(center, kept):
    mem = TargetMemory("known")
    mem.record(view(0, {1: (100.0, 0.0, 0.0, 0.0), 2: (1000.0, 0.0, 0.0, 0.0)}))
    c = None if center is None else np.array(center)
    lost = mem.lost(view(1, EMPTY), max_age=10, dt=1.0, radius=500.0, center=c)
    assert lost.ids.tolist() == kept
    assert mem.remembered(0) == tuple(kept)


def test_record_rules_differ_only_in_when_a_target_enters():
    targets = {0: (0.0, 0.0, 1.0, 0.0), 1: (2800.0, 0.0, 1.0, 0.0)}
    known, observed = TargetMemory("known"), TargetMemory("observed")
    first = view(0, targets, own=[0])       # target 1 only known (e.g. a teammate observes it)
    for m in (known, observed):
        m.record(first)
    assert known.remembered(0) == (0, 1) and observed.remembered(0) == (0,)
    # Once remembered, merely knowing the target refreshes it under both rules.
    later = view(3, {0: (50.0, 0.0, 2.0, 0.0)}, own=[], shared=[0])
    for m in (known, observed):
        m.record(later)
        lost = m.lost(view(4, EMPTY), max_age=10, dt=1.0, radius=1e9)
        row = lost.ids.tolist().index(0)
        assert lost.states[row].tolist() == [52.0, 0.0, 2.0, 0.0]  # from step 3's sighting
        assert lost.shared[row]


def test_targets_in_view_are_not_lost_and_order_is_first_remembered():
    mem = TargetMemory("known")
    mem.record(view(0, {5: (0.0, 0.0, 0.0, 0.0)}))
    mem.record(view(1, {2: (0.0, 0.0, 0.0, 0.0), 5: (1.0, 0.0, 0.0, 0.0)}))
    v = view(2, {5: (2.0, 0.0, 0.0, 0.0)})
    assert mem.lost(v, max_age=10, dt=1.0, radius=1e9).ids.tolist() == [2]
    assert mem.lost(view(3, EMPTY), max_age=10, dt=1.0, radius=1e9).ids.tolist() == [5, 2]


def test_memories_are_per_robot_and_cleared():
    mem = TargetMemory("observed")
    mem.record(view(0, {1: (0.0, 0.0, 0.0, 0.0)}, robot=0))
    assert mem.remembered(0) == (1,) and mem.remembered(1) == ()
    mem.clear()
    assert mem.remembered(0) == ()


def test_unknown_record_rule():
    with pytest.raises(ValueError, match="known, observed"):
        TargetMemory("all")  # type: ignore[arg-type]


class DictMemory:
    """The memory as it was first written (one dict of sightings per robot): the
    reference the array implementation is held to."""

    def __init__(self, record):
        self.rule, self.mem = record, {}

    def record(self, view):
        mem = self.mem.setdefault(view.robot, {})
        for tid, st, own, mate in zip(view.target_ids.tolist(), view.targets,
                                      view.observed_by_self.tolist(),
                                      view.observed_by_teammate.tolist()):
            if self.rule == "known" or own or tid in mem:
                mem[tid] = (st.copy(), view.step, bool(mate))

    def lost(self, view, max_age, dt, radius, center=None):
        mem = self.mem.setdefault(view.robot, {})
        seen = set(view.target_ids.tolist())
        ids, states, shared, steps = [], [], [], []
        for tid in [t for t in mem if t not in seen]:
            st, step, mate = mem[tid]
            age = view.step - step
            pred = st[0:2] + st[2:4] * (age * dt)
            off = pred if center is None else pred - center
            if age > max_age or np.hypot(off[0], off[1]) > radius:
                del mem[tid]
                continue
            ids.append(tid)
            states.append(np.concatenate([pred, st[2:4]]))
            shared.append(mate)
            steps.append(step)
        return (np.array(ids, dtype=int), np.array(states, dtype=float).reshape(-1, 4),
                np.array(shared, dtype=bool), np.array(steps, dtype=int))


@pytest.mark.parametrize("rule", ["known", "observed"])
def test_array_memory_equals_the_dict_reference_over_random_runs(rule):
    rng = np.random.default_rng(11)
    mem, ref = TargetMemory(rule), DictMemory(rule)
    for step in range(150):
        for robot in range(3):
            ids = np.flatnonzero(rng.random(40) < 0.3)
            rng.shuffle(ids)                       # views list targets in any order
            tg = np.column_stack([rng.normal(0.0, 2000.0, (ids.size, 2)),
                                  rng.normal(0.0, 80.0, (ids.size, 2))])
            v = LocalView(robot=robot, state=np.zeros(4), teammate_ids=np.zeros(0, int),
                          teammates=np.zeros((0, 4)),
                          teammate_observed_counts=np.zeros(0, int), target_ids=ids,
                          targets=tg, observed_by_self=rng.random(ids.size) < 0.5,
                          observed_by_teammate=rng.random(ids.size) < 0.3, step=step)
            mem.record(v)
            ref.record(v)
            center = rng.normal(0.0, 500.0, 2) if robot == 1 else None
            got = mem.lost(v, 15, 1.0, 4000.0, center)
            want = ref.lost(v, 15, 1.0, 4000.0, center)
            for a, b in zip((got.ids, got.states, got.shared, got.seen), want):
                assert a.dtype == b.dtype and np.array_equal(a, b)
            assert mem.remembered(robot) == tuple(ref.mem[robot])
