"""Local worker processes that never outlive the process that started them.

:func:`map_unordered` runs ``fn(*args)`` for every argument tuple on ``workers`` fresh Python
processes and yields an :class:`Outcome` per task as tasks finish. It is the local half of
:func:`leafspring.executor.run_tasks`, through which every fan-out of leafspring runs (``sweep``,
``diagnose``'s FE prefetch, ``ride-study``).

Why not :class:`concurrent.futures.ProcessPoolExecutor`: when its parent is killed with SIGKILL
its workers stay alive (re-parented, blocked on a pipe) and its semaphores are reported leaked.
Here each worker

* asks the Linux kernel to SIGKILL it when its parent dies (``prctl(PR_SET_PDEATHSIG)``),
* also polls ``os.getppid()`` from a watchdog thread (other POSIX systems), and
* exits when its task pipe closes,

and the parent talks to its workers over plain pipes (length-prefixed pickles), so there are no
named semaphores and no resource-tracker process to leave behind. Workers are started fresh
(``python -c ...``, like multiprocessing's 'spawn': numba and fork do not mix) with the parent's
``sys.path`` and log level; what they print goes to the parent's stderr. They ignore SIGINT: a
Ctrl-C reaches the parent, which then kills them.
"""
from __future__ import annotations

import inspect
import logging
import os
import pickle
import selectors
import struct
import subprocess
import sys
import traceback
from dataclasses import dataclass

log = logging.getLogger(__name__)

__all__ = ["Outcome", "WorkerError", "WorkerProcess", "map_unordered", "default_workers", "worker_main"]

_HEADER = struct.Struct("<Q")
_WORKER_CODE = "from leafspring.parallel import worker_main; worker_main()"


class WorkerError(RuntimeError):
    """A worker process ended without returning its task's result (crashed or was killed)."""


@dataclass
class Outcome:
    """One finished task: its index in the argument list and its value or the exception it raised."""

    index: int
    value: object = None
    error: BaseException | None = None
    partial: bool = False  # one item a generator task yielded (the task runs on); False: the task's end

    def result(self):
        """The task's value; re-raises the task's exception."""
        if self.error is not None:
            raise self.error
        return self.value


def default_workers() -> int:
    """The cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


# ---------------------------------------------------------------------------------------------
# framing
# ---------------------------------------------------------------------------------------------

def _send(fh, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    fh.write(_HEADER.pack(len(data)) + data)
    fh.flush()


def _read_exact(fh, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        b = fh.read(n - got)
        if not b:
            return None
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _recv_bytes(fh) -> bytes:
    """The next frame on ``fh``; raises EOFError when the other side has gone."""
    head = _read_exact(fh, _HEADER.size)
    if head is None:
        raise EOFError
    body = _read_exact(fh, _HEADER.unpack(head)[0])
    if body is None:
        raise EOFError
    return body


def _recv(fh):
    return pickle.loads(_recv_bytes(fh))


# ---------------------------------------------------------------------------------------------
# worker side
# ---------------------------------------------------------------------------------------------

def _die_with_parent(parent_pid: int) -> None:
    import signal
    import threading
    import time

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - the watchdog below still holds
            pass
    if os.getppid() != parent_pid:  # the parent died before the request above took effect
        os._exit(1)

    def watch():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watch, name="leafspring-parent-watch", daemon=True).start()


def worker_main() -> None:
    """Entry point of a worker process (``python -c "...worker_main()" PARENT_PID``, see :data:`_WORKER_CODE`)."""
    import signal

    parent_pid = int(sys.argv[1])
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the result channel is a private copy of stdout; anything printed goes to stderr instead
    chan_out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    chan_in = os.fdopen(os.dup(0), "rb")
    try:
        setup = _recv(chan_in)
    except EOFError:
        return
    sys.path[:] = setup["sys_path"]
    if setup.get("log_level") is not None:
        logging.basicConfig(level=setup["log_level"], format="%(levelname)s %(name)s: %(message)s")
    while True:
        try:
            task_id, fn, args = _recv(chan_in)
        except EOFError:
            return
        try:
            value = fn(*args)
            if inspect.isgenerator(value):  # each item goes back as it comes, the task's end after them
                for item in value:
                    _send(chan_out, (task_id, "part", item))
                value = None
            reply = (task_id, True, value)
        except BrokenPipeError:
            return
        except Exception as exc:  # noqa: BLE001 - handed back to the parent as the task's outcome
            exc.__traceback__ = None
            reply = (task_id, False, exc, traceback.format_exc())
        try:
            try:
                _send(chan_out, reply)
            except BrokenPipeError:
                raise
            except Exception:  # noqa: BLE001 - unpicklable value or exception: send its text
                msg = "".join(traceback.format_exception_only(*sys.exc_info()[:2])).strip()
                _send(chan_out, (task_id, False, RuntimeError(f"task result could not be sent back: {msg}"),
                                 reply[3] if len(reply) > 3 else ""))
        except BrokenPipeError:
            return


# ---------------------------------------------------------------------------------------------
# parent side
# ---------------------------------------------------------------------------------------------

class _Worker:
    def __init__(self, setup):
        self.proc = subprocess.Popen([sys.executable, "-c", _WORKER_CODE, str(os.getpid())],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, close_fds=True)
        # results are read unbuffered: a buffered reader would read ahead into the next frame (a generator
        # task sends several), which then sits in its buffer while select() waits on the empty pipe
        self.results = open(self.proc.stdout.fileno(), "rb", buffering=0, closefd=False)
        self.task = None
        _send(self.proc.stdin, setup)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        for fh in (self.proc.stdin, self.proc.stdout):
            try:
                fh.close()
            except OSError:
                pass


def map_unordered(fn, arg_tuples, workers: int | None = None):
    """Run ``fn(*args)`` for each tuple of ``arg_tuples`` on ``workers`` local processes (default:
    all cores; 1 runs in this process); yield an :class:`Outcome` per task in finishing order.

    A task whose ``fn`` returns a generator reports each item it yields as it comes (``Outcome.partial``),
    then its end (value None). ``fn`` and the arguments must be picklable (a module-level function). A task's exception comes
    back in its outcome; a worker that dies mid-task gives :class:`WorkerError` for that task and is
    replaced. Closing the generator before the end (use ``contextlib.closing``, so an exception or
    Ctrl-C in the loop body closes it at once) kills the workers; on normal completion they exit on
    their own. Workers also die with this process, however it ends.
    """
    tasks = [tuple(a) for a in arg_tuples]
    n = min(int(workers or default_workers()), len(tasks))
    if n <= 1:
        for i, args in enumerate(tasks):
            try:
                value = fn(*args)
                if inspect.isgenerator(value):
                    for item in value:
                        yield Outcome(i, item, partial=True)
                    value = None
            except Exception as exc:  # noqa: BLE001 - the caller decides via Outcome.result()
                yield Outcome(i, error=exc)
            else:
                yield Outcome(i, value)
        return
    root = logging.getLogger()
    setup = {"sys_path": list(sys.path), "log_level": root.level if root.handlers else None}
    pending = list(range(len(tasks)))[::-1]  # pop() from the end = submission order
    pool: list[_Worker] = []
    sel = selectors.DefaultSelector()
    done_ok = False

    def start():
        w = _Worker(setup)
        pool.append(w)
        sel.register(w.results, selectors.EVENT_READ, w)
        return w

    def give(w) -> bool:
        """Hand ``w`` the next task; False if ``w`` is dead."""
        if not pending:
            return True
        i = pending[-1]
        try:
            _send(w.proc.stdin, (i, fn, tasks[i]))
        except (BrokenPipeError, OSError):
            return False
        pending.pop()
        w.task = i
        return True

    try:
        for _ in range(n):
            start()
        for w in list(pool):
            give(w)
        running = sum(w.task is not None for w in pool)
        while running:
            for key, _ in sel.select():
                w = key.data
                try:
                    raw = _recv_bytes(w.results)
                except EOFError:
                    sel.unregister(w.results)
                    pool.remove(w)
                    w.kill()
                    running -= 1
                    if w.task is not None:
                        yield Outcome(w.task, error=WorkerError(
                            f"worker process {w.proc.pid} ended (exit code {w.proc.returncode}) while running "
                            f"task {w.task}"))
                    w.task = None
                    if pending:
                        nw = start()
                        if give(nw):
                            running += 1
                    continue
                try:
                    msg = pickle.loads(raw)
                except Exception as exc:  # noqa: BLE001 - e.g. an exception type that cannot be rebuilt
                    msg = (w.task, False, RuntimeError(f"task result could not be read back: {exc!r}"), "")
                i, ok = msg[0], msg[1]
                if ok == "part":  # an item of a generator task: the worker runs on with it
                    yield Outcome(i, msg[2], partial=True)
                    continue
                w.task = None
                running -= 1
                if ok:
                    out = Outcome(i, msg[2])
                else:
                    exc = msg[2]
                    if len(msg) > 3 and msg[3] and hasattr(exc, "add_note"):
                        exc.add_note("in a worker process:\n" + msg[3].rstrip())
                    out = Outcome(i, error=exc)
                if pending and give(w):
                    running += 1
                yield out
        done_ok = True
    finally:
        sel.close()
        for w in pool:
            if done_ok:
                try:
                    w.proc.stdin.close()  # EOF: the worker returns
                    w.proc.wait(timeout=10)
                except (OSError, subprocess.TimeoutExpired):
                    pass
            w.kill()


class WorkerProcess:
    """One worker process that keeps its module state from call to call (e.g. a simulation it advances step
    by step): :meth:`submit` sends ``fn(*args)`` to it, :meth:`result` waits for the value (re-raising the
    call's exception), so several workers run at once. A worker of :func:`map_unordered`'s kind: a fresh
    interpreter that dies with this process, however it ends; :meth:`close` ends it now."""

    def __init__(self):
        root = logging.getLogger()
        self._w = _Worker({"sys_path": list(sys.path), "log_level": root.level if root.handlers else None})
        self._task = 0

    @property
    def pid(self) -> int:
        return self._w.proc.pid

    def submit(self, fn, *args) -> None:
        self._task += 1
        _send(self._w.proc.stdin, (self._task, fn, args))

    def result(self):
        try:
            msg = _recv(self._w.proc.stdout)
        except EOFError:
            raise WorkerError(f"worker process {self.pid} ended (exit code {self._w.proc.poll()})") from None
        if not msg[1]:
            exc = msg[2]
            if len(msg) > 3 and msg[3] and hasattr(exc, "add_note"):
                exc.add_note("in a worker process:\n" + msg[3].rstrip())
            raise exc
        return msg[2]

    def close(self) -> None:
        self._w.kill()
