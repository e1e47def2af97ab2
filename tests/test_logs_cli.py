"""Bad logs through the real CLI: decode, plot and replay output what the log held before the
damage, then one line on stderr naming the frame count reached, exit code 2, no traceback."""

import re
import subprocess
import sys

import can
import pytest

from hil.can.codec import Codec
from hil.can.recorder import Recorder

CODEC = Codec()


def _hil(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)  # fmt: skip


def _one_error_line(done):
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """The same 600 frames (feedback at 1 kHz plus one id not in the DBC) in .blf and .asc."""
    root = tmp_path_factory.mktemp("cli-logs")
    frames = []
    for k in range(600):
        signals = {"SpeedLeft": 0.002 * k, "SpeedRight": 1.0, "EncoderLeft": k, "EncoderRight": 0}
        frames.append(can.Message(timestamp=k / 1000, arbitration_id=0x110, is_extended_id=False,
                                  data=CODEC.encode("WheelFeedback", signals)))  # fmt: skip
        if k == 100:
            frames.append(can.Message(timestamp=k / 1000, arbitration_id=0x7F0, data=b"\x01",
                                      is_extended_id=False))  # fmt: skip
    paths = {}
    for suffix in (".blf", ".asc"):
        paths[suffix] = root / f"frames{suffix}"
        with Recorder(paths[suffix], codec=CODEC) as recorder:
            for msg in frames:
                recorder.on_message_received(msg)
    return paths


def _damaged(logs, tmp_path, suffix, how):
    data = logs[suffix].read_bytes()
    if how == "cut":
        data = data[: len(data) * 2 // 3]
    else:
        data = bytearray(data)
        data[len(data) // 2] = 0xFF if suffix == ".asc" else data[len(data) // 2] ^ 0x10
        data = bytes(data)
    bad = tmp_path / f"bad{suffix}"
    bad.write_bytes(data)
    return bad


@pytest.mark.parametrize(("suffix", "how"), [(".blf", "cut"), (".asc", "flip")])
def test_decode_prints_the_frames_before_the_damage_then_one_error_line(
    logs, tmp_path, suffix, how
):
    bad = _damaged(logs, tmp_path, suffix, how)
    done = _hil("decode", str(bad), "--signals", "WheelFeedback.EncoderLeft", cwd=tmp_path)
    error = _one_error_line(done)
    count = int(re.search(r"corrupted after frame (\d+) \(", error).group(1))
    assert count > 100
    # every frame read was printed (the frame not in the DBC is counted, not printed)
    printed = done.stdout.splitlines()
    assert len(printed) == count - 1
    assert [int(line.rsplit("=", 1)[1].split()[0]) for line in printed] == list(range(count - 1))
    assert error.endswith(f"; {count} frames, {count - 1} decoded, 1 not in the DBC (ids 0x7F0)")


def test_a_cut_asc_is_decoded_to_its_last_frame_with_one_warning(logs, tmp_path):
    bad = _damaged(logs, tmp_path, ".asc", "cut")
    done = _hil("decode", str(bad), "--signals", "WheelFeedback.EncoderLeft", cwd=tmp_path)
    assert done.returncode == 0 and "Traceback" not in done.stderr
    warning, summary = done.stderr.splitlines()
    count = int(re.search(r"the log may be cut short \((\d+) frames read\)$", warning).group(1))
    assert warning.startswith(f"hil decode: warning: {bad}: no 'End TriggerBlock' line")
    assert summary.startswith(f"{count} frames, ")
    assert len(done.stdout.splitlines()) == count - 1  # the frame not in the DBC is not selected


def test_a_damaged_blf_container_is_reported_with_nothing_before_it(logs, tmp_path):
    # this log is one BLF container: damage in it leaves no frame to decode, and says so
    bad = _damaged(logs, tmp_path, ".blf", "flip")
    error = _one_error_line(_hil("decode", str(bad), cwd=tmp_path))
    assert "corrupted after frame 0 (error: Error -3 while decompressing data" in error


def test_plot_draws_what_was_read_then_reports_the_damage(logs, tmp_path):
    bad = _damaged(logs, tmp_path, ".asc", "flip")
    out = tmp_path / "speed.png"
    done = _hil("plot", str(bad), "--signals", "*.SpeedLeft", "--out", str(out), cwd=tmp_path)
    error = _one_error_line(done)
    count = int(re.search(r"corrupted after frame (\d+) ", error).group(1))
    assert done.stdout.startswith(f"1 signals from {count - 1} frames plotted to {out}")
    assert out.stat().st_size > 0


def test_replay_onto_sends_what_was_read_then_reports_the_damage(logs, tmp_path):
    bad = _damaged(logs, tmp_path, ".asc", "flip")
    done = _hil("replay", str(bad), "--onto", "--interface", "virtual", "--channel", "cli",
                "--speed", "20", cwd=tmp_path)  # fmt: skip
    error = _one_error_line(done)
    count = int(re.search(r"corrupted after frame (\d+) ", error).group(1))
    assert done.stdout.startswith(f"replayed {count} frames (0 loops) onto virtual cli")


@pytest.mark.parametrize("command", [["decode"], ["plot", "--signals", "*"],
                                     ["replay", "--into", "tracker"]])  # fmt: skip
def test_an_unknown_format_is_one_line_naming_the_suffix(tmp_path, command):
    log = tmp_path / "frames.txt"
    log.write_text("not a log\n")
    name, *rest = command
    error = _one_error_line(_hil(name, str(log), *rest, cwd=tmp_path))
    assert "unknown log format '.txt', expected one of .asc, .blf" in error


@pytest.mark.parametrize("command", [["decode"], ["plot", "--signals", "*"],
                                     ["replay", "--into", "tracker"]])  # fmt: skip
def test_a_run_directory_for_a_log_is_one_line_naming_its_logs(tmp_path, command):
    (tmp_path / "frames.blf").write_bytes(b"")
    name, *rest = command
    error = _one_error_line(_hil(name, str(tmp_path), *rest, cwd=tmp_path))
    assert error.endswith(f"{tmp_path}: is a directory (it holds frames.blf), expected a frame "
                          "log file")  # fmt: skip
