"""What a robot's own sensor delivers, and how it combines with the knowledge rules.

The settings are :class:`cmommt.config.Sensing`; their meaning for each knowledge rule is
documented in ``docs/knowledge.md``.  In short, per step and per robot ``i`` (out-of-team
robots, see :mod:`cmommt.sim.world`, detect nothing and are nobody's teammate):

* **Own detections.** Every target within the detection range ``D`` of ``i`` is detected
  with probability ``p(d) = p0 + (p_edge - p0) * d / D`` (``d`` its true distance); ``D``
  is ``sensing.detection_range`` or, when ``None``, the rule's own: R1 under
  ``seed-4.2``, R2 under ``sensing``.  A detected target's sensed state is its true state
  plus independent Gaussian noise per component (``position_noise``, ``velocity_noise``).
* **Shared detections** (what a teammate within R3 tells): under ``seed-4.2`` the targets
  within R2 of ``i`` that a teammate detected within R1 of itself; under ``sensing``
  every detection of a teammate.  A shared target carries the sensed state of the
  teammate that reported it (the lowest index among those within R3 that detected it),
  never the truth: what is shared is what was sensed.  A robot's own detection wins over
  a report.  This is the seed's channel at no delay; over any other channel (or with a
  robot silent or broken down) the same detections travel as reports
  (:class:`cmommt.sim.views.Sharing`): a view holds the newest report that arrived
  (ties: the lowest sender) with its age, which at no delay is the rule above.
* ``global`` (the oracle): every target, each with the robot's own noisy estimate;
  the detection range and probability do not restrict it.

The A-metric stays the truth: a target within R1 of an in-team robot is observed, detected
or not (:func:`cmommt.sim.views.observed_any`).

Random numbers come only from the run's sensing stream
(``extra_stream(seed, SENSING_STREAM)`` of :mod:`cmommt.sim.world`) and only when a
setting needs them: one uniform per candidate pair (robot, target within ``D``) when a
probability is below 1, then one standard normal 4-vector per detected pair when a noise
is positive, both in the canonical order of :class:`~cmommt.sim.neighbours.Pairs` (robot,
then distance, then target).  That order is the same on the dense and the indexed path
of the views (the pairs and their distances are bit-identical), so both give the same run;
and the seed's sensor draws nothing, so the seed's world is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cmommt.config import Scenario, Sensing
from cmommt.sim.neighbours import Pairs, distances

__all__ = ["Detections", "detect", "detection_range", "detection_probability",
           "draws_needed", "first_holder", "sensed_knowledge"]


def detection_range(scenario: Scenario) -> float:
    """[units] The detection range ``D`` of the scenario's rule (module docstring)."""
    if scenario.knowledge == "global":
        return float("inf")
    if scenario.sensing.detection_range is not None:
        return float(scenario.sensing.detection_range)
    if scenario.knowledge == "sensing":
        return float(scenario.sensing_range)
    return float(scenario.observation_range)


def draws_needed(sensing: Sensing, knowledge: str = "seed-4.2") -> bool:
    """Whether the sensor draws random numbers (a probability below 1 or a noise)."""
    return _probabilistic(sensing, knowledge) or _noisy(sensing)


def _probabilistic(sensing: Sensing, knowledge: str) -> bool:
    edge = sensing.detection_probability_edge
    return knowledge != "global" and (sensing.detection_probability < 1.0 or
                                      (edge is not None and edge < 1.0))


def _noisy(sensing: Sensing) -> bool:
    return sensing.position_noise > 0.0 or sensing.velocity_noise > 0.0


def detection_probability(sensing: Sensing, d: np.ndarray, reach: float) -> np.ndarray:
    """Probability of detecting a target at true distance ``d`` within ``reach`` = ``D``."""
    p0 = sensing.detection_probability
    edge = sensing.detection_probability_edge
    if edge is None or not np.isfinite(reach) or reach <= 0.0:
        return np.full(np.shape(d), p0)
    return p0 + (edge - p0) * (np.asarray(d) / reach)


@dataclass(frozen=True, eq=False)
class Detections:
    """The detected (robot, target) pairs of one step, with their sensed states.

    Attributes
    ----------
    pairs : Pairs
        Detected pairs in canonical order, ``d`` the true distance.
    estimates : (k, 4) array
        Sensed ``(x, y, vx, vy)`` per pair.
    """

    pairs: Pairs
    estimates: np.ndarray

    def select(self, mask: np.ndarray) -> Detections:
        return Detections(self.pairs.select(mask), self.estimates[mask])


def detect(sensing: Sensing, cand: Pairs, targets: np.ndarray, reach: float,
           rng: np.random.Generator | None, knowledge: str = "seed-4.2") -> Detections:
    """The detections among ``cand`` (every pair within ``reach``, canonical order).

    Raises
    ------
    ValueError
        The settings need random numbers and ``rng`` is ``None``.
    """
    if draws_needed(sensing, knowledge) and rng is None:
        raise ValueError("rng: these sensing settings draw random numbers; pass the run's "
                         "sensing stream, extra_stream(seed, SENSING_STREAM)")
    if _probabilistic(sensing, knowledge):
        assert rng is not None
        u = rng.random(len(cand))
        cand = cand.select(u < detection_probability(sensing, cand.d, reach))
    est = targets[cand.j]
    if _noisy(sensing):
        assert rng is not None
        scale = np.array([sensing.position_noise] * 2 + [sensing.velocity_noise] * 2)
        est = est + rng.standard_normal((len(cand), 4)) * scale
    return Detections(cand, est)


def first_holder(robots: np.ndarray, cand: Pairs, holders: Pairs, r3: float,
                 n_targets: int) -> np.ndarray:
    """Per pair ``(i, j)`` of ``cand``: the index into ``holders`` of the first pair
    ``(k, j)`` with ``k != i`` and robot ``k`` within ``r3`` of robot ``i``, or ``-1``.

    "First" is in the order of ``holders`` (canonical: the lowest robot index ``k``).
    Round ``r`` tests the ``r``-th holder of each target for the pairs still undecided:
    a holder is near the target and the target near ``i``, so a holder is usually
    within ``r3`` of ``i`` and nearly every pair is decided in the first rounds.
    """
    hstart = np.zeros(n_targets + 1, dtype=np.int64)
    np.cumsum(np.bincount(holders.j, minlength=n_targets), out=hstart[1:])
    horder = np.argsort(holders.j, kind="stable")
    hk = holders.i[horder]
    first, cnt = hstart[cand.j], hstart[cand.j + 1] - hstart[cand.j]
    out = np.full(len(cand), -1, dtype=np.int64)
    todo = np.flatnonzero(cnt > 0)
    r = 0
    while todo.size:
        slot = first[todo] + r
        k, i = hk[slot], cand.i[todo]
        ok = (k != i) & (distances(robots, robots, i, k) <= r3)
        out[todo[ok]] = horder[slot[ok]]
        r += 1
        todo = todo[~ok & (cnt[todo] > r)]
    return out


@dataclass(frozen=True, eq=False)
class SensedKnowledge:
    """What :func:`cmommt.sim.views.build_views` needs of one step under a sensor.

    Attributes
    ----------
    known : Pairs
        (robot, known target) in view order, ``d`` the true distance.
    estimates : (len(known), 4) array
        The sensed state each robot holds of each known target.
    own : (len(known),) bool
        The robot detected the target itself within R1.
    by_teammate : (len(known),) bool
        A teammate within R3 detected the target within R1 of itself.
    obs_counts : (nR,) int
        Targets each robot detected within R1.
    """

    known: Pairs
    estimates: np.ndarray
    own: np.ndarray
    by_teammate: np.ndarray
    obs_counts: np.ndarray


def sensed_knowledge(scenario: Scenario, robots: np.ndarray, targets: np.ndarray,
                     cand: Pairs, r3: float, rng: np.random.Generator | None,
                     active: np.ndarray) -> SensedKnowledge:
    """The knowledge of every robot under the scenario's sensor and rule.

    Parameters
    ----------
    cand : Pairs
        Every (robot, target) pair within :func:`knowledge_reach` (canonical order).
    r3 : float
        [units] Who tells whom (the channel's range).
    rng : numpy.random.Generator or None
        The run's sensing stream (needed when :func:`draws_needed`).
    active : (nR,) bool
        In-team robots; the others detect nothing and tell nobody.
    """
    sens, rule = scenario.sensing, scenario.knowledge
    r1, r2, n_r, n_t = (scenario.observation_range, scenario.sensing_range,
                        robots.shape[0], targets.shape[0])
    reach = detection_range(scenario)
    cand = cand.select(active[cand.i])
    det = detect(sens, cand.within(reach), targets, reach, rng, rule)
    own_r1 = det.pairs.d <= r1
    reporters = det.select(own_r1)          # what a robot "observes" and tells under seed-4.2
    if rule == "global":
        known, est, own = det.pairs, det.estimates, own_r1
    else:
        holders = reporters if rule == "seed-4.2" else det
        asked = cand.within(r2) if rule == "seed-4.2" else cand
        h = first_holder(robots, asked, holders.pairs, r3, n_t)
        # Pair keys, not an (nR, nT) mask: memory stays proportional to the pairs.
        told = (h >= 0) & ~np.isin(asked.i * n_t + asked.j, det.pairs.i * n_t + det.pairs.j)
        i = np.concatenate([det.pairs.i, asked.i[told]])
        j = np.concatenate([det.pairs.j, asked.j[told]])
        d = np.concatenate([det.pairs.d, asked.d[told]])
        order = np.lexsort((j, d, i))
        known = Pairs(i[order], j[order], d[order])
        est = np.concatenate([det.estimates, holders.estimates[h[told]]])[order]
        own = np.concatenate([own_r1, np.zeros(int(told.sum()), dtype=bool)])[order]
    by_teammate = first_holder(robots, known, reporters.pairs, r3, n_t) >= 0
    counts = np.bincount(reporters.pairs.i, minlength=n_r)
    return SensedKnowledge(known, est, own, by_teammate, counts)


def knowledge_reach(scenario: Scenario) -> float:
    """[units] The farthest a robot's knowledge reaches under the scenario's sensor:
    its detection range or R2 under ``seed-4.2``; a teammate's detection range beyond R3
    under ``sensing`` (padded for the rounding of computed distances); everything under
    ``global``."""
    reach = detection_range(scenario)
    if scenario.knowledge == "seed-4.2":
        return max(reach, scenario.sensing_range)
    if scenario.knowledge == "sensing":
        return (reach + scenario.communication_range) * (1.0 + 1e-9)
    return reach
