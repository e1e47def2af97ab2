"""The reference trajectory a scenario asks for (``[reference]``), built with :mod:`planner`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from hil.errors import PlanningError, ScenarioError
from hil.registry import Registry
from hil.scenario.plan_cache import cached_plan
from hil.scenario.sections import PlanSection, ReferenceSection, Scenario
from planner import references
from planner.csv_io import ReferenceFileError, column_count, load_timed_csv, load_waypoints_csv
from planner.limits import Limits
from planner.plan import PlanResult, plan_through
from planner.problem import Obstacle, Problem, Waypoint, Workspace
from planner.trajectory import Trajectory


def _figure8(scenario: Scenario) -> Trajectory:
    ref = scenario.reference
    cx, cy = ref.center
    return _directed(
        ref, references.figure8(cx, cy, ref.amplitude, ref.period, rate_hz=ref.rate_hz)
    )


def _circle(scenario: Scenario) -> Trajectory:
    ref = scenario.reference
    cx, cy = ref.center
    return _directed(ref, references.circle(cx, cy, ref.radius, ref.speed, rate_hz=ref.rate_hz))


def _line(scenario: Scenario) -> Trajectory:
    ref = scenario.reference
    x0, y0, heading = ref.start
    line = references.line(x0, y0, heading, ref.length, ref.speed, rate_hz=ref.rate_hz)
    return _directed(ref, line)


def _directed(ref: ReferenceSection, trajectory: Trajectory) -> Trajectory:
    return trajectory.as_reverse() if ref.reverse else trajectory


def _planned(scenario: Scenario) -> Trajectory:
    return plan_reference(scenario).trajectory  # the planning problem carries reverse


def _from_csv(scenario: Scenario) -> Trajectory:
    return csv_reference(scenario, Path(scenario.reference.path))


#: How each ``reference.kind`` is built from the scenario (driven backwards when
#: ``reference.reverse`` is set).
REFERENCES: Registry[Callable[[Scenario], Trajectory]] = Registry(
    "reference kind",
    {"figure8": _figure8, "circle": _circle, "line": _line, "plan": _planned, "csv": _from_csv},
)


def build_reference(scenario: Scenario) -> Trajectory:
    """The scenario's reference.

    Raises
    ------
    PlanningError, ScenarioError
        The request cannot be planned, or a CSV file is unreadable (one line, naming it).
    """
    return REFERENCES[scenario.reference.kind](scenario)


def planning_problem(scenario: Scenario) -> Problem:
    """The :class:`planner.Problem` of ``[reference.plan]`` for the scenario's robot."""
    p = scenario.reference.plan
    return Problem(
        start=Waypoint(*p.start, p.start_speed),
        goal=Waypoint(*p.goal, None if p.free_end else p.goal_speed),
        limits=_limits(p, scenario.robot.track_width),
        max_knots=p.knots,
        obstacles=tuple(Obstacle(*o) for o in p.obstacles),
        workspace=None if p.workspace is None else Workspace(*p.workspace),
        robot_radius=p.robot_radius,
        samples=p.samples,
        reverse=scenario.reference.reverse,
    )


def plan_reference(scenario: Scenario) -> PlanResult:
    """Plan ``[reference.plan]`` (the time-optimal spline, knots optimised), or take the plan
    from :mod:`hil.scenario.plan_cache` when it was planned before."""
    return cached_plan(planning_problem(scenario))


def csv_reference(scenario: Scenario, path: Path) -> Trajectory:
    """The reference in a CSV file: time-stamped ``t,x,y`` rows are taken as they are (their
    speed within ``reference.plan.v_max``); ``x,y`` waypoints are planned through with the
    ``[reference.plan]`` limits and speeds."""
    p = scenario.reference.plan
    reverse = scenario.reference.reverse
    if _column_count(path) == 3:
        trajectory = load_timed_csv(path, reverse=reverse)
        fastest = int(np.argmax(np.abs(trajectory.v)))
        if abs(trajectory.v[fastest]) > p.v_max:
            raise ScenarioError(
                f"{path}: the timed reference reaches {abs(trajectory.v[fastest]):.4g} m/s at "
                f"t = {trajectory.t[fastest]:.6g} s, above reference.plan.v_max = {p.v_max:g} m/s"
            )
        return trajectory
    points = load_waypoints_csv(path)
    end_speed = None if p.free_end else p.goal_speed
    limits = _limits(p, scenario.robot.track_width)
    try:
        trajectory, _, _ = plan_through(
            points, limits, p.start_speed, end_speed, samples=p.samples, reverse=reverse
        )
    except PlanningError as exc:  # a cusp, an unreachable speed: say which file it is in
        raise PlanningError(f"{path}: {exc}") from None
    return trajectory


def _limits(p: PlanSection, track_width: float) -> Limits:
    return Limits(p.a_tang_max, p.a_rad_max, p.v_max, track_width, p.v_wheel_max)


def _column_count(path: Path) -> int:
    """Fields on the first line that is not blank or a comment (2: waypoints, 3: timed), read
    within the limits of :mod:`planner.csv_io`."""
    try:
        return column_count(path)
    except ReferenceFileError as exc:
        raise ScenarioError(str(exc)) from None
