"""Per-run seeds of a sweep.

A run's scenario seed depends on the sweep's base seed and the run's index only::

    seed(base, i) = SeedSequence(base).spawn(i + 1)[i]  ->  first 63 bits of its state

It does *not* depend on the point (controller, team size, work radius).  Run ``i`` of
every point therefore starts from the same placement stream and the same target
heading-change stream (see :mod:`cmommt.sim.world`), so controllers and radii are
compared on paired samples: the difference between two controllers at one point is a
mean of per-seed differences, whose standard error is smaller than that of two
independent samples.  Because the seed is a pure function of ``(base, i)``, the result of
a run does not depend on which engine, worker or batch executed it.
"""

from __future__ import annotations

import numpy as np

from cmommt.validation import check_int


def run_seed(base: int, index: int) -> int:
    """Scenario seed of run ``index`` of a sweep with base seed ``base``.

    Parameters
    ----------
    base : int
        The sweep's base seed (``--seed``), >= 0.
    index : int
        The run's index within its point, >= 0.

    Returns
    -------
    int
        A seed in ``[0, 2**63 - 1]``, equal to the first 63 bits of the state of the
        ``index``-th child of ``SeedSequence(base)``.
    """
    check_int("seed", base, 0, 2**63 - 1)
    check_int("run_index", index, 0)
    # spawn_key=(index,) is exactly the child SeedSequence(base).spawn() hands out at
    # position ``index``, without spawning the ones before it.
    child = np.random.SeedSequence(entropy=base, spawn_key=(index,))
    return int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))
