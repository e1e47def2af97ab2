"""A planning problem: boundary states, limits, obstacles and workspace (world frame, SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hil.errors import PlanningError
from planner.limits import Limits

#: Most trajectory samples a problem may ask for: planning keeps a few hundred bytes per sample
#: per candidate, so 10^6 samples take a few hundred MB (and 10^8 would exhaust the machine).
MAX_SAMPLES = 1_000_000


def _finite(what: str, **values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise PlanningError(f"{what} {name} must be a finite number, got {value}")


@dataclass(frozen=True)
class Waypoint:
    """A boundary state: position [m], heading [rad] and speed [m/s] (None: free, goal only)."""

    x: float
    y: float
    heading: float
    speed: float | None = 0.0

    def __post_init__(self) -> None:
        _finite("waypoint", x=self.x, y=self.y, heading=self.heading)
        if self.speed is not None and not (math.isfinite(self.speed) and self.speed >= 0.0):
            raise PlanningError(
                f"waypoint speed must be a finite number >= 0 m/s, got {self.speed}"
            )


@dataclass(frozen=True)
class Obstacle:
    """A circular obstacle: centre [m] and radius [m] > 0."""

    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        _finite("obstacle", x=self.x, y=self.y, radius=self.radius)
        if not self.radius > 0.0:
            raise PlanningError(f"obstacle radius must be > 0 m, got {self.radius}")


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned rectangle the robot must stay inside [m]."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self) -> None:
        _finite("workspace", x_min=self.x_min, y_min=self.y_min, x_max=self.x_max, y_max=self.y_max)
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise PlanningError(
                f"workspace needs x_min < x_max and y_min < y_max, got "
                f"x {self.x_min}..{self.x_max} m, y {self.y_min}..{self.y_max} m"
            )


@dataclass(frozen=True)
class Problem:
    """What :func:`planner.plan` solves.

    Parameters
    ----------
    start, goal : Waypoint
        Boundary states; the start speed is required, a goal speed of None is left free.
    limits : Limits
    max_knots : int
        Intermediate knot counts 0..max_knots are optimised and the fastest path is kept.
    obstacles : tuple of Obstacle
    workspace : Workspace or None
    robot_radius : float [m]
        Clearance kept from obstacles and the workspace border (half the harness robot's
        0.3 m width by default).
    samples : int
        Samples of the planned trajectory, equally spaced in arc length (3..MAX_SAMPLES).
    reverse : bool
        Drive the path backwards (eq. 3 with k = 1): headings are the robot's, the path leaves
        the start and enters the goal opposite to them.
    """

    start: Waypoint
    goal: Waypoint
    limits: Limits = field(default_factory=Limits)
    max_knots: int = 3
    obstacles: tuple[Obstacle, ...] = ()
    workspace: Workspace | None = None
    robot_radius: float = 0.15
    samples: int = 1001
    reverse: bool = False

    def __post_init__(self) -> None:
        if self.start.speed is None:
            raise PlanningError(
                "the start speed must be given [m/s]; only the goal speed can be free"
            )
        if not 0 <= self.max_knots <= 8:
            raise PlanningError(
                f"max_knots must be in 0..8 intermediate knots, got {self.max_knots}"
            )
        if not (math.isfinite(self.robot_radius) and self.robot_radius >= 0.0):
            raise PlanningError(
                f"robot_radius must be a finite number >= 0 m, got {self.robot_radius}"
            )
        if not 3 <= self.samples <= MAX_SAMPLES:
            raise PlanningError(f"samples must be in 3..{MAX_SAMPLES}, got {self.samples}")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))


def default_problem() -> Problem:
    """The built-in problem (``hil plan`` with no arguments, the ``default`` scenario).

    A ~0.3 m wide robot with a 0.16 m track drives from (0, 0) heading 0 at rest to (3, 1.5) m
    heading 90 deg at rest, within the paper's ellipse (2 and 4 m/s^2), 1.0 m/s top speed and
    1.5 m/s wheel rim speed, inside a 4 m x 2.5 m floor.
    """
    return Problem(
        start=Waypoint(0.0, 0.0, 0.0, 0.0),
        goal=Waypoint(3.0, 1.5, math.pi / 2, 0.0),
        limits=Limits(a_tang_max=2.0, a_rad_max=4.0, v_max=1.0, track_width=0.16, v_wheel_max=1.5),
        workspace=Workspace(-0.5, -0.5, 3.5, 2.0),
    )
