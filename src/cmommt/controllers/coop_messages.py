"""The messages of ``mpc-coop``: a robot's plan, its claims and its first-hand targets.

Every step each robot of :mod:`cmommt.controllers.mpc_coop` sends one
:class:`PlanMessage`; the network (:mod:`cmommt.sim.network`) decides who receives it.
A receiver reads a message at its own step: :meth:`PlanMessage.positions_at` and
:meth:`PlanMessage.claims_at` shift the sender's plan to it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cmommt.sim.network import Message

__all__ = ["ClaimsHeard", "ColumnIndex", "PlanMessage", "claims_heard"]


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

    def claims_on(self, index: ColumnIndex, step: int, horizon: int, persist: bool
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The claims on the receiver's candidates only: ``(cols, claimed)``.

        ``cols`` are the columns of ``index`` this message claims (each once) and
        ``claimed[:, j]`` is :meth:`claims_at`'s column ``cols[j]``: the same values, at
        a cost in the claims, not in the receiver's candidates.
        """
        keys = self.claim_ids
        if keys.size == 0 or index.size == 0:
            return np.zeros(0, dtype=int), np.zeros((horizon + 1, 0), dtype=bool)
        cols = index.find(keys)
        hit = cols >= 0
        if keys.size > 1:  # an id listed twice: its last column, as claims_at reads it
            _, rev = np.unique(keys[::-1], return_index=True)
            last = np.zeros(keys.size, dtype=bool)
            last[keys.size - 1 - rev] = True
            hit &= last
        qs = np.flatnonzero(hit)
        n_own = self.claims.shape[0] - 1
        k = np.arange(horizon + 1) + (step - self.step)
        claimed = self.claims[np.minimum(k, n_own)][:, qs]
        if not persist:
            claimed &= (k <= n_own)[:, None]
        return cols[qs], claimed


class ColumnIndex:
    """Where each of a receiver's (distinct) target ids sits, for :meth:`PlanMessage.claims_on`.

    Built once per step from the candidate ids; :meth:`find` looks keys up by binary
    search.
    """

    def __init__(self, ids: np.ndarray) -> None:
        ids = np.asarray(ids)
        self.size = int(ids.size)
        self._order = np.argsort(ids, kind="stable")
        self._sorted = ids[self._order]

    def find(self, keys: np.ndarray) -> np.ndarray:
        """``(len(keys),)`` column of each key, -1 where it is not among the ids."""
        if self.size == 0:
            return np.full(len(keys), -1, dtype=int)
        pos = np.minimum(np.searchsorted(self._sorted, keys), self.size - 1)
        return np.where(self._sorted[pos] == keys, self._order[pos], -1)


@dataclass(frozen=True, eq=False)
class ClaimsHeard:
    """Every claim of an inbox on a receiver's candidates, one column per (message, target).

    Attributes
    ----------
    cols : (Q,) int array
        The candidate column claimed.
    senders : (Q,) int array
        The claiming message's sender.
    claimed : (N+1, Q) bool array
        :meth:`PlanMessage.claims_at` of that message, at that column.
    positions : (N+1, Q, 2) array
        :meth:`PlanMessage.positions_at` of that message.
    """

    cols: np.ndarray
    senders: np.ndarray
    claimed: np.ndarray
    positions: np.ndarray


def claims_heard(inbox: Sequence[PlanMessage], index: ColumnIndex, step: int,
                 horizon: int, persist: bool) -> ClaimsHeard:
    """The claims of every message of ``inbox`` on the ids of ``index``, read at ``step``.

    One lookup for all messages (a message's id listed twice counts at its last
    column, as :meth:`PlanMessage.claims_at` reads it); the per-message work is two
    slices.
    """
    n = horizon + 1
    sizes = np.array([m.claim_ids.size for m in inbox], dtype=int)
    if not sizes.sum() or index.size == 0:
        return ClaimsHeard(np.zeros(0, dtype=int), np.zeros(0, dtype=int),
                           np.zeros((n, 0), dtype=bool), np.zeros((n, 0, 2)))
    owner = np.repeat(np.arange(len(inbox)), sizes)
    keys = np.concatenate([m.claim_ids for m in inbox]).astype(int)
    cols = index.find(keys)
    # The last listing of each (message, id): the first in the reversed order.
    rev = np.lexsort((keys[::-1], owner[::-1]))
    pairs = np.column_stack([owner[::-1], keys[::-1]])[rev]
    first = np.ones(rev.size, dtype=bool)
    first[1:] = (pairs[1:] != pairs[:-1]).any(axis=1)
    last = np.zeros(keys.size, dtype=bool)
    last[keys.size - 1 - rev[first]] = True
    rows = np.flatnonzero((cols >= 0) & last)
    own_rows = owner[rows]
    senders = np.array([m.sender for m in inbox], dtype=int)[own_rows]
    offset = step - np.array([m.step for m in inbox], dtype=int)     # (M,)
    plans = [m.positions for m in inbox]
    claims = [m.claims for m in inbox]
    if len({a.shape[0] for a in plans}) == 1 and len({a.shape[0] for a in claims}) == 1:
        # One horizon for all (a team of one controller): every message at once.
        k = np.arange(n)
        n_pos, n_own = plans[0].shape[0] - 1, claims[0].shape[0] - 1
        at = np.minimum(k[None, :] + offset[own_rows, None], n_pos)   # (Q, N+1)
        pos = np.stack(plans)[own_rows[:, None], at].transpose(1, 0, 2)
        kq = k[:, None] + offset[own_rows][None, :]                     # (N+1, Q)
        all_claimed = np.concatenate(claims, axis=1)[np.minimum(kq, n_own), rows[None, :]]
        if not persist:
            all_claimed &= kq <= n_own
    else:
        claimed, positions = [], []
        for m in inbox:
            n_own = m.claims.shape[0] - 1
            km = np.arange(n) + (step - m.step)
            cm = m.claims[np.minimum(km, n_own)]
            if not persist:
                cm = cm & (km <= n_own)[:, None]
            claimed.append(cm)
            positions.append(m.positions_at(step, horizon))
        all_claimed = np.concatenate(claimed, axis=1)[:, rows]
        pos = np.stack(positions)[own_rows].transpose(1, 0, 2)
    return ClaimsHeard(cols[rows], senders, all_claimed, pos)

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
