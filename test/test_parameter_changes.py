"""Run-time parameter changes made in a worker thread and taken between samples (node/parameter_changes.py)."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from floating_body_node.node.parameter_changes import PendingChanges
from floating_body_node.node.parameters import ParameterError, load_parameter_file
from floating_body_node.node.pipeline import VesselPipeline

NS = 1_000_000_000
PARAMS = Path(__file__).resolve().parent.parent / "config" / "params.yaml"


@pytest.fixture(scope="module")
def params():
    # predictions every second: their bands and trajectories go through the rebuilt matrices too
    return dict(load_parameter_file(PARAMS), prediction_rate=1.0)


def wave(n, rate_hz=20.0, t0_s=100.0):
    t = (t0_s * NS + np.arange(n) * int(NS / rate_hz)).astype(np.int64)
    w, a, ph = np.array([0.55, 0.62, 0.8, 1.1]), np.array([0.5, 0.4, 0.3, 0.1]), np.array([0.3, 1.9, 4.0, 2.2])
    return t, (a * np.cos(np.outer(t / NS, w) + ph)).sum(axis=1)


def sample(pipe, t, z):
    out = [(topic, bytes(m)) for topic, m in pipe.on_sample(int(t), float(z))]
    return out + [(topic, bytes(m)) for topic, m in pipe.take_prediction()]


def test_a_change_made_in_the_worker_gives_the_outputs_of_one_made_at_that_sample(params, bundled_db, radiation):
    t, z = wave(4000)
    taken_at, outputs = {}, []
    with threadpool_limits(limits=1, user_api="blas"):      # as the node runs (one_blas_thread)
        live = VesselPipeline(params, database=bundled_db, radiation=radiation)
        pending = PendingChanges(live)
        for i in range(len(t)):
            if i == 1500:
                assert pending.accept({"heading_deg": 60.0})
                assert pending.accept({"wire_length": 30.0})      # checked and made on top of the first
                assert pending.pending == 2
            if i == 1600:
                pending.wait(timeout_s=60.0)            # (a fast machine may have made them already)
            for changes in pending.adopt_ready():
                taken_at[next(iter(changes))] = i
            outputs.append(sample(live, t[i], z[i]))
        assert pending.pending == 0 and set(taken_at) == {"heading_deg", "wire_length"}
        assert 1500 <= taken_at["heading_deg"] <= taken_at["wire_length"] <= 1600
        # the same samples with each change made at once at the sample it was taken at
        ref = VesselPipeline(params, database=bundled_db, radiation=radiation)
        for i in range(len(t)):
            for name, value in (("heading_deg", 60.0), ("wire_length", 30.0)):
                if taken_at[name] == i:
                    ref.set_parameters({name: value})
            assert sample(ref, t[i], z[i]) == outputs[i], i
    pending.close()
    assert live.sim.heading_deg == 60.0 and live.sim.crane.wire_length == 30.0
    assert live.params["heading_deg"] == 60.0 and live.params["wire_length"] == 30.0


def test_a_refused_change_leaves_nothing_pending(params, bundled_db, radiation):
    pipe = VesselPipeline(params, database=bundled_db, radiation=radiation)
    pending = PendingChanges(pipe)
    with pytest.raises(ParameterError, match="read-only"):
        pending.accept({"time_step": 0.1})
    assert pending.accept({"heading_deg": 80.0})
    # checked on top of the change pending; a crane that cannot be is refused, nothing added
    with pytest.raises(ParameterError, match="less than the vessel"):
        pending.accept({"payload_mass": 1.0e9})
    assert not pending.accept({})
    assert pending.pending == 1
    pending.wait(timeout_s=60.0)
    assert pending.adopt_ready() == [{"heading_deg": 80.0}] and pipe.params["heading_deg"] == 80.0
    pending.close()


def test_a_change_made_on_a_model_changed_since_is_made_again(params, bundled_db, radiation):
    with threadpool_limits(limits=1, user_api="blas"):
        pipe = VesselPipeline(params, database=bundled_db, radiation=radiation)
        change = pipe.check_parameters({"station_keeping_stiffness": [2.0e5, 2.0e5, 0, 0, 0, 1.0e8, 0, 0]})
        prepared = pipe.prepare_parameters(change)
        pipe.sim.set_corrections(0.9, 1.05)          # an estimate taken meanwhile
        assert not pipe.sim.is_current(prepared.sim)
        pipe.adopt_parameters(prepared)
        assert pipe.sim.roll_restoring_factor == 0.9            # kept: the change was made on the model as it is
        assert pipe.sim.station_keeping[0] == 2.0e5
        ref = VesselPipeline(params, database=bundled_db, radiation=radiation)
        ref.sim.set_corrections(0.9, 1.05)
        ref.set_parameters({"station_keeping_stiffness": [2.0e5, 2.0e5, 0, 0, 0, 1.0e8, 0, 0]})
        assert np.array_equal(pipe.sim.system.phi, ref.sim.system.phi)
        assert np.array_equal(pipe.predictor.ops.g_now_future, ref.predictor.ops.g_now_future)


def test_preparing_changes_nothing(params, bundled_db, radiation):
    pipe = VesselPipeline(params, database=bundled_db, radiation=radiation)
    phi, taps, ops = pipe.sim.system.phi, pipe.sim.excitation.taps, pipe.predictor.ops
    done = threading.Event()
    result = {}

    def make():
        result["prepared"] = pipe.prepare_parameters(pipe.check_parameters({"heading_deg": 45.0, "wire_length": 25.0}))
        done.set()

    threading.Thread(target=make).start()
    assert done.wait(60.0)
    assert pipe.sim.system.phi is phi and pipe.sim.excitation.taps is taps and pipe.predictor.ops is ops
    assert pipe.params["heading_deg"] == params["heading_deg"]
    prepared = result["prepared"]
    assert prepared.sim.heading_deg == 45.0 and prepared.sim.crane.wire_length == 25.0
    assert prepared.matrices.ops.m_total == prepared.sim.excitation.n_lead + pipe.predictor.horizon_steps + 1


def test_the_prediction_process_takes_the_change_the_node_took(params, bundled_db, radiation):
    # its pipeline makes a change when the node accepts it and takes it where the node did
    child = VesselPipeline(params, database=bundled_db, radiation=radiation)
    pending = PendingChanges(child)
    assert pending.accept({"heading_deg": 70.0}) and pending.accept({"wire_length": 28.0})
    assert not pending.adopt_next({"wire_length": 28.0})           # not the oldest: nothing taken
    assert child.params["heading_deg"] == params["heading_deg"]
    assert pending.adopt_next({"heading_deg": 70.0}) and child.sim.heading_deg == 70.0
    assert pending.adopt_next({"wire_length": 28.0}) and child.sim.crane.wire_length == 28.0
    assert pending.pending == 0 and not pending.adopt_next({"heading_deg": 70.0})
    pending.close()
