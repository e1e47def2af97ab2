"""The plan cache: a repeated plan is not planned again (in memory, on disk across processes),
the key follows the problem and the planner, a bad entry is never trusted, and a cached plan
gives a run byte for byte the outputs of a fresh one."""

import copy
import json
import pickle
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hil.scenario import plan_cache
from hil.scenario.loader import load_scenario
from hil.sim.run import run_lockstep
from hil.sweep.plan import make_plan
from hil.sweep.run import run_sweep
from planner import Obstacle, default_problem
from planner.plan import plan
from planner.trajectory import _SAMPLE_FIELDS

#: A problem that plans in a few tens of milliseconds.
PROBLEM = replace(default_problem(), max_knots=1)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache directory of this test's, nothing in memory, and a count of the plans
    searched for."""
    directory = tmp_path / "plans"
    monkeypatch.setenv(plan_cache.ENV, str(directory))
    plan_cache.clear_memory()
    searches = []

    def counting_plan(problem):
        searches.append(problem)
        return plan(problem)

    monkeypatch.setattr(plan_cache, "plan", counting_plan)
    yield directory, searches
    plan_cache.clear_memory()


def _entry_path(directory: Path, problem=PROBLEM) -> Path:
    return directory / f"{plan_cache.plan_key(problem)}.json"


def _same_plan(a, b) -> bool:
    fields = [getattr(a.trajectory, f).tobytes() == getattr(b.trajectory, f).tobytes()
              for f in _SAMPLE_FIELDS]  # fmt: skip
    return all(fields) and a.travel_time == b.travel_time and a.tried == b.tried


def test_a_repeated_plan_comes_from_memory(cache):
    _, searches = cache
    first = plan_cache.cached_plan(PROBLEM)
    second = plan_cache.cached_plan(PROBLEM)
    assert len(searches) == 1
    assert not first.cached and second.cached
    assert second.trajectory is first.trajectory
    assert second.evaluations == first.evaluations > 0


def test_a_plan_found_in_another_process_comes_from_disk(cache):
    directory, searches = cache
    code = (
        "from dataclasses import replace\n"
        "from planner import default_problem\n"
        "from hil.scenario.plan_cache import cached_plan\n"
        "assert not cached_plan(replace(default_problem(), max_knots=1)).cached\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert _entry_path(directory).is_file()
    hit = plan_cache.cached_plan(PROBLEM)
    assert hit.cached and not searches
    assert _same_plan(hit, plan(PROBLEM))


@pytest.mark.parametrize(
    "change",
    [
        {"goal": replace(PROBLEM.goal, x=2.9)},
        {"limits": replace(PROBLEM.limits, v_max=0.9)},
        {"obstacles": (Obstacle(1.5, 0.5, 0.2),)},
        {"samples": 1000},
        {"reverse": True},
        {"max_knots": 2},
    ],
    ids=lambda change: next(iter(change)),
)
def test_the_key_follows_the_problem(change):
    assert plan_cache.plan_key(replace(PROBLEM, **change)) != plan_cache.plan_key(PROBLEM)
    assert plan_cache.plan_key(replace(PROBLEM)) == plan_cache.plan_key(PROBLEM)


def test_the_key_follows_the_planners_source_and_numpy(tmp_path, monkeypatch):
    source = Path(plan_cache.resources.files("planner"))
    copy = tmp_path / "planner"
    copy.mkdir()
    for file in source.glob("*.py"):
        (copy / file.name).write_bytes(file.read_bytes())
    monkeypatch.setattr(plan_cache.resources, "files", lambda package: copy)

    def key_in_a_new_process() -> str:  # the version is computed once per process
        plan_cache.planner_version.cache_clear()
        return plan_cache.plan_key(PROBLEM)

    before = key_in_a_new_process()
    profile = copy / "profile.py"
    profile.write_text(profile.read_text() + "\n# a change\n")
    edited = key_in_a_new_process()
    assert plan_cache.plan_key(PROBLEM) == edited
    monkeypatch.setattr(np, "__version__", "0.0.0")
    assert len({before, edited, key_in_a_new_process()}) == 3
    monkeypatch.undo()
    plan_cache.planner_version.cache_clear()


def _valid_entry(cache) -> dict:
    directory, searches = cache
    plan_cache.cached_plan(PROBLEM)
    plan_cache.clear_memory()
    searches.clear()
    return json.loads(_entry_path(directory).read_text())


def _moved_knot(entry):
    entry["points"][1][1] += 0.01
    return entry


BAD_ENTRIES = {
    "truncated": lambda entry: json.dumps(entry)[:200],
    "not json": lambda entry: b"\x00\xff garbage",
    "a pickle": lambda entry: pickle.dumps(entry),
    "a list": lambda entry: [entry],
    "nan": lambda entry: json.dumps(entry).replace(str(entry["points"][1][0]), "NaN"),
    "infinity": lambda entry: json.dumps(entry).replace(str(entry["travel_time"]), "Infinity"),
    "wrong shape": lambda entry: {**entry, "points": [[*p, 0.0] for p in entry["points"]]},
    "strings": lambda entry: {**entry, "points": [[str(x), str(y)] for x, y in entry["points"]]},
    "another key": lambda entry: {**entry, "key": "0" * 64},
    "another format": lambda entry: {**entry, "format": plan_cache.FORMAT + 1},
    "extra field": lambda entry: {**entry, "code": "import os"},
    "stale travel time": lambda entry: {**entry, "travel_time": entry["travel_time"] + 1e-9},
    "moved knot": _moved_knot,
    "other ends": lambda entry: {**entry, "points": entry["points"][1:]},
    "bool count": lambda entry: {**entry, "evaluations": True},
    "negative count": lambda entry: {**entry, "evaluations": -1},
    "into a wall": lambda entry: {
        **entry,
        "points": [entry["points"][0], [1.5, 5.0], entry["points"][-1]],
    },
}


@pytest.mark.parametrize("damage", BAD_ENTRIES.values(), ids=BAD_ENTRIES.keys())
def test_a_bad_entry_is_ignored_and_replaced(cache, damage):
    directory, searches = cache
    entry = _valid_entry(cache)
    bad = damage(copy.deepcopy(entry))
    path = _entry_path(directory)
    if isinstance(bad, bytes):
        path.write_bytes(bad)
    else:
        path.write_text(bad if isinstance(bad, str) else json.dumps(bad))
    result = plan_cache.cached_plan(PROBLEM)
    assert not result.cached and len(searches) == 1
    assert _same_plan(result, plan(PROBLEM))
    assert json.loads(path.read_text()) == entry  # the fresh plan's entry took its place


def test_an_unreadable_cache_is_a_miss_and_no_error(cache):
    directory, searches = cache
    directory.parent.mkdir(exist_ok=True)
    directory.write_text("a file where the directory should be")
    assert not plan_cache.cached_plan(PROBLEM).cached
    assert plan_cache.cached_plan(PROBLEM).cached and len(searches) == 1  # from memory


@pytest.mark.parametrize("value", ["off", "0", "OFF", "false"])
def test_off_plans_every_time_and_writes_nothing(cache, monkeypatch, tmp_path, value):
    _, searches = cache
    monkeypatch.setenv(plan_cache.ENV, value)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert not plan_cache.cached_plan(PROBLEM).cached
    assert not plan_cache.cached_plan(PROBLEM).cached
    assert len(searches) == 2
    assert not any(tmp_path.rglob("*.json"))


def test_the_cache_directory_follows_the_users_convention(monkeypatch, tmp_path):
    monkeypatch.delenv(plan_cache.ENV)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert plan_cache.cache_dir() == tmp_path / "xdg" / "diffdrive-hil" / "plans"
    for unset in ("", "relative/path"):  # the XDG spec: empty or relative means unset
        monkeypatch.setenv("XDG_CACHE_HOME", unset)
        assert plan_cache.cache_dir() == tmp_path / "home" / ".cache" / "diffdrive-hil" / "plans"
    monkeypatch.setenv(plan_cache.ENV, str(tmp_path / "mine"))
    assert plan_cache.cache_dir() == tmp_path / "mine"


def test_a_cached_plan_gives_the_outputs_of_a_fresh_one(cache, monkeypatch, tmp_path):
    scenario = load_scenario("default", ["run.duration=2.0"])
    monkeypatch.setenv(plan_cache.ENV, "off")
    run_lockstep(scenario, tmp_path / "fresh", plots=False)
    monkeypatch.setenv(plan_cache.ENV, str(tmp_path / "plans"))
    run_lockstep(scenario, tmp_path / "stored", plots=False)
    plan_cache.clear_memory()
    run_lockstep(scenario, tmp_path / "from-disk", plots=False)
    run_lockstep(scenario, tmp_path / "from-memory", plots=False)
    _, searches = cache
    assert len(searches) == 2  # off, then the miss that stored it
    for name in ("frames.blf", "trace.csv"):
        fresh = (tmp_path / "fresh" / name).read_bytes()
        for run in ("stored", "from-disk", "from-memory"):
            assert (tmp_path / run / name).read_bytes() == fresh, (run, name)


def test_a_sweep_over_seeds_plans_once_per_worker(cache, tmp_path):
    _, searches = cache
    sweep = make_plan("default", ["run.duration=0.5"], [], 4)
    with ThreadPoolExecutor(1) as one_worker:
        report = run_sweep(sweep, tmp_path / "sweep", one_worker)
    assert not report["failed"]
    assert len(searches) == 1


@pytest.mark.parametrize(
    ("options", "cached"), [((), "from the plan cache"), (("--no-plan-cache",), "planned in")]
)
def test_hil_plan_uses_the_cache_unless_told_not_to(cache, options, cached):
    def hil_plan():
        command = [sys.executable, "-m", "hil", "plan", "--knots", "1", *options]
        return subprocess.run(command, capture_output=True, text=True, check=True).stdout

    assert "planned in" in hil_plan()
    assert cached in hil_plan()
