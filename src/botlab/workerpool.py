"""Worker processes that no signal can hang: the pool behind the report's figures
(report/parallel.py) and tune's evaluations (tune/pool.py).

``WorkerPool(count, context)`` starts `count` processes; ``map(fn, tasks)`` runs
``fn(*task)`` on them and returns the results in the tasks' order; ``kill()`` ends
them at once, ``close()`` after their current task.  Unlike ProcessPoolExecutor no
manager thread reads a shared pipe: each worker has its own socket pair, workers
ignore SIGINT and SIGTERM, any exception out of ``map`` kills and reaps them within
TEARDOWN_S, and a worker dies with its parent.  Why, and each rule:
docs/reliability.md, "Issue 18: signals"."""

from __future__ import annotations

import atexit
import multiprocessing
import multiprocessing.connection
import multiprocessing.util  # registers its exit hook before ours: ours runs first
import os
import signal
import sys
import time
import weakref
from concurrent.futures.process import _ExceptionWithTraceback
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

__all__ = ["TEARDOWN_S", "WorkerLost", "WorkerPool"]

# SIGKILL takes effect at once; reaping a killed process takes milliseconds,
# tens of them on a loaded machine.  A process still there after this (stuck
# in the kernel) is left to die on its own rather than wait for.
TEARDOWN_S = 1.0

_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_PR_SET_PDEATHSIG = 1  # linux/prctl.h

# the parent ends of every pool's sockets: a forked worker closes those it inherited
_PARENT_ENDS: "weakref.WeakSet[multiprocessing.connection.Connection]" = weakref.WeakSet()
_OPEN_POOLS: "weakref.WeakSet[WorkerPool]" = weakref.WeakSet()


class WorkerLost(RuntimeError):
    """A worker ended (killed, out of memory) before it replied.  `results`
    holds the replies that came, None for the others."""

    def __init__(self, message: str, results: list[tuple[bool, Any] | None]) -> None:
        super().__init__(message)
        self.results = results


@contextmanager
def _stop_signals_blocked() -> Iterator[None]:
    # A signal that arrives meanwhile is delivered when unblocked: in the parent
    # its handler raises then, after the pool has recorded the new worker.
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _die_with_parent() -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # no prctl to be had: the socket's EOF ends the worker
        pass


def _worker_main(conn: multiprocessing.connection.Connection, forked_from: int | None,
                 initializer: Callable[..., None] | None, initargs: tuple) -> None:
    for s in _STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)  # blocked by the fork (see _start)
    _die_with_parent()
    if forked_from is not None and os.getppid() != forked_from:
        return  # the parent died before prctl took hold
    for end in list(_PARENT_ENDS):  # inherited by a fork: held here, they would hide the parent's EOF
        end.close()
    if initializer is not None:
        initializer(*initargs)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return  # the parent is gone, and its work with it
        if task is None:
            return
        fn, args = task
        try:
            reply: tuple[bool, Any] = (True, fn(*args))
        except BaseException as error:
            reply = (False, _ExceptionWithTraceback(error, error.__traceback__))
        try:
            conn.send(reply)
        except (BrokenPipeError, ConnectionResetError):
            return
        except Exception as error:  # the result does not pickle (nothing was sent)
            conn.send((False, _ExceptionWithTraceback(error, error.__traceback__)))


class _Worker:
    def __init__(self, process: multiprocessing.process.BaseProcess, conn: multiprocessing.connection.Connection):
        self.process = process
        self.conn = conn


class WorkerPool:
    """`count` processes of `context`, each running ``initializer(*initargs)``
    once; see the module's docstring for the rules."""

    def __init__(self, count: int, context: multiprocessing.context.BaseContext,
                 initializer: Callable[..., None] | None = None, initargs: tuple = ()) -> None:
        if not (isinstance(count, int) and count >= 1):
            raise ValueError(f"a pool needs a whole number >= 1 of workers, got {count!r}")
        self._workers: list[_Worker] = []
        _OPEN_POOLS.add(self)
        try:
            for _ in range(count):
                self._start(context, initializer, initargs)
        except BaseException:
            self.kill()
            raise

    def _start(self, context, initializer, initargs) -> None:
        parent_end, child_end = context.Pipe(duplex=True)
        # a forked worker's parent is this process; a forkserver's, the server
        forked_from = os.getpid() if context.get_start_method() == "fork" else None
        try:
            process = context.Process(target=_worker_main, args=(child_end, forked_from, initializer, initargs),
                                      name="botlab-worker", daemon=True)
            _PARENT_ENDS.add(parent_end)  # before the fork: the worker closes its copy too
            with _stop_signals_blocked():
                process.start()
                self._workers.append(_Worker(process, parent_end))
        except BaseException:
            if not any(w.conn is parent_end for w in self._workers):
                _PARENT_ENDS.discard(parent_end)
                parent_end.close()
            raise
        finally:
            child_end.close()  # the worker's alone now: its death is this end's EOF

    @property
    def size(self) -> int:
        return len(self._workers)

    def map_outcomes(self, fn: Callable[..., Any], tasks: Sequence[tuple]) -> list[tuple[bool, Any]]:
        """(True, result) or (False, exception) per task, in the tasks' order.
        Raises WorkerLost if a worker ended first; on that or any other
        exception (KeyboardInterrupt too) the pool is killed."""
        if not self._workers:
            raise RuntimeError("the worker pool is closed")
        try:
            return self._run(fn, list(tasks))
        except BaseException:
            self.kill()
            raise

    def map(self, fn: Callable[..., Any], tasks: Sequence[tuple]) -> list[Any]:
        """fn(*task) per task, in order; the first task's (in order) exception is raised."""
        outcomes = self.map_outcomes(fn, tasks)
        for ok, value in outcomes:
            if not ok:
                raise value
        return [value for _, value in outcomes]

    def _run(self, fn: Callable[..., Any], tasks: list[tuple]) -> list[tuple[bool, Any]]:
        results: list[tuple[bool, Any] | None] = [None] * len(tasks)
        upcoming = iter(range(len(tasks)))
        busy: dict[multiprocessing.connection.Connection, tuple[_Worker, int]] = {}
        idle = list(self._workers)
        remaining = len(tasks)
        while remaining:
            while idle:
                index = next(upcoming, None)
                if index is None:
                    break
                worker = idle.pop()
                worker.conn.send((fn, tasks[index]))
                busy[worker.conn] = (worker, index)
            sentinels = {w.process.sentinel: w for w, _ in busy.values()}
            for ready in multiprocessing.connection.wait([*busy, *sentinels]):
                worker = sentinels.get(ready)
                conn = worker.conn if worker is not None else ready
                if conn not in busy or (worker is not None and conn.poll(0)):
                    continue  # replied already, or its reply is read below (its conn is ready too)
                worker, index = busy.pop(conn)
                try:
                    results[index] = conn.recv()
                except (EOFError, OSError):
                    worker.process.join(TEARDOWN_S)
                    raise WorkerLost(f"a worker process ended (exit status {worker.process.exitcode}) "
                                     "before its reply", results) from None
                remaining -= 1
                idle.append(worker)
        return results  # type: ignore[return-value]

    def kill(self) -> None:
        """SIGKILL every worker and reap it, within TEARDOWN_S."""
        workers, self._workers = self._workers, []
        _OPEN_POOLS.discard(self)
        for w in workers:
            try:
                w.process.kill()
            except (OSError, ValueError, AttributeError):  # gone already, or never started
                pass
        self._reap(workers)

    def close(self) -> None:
        """Ask every worker to stop after its task; those that do not within
        TEARDOWN_S are killed."""
        workers, self._workers = self._workers, []
        _OPEN_POOLS.discard(self)
        for w in workers:
            try:
                w.conn.send(None)
            except OSError:
                pass
        deadline = time.monotonic() + TEARDOWN_S
        for w in workers:
            w.process.join(max(0.0, deadline - time.monotonic()))
            if w.process.exitcode is None:
                w.process.kill()
        self._reap(workers)

    @staticmethod
    def _reap(workers: list[_Worker]) -> None:
        deadline = time.monotonic() + TEARDOWN_S
        for w in workers:
            try:
                w.process.join(max(0.0, deadline - time.monotonic()))
            except (AssertionError, ValueError):  # never started
                pass
            w.conn.close()

    def __enter__(self) -> "WorkerPool":
        return self

    def __exit__(self, exc_type, *_exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.kill()


@atexit.register
def _kill_open_pools() -> None:
    # multiprocessing's own exit hook would SIGTERM (ignored here) and then
    # join the workers: a pool left open would hang the exit
    for pool in list(_OPEN_POOLS):
        pool.kill()
