"""Outputs never mix with old ones: ``--out`` onto a run directory that is not empty is refused
unless ``--force`` (which empties it), default run directories are unique, and ``hil record``
refuses an existing log and a log in a directory that does not exist."""

import json
import subprocess
import sys
import time

import pytest

from hil.cli.outputs import fresh_directory


def hil(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)  # fmt: skip


def _one_line_error(result, *parts):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


def test_run_refuses_a_directory_with_a_previous_run_and_force_replaces_it(tmp_path):
    out = tmp_path / "run"
    short = ["run", "paper-fig4", "--duration", "0.5", "--quiet", "--out", str(out)]
    first = hil(*short, "--set", "log.format=asc")
    assert first.returncode == 0, first.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert "frames.asc" in before
    _one_line_error(hil(*short), f"{out}: the directory is not empty", "--force")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing touched
    forced = hil(*short, "--force")
    assert forced.returncode == 0, forced.stderr
    assert forced.stderr.startswith(f"hil run: --force: removed the {len(before)} previous")
    names = {p.name for p in out.iterdir()}
    assert "frames.blf" in names and "frames.asc" not in names  # the old run's log is gone
    assert json.loads((out / "summary.json").read_text())["duration"] == 0.5


def test_a_run_that_cannot_start_leaves_nothing_and_the_retry_needs_no_force(tmp_path):
    out = tmp_path / "run"
    unplannable = ["--set", "reference.plan.start_speed=5"]  # more than v_max: no reference
    short = ["run", "--duration", "0.5", "--quiet", "--no-plots"]
    _one_line_error(hil(*short, *unplannable, "--out", str(out)), "start speed 5 m/s")
    assert not out.exists()  # made for the run, dropped with it: no scenario.toml, no frames.blf
    out.mkdir()
    _one_line_error(hil(*short, *unplannable, "--out", str(out)), "start speed 5 m/s")
    assert list(out.iterdir()) == []  # the user's own (empty) directory stays
    retry = hil(*short, "--out", str(out))
    assert retry.returncode == 0, retry.stderr
    assert (out / "summary.json").is_file()
    # a default directory made for the failed run is gone with it
    _one_line_error(hil(*short, *unplannable, cwd=tmp_path), "start speed 5 m/s")
    assert list((tmp_path / "runs").iterdir()) == []


def test_force_does_not_empty_a_directory_hil_did_not_write(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    result = hil("run", "paper-fig4", "--duration", "0.5", "--out", str(tmp_path), "--force")
    _one_line_error(result, "not a directory hil wrote", "refusing to empty it")
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_force_empties_no_directory_that_holds_the_users_files_or_the_scenario_run(tmp_path):
    out = tmp_path / "run"
    short = ["run", "paper-fig4", "--duration", "0.2", "--quiet", "--out", str(out)]
    assert hil(*short).returncode == 0
    (out / "notes.md").write_text("mine")
    (out / "data").mkdir()
    before = sorted(p.name for p in out.iterdir())
    result = hil(*short, "--force")
    _one_line_error(result, f"{out}: holds files hil did not write (data, notes.md)", "--force")
    assert sorted(p.name for p in out.iterdir()) == before
    (out / "notes.md").unlink()
    (out / "data").rmdir()
    # its own scenario.toml, edited by hand, run into the directory it lives in
    scenario = out / "scenario.toml"
    edited = scenario.read_text() + "# my note\n"
    scenario.write_text(edited)
    result = hil("run", str(scenario), "--quiet", "--out", str(out), "--force")
    _one_line_error(result, f"{out}: holds {scenario}, which this command reads")
    assert scenario.read_text() == edited


def test_an_empty_or_missing_out_directory_is_fine_and_a_file_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "file").write_text("")
    for name in ("empty", "missing/deeper"):
        result = hil("run", "paper-fig4", "--duration", "0.2", "--quiet",
                     "--out", str(tmp_path / name))  # fmt: skip
        assert result.returncode == 0, result.stderr
        assert (tmp_path / name / "summary.json").is_file()
    result = hil("run", "paper-fig4", "--duration", "0.2", "--out", str(tmp_path / "file"))
    _one_line_error(result, "exists and is not a directory")


def test_default_run_directories_of_the_same_second_get_their_own_name(tmp_path):
    # every name the run could take in the next two minutes is taken, as by a run that started
    # in the same second
    now = time.time()
    taken = set()
    for k in range(120):
        stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now + k))
        path = tmp_path / "runs" / f"paper-fig4-{stamp}"
        path.mkdir(parents=True, exist_ok=True)
        (path / "summary.json").write_text("{}")
        taken.add(path.name)
    result = hil("run", "paper-fig4", "--duration", "0.2", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    made = {p.name for p in (tmp_path / "runs").iterdir()} - taken
    assert len(made) == 1
    (name,) = made
    assert name.endswith("-2") and name[: -len("-2")] in taken
    assert result.stdout.strip().endswith(f"outputs in runs/{name}")
    for other in taken:  # the other runs' directories are untouched
        assert [p.name for p in (tmp_path / "runs" / other).iterdir()] == ["summary.json"]


def test_fresh_directories_with_the_same_stamp_are_distinct(tmp_path):
    made = [fresh_directory(tmp_path / "runs", "x", "20240101-000000") for _ in range(3)]
    assert [p.name for p in made] == ["x-20240101-000000", "x-20240101-000000-2",
                                      "x-20240101-000000-3"]  # fmt: skip
    assert all(p.is_dir() and not any(p.iterdir()) for p in made)


def test_node_refuses_a_used_out_directory_and_an_existing_log(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "summary.json").write_text("{}")
    (tmp_path / "x.blf").write_bytes(b"old")
    node = ["node", "sim", "--interface", "virtual", "--duration", "0.2"]
    _one_line_error(hil(*node, "--out", str(tmp_path / "out")), "the directory is not empty")
    result = hil(*node, "--log", str(tmp_path / "x.blf"), "--out", str(tmp_path / "o2"))
    _one_line_error(result, f"{tmp_path / 'x.blf'}: the log exists", "--force")
    assert (tmp_path / "x.blf").read_bytes() == b"old"
    assert not (tmp_path / "o2").exists()


def test_force_replaces_a_node_run_whose_log_is_in_its_out_directory(tmp_path):
    out = tmp_path / "out"
    out.mkdir()  # the log's directory must exist
    node = ["node", "sim", "--interface", "virtual", "--wait", "0", "--duration", "0.3",
            "--out", str(out), "--log", str(out / "can.blf"), "--force"]  # fmt: skip
    for _ in range(2):
        result = hil(*node)
        assert result.returncode == 0, result.stderr
    assert {"can.blf", "summary.json"} <= {p.name for p in out.iterdir()}


def test_record_refuses_an_existing_log_unless_force(tmp_path):
    log = tmp_path / "x.blf"
    log.write_bytes(b"an earlier recording")
    record = ["record", str(log), "--interface", "virtual", "--duration", "0.2"]
    _one_line_error(hil(*record), f"{log}: the log exists", "--force")
    assert log.read_bytes() == b"an earlier recording"
    forced = hil(*record, "--force")
    assert forced.returncode == 0, forced.stderr
    assert forced.stdout.startswith("recorded 0 frames") and log.read_bytes()[:4] == b"LOGG"


@pytest.mark.parametrize("name", ["x.blf", "x"])
def test_record_refuses_a_log_whose_directory_does_not_exist(tmp_path, name):
    missing = tmp_path / "nonexistent"
    result = hil("record", str(missing / name), "--interface", "virtual", "--duration", "0.2")
    _one_line_error(result, f"no such directory '{missing}'")
    assert not missing.exists()


def test_a_node_stopped_before_it_started_leaves_no_default_directory(tmp_path, monkeypatch):
    import hil.sim.run
    from hil.cli.main import main

    def stopped_while_building(scenario, roles, out_dir, *args, **kwargs):
        out_dir.mkdir(parents=True, exist_ok=True)
        raise KeyboardInterrupt  # Ctrl-C while the reference is planned, say

    monkeypatch.setattr(hil.sim.run, "run_node", stopped_while_building)
    monkeypatch.chdir(tmp_path)
    assert main(["node", "sim", "--interface", "virtual", "--wait", "0"]) == 130
    assert list((tmp_path / "runs").iterdir()) == []


def test_a_bus_lost_while_a_node_is_built_says_nothing_of_a_summary(tmp_path, monkeypatch, capsys):
    import hil.sim.run
    from hil.cli.main import main
    from hil.errors import BusError

    def lost_while_building(scenario, roles, out_dir, *args, **kwargs):
        out_dir.mkdir(parents=True, exist_ok=True)
        raise BusError("lost the bus virtual x: gone")

    monkeypatch.setattr(hil.sim.run, "run_node", lost_while_building)
    monkeypatch.chdir(tmp_path)
    assert main(["node", "sim", "--interface", "virtual", "--wait", "0"]) == 2
    error = capsys.readouterr().err
    assert error == "hil node: error: lost the bus virtual x: gone\n"
    assert list((tmp_path / "runs").iterdir()) == []
