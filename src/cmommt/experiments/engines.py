"""Execution engines: where the tasks of a sweep run.

An engine maps one picklable, module-level function over a list of tasks and yields the
results as they complete, in any order.  A task is a batch of whole runs (never a single
solver call), so per-task overhead is paid once per batch.  Engines only compute; the
caller (the parent process) writes every result to the store, so workers never touch it.

Engines register themselves by name with :func:`register_engine`; ``--engine`` choices
come from :func:`available_engines`.

``local``
    A :class:`concurrent.futures.ProcessPoolExecutor` with ``workers`` processes started
    by *spawn*, so each worker is a fresh interpreter that sees ``THREAD_ENV`` before
    numpy or a solver loads its thread pool.
``ray``
    Ray tasks (optional extra ``cmommt[ray]``).  Attaches to the cluster in
    ``RAY_ADDRESS`` when that is set (``workers`` is then ignored: the cluster decides);
    otherwise starts a local Ray with ``workers`` CPUs.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from typing import Any, ClassVar

from cmommt.errors import UsageError
from cmommt.registry import Registry

#: One thread per worker for BLAS/OpenMP and MILP solvers: parallelism comes from the
#: workers, and oversubscribed threads would make solve times (and time-limit hits)
#: depend on the worker count.
THREAD_ENV: dict[str, str] = {
    "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1",
}


def _worker_init() -> None:
    os.environ.update(THREAD_ENV)
    # Ctrl-C goes to the whole process group; the parent handles it and stops the
    # workers, so they should not each print a KeyboardInterrupt traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Engine(ABC):
    """Runs tasks somewhere; use as a context manager around :meth:`imap_unordered`.

    Parameters
    ----------
    workers : int
        Number of parallel workers (>= 1).
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise UsageError(f"workers: must be an integer >= 1, got {workers!r}")
        self.workers = workers

    @classmethod
    def max_workers(cls) -> int:
        """The most workers this engine accepts: the CPUs this process may use
        (:func:`usable_cpus`), since more processes than cores on one machine add memory
        and contention, never speed (results do not depend on the worker count)."""
        return usable_cpus()

    def start(self) -> None:
        """Acquire resources; raise :class:`UsageError` if the engine cannot run."""

    @abstractmethod
    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[Any]:
        """Yield ``fn(task)`` for every task, in completion order."""

    def close(self) -> None:
        """Release resources (also after an error or interrupt)."""

    def __enter__(self) -> Engine:
        self.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask; ``os.cpu_count()`` where the
    platform has none)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


ENGINES: Registry[type[Engine]] = Registry("engine")


def register_engine(cls: type[Engine]) -> type[Engine]:
    """Class decorator: register an engine under ``cls.name``."""
    return ENGINES.add(cls.name, cls)


def available_engines() -> list[str]:
    return sorted(ENGINES.names())


def make_engine(name: str, workers: int) -> Engine:
    return ENGINES.get(name)(workers)


@register_engine
class LocalEngine(Engine):
    """Process pool on this machine (see the module docstring)."""

    name = "local"
    description = "process pool on this machine"

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self._pool: Any = None

    def start(self) -> None:
        from concurrent.futures import ProcessPoolExecutor

        # Spawned children inherit os.environ at creation; set it for them (the parent
        # has loaded its thread pools already, so this does not change the parent).
        os.environ.update(THREAD_ENV)
        self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_init,
                                         mp_context=multiprocessing.get_context("spawn"))

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[Any]:
        from concurrent.futures import as_completed

        futures = [self._pool.submit(fn, t) for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()

    def close(self) -> None:
        if self._pool is None:
            return
        pool, self._pool = self._pool, None
        # cancel_futures drops queued tasks; workers still busy with a run are
        # terminated, since their result could not be stored any more anyway.
        procs = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)


def _parse_ray_address(address: str) -> tuple[str, int] | None:
    """Host and port of a ``host:port`` or ``ray://host:port`` address; None for 'auto'."""
    addr = address.strip()
    if addr in ("auto", "local", ""):
        return None
    for prefix in ("ray://", "http://", "https://"):
        if addr.startswith(prefix):
            addr = addr[len(prefix):]
    host, sep, port = addr.rpartition(":")
    if not sep or not port.isdigit():
        raise UsageError(f"RAY_ADDRESS: expected host:port or ray://host:port, got {address!r}")
    return host.strip("[]"), int(port)


def _token_advice(address: str, invalid: bool) -> str:
    """What to do when Ray (2.61 and later: token authentication) refuses this driver."""
    what = "does not accept this machine's token" if invalid else "needs a token this machine lacks"
    return (f"RAY_ADDRESS: the Ray cluster at {address or 'local'} {what}: put the output of "
            "`ray get-auth-token` on its head node in ~/.ray/auth_token here, or set "
            "RAY_AUTH_TOKEN_PATH to a file holding it (docs/experiments.md, token authentication)")


@register_engine
class RayEngine(Engine):
    """Ray tasks, on the cluster in ``RAY_ADDRESS`` or a local Ray (see module docstring)."""

    name = "ray"
    description = "Ray tasks: RAY_ADDRESS cluster, else a local Ray"

    #: Seconds to wait for the head node's port before declaring it unreachable.
    connect_timeout = 5.0
    #: Workers of a cluster (``RAY_ADDRESS``) are its CPUs, known only once connected:
    #: a cap on typing errors, not a measure.  A local Ray is this machine's CPUs.
    cluster_max_workers = 4096

    @classmethod
    def max_workers(cls) -> int:
        if os.environ.get("RAY_ADDRESS", "").strip():
            return cls.cluster_max_workers
        return usable_cpus()

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self._ray: Any = None

    def start(self) -> None:
        try:
            import ray
        except ImportError:
            raise UsageError("engine: ray is not installed; pip install 'cmommt[ray]'") from None
        address = os.environ.get("RAY_ADDRESS", "").strip()
        hostport = _parse_ray_address(address) if address else None
        if hostport is not None:
            # ray.init retries a dead address for a long time; probe the port first so
            # an unreachable cluster is one line within seconds.
            try:
                socket.create_connection(hostport, timeout=self.connect_timeout).close()
            except OSError as exc:
                raise UsageError(f"RAY_ADDRESS: cannot reach Ray at {address} "
                                 f"({exc.strerror or exc})") from None
        kwargs: dict[str, Any] = {"log_to_driver": False}
        if address:
            kwargs["address"] = address
            kwargs["runtime_env"] = {"env_vars": dict(THREAD_ENV)}
        else:
            # A local Ray's raylet and workers inherit this environment.
            os.environ.update(THREAD_ENV)
            kwargs["num_cpus"] = self.workers
            kwargs["include_dashboard"] = False
        try:
            ray.init(**kwargs)
        except Exception as exc:  # ray raises ConnectionError, RuntimeError, ...
            text = str(exc).strip()
            if "authentication token" in text.lower() or "token authentication" in text.lower():
                raise UsageError(_token_advice(address, invalid="invalid" in text.lower())) from None
            first = text.splitlines()[0] if text else type(exc).__name__
            raise UsageError(f"RAY_ADDRESS: cannot connect to Ray at {address or 'local'}: "
                             f"{first}") from None
        self._ray = ray

    def imap_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[Any]:
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=2)(fn)
        pending = [remote.remote(t) for t in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])

    def close(self) -> None:
        if self._ray is not None:
            ray, self._ray = self._ray, None
            ray.shutdown()
