"""What a run, a bound or a sweep will need in memory, checked before it starts.

One estimator for every command that allocates by the size of a scenario (``cmommt run``,
``cmommt bound``, ``cmommt run --bound``, ``cmommt experiment``, and the scale work of
issue 32): :func:`run_bytes`, :func:`bound_bytes` and :func:`sweep_bytes` give the
expected peak, :func:`check_fits` refuses with one line when it exceeds what the machine
has (:func:`available_bytes`), before anything is computed or written.

The estimates are models of the allocations, with coefficients measured with
``tracemalloc`` (numpy's arrays included) on 2026-12-22 and rounded up; see
``tests/experiments/test_memory.py``, which holds each estimate above the measured peak
and within a factor of it:

* a run: the simulator's per-step matrices of robot-target and robot-robot distances
  and knowledge (about 110 bytes per robot-target pair with the ``random`` controller,
  430 with A-CMOMMT's force vectors, about 110 per robot pair), plus the record of
  :class:`~cmommt.sim.result.RunResult` (positions, velocities, accelerations,
  observed flags and the per-robot-step arrays), plus the interpreter and numpy;
* the static bound (:mod:`cmommt.analysis.bound`): the pair arrays of a chunk of steps
  (``n_T^2`` per step, as many steps as fit :data:`cmommt.analysis.bound.BLOCK_CELLS`),
  a coverage block of up to ``BLOCK_CELLS`` cells and, in the worst case of every target
  pair within 2 R1 (the start square), one bitmask of ``ceil(n_T / 64)`` words per pair
  and step of the chunk;
* a sweep on the local engine: every worker may hold its largest run or bound at once.

Memory comes from ``MemAvailable`` in ``/proc/meminfo`` (what can be allocated without
swapping), capped by a cgroup v2 ``memory.max``; where neither exists,
``os.sysconf`` gives the physical memory.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from cmommt.errors import ConfigError

#: The interpreter with numpy and the package imported, before any run [bytes].
BASE_BYTES = 150_000_000
#: Bytes per robot-target pair and per robot pair of the simulator's step, for a
#: controller that allocates per pair (A-CMOMMT and its variants) and for one that does not.
PAIR_BYTES = {"acmommt": 450, "local": 450}
PAIR_BYTES_DEFAULT = 450
#: Per robot pair: on a crowded start every robot's view holds every teammate, as index
#: pairs (sim.neighbours) and the view's own copies of their states (151 measured).
ROBOT_PAIR_BYTES = 170
#: Bytes per robot or target and step of the record (x, y, vx, vy, accelerations, the
#: observed flag) and per robot-step of the per-robot arrays (roles, statuses, times).
RECORD_BYTES = 140
ROBOT_STEP_BYTES = 200
#: Per target pair and step of a chunk of the bound (pair differences, distances,
#: rim-disc centres), per cell (candidate x target) of a coverage block, and per
#: candidate beyond its mask words.
BOUND_CELL_BYTES = 60
BOUND_BLOCK_BYTES = 40
BOUND_CANDIDATE_BYTES = 40


def available_bytes() -> int:
    """Memory this process can still allocate [bytes] (see the module docstring)."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = 2**63 - 1
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
        if limit != "max":
            avail = min(avail, int(limit) - used)
    except (OSError, ValueError):
        pass
    return max(0, int(avail))


def run_bytes(n_robots: int, n_targets: int, steps: int, controller: str = "") -> int:
    """Expected peak memory of one run [bytes], the interpreter included."""
    pair = PAIR_BYTES.get(controller, PAIR_BYTES_DEFAULT)
    step = pair * n_robots * n_targets + ROBOT_PAIR_BYTES * n_robots * n_robots
    record = RECORD_BYTES * (steps + 1) * (n_robots + n_targets) \
        + ROBOT_STEP_BYTES * steps * n_robots
    return BASE_BYTES + step + record


def bound_bytes(n_targets: int, steps: int) -> int:
    """Expected peak memory of the static bound of ``steps`` steps [bytes] (worst case)."""
    from cmommt.analysis.bound import BLOCK_CELLS

    n = max(1, n_targets)
    chunk = min(steps + 1, max(1, BLOCK_CELLS // (n * n)))  # steps per chunk, as the bound
    candidates = chunk * (n + n * (n - 1) // 2)
    words = math.ceil(n / 64)
    return (BASE_BYTES + BOUND_CELL_BYTES * chunk * n * n
            + BOUND_BLOCK_BYTES * min(BLOCK_CELLS, candidates * n)
            + candidates * (3 * 8 * words + BOUND_CANDIDATE_BYTES))


def sweep_bytes(workers: int, largest_run: int, largest_bound: int) -> int:
    """Expected peak of a sweep on the local engine [bytes]: every worker (a process with
    its own interpreter) holding the largest run or bound at once, plus the parent."""
    return BASE_BYTES + workers * max(largest_run, largest_bound)


def gigabytes(n: int) -> str:
    """``n`` bytes as ``"12.3 GB"`` (decimal units, as free(1) -h --si prints)."""
    return f"{n / 1e9:.1f} GB"


def check_fits(needed: int, what: str, field: str) -> None:
    """Refuse (one line naming ``field``) when ``needed`` bytes exceed what is available."""
    have = available_bytes()
    if needed > have:
        raise ConfigError(field, f"{what} needs about {gigabytes(needed)} of memory, this "
                                 f"machine has {gigabytes(have)} available "
                                 "(MemAvailable); use a smaller size")


__all__ = ["available_bytes", "bound_bytes", "check_fits", "gigabytes", "run_bytes",
           "sweep_bytes"]
