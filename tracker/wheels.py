"""Unicycle inputs to wheel angular speeds (paper sec. II), with curvature-preserving limits."""

from __future__ import annotations

import math
from typing import NamedTuple

from hil import checks
from tracker.errors import TrackerInputError


class WheelSetpoints(NamedTuple):
    """Wheel angular speed setpoints.

    Attributes
    ----------
    left, right : float [rad/s]
        Positive turns the wheel so that the robot moves forwards.
    saturated : bool
        True when both were scaled down to keep the faster wheel at its limit.
    """

    left: float
    right: float
    saturated: bool


def wheel_setpoints(
    v: float, omega: float, track_width: float, wheel_radius: float, wheel_speed_max: float
) -> WheelSetpoints:
    """Wheel angular speeds for the unicycle inputs (v, omega).

    Parameters
    ----------
    v : float [m/s]
        Tangential speed of the robot's centre.
    omega : float [rad/s]
        Angular speed.
    track_width : float [m]
        Distance L between the wheels' contact points (> 0).
    wheel_radius : float [m]
        Wheel radius r (> 0).
    wheel_speed_max : float [rad/s]
        Largest allowed |wheel angular speed| (> 0).

    Returns
    -------
    WheelSetpoints
        v_R = v + omega L / 2 and v_L = v - omega L / 2 (rim speeds, sec. II) divided by r.
        If either exceeds ``wheel_speed_max`` both are scaled by the same factor (beyond the
        paper), which keeps the commanded curvature omega / v, and thus the path, while
        slowing down along it.
    """
    checks.positive("track_width", track_width, "m")
    checks.positive("wheel_radius", wheel_radius, "m")
    checks.positive("wheel_speed_max", wheel_speed_max, "rad/s")
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise TrackerInputError(
            f"wheel setpoints need finite v [m/s] and omega [rad/s], got {v!r}, {omega!r}"
        )
    half = 0.5 * omega * track_width
    right = (v + half) / wheel_radius  # v_R = v + omega L / 2
    left = (v - half) / wheel_radius  # v_L = v - omega L / 2
    fastest = max(abs(left), abs(right))
    if fastest <= wheel_speed_max:
        return WheelSetpoints(left, right, False)
    scale = wheel_speed_max / fastest
    return WheelSetpoints(left * scale, right * scale, True)
