"""``hil run`` and ``hil scenario`` through the real CLI."""

import json
import os
import signal
import subprocess
import sys
import time

import can
import pytest

OUTPUTS = ("frames.blf", "trace.csv", "summary.json", "path.png", "errors.png", "inputs.png",
           "wheels.png")  # fmt: skip
SUMMARY_KEYS = {
    "tracking": {"rms_position_error", "max_position_error", "final_position_error",
                 "settle_time", "rms_position_error_after_settle", "rms_e1", "rms_e2", "rms_e3"},
    "estimator": {"rms_error"},
    "bus": {"frames", "load", "rejected"},
    "firmware": {"watchdog_trips", "saturation_fraction", "state"},
}  # fmt: skip


def hil(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          cwd=cwd)  # fmt: skip


@pytest.mark.slow
def test_default_run_writes_every_output_and_beats_pure_pursuit(tmp_path):
    result = hil("run", "--quiet", "--out", str(tmp_path / "klancar"))
    assert result.returncode == 0, result.stderr
    for name in OUTPUTS:
        assert (tmp_path / "klancar" / name).stat().st_size > 0, name
    summary = json.loads((tmp_path / "klancar" / "summary.json").read_text())
    assert summary["scenario"] == "default" and summary["seed"] == 0
    for block, keys in SUMMARY_KEYS.items():
        assert keys <= set(summary[block]), block
    assert summary["firmware"]["watchdog_trips"] == 0
    assert 0.0 < summary["bus"]["load"] < 0.5
    pursuit = hil("run", "--quiet", "--set", "controller.kind=pure_pursuit",
                  "--out", str(tmp_path / "pursuit"))  # fmt: skip
    assert pursuit.returncode == 0, pursuit.stderr
    other = json.loads((tmp_path / "pursuit" / "summary.json").read_text())
    ours = summary["tracking"]["rms_position_error_after_settle"]
    theirs = other["tracking"]["rms_position_error_after_settle"]
    print(f"default, RMS after settling: klancar {ours * 1e3:.1f} mm, "
          f"pure pursuit {theirs * 1e3:.1f} mm")  # fmt: skip
    assert ours < theirs


def test_run_prints_one_summary_line(tmp_path):
    result = hil("run", "paper-fig4", "--duration", "2", "--seed", "3", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("paper-fig4: 2 s in ")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["seed"] == 3 and summary["duration"] == 2.0
    # the real-time factor is the loop's: the setup (planning, plant, ECUs) is paid once
    loop = summary["wall_time"] - summary["setup_time"]
    assert 0.0 < summary["setup_time"] < summary["wall_time"]
    assert summary["realtime_factor"] == pytest.approx(2.0 / loop)


def test_a_run_that_never_sees_a_pose_warns_and_writes_no_plots(tmp_path):
    # every frame dropped: the tracker never starts, so there is nothing to track or plot
    result = hil("run", "paper-fig4", "--duration", "1", "--set", "faults.drop=1.0",
                 "--out", str(tmp_path))  # fmt: skip
    assert result.returncode == 0, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "never received a pose measurement" in lines[0]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["tracking"] == {} and summary["estimator"] == {}
    assert (tmp_path / "frames.blf").stat().st_size > 0
    assert not list(tmp_path.glob("*.png"))


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_exit_130_with_the_log_closed_and_the_summary_written(tmp_path, stop):
    argv = [sys.executable, "-m", "hil", "run", "paper-fig4", "--duration", "600", "--quiet",
            "--set", "log.format=asc", "--out", str(tmp_path)]  # fmt: skip
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        log = tmp_path / "frames.asc"
        deadline = time.monotonic() + 60.0
        while not (log.is_file() and log.stat().st_size > 100_000):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        os.killpg(proc.pid, stop)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and 0.0 < summary["duration"] < 600.0
    assert proc.returncode == 130 and err == (
        f"hil run: interrupted at t = {summary['duration']:.2f} s of 600 s; what ran is in "
        f"{tmp_path}\n"
    )
    # the log ends with its footer and every frame reads back, up to the time reached
    assert log.read_text().rstrip().endswith("End TriggerBlock")
    frames = list(can.LogReader(str(log)))
    assert sum(summary["bus"]["frames"].values()) == len(frames)
    assert frames[-1].timestamp - frames[0].timestamp <= summary["duration"] + 1e-6  # ASC: 1 us


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "nosuch"], "unknown scenario 'nosuch'"),
        (["run", "--set", "controler.kind=x"], "unknown key 'controler'"),
        (["run", "--set", "run.duration=soon"], "run.duration must be a number"),
        (["run", "--set", "plant.type=mujoco"], "plant.type must be one of"),
        (["run", "--set", "reference.plan.start_speed=9"], "start speed"),
        (["run", "--bogus"], "unrecognized arguments: --bogus"),
        (["run", "--out", ""], "argument --out: expected a path, got an empty string"),
    ],
)
def test_user_mistakes_are_one_line_errors_with_exit_code_2(tmp_path, args, message):
    result = hil(*args, "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_bad_scenario_file_names_file_and_key(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('[controller]\nkind = "klancar"\nzeta = "high"\n')
    result = hil("run", str(path), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert (
        result.stderr.strip()
        == f"hil run: error: {path}: controller.zeta must be a number, got 'high'"
    )


def test_scenario_list_and_show_round_trip(tmp_path):
    listed = hil("scenario", "list")
    assert listed.returncode == 0
    names = [line.split()[0] for line in listed.stdout.splitlines()]
    assert names == ["cia402", "default", "odrive", "paper-fig4"]
    shown = hil("scenario", "show", "paper-fig4")
    assert shown.returncode == 0
    copy = tmp_path / "copy.toml"
    copy.write_text(shown.stdout)
    again = hil("scenario", "show", str(copy))
    assert shown.stdout.splitlines()[1].startswith('# name = "paper-fig4"')
    assert again.stdout.splitlines()[1].startswith('# name = "copy"')  # named after its file
    assert again.stdout.splitlines()[2:] == shown.stdout.splitlines()[2:]


def test_no_plots_writes_everything_but_the_plots(tmp_path):
    result = hil("run", "paper-fig4", "--duration", "1", "--no-plots", "--quiet",
                 "--out", str(tmp_path))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert not list(tmp_path.glob("*.png"))
    for name in OUTPUTS[:3]:
        assert (tmp_path / name).stat().st_size > 0, name


def test_the_command_exits_with_every_output_as_a_run_in_this_process_writes_it(tmp_path):
    # the hil command exits without the interpreter's closing collections (hil.cli.main.cli)
    import tomllib
    from pathlib import Path

    from hil.cli.main import main

    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["hil"] == "hil.cli.main:cli"
    args = ("run", "paper-fig4", "--duration", "2", "--no-plots", "--quiet", "--out")
    result = hil(*args, str(tmp_path / "command"))
    assert result.returncode == 0, result.stderr
    assert main([*args, str(tmp_path / "here")]) == 0
    for name in ("frames.blf", "trace.csv", "scenario.toml"):
        assert (tmp_path / "command" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()
    ours, theirs = (
        json.loads((tmp_path / d / "summary.json").read_text()) for d in ("command", "here")
    )
    assert {k: v for k, v in ours.items() if "time" not in k and k != "realtime_factor"} == {
        k: v for k, v in theirs.items() if "time" not in k and k != "realtime_factor"
    }


def test_every_commands_help_is_plain_text():
    from hil.cli.main import build_parser, command_modules

    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command")
    for name in command_modules():
        text = subparsers.choices[name].format_help()
        assert "``" not in text, f"hil {name} --help shows reStructuredText: {text[:200]}"
