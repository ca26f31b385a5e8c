"""What each robot knows: local views built by the simulator from the global state.

Three knowledge rules (``Scenario.knowledge``):

``"sensing"`` (seed section 2.1/2.2)
    A robot knows the targets within its own sensing range R2, plus the targets sensed
    (within R2) by teammates within its communication range R3.
``"seed-4.2"`` (seed section 4.2, the comparison setup; default)
    A robot knows the targets it observes itself (within R1), plus the targets within its
    sensing range R2 that are observed (within R1) by some other robot.  The seed does not
    say how the robot learns that another robot observes a target; information travels by
    communication, so we count only observers within R3 (with the default ranges,
    R1 + R2 = 5600 > R3 = 5000, so this matters only at the rim).
``"global"`` (not in the seed; an oracle for analysis)
    Every robot knows every target.  It measures how much of a controller's distance to
    the static bound is owed to what the robots cannot know under the other rules.

Under every rule a robot knows the states (position and velocity) of its teammates
within R3 and, for each teammate, how many targets that teammate observes (which the
seed's follow rule of section 4 needs).  Distances are Euclidean; "within" means ``<=``.
Who hears whom ("within R3") is the network layer's answer
(:meth:`cmommt.sim.network.RangeChannel.links` of :func:`~cmommt.sim.network.channel_of`),
the same that delivers the controllers' messages.

What a robot learns from teammates travels over the scenario's channel
(:class:`Sharing`): at every step each robot sends a report (its state, its observed
count, and the targets it holds under the rule: those it observes under ``seed-4.2`` and
``global``, those it senses under ``sensing``, closest first, at most
``channel.max_items`` of them; each with its state as the robot sensed it, through the
sensor of :mod:`cmommt.sim.sensing`), and a view holds, per teammate, the newest report
that arrives at the view's step, with its age (``teammate_ages``).  A robot out of the
team (broken down) senses, sends and receives nothing and is nobody's teammate, also
by a report it sent before its step; the channel lists it as silent, so it relays
nothing either (:func:`~cmommt.sim.network.channel_of`).  A target known only from
a report carries the reported state and the report's age (``target_ages``); a target
the robot senses itself carries its own, current state (age 0).  Remembering older
reports is the controller's business.  With the seed's channel every report arrives at
the step it was sent, so every age is 0 and the views are those of the rules above, bit
for bit (that channel takes the direct path of :func:`build_views`; with a sensor other
than the seed's, the direct path of :func:`cmommt.sim.sensing.sensed_knowledge`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TypeGuard

import numpy as np

from cmommt.config import Scenario
from cmommt.sim.neighbours import Pairs, _expand, distances, pairs_within
from cmommt.sim.network import (ChannelModel, LinkDraws, MeshChannel, RangeChannel,
                                channel_of, link_draws, silent_from)
from cmommt.sim.sensing import detect, detection_range, knowledge_reach, sensed_knowledge

#: Above this many robot-target pairs a :class:`Geometry` finds neighbours through the
#: grid of :mod:`cmommt.sim.neighbours` instead of all-pairs distance matrices (below it
#: the matrices are faster; ``benchmarks/bench_sim.py`` measured the crossing).  Both give
#: the same pairs and distances bit for bit.
INDEX_MIN_PAIRS = 4096


_NO_AGES = np.zeros(0, dtype=np.int64)
_NO_AGES.flags.writeable = False


@dataclass(frozen=True, eq=False)
class LocalView:
    """One robot's knowledge at one step.

    Attributes
    ----------
    robot : int
        Index of the robot this view belongs to.
    state : (4,) array
        The robot's own ``(x, y, vx, vy)``.
    teammate_ids : (k,) int array
        Indices of the teammates within R3, sorted by distance (closest first).
    teammates : (k, 4) array
        Their states.
    teammate_observed_counts : (k,) int array
        How many targets each of those teammates observes (within R1).
    target_ids : (m,) int array
        Indices of the known targets, sorted by distance to the robot (closest first).
    targets : (m, 4) array
        Their states: the truth under the seed's sensor, else the sensed estimate (the
        robot's own, or the reporting teammate's; :mod:`cmommt.sim.sensing`).
    observed_by_self : (m,) bool array
        Known target is within this robot's R1 (and, under a sensor other than the
        seed's, detected by it).
    observed_by_teammate : (m,) bool array
        Known target is within R1 of at least one teammate within R3 (and, under a
        sensor other than the seed's, detected by it).
    step : int
        Simulation step of the view.
    teammate_ages : (k,) int array
        [steps] How old each teammate's state and count are (0: sent at ``step``).
    target_ages : (m,) int array
        [steps] How old each known target's state is (0: current).
    """

    robot: int
    state: np.ndarray
    teammate_ids: np.ndarray
    teammates: np.ndarray
    teammate_observed_counts: np.ndarray
    target_ids: np.ndarray
    targets: np.ndarray
    observed_by_self: np.ndarray
    observed_by_teammate: np.ndarray
    step: int = 0
    teammate_ages: np.ndarray = field(default_factory=lambda: _NO_AGES)
    target_ages: np.ndarray = field(default_factory=lambda: _NO_AGES)

    def __post_init__(self) -> None:
        # Views built before ages existed (and by hand) know everything as current.
        if self.teammate_ages.shape[0] != self.teammate_ids.shape[0] and \
                self.teammate_ages is _NO_AGES:
            object.__setattr__(self, "teammate_ages",
                               np.zeros(self.teammate_ids.shape[0], dtype=np.int64))
        if self.target_ages.shape[0] != self.target_ids.shape[0] and \
                self.target_ages is _NO_AGES:
            object.__setattr__(self, "target_ages",
                               np.zeros(self.target_ids.shape[0], dtype=np.int64))

    @property
    def n_teammates(self) -> int:
        return int(self.teammate_ids.shape[0])

    @property
    def n_targets(self) -> int:
        return int(self.target_ids.shape[0])


@dataclass(frozen=True, eq=False)
class Geometry:
    """Who is near whom at one step, computed once and shared by the views and the metric.

    On a small scene (at most :data:`INDEX_MIN_PAIRS` robot-target pairs) the all-pairs
    distance matrices ``rr`` and ``rt`` answer every question; on a larger one the pairs
    within a radius come from the grid of :mod:`cmommt.sim.neighbours` and the matrices
    are only built if someone asks for them.  The answers are the same bit for bit.

    Attributes
    ----------
    robots, targets : (nR, >= 2) and (nT, >= 2) arrays
        The states; the first two columns are the positions.
    indexed : bool
        Neighbours come from the grid (``False``: from the dense matrices).
    reach : float or None
        Radius [units] of the first robot-target query (the largest the step will need,
        so that smaller ones only filter it); ``None``: whatever is asked first.
    """

    robots: np.ndarray
    targets: np.ndarray
    indexed: bool = False
    reach: float | None = None
    _cache: dict[str, tuple[float, Pairs]] = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, robots: np.ndarray, targets: np.ndarray, reach: float | None = None,
           indexed: bool | None = None) -> Geometry:
        """The geometry of a state; ``indexed=None`` chooses by the scene's size."""
        if indexed is None:
            indexed = robots.shape[0] * targets.shape[0] > INDEX_MIN_PAIRS
        return cls(robots, targets, bool(indexed), reach)

    @cached_property
    def rr(self) -> np.ndarray:
        """``(nR, nR)`` robot-robot distances."""
        pr = self.robots[:, None, 0:2] - self.robots[None, :, 0:2]
        return np.sqrt(np.einsum("ijk,ijk->ij", pr, pr))

    @cached_property
    def rt(self) -> np.ndarray:
        """``(nR, nT)`` robot-target distances."""
        pt = self.robots[:, None, 0:2] - self.targets[None, :, 0:2]
        return np.sqrt(np.einsum("ijk,ijk->ij", pt, pt))

    def _pairs(self, kind: str, r: float, first: float | None) -> Pairs:
        hit = self._cache.get(kind)
        if hit is not None and r <= hit[0]:
            return hit[1] if r == hit[0] else hit[1].within(r)
        radius = max(r, first) if first is not None else r
        if kind == "rr":
            if self.indexed:
                pairs = pairs_within(self.robots, self.robots, radius, same=True)
            else:
                mask = self.rr <= radius
                np.fill_diagonal(mask, False)
                i, j = np.nonzero(mask)
                pairs = Pairs.of(i, j, self.rr[i, j])
        elif self.indexed:
            pairs = pairs_within(self.robots, self.targets, radius)
        else:
            i, j = np.nonzero(self.rt <= radius)
            pairs = Pairs.of(i, j, self.rt[i, j])
        self._cache[kind] = (radius, pairs)
        return pairs if radius == r else pairs.within(r)

    def robot_pairs(self, r: float) -> Pairs:
        """Pairs ``(i, k)``, ``i != k``, of robots within ``r`` of each other."""
        return self._pairs("rr", r, None)

    def target_pairs(self, r: float) -> Pairs:
        """Pairs ``(i, j)`` of robot ``i`` and target ``j`` within ``r``."""
        return self._pairs("rt", r, self.reach)


def observed_matrix(geometry: Geometry, observation_range: float) -> np.ndarray:
    """``(nR, nT)`` bool: robot i observes target j (Euclidean distance <= R1)."""
    return geometry.rt <= observation_range


def observed_any(geometry: Geometry, observation_range: float,
                 active: np.ndarray | None = None) -> np.ndarray:
    """``(nT,)`` bool: target j is within R1 of some robot (of some ``active`` robot,
    ``(nR,)`` bool, when given: a broken-down robot observes nothing)."""
    if not geometry.indexed:
        seen = observed_matrix(geometry, observation_range)
        if active is not None:
            seen = seen[active]
        return np.asarray(seen.any(axis=0))
    out = np.zeros(geometry.targets.shape[0], dtype=bool)
    pairs = geometry.target_pairs(observation_range)
    out[pairs.j if active is None else pairs.j[active[pairs.i]]] = True
    return out


def knowledge_matrix(scenario: Scenario, geometry: Geometry,
                     channel: RangeChannel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(known, comm)``: ``known[i, j]`` robot i knows target j; ``comm[i, k]`` i and k talk.

    ``comm`` is ``channel.links`` (by default single hop within R3, the seed's channel,
    whatever the scenario's: these are the rules without reports in transit; no
    diagonal).
    Vectorised over all robots at once, on the dense matrices (the reference the indexed
    path of :func:`build_views` is tested against).
    """
    ch = RangeChannel(scenario.communication_range) if channel is None else channel
    comm = ch.links(geometry.rr)
    senses = geometry.rt <= scenario.sensing_range
    observes = observed_matrix(geometry, scenario.observation_range)
    comm_i = comm.astype(np.int32)
    if scenario.knowledge == "sensing":
        known = senses | ((comm_i @ senses.astype(np.int32)) > 0)
    elif scenario.knowledge == "global":
        known = np.ones_like(observes)
    else:  # "seed-4.2"
        observed_by_other = (comm_i @ observes.astype(np.int32)) > 0
        known = observes | (senses & observed_by_other)
    return known, comm


@dataclass(frozen=True, eq=False)
class _Knowledge:
    """What :func:`build_views` needs of one step, in pair form."""

    known: Pairs                # (robot, known target), view order
    by_teammate: np.ndarray     # per known pair: a teammate within R3 observes the target
    comm: Pairs                 # (robot, teammate within R3), view order
    obs_counts: np.ndarray      # (nR,) targets each robot observes
    # Through a channel (Sharing) or a sensor: per pair, what is held; None: the truth.
    target_states: np.ndarray | None = None   # per known pair (m, 4)
    target_ages: np.ndarray | None = None     # per known pair
    own: np.ndarray | None = None             # per known pair: observed by the robot
    mate_states: np.ndarray | None = None     # per comm pair (k, 4)
    mate_counts: np.ndarray | None = None     # per comm pair
    mate_ages: np.ndarray | None = None       # per comm pair


def _dense_knowledge(scenario: Scenario, geo: Geometry, channel: RangeChannel) -> _Knowledge:
    known, comm = knowledge_matrix(scenario, geo, channel)
    observes = observed_matrix(geo, scenario.observation_range)
    by_teammate = (comm.astype(np.int32) @ observes.astype(np.int32)) > 0
    ki, kj = np.nonzero(known)
    kp = Pairs.of(ki, kj, geo.rt[ki, kj])
    ci, ck = np.nonzero(comm)
    return _Knowledge(kp, by_teammate[kp.i, kp.j], Pairs.of(ci, ck, geo.rr[ci, ck]),
                      observes.sum(axis=1))


def _relayed(geo: Geometry, cand: Pairs, holders: Pairs, r3: float) -> np.ndarray:
    """Per pair ``(i, j)`` of ``cand``: some robot ``k != i`` within ``r3`` of ``i`` holds
    ``j`` (``(k, j)`` in ``holders``) -- the ``comm @ holders > 0`` of the dense rule.

    Round ``r`` tests the ``r``-th holder of each target for the pairs still undecided.
    A holder is near the target and the target near ``i``, so a holder is usually within
    ``r3`` of ``i``: on a crowded scene (the seed's common start) nearly every pair is
    decided in the first two rounds, where joining every pair with every holder would
    cost ``n_R`` times more.
    """
    n_t = geo.targets.shape[0]
    hstart = np.zeros(n_t + 1, dtype=np.int64)
    np.cumsum(np.bincount(holders.j, minlength=n_t), out=hstart[1:])
    hk = holders.i[np.argsort(holders.j, kind="stable")]
    first, cnt = hstart[cand.j], hstart[cand.j + 1] - hstart[cand.j]
    out = np.zeros(len(cand), dtype=bool)
    todo = np.flatnonzero(cnt > 0)
    r = 0
    while todo.size:
        k, i = hk[first[todo] + r], cand.i[todo]
        ok = (k != i) & (distances(geo.robots, geo.robots, i, k) <= r3)
        out[todo[ok]] = True
        r += 1
        todo = todo[~ok & (cnt[todo] > r)]
    return out


def view_reach(scenario: Scenario) -> float:
    """The farthest [units] a robot's knowledge reaches under the scenario's rule.

    R2 under ``"seed-4.2"``; under ``"sensing"`` a target sensed by a teammate is within
    R3 + R2 (padded for the rounding of the computed distances, which need not obey the
    triangle inequality to the bit); under ``"global"`` only the metric's R1 is asked of
    the neighbour index (the views take the dense path).  A sensor other than the seed's
    reaches as far as :func:`cmommt.sim.sensing.knowledge_reach` says.
    """
    if not scenario.sensing.is_seed:
        return knowledge_reach(scenario)
    if scenario.knowledge == "sensing":
        return (scenario.sensing_range + scenario.communication_range) * (1.0 + 1e-9)
    if scenario.knowledge == "global":
        return scenario.observation_range
    return scenario.sensing_range


def _indexed_knowledge(scenario: Scenario, geo: Geometry, channel: RangeChannel) -> _Knowledge:
    # The grid answers "within the channel's range", the same pairs as channel.links.
    r1, r2, r3 = scenario.observation_range, scenario.sensing_range, channel.range
    comm = geo.robot_pairs(r3)
    if scenario.knowledge == "sensing":
        cand = geo.target_pairs(view_reach(scenario))
        sensed = cand.within(r2)
        known = cand.select((cand.d <= r2) | _relayed(geo, cand, sensed, r3))
        observes = sensed.within(r1)
        by_teammate = _relayed(geo, known, observes, r3)
    else:  # "seed-4.2"
        sensed = geo.target_pairs(r2)
        observes = sensed.within(r1)
        obo = _relayed(geo, sensed, observes, r3)
        mask = (sensed.d <= r1) | obo
        known, by_teammate = sensed.select(mask), obo[mask]
    counts = np.bincount(observes.i, minlength=geo.robots.shape[0])
    return _Knowledge(known, by_teammate, comm, counts)


def _sensed(scenario: Scenario, geo: Geometry, channel: RangeChannel,
            rng: np.random.Generator | None, active: np.ndarray) -> _Knowledge:
    # One implementation in pair form for the dense and the indexed geometry (whose pairs
    # and distances agree bit for bit), so both draw the same numbers in the same order.
    comm = geo.robot_pairs(channel.range)
    comm = comm.select(active[comm.i] & active[comm.j])
    kn = sensed_knowledge(scenario, geo.robots, geo.targets,
                          geo.target_pairs(knowledge_reach(scenario)), channel.range, rng,
                          active)
    return _Knowledge(kn.known, kn.by_teammate, comm, kn.obs_counts,
                      target_states=kn.estimates, own=kn.own)


def build_views(scenario: Scenario, robots: np.ndarray, targets: np.ndarray, step: int = 0,
                geometry: Geometry | None = None,
                channel: ChannelModel | None = None,
                sharing: Sharing | None = None,
                rng: np.random.Generator | None = None,
                active: np.ndarray | None = None) -> list[LocalView]:
    """The local view of every robot for one global state.

    Parameters
    ----------
    channel : ChannelModel, optional
        Who hears whom, the scenario's by default (as :func:`knowledge_matrix`).
    sharing : Sharing, optional
        The run's reports in transit, needed by every channel but the seed's instant
        one; without it a view is that of a run's first step (nothing sent earlier is
        in transit).
    rng : numpy.random.Generator, optional
        The run's sensing stream, needed by a sensor that draws
        (:func:`cmommt.sim.sensing.draws_needed`); one call per step, in step order.
    active : (nR,) bool array, optional
        The robots in the team (``None``: all); one out of it (broken down) knows
        nothing and is nobody's teammate.
    """
    geo = geometry if geometry is not None else Geometry.of(robots, targets)
    ch = channel_of(scenario) if channel is None else channel
    act = None if active is None or bool(np.all(active)) else np.asarray(active, dtype=bool)
    if sharing is not None or not instant(ch):
        kn = (sharing or Sharing(scenario, ch)).exchange(scenario, geo, step,
                                                         sensing_rng=rng, active=act)
    elif act is not None or not scenario.sensing.is_seed:
        kn = _sensed(scenario, geo, ch, rng,
                     np.ones(robots.shape[0], dtype=bool) if act is None else act)
    elif geo.indexed and scenario.knowledge != "global":
        kn = _indexed_knowledge(scenario, geo, ch)
    else:
        kn = _dense_knowledge(scenario, geo, ch)
    n_r = robots.shape[0]
    ks, cs = kn.known.start(n_r), kn.comm.start(n_r)
    # One gather for all robots; each view holds its own slices of these fresh arrays.
    all_targets = targets[kn.known.j] if kn.target_states is None else kn.target_states
    all_mates = robots[kn.comm.j] if kn.mate_states is None else kn.mate_states
    own = kn.known.d <= scenario.observation_range if kn.own is None else kn.own
    mate_counts = kn.obs_counts[kn.comm.j] if kn.mate_counts is None else kn.mate_counts
    t_ages = (np.zeros(len(kn.known), dtype=np.int64) if kn.target_ages is None
              else kn.target_ages)
    m_ages = (np.zeros(len(kn.comm), dtype=np.int64) if kn.mate_ages is None
              else kn.mate_ages)
    views = []
    for i in range(n_r):
        k0, k1, c0, c1 = ks[i], ks[i + 1], cs[i], cs[i + 1]
        views.append(LocalView(
            robot=i,
            state=robots[i].copy(),
            teammate_ids=kn.comm.j[c0:c1],
            teammates=all_mates[c0:c1],
            teammate_observed_counts=mate_counts[c0:c1],
            target_ids=kn.known.j[k0:k1],
            targets=all_targets[k0:k1],
            observed_by_self=own[k0:k1],
            observed_by_teammate=kn.by_teammate[k0:k1],
            step=step,
            teammate_ages=m_ages[c0:c1],
            target_ages=t_ages[k0:k1],
        ))
    return views


def instant(channel: ChannelModel) -> TypeGuard[RangeChannel]:
    """The seed's channel: single hop, no delay, no loss, no bound, nobody silent (what
    the direct knowledge rules compute without reports in transit)."""
    return (isinstance(channel, RangeChannel) and channel.delay == 0
            and channel.loss.lossless and channel.max_items is None and not channel.silent)


# --------------------------------------------------------------------------- sharing
@dataclass(frozen=True, eq=False)
class _Reports:
    """What every robot sends at one step (its report; the module docstring)."""

    states: np.ndarray    # (nR, 4) each sender's own state
    counts: np.ndarray    # (nR,) targets each sender observes
    entries: Pairs        # (sender, target, distance), by sender then distance
    start: np.ndarray     # (nR + 1,) the entries of sender k: start[k]:start[k + 1]
    tstates: np.ndarray   # per entry (4,): the target's state as the sender has it
    tobs: np.ndarray      # per entry: the sender observes it (within R1)


class Sharing:
    """The reports of one run in transit over its channel (the module docstring).

    Call :meth:`exchange` once per step, in order of steps: it sends every robot's report
    of this step and returns the knowledge of the reports due now.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    channel : ChannelModel, optional
        The channel (default: the scenario's, :func:`~cmommt.sim.network.channel_of`).
    rng : numpy.random.Generator, optional
        The run's channel stream (:func:`cmommt.sim.world.extra_stream` with
        ``CHANNEL_STREAM``); needed only by a lossy channel, and drawn from only then.
    """

    def __init__(self, scenario: Scenario, channel: ChannelModel | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.channel = channel_of(scenario) if channel is None else channel
        n = scenario.n_robots
        self._draws: LinkDraws | None = link_draws(self.channel, n, rng)
        self._silent = silent_from(self.channel, n)
        self._reports: dict[int, _Reports] = {}
        e = np.zeros(0, dtype=np.int64)
        # In transit: receiver, sender, step sent, step due.
        self._pending = (e, e, e, e)
        self._step = -1

    def _report(self, scenario: Scenario, geo: Geometry, sensed: Pairs, s_est: np.ndarray,
                observes: Pairs, o_est: np.ndarray) -> _Reports:
        n = geo.robots.shape[0]
        entries, est = (sensed, s_est) if scenario.knowledge == "sensing" else (observes, o_est)
        m = self.channel.max_items
        if m is not None:
            keep = np.arange(len(entries)) - entries.start(n)[entries.i] < m
            entries, est = entries.select(keep), est[keep]
        return _Reports(geo.robots.copy(), np.bincount(observes.i, minlength=n),
                        entries, entries.start(n), est,
                        entries.d <= scenario.observation_range)

    def _sense(self, scenario: Scenario, geo: Geometry, rng: np.random.Generator | None,
               act: np.ndarray) -> tuple[Pairs, np.ndarray, Pairs | None]:
        """``(sensed, estimates, asked)``: what each in-team robot senses now, its state
        as sensed, and (under a sensor other than the seed's, ``seed-4.2``) the pairs
        within R2 that a teammate's observation may make known (``None``: the seed's
        rule decides)."""
        r2 = scenario.sensing_range
        if scenario.sensing.is_seed:
            own_reach = r2 if scenario.knowledge != "global" else max(r2, view_reach(scenario))
            sensed = geo.target_pairs(own_reach).within(r2)
            sensed = sensed.select(act[sensed.i])
            return sensed, geo.targets[sensed.j], None
        # The draws of cmommt.sim.sensing, on the same candidates as the direct path
        # (_sensed), so an instant-like channel gives the same detections.
        cand = geo.target_pairs(knowledge_reach(scenario))
        cand = cand.select(act[cand.i])
        reach = detection_range(scenario)
        det = detect(scenario.sensing, cand.within(reach), geo.targets, reach, rng,
                     scenario.knowledge)
        asked = cand.within(r2) if scenario.knowledge == "seed-4.2" else None
        return det.pairs, det.estimates, asked

    def exchange(self, scenario: Scenario, geo: Geometry, step: int,
                 sensing_rng: np.random.Generator | None = None,
                 active: np.ndarray | None = None) -> _Knowledge:
        """Send this step's reports; the knowledge of the views at ``step``.

        ``sensing_rng``: the run's sensing stream (:func:`cmommt.sim.sensing.detect`
        draws from it, first, once per step); ``active``: the robots in the team
        (``None``: all), the others sense, send, relay and receive nothing.
        """
        if step <= self._step:
            raise ValueError(f"step: reports are exchanged once per step, in order; got "
                             f"step {step} after {self._step}")
        self._step = step
        n, n_t = geo.robots.shape[0], geo.targets.shape[0]
        act = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        sensed, s_est, asked = self._sense(scenario, geo, sensing_rng, act)
        obs = sensed.d <= scenario.observation_range
        observes = sensed.select(obs)
        rep = self._report(scenario, geo, sensed, s_est, observes, s_est[obs])
        self._reports[step] = rep
        # Send: who receives this step's reports, and when.
        ch = self.channel
        working = (self._silent > step) & act
        senders = np.flatnonzero(working).astype(np.int64)
        if isinstance(ch, RangeChannel | MeshChannel):
            near = geo.robot_pairs(ch.range)
            pairs = (near.i.astype(np.int64), near.j.astype(np.int64))
        else:
            pairs = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        up = self._draws.up if self._draws is not None else None
        snd, rcv, due = ch.deliveries(senders, pairs, n, step, up, working)
        pr, ps, pt, pd = self._pending
        pr, ps = np.concatenate([pr, rcv]), np.concatenate([ps, snd])
        pt = np.concatenate([pt, np.full(rcv.shape[0], step, dtype=np.int64)])
        pd = np.concatenate([pd, due])
        now = pd <= step
        self._pending = (pr[~now], ps[~now], pt[~now], pd[~now])
        ar, asn, at = pr[now], ps[now], pt[now]
        # A robot out of the team is nobody's teammate, also by a report sent before.
        ok = act[ar] & act[asn]
        ar, asn, at = ar[ok], asn[ok], at[ok]
        # The newest report of each teammate.
        order = np.lexsort((-at, asn, ar))
        ar, asn, at = ar[order], asn[order], at[order]
        first = np.ones(ar.shape[0], dtype=bool)
        first[1:] = (ar[1:] != ar[:-1]) | (asn[1:] != asn[:-1])
        ar, asn, at = ar[first], asn[first], at[first]
        arrived = {int(s): self._reports[int(s)] for s in np.unique(at)}
        # Only reports still in transit are kept.
        keep = set(self._pending[2].tolist())
        for s in [s for s in self._reports if s not in keep]:
            del self._reports[s]
        return self._knowledge(scenario, geo, step, sensed, s_est, asked, rep,
                               (ar, asn, at), arrived, n_t, act)

    def _knowledge(self, scenario: Scenario, geo: Geometry, step: int, sensed: Pairs,
                   s_est: np.ndarray, asked: Pairs | None, rep: _Reports,
                   arrivals: tuple[np.ndarray, np.ndarray, np.ndarray],
                   reports: dict[int, _Reports], n_t: int, act: np.ndarray) -> _Knowledge:
        n = geo.robots.shape[0]
        r1 = scenario.observation_range
        ar, asn, at = arrivals
        # Teammates: the reported state, count and age, ordered as Pairs (i, d, j).
        mstates = np.zeros((ar.shape[0], geo.robots.shape[1]))
        mcounts = np.zeros(ar.shape[0], dtype=np.int64)
        # Reported targets: receiver, target, sender, age, state, observed.
        e_i, e_j, e_k, e_age, e_st, e_obs = [], [], [], [], [], []
        for s, r in reports.items():
            q = np.flatnonzero(at == s)
            mstates[q] = r.states[asn[q]]
            mcounts[q] = r.counts[asn[q]]
            lo, cnt = r.start[asn[q]], r.start[asn[q] + 1] - r.start[asn[q]]
            idx = _expand(lo, cnt)
            e_i.append(np.repeat(ar[q], cnt))
            e_k.append(np.repeat(asn[q], cnt))
            e_age.append(np.full(idx.shape[0], step - s, dtype=np.int64))
            e_j.append(r.entries.j[idx])
            e_st.append(r.tstates[idx])
            e_obs.append(r.tobs[idx])
        md = distances(geo.robots, mstates, ar, np.arange(ar.shape[0]))
        mo = np.lexsort((asn, md, ar))
        comm = Pairs(ar[mo], asn[mo], md[mo])
        mates = (mstates[mo], mcounts[mo], (step - at)[mo])
        ei = np.concatenate(e_i) if e_i else np.zeros(0, dtype=np.int64)
        ej = np.concatenate(e_j) if e_j else np.zeros(0, dtype=np.int64)
        ek = np.concatenate(e_k) if e_k else np.zeros(0, dtype=np.int64)
        eage = np.concatenate(e_age) if e_age else np.zeros(0, dtype=np.int64)
        est = (np.concatenate(e_st) if e_st else np.zeros((0, geo.targets.shape[1])))
        eobs = np.concatenate(e_obs) if e_obs else np.zeros(0, dtype=bool)
        ekey = ei * n_t + ej
        reported_obs = np.unique(ekey[eobs])
        own_key = sensed.i * n_t + sensed.j
        seed_sensor = scenario.sensing.is_seed
        if scenario.knowledge == "sensing" or (asked is not None):
            # Own sensing (current, age 0) wins; a target only reported: the newest
            # report's state (ties: the lowest sender).  Under the sensing rule every
            # reported target counts, at its distance as reported; under seed-4.2 (a
            # sensor other than the seed's) one reported observed within R2 of the robot.
            extra = ~np.isin(ekey, own_key)
            if asked is not None:
                akey = asked.i * n_t + asked.j
                extra &= eobs & np.isin(ekey, akey)
            xo = _newest(ekey, eage, ek, np.flatnonzero(extra))
            if asked is not None:
                ao = np.argsort(akey, kind="stable")
                xd = asked.d[ao[np.searchsorted(akey[ao], ekey[xo])]]
            else:
                xd = distances(geo.robots, est, ei[xo], xo)
            ki = np.concatenate([sensed.i, ei[xo]])
            kj = np.concatenate([sensed.j, ej[xo]])
            kd = np.concatenate([sensed.d, xd])
            kst = np.concatenate([s_est, est[xo]])
            kage = np.concatenate([np.zeros(len(sensed), dtype=np.int64), eage[xo]])
            kown = np.concatenate([sensed.d <= r1, np.zeros(xo.shape[0], dtype=bool)])
        elif scenario.knowledge == "global" and not seed_sensor:
            # The oracle under a sensor: every target, each with the robot's own estimate.
            ki, kj, kd, kst = sensed.i, sensed.j, sensed.d, s_est
            kage = np.zeros(ki.shape[0], dtype=np.int64)
            kown = kd <= r1
        else:
            if scenario.knowledge == "global":
                ki, kj = np.divmod(np.arange(n * n_t, dtype=np.int64), n_t)
                kd = distances(geo.robots, geo.targets, ki, kj)
                mask = act[ki]
            else:  # seed-4.2: observed, or sensed and reported observed
                ki, kj, kd = sensed.i, sensed.j, sensed.d
                mask = (kd <= r1) | np.isin(ki * n_t + kj, reported_obs)
            ki, kj, kd = ki[mask], kj[mask], kd[mask]
            kst = geo.targets[kj]
            kage = np.zeros(ki.shape[0], dtype=np.int64)
            kown = kd <= r1
        ko = np.lexsort((kj, kd, ki))
        known = Pairs(ki[ko], kj[ko], kd[ko])
        by_mate = np.isin(known.i * n_t + known.j, reported_obs)
        return _Knowledge(known, by_mate, comm, rep.counts, target_states=kst[ko],
                          target_ages=kage[ko], own=kown[ko], mate_states=mates[0],
                          mate_counts=mates[1], mate_ages=mates[2])


def _newest(keys: np.ndarray, ages: np.ndarray, senders: np.ndarray,
            idx: np.ndarray) -> np.ndarray:
    """Of the entries ``idx``, the newest per key (ties: the lowest sender), by key."""
    idx = idx[np.lexsort((senders[idx], ages[idx], keys[idx]))]
    firsts = np.ones(idx.shape[0], dtype=bool)
    firsts[1:] = keys[idx][1:] != keys[idx][:-1]
    return idx[firsts]
