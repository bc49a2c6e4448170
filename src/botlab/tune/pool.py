"""Where the evaluations run: serially, on a local process pool, or on Ray.

Every backend evaluates one gain set on the context's plants, split into
contiguous chunks, and returns the plants' scores in the plants' order: a
plant's score depends only on its spec and the gains (its seed is in the
spec), so a tune gives identical results whatever the backend and the
number of workers.

- serial: workers = 1, in this process.
- local (default for workers > 1): a botlab.workerpool.WorkerPool with the
  forkserver start method (spawn where there is none); each worker receives
  the context once, at start-up, and then only gains and indices.  On Ctrl-C
  or SIGTERM its workers are killed and reaped at once (issue 18: a
  ProcessPoolExecutor could hang there).
- Ray: ``ray_address="local"`` starts a Ray instance on this machine;
  anything else ("HOST:PORT" of a running head, "ray://HOST:PORT" of a Ray
  client server, "auto") joins that cluster.  The context goes to Ray's
  object store once; each chunk is a task.  Ray is an optional extra
  (``pip install botlab[ray]``); every node needs botlab installed.  A
  cluster address that does not accept a connection within
  CONNECT_TIMEOUT_S fails at once with a message.
"""

from __future__ import annotations

import copyreg
import dataclasses
import math
import multiprocessing
import os
import socket
import sys
from typing import Sequence

from botlab.core.drive import DriveGains, LoopGains
from botlab.tune.objective import EvalContext, PlantScore, evaluate_indices
from botlab.workerpool import WorkerPool


# The gains' dataclasses are made from the C tables under their C names
# (DriveLoopGains, ...), which their module exports under others: pickle
# (the pool's, Ray's) finds them through these reducers instead.
def _rebuild_loop_gains(values: dict) -> LoopGains:
    return LoopGains(**values)


def _rebuild_drive_gains(loops: dict) -> DriveGains:
    return DriveGains(**{name: _rebuild_loop_gains(values) for name, values in loops.items()})


def _reduce_loop_gains(g: LoopGains):
    return _rebuild_loop_gains, (dataclasses.asdict(g),)


def _reduce_drive_gains(g: DriveGains):
    return _rebuild_drive_gains, ({f.name: dataclasses.asdict(getattr(g, f.name)) for f in dataclasses.fields(g)},)


copyreg.pickle(LoopGains, _reduce_loop_gains)
copyreg.pickle(DriveGains, _reduce_drive_gains)

CONNECT_TIMEOUT_S = 3.0
CHUNKS_PER_WORKER = 2

_CONTEXT: EvalContext | None = None  # a pool worker's context


def chunks(n: int, parts: int) -> list[range]:
    """range(n) cut into at most `parts` contiguous, nearly equal ranges."""
    parts = max(1, min(int(parts), n))
    size = math.ceil(n / parts) if n else 0
    return [range(start, min(start + size, n)) for start in range(0, n, size)] if n else []


def _init_worker(context: EvalContext) -> None:
    global _CONTEXT
    _CONTEXT = context


def _pool_task(gains: DriveGains, indices: range) -> list[PlantScore]:
    assert _CONTEXT is not None, "a pool worker without its context"
    return evaluate_indices(_CONTEXT, gains, indices)


def _ray_task(context: EvalContext, gains: DriveGains, indices: range) -> list[PlantScore]:
    return evaluate_indices(context, gains, indices)


class Evaluator:
    """evaluate(gains) -> the scores of context.plants, in order."""

    def __init__(self, context: EvalContext, workers: int = 1, ray_address: str | None = None) -> None:
        if not (isinstance(workers, int) and workers >= 1):
            raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
        self.context = context
        self.workers = workers
        self.calls = 0
        self._pool: WorkerPool | None = None
        self._ray = None
        if ray_address is not None:
            self.backend = "ray"
            self._start_ray(ray_address)
        elif workers == 1 or len(context.plants) == 1:
            self.backend = "serial"
        else:
            self.backend = "process-pool"
            method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
            self._pool = WorkerPool(workers, multiprocessing.get_context(method),
                                    initializer=_init_worker, initargs=(context,))
        self._chunks = chunks(len(context.plants), workers * CHUNKS_PER_WORKER)

    def _start_ray(self, address: str) -> None:
        if address == "local" and "ray" not in sys.modules:
            # A local instance is this machine's alone: Ray's single-machine
            # mode (its default on Windows and macOS) keeps every one of its
            # processes on 127.0.0.1, where its cluster mode would use the
            # address it detects for the network.  Read when ray is imported,
            # by this process and by every worker it starts.  Nor does a local
            # instance report usage statistics to Ray's servers.
            os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        try:
            import ray
        except ImportError as error:
            raise RuntimeError(f"--ray needs Ray, an optional extra: pip install 'botlab[ray]' ({error})") from None
        if address != "local":
            check_reachable(address)
        options = dict(include_dashboard=False, log_to_driver=False, ignore_reinit_error=True,
                       configure_logging=False)
        if address == "local":
            ray.init(num_cpus=self.workers, **options)
        else:
            ray.init(address=address, **options)
        self._ray = ray
        self._ray_context = ray.put(self.context)
        self._ray_remote = ray.remote(_ray_task)

    def evaluate(self, gains: DriveGains) -> list[PlantScore]:
        self.calls += 1
        if self.backend == "serial":
            return evaluate_indices(self.context, gains, range(len(self.context.plants)))
        if self.backend == "process-pool":
            assert self._pool is not None
            parts = self._pool.map(_pool_task, [(gains, chunk) for chunk in self._chunks])
        else:
            refs = [self._ray_remote.remote(self._ray_context, gains, chunk) for chunk in self._chunks]
            parts = self._ray.get(refs)
        return [score for part in parts for score in part]

    def evaluate_many(self, gain_sets: Sequence[DriveGains]) -> list[list[PlantScore]]:
        return [self.evaluate(g) for g in gain_sets]

    def close(self, kill: bool = False) -> None:
        """kill: end the workers at once (an exception, a signal), not after their task."""
        if self._pool is not None:
            self._pool.kill() if kill else self._pool.close()
            self._pool = None
        if self._ray is not None:
            self._ray.shutdown()
            self._ray = None

    def __enter__(self) -> "Evaluator":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(kill=exc_type is not None)


def check_reachable(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Refuses, within timeout_s, a Ray address nothing answers on ("auto"
    is left to Ray: it reads the local head's address file)."""
    if address == "auto":
        return
    hostport = address.split("://", 1)[1] if "://" in address else address
    host, _, port_text = hostport.rpartition(":")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"--ray {address}: expected local, auto, HOST:PORT or ray://HOST:PORT") from None
    host = host.strip("[]") or "127.0.0.1"
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as error:
        raise RuntimeError(f"--ray {address}: no Ray cluster answers there within {timeout_s:g} s ({error}); "
                           "start one with `ray start --head` and pass the address it prints") from None


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


__all__ = ["CONNECT_TIMEOUT_S", "Evaluator", "check_reachable", "chunks", "default_workers"]
