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
