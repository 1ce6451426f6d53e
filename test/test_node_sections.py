"""
The node's pipeline on the elastic barge (issue 6).

The node's pipeline on the elastic barge (issue 6): its database runs without code changes, and the
sectional loads are published now, confirmed and predicted like the others.
"""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.sectional_model import output_name
from floating_body_node.core.simulator import Simulator
from floating_body_node.node import conversions as cv
from floating_body_node.node.parameters import ParameterError, defaults
from floating_body_node.node.pipeline import OUTPUT_TOPICS, SECTIONAL_TOPICS, VesselPipeline
from pipeline_feed import feed

from conftest import ELASTIC_DB

NS = 1_000_000_000
TYPES = {**OUTPUT_TOPICS, **SECTIONAL_TOPICS}


def elastic_params(**overrides):
    return dict(defaults(), database=str(ELASTIC_DB), heading_deg=150.0, **overrides)


def as_message(topic, msg):
    from rclpy.serialization import deserialize_message

    from floating_body_node.bag.reader import message_class
    return deserialize_message(msg, message_class(TYPES[topic])) if isinstance(msg, bytes) else msg


def oblique_sea(n, rate_hz=10.0):
    t = (np.arange(n) * int(NS / rate_hz)).astype(np.int64)
    w = np.array([0.7, 0.95, 1.2, 1.4])
    a = np.array([0.6, 0.4, 0.2, 0.1])
    z = (a * np.cos(np.outer(t / NS, w) + np.array([0.0, 1.0, 2.5, 4.0]))).sum(axis=1)
    return t, z


@pytest.fixture(scope="module")
def pipe_and_output(elastic_db, elastic_radiation, midship_sections):
    # a 2-minute AR window, so that the bands are ready (after half a window) within the 3 minutes
    pipe = VesselPipeline(elastic_params(sections=[0.0], ar_window=120.0), database=elastic_db,
                          radiation=elastic_radiation)
    t, z = oblique_sea(1800)                                            # 3 min at 10 Hz
    out: dict[str, list] = {}
    for ti, zi in zip(t, z):
        for topic, msg in feed(pipe, cv.elevation_message(int(ti), float(zi))):
            out.setdefault(topic, []).append(as_message(topic, msg))
    return pipe, t, z, out


def test_the_elastic_database_publishes_the_sectional_topics(pipe_and_output, midship_sections):
    pipe, t, _, out = pipe_and_output
    assert set(SECTIONAL_TOPICS) <= set(pipe.output_topics)
    assert set(out) <= set(pipe.output_topics)
    names = [output_name(load, 0.0) for load in ("horizontal_shear", "vertical_shear", "torsional_moment",
                                                 "vertical_bending_moment", "horizontal_bending_moment")]
    now = out["sectional_loads"]
    assert len(now) == len(t) and list(now[0].name) == names
    assert [cv.from_time(m.header.stamp) for m in now] == t.tolist()
    assert all(np.all(np.isfinite(m.effort)) for m in now)
    assert "loads" not in out and "crane_tip_wrench" not in out          # no crane on this vessel
    pred, std = out["prediction/sectional_loads"], out["prediction/sectional_loads_std"]
    assert len(pred) == len(std) >= 2 * 170                              # 2 Hz over 3 minutes
    assert list(pred[-1].joint_names) == names
    late = np.array([p.positions for p in std[-1].points])
    assert np.all(late >= 0.0) and np.all(late[-1] > 0.0)                 # bands once the AR model is fitted


def test_the_confirmed_sectional_loads_equal_the_whole_record_run(pipe_and_output, elastic_db, elastic_radiation,
                                                                  midship_sections):
    pipe, t, z, out = pipe_and_output
    grid = t[0] + np.arange(2 * len(t) - 1) * (NS // 20)
    sim = Simulator(elastic_db, elastic_radiation, dt=0.05, heading_deg=150.0, sections=midship_sections)
    whole = sim.simulate_elevation(np.interp(grid, t, z))
    confirmed = out["sectional_loads/confirmed"]
    stamps = np.array([cv.from_time(m.header.stamp) for m in confirmed])
    k = (stamps - grid[0]) // (NS // 20)
    cols = [sim.output_names.index(n) for n in confirmed[0].name]
    ref = whole[k][:, cols]
    got = np.array([m.effort for m in confirmed])
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert np.max(np.abs(ref[:, 3])) > 1e6                                # a real moment [N m], not zeros


def test_the_hindcast_of_the_pipeline_carries_the_sections(pipe_and_output):
    pipe, t, z, _ = pipe_and_output
    grid = t[0] + np.arange(2 * len(t) - 1) * (NS // 20)
    rows = pipe.hindcast(grid, np.interp(grid, t, z))
    topics = [topic for topic, _ in pipe.now_messages(int(grid[-1]), rows[-1])]
    assert topics == list(pipe.now_topics) and "sectional_loads" in topics


def test_the_crane_barge_has_no_sectional_topics(bundled_db, radiation):
    from pathlib import Path

    from floating_body_node.node.parameters import load_parameter_file
    params = load_parameter_file(Path(__file__).resolve().parent.parent / "config" / "params.yaml")
    pipe = VesselPipeline(params, database=bundled_db, radiation=radiation)
    assert pipe.output_topics == OUTPUT_TOPICS and not pipe.has_sections
    with pytest.raises(ParameterError, match="parameter 'sections'.*sectional hydrodynamics"):
        VesselPipeline(dict(params, sections=[0.0]), database=bundled_db, radiation=radiation)


def test_a_section_the_database_lacks_is_a_parameter_error(elastic_db, elastic_radiation):
    with pytest.raises(ParameterError, match=r"parameter 'sections'.*x = 10 m.*-50, -25, 0, 25, 50"):
        VesselPipeline(elastic_params(sections=[10.0]), database=elastic_db, radiation=elastic_radiation)
