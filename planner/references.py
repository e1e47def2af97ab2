"""Built-in analytic references for tracking tests, and the feedforward of eqs. (2)-(4).

Every builder returns a :class:`~planner.trajectory.Trajectory` sampled at ``rate_hz``;
positions in metres, times in seconds, angles in radians, world frame.
"""

from __future__ import annotations

import math

import numpy as np

from hil.errors import PlanningError
from planner.trajectory import Trajectory

DEFAULT_RATE_HZ = 200.0


def from_derivatives(
    t: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    ddx: np.ndarray,
    ddy: np.ndarray,
    reverse: bool = False,
) -> Trajectory:
    """Feedforward from a twice differentiable reference x_r(t), y_r(t) (eqs. 2-4).

    Parameters
    ----------
    t : ndarray (n,) [s]
    x, y : ndarray (n,) [m]
    dx, dy : ndarray (n,) [m/s]
        First time derivatives; their norm must not vanish (use an explicit rotation
        segment where the robot turns on the spot).
    ddx, ddy : ndarray (n,) [m/s^2]
        Second time derivatives.
    reverse : bool
        Drive backwards (k = 1 in eq. 3).
    """
    speed2 = dx * dx + dy * dy
    if np.any(speed2 <= 1e-18):
        raise PlanningError(
            "the reference stops (|dr/dt| = 0): its heading is undefined there (eq. 3); "
            "give the heading explicitly with a rotation segment"
        )
    speed = np.sqrt(speed2)
    sign = -1.0 if reverse else 1.0
    v = sign * speed  # (2)
    theta = np.unwrap(np.arctan2(dy, dx)) + (math.pi if reverse else 0.0)  # (3)
    omega = (dx * ddy - dy * ddx) / speed2  # (4)
    a_tang = sign * (dx * ddx + dy * ddy) / speed  # d|v|/dt, signed like v
    kappa = omega / v
    ds = np.diff(t) * 0.5 * (speed[1:] + speed[:-1])
    s = np.concatenate(([0.0], np.cumsum(ds)))
    return Trajectory(
        t=t, s=s, x=x, y=y, theta=theta, v=v, omega=omega, a_tang=a_tang, kappa=kappa,
        reverse=reverse,
    )  # fmt: skip


def _times(duration: float, rate_hz: float) -> np.ndarray:
    if not duration > 0.0:
        raise PlanningError(f"reference duration must be > 0 s, got {duration}")
    if not rate_hz > 0.0:
        raise PlanningError(f"reference sample rate must be > 0 Hz, got {rate_hz}")
    n = math.ceil(duration * rate_hz - 1e-9)
    return np.linspace(0.0, duration, n + 1)


def figure8(
    cx: float = 1.1,
    cy: float = 0.9,
    a: float = 0.7,
    period: float = 30.0,
    duration: float | None = None,
    reverse: bool = False,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> Trajectory:
    """The paper's figure eight: x = cx + a sin(2 pi t / T), y = cy + a sin(4 pi t / T).

    ``duration`` defaults to one period ``T`` [s].
    """
    if not period > 0.0:
        raise PlanningError(f"figure8 period must be > 0 s, got {period}")
    t = _times(period if duration is None else duration, rate_hz)
    w = 2.0 * math.pi / period
    return from_derivatives(
        t,
        cx + a * np.sin(w * t),
        cy + a * np.sin(2 * w * t),
        a * w * np.cos(w * t),
        2 * a * w * np.cos(2 * w * t),
        -a * w * w * np.sin(w * t),
        -4 * a * w * w * np.sin(2 * w * t),
        reverse=reverse,
    )


def circle(
    cx: float = 1.0,
    cy: float = 1.0,
    radius: float = 0.5,
    speed: float = 0.3,
    duration: float | None = None,
    start_angle: float = -math.pi / 2,
    reverse: bool = False,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> Trajectory:
    """A counter-clockwise circle of ``radius`` [m] at constant ``speed`` [m/s].

    Starts at polar angle ``start_angle`` [rad] about the centre; ``duration`` defaults to
    one lap.
    """
    if not radius > 0.0 or not speed > 0.0:
        raise PlanningError(f"circle needs radius > 0 m and speed > 0 m/s, got {radius}, {speed}")
    w = speed / radius
    t = _times(2 * math.pi / w if duration is None else duration, rate_hz)
    phi = start_angle + w * t
    return from_derivatives(
        t,
        cx + radius * np.cos(phi),
        cy + radius * np.sin(phi),
        -speed * np.sin(phi),
        speed * np.cos(phi),
        -speed * w * np.cos(phi),
        -speed * w * np.sin(phi),
        reverse=reverse,
    )


def line(
    x0: float = 0.0,
    y0: float = 0.0,
    heading: float = 0.0,
    length: float = 3.0,
    speed: float = 0.3,
    reverse: bool = False,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> Trajectory:
    """A straight line from (x0, y0) along ``heading`` [rad] at constant ``speed`` [m/s]."""
    if not length > 0.0 or not speed > 0.0:
        raise PlanningError(f"line needs length > 0 m and speed > 0 m/s, got {length}, {speed}")
    t = _times(length / speed, rate_hz)
    c, s = math.cos(heading), math.sin(heading)
    zeros = np.zeros_like(t)
    return from_derivatives(
        t, x0 + c * speed * t, y0 + s * speed * t, c * speed + zeros, s * speed + zeros,
        zeros, zeros, reverse=reverse,
    )  # fmt: skip


def from_timed_points(
    t: np.ndarray, x: np.ndarray, y: np.ndarray, reverse: bool = False
) -> Trajectory:
    """The reference through time-stamped points, eqs. (2)-(4) on C2 cubic splines x(t), y(t).

    Parameters
    ----------
    t : ndarray (n,) [s]
        Strictly increasing times, n >= 2.
    x, y : ndarray (n,) [m]
        Positions at those times; the splines (not-a-knot ends) give the velocities and
        accelerations at the same times, so the reference must not stop (eq. 3), nor turn
        back between two points (PlanningError).
    reverse : bool
        Drive backwards (k = 1 in eq. 3).
    """
    from scipy.interpolate import CubicSpline

    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise PlanningError(f"timed points need a 1-D array of n >= 2 times [s], got {t.shape}")
    back = np.nonzero(np.diff(t) <= 0.0)[0]
    if back.size:
        i = int(back[0])
        raise PlanningError(
            f"times must increase strictly [s]: t[{i + 1}] = {t[i + 1]:.6g} "
            f"after t[{i}] = {t[i]:.6g}"
        )
    points = np.column_stack((x, y)).astype(float)
    xy = CubicSpline(t, points, axis=0)
    d1, d2 = xy(t, 1), xy(t, 2)
    # the velocity at each point must lead along both chords it joins: a spline that turns
    # back (sparse points, or points that nearly stop) would reverse the reference's heading
    chords = np.diff(points, axis=0)
    ahead = np.minimum(np.sum(d1[:-1] * chords, axis=1), np.sum(d1[1:] * chords, axis=1))
    back = np.nonzero(ahead < 0.0)[0]
    if back.size:
        i = int(back[0])
        raise PlanningError(
            f"the spline through the timed points turns back between t = {t[i]:.6g} s and "
            f"{t[i + 1]:.6g} s (its velocity there points against the chord): sample the "
            "reference more densely, or give x,y waypoints to be planned"
        )
    return from_derivatives(
        t, np.asarray(x, float), np.asarray(y, float), d1[:, 0], d1[:, 1], d2[:, 0], d2[:, 1],
        reverse=reverse,
    )  # fmt: skip
