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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from cmommt.config import Scenario
from cmommt.sim.neighbours import Pairs, distances, pairs_within
from cmommt.sim.network import RangeChannel, channel_of
from cmommt.sim.sensing import knowledge_reach, sensed_knowledge

#: Above this many robot-target pairs a :class:`Geometry` finds neighbours through the
#: grid of :mod:`cmommt.sim.neighbours` instead of all-pairs distance matrices (below it
#: the matrices are faster; ``benchmarks/bench_sim.py`` measured the crossing).  Both give
#: the same pairs and distances bit for bit.
INDEX_MIN_PAIRS = 4096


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

    ``comm`` is ``channel.links`` (the scenario's channel by default; no diagonal).
    Vectorised over all robots at once, on the dense matrices (the reference the indexed
    path of :func:`build_views` is tested against).
    """
    comm = (channel_of(scenario) if channel is None else channel).links(geometry.rr)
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
    estimates: np.ndarray | None = None  # per known pair: its sensed state (None: truth)
    own: np.ndarray | None = None        # per known pair: observed by the robot itself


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
    return _Knowledge(kn.known, kn.by_teammate, comm, kn.obs_counts, kn.estimates, kn.own)


def build_views(scenario: Scenario, robots: np.ndarray, targets: np.ndarray, step: int = 0,
                geometry: Geometry | None = None,
                channel: RangeChannel | None = None,
                rng: np.random.Generator | None = None,
                active: np.ndarray | None = None) -> list[LocalView]:
    """The local view of every robot for one global state.

    Parameters
    ----------
    channel : RangeChannel, optional
        Who hears whom, the scenario's by default, as :func:`knowledge_matrix`.
    rng : numpy.random.Generator, optional
        The run's sensing stream, needed by a sensor that draws
        (:func:`cmommt.sim.sensing.draws_needed`); one call per step, in step order.
    active : (nR,) bool array, optional
        The robots in the team (``None``: all); one out of it (broken down) knows
        nothing and is nobody's teammate.
    """
    geo = geometry if geometry is not None else Geometry.of(robots, targets)
    ch = channel_of(scenario) if channel is None else channel
    out_of_team = active is not None and not bool(np.all(active))
    if out_of_team or not scenario.sensing.is_seed:
        act = np.ones(robots.shape[0], dtype=bool) if active is None else np.asarray(active)
        kn = _sensed(scenario, geo, ch, rng, act)
    elif geo.indexed and scenario.knowledge != "global":
        kn = _indexed_knowledge(scenario, geo, ch)
    else:
        kn = _dense_knowledge(scenario, geo, ch)
    n_r = robots.shape[0]
    ks, cs = kn.known.start(n_r), kn.comm.start(n_r)
    # One gather for all robots; each view holds its own slices of these fresh arrays.
    all_targets = targets[kn.known.j] if kn.estimates is None else kn.estimates
    all_mates = robots[kn.comm.j]
    own = kn.known.d <= scenario.observation_range if kn.own is None else kn.own
    mate_counts = kn.obs_counts[kn.comm.j]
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
        ))
    return views
