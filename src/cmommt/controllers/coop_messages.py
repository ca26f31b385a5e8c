"""The messages of ``mpc-coop``: a robot's plan, its claims and its first-hand targets.

Every step each robot of :mod:`cmommt.controllers.mpc_coop` sends one
:class:`PlanMessage`; the network (:mod:`cmommt.sim.network`) decides who receives it.
A receiver reads a message at its own step: :meth:`PlanMessage.positions_at` and
:meth:`PlanMessage.claims_at` shift the sender's plan to it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from cmommt.sim.network import Message

__all__ = ["PlanMessage"]


@dataclass(frozen=True, eq=False)
class PlanMessage(Message):
    """What one robot sends at the end of one step (every array is a copy).

    ``sender`` is also the robot's priority (lower index, higher priority); ``step`` is
    the step ``t`` of the plan's ``k = 0``; ``reach`` is ``message_range``.

    Attributes
    ----------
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
        Global ids of the targets of the sender's group (empty without one).
    """

    positions: np.ndarray
    claim_ids: np.ndarray
    claims: np.ndarray
    target_ids: np.ndarray
    target_states: np.ndarray
    target_seen: np.ndarray
    group_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def size(self) -> int:
        """Entries counted by ``channel.max_items``: plan points, claimed targets and
        reported targets (the group's ids are a header)."""
        return int(self.positions.shape[0] + self.claim_ids.size + self.target_ids.size)

    def truncated(self, max_items: int) -> PlanMessage | None:
        """The whole plan, then as many claims, then reported targets (in the sender's
        order, closest first) as fit; ``None`` if the plan alone does not fit."""
        room = max_items - self.positions.shape[0]
        if room < 0:
            return None
        n_claims = min(self.claim_ids.size, room)
        n_targets = min(self.target_ids.size, room - n_claims)
        return dataclasses.replace(
            self, claim_ids=self.claim_ids[:n_claims], claims=self.claims[:, :n_claims],
            target_ids=self.target_ids[:n_targets],
            target_states=self.target_states[:n_targets],
            target_seen=self.target_seen[:n_targets])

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
