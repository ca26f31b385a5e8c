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

from dataclasses import dataclass

import numpy as np

from cmommt.config import Scenario
from cmommt.sim.network import RangeChannel, channel_of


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
        Their states.
    observed_by_self : (m,) bool array
        Known target is within this robot's R1.
    observed_by_teammate : (m,) bool array
        Known target is within R1 of at least one teammate within R3.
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
    """Pairwise distances of one step, computed once and shared by the views and the metric."""

    rr: np.ndarray  # (nR, nR) robot-robot distances
    rt: np.ndarray  # (nR, nT) robot-target distances

    @classmethod
    def of(cls, robots: np.ndarray, targets: np.ndarray) -> Geometry:
        pr = robots[:, None, 0:2] - robots[None, :, 0:2]
        pt = robots[:, None, 0:2] - targets[None, :, 0:2]
        return cls(rr=np.sqrt(np.einsum("ijk,ijk->ij", pr, pr)),
                   rt=np.sqrt(np.einsum("ijk,ijk->ij", pt, pt)))


def observed_matrix(geometry: Geometry, observation_range: float) -> np.ndarray:
    """``(nR, nT)`` bool: robot i observes target j (Euclidean distance <= R1)."""
    return geometry.rt <= observation_range


def knowledge_matrix(scenario: Scenario, geometry: Geometry,
                     channel: RangeChannel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(known, comm)``: ``known[i, j]`` robot i knows target j; ``comm[i, k]`` i and k talk.

    ``comm`` is ``channel.links`` (the scenario's channel by default; no diagonal).
    Vectorised over all robots at once.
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


def build_views(scenario: Scenario, robots: np.ndarray, targets: np.ndarray, step: int = 0,
                geometry: Geometry | None = None,
                channel: RangeChannel | None = None) -> list[LocalView]:
    """The local view of every robot for one global state (``channel``: as
    :func:`knowledge_matrix`)."""
    geo = geometry if geometry is not None else Geometry.of(robots, targets)
    known, comm = knowledge_matrix(scenario, geo, channel)
    observes = observed_matrix(geo, scenario.observation_range)
    obs_counts = observes.sum(axis=1)
    comm_i = comm.astype(np.int32)
    by_teammate = (comm_i @ observes.astype(np.int32)) > 0
    views = []
    for i in range(robots.shape[0]):
        mates = np.flatnonzero(comm[i])
        mates = mates[np.argsort(geo.rr[i, mates], kind="stable")]
        tids = np.flatnonzero(known[i])
        tids = tids[np.argsort(geo.rt[i, tids], kind="stable")]
        views.append(LocalView(
            robot=i,
            state=robots[i].copy(),
            teammate_ids=mates,
            teammates=robots[mates].copy(),
            teammate_observed_counts=obs_counts[mates],
            target_ids=tids,
            targets=targets[tids].copy(),
            observed_by_self=observes[i, tids],
            observed_by_teammate=by_teammate[i, tids],
            step=step,
        ))
    return views
