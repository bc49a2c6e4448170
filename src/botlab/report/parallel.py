"""Rendering a page's figures on every core: the PNGs, in order, the same bytes.

``render_pngs(figures)`` draws each ``Figure`` with ``plots.render_png``, on a
forked pool of worker processes when there are enough figures and forking is safe
(this process runs one thread), else here one after the other; a figure's bytes
depend on its data only, so the page is the same whatever the workers.  The pool
is botlab.workerpool's: on Ctrl-C or SIGTERM its workers are killed and reaped
within its TEARDOWN_S.  docs/report.md, "Speed"; docs/reliability.md."""

from __future__ import annotations

import gc
import multiprocessing
import os
import pickle
import sys
import threading
from typing import Sequence

from botlab.report.model import Figure
from botlab.report.plots import render_png
from botlab.workerpool import WorkerLost, WorkerPool

__all__ = ["MIN_FIGURES_PER_WORKER", "default_workers", "render_pngs"]

# Starting and stopping a pool of two forked workers costs about 10 ms, a
# figure 60 ms to draw; a worker is worth it from a few figures on, and 3 each
# keeps the last figure's wait (the workers' imbalance) small beside the rest.
MIN_FIGURES_PER_WORKER = 3


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))  # the cores this process may run on
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _can_fork() -> bool:
    # macOS's system libraries are not fork-safe; Windows has no fork
    return (sys.platform != "darwin" and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1)


def default_workers(n_figures: int) -> int:
    """How many processes draw `n_figures`: one per core, each with at least
    MIN_FIGURES_PER_WORKER figures; 1 (this process) when forking is unsafe."""
    if not _can_fork():
        return 1
    return max(1, min(_cpus(), n_figures // MIN_FIGURES_PER_WORKER))


def render_pngs(figures: Sequence[Figure], workers: int | None = None) -> list[bytes]:
    """The PNG of each figure, in order; `workers` None picks ``default_workers``.

    The first bad figure (in order) raises its ``render_png`` ValueError, as
    when drawn one by one.  On Ctrl-C or SIGTERM the workers are killed and
    reaped at once (botlab.workerpool: no signal can hang the pool)."""
    figures = list(figures)
    count = default_workers(len(figures)) if workers is None else max(1, min(int(workers), len(figures)))
    if count <= 1 or not _can_fork():
        return _render_here(figures)
    blobs = _pickled(figures)
    if blobs is None:  # a figure does not pickle: drawn here, with its error
        return _render_here(figures)
    # The heaviest first (a stable sort: ties keep the page's order), so that
    # the last figures to finish are short ones and the workers end together.
    order = sorted(range(len(figures)), key=lambda i: -_weight(figures[i]))
    # The workers fork now.  Frozen, this process's objects are left alone by
    # the workers' garbage collector, which would otherwise write to (and so
    # copy) many of the pages that hold them: a tenth of their time.
    gc.freeze()
    try:
        pool = WorkerPool(count, multiprocessing.get_context("fork"))
    except OSError:  # no processes to be had (a sandbox, a process limit)
        return _render_here(figures)
    finally:
        gc.unfreeze()
    with pool:
        try:
            outcomes = pool.map_outcomes(_render_pickled, [(blobs[i],) for i in order])
        except WorkerLost as lost:  # a worker died (killed, out of memory): the rest are drawn here
            outcomes = lost.results
    by_figure: list[tuple[bool, object] | None] = [None] * len(figures)
    for position, i in enumerate(order):
        by_figure[i] = outcomes[position]
    pngs = []
    for i, outcome in enumerate(by_figure):
        if outcome is None:
            outcome = (True, render_png(figures[i]))
        ok, value = outcome
        if not ok:
            raise value
        pngs.append(value)
    return pngs


def _render_here(figures: list[Figure]) -> list[bytes]:
    # The objects that exist already are frozen while the figures are drawn:
    # the garbage collector then visits only the figures' own, which saves a
    # twentieth of the time in a process holding a whole run (the workers
    # inherit the freeze made before they fork, see render_pngs).
    gc.freeze()
    try:
        return [render_png(f) for f in figures]
    finally:
        gc.unfreeze()


def _render_pickled(figure: bytes) -> bytes:
    return render_png(pickle.loads(figure))


def _weight(figure: Figure) -> int:
    """A figure's drawing time, roughly: its axes (stacked timeseries have several)."""
    if figure.kind == "timeseries" and isinstance(figure.data, dict):
        return max(1, len(figure.data.get("ylabels") or ()))
    return 1


def _pickled(figures: list[Figure]) -> list[bytes] | None:
    """Each figure pickled here, or None if one does not pickle (it is drawn
    here then, and raises its own error)."""
    try:
        return [pickle.dumps(f, pickle.HIGHEST_PROTOCOL) for f in figures]
    except (pickle.PicklingError, TypeError, AttributeError):
        return None
