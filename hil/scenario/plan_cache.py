"""Plans cached by their problem, so that a repeated plan is not planned again: in memory for
the life of the process, and on disk across processes (the runs of a sweep, a CI matrix).

The key is a SHA-256 of the problem (every field, floats exact) and of the planner's version:
the source of the :mod:`planner` package, the numpy, scipy and Python versions, the machine and
the BLAS kernel chosen (``OPENBLAS_CORETYPE``). A change to any of them is a miss.

An entry on disk is ``<key>.json`` in :func:`cache_dir`: the found path's points (start, knots,
goal), the knot counts tried with their travel times and the search's evaluations. It is never
trusted: it is used only when it is a JSON object of exactly that shape, with the same key and
finite numbers, its points run from the problem's start to its goal, and the plan rebuilt from
them (:func:`planner.plan.replan`: the same samples, profile and trajectory, to the bit, as the
search gave) is admissible and takes the travel time the entry says. Anything else (a truncated,
corrupted, stale or foreign file, a pickle) is ignored and replaced by a fresh plan. Entries are
written whole (a temporary file renamed), so a reader never sees half of one.

The cache directory is ``$HIL_PLAN_CACHE`` when that names a directory, else
``$XDG_CACHE_HOME/diffdrive-hil/plans``, else ``~/.cache/diffdrive-hil/plans``;
``HIL_PLAN_CACHE=off`` (or ``0``, ``no``, ``false``) turns the cache off, in memory too
(``hil run --no-plan-cache`` and the other commands' option set it).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import platform
import sys
import tempfile
import time
from dataclasses import asdict, replace
from importlib import metadata, resources
from pathlib import Path
from typing import Any

import numpy as np

from planner.plan import PlanResult, plan, replan
from planner.problem import Problem

#: The environment variable that moves the cache (a directory) or turns it off.
ENV = "HIL_PLAN_CACHE"
OFF = ("off", "0", "no", "false")
#: The layout of an entry on disk; bump when it changes.
FORMAT = 1
#: Plans kept in memory (the latest used; a plan of 1001 samples takes about 200 kB).
MEMORY_ENTRIES = 16
_memory: dict[str, PlanResult] = {}


def enabled() -> bool:
    """Whether plans are cached (``$HIL_PLAN_CACHE`` is not ``off``)."""
    return os.environ.get(ENV, "").strip().lower() not in OFF


def cache_dir() -> Path:
    """Where entries are kept on disk (see the module docstring)."""
    chosen = os.environ.get(ENV, "").strip()
    if chosen:
        return Path(chosen).expanduser()
    base = os.environ.get("XDG_CACHE_HOME", "").strip()
    root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"
    return root / "diffdrive-hil" / "plans"


def cached_plan(problem: Problem) -> PlanResult:
    """The plan of ``problem``: from the cache when an entry holds it (``cached`` set,
    ``wall_time`` the lookup's), else planned (:func:`planner.plan`) and stored.

    Raises
    ------
    PlanningError
        As :func:`planner.plan` (a failed plan is not cached).
    """
    if not enabled():
        return plan(problem)
    began = time.perf_counter()
    key = plan_key(problem)
    hit = _memory.get(key)
    if hit is None:
        hit = _read(cache_dir() / f"{key}.json", key, problem)
    if hit is not None:
        _remember(key, hit)
        return replace(hit, cached=True, wall_time=time.perf_counter() - began)
    result = plan(problem)
    _remember(key, result)
    _write(cache_dir(), key, result)
    return result


def _remember(key: str, result: PlanResult) -> None:
    """Keep ``result`` in memory as the latest used, within :data:`MEMORY_ENTRIES`."""
    _memory.pop(key, None)
    _memory[key] = result
    while len(_memory) > MEMORY_ENTRIES:
        del _memory[next(iter(_memory))]


def plan_key(problem: Problem) -> str:
    """The cache key of ``problem``: SHA-256 hex of it and of :func:`planner_version`."""
    text = json.dumps([FORMAT, planner_version(), asdict(problem)], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


@functools.cache
def planner_version() -> str:
    """What a plan's numbers depend on beyond its problem: a digest of the planner's source,
    the numpy, scipy and Python versions, the machine and the BLAS kernel; computed once per
    process (its planner is the one it imported)."""
    digest = hashlib.sha256()
    package = resources.files("planner")
    for item in sorted(package.iterdir(), key=lambda f: f.name):
        if item.name.endswith(".py"):
            digest.update(item.name.encode() + b"\0" + item.read_bytes() + b"\0")
    environment = (np.__version__, metadata.version("scipy"), sys.version, platform.machine(),
                   os.environ.get("OPENBLAS_CORETYPE", ""))  # fmt: skip
    digest.update(repr(environment).encode())
    return digest.hexdigest()


def clear_memory() -> None:
    """Forget the plans cached in this process (the disk cache stays)."""
    _memory.clear()


def _entry(key: str, result: PlanResult) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "key": key,
        "points": result.path.points.tolist(),
        "travel_time": result.travel_time,
        "tried": [[n, t] for n, t in result.tried],
        "evaluations": result.evaluations,
    }


def _write(directory: Path, key: str, result: PlanResult) -> None:
    """Store ``result`` under ``key``, whole or not at all (a cache that cannot be written is
    no error: the next run plans again)."""
    text = json.dumps(_entry(key, result), allow_nan=False)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(tmp, directory / f"{key}.json")
    except OSError:
        return


def _read(path: Path, key: str, problem: Problem) -> PlanResult | None:
    """The plan the entry at ``path`` holds for ``problem``, or None when there is none or it
    fails any check (see the module docstring)."""
    try:
        with open(path, "rb") as stream:
            data = json.loads(stream.read(1 << 20), parse_constant=_no_constant)
        points, tried, evaluations, travel_time = _checked(data, key)
        result = replan(problem, points, tried, evaluations)
    except Exception:  # a bad entry of any kind is a miss, never an error
        return None
    return result if result.travel_time == travel_time else None


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} in a plan cache entry")


def _checked(data: Any, key: str) -> tuple[np.ndarray, tuple, int, float]:
    """(points (m, 2) [m], tried, evaluations, travel time [s]) of an entry, or ValueError."""
    fields = {"format", "key", "points", "travel_time", "tried", "evaluations"}
    if not isinstance(data, dict) or set(data) != fields:
        raise ValueError("not a plan cache entry")
    if data["format"] != FORMAT or data["key"] != key:
        raise ValueError("another format or key")
    rows = data["points"]
    if not (isinstance(rows, list) and all(_pair_of_numbers(row) for row in rows)):
        raise ValueError("points must be [x, y] pairs of numbers")
    points = np.array(rows, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(points)):
        raise ValueError("points must be finite")
    tried = tuple((_count(n), None if t is None else _time(t)) for n, t in data["tried"])
    return points, tried, _count(data["evaluations"]), _time(data["travel_time"])


def _pair_of_numbers(row: Any) -> bool:
    return isinstance(row, list) and len(row) == 2 and all(type(c) in (int, float) for c in row)


def _count(value: Any) -> int:
    if type(value) is not int or value < 0:
        raise ValueError("not a count")
    return value


def _time(value: Any) -> float:
    if type(value) is not float or not (math.isfinite(value) and value > 0.0):
        raise ValueError("not a travel time")
    return value
