"""
The node's prediction process (``node/prediction_process.py``), without ROS.

Against the node's in-thread route: the messages the child makes from a
:class:`PredictionRequest` are, byte for byte, those of
:meth:`VesselPipeline.prediction_job` (a snapshot of the predictor in the
same process), before and after the AR model is fitted and after a
parameter change passed on in order.  And the failures the node must
survive: a child that cannot build its pipeline, a child killed.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from floating_body_node.node.parameters import load_parameter_file
from floating_body_node.node.pipeline import PredictionRequest, VesselPipeline
from floating_body_node.node.prediction_process import PredictionProcess
from ros_processes import PARAMS


class Results:
    """What the child's reader thread hands over, and its failures."""

    def __init__(self) -> None:
        self.made: list[tuple] = []
        self.failures: list[str] = []
        self.event = threading.Event()

    def on_result(self, messages, now_ns, seconds, window) -> None:
        self.made.append((messages, now_ns, seconds, window))
        self.event.set()

    def on_failure(self, reason: str) -> None:
        self.failures.append(reason)
        self.event.set()

    def wait(self, count: int, timeout: float = 60.0) -> None:
        t_end = time.monotonic() + timeout
        while len(self.made) < count and not self.failures and time.monotonic() < t_end:
            self.event.wait(0.1)
            self.event.clear()


@pytest.fixture()
def params():
    return dict(load_parameter_file(PARAMS), ar_window=120.0, record=False)


def samples(n: int, dt_ns: int = 50_000_000):
    rng = np.random.default_rng(7)
    t = 1_000 * 10 ** 9 + dt_ns * np.arange(n)
    z = np.convolve(rng.normal(0.0, 1.0, n + 40), np.hanning(40) / 8.0, mode="valid")[:n]
    return t, z


def test_the_child_makes_the_in_thread_predictions_byte_for_byte(params, bundled_db, radiation):
    node_side = VesselPipeline(params, database=bundled_db, radiation=radiation)
    unchanged = VesselPipeline(params, database=bundled_db, radiation=radiation)
    results = Results()
    child = PredictionProcess(node_side, results.on_result, results.on_failure)
    # as in the node once it runs: BLAS in one thread, as in the child (the same arithmetic, the same bytes)
    blas = threadpool_limits(limits=1, user_api="blas")
    try:
        expected, without_change, sent = [], [], 0
        t, z = samples(2400)
        for i, (t_ns, z_m) in enumerate(zip(t, z)):
            if i == 1000:
                changes = {"wire_length": 31.0, "lift_min_duration": 3.0}
                node_side.set_parameters(changes)
                assert child.set_parameters(changes)
            node_side.on_sample(int(t_ns), float(z_m), "")
            unchanged.on_sample(int(t_ns), float(z_m), "")
            if node_side.prediction_due and i % 60 == 0:
                request = node_side.prediction_request()
                assert isinstance(request, PredictionRequest)
                node_side._prediction_due = request.t_ns            # the same one, the in-thread way
                expected.append(node_side.prediction_job()())
                without_change.append(unchanged.prediction_job()())
                assert child.submit(request, now_ns=int(t_ns) + 5)
                sent += 1
            for pipe in (node_side, unchanged):
                pipe.skip_prediction()
        results.wait(sent)
        assert not results.failures and child.running
        assert len(results.made) == sent > 30
        assert node_side.predictor.ready                            # AR fitted before the end
        for (messages, now_ns, seconds, window), want in zip(results.made, expected):
            assert [topic for topic, _ in messages] == [topic for topic, _ in want]
            assert [topic for (topic, a), (_, b) in zip(messages, want) if bytes(a) != bytes(b)] == []
            assert seconds > 0 and now_ns % 10 == 5 and window is not None
        # the change mattered: without it, the last prediction would differ
        assert dict(results.made[-1][0])["prediction"] != dict(without_change[-1])["prediction"]
        assert dict(results.made[0][0])["prediction"] == dict(without_change[0])["prediction"]
    finally:
        blas.restore_original_limits()
        child.close()
    assert child.state == "closed"


def test_a_child_that_cannot_start_says_why(params, bundled_db, radiation):
    node_side = VesselPipeline(params, database=bundled_db, radiation=radiation)
    node_side.params = dict(node_side.params, ar_window=1.0)     # the child's forecaster refuses it
    results = Results()
    child = PredictionProcess(node_side, results.on_result, results.on_failure)
    try:
        results.wait(1)
        assert len(results.failures) == 1 and "cannot build the pipeline" in results.failures[0]
        assert "window" in results.failures[0]
        assert not child.running and not child.submit(None, 0)
    finally:
        child.close()
    assert child.state.startswith("stopped")


def test_a_killed_child_is_noticed(params, bundled_db, radiation):
    node_side = VesselPipeline(params, database=bundled_db, radiation=radiation)
    results = Results()
    child = PredictionProcess(node_side, results.on_result, results.on_failure)
    try:
        t, z = samples(30)
        for t_ns, z_m in zip(t, z):
            node_side.on_sample(int(t_ns), float(z_m), "")
        node_side._prediction_due = int(t[-1])
        assert child.submit(node_side.prediction_request(), 0)
        results.wait(1)
        assert len(results.made) == 1 and not results.failures
        os.kill(child.pid, signal.SIGKILL)
        t_end = time.monotonic() + 10
        while not results.failures and time.monotonic() < t_end:
            time.sleep(0.05)
        assert len(results.failures) == 1 and "ended" in results.failures[0]
        assert not child.running
        node_side._prediction_due = int(t[-1])
        assert not child.submit(node_side.prediction_request(), 0)
    finally:
        child.close()
