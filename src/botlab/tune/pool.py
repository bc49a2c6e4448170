"""Where the evaluations run: serially, on a local process pool, or on Ray.

Every backend evaluates one gain set on the context's plants in contiguous chunks
and returns the scores in the plants' order; a plant's score depends only on its
spec and the gains, so a tune's result is the same whatever the backend and the
workers.  Local: a botlab.workerpool.WorkerPool (forkserver, else spawn), killed
and reaped at once on Ctrl-C or SIGTERM.  Ray: ``"local"`` starts one, an address
joins a cluster, probed first (``check_reachable``) so a wrong address fails
within CONNECT_TIMEOUT_S.  Workers: at most MAX_WORKERS and the plants, capped at
the usable cores by ``plan_workers``.  docs/tuning.md, "5. Determinism, workers, Ray"."""

from __future__ import annotations

import copyreg
import dataclasses
import math
import multiprocessing
import os
import socket
import sys
import time
from typing import Sequence

from botlab.core.drive import DriveGains, HeadingGains, LoopGains
from botlab.tune.objective import EvalContext, PlantScore, evaluate_indices
from botlab.workerpool import WorkerPool


# The gains' dataclasses are made from the C tables under their C names
# (DriveLoopGains, ...), which their module exports under others: pickle
# (the pool's, Ray's) finds them through these reducers instead.
def _rebuild_loop_gains(values: dict) -> LoopGains:
    return LoopGains(**values)


def _rebuild_heading_gains(values: dict) -> HeadingGains:
    return HeadingGains(**values)


# DriveGains' rows by name: the four loops and the heading hold
_GAIN_ROWS = {f.name: f.default_factory for f in dataclasses.fields(DriveGains)}


def _rebuild_drive_gains(loops: dict) -> DriveGains:
    return DriveGains(**{name: _GAIN_ROWS[name](**values) for name, values in loops.items()})


def _reduce_loop_gains(g: LoopGains):
    return _rebuild_loop_gains, (dataclasses.asdict(g),)


def _reduce_drive_gains(g: DriveGains):
    return _rebuild_drive_gains, ({f.name: dataclasses.asdict(getattr(g, f.name)) for f in dataclasses.fields(g)},)


def _reduce_heading_gains(g: HeadingGains):
    return _rebuild_heading_gains, (dataclasses.asdict(g),)


copyreg.pickle(LoopGains, _reduce_loop_gains)
copyreg.pickle(HeadingGains, _reduce_heading_gains)
copyreg.pickle(DriveGains, _reduce_drive_gains)

CONNECT_TIMEOUT_S = 3.0
CHUNKS_PER_WORKER = 2
#: Evaluator refuses more workers: a process each, far more than any
#: machine botlab runs on has cores (a cluster's tasks are chunks of plants).
MAX_WORKERS = 64
# The HTTP/2 client connection preface and an empty SETTINGS frame (RFC 9113,
# 3.4); a server's first frame is its SETTINGS: 9 bytes of frame header,
# type 0x4, stream 0.
HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
HTTP2_SETTINGS = 0x4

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
        if not (isinstance(workers, int) and 1 <= workers <= MAX_WORKERS):
            raise ValueError(f"workers must be a whole number in [1, {MAX_WORKERS}], got {workers!r}")
        self.context = context
        workers = min(workers, max(1, len(context.plants)))  # a worker's share is whole plants
        self.workers = workers
        self.calls = 0
        self._pool: WorkerPool | None = None
        self._ray = None
        if ray_address is not None:
            self.backend = "ray"
            self._start_ray(ray_address)
        elif workers == 1:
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
    deadline = time.monotonic() + timeout_s
    start_one = "start one with `ray start --head` and pass the address it prints"
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as connection:
            if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
                return  # the preface would have to go inside TLS
            connection.sendall(HTTP2_PREFACE)
            answer = _first_bytes(connection, 9, deadline)
    except OSError as error:
        raise RuntimeError(f"--ray {address}: no Ray cluster answers there within {timeout_s:g} s ({error}); "
                           f"{start_one}") from None
    if len(answer) == 9 and answer[3] == HTTP2_SETTINGS and answer[5:9] == bytes(4):
        return
    said = f"did not answer within {timeout_s:g} s" if not answer else f"answered {answer[:40]!r}"
    raise RuntimeError(f"--ray {address}: something listens there, but not Ray: it {said} to an HTTP/2 connection "
                       "preface, which Ray's GCS (gRPC) answers at once with its SETTINGS frame; give the address "
                       "`ray start --head` prints (the GCS port, 6379 by default)")


def _first_bytes(connection: socket.socket, n: int, deadline: float) -> bytes:
    """Up to n bytes from the connection, until it closes or the deadline passes."""
    answer = b""
    while len(answer) < n:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            break
        connection.settimeout(remaining)
        try:
            part = connection.recv(n - len(answer))
        except socket.timeout:
            break
        except OSError:  # reset by a server that does not like the preface
            break
        if not part:
            break
        answer += part
    return answer


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def plan_workers(requested: int, plants: int, ray_address: str | None = None) -> tuple[int, str | None]:
    """(workers to use, why fewer than requested or None): at most one per
    plant, and for a local pool or a local Ray at most this machine's cores."""
    cap, why = max(1, plants), f"the tune has {plants} plant{'s' if plants != 1 else ''}, a worker's share is whole plants"
    if ray_address in (None, "local"):
        cores = available_cores()
        if cores < cap:
            cap, why = cores, f"this machine has {cores} core{'s' if cores != 1 else ''} for botlab"
    return (requested, None) if requested <= cap else (cap, f"using {cap} ({why})")


def default_workers() -> int:
    return max(1, min(available_cores(), 8))


__all__ = ["CONNECT_TIMEOUT_S", "Evaluator", "MAX_WORKERS", "available_cores", "check_reachable", "chunks",
           "default_workers", "plan_workers"]
