"""The evaluation backends (botlab.tune.pool) give the same scores in the
same order: serial, a process pool of 1 or 2 workers, and Ray; so a tune
is the same for a seed whatever the worker count."""

from __future__ import annotations

import dataclasses
import importlib.util
import pickle
import time

import pytest

from botlab.core.drive import preset_gains
from botlab.tune import EvalContext, Evaluator, monte_carlo_plants, profile_ref, tune
from botlab.tune.objective import WHEEL_STEPS
from botlab.tune.pool import check_reachable, chunks

GAINS = preset_gains("frame-advanced")


def _context(n: int = 6) -> EvalContext:
    plants = tuple(monte_carlo_plants([profile_ref("mbot-105"), profile_ref("mbot-26")], n, seed=3))
    return EvalContext("wheel", plants, GAINS, {}, WHEEL_STEPS)


def test_chunks_cover_the_plants_in_order():
    for n in (0, 1, 5, 6, 7, 200):
        for parts in (1, 2, 3, 4, 16):
            pieces = chunks(n, parts)
            assert [i for piece in pieces for i in piece] == list(range(n))
            assert len(pieces) <= max(1, parts)
            if pieces:
                assert max(map(len, pieces)) - min(map(len, pieces)) <= max(1, -(-n // parts))


def test_gains_survive_pickling():
    """The gains' dataclasses are exported under other names than their
    classes': the pool registers reducers so they cross processes."""
    again = pickle.loads(pickle.dumps(GAINS))
    assert again == GAINS and type(again) is type(GAINS)


def test_serial_and_a_process_pool_of_two_agree_exactly():
    context = _context()
    tweaked = dataclasses.replace(GAINS, left_wheel=dataclasses.replace(GAINS.left_wheel, kp=2.0))
    with Evaluator(context, workers=1) as serial, Evaluator(context, workers=2) as pool:
        assert serial.backend == "serial" and pool.backend == "process-pool"
        for gains in (GAINS, tweaked):
            a, b = serial.evaluate(gains), pool.evaluate(gains)
            assert [s.as_dict() for s in a] == [s.as_dict() for s in b]
            assert len({s.cost for s in a}) > 1  # six different plants, not one score repeated


def test_each_plant_scores_the_same_alone_and_in_a_set():
    context = _context()
    with Evaluator(context, workers=1) as serial:
        together = serial.evaluate(GAINS)
    for k in (0, 4):
        alone = Evaluator(dataclasses.replace(context, plants=context.plants[k:k + 1]), workers=1).evaluate(GAINS)
        assert alone[0].as_dict() == together[k].as_dict()


def test_a_robust_tune_is_the_same_with_one_and_two_workers():
    kwargs = dict(robust=["mbot-105", "mbot-26"], mc_size=6, max_evaluations=14, seed=5)
    one = tune("mbot-105", "wheel", workers=1, **kwargs)
    two = tune("mbot-105", "wheel", workers=2, **kwargs)
    assert (one.backend, two.backend) == ("serial", "process-pool")
    assert one.gains == two.gains
    assert (one.itae_after, one.cost_after, one.evaluations) == (two.itae_after, two.cost_after, two.evaluations)


def test_workers_must_be_a_positive_whole_number():
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="workers"):
            Evaluator(_context(2), workers=bad)


def test_an_unreachable_ray_address_fails_within_seconds():
    started = time.perf_counter()
    with pytest.raises(RuntimeError, match="no Ray cluster answers"):
        check_reachable("127.0.0.1:9")  # discard: nothing listens
    with pytest.raises(ValueError, match="HOST:PORT"):
        check_reachable("no-port-here")
    assert time.perf_counter() - started < 5.0


@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="Ray is an optional extra (pip install 'botlab[ray]'); not installed")
def test_ray_local_gives_the_process_pools_scores():
    # ray is imported by the Evaluator, which first puts a local instance on the loopback alone
    context = _context()
    with Evaluator(context, workers=2) as pool:
        expected = [s.as_dict() for s in pool.evaluate(GAINS)]
    with Evaluator(context, workers=2, ray_address="local") as on_ray:
        assert on_ray.backend == "ray"
        assert [s.as_dict() for s in on_ray.evaluate(GAINS)] == expected
        import ray

        # the local instance on the loopback: no test talks to another address
        assert {node["NodeManagerAddress"] for node in ray.nodes()} == {"127.0.0.1"}
    assert not ray.is_initialized()
