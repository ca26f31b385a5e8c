"""Who hears whom, and when: the simulator's one network layer.

Everything robots learn from each other passes here: the teammate states and the
targets teammates observe that the knowledge rules of :mod:`cmommt.sim.views` put into a
robot's view (through :meth:`RangeChannel.links`), and the messages decentralized
controllers send each other (through :class:`Network`).  A controller never decides who
hears it; it hands its :class:`Message` to the network and reads what the network put in
its inbox.

A channel model is a small frozen dataclass.  The seed's rule is :class:`RangeChannel`
with the scenario's communication range R3 (:func:`channel_of`): a single hop, from
every robot to every other robot within R3 at the time of sending, nothing lost, nothing
delayed.  Delivery semantics that every channel keeps:

* a message is stamped with its sender and the step it was sent at;
* its recipients are fixed at the time of sending, from the robots' positions then
  (and, for a message with a ``reach``, also no farther than that);
* a message is due at the receiver at the step the channel says (the seed's channel:
  the step it was sent at, no delay);
* a robot's inbox holds what is due and reached it since it last read its inbox, in the
  order of the senders' indices (then of sending), and reading empties it.

So a robot that acts once per step reads, at step ``t``, what the others sent after its
own action at ``t - 1``: the messages of step ``t - 1`` when all robots act at once, and
also the messages of step ``t`` of the robots acting before it when they act in turn
(:class:`cmommt.sim.team.Team`).

Channel models beyond the seed's (relaying, delay, loss, a bound on a message's size)
are further channel classes on this seam: they decide the recipients and the due step
of each message in :meth:`Network.send`; controllers see only their inboxes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cmommt.config import Scenario
from cmommt.validation import check_int, check_real

__all__ = ["Message", "Network", "RangeChannel", "channel_of"]


@dataclass(frozen=True, eq=False)
class Message:
    """What one robot sends at one step; controllers subclass it with their content.

    Attributes
    ----------
    sender : int
        The sending robot's index.
    step : int
        The step it was sent at (its age at the receiver is the receiver's step minus
        this).
    reach : float or None
        [units] The sender's own transmit range, keyword only: the message goes no
        farther than this nor than the channel carries; ``None``: as far as the channel
        carries.
    """

    sender: int
    step: int
    reach: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        check_int("message.sender", self.sender, 0)
        check_int("message.step", self.step, 0)
        if self.reach is not None:
            check_real("message.reach", self.reach, 0.0, lo_open=False)


@dataclass(frozen=True)
class RangeChannel:
    """Single hop within ``range``, no delay, no loss: the seed's rule with ``range`` = R3.

    Attributes
    ----------
    range : float
        [units] Largest distance between two robots that hear each other ("within" is
        ``<=``).
    """

    range: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "range", check_real("channel.range", self.range, 0.0))

    def due(self, message: Message) -> int:
        """The step at which ``message`` reaches its recipients: the step it was sent."""
        return message.step

    def links(self, distances: np.ndarray) -> np.ndarray:
        """``(n, n)`` bool: robot ``i`` hears robot ``j`` now (``i != j``).

        Parameters
        ----------
        distances : (n, n) array
            Robot-robot distances [units] at this step.
        """
        hears = distances <= self.range
        np.fill_diagonal(hears, False)
        return hears


def channel_of(scenario: Scenario) -> RangeChannel:
    """The channel of a scenario: today always the seed's, single hop within R3."""
    return RangeChannel(scenario.communication_range)


class Network:
    """Delivers the messages of one run over a channel (semantics: module docstring).

    Parameters
    ----------
    channel : RangeChannel
        Who hears whom.
    n_robots : int
        Robots of the run (indices ``0 .. n_robots - 1``).
    """

    def __init__(self, channel: RangeChannel, n_robots: int) -> None:
        self.channel = channel
        self.n_robots = check_int("n_robots", n_robots, 1)
        # Per robot: (due step, message) not read yet.
        self._inboxes: list[list[tuple[int, Message]]] = [[] for _ in range(self.n_robots)]

    def send(self, messages: Sequence[Message], distances: np.ndarray) -> None:
        """Hand ``messages`` to their recipients, fixed now from ``distances`` ``(n, n)``."""
        if not messages:
            return
        hears = self.channel.links(distances)
        for msg in messages:
            if not 0 <= msg.sender < self.n_robots:
                raise ValueError(f"message.sender: must be a robot index in "
                                 f"[0, {self.n_robots - 1}], got {msg.sender}")
            to = hears[msg.sender]
            if msg.reach is not None:
                to = to & (distances[msg.sender] <= msg.reach)
            due = self.channel.due(msg)
            for r in np.flatnonzero(to).tolist():
                self._inboxes[r].append((due, msg))

    def receive(self, robot: int, step: int) -> tuple[Message, ...]:
        """What is due at ``step`` and reached ``robot`` since its last call, by sender
        index, then sending order; what is not due yet stays for a later call."""
        box = self._inboxes[robot]
        self._inboxes[robot] = [(d, m) for d, m in box if d > step]
        return tuple(sorted((m for d, m in box if d <= step), key=lambda m: m.sender))
