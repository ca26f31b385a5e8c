"""The static upper bound on the A-metric: the most targets ``n_R`` discs can cover.

Definition
----------
A target is observed at step t when some robot is within R1 of it (Euclidean, ``<=``).
Whatever the robots do, at most ``c_t`` targets are observed at step t, where ``c_t`` is
the largest number of the step's target positions that ``n_R`` discs of radius R1 can
cover: robots "teleported" to the best places at every step, their speed, acceleration
and work area ignored.  The bound of a run averages ``c_t / n_T`` over t = 1..T exactly
as :func:`cmommt.sim.simulator.a_metric` averages the observed fraction, so every
controller's A-metric is at most ``a_bound``.  Target motion does not depend on the
controller (the simulator draws it from its own random streams), so the bound is a
property of the scenario: :func:`scenario_bound`.

Finitely many discs suffice
---------------------------
Let a disc of radius R cover a set S of targets.  The centres whose disc covers S form
``I = ∩_{p ∈ S} D(p, R)``, a non-empty compact convex set.  If all points of S coincide,
the disc centred on that point covers S.  Otherwise I is the intersection of at least two
different discs, so its boundary is not one whole circle: it is a closed chain of arcs of
circles ``∂D(p, R)``, and where two arcs meet lies a point ``c ∈ I`` at distance exactly
R from two different targets ``p, q ∈ S`` (so ``|p - q| <= 2R``), i.e. the centre of one
of the (at most two) discs with p and q on the rim.  That disc covers S.  So the discs
centred on a target, plus for every pair within 2R the two discs with both on the rim,
contain for any disc one covering a superset of its targets, and an optimal placement of
n_R discs can be taken among these candidates.

One of the two rim discs per pair suffices.  Walk the boundary of I counter-clockwise:
at each corner the arc of circle ``a`` hands over to that of circle ``b``, and the corner
lies to the left of the line from target ``a`` to target ``b`` (as at the upper corner
of a lens walked counter-clockwise).  The sequence of targets around the closed chain
cannot decrease at every corner, so at some corner ``a < b`` (target indices), and that
corner is the rim disc to the left of ``a -> b``.  Only that one is generated (in a
single-point I both coincide).

Numerical safety
----------------
Every approximation enlarges what a disc covers, so the bound can only grow:

* candidate discs are built for ``R_c = R (1 + 1e-9)``: the simulator's ``<=`` on rounded
  distances observes a target at most a few ulps beyond R1;
* coverage is tested with ``R_test = R_c (1 + 8 sqrt(eps)) + 64 eps L`` (``L`` the largest
  coordinate magnitude plus R_c): the centre of two nearly tangent circles is
  ill-conditioned, its computed position is off by up to about ``sqrt(8 eps) R_c`` from
  the exact one (a square root of a rounded difference), plus a few ulps of ``L``;
* pairs are taken up to ``2 R_test`` apart (the centre then falls back to the midpoint).

The slack is about 3e-4 units at R1 = 2600: it can only matter for a target within that
of a disc's rim.

Maximum coverage, exactly
-------------------------
At each step the candidate discs become bitmasks of covered targets.  Duplicates and
dominated masks (a subset of another) are dropped.  The targets split into clusters
(connected components of "some candidate covers both"); no disc covers targets of two
clusters, so the best coverage with k discs is computed per cluster, for k = 0..n_R as
needed, and the clusters are combined by a knapsack over the number of discs.  A cluster
with a single maximal mask needs one disc; such clusters are merged into one item
(largest first).  Per cluster the values are bracketed by a greedy lower bound and an
upper bound (``min(m, sum of the k largest masks, m - (P - k))`` with ``P`` a packing of
targets no disc covers two of), and refined lazily, smallest cluster first, only where
the knapsack's best allocation has a gap; a refinement is an exact branch and bound on
bitmasks (branch on the free target with the fewest candidate discs: which disc covers
it, or none), and beyond a node budget a MILP solved by HiGHS through
:mod:`cmommt.solvers`.  The values of a cluster depend only on its set of maximal masks,
so they are cached by that set across the steps of a trajectory (a repeated structure
is reused only when it is identical).

Cost (``benchmarks/bench_bound.py``; numbers in docs/bound.md): a 5/20 run of 200 steps
takes a few hundredths of a second; 20/80 is dominated by MILP calls on large clusters.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cmommt.config import Scenario
from cmommt.errors import UsageError

__all__ = [
    "TRAJECTORY_FIELDS",
    "BoundResult",
    "max_coverage",
    "maximal_sets",
    "proven_bound",
    "scenario_bound",
    "scenario_target_trajectory",
    "static_bound",
]

#: Scenario fields that determine the target trajectory and hence the bound of a scenario
#: (with ``observation_range``, the disc radius).  ``n_robots`` is among them because the
#: simulator draws the robots' start positions from the placement stream before the targets'.
TRAJECTORY_FIELDS: tuple[str, ...] = (
    "seed", "n_robots", "n_targets", "work_radius", "steps", "dt", "start_square",
    "target_max_speed", "turn_probability", "max_turn_angle_deg", "observation_range")

_EPS = float(np.finfo(float).eps)
_REL_SLACK = 1e-9
#: Cells (candidate x target) handled per vectorised block (also read by the memory
#: estimate of cmommt.experiments.memory).
BLOCK_CELLS = 2_000_000
#: Pairs of masks compared at once when removing dominated masks.
_PAIR_BUDGET = 1_000_000
#: Branch-and-bound nodes before a cluster is handed to the MILP: the bounds of the
#: search are weak on large clusters, where the MILP's LP relaxation is nearly tight.
_NODE_LIMIT = 3000
_NODE_LIMIT_LARGE = 300
_LARGE_CLUSTER = 32
#: The bound's methods: the exact static bound, and a proven upper bound on it.
BOUND_METHODS = ("exact", "proven")
#: :func:`proven_bound` computes the exact values of a cluster of at most this many
#: targets; a larger one gets the cheap bounds of :func:`_loose_values`.
PROVEN_EXACT_MAX = 48


@dataclass(frozen=True, eq=False)
class BoundResult:
    """The static bound of one target trajectory.

    Attributes
    ----------
    covered : (T+1,) int array
        Most targets ``n_robots`` discs of radius ``radius`` cover at step t = 0..T.
    n_robots, n_targets : int
        Team size n_R and number of targets n_T (>= 1).
    radius : float
        Disc radius R1 [units].
    milp_calls : int
        Cluster values that needed the MILP (the branch and bound exceeded its budget).
    method : {"exact", "proven"}
        ``"exact"``: ``covered`` is the most targets the discs cover (:func:`static_bound`);
        ``"proven"``: an upper bound on it (:func:`proven_bound`).
    exact_steps : int or None
        Of a proven bound, the steps 0..T where it is the exact value.
    a_bound : float
        ``mean(covered[1:]) / n_targets``, averaged like the A-metric (not an argument).
    """

    covered: np.ndarray
    n_robots: int
    n_targets: int
    radius: float
    milp_calls: int = 0
    method: str = "exact"
    exact_steps: int | None = None
    a_bound: float = field(init=False)

    def __post_init__(self) -> None:
        cov = np.asarray(self.covered)
        if cov.ndim != 1 or cov.size < 2 or not np.issubdtype(cov.dtype, np.integer):
            raise ValueError(f"covered: expected an int array of shape (T+1,) with T >= 1, "
                             f"got {cov.dtype} {cov.shape}")
        if self.n_targets < 1 or self.n_robots < 1:
            raise ValueError("n_robots and n_targets must be >= 1")
        if cov.min() < 0 or cov.max() > self.n_targets:
            raise ValueError(f"covered: counts must lie in [0, {self.n_targets}]")
        cov = cov.astype(np.int64)
        cov.setflags(write=False)
        object.__setattr__(self, "covered", cov)
        object.__setattr__(self, "a_bound", float(cov[1:].mean() / self.n_targets))

    @property
    def steps(self) -> int:
        return int(self.covered.size - 1)


# ----------------------------------------------------------------------------- trajectory

def scenario_target_trajectory(scenario: Scenario) -> np.ndarray:
    """The ``(T+1, n_T, 4)`` target states of ``scenario``, without running any controller.

    Calls the simulator's own functions in its order (placement stream: robots' then the
    targets' start; targets stream: turn, then move with reflection, every step), so the
    result equals ``simulate(scenario, ...).targets`` bit for bit for every controller.
    """
    from cmommt.sim import targets as target_model
    from cmommt.sim.simulator import initial_state, seed_streams

    rng_place, rng_targets, _ = seed_streams(scenario.seed, scenario.n_robots)
    _, tgts = initial_state(scenario, rng_place)
    max_turn = np.deg2rad(scenario.max_turn_angle_deg)
    out = np.empty((scenario.steps + 1, scenario.n_targets, 4))
    out[0] = tgts
    for t in range(scenario.steps):
        tgts = target_model.turn(rng_targets, tgts, scenario.turn_probability, max_turn)
        tgts = target_model.move_reflecting(tgts, scenario.dt, scenario.work_radius)
        out[t + 1] = tgts
    return out


def scenario_bound(scenario: Scenario, method: str = "exact") -> BoundResult:
    """The static bound of ``scenario`` (see the module docstring); ``method`` is
    ``"exact"`` (:func:`static_bound`) or ``"proven"`` (:func:`proven_bound`)."""
    fn = static_bound if method == "exact" else proven_bound
    if method not in BOUND_METHODS:
        raise UsageError(f"method: must be one of {', '.join(BOUND_METHODS)}, got {method!r}")
    return fn(scenario_target_trajectory(scenario), scenario.n_robots,
              scenario.observation_range)


# ----------------------------------------------------------------------------- candidates

def _radii(radius: float, scale: float) -> tuple[float, float]:
    """``(R_c, R_test)``: the radius candidates are built for, and the one they are tested with."""
    r_c = radius * (1.0 + _REL_SLACK)
    return r_c, r_c * (1.0 + 8.0 * math.sqrt(_EPS)) + 64.0 * _EPS * (scale + r_c)


def _pack(cov: np.ndarray, words: int) -> np.ndarray:
    """Boolean rows ``(N, n)`` -> ``(N, words)`` uint64 bitmasks (bit j = column j)."""
    packed = np.packbits(cov, axis=1, bitorder="little")
    buf = np.zeros((cov.shape[0], 8 * words), dtype=np.uint8)
    buf[:, :packed.shape[1]] = packed
    return buf.view(np.uint64)


def _candidate_masks(xy: np.ndarray, r_c: float, r_t: float) -> tuple[np.ndarray, np.ndarray]:
    """Covered-target masks of every candidate disc of the steps in ``xy`` ``(S, n, 2)``.

    Returns ``(step, masks)``: the step (0..S-1) of each candidate and its ``(N, W)``
    uint64 mask.
    """
    s_count, n, _ = xy.shape
    words = (n + 63) // 64
    iu, ju = np.triu_indices(n, 1)
    diff = xy[:, iu] - xy[:, ju]                                  # (S, pairs, 2)
    d2 = np.einsum("spk,spk->sp", diff, diff)
    s_idx, p_idx = np.nonzero(d2 <= (2.0 * r_t) ** 2)
    a, b = xy[s_idx, iu[p_idx]], xy[s_idx, ju[p_idx]]
    d = np.sqrt(d2[s_idx, p_idx])
    h = np.sqrt(np.maximum(r_c * r_c - 0.25 * d * d, 0.0))
    ratio = np.divide(h, d, out=np.zeros_like(d), where=d > 0)
    # The rim disc to the left of (lower index -> higher index); see the module docstring.
    left = np.stack((a[:, 1] - b[:, 1], b[:, 0] - a[:, 0]), axis=1) * ratio[:, None]
    centres = np.concatenate((xy.reshape(-1, 2), 0.5 * (a + b) + left))
    steps = np.concatenate((np.repeat(np.arange(s_count), n), s_idx))
    masks = np.empty((centres.shape[0], words), dtype=np.uint64)
    block = max(1, BLOCK_CELLS // max(n, 1))
    px, py = np.ascontiguousarray(xy[:, :, 0]), np.ascontiguousarray(xy[:, :, 1])
    for lo in range(0, centres.shape[0], block):
        st = steps[lo:lo + block]
        dx = np.take(px, st, axis=0)
        dx -= centres[lo:lo + block, 0:1]
        dy = np.take(py, st, axis=0)
        dy -= centres[lo:lo + block, 1:2]
        dx *= dx
        dy *= dy
        dx += dy
        masks[lo:lo + block] = _pack(dx <= r_t * r_t, words)
    return steps, masks


def _to_ints(masks: np.ndarray) -> list[int]:
    cols = [masks[:, w].tolist() for w in range(masks.shape[1])]
    if len(cols) == 1:
        return cols[0]
    return [sum(v << (64 * w) for w, v in enumerate(vals)) for vals in zip(*cols)]


def _maximal_per_step(steps: np.ndarray, masks: np.ndarray, s_count: int) -> list[list[int]]:
    """Distinct, maximal masks of each step, as Python ints.

    Masks are taken by decreasing size, one size at a time for all steps together; a mask
    is kept when no kept (larger) mask of its step contains it.  Only maximal masks are
    ever compared against, so the work is about (masks) x (maximal masks per step).
    """
    keys = tuple(masks[:, w] for w in range(masks.shape[1])) + (steps,)
    order = np.lexsort(keys)
    steps, masks = steps[order], masks[order]
    first = np.ones(steps.size, dtype=bool)
    first[1:] = (steps[1:] != steps[:-1]) | (masks[1:] != masks[:-1]).any(axis=1)
    steps, masks = steps[first], masks[first]
    pop = np.bitwise_count(masks).sum(axis=1).astype(np.int64)
    by_size = np.lexsort((steps, -pop))
    bounds = np.flatnonzero(np.diff(pop[by_size])) + 1
    words = masks.shape[1]
    kept = np.empty(0, dtype=np.int64)           # indices, sorted by step
    for level in np.split(by_size, bounds):      # each level sorted by step
        if kept.size:
            counts = np.bincount(steps[kept], minlength=s_count)
            starts = np.cumsum(counts) - counts
            reps = counts[steps[level]]
            if reps.any():
                # Pairs (mask of this level, larger kept mask of the same step), in chunks,
                # gathered from compact per-word copies.
                kcols = [np.ascontiguousarray(masks[kept, w]) for w in range(words)]
                lcols = [np.ascontiguousarray(masks[level, w]) for w in range(words)]
                dom = np.zeros(level.size, dtype=bool)
                ends = np.cumsum(reps)
                lo = 0
                while lo < level.size:
                    base = ends[lo] - reps[lo]
                    hi = int(np.searchsorted(ends, base + _PAIR_BUDGET, side="right"))
                    hi = max(hi, lo + 1)
                    r = reps[lo:hi]
                    a = np.repeat(np.arange(lo, hi), r)
                    b = np.repeat(starts[steps[level[lo:hi]]] - (np.cumsum(r) - r), r)
                    b += np.arange(a.size)
                    sub = np.ones(a.size, dtype=bool)
                    for w in range(words):
                        ma = lcols[w][a]
                        sub &= (ma & kcols[w][b]) == ma
                    dom[a[sub]] = True
                    lo = hi
                level = level[~dom]
        kept = np.concatenate((kept, level))
        kept = kept[np.argsort(steps[kept], kind="stable")]
    steps, masks = steps[kept], masks[kept]
    ints = _to_ints(masks)
    out: list[list[int]] = [[] for _ in range(s_count)]
    for st, m in zip(steps.tolist(), ints):
        out[st].append(m)
    return out


def maximal_sets(targets_xy: np.ndarray, radius: float) -> list[list[int]]:
    """Per step, the distinct maximal sets of targets a candidate disc covers.

    Parameters
    ----------
    targets_xy : (T+1, n_T, 2) or (T+1, n_T, 4) array
        Target positions (velocities, if given, are ignored).
    radius : float
        Disc radius R1 (> 0).

    Returns
    -------
    list of list of int
        For each step, bitmasks (bit j = target j) of the covered sets no other candidate
        covers a superset of; together they cover every target.
    """
    xy = _positions(targets_xy)
    if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a finite number > 0, got {radius!r}")
    scale = float(np.abs(xy).max()) if xy.size else 0.0
    r_c, r_t = _radii(float(radius), scale)
    n = xy.shape[1]
    out: list[list[int]] = []
    chunk = max(1, BLOCK_CELLS // max(1, n * n))
    for lo in range(0, xy.shape[0], chunk):
        part = xy[lo:lo + chunk]
        steps, masks = _candidate_masks(part, r_c, r_t)
        out.extend(_maximal_per_step(steps, masks, part.shape[0]))
    return out


def _positions(targets_xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(targets_xy, dtype=float)
    if xy.ndim != 3 or xy.shape[2] not in (2, 4):
        raise ValueError(f"targets: expected shape (T+1, n_T, 2) or (T+1, n_T, 4), "
                         f"got {xy.shape}")
    xy = np.ascontiguousarray(xy[:, :, :2])
    if not np.isfinite(xy).all():
        raise ValueError("targets: positions must be finite")
    return xy


# ----------------------------------------------------------------------------- max coverage

class _Budget(Exception):
    """The branch and bound exceeded its node budget."""


def _greedy(sets: Sequence[int], k_max: int) -> list[int]:
    """Greedy coverage with 0..k_max sets (a lower bound); stops growing once complete."""
    free = 0
    for s in sets:
        free |= s
    vals, total = [0], 0
    for _ in range(k_max):
        if not free:
            vals.append(total)
            continue
        gain, best = max(((s & free).bit_count(), s) for s in sets)
        total += gain
        free &= ~best
        vals.append(total)
    return vals


def _neighbourhoods(sets: Sequence[int]) -> list[tuple[int, int]]:
    """``(bit, union of the sets containing it)`` per element, fewest sets first."""
    universe = 0
    for s in sets:
        universe |= s
    rows = []
    while universe:
        bit = universe & -universe
        universe ^= bit
        containing = [s for s in sets if s & bit]
        nb = 0
        for s in containing:
            nb |= s
        rows.append((len(containing), nb.bit_count(), bit, nb))
    rows.sort()
    return [(bit, nb) for _, _, bit, nb in rows]


def _packing(free: int, order: Sequence[tuple[int, int]]) -> int:
    """Size of a greedy set of free elements no two of which share a set."""
    count = 0
    for bit, nb in order:
        if free & bit:
            count += 1
            free &= ~nb
            if not free:
                break
    return count


def _branch_and_bound(sets: Sequence[int], k: int, lower: int, node_limit: int) -> int:
    """Most elements ``k`` of ``sets`` cover; ``lower`` is a value known to be reachable.

    Branches on the free element with the fewest sets: covered by its first, second, ...
    set (earlier ones excluded below), or by none (all its sets excluded).  A node is cut
    when ``covered + min(|free|, sum of the r best gains, |free| - (packing - r))`` cannot
    beat the incumbent.  Raises :class:`_Budget` beyond ``node_limit`` nodes.
    """
    order = _neighbourhoods(sets)
    best = lower
    nodes = 0

    def visit(allowed: list[int], free: int, r: int, value: int) -> None:
        nonlocal best, nodes
        nodes += 1
        if nodes > node_limit:
            raise _Budget
        gains: list[tuple[int, int]] = []
        reach = 0
        for s in allowed:
            g = (s & free).bit_count()
            if g:
                gains.append((g, s))
                reach |= s
        free &= reach
        n_free = free.bit_count()
        if n_free == 0 or r == 0:
            best = max(best, value)
            return
        gains.sort(reverse=True)
        ub = value + min(n_free, sum(g for g, _ in gains[:r]))
        if ub <= best:
            return
        if r < n_free:
            p = _packing(free, order)
            if p > r and value + n_free - (p - r) <= best:
                return
        bit = next(b for b, _ in order if free & b)
        mine = [(g, s) for g, s in gains if s & bit]
        others = [s for g, s in gains if not s & bit]
        for i, (g, s) in enumerate(mine):
            best = max(best, value + g)
            if r > 1:
                visit(others + [t for _, t in mine[i + 1:]], free & ~s, r - 1, value + g)
        visit(others, free & ~bit, r, value)

    universe = 0
    for s in sets:
        universe |= s
    visit(list(sets), universe, k, 0)
    return best


def _milp(sets: Sequence[int], k: int, lower: int, upper: int) -> int:
    """Exact maximum coverage by a MILP (HiGHS); falls back to ``upper`` unless proven."""
    import scipy.sparse as sp

    from cmommt.solvers import SolverOptions, Status, solve_milp
    from cmommt.solvers.milp import MILP

    universe = 0
    for s in sets:
        universe |= s
    elems = [i for i in range(universe.bit_length()) if universe >> i & 1]
    q, m = len(sets), len(elems)
    rows, cols = [], []
    for r, e in enumerate(elems):
        for j, s in enumerate(sets):
            if s >> e & 1:
                rows.append(r)
                cols.append(j)
    cover = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, q))
    # variables x_0..x_{q-1} (disc chosen), y_0..y_{m-1} (target covered): max sum y,
    # y_e <= sum of the x covering e, sum x <= k.
    a = sp.vstack([sp.hstack([-cover, sp.identity(m)]),
                   sp.hstack([sp.csr_matrix(np.ones((1, q))), sp.csr_matrix((1, m))])])
    milp = MILP(c=np.r_[np.zeros(q), -np.ones(m)], A=a.tocsr(),
                row_lower=np.full(m + 1, -np.inf), row_upper=np.r_[np.zeros(m), float(k)],
                col_lower=np.zeros(q + m), col_upper=np.ones(q + m),
                integrality=np.r_[np.ones(q), np.zeros(m)].astype(np.int8))
    res = solve_milp(milp, options=SolverOptions(mip_rel_gap=0.0, time_limit=600.0))
    if res.status is not Status.OPTIMAL or res.x is None or res.objective is None:
        return upper
    # The solver's optimum is a proof up to its tolerances; the chosen discs, counted
    # exactly, must reach it (else keep the safe side, the upper bound).
    chosen = [s for s, x in zip(sets, res.x[:q]) if x > 0.5]
    covered = 0
    for s in chosen[:k]:
        covered |= s
    proven = math.floor(-res.objective + 1e-6)
    value = covered.bit_count()
    return max(lower, value) if value >= proven else min(upper, max(proven, lower))


def max_coverage(sets: Sequence[int], k: int, *, node_limit: int | None = None,
                 lower: int | None = None, upper: int | None = None,
                 stats: dict[str, int] | None = None) -> int:
    """Most elements that ``k`` of the bitmask ``sets`` cover together (exact).

    Parameters
    ----------
    sets : sequence of int
        Bitmasks (non-negative).
    k : int
        Number of sets to choose (>= 0).
    node_limit : int, optional
        Branch-and-bound nodes before the MILP takes over (0: MILP at once); by default
        fewer on clusters of more than 32 elements.
    lower, upper : int, optional
        A reachable value and a proven bound, if known (they only speed things up).
    stats : dict, optional
        Incremented: ``"bb"`` searches, ``"milp"`` MILP calls.
    """
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    sets = sorted({int(s) for s in sets if s}, key=lambda s: (-s.bit_count(), s))
    universe = 0
    for s in sets:
        universe |= s
    m = universe.bit_count()
    if k == 0 or not sets:
        return 0
    lo = _greedy(sets, k)[k] if lower is None else max(lower, _greedy(sets, k)[k])
    hi = m if upper is None else min(upper, m)
    hi = min(hi, sum(s.bit_count() for s in sets[:k]))
    if lo >= hi:
        return hi
    if node_limit is None:
        node_limit = _NODE_LIMIT if m <= _LARGE_CLUSTER else _NODE_LIMIT_LARGE
    if stats is not None:
        stats["bb"] = stats.get("bb", 0) + 1
    try:
        return _branch_and_bound(sets, k, lo, node_limit)
    except _Budget:
        if stats is not None:
            stats["milp"] = stats.get("milp", 0) + 1
        return _milp(sets, k, lo, hi)


# ----------------------------------------------------------------------------- one step

@dataclass
class _Cluster:
    """A cluster's maximal sets and the bracket ``lo[k] <= f(k) <= hi[k]``, k = 0..K."""

    sets: list[int]
    size: int
    lo: list[int]
    hi: list[int]
    packed: bool = False
    """Whether ``hi`` includes the packing bound (computed only when a gap needs it)."""

    @classmethod
    def of(cls, sets: list[int], k_max: int) -> _Cluster:
        union = 0
        for s in sets:
            union |= s
        m = union.bit_count()
        lo = _greedy(sets, k_max)
        # Beyond the greedy cover's size every target is covered: f = m from there on.
        full = next((k for k, v in enumerate(lo) if v == m), k_max)
        lo = lo[:full + 1]
        sizes = sorted((s.bit_count() for s in sets), reverse=True)
        hi = [min(m, sum(sizes[:k])) for k in range(len(lo))]
        return cls(sets, m, lo, hi)

    def tighten(self) -> None:
        """Add the packing bound: of P targets no disc covers two of, k discs cover <= k."""
        union = 0
        for s in self.sets:
            union |= s
        pack = _packing(union, _neighbourhoods(self.sets))
        self.hi = [max(lo, min(hi, self.size - max(0, pack - k)))
                   for k, (lo, hi) in enumerate(zip(self.lo, self.hi))]
        self.packed = True

    def settle(self, k: int, value: int) -> None:
        """Record the exact value at ``k`` and what monotonicity implies around it."""
        self.lo[k] = self.hi[k] = value
        for j in range(k + 1, len(self.lo)):
            self.lo[j] = max(self.lo[j], value)
        for j in range(k):
            self.hi[j] = min(self.hi[j], value)


def _knapsack(values: Sequence[Sequence[int]], budget: int) -> tuple[int, list[int]]:
    """Max of ``sum_c values[c][k_c]`` over ``sum k_c <= budget`` (each ``values[c]``
    non-decreasing, constant beyond its end) and an allocation reaching it (the smallest
    ``k_c`` among equals, item by item)."""
    best = np.zeros(budget + 1, dtype=np.int64)
    choice: list[np.ndarray] = []
    for vals in values:
        top = min(len(vals) - 1, budget)
        new = best.copy()
        arg = np.zeros(budget + 1, dtype=np.int64)
        # k ascending with a strict ">": the first k reaching the maximum, as a loop would.
        for k in range(1, top + 1):
            cand = best[:budget + 1 - k] + int(vals[k])
            upd = cand > new[k:]
            new[k:][upd] = cand[upd]
            arg[k:][upd] = k
        choice.append(arg)
        best = new
    alloc = [0] * len(values)
    j = budget
    for c in range(len(values) - 1, -1, -1):
        alloc[c] = int(choice[c][j])
        j -= alloc[c]
    return int(best[budget]), alloc


def _components(sets: Sequence[int]) -> list[list[int]]:
    """Group sets whose elements connect (a union-find over bitmasks)."""
    groups: list[tuple[int, list[int]]] = []
    for s in sets:
        mask, members = s, [s]
        rest = []
        for g_mask, g_sets in groups:
            if g_mask & s:
                mask |= g_mask
                members.extend(g_sets)
            else:
                rest.append((g_mask, g_sets))
        rest.append((mask, members))
        groups = rest
    return [sorted(g, key=lambda s: (-s.bit_count(), s)) for _, g in groups]


def _step_cover(sets: Sequence[int], n_robots: int, cache: dict[tuple[int, ...], _Cluster],
                stats: dict[str, int], fixed: Sequence[Sequence[int]] = ()) -> int:
    """Most targets ``n_robots`` discs cover, given the step's maximal sets.

    ``fixed`` are further clusters known only by upper bounds on their values
    (:func:`_loose_values`): they join the knapsack as they are, so the result is then an
    upper bound.
    """
    singles: list[int] = []
    clusters: list[_Cluster] = []
    for group in _components(sets):
        if len(group) == 1:
            singles.append(group[0].bit_count())
            continue
        key = tuple(group)
        cl = cache.get(key)
        if cl is None:
            cl = cache[key] = _Cluster.of(group, n_robots)
        clusters.append(cl)
    singles.sort(reverse=True)
    single_vals = [0]
    for v in singles[:n_robots]:
        single_vals.append(single_vals[-1] + v)
    # Every cluster covered by its greedy cover, and discs to spare: all targets covered.
    if not fixed and all(c.lo[-1] == c.size for c in clusters) and \
            len(singles) + sum(len(c.lo) - 1 for c in clusters) <= n_robots:
        return sum(singles) + sum(c.size for c in clusters)
    while True:
        ub, alloc = _knapsack([single_vals] + [c.hi for c in clusters] + list(fixed),
                              n_robots)
        gaps = [(c.size, i) for i, (c, k) in enumerate(zip(clusters, alloc[1:]))
                if c.lo[k] < c.hi[k]]
        if not gaps:
            return ub
        _, i = min(gaps)
        cl, k = clusters[i], alloc[1 + i]
        if not cl.packed:
            cl.tighten()
            continue
        cl.settle(k, max_coverage(cl.sets, k, lower=cl.lo[k], upper=cl.hi[k], stats=stats))


def _checked(targets_xy_trajectory: np.ndarray, n_robots: int, radius: float) -> np.ndarray:
    """The ``(T+1, n_T, 2)`` positions of a bound's arguments, or a one-line UsageError."""
    xy = np.asarray(targets_xy_trajectory)
    if xy.ndim == 3 and xy.shape[1] == 0:
        raise UsageError("targets: the trajectory has no targets; the bound is a fraction "
                         "of n_T >= 1 targets")
    if isinstance(n_robots, bool) or not isinstance(n_robots, (int, np.integer)) \
            or n_robots < 1:
        raise UsageError(f"n_robots: must be an integer >= 1, got {n_robots!r}")
    try:
        xy = _positions(xy)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if xy.shape[0] < 2:
        raise UsageError(f"targets: need steps 0..T with T >= 1, got {xy.shape[0]} step(s)")
    if not (isinstance(radius, (int, float, np.floating)) and math.isfinite(radius)
            and radius > 0):
        raise UsageError(f"observation_range: must be a finite number > 0, got {radius!r}")
    return xy


def static_bound(targets_xy_trajectory: np.ndarray, n_robots: int,
                 radius: float) -> BoundResult:
    """The static bound of a target trajectory (see the module docstring).

    Parameters
    ----------
    targets_xy_trajectory : (T+1, n_T, 2) or (T+1, n_T, 4) array
        Target positions at steps 0..T (a run's ``targets``; velocities are ignored).
    n_robots : int
        Number of discs n_R (>= 1).
    radius : float
        Observation range R1 [units] (> 0).

    Returns
    -------
    BoundResult
        ``covered[t]`` for t = 0..T and ``a_bound``.

    Raises
    ------
    UsageError
        No targets, fewer than two steps, or non-finite positions.
    """
    xy = _checked(targets_xy_trajectory, n_robots, radius)
    n_robots, n_targets = int(n_robots), xy.shape[1]
    covered = np.empty(xy.shape[0], dtype=np.int64)
    stats: dict[str, int] = {}
    if n_robots >= n_targets:      # one disc centred on each target
        covered[:] = n_targets
    else:
        cache: dict[tuple[int, ...], _Cluster] = {}
        for t, sets in enumerate(maximal_sets(xy, float(radius))):
            covered[t] = _step_cover(sets, n_robots, cache, stats)
    return BoundResult(covered=covered, n_robots=n_robots, n_targets=n_targets,
                       radius=float(radius), milp_calls=stats.get("milp", 0))


# ----------------------------------------------------------------------------- proven bound

def _loose_values(members: np.ndarray, indptr: np.ndarray, indices: np.ndarray,
                  k_max: int) -> list[int]:
    """Upper bounds on the most targets ``k`` discs cover in one cluster, k = 0..k_max.

    ``indptr``/``indices`` (CSR) list, for every target, the targets within ``2 R_test``
    of it; ``members`` are the cluster's targets.  A disc that covers target ``p`` covers
    no target outside that list, so one disc covers at most ``1 + max`` list length and
    ``k`` discs at most the sum of the ``k`` largest; and a greedy packing of ``P``
    targets, no two of them in each other's list, needs ``P`` discs, so ``k`` discs leave
    at least ``P - k`` of the cluster's ``m`` targets uncovered.
    """
    m = int(members.size)
    n_close = 1 + (indptr[members + 1] - indptr[members])
    acc = np.concatenate(([0], np.cumsum(np.sort(n_close)[::-1][:k_max])))
    blocked = np.zeros(indptr.size - 1, dtype=bool)
    pack = 0
    for p in members[np.argsort(n_close, kind="stable")].tolist():
        if not blocked[p]:
            pack += 1
            blocked[indices[indptr[p]:indptr[p + 1]]] = True
    top = min(k_max, m)
    return [int(min(m, acc[min(k, acc.size - 1)], m - max(0, pack - k)))
            for k in range(top + 1)]


def proven_bound(targets_xy_trajectory: np.ndarray, n_robots: int, radius: float,
                 exact_max: int = PROVEN_EXACT_MAX) -> BoundResult:
    """A proven upper bound on :func:`static_bound`, affordable on large teams.

    Per step the targets split into clusters, the connected components of "within
    ``2 R_test`` of each other" (found with a k-d tree, so the cost follows the close
    pairs rather than ``n_T^2``): no disc covers targets of two of them.
    A cluster of at most ``exact_max`` targets gets its exact values from the maximal
    sets, as in :func:`static_bound`; a larger one (the crowded ones, where the candidate
    discs cost ``n^2`` masks of ``n`` bits) gets the upper bounds of
    :func:`_loose_values`.  The knapsack over the clusters then gives at every step a
    number of targets no placement of ``n_robots`` discs exceeds; where no cluster is
    large it is the exact value.

    Parameters and errors are those of :func:`static_bound`; ``milp_calls`` counts the
    exact refinements' MILPs, and ``BoundResult.method`` is ``"proven"``.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    xy = _checked(targets_xy_trajectory, n_robots, radius)
    n_robots, n_targets = int(n_robots), xy.shape[1]
    covered = np.empty(xy.shape[0], dtype=np.int64)
    stats: dict[str, int] = {}
    exact_steps = 0
    if n_robots >= n_targets:
        covered[:] = n_targets
        return BoundResult(covered=covered, n_robots=n_robots, n_targets=n_targets,
                           radius=float(radius), method="proven", exact_steps=xy.shape[0])
    scale = float(np.abs(xy).max())
    r_c, r_t = _radii(float(radius), scale)
    cache: dict[tuple[int, ...], _Cluster] = {}
    for t in range(xy.shape[0]):
        pos = xy[t]
        # A superset of the pairs within 2 R_test (the tree's own distances, padded) only
        # merges clusters and raises the counts, so the bound stays an upper bound.
        half = cKDTree(pos).query_pairs(2.0 * r_t * (1.0 + 1e-9), output_type="ndarray")
        ones = np.ones(2 * half.shape[0], dtype=np.int8)
        graph = csr_matrix((ones, (np.concatenate((half[:, 0], half[:, 1])),
                                   np.concatenate((half[:, 1], half[:, 0])))),
                           shape=(n_targets, n_targets))
        n_comp, label = connected_components(graph, directed=False)
        size = np.bincount(label, minlength=n_comp)
        small = size[label] <= exact_max
        fixed: list[list[int]] = []
        if not small.all():
            by_label = np.argsort(label, kind="stable")
            first = np.concatenate(([0], np.cumsum(size)))
            for c in np.flatnonzero(size > exact_max).tolist():
                fixed.append(_loose_values(by_label[first[c]:first[c + 1]], graph.indptr,
                                           graph.indices, n_robots))
        sets: list[int] = []
        if small.any():
            idx = np.flatnonzero(small)
            steps, masks = _candidate_masks(pos[idx][None, :, :], r_c, r_t)
            sets = _maximal_per_step(steps, masks, 1)[0]
        exact_steps += not fixed
        covered[t] = _step_cover(sets, n_robots, cache, stats, fixed) if sets or fixed else 0
    return BoundResult(covered=covered, n_robots=n_robots, n_targets=n_targets,
                       radius=float(radius), milp_calls=stats.get("milp", 0),
                       method="proven", exact_steps=exact_steps)
