"""Controllers age what the channel delivers late (issue 31): a target known from a
teammate's report is remembered as seen when the report was sent, and an older report
never overwrites a newer sighting."""

from __future__ import annotations

import numpy as np

from cmommt.controllers.memory import TargetMemory
from cmommt.sim.views import LocalView


def _view(step, tid, state, age):
    return LocalView(robot=0, state=np.zeros(4), teammate_ids=np.zeros(0, int),
                     teammates=np.zeros((0, 4)), teammate_observed_counts=np.zeros(0, int),
                     target_ids=np.array([tid]), targets=np.array([state], float),
                     observed_by_self=np.array([False]),
                     observed_by_teammate=np.array([True]), step=step,
                     teammate_ages=np.zeros(0, int), target_ages=np.array([age]))


def _empty(step):
    return LocalView(robot=0, state=np.zeros(4), teammate_ids=np.zeros(0, int),
                     teammates=np.zeros((0, 4)), teammate_observed_counts=np.zeros(0, int),
                     target_ids=np.zeros(0, int), targets=np.zeros((0, 4)),
                     observed_by_self=np.zeros(0, bool),
                     observed_by_teammate=np.zeros(0, bool), step=step)


def test_reported_target_is_remembered_as_old_as_its_report():
    mem = TargetMemory(record="known")
    mem.record(_view(10, 7, [100.0, 0, 10, 0], age=3))
    assert mem.sightings(0)[7].step == 7
    # Lost at step 12: dead-reckoned over 5 steps from the report, not 2 from receipt.
    lost = mem.lost(_empty(12), max_age=50, dt=1.0, radius=1e9)
    np.testing.assert_array_equal(lost.states[0, :2], [150.0, 0.0])
    # Forgotten 4 steps earlier than a sighting at step 10 would be.
    mem.record(_view(13, 7, [100.0, 0, 10, 0], age=3))
    assert mem.lost(_empty(61), max_age=50, dt=1.0, radius=1e9).ids.size == 0


def test_older_report_does_not_overwrite_a_newer_sighting():
    mem = TargetMemory(record="known")
    mem.record(_view(10, 7, [500.0, 0, 0, 0], age=0))
    mem.record(_view(11, 7, [100.0, 0, 0, 0], age=4))     # sent at step 7
    s = mem.sightings(0)[7]
    assert s.step == 10 and s.state[0] == 500.0
    mem.record(_view(12, 7, [300.0, 0, 0, 0], age=1))     # sent at 11: newer
    assert mem.sightings(0)[7].step == 11


def test_hand_built_views_are_current():
    v = _empty(3)
    assert v.teammate_ages.shape == (0,) and v.target_ages.shape == (0,)
    w = LocalView(robot=0, state=np.zeros(4), teammate_ids=np.array([1]),
                  teammates=np.zeros((1, 4)), teammate_observed_counts=np.array([0]),
                  target_ids=np.array([2, 3]), targets=np.zeros((2, 4)),
                  observed_by_self=np.zeros(2, bool), observed_by_teammate=np.zeros(2, bool))
    assert w.teammate_ages.tolist() == [0] and w.target_ages.tolist() == [0, 0]


def test_plan_message_is_cut_by_its_own_rule():
    from cmommt.controllers.coop_messages import PlanMessage
    from cmommt.sim.network import Network, RangeChannel
    msg = PlanMessage(0, 5, positions=np.zeros((4, 2)), claim_ids=np.array([3, 4]),
                      claims=np.ones((4, 2), bool), target_ids=np.array([3, 4, 9]),
                      target_states=np.arange(12.0).reshape(3, 4),
                      target_seen=np.array([5, 5, 2]))
    assert msg.size == 9
    cut = msg.truncated(7)
    assert cut is not None and cut.size == 7
    assert cut.claim_ids.tolist() == [3, 4] and cut.claims.shape == (4, 2)
    assert cut.target_ids.tolist() == [3] and cut.target_states.shape == (1, 4)
    assert msg.truncated(3) is None                      # the plan alone does not fit
    d = np.array([[0.0, 1.0], [1.0, 0.0]])
    for bound, want in ((9, 9), (5, 5), (3, None)):
        net = Network(RangeChannel(5000.0, max_items=bound), 2)
        net.send([msg], d)
        got = net.receive(1, 5)
        assert (got[0].size if got else None) == want
