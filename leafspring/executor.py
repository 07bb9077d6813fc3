"""Where a batch of independent tasks runs: this process, local worker processes, or a Dask cluster.

One executor for every batch job of leafspring (the surfaces sweep, the ride study): tasks are
module-level functions with picklable arguments; ``finished(item, outcome)`` is called in this
process as each task ends, with ``outcome()`` returning the task's result or raising its error.

Local pools use the 'spawn' start method (numba and fork do not mix) and die with their parent:
each worker watches its parent's process id and exits when the parent is gone (killed, crashed),
so an interrupted run leaves no orphaned workers computing on.
"""
from __future__ import annotations

import logging
import os

log = logging.getLogger(__name__)

__all__ = ["run_tasks", "default_workers"]

PARENT_POLL_S = 0.5  # how often a local worker checks that its parent is alive [s]


def default_workers() -> int:
    """The cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _watch_parent(parent_pid: int) -> None:
    """Worker initializer: exit this worker as soon as ``parent_pid`` is no longer its parent."""
    import threading
    import time

    def watch():
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(PARENT_POLL_S)

    threading.Thread(target=watch, name="leafspring-parent-watch", daemon=True).start()


def run_tasks(tasks, finished, *, workers: int | None = None, scheduler=None) -> str:
    """Run ``tasks`` and report each through ``finished``; returns a description of the executor.

    Parameters
    ----------
    tasks : list of (item, func, args, key)
        ``func(*args)`` is run; ``item`` is handed back to ``finished``; ``key`` (str or None)
        names the task on a Dask cluster (equal keys are computed once there).
    finished : callable(item, outcome)
    workers : int, optional
        Local worker processes (default: the cores available); 1 runs in this process.
    scheduler : str or distributed.Client, optional
        A Dask distributed scheduler address (or a connected Client) instead of local processes.
    """
    if scheduler is not None:
        return _run_dask(tasks, finished, scheduler)
    return _run_local(tasks, finished, workers or default_workers())


def _run_local(tasks, finished, workers) -> str:
    if workers == 1:
        for item, func, args, _ in tasks:
            finished(item, lambda func=func, args=args: func(*args))
        return "in-process (1 worker)"
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    n = min(int(workers), len(tasks))
    ex = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_watch_parent, initargs=(os.getpid(),))
    try:
        futures = {ex.submit(func, *args): item for item, func, args, _ in tasks}
        for fut in as_completed(futures):
            finished(futures[fut], fut.result)
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown(wait=True)
    return f"local processes ({n} workers, spawn)"


class ClusterUnavailable(RuntimeError):
    """A scheduler was given but dask.distributed is not installed."""


def _run_dask(tasks, finished, scheduler) -> str:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise ClusterUnavailable("a scheduler address needs dask.distributed: pip install 'leafspring[cluster]'") \
            from exc
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    address = getattr(client.scheduler, "address", None) or str(scheduler)
    n_workers = len(client.scheduler_info().get("workers", {}))
    log.info("running %d tasks on Dask scheduler %s (%d workers)", len(tasks), address, n_workers)
    futures = {}
    try:
        for item, func, args, key in tasks:
            fut = client.submit(func, *args, key=key) if key else client.submit(func, *args, pure=False)
            futures[fut] = item
        for fut in as_completed(list(futures)):
            finished(futures[fut], fut.result)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        if own:
            client.close()
    return f"dask ({address}, {n_workers} workers)"
