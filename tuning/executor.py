"""Where the cells of a sweep run: a local process pool (default) or Ray tasks on a cluster.

Both executors take a picklable function and its argument tuples and yield ``(argument,
result)`` pairs as the cells finish, in any order. Every cell carries its own seed, so the
results do not depend on which executor ran them, nor on the order.

    --executor local --workers N          # a ProcessPoolExecutor (N = 1: in this process)
    --executor ray [--address auto|HOST:PORT]   # Ray tasks; without --address Ray starts locally

Ray is an optional extra: ``pip install .[ray]``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Protocol

from nmpc.exceptions import ConfigError


class Executor(Protocol):
    name: str

    def run(self, fn: Callable, args: Iterable[tuple], max_in_flight: int | None = None,
            more: Callable[[tuple, Any], Iterable[tuple]] | None = None) -> Iterator[tuple[tuple, Any]]:
        """``fn(*a)`` for every ``a``; ``more(a, result)`` may return further arguments to run
        (an adaptive sweep: the next force of a column after a recovery)."""

    def close(self) -> None: ...


class LocalExecutor:
    """A process pool of ``workers`` processes (``workers <= 1``: in this process)."""

    name = "local"

    def __init__(self, workers: int = 2) -> None:
        self.workers = max(int(workers), 1)
        # workers start from a fresh interpreter (forkserver), so they read OMP_NUM_THREADS as set
        # by this package rather than inherit a parent's BLAS thread pool (ipf_env/__init__.py)
        self._pool = (ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("forkserver"))
                      if self.workers > 1 else None)

    def run(self, fn, args, max_in_flight=None, more=None):
        queue = list(args)
        if self._pool is None:
            while queue:
                a = queue.pop(0)
                r = fn(*a)
                yield a, r
                if more is not None:
                    queue.extend(more(a, r))
            return
        limit = max_in_flight or 4 * self.workers
        running: dict = {}
        while queue or running:
            while queue and len(running) < limit:
                a = queue.pop(0)
                running[self._pool.submit(fn, *a)] = a
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                a = running.pop(fut)
                r = fut.result()
                yield a, r
                if more is not None:
                    queue.extend(more(a, r))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)


class RayExecutor:
    """Ray tasks, on the cluster at ``address`` (``auto``: the one this machine belongs to) or on a
    local Ray started for the run (``address=None``)."""

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        if address is None:
            # a Ray of our own on this machine: keep all its traffic on the loopback interface (Ray
            # otherwise binds the machine's routable address); read by Ray when it is imported
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        try:
            import ray
        except ImportError as e:
            raise ConfigError("--executor ray needs Ray: pip install 'versatile-locomotion[ray]' "
                              "(or pip install ray)") from e
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            kwargs: dict[str, Any] = {"address": address, "include_dashboard": False, "log_to_driver": False}
            if address is None and workers:
                kwargs["num_cpus"] = int(workers)
            ray.init(**kwargs)
        self._remote: dict[Callable, Any] = {}

    def run(self, fn, args, max_in_flight=None, more=None):
        ray = self._ray
        remote = self._remote.setdefault(fn, ray.remote(num_cpus=1)(fn))
        limit = max_in_flight or max(2 * int(ray.cluster_resources().get("CPU", 1)), 2)
        queue = list(args)
        running: dict = {}
        while queue or running:
            while queue and len(running) < limit:
                a = queue.pop(0)
                running[remote.remote(*a)] = a
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                a = running.pop(ref)
                r = ray.get(ref)
                yield a, r
                if more is not None:
                    queue.extend(more(a, r))

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--executor", choices=["local", "ray"], default="local",
                        help="local process pool (default) or Ray tasks")
    parser.add_argument("--address", default=None,
                        help="Ray cluster to join: auto or HOST:PORT (default: start Ray locally)")
    parser.add_argument("--workers", type=int, default=2, help="local processes (Ray: CPUs of a local Ray)")


def make_executor(kind: str = "local", workers: int = 2, address: str | None = None) -> Executor:
    if kind == "local":
        if address is not None:
            raise ConfigError(f"--address {address!r} needs --executor ray")
        return LocalExecutor(workers)
    if kind == "ray":
        return RayExecutor(address, workers)
    raise ConfigError(f"--executor {kind!r}: allowed: local, ray")
