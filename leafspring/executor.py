"""Where a batch of independent tasks runs: this process, local worker processes, or a Dask cluster.

One executor for every batch job of leafspring (the surfaces sweep, the ride study, diagnose's FE runs,
the benchmarks' fan-outs): tasks are module-level functions with picklable arguments;
``finished(item, outcome)`` is called in this process as each task ends, with ``outcome()`` returning
the task's result or raising its error.

Local pools are :func:`leafspring.parallel.map_unordered`: fresh worker processes (numba and fork do not
mix) that die with their parent however it ends (the kernel's parent-death signal, a watchdog on the
parent's pid, their closed task pipe), so an interrupted run leaves no orphaned workers computing on and
no semaphores behind.
"""
from __future__ import annotations

import inspect
import logging

from .parallel import default_workers

log = logging.getLogger(__name__)

__all__ = ["run_tasks", "raising", "default_workers", "ClusterUnavailable"]


def run_tasks(tasks, finished, *, workers: int | None = None, scheduler=None) -> str:
    """Run ``tasks`` and report each through ``finished``; returns a description of the executor.

    Parameters
    ----------
    tasks : list of (item, func, args, key)
        ``func(*args)`` is run; ``item`` is handed back to ``finished``; ``key`` (str or None)
        names the task on a Dask cluster (equal keys are computed once there).
    finished : callable(item, outcome)
        Called with a callable ``outcome`` that returns the task's value or raises its exception. A task whose
        ``func`` is a generator function reports every item it yields as it comes (local processes and in
        this process; on a Dask cluster all at its end), and an exception once, where it stops.
    workers : int, optional
        Local worker processes (default: the cores available); 1 runs in this process.
    scheduler : str or distributed.Client, optional
        A Dask distributed scheduler address (or a connected Client) instead of local processes.
    """
    if scheduler is not None:
        return _run_dask(tasks, finished, scheduler)
    return _run_local(tasks, finished, workers or default_workers())


def raising(exc):
    """An ``outcome`` callable (as ``run_tasks`` hands to ``finished``) that raises ``exc``."""
    def outcome():
        raise exc
    return outcome


def _run_local(tasks, finished, workers) -> str:
    if workers == 1:
        for item, func, args, _ in tasks:
            if inspect.isgeneratorfunction(func):
                try:
                    for value in func(*args):
                        finished(item, lambda value=value: value)
                except Exception as exc:  # noqa: BLE001 - reported as the task's outcome
                    finished(item, raising(exc))
            else:
                finished(item, lambda func=func, args=args: func(*args))
        return "in-process (1 worker)"
    from contextlib import closing

    from .parallel import map_unordered

    n = min(int(workers), len(tasks))
    # one function per batch (map_unordered's contract); group by it, keeping submission order within each
    by_func = {}
    for item, func, args, _ in tasks:
        by_func.setdefault(func, []).append((item, args))
    for func, group in by_func.items():
        streams = inspect.isgeneratorfunction(func)
        with closing(map_unordered(func, [args for _, args in group], n)) as outcomes:
            for o in outcomes:
                if streams and o.error is None and not o.partial:
                    continue  # a generator task's end: its items were reported
                finished(group[o.index][0], o.result)
    return f"local processes ({n} workers)"


def _listed(func, *args) -> list:
    """The items of the generator ``func(*args)`` as a list (a generator task on a cluster)."""
    return list(func(*args))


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
        streams = {}
        for item, func, args, key in tasks:
            if inspect.isgeneratorfunction(func):  # a cluster task returns once: the generator's items as a list
                func, args = _listed, (func, *args)
            fut = client.submit(func, *args, key=key) if key else client.submit(func, *args, pure=False)
            futures[fut] = item
            streams[fut] = func is _listed
        for fut in as_completed(list(futures)):
            if streams[fut] and fut.status != "error":
                for value in fut.result():
                    finished(futures[fut], lambda value=value: value)
            else:
                finished(futures[fut], fut.result)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        if own:
            client.close()
    return f"dask ({address}, {n_workers} workers)"
