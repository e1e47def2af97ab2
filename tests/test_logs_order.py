"""Time going backwards in a log: the reader warns once, at the first step back, naming the frame
and both times, and keeps the file's order; decode and plot say it on one line; the player
treats a step back as a gap of 0, so the frames after it keep their timing."""

import subprocess
import sys

import can
import numpy as np
import pytest
from helpers import FakeClock, ListBus
from hypothesis import given, settings
from hypothesis import strategies as st

from hil.can.codec import Codec
from hil.logs.lateness import Lateness
from hil.logs.reader import read_frames
from hil.logs.replay_onto import Player

CODEC = Codec()
T0 = 1_700_000_000.0
STEPS = [0.0, 0.1, 0.2, 0.15, 0.3, -0.05, 0.4]  # back at frame 3, and below the first at 5


def _heartbeats(times):
    return [can.Message(timestamp=t, arbitration_id=0x701, is_extended_id=False,
                        data=CODEC.encode("HeartbeatTracker", {"State": 1, "Counter": i}))
            for i, t in enumerate(times)]  # fmt: skip


def _write(path, frames):
    """``frames`` as python-can writes them (``.csv`` and ``.trc`` keep every timestamp)."""
    with can.Logger(path) as writer:
        for msg in frames:
            writer.on_message_received(msg)
    return path


@pytest.mark.parametrize("suffix", [".csv", ".trc"])
def test_the_first_step_back_is_one_warning_naming_the_frame_and_both_times(tmp_path, suffix):
    path = _write(tmp_path / f"backwards{suffix}", _heartbeats([T0 + s for s in STEPS]))
    warned = []
    frames, damage = read_frames(path, warned.append)
    assert damage is None
    assert [m.data[1] for m in frames] == list(range(len(STEPS)))  # file order, none dropped
    assert warned == [f"{path}: timestamps go backwards at frame 3 (1700000000.200000 s, then "
                      "1700000000.150000 s); frames are kept in file order"]  # fmt: skip


def test_exactly_one_warning_iff_time_ever_steps_back_at_the_first_such_frame(tmp_path):
    @settings(max_examples=40, deadline=None)
    @given(st.lists(st.integers(0, 50), min_size=1, max_size=30))
    def check(ms):
        times = [T0 + m / 1000 for m in ms]
        path = _write(tmp_path / "order.csv", _heartbeats(times))
        warned = []
        frames, _ = read_frames(path, warned.append)
        assert [m.timestamp for m in frames] == times
        back = [i for i in range(1, len(times)) if times[i] < times[i - 1]]
        assert len(warned) == (1 if back else 0)
        if back:
            assert f"backwards at frame {back[0]} (" in warned[0]

    check()


def _hil(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)  # fmt: skip


@pytest.mark.parametrize("command", ["decode", "plot"])
def test_decode_and_plot_say_it_once_and_keep_the_order(tmp_path, command):
    path = _write(tmp_path / "backwards.csv", _heartbeats([T0 + s for s in STEPS]))
    args = ["--signals", "*.Counter"] + (["--out", str(tmp_path / "p.png")] if command == "plot"
                                         else [])  # fmt: skip
    done = _hil(command, str(path), *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if "warning" in line]
    assert warnings == [f"hil {command}: warning: {path}: timestamps go backwards at frame 3 "
                        "(1700000000.200000 s, then 1700000000.150000 s); frames are kept in "
                        "file order"]  # fmt: skip
    if command == "decode":
        counters = [int(line.rsplit("=", 1)[1]) for line in done.stdout.splitlines()]
        assert counters == list(range(len(STEPS)))


def test_the_player_takes_a_step_back_as_a_gap_of_zero(tmp_path):
    # 50 frames 10 ms apart, then the clock stepped back about 32 days, then 50 more
    late = [T0 + 2_779_690.010 + k / 100 for k in range(50)]
    path = _write(tmp_path / "jump.csv", _heartbeats(late + [T0 + k / 100 for k in range(50)]))
    clock, bus = FakeClock(), ListBus()
    warned = []
    player = Player(bus, clock=clock, warn=warned.append)
    player.play(path)
    expected = [k / 100 for k in range(50)] + [0.49 + k / 100 for k in range(50)]
    assert clock.deadlines == pytest.approx(expected, abs=1e-6)
    assert np.all(np.diff(clock.deadlines) >= 0.0)
    assert len(bus.sent) == 100 and len(warned) == 1


def test_a_looped_replay_warns_in_its_first_loop_only(tmp_path):
    path = _write(tmp_path / "backwards.csv", _heartbeats([T0 + s for s in STEPS]))
    warned = []
    player = Player(ListBus(), clock=FakeClock(), warn=warned.append)
    player.play(path, loops=3)
    assert player.frames == 3 * len(STEPS) and len(warned) == 1
    assert player.lateness.count == 3 * len(STEPS)


@settings(max_examples=30)
@given(st.lists(st.floats(0.0, 10.0), min_size=1, max_size=200))
def test_lateness_below_its_capacity_is_exact(values):
    late = Lateness(capacity=200)
    for v in values:
        late.add(v)
    p50, p99 = np.percentile(values, [50, 99])
    assert late.stats() == {"p50": float(p50), "p99": float(p99), "max": max(values)}


def test_lateness_stays_bounded_and_close_for_ever_more_frames():
    rng = np.random.default_rng(3)
    values = rng.exponential(1e-4, size=200_000)
    values[123_456] = 5.0  # one frame very late: the maximum is exact
    late = Lateness(capacity=5000)
    for v in values:
        late.add(float(v))
    assert len(late) == 5000 and late.count == 200_000
    stats = late.stats()
    assert stats["max"] == 5.0
    true_p50, true_p99 = np.percentile(values, [50, 99])
    assert stats["p50"] == pytest.approx(true_p50, rel=0.05)
    assert stats["p99"] == pytest.approx(true_p99, rel=0.1)
