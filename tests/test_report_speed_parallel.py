"""The page's figures drawn by a pool of workers: the same bytes as drawn one by
one, in the same order, with the same errors (botlab.report.parallel)."""

import dataclasses
import threading
from concurrent.futures.process import _RemoteTraceback

import pytest

from botlab.report import Figure, RunData, Section, render_html
from botlab.report import parallel
from botlab.report.parallel import MIN_FIGURES_PER_WORKER, default_workers, render_pngs
from botlab.report.sample import sample_run


@pytest.fixture
def forks():
    # checked when the test runs: an earlier test may have left a thread behind
    if not parallel._can_fork():
        pytest.skip("no safe fork here (the platform, or another thread runs)")


def many_sections(copies=3):
    """The sample run's sections (every figure kind) `copies` times: 15 figures."""
    run = sample_run()
    sections = [dataclasses.replace(s, key=f"{s.key}-{k}") for k in range(copies) for s in run.sections]
    return RunData(run.meta, sections)


def figures_of(run):
    return [f for s in run.sections for f in s.figures]


def bad(name):
    return Figure(name, "c", "timeseries", {"t": [0.0, 1.0], "ylabels": ["y (m)"], "series": [{"y": [1.0]}]})


@pytest.mark.usefixtures("forks")
@pytest.mark.parametrize("workers", [2, 3])
def test_a_pool_draws_the_same_page_as_one_process(workers):
    run = many_sections()
    assert len(figures_of(run)) >= workers * MIN_FIGURES_PER_WORKER
    assert render_html(run, workers=workers) == render_html(run, workers=1)


@pytest.mark.usefixtures("forks")
def test_the_pngs_come_back_in_the_figures_order():
    figures = figures_of(many_sections(2))
    one_by_one = render_pngs(figures, workers=1)
    assert render_pngs(figures, workers=2) == one_by_one
    assert render_pngs(figures[::-1], workers=2) == one_by_one[::-1]
    assert len(set(one_by_one)) == len(figures) // 2  # each figure twice: the order is what is checked


@pytest.mark.usefixtures("forks")
def test_the_first_bad_figure_raises_from_a_worker_as_it_would_here():
    figures = figures_of(many_sections(2))
    figures[3:3] = [bad("first")]
    figures[8:8] = [bad("second")]
    with pytest.raises(ValueError) as here:
        render_pngs(figures, workers=1)
    with pytest.raises(ValueError) as pooled:
        render_pngs(figures, workers=2)
    assert str(pooled.value) == str(here.value) and "figure 'first'" in str(here.value)
    assert isinstance(pooled.value.__cause__, _RemoteTraceback)  # it really was drawn by a worker


@pytest.mark.usefixtures("forks")
def test_a_figure_that_does_not_pickle_is_drawn_here_with_the_same_error():
    figures = figures_of(many_sections(2))
    # a lock pickles nowhere; as plot data it is a bad y
    figures.insert(2, Figure("lock", "c", "timeseries", {"t": [0.0, 1.0], "ylabels": ["y (m)"],
                                                         "series": [{"y": threading.Lock()}]}))
    with pytest.raises(ValueError) as here:
        render_pngs(figures, workers=1)
    with pytest.raises(ValueError) as pooled:
        render_pngs(figures, workers=2)
    assert str(pooled.value) == str(here.value) and "figure 'lock'" in str(here.value)
    assert not isinstance(pooled.value.__cause__, _RemoteTraceback)


@pytest.mark.usefixtures("forks")
def test_few_figures_are_drawn_here_and_a_pool_never_exceeds_the_cores():
    cores = parallel._cpus()
    assert default_workers(0) == default_workers(1) == default_workers(MIN_FIGURES_PER_WORKER * 2 - 1) == 1
    assert default_workers(MIN_FIGURES_PER_WORKER * 2) == min(2, cores)
    assert default_workers(10_000) == cores


def test_with_another_thread_running_nothing_forks():
    # a lock held by another thread at the fork would stay held in the worker
    release = threading.Event()
    thread = threading.Thread(target=release.wait)
    thread.start()
    try:
        assert default_workers(10_000) == 1
        figures = figures_of(many_sections(2))
        assert render_pngs(figures, workers=2) == render_pngs(figures, workers=1)
    finally:
        release.set()
        thread.join()


def test_no_figures_and_one_figure():
    assert render_pngs([], workers=2) == []
    figure = figures_of(sample_run())[0]
    (png,) = render_pngs([figure], workers=2)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_page_without_figures_renders():
    page = render_html(RunData({}, [Section("s", "S", paragraphs=["text"])]), workers=2)
    assert "<img" not in page and "<p>text</p>" in page
