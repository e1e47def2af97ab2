"""What a sweep runs: ``--vary`` axes, the grid they span, and one override list per run.

Grammar of ``--vary KEY=SPEC`` (``KEY`` is a dotted scenario key, as for ``--set``):

- ``KEY=V1,V2,...`` - a **grid axis** of the listed TOML values (``0.5,0.7``, ``klancar,kanayama``,
  ``[1.1, 0.8, 0.0],[1.0, 0.9, 0.0]``: commas inside brackets or quotes do not split; one value
  is an axis of one point).
- ``KEY=A:B:N`` - a **grid axis** of ``N >= 2`` evenly spaced values from ``A`` to ``B``, both
  included (integers when ``A`` and ``B`` are integers and the step is whole: ``0:3:4`` is
  ``0, 1, 2, 3``).
- ``KEY=A:B`` - a **Monte Carlo draw**: each replicate draws a float uniformly in
  ``[A, B)`` (``A < B``).

The grid is the Cartesian product of the grid axes, in the order given (the first axis varies
slowest); with no grid axis it is one point. ``--runs N`` is the number of runs *per grid point*
(replicates ``r = 0..N-1``), so a sweep has ``N * prod(len(axis))`` runs, numbered
``run = point * N + r``.

Seeds: replicate ``r`` of every grid point runs with ``run.seed = base + r`` (``base`` is the
scenario's ``run.seed`` after ``--set``/``--seed``), and its uniform draws come from a generator
seeded with ``(base, r, crc32(KEY))``. Every grid point therefore sees the same noise and the
same draws (common random numbers): differences between grid points are the parameters'
effect, not sampling noise, and a run is reproduced by ``hil run`` with its overrides.
"""

from __future__ import annotations

import itertools
import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from hil.errors import HilError, ScenarioError
from hil.scenario.ignored import ignored_keys
from hil.scenario.loader import load_scenario
from hil.scenario.sections import Scenario
from hil.scenario.toml_io import apply_overrides, parse_value


class SweepError(HilError, ValueError):
    """A sweep option is out of range (runs, workers, what to keep)."""


@dataclass(frozen=True)
class GridAxis:
    """A grid axis: ``key`` takes each of ``values`` (TOML texts, as given to ``--set``)."""

    key: str
    values: tuple[str, ...]


@dataclass(frozen=True)
class UniformAxis:
    """A Monte Carlo axis: ``key`` is drawn uniformly in ``[low, high)`` once per replicate."""

    key: str
    low: float
    high: float

    def draw(self, base_seed: int, replicate: int) -> float:
        """The draw of ``replicate`` (the same at every grid point)."""
        rng = np.random.default_rng([base_seed, replicate, zlib.crc32(self.key.encode())])
        return float(rng.uniform(self.low, self.high))


Axis = GridAxis | UniformAxis


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its numbers, seed and the parameter values it was given.

    ``params`` maps each varied key to its TOML text, in axis order.
    """

    run: int
    point: int
    replicate: int
    seed: int
    params: dict[str, str]

    def overrides(self, base: tuple[str, ...]) -> list[str]:
        """``--set`` items of this run: ``base``, then its parameters, then its seed."""
        own = [f"{key}={text}" for key, text in self.params.items()]
        return [*base, *own, f"run.seed={self.seed}"]


@dataclass(frozen=True)
class SweepPlan:
    """A sweep: scenario (built-in name or TOML path), ``--set`` overrides common to every run,
    axes, runs per grid point and the base seed."""

    scenario: str
    overrides: tuple[str, ...]
    axes: tuple[Axis, ...]
    runs: int
    base_seed: int

    @property
    def total(self) -> int:
        """Number of runs: runs per grid point times the number of grid points."""
        return self.runs * len(self.points())

    @property
    def keys(self) -> list[str]:
        """The varied keys, in axis order (the parameter columns of ``sweep.csv``)."""
        return [a.key for a in self.axes]

    def points(self) -> list[dict[str, str]]:
        """The grid points: product of the grid axes, first axis slowest."""
        grid = [a for a in self.axes if isinstance(a, GridAxis)]
        combos = itertools.product(*(a.values for a in grid))
        return [dict(zip((a.key for a in grid), c, strict=True)) for c in combos]

    def run_specs(self) -> list[RunSpec]:
        """Every run, in ``run`` order."""
        specs = []
        for point, values in enumerate(self.points()):
            for r in range(self.runs):
                params = {}
                for axis in self.axes:
                    if isinstance(axis, GridAxis):
                        params[axis.key] = values[axis.key]
                    else:
                        params[axis.key] = repr(axis.draw(self.base_seed, r))
                run = point * self.runs + r
                specs.append(RunSpec(run, point, r, self.base_seed + r, params))
        return specs

    def describe_axes(self) -> list[dict[str, Any]]:
        """The axes as plain data (for ``sweep.json``)."""
        out: list[dict[str, Any]] = []
        for a in self.axes:
            if isinstance(a, GridAxis):
                out.append({"key": a.key, "kind": "grid", "values": list(a.values)})
            else:
                out.append({"key": a.key, "kind": "uniform", "low": a.low, "high": a.high})
        return out


def make_plan(
    scenario: str, overrides: list[str] | tuple[str, ...], vary: list[str], runs: int
) -> SweepPlan:
    """Parse ``vary`` and check the sweep before anything runs.

    The scenario is loaded with ``overrides`` (so a bad name, file or ``--set`` fails here, on
    one line) to read the base seed; each varied key is checked against the scenario's schema,
    then every run's scenario is loaded (about 1.4 ms a run), so a value of the wrong type or out
    of its range fails here too, naming the run. What only running shows (a reference that
    cannot be planned) makes a failed run.

    Raises
    ------
    ScenarioError
        The scenario does not load.
    SweepError
        Malformed ``--vary`` or an unknown key in it, a key varied twice, ``run.seed`` varied,
        a run whose scenario does not load (naming the run), ``runs < 1``.
    """
    if runs < 1:
        raise SweepError(f"--runs must be >= 1 run per grid point, got {runs}")
    base = load_scenario(scenario, list(overrides))
    axes = tuple(parse_vary(item) for item in vary)
    seen: set[str] = set()
    for axis in axes:
        if axis.key == "run.seed":
            raise SweepError(
                "--vary run.seed: seeds are set per run (base seed + replicate); "
                "choose the base with --seed and the count with --runs"
            )
        if axis.key in seen:
            raise SweepError(f"--vary {axis.key}: key varied twice; give one axis per key")
        seen.add(axis.key)
    plan = SweepPlan(scenario, tuple(overrides), axes, runs, base.run.seed)
    # an axis a scenario ignores at every point would make runs that do not differ
    ignored = {axis.key: "" for axis in axes}
    for spec in plan.run_specs():
        try:
            loaded = load_scenario(scenario, spec.overrides(plan.overrides))
        except ScenarioError as exc:
            given = ", ".join(f"{k}={_short(v)}" for k, v in spec.params.items())
            raise SweepError(f"run {spec.run} ({given}): {exc}") from None
        found = ignored_keys(loaded, list(ignored))
        ignored = {key: found[key] for key in ignored if key in found}
    for key, why in ignored.items():
        raise SweepError(
            f"--vary {key}: the scenario ignores it ({why}): the runs would not differ"
        )
    return plan


def parse_vary(item: str) -> Axis:
    """One ``--vary KEY=SPEC`` (grammar in the module docstring).

    Raises
    ------
    SweepError
        Missing ``=``, unknown key (with a suggestion), empty value, ``A:B`` with ``A >= B`` or
        non-finite bounds, ``A:B:N`` with ``N`` not an integer >= 2.
    """
    key, sep, spec = item.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key:
        raise SweepError(f"--vary {item!r}: expected KEY=V1,V2,... or KEY=A:B or KEY=A:B:N")
    _check_key(key)
    values = _split_top(spec, ",")
    if len(values) == 1 and len(parts := _split_top(spec, ":")) in (2, 3):
        try:
            bounds = [parse_value(p) for p in parts]
        except ScenarioError:  # not numbers (a TOML array, say): a grid value, checked as such
            bounds = []
        if bounds and all(_is_number(b) for b in bounds[:2]):
            return _range_axis(key, spec, *bounds)
    if any(not v for v in values):
        raise SweepError(f"--vary {key}={spec!r}: empty value; expected V1,V2,...")
    return GridAxis(key, tuple(values))


def _range_axis(key: str, spec: str, low: Any, high: Any, count: Any = None) -> Axis:
    if not (math.isfinite(low) and math.isfinite(high)):
        raise SweepError(f"--vary {key}={spec}: bounds must be finite numbers")
    if count is None:
        if not low < high:
            raise SweepError(f"--vary {key}={spec}: A:B needs A < B, got {low} >= {high}")
        return UniformAxis(key, float(low), float(high))
    if isinstance(count, bool) or not isinstance(count, int) or count < 2:
        raise SweepError(f"--vary {key}={spec}: A:B:N needs an integer N >= 2, got {count!r}")
    points = np.linspace(low, high, count)
    step = (high - low) / (count - 1)
    if isinstance(low, int) and isinstance(high, int) and float(step).is_integer():
        texts = tuple(str(low + i * int(step)) for i in range(count))
    else:
        # 12 significant digits: 0.6, not linspace's 0.6000000000000001 (unless that merges
        # points closer than that)
        texts = tuple(repr(float(f"{p:.12g}")) for p in points)
        if len(set(texts)) < count:
            texts = tuple(repr(float(p)) for p in points)
    return GridAxis(key, texts)


def _check_key(key: str) -> None:
    """Raise SweepError (with a suggestion) if ``key`` is not a scenario key."""
    try:
        apply_overrides({}, [f"{key}=0"], cls=Scenario)
    except ScenarioError as exc:
        raise SweepError(f"--vary {key}: {str(exc).removeprefix('--set: ')}") from None


def _short(text: str, most: int = 40) -> str:
    """``text`` cut to ``most`` characters (an error naming a value stays one readable line)."""
    return text if len(text) <= most else text[: most - 3] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _split_top(text: str, sep: str) -> list[str]:
    """Split ``text`` at ``sep`` outside brackets, braces and quotes; parts stripped."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote and text[i - 1] != "\\":
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == sep and depth == 0:
            parts.append(text[start:i].strip())
            start = i + 1
    parts.append(text[start:].strip())
    return parts
