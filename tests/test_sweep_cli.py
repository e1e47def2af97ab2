"""``hil sweep`` on the command line: user errors on one line, Ctrl-C keeps the finished rows."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from hil.cli.main import main
from hil.sweep.report import read_sweep


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["paper-fig5"], "unknown scenario 'paper-fig5' (did you mean 'paper-fig4'?)"),
        (["paper-fig4", "--vary", "controller.zet=1,2"], "(did you mean 'controller.zeta'?)"),
        (["paper-fig4", "--vary", "controller.zeta=0.9:0.1"], "A:B needs A < B"),
        (["paper-fig4", "--runs", "0"], "--runs must be >= 1 run per grid point, got 0"),
        (["paper-fig4", "--workers", "0"], "--workers must be >= 1 process, got 0"),
        (["paper-fig4", "--set", "run.duration=-1"], "run.duration must be > 0 s, got -1"),
        (
            ["paper-fig4", "--vary", "controller=1,2"],
            "run 0 (controller=1): paper-fig4: controller must be a table, got 1",
        ),
        (
            ["paper-fig4", "--vary", "controller.zeta=0.5,1.5"],
            "run 1 (controller.zeta=1.5): paper-fig4: controller.zeta must be in (0, 1)",
        ),
    ],
)
def test_user_errors_exit_2_with_one_line(argv, message, tmp_path, capsys):
    assert main(["sweep", *argv, "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hil sweep: error: ") and message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "s").exists()


def test_an_existing_sweep_is_not_overwritten_unless_force(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["sweep", "paper-fig4", "--duration", "1", "--workers", "1", "--out", str(out)]
    assert main([*argv, "--quiet", "--no-plots"]) == 0
    before = (out / "sweep.csv").read_bytes()
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the directory is not empty" in err and "--force" in err
    assert (out / "sweep.csv").read_bytes() == before
    (out / "vs_sensor.sigma_xy.png").write_bytes(b"")  # a plot of an earlier sweep
    assert main([*argv, "--quiet", "--no-plots", "--force"]) == 0
    assert not (out / "vs_sensor.sigma_xy.png").exists() and (out / "sweep.csv").is_file()


def test_summary_line_names_the_runs_and_the_executor(tmp_path, capsys):
    argv = ["sweep", "paper-fig4", "--duration", "1", "--runs", "2", "--workers", "2",
            "--no-plots", "--out", str(tmp_path / "s")]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("paper-fig4: 2 runs (0 failed) in ")
    pool = r"on a process pool of 2 workers, \d+ runs per minute; RMS position error mean "
    assert re.search(pool, out)


@pytest.mark.slow
def test_ctrl_c_keeps_finished_rows_and_exits_130_without_traceback(tmp_path):
    # 40 runs of 30 s take ~12 s on two workers; Ctrl-C (to the whole process group, as a
    # terminal sends it) after the first row must stop the sweep at once
    out = tmp_path / "s"
    argv = [sys.executable, "-m", "hil", "sweep", "paper-fig4", "--runs", "40", "--workers",
            "2", "--keep", "all", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 60.0
        while not (out / "sweep.csv").is_file() or len(read_sweep(out / "sweep.csv")) < 1:
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        stopped = time.monotonic()
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    assert time.monotonic() - stopped < 5.0
    assert "Traceback" not in err
    assert err.startswith("hil sweep: interrupted; ")
    rows = read_sweep(out / "sweep.csv")
    report = json.loads((out / "sweep.json").read_text())
    assert report["interrupted"] is True
    assert 1 <= report["finished"] == len(rows) < 40
    assert all(r["error"] == "" and r["tracking.rms_position_error"] for r in rows)
    # only the finished runs keep a directory (the abandoned ones are removed)
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        f"{int(r['run']):04d}" for r in rows
    ]


def test_a_second_stop_does_not_cut_short_the_cleanup_of_the_first(tmp_path, monkeypatch, capsys):
    import hil.cli.progress
    import hil.sweep.run

    tidy = hil.sweep.run.tidy_runs

    def stopped_at_the_first_row(self, done):
        if done == 1:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C

    def stopped_again_while_tidying(out):
        os.kill(os.getpid(), signal.SIGINT)  # a second, as `timeout` sends to the group
        tidy(out)

    monkeypatch.setattr(hil.cli.progress.ProgressBar, "update", stopped_at_the_first_row)
    monkeypatch.setattr(hil.sweep.run, "tidy_runs", stopped_again_while_tidying)
    out = tmp_path / "s"
    argv = ["sweep", "paper-fig4", "--duration", "1", "--runs", "6", "--workers", "1",
            "--no-plots", "--out", str(out)]  # fmt: skip
    assert main(argv) == 130
    err = capsys.readouterr().err
    kept = re.escape(str(out / "sweep.csv"))
    assert re.fullmatch(rf"hil sweep: interrupted; \d of 6 runs finished, kept in {kept}\n", err)
    assert json.loads((out / "sweep.json").read_text())["interrupted"] is True
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
