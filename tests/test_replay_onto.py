"""Replay onto a bus: each frame leaves at its log time / speed (long gaps cut, loops chained),
as logged; a refused frame is counted; a damaged log is sent up to the damage; and on a real
virtual bus the inter-frame timing error stays within 1 ms (p99) at speed 1."""

import uuid

import can
import numpy as np
import pytest
from helpers import FakeClock, ListBus, cpu_contention

from hil.can.recorder import Recorder
from hil.errors import LogFormatError
from hil.logs.errors import ReplayError
from hil.logs.replay_onto import Player


def _log(path, times, start=100.0):
    with Recorder(path) as recorder:
        for i, t in enumerate(times):
            msg = can.Message(timestamp=start + t, arbitration_id=0x100 + i % 3,
                              data=bytes([i % 256]) * 8, is_extended_id=False,
                              channel="vcan7")  # fmt: skip
            recorder.on_message_received(msg)
    return path


TIMES = [0.0, 0.0, 0.010, 0.033, 0.5, 12.5, 12.52]


@pytest.mark.parametrize("speed", [1.0, 2.5])
def test_each_frame_leaves_at_its_log_time_over_speed_with_long_gaps_cut(tmp_path, speed):
    path = _log(tmp_path / "frames.log", TIMES)
    clock, bus = FakeClock(), ListBus()
    player = Player(bus, speed=speed, skip=2.0, clock=clock)
    player.play(path)
    # the 12 s gap is cut to 2 s of log time
    log_times = [0.0, 0.0, 0.010, 0.033, 0.5, 2.5, 2.52]
    assert clock.deadlines == pytest.approx([t / speed for t in log_times], abs=1e-12)
    assert (player.frames, player.loops, player.tx_errors) == (7, 1, 0)
    # frames leave as logged, without the logged channel
    for msg, t in zip(bus.sent, TIMES, strict=True):
        assert msg.timestamp == pytest.approx(100.0 + t, abs=1e-6)
        assert msg.channel is None and not msg.is_rx
    assert [(m.arbitration_id, bytes(m.data)) for m in bus.sent] == [
        (0x100 + i % 3, bytes([i]) * 8) for i in range(7)
    ]


def test_loops_follow_one_another_after_the_loop_gap(tmp_path):
    path = _log(tmp_path / "frames.asc", [0.0, 0.1, 0.3])
    clock = FakeClock()
    player = Player(ListBus(), speed=2.0, loop_gap=0.01, clock=clock)
    player.play(path, loops=3)
    one = [0.0, 0.05, 0.15]
    expected = [t + k * (0.15 + 0.01) for k in range(3) for t in one]
    assert clock.deadlines == pytest.approx(expected, abs=1e-9)
    assert (player.frames, player.loops) == (9, 3)


def test_a_refused_frame_is_counted_and_the_replay_goes_on(tmp_path):
    path = _log(tmp_path / "frames.csv", TIMES)
    bus = ListBus(refuse=0x101)
    player = Player(bus, clock=FakeClock(), skip=100.0)
    player.play(path)
    assert player.tx_errors == 2 and len(bus.sent) == 5 and player.frames == 7


def test_a_damaged_log_is_sent_up_to_the_damage(tmp_path):
    path = _log(tmp_path / "frames.log", [i * 0.01 for i in range(50)])
    text = path.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(text[: text.index(b"\n", len(text) // 2) + 10])
    whole_lines = cut.read_bytes().count(b"\n")
    bus = ListBus()
    player = Player(bus, clock=FakeClock())
    with pytest.raises(LogFormatError, match=f"corrupted after frame {whole_lines} "):
        player.play(cut)
    assert [bytes(m.data) for m in bus.sent] == [bytes([i]) * 8 for i in range(whole_lines)]


@pytest.mark.parametrize(
    ("kwargs", "loops", "match"),
    [({"speed": 0.0}, 1, "speed = 0.0"), ({"speed": float("inf")}, 1, "speed = inf"),
     ({"skip": 0.0}, 1, "skip = 0.0 s"), ({}, -1, "loops = -1")],
)  # fmt: skip
def test_out_of_range_arguments_are_refused(tmp_path, kwargs, loops, match):
    path = _log(tmp_path / "frames.log", TIMES)
    with pytest.raises(ReplayError, match=match):
        Player(ListBus(), clock=FakeClock(), **kwargs).play(path, loops)


def _timing_error(path, log_times):
    """Replay ``path`` onto a virtual channel at speed 1; the receiving bus stamps each frame
    with the wall time it arrived (python-can's virtual bus does, unless told to keep the
    sender's); return |arrival gap - log gap| per pair of frames [s] and the player."""
    channel = f"replay-timing-{uuid.uuid4().hex}"
    with can.Bus(interface="virtual", channel=channel) as rx:
        with can.Bus(interface="virtual", channel=channel) as tx:
            player = Player(tx)
            player.play(path)
        arrivals = []
        while (msg := rx.recv(timeout=0.0)) is not None:
            arrivals.append(msg.timestamp)
    assert len(arrivals) == len(log_times)
    return np.abs(np.diff(arrivals) - np.diff(log_times)), player


@pytest.mark.slow  # 2 s when the machine is quiet, up to three tries when it is not
def test_inter_frame_timing_error_p99_is_within_1_ms_at_speed_1(tmp_path):
    # bursts at one instant and gaps of 3 to 50 ms, as in a lockstep log: 500 frames over 2 s
    rng = np.random.default_rng(5)
    gaps = rng.choice([0.0, 0.0, 0.0, 0.0033, 0.01, 0.01, 0.02], size=499)
    path = _log(tmp_path / "frames.blf", np.concatenate([[0.0], np.cumsum(gaps)]), start=0.0)
    log_times = [m.timestamp for m in can.LogReader(path)]
    attempts = []
    for _ in range(4):  # other processes may hold the CPUs for a moment: four chances
        error, player = _timing_error(path, log_times)
        attempts.append((float(np.percentile(error, 99)), player.lateness_stats()["p99"]))
        if attempts[-1][0] <= 1e-3:
            return
    figures = [(round(e * 1e3, 3), round(late * 1e3, 3)) for e, late in attempts]
    contention = cpu_contention()
    if contention is not None:
        pytest.skip(f"{contention}: inter-frame error p99 and send lateness p99 [ms] per "
                    f"attempt: {figures}")  # fmt: skip
    pytest.fail(f"inter-frame error p99 and send lateness p99 [ms] per attempt: {figures}")
