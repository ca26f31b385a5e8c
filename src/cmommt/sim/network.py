"""Who hears whom, and when: the simulator's one network layer.

Everything robots learn from each other passes here: the reports (a teammate's state,
its observed count, the targets it holds) that the knowledge rules of
:mod:`cmommt.sim.views` put into a robot's view, and the messages decentralized
controllers send each other (through :class:`Network`).  A controller never decides who
hears it; it hands its :class:`Message` to the network and reads what the network put in
its inbox.

A channel model is a small frozen dataclass built by :func:`channel_of` from
``Scenario.channel`` and R3 (``Scenario.communication_range``):

:class:`RangeChannel` (``topology = "range"``, the seed's rule)
    A single hop from the sender to every robot within R3 at the time of sending.
:class:`MeshChannel` (``"mesh"``)
    Relayed over the graph of robots within R3 of each other at the time of sending: a
    robot ``h`` hops away receives it ``delay + hop_delay * (h - 1)`` steps after it was
    sent; robots outside the sender's connected component never do.
:class:`BroadcastChannel` (``"broadcast"``, infrastructure)
    Every robot, ``delay`` steps after sending, whatever the distance.

Delivery semantics that every channel keeps:

* a message is stamped with its sender and the step it was sent at;
* its recipients and their due steps are fixed at the time of sending, from the robots'
  positions then (and, for a message with a ``reach``, no farther than that from the
  sender);
* a robot's inbox holds what is due and reached it since it last read its inbox, in the
  order of the senders' indices (then of sending), and reading empties it.

Loss is per directed link and step (:class:`LinkLoss`): whether link ``k -> i`` is up at
step ``s`` is one draw, the same for everything sent over it at ``s`` (a report and a
message of one step share their fate), from the run's channel stream
(:data:`cmommt.sim.world.CHANNEL_STREAM`) and only when the channel can lose anything.
The Gilbert-Elliott burst model keeps one good/bad state per link, advanced once per
step.  A relayed (``mesh``) delivery needs every link of its path up; the hop counts are
those of the graph of links up at the step of sending.

A silent robot (fault ``silent``, or a ``breakdown``: :func:`channel_of`) sends nothing
from its fault's step on: neither its messages nor its reports arrive, nor does it relay
others' (it still hears).  ``max_items`` bounds one message's
entries (:attr:`Message.size`): the network asks a larger message for
:meth:`Message.truncated` and drops it if that is still too large.

So a robot that acts once per step reads, at step ``t``, what the others sent after its
own action at ``t - 1`` and is due by ``t``: with no delay, the messages of step
``t - 1`` when all robots act at once, and also the messages of step ``t`` of the robots
acting before it when they act in turn (:class:`cmommt.sim.team.Team`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from cmommt.config import Scenario
from cmommt.validation import check_int, check_real

__all__ = ["BroadcastChannel", "ChannelModel", "LinkDraws", "LinkLoss", "MeshChannel",
           "Message", "Network", "RangeChannel", "channel_of", "link_draws",
           "silent_from"]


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

    @property
    def size(self) -> int:
        """Entries the message carries (teammates, targets, plan points), what
        ``channel.max_items`` bounds; a message with only its header carries 0."""
        return 0

    def truncated(self, max_items: int) -> Message | None:
        """This message cut to at most ``max_items`` entries, or ``None`` if it cannot be
        cut; a subclass with entries says which ones it keeps (default: itself if it
        fits, else ``None``, so the network drops it)."""
        return self if self.size <= max_items else None


@dataclass(frozen=True)
class LinkLoss:
    """Loss per directed link and step; the defaults lose nothing.

    Attributes
    ----------
    loss : float
        Probability that a link is down at a step (in the good state).
    burst_enter, burst_exit : float
        Gilbert-Elliott: probability per step that a link in the good state turns bad,
        and that a link in the bad state turns good (``burst_enter = 0``: no bursts).
    burst_loss : float
        Probability that a link in the bad state is down at a step.
    """

    loss: float = 0.0
    burst_enter: float = 0.0
    burst_exit: float = 1.0
    burst_loss: float = 1.0

    def __post_init__(self) -> None:
        for name in ("loss", "burst_enter", "burst_exit", "burst_loss"):
            check_real(f"channel.{name}", getattr(self, name), 0.0, 1.0, lo_open=False)

    @property
    def bursty(self) -> bool:
        """Links have a good/bad state (``burst_enter > 0``)."""
        return self.burst_enter > 0.0

    @property
    def lossless(self) -> bool:
        """Nothing is ever lost (no draw is needed)."""
        return self.loss == 0.0 and (not self.bursty or self.burst_loss == 0.0)

    @property
    def bad_fraction(self) -> float:
        """Stationary probability of the bad state, ``enter / (enter + exit)``."""
        if not self.bursty:
            return 0.0
        return self.burst_enter / (self.burst_enter + self.burst_exit)

    @property
    def stationary_loss(self) -> float:
        """Long-run fraction of link-steps down."""
        b = self.bad_fraction
        return (1.0 - b) * self.loss + b * self.burst_loss


#: ``up(step, senders, receivers) -> bool array``: the directed links up at a step.
LinkUp = Callable[[int, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RangeChannel:
    """Single hop within ``range``: the seed's rule with ``range`` = R3 and the defaults.

    Attributes
    ----------
    range : float
        [units] Largest distance between two robots that hear each other ("within" is
        ``<=``).
    delay : int
        [steps] From sending to delivery.
    loss : LinkLoss
        Per-link loss.
    max_items : int or None
        Largest :attr:`Message.size` delivered; ``None``: no bound.
    silent : tuple of (robot, step)
        Robots that send nothing from that step on.
    """

    range: float
    delay: int = 0
    loss: LinkLoss = field(default_factory=LinkLoss)
    max_items: int | None = None
    silent: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "range", check_real("channel.range", self.range, 0.0))
        _check_common(self)

    def due(self, message: Message) -> int:
        """The step at which ``message`` reaches its direct recipients."""
        return message.step + self.delay

    def links(self, distances: np.ndarray) -> np.ndarray:
        """``(n, n)`` bool: robot ``i`` is within range of robot ``j`` now (``i != j``).

        Parameters
        ----------
        distances : (n, n) array
            Robot-robot distances [units] at this step.
        """
        hears = distances <= self.range
        np.fill_diagonal(hears, False)
        return hears

    def deliveries(self, senders: np.ndarray, pairs: tuple[np.ndarray, np.ndarray],
                   n_robots: int, step: int, up: LinkUp | None,
                   relays: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(sender, receiver, due)`` of what ``senders`` send at ``step``.

        Parameters
        ----------
        senders : (s,) int array
            Distinct sending robots (silent ones already removed).
        pairs : ((p,), (p,)) int arrays
            Every ordered pair ``(i, k)``, ``i != k``, of robots within range now.
        n_robots : int
            Robots of the run.
        step : int
            The step of sending.
        up : callable or None
            The links up (``None``: all).
        relays : (n,) bool array, optional
            ``mesh``: the robots whose transmitters work (a silent robot relays
            nothing); ``None``: all.
        """
        a, b = pairs
        sel = np.isin(a, senders)
        a, b = a[sel], b[sel]
        if up is not None:
            ok = up(step, a, b)
            a, b = a[ok], b[ok]
        return a, b, np.full(a.shape[0], step + self.delay, dtype=np.int64)


@dataclass(frozen=True)
class MeshChannel:
    """Relayed over the graph of robots within ``range`` at the time of sending.

    A robot ``h`` hops from the sender receives ``delay + hop_delay * (h - 1)`` steps
    after sending (attributes as :class:`RangeChannel`, plus ``hop_delay``).
    """

    range: float
    delay: int = 0
    hop_delay: int = 1
    loss: LinkLoss = field(default_factory=LinkLoss)
    max_items: int | None = None
    silent: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "range", check_real("channel.range", self.range, 0.0))
        check_int("channel.hop_delay", self.hop_delay, 0, 1_000_000)
        _check_common(self)

    def deliveries(self, senders: np.ndarray, pairs: tuple[np.ndarray, np.ndarray],
                   n_robots: int, step: int, up: LinkUp | None,
                   relays: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`RangeChannel.deliveries`, relayed by breadth-first search over the
        links up at ``step`` from robots that can transmit (``relays``)."""
        a, b = pairs
        if relays is not None:
            keep = relays[a]
            a, b = a[keep], b[keep]
        if up is not None:
            ok = up(step, a, b)
            a, b = a[ok], b[ok]
        if senders.size == 0 or a.size == 0:
            e = np.zeros(0, dtype=np.int64)
            return e, e, e
        graph = csr_matrix((np.ones(a.shape[0]), (a, b)), shape=(n_robots, n_robots))
        hops = shortest_path(graph, method="D", directed=True, unweighted=True,
                             indices=senders)
        hops = np.atleast_2d(hops)
        row, recv = np.nonzero(np.isfinite(hops) & (hops > 0))
        h = hops[row, recv].astype(np.int64)
        due = step + self.delay + self.hop_delay * (h - 1)
        return senders[row].astype(np.int64), recv.astype(np.int64), due


@dataclass(frozen=True)
class BroadcastChannel:
    """Infrastructure: every robot hears every robot, ``delay`` steps after sending
    (attributes as :class:`RangeChannel`, without a range)."""

    delay: int = 0
    loss: LinkLoss = field(default_factory=LinkLoss)
    max_items: int | None = None
    silent: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        _check_common(self)

    def deliveries(self, senders: np.ndarray, pairs: tuple[np.ndarray, np.ndarray],
                   n_robots: int, step: int, up: LinkUp | None,
                   relays: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`RangeChannel.deliveries`, to every other robot (``pairs`` unused)."""
        a = np.repeat(senders.astype(np.int64), n_robots)
        b = np.tile(np.arange(n_robots, dtype=np.int64), senders.shape[0])
        keep = a != b
        a, b = a[keep], b[keep]
        if up is not None:
            ok = up(step, a, b)
            a, b = a[ok], b[ok]
        return a, b, np.full(a.shape[0], step + self.delay, dtype=np.int64)


ChannelModel = RangeChannel | MeshChannel | BroadcastChannel


def _check_common(c: ChannelModel) -> None:
    """What every topology shares: the delay, the loss, the bound, the silent robots."""
    check_int("channel.delay", c.delay, 0, 1_000_000)
    if c.max_items is not None:
        check_int("channel.max_items", c.max_items, 1, 10_000_000)
    if not isinstance(c.loss, LinkLoss):
        raise TypeError(f"loss: must be a LinkLoss, got {c.loss!r}")
    for robot, step in c.silent:
        check_int("fault.robot", robot, 0)
        check_int("fault.step", step, 0)


def silent_from(channel: ChannelModel, n_robots: int) -> np.ndarray:
    """``(n,)`` int: the first step each robot is silent (the largest int64 if never)."""
    out = np.full(n_robots, np.iinfo(np.int64).max, dtype=np.int64)
    for robot, step in channel.silent:
        if robot < n_robots:
            out[robot] = min(int(out[robot]), step)
    return out


def channel_of(scenario: Scenario) -> ChannelModel:
    """The channel of a scenario: ``Scenario.channel`` with R3 and the silent robots
    (the defaults: the seed's :class:`RangeChannel`, single hop within R3).

    A robot is silent from the step of its ``silent`` fault and from the step of its
    ``breakdown``, whichever comes first: a broken-down robot is out of the team, so it
    sends, and relays, nothing from its step on (:mod:`cmommt.sim.world`).
    """
    c = scenario.channel
    loss = LinkLoss(c.loss, c.burst_enter, c.burst_exit, c.burst_loss)
    quiet = dict(scenario.faults_of("silent"))
    for robot, step in scenario.faults_of("breakdown").items():
        quiet[robot] = min(step, quiet.get(robot, step))
    silent = tuple(sorted(quiet.items()))
    if c.topology == "mesh":
        return MeshChannel(scenario.communication_range, c.delay, c.hop_delay, loss,
                           c.max_items, silent)
    if c.topology == "broadcast":
        return BroadcastChannel(c.delay, loss, c.max_items, silent)
    return RangeChannel(scenario.communication_range, c.delay, loss, c.max_items, silent)


# --------------------------------------------------------------------------- link draws
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _uniform(key: np.uint64, counter: np.ndarray) -> np.ndarray:
    """SplitMix64's output for ``counter`` under ``key``, as floats in [0, 1).

    A counter-based draw: the number of link ``(k, i)`` at step ``s`` depends on nothing
    else, so it costs only the links asked for (a robot's neighbours, not all pairs),
    and every user of the channel in a run (views and messages) sees the same links up.
    """
    z = key + (counter.astype(np.uint64) + np.uint64(1)) * _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


class LinkDraws:
    """Which directed links are up at each step of one run (:class:`LinkLoss`).

    Parameters
    ----------
    loss : LinkLoss
        The loss model.
    n_robots : int
        Robots of the run.
    rng : numpy.random.Generator
        The run's channel stream (:func:`cmommt.sim.world.extra_stream` with
        ``CHANNEL_STREAM``); one 64-bit key is drawn from it, on first use.
    """

    def __init__(self, loss: LinkLoss, n_robots: int, rng: np.random.Generator) -> None:
        self.loss = loss
        self.n = int(n_robots)
        self._rng = rng
        self._key: np.uint64 | None = None
        # Gilbert-Elliott: every link's state, at step self._at (all links: a link's
        # state moves also while nothing is sent over it).
        self._bad: np.ndarray | None = None
        self._at = -1

    def _counter(self, step: int, salt: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return ((np.int64(step) * self.n + a) * self.n + b) * 2 + salt

    def _draw(self, step: int, salt: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self._key is None:
            self._key = np.uint64(self._rng.integers(0, 2**63, dtype=np.int64))
        return _uniform(self._key, self._counter(step, salt, a, b))

    def _advance(self, step: int) -> np.ndarray:
        if step < self._at:
            raise ValueError(f"step: links are drawn forward in time, asked for step "
                             f"{step} after step {self._at}")
        lo = self.loss
        a, b = np.divmod(np.arange(self.n * self.n, dtype=np.int64), self.n)
        if self._bad is None:
            # Start in the stationary distribution, so the loss rate is the same at every
            # step (the draws of "step -1").
            self._bad = self._draw(0, 1, a, b) < lo.bad_fraction
            self._at = 0
        while self._at < step:
            self._at += 1
            u = self._draw(self._at, 1, a, b)
            self._bad = np.where(self._bad, u >= lo.burst_exit, u < lo.burst_enter)
        return self._bad.reshape(self.n, self.n)

    def up(self, step: int, senders: np.ndarray, receivers: np.ndarray) -> np.ndarray:
        """``(p,)`` bool: link ``senders[q] -> receivers[q]`` is up at ``step``."""
        a = np.asarray(senders, dtype=np.int64)
        b = np.asarray(receivers, dtype=np.int64)
        u = self._draw(step, 0, a, b)
        if not self.loss.bursty:
            return u >= self.loss.loss
        bad = self._advance(step)[a, b]
        return u >= np.where(bad, self.loss.burst_loss, self.loss.loss)


def link_draws(channel: ChannelModel, n_robots: int,
               rng: np.random.Generator | None) -> LinkDraws | None:
    """The run's :class:`LinkDraws`, or ``None`` when the channel loses nothing (then no
    draw is made)."""
    if channel.loss.lossless:
        return None
    if rng is None:
        raise ValueError("rng: a lossy channel needs the run's channel stream")
    return LinkDraws(channel.loss, n_robots, rng)


def range_pairs(channel: ChannelModel, distances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every ordered pair ``(i, k)``, ``i != k``, within the channel's range now (all
    pairs for :class:`BroadcastChannel`), from ``(n, n)`` distances."""
    if isinstance(channel, BroadcastChannel):
        near = np.ones(distances.shape, dtype=bool)
        np.fill_diagonal(near, False)
    else:
        near = channel.links(distances) if isinstance(channel, RangeChannel) else (
            distances <= channel.range)
        np.fill_diagonal(near, False)
    i, k = np.nonzero(near)
    return i.astype(np.int64), k.astype(np.int64)


class Network:
    """Delivers the messages of one run over a channel (semantics: module docstring).

    Parameters
    ----------
    channel : ChannelModel
        Who hears whom, and when.
    n_robots : int
        Robots of the run (indices ``0 .. n_robots - 1``).
    rng : numpy.random.Generator, optional
        The run's channel stream; needed only by a lossy channel.
    """

    def __init__(self, channel: ChannelModel, n_robots: int,
                 rng: np.random.Generator | None = None) -> None:
        self.channel = channel
        self.n_robots = check_int("n_robots", n_robots, 1)
        self._draws = link_draws(channel, self.n_robots, rng)
        self._silent = silent_from(channel, self.n_robots)
        # Per robot: (due step, message) not read yet.
        self._inboxes: list[list[tuple[int, Message]]] = [[] for _ in range(self.n_robots)]

    def send(self, messages: Sequence[Message], distances: np.ndarray) -> None:
        """Hand ``messages`` to their recipients, fixed now from ``distances`` ``(n, n)``."""
        if not messages:
            return
        ch = self.channel
        up = self._draws.up if self._draws is not None else None
        pairs: tuple[np.ndarray, np.ndarray] | None = None
        for msg in messages:
            if not 0 <= msg.sender < self.n_robots:
                raise ValueError(f"message.sender: must be a robot index in "
                                 f"[0, {self.n_robots - 1}], got {msg.sender}")
            if msg.step >= self._silent[msg.sender]:
                continue
            if ch.max_items is not None and msg.size > ch.max_items:
                cut = msg.truncated(ch.max_items)
                if cut is None or cut.size > ch.max_items:
                    continue
                msg = cut
            if pairs is None:
                pairs = range_pairs(ch, distances)
            _, to, due = ch.deliveries(np.array([msg.sender], dtype=np.int64), pairs,
                                       self.n_robots, msg.step, up, self._silent > msg.step)
            if msg.reach is not None:
                keep = distances[msg.sender, to] <= msg.reach
                to, due = to[keep], due[keep]
            for r, d in zip(to.tolist(), due.tolist(), strict=True):
                self._inboxes[r].append((d, msg))

    def receive(self, robot: int, step: int) -> tuple[Message, ...]:
        """What is due at ``step`` and reached ``robot`` since its last call, by sender
        index, then sending order; what is not due yet stays for a later call."""
        box = self._inboxes[robot]
        self._inboxes[robot] = [(d, m) for d, m in box if d > step]
        return tuple(sorted((m for d, m in box if d <= step), key=lambda m: m.sender))
