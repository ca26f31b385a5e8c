"""Who is near whom: the pairs of points within a radius, found through a uniform grid.

The views, the knowledge rules and the A-metric (:mod:`cmommt.sim.views`,
:mod:`cmommt.sim.world`) only ever ask "which robots/targets are within ``r`` of this
robot".  On a small team the all-pairs distance matrices answer that fastest; on a large
one they cost ``n_R * n_T`` time and memory although each robot has only a few
neighbours.  :func:`pairs_within` answers it in time proportional to the points and the
pairs near each other: the points of ``b`` are bucketed into square cells of side ``r``,
so every point within ``r`` of a point of ``a`` lies in one of the 3 x 3 cells around it,
and (the cells of one column being consecutive in the sorted order) those are three
ranges of the sorted points per point of ``a``.

Exactness: the grid only proposes candidates; every candidate's distance is then computed
by :func:`distances`, the same floating-point expression as the dense matrices of
:class:`cmommt.sim.views.Geometry`, and kept when ``<= r``.  A pair within ``r`` is always
proposed (the cell arithmetic is padded below), so the pairs found are exactly those the
dense matrices hold, with bit-identical distances.

This module knows nothing of robots or targets, so any layer of :mod:`cmommt.sim` that
needs neighbours (for example a network of messages between robots) can reuse it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The cells are at least this fraction of the points' extent wide, so that a cell index
#: stays below 1e6 and the rounding of the divisions stays far below the cells' padding.
_MIN_CELL = 1e-6


def distances(a: np.ndarray, b: np.ndarray, ia: np.ndarray, ib: np.ndarray) -> np.ndarray:
    """Euclidean distances ``|a[ia, :2] - b[ib, :2]|``, elementwise over the index arrays.

    The expression is the one :class:`cmommt.sim.views.Geometry` evaluates for its dense
    matrices (difference, then ``einsum`` of the squares over the last axis, then
    ``sqrt``), so a pair's distance is the same float in both.
    """
    # Two 1-d differences cost far less than a fancy-indexed (k, 2) block; the sum of the
    # two squares is the same float as the einsum over a length-2 axis (the test suite
    # holds both to each other).
    dx = a[:, 0][ia] - b[:, 0][ib]
    dy = a[:, 1][ia] - b[:, 1][ib]
    return np.sqrt(dx * dx + dy * dy)


@dataclass(frozen=True, eq=False)
class Pairs:
    """Pairs ``(i, j)`` of a point ``i`` of one set and a point ``j`` of another, with
    their distance ``d``, sorted by ``i``, then ``d``, then ``j``.

    That is the order in which a view lists a robot's neighbours (closest first, ties by
    index), so the pairs of robot ``i`` are the slice ``start[i]:start[i + 1]``.
    """

    i: np.ndarray  # (k,) int64
    j: np.ndarray  # (k,) int64
    d: np.ndarray  # (k,) float64

    @classmethod
    def of(cls, i: np.ndarray, j: np.ndarray, d: np.ndarray) -> Pairs:
        """The pairs in the canonical order (sorting whatever order they came in)."""
        by_d = np.argsort(d)
        order = by_d[np.argsort(_small_int(i[by_d]), kind="stable")]
        io, do = i[order], d[order]
        if io.shape[0] > 1 and bool(np.any((io[1:] == io[:-1]) & (do[1:] == do[:-1]))):
            # Two pairs of one i at the same distance: the unstable sort by d left their
            # j in any order, which only the full three-key sort settles.
            order = np.lexsort((j, d, i))
        # Otherwise no two pairs of one i share a distance, so the order by d within
        # each i is unique and the stable sort by i kept it.
        return cls(i[order], j[order], d[order])

    def __len__(self) -> int:
        return int(self.i.shape[0])

    def select(self, mask: np.ndarray) -> Pairs:
        """The pairs where ``mask`` holds (the order is kept)."""
        return Pairs(self.i[mask], self.j[mask], self.d[mask])

    def within(self, r: float) -> Pairs:
        """The pairs with ``d <= r``."""
        return self.select(self.d <= r)

    def start(self, n: int) -> np.ndarray:
        """``(n + 1,)`` offsets: the pairs of point ``i`` are ``start[i]:start[i + 1]``."""
        out = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.i, minlength=n), out=out[1:])
        return out


def _small_int(x: np.ndarray) -> np.ndarray:
    """``x`` as int16 where it fits (numpy's stable sort of int16 is a radix sort)."""
    if x.shape[0] and 0 <= int(x.min()) and int(x.max()) < 2**15:
        return x.astype(np.int16)
    return x


def _expand(lo: np.ndarray, cnt: np.ndarray) -> np.ndarray:
    """``concatenate([arange(l, l + c) for l, c in zip(lo, cnt)])``, vectorized."""
    total = int(cnt.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    first = np.cumsum(cnt) - cnt
    return np.repeat(lo - first, cnt) + np.arange(total, dtype=np.int64)


def candidate_pairs(a: np.ndarray, b: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays ``(ia, ib)`` of a superset of the pairs with ``|a_i - b_j| <= r``.

    Each pair is proposed once.  Positions are the first two columns of ``a`` and ``b``.
    """
    na, nb = a.shape[0], b.shape[0]
    empty = np.zeros(0, dtype=np.int64)
    if na == 0 or nb == 0:
        return empty, empty
    if not np.isfinite(r):
        ia, ib = np.divmod(np.arange(na * nb, dtype=np.int64), nb)
        return ia, ib
    # Cells slightly larger than r: a pair within r then differs by at most one cell per
    # axis even after the rounding of the divisions below (relative error 1e-16 of a
    # quotient below 1e6, against a padding of 1e-9 cells).
    extent = max(float(np.abs(a[:, 0:2]).max()), float(np.abs(b[:, 0:2]).max()))
    cell = max(r, _MIN_CELL * extent, 1e-300) * (1.0 + 1e-9)
    ax = np.floor(a[:, 0] / cell)
    ay = np.floor(a[:, 1] / cell)
    bx = np.floor(b[:, 0] / cell)
    by = np.floor(b[:, 1] / cell)
    x0 = min(float(ax.min()), float(bx.min())) - 1.0
    y0 = min(float(ay.min()), float(by.min())) - 1.0
    nyi = int(max(float(ay.max()), float(by.max())) + 1.0 - y0 + 1.0)
    kb = (bx - x0).astype(np.int64) * nyi + (by - y0).astype(np.int64)
    order = np.argsort(kb, kind="stable")
    keys = kb[order]
    # The cells (x + dx, y - 1 .. y + 1) of one column are consecutive keys.
    cols = (ax - x0).astype(np.int64)[:, None] + np.array([-1, 0, 1], dtype=np.int64)
    lo_key = cols * nyi + (ay - y0).astype(np.int64)[:, None] - 1
    lo = np.searchsorted(keys, lo_key.ravel(), side="left")
    hi = np.searchsorted(keys, lo_key.ravel() + 2, side="right")
    cnt = hi - lo
    ia = np.repeat(np.arange(na, dtype=np.int64), 3)
    return np.repeat(ia, cnt), order[_expand(lo, cnt)]


def pairs_within(a: np.ndarray, b: np.ndarray, r: float, *, same: bool = False) -> Pairs:
    """The pairs ``(i, j)`` with ``|a_i - b_j| <= r``, in :class:`Pairs` order.

    Parameters
    ----------
    a, b : (n, >= 2) and (m, >= 2) arrays
        Points; the first two columns are the position.
    r : float
        Radius [units], ``>= 0``; ``<=`` counts (a pair exactly at ``r`` is within).
    same : bool
        ``b`` is ``a`` and the pairs ``(i, i)`` are left out.
    """
    ia, ib = candidate_pairs(a, b, r)
    if same:
        keep = ia != ib
        ia, ib = ia[keep], ib[keep]
    d = distances(a, b, ia, ib)
    keep = d <= r
    return Pairs.of(ia[keep], ib[keep], d[keep])
