"""Baseline: pure pursuit (Coulter, CMU-RI-TR-92-01), with the speed taken from the reference.

Pure pursuit follows the *path*, not the timing: it steers the robot on the circular arc that
is tangent to its heading and passes through a goal point one lookahead distance ahead along
the path, and drives at the reference speed v_r(t). An initial lag is therefore never made up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hil import checks
from planner.trajectory import Trajectory
from tracker.control import ControlOutput
from tracker.frames import check_pose, check_time, tracking_error


@dataclass
class PurePursuitController:
    """Pure pursuit over a sampled :class:`~planner.trajectory.Trajectory`.

    Parameters
    ----------
    lookahead : float [m]
        Arc length from the robot's nearest path point to the goal point (> 0).
    search_distance : float [m]
        How far along the path, from the progress point, the nearest point is looked for on each
        call (> 0). The progress point only moves forward, so a path that crosses itself (the
        figure eight) is not short-cut.

    Notes
    -----
    The curvature of the arc through the goal point (x_g, y_g), in the robot frame, is
    kappa = 2 y_g / (x_g^2 + y_g^2); the command is v = v_r(t), omega = v kappa. The same arc
    serves driving in reverse (v_r < 0, the goal point behind the robot). At v_r = 0 the robot
    stands still: pure pursuit cannot turn on the spot, so pure-rotation segments are not
    followed. There is no angular feedforward (``omega_ff = 0``); ``v_ff = v_r``.

    The progress index is the only state; it is reset by :meth:`reset` and when a different
    trajectory object is passed.
    """

    lookahead: float = 0.3
    search_distance: float = 1.0
    kind = "pure_pursuit"
    _index: int = field(default=0, init=False, repr=False)
    _reference: Trajectory | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        checks.positive_fields(self, "", lookahead="m", search_distance="m")

    def compute(
        self, t: float, pose: tuple[float, float, float], reference: Trajectory
    ) -> ControlOutput:
        """The inputs (v, omega) at time ``t`` [s] for the robot at ``pose`` [m, m, rad]."""
        x, y, theta = check_pose(pose)
        t = check_time(t, "control time")
        if reference is not self._reference:
            self.reset()
            self._reference = reference
        s = reference.s
        # nearest sample within the search window ahead of the progress point
        start = self._index
        stop = int(np.searchsorted(s, s[start] + self.search_distance, side="right"))
        d2 = (reference.x[start:stop] - x) ** 2 + (reference.y[start:stop] - y) ** 2
        self._index = start + int(np.argmin(d2))
        # goal point one lookahead further along the path
        s_goal = s[self._index] + self.lookahead
        x_goal = float(np.interp(s_goal, s, reference.x))
        y_goal = float(np.interp(s_goal, s, reference.y))
        c, si = math.cos(theta), math.sin(theta)
        gx = c * (x_goal - x) + si * (y_goal - y)
        gy = -si * (x_goal - x) + c * (y_goal - y)
        dist2 = gx * gx + gy * gy
        kappa = 2.0 * gy / dist2 if dist2 > 0.0 else 0.0
        ref = reference.at(t)
        e1, e2, e3 = tracking_error((x, y, theta), ref.x, ref.y, ref.theta)
        return ControlOutput(
            v=ref.v, omega=ref.v * kappa, v_ff=ref.v, omega_ff=0.0, e1=e1, e2=e2, e3=e3, ref=ref
        )

    def reset(self) -> None:
        """Return the progress point to the start of the path."""
        self._index = 0
        self._reference = None
