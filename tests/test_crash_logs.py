"""A log survives its writer being killed outright (``kill -9``): real-time recorders flush at
least every :data:`~hil.can.recorder.FLUSH_INTERVAL`, BLF containers and header included, so
every frame older than about a second reads back; lockstep logs are never flushed by time, so
their bytes stay reproducible."""

import re
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter

import can
import pytest
from helpers import wait_until

from hil.can.recorder import FLUSH_INTERVAL, FORMATS, Recorder
from hil.logs.errors import LogWarning
from hil.logs.reader import read_frames
from hil.scenario.loader import load_scenario
from hil.sim.run import run_lockstep

#: [s] frames older than this at the kill must be in the log (FLUSH_INTERVAL and some slack)
OLDER_THAN = 1.0

#: the formats a flush writes out (asammdf writes an .mf4 only when it closes: hil.can.mf4)
FLUSHED = tuple(suffix for suffix in FORMATS if suffix != ".mf4")


def _hil(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "hil", *args], text=True, **kwargs)


def _read_killed(path, suffix):
    """``read_frames`` of a log whose writer was killed: an .asc has no footer yet, and the
    reader says, naming the file, that it may be cut short."""
    if suffix != ".asc":
        return read_frames(path)
    with pytest.warns(LogWarning, match=rf"^{re.escape(str(path))}: no 'End TriggerBlock' line"):
        return read_frames(path)


def _message(k, t=None):
    data = k.to_bytes(4, "big") + bytes(4)
    return can.Message(timestamp=t or 0.0, arbitration_id=0x123, is_extended_id=False, data=data)


@pytest.mark.parametrize("suffix", FLUSHED)
def test_a_flushed_log_whose_writer_never_stopped_reads_back_whole(tmp_path, suffix):
    path = tmp_path / f"live{suffix}"
    start = 1_700_000_000.25  # Unix time: BLF's header must date it
    with Recorder(path, flush_interval=FLUSH_INTERVAL) as recorder:
        for k in range(300):
            recorder.on_message_received(_message(k, start + 0.01 * k))
        recorder.flush()
        # the file as a kill -9 would leave it now: the writer never stopped
        shutil.copy(path, tmp_path / f"killed{suffix}")
    frames, _ = _read_killed(tmp_path / f"killed{suffix}", suffix)
    assert [bytes(m.data) for m in frames] == [bytes(_message(k).data) for k in range(300)]
    # ASC reads back relative to its header's date; the others keep Unix time
    first = 0.0 if suffix == ".asc" else start
    assert frames[0].timestamp == pytest.approx(first, abs=1e-6)
    assert frames[-1].timestamp == pytest.approx(first + 2.99, abs=1e-6)
    if suffix == ".blf":  # python-can's own reader too: the header was written by the flush
        again = list(can.LogReader(tmp_path / f"killed{suffix}"))
        assert [m.timestamp for m in again] == [m.timestamp for m in frames]


def test_a_lockstep_log_is_never_flushed_by_the_wall_clock(tmp_path, monkeypatch):
    def refuse(self):
        raise AssertionError("a lockstep log was flushed by time")

    monkeypatch.setattr(Recorder, "flush", refuse)
    scenario = load_scenario("paper-fig4", ["run.duration=2"])
    run_lockstep(scenario, tmp_path, plots=False)  # with the wall clock, it would flush


def _kill(proc):
    killed_at = time.time()
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return killed_at


@pytest.mark.slow
@pytest.mark.parametrize("suffix", FLUSHED)
def test_hil_record_killed_keeps_every_frame_older_than_a_second(tmp_path, served_bus, suffix):
    url, procs = served_bus
    out = tmp_path / f"killed{suffix}"
    record = _hil("record", str(out), "--interface", "remote", "--channel", url,
                  stderr=subprocess.PIPE)  # fmt: skip
    procs.append(record)
    wait_until(out.exists, record, "recording")  # its bus is open before its file
    sent = []
    with can.Bus(interface="remote", channel=url) as bus:
        for k in range(120):  # 3 s at 40 frames/s: a few KiB, less than any writer's buffer
            bus.send(_message(k))
            sent.append((time.time(), bytes(_message(k).data)))
            time.sleep(0.025)
        killed_at = _kill(record)
    assert record.returncode == -signal.SIGKILL
    frames, _ = _read_killed(out, suffix)  # a text log may also end in a cut line
    old = [data for t, data in sent if t < killed_at - OLDER_THAN]
    assert len(old) > 60
    assert [bytes(m.data) for m in frames[: len(old)]] == old
    if suffix != ".asc":  # the server's Unix times, in BLF too, whose header dates them
        assert abs(frames[0].timestamp - sent[0][0]) < 0.5


@pytest.mark.slow
def test_hil_node_sim_killed_keeps_every_frame_older_than_a_second(tmp_path, served_bus):
    url, procs = served_bus
    log = tmp_path / "sim.blf"
    with can.Bus(interface="remote", channel=url) as bus:  # sees what the sim's recorder sees
        sim = _hil("node", "sim", "paper-fig4", "--interface", "remote", "--channel", url,
                   "--log", str(log), "--out", str(tmp_path / "sim"), "--wait", "0",
                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
        procs.append(sim)
        seen = []
        end = None
        while end is None or time.time() < end:
            msg = bus.recv(0.1)
            if msg is not None:
                seen.append((msg.timestamp, msg.arbitration_id, bytes(msg.data)))
                end = end or time.time() + 2.5  # the sim runs: 2.5 s more
            assert sim.poll() is None, sim.communicate()
        killed_at = _kill(sim)
    frames, damage = read_frames(log)
    assert damage is None, damage
    got = Counter((m.arbitration_id, bytes(m.data)) for m in frames)
    old = Counter((i, data) for t, i, data in seen if t < killed_at - OLDER_THAN)
    assert sum(old.values()) > 100
    assert not old - got, f"{sum((old - got).values())} frames older than {OLDER_THAN} s lost"
