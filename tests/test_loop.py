"""The lockstep loop end to end: determinism, the frame log against the DBC, the paper's case."""

import math

import can
import numpy as np
import pytest

from hil.can.codec import Codec
from hil.report.trace import TRACE_COLUMNS, read_trace
from hil.scenario.loader import load_scenario
from hil.sim.run import run_lockstep
from hil.world import world_pool

NOISE_FREE = ["plant.sigma_wheel=0", "sensor.sigma_xy=0", "sensor.sigma_theta=0"]


def _run(tmp_path, name, overrides, spec="paper-fig4"):
    out = tmp_path / name
    summary = run_lockstep(load_scenario(spec, overrides), out, plots=False).to_dict()
    return out, summary


@pytest.mark.parametrize("plant", ["ideal", "pybullet"])
def test_same_seed_gives_byte_identical_log_and_trace(tmp_path, plant, monkeypatch):
    overrides = [f"plant.type={plant}", "run.duration=2.0", "run.seed=7"]
    built = []
    create = world_pool.create_world
    monkeypatch.setattr(
        world_pool, "create_world", lambda *args: built.append(args) or create(*args)
    )
    world_pool.clear()
    a, _ = _run(tmp_path, "a", overrides)  # on a PyBullet world built anew
    b, _ = _run(tmp_path, "b", overrides)  # on a's world, reused
    assert len(built) == (plant == "pybullet")
    for name in ("frames.blf", "trace.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    c, _ = _run(tmp_path, "c", [f"plant.type={plant}", "run.duration=2.0", "run.seed=8"])
    assert (a / "trace.csv").read_bytes() != (c / "trace.csv").read_bytes()


@pytest.mark.parametrize("fmt", ["blf", "asc", "log", "csv"])
def test_every_logged_frame_reads_back_and_decodes(tmp_path, fmt):
    out, summary = _run(tmp_path, fmt, [f"log.format={fmt}", "run.duration=1.0"])
    codec = Codec()
    names = []
    for msg in can.LogReader(out / f"frames.{fmt}"):
        name, signals = codec.decode(msg.arbitration_id, msg.data)
        assert all(math.isfinite(v) for v in signals.values())
        names.append(name)
    counts = {n: names.count(n) for n in set(names)}
    assert counts == summary["bus"]["frames"]
    # one second at the DBC cycle times: 100 Hz feedback, 50 Hz commands, 30 Hz poses
    assert counts["WheelFeedback"] == 100
    assert counts["WheelSpeedCmd"] == 50
    assert counts["PoseMeasurement"] == 30


def test_trace_has_the_documented_columns(tmp_path):
    out, _ = _run(tmp_path, "t", ["run.duration=1.0"])
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == TRACE_COLUMNS
    trace = read_trace(out / "trace.csv")
    assert np.allclose(np.diff(trace["t"]), 0.02)


def test_paper_case_without_noise_tracks_within_a_millimetre(tmp_path):
    out, summary = _run(tmp_path, "clean", NOISE_FREE)
    trace = read_trace(out / "trace.csv")
    error = np.hypot(trace["x"] - trace["ref_x"], trace["y"] - trace["ref_y"])
    assert error[trace["t"] >= 10.0].max() < 1e-3
    assert summary["firmware"]["watchdog_trips"] == 0
    assert summary["bus"]["rejected"] == {}


def test_paper_case_with_noise_converges_and_stays_bounded(tmp_path):
    _, summary = _run(tmp_path, "noisy", [])
    tracking = summary["tracking"]
    assert tracking["settle_time"] is not None and tracking["settle_time"] < 5.0
    assert tracking["rms_position_error_after_settle"] < 0.01
    assert summary["estimator"]["rms_error"] < 0.005


def test_reverse_reference_converges(tmp_path):
    # drive the figure eight backwards, starting near its start with the heading flipped
    overrides = [*NOISE_FREE, "reference.reverse=true", "robot.initial_pose=[1.1, 0.85, 4.2]"]
    out, _ = _run(tmp_path, "reverse", overrides)
    trace = read_trace(out / "trace.csv")
    error = np.hypot(trace["x"] - trace["ref_x"], trace["y"] - trace["ref_y"])
    assert error[trace["t"] >= 10.0].max() < 2e-3
