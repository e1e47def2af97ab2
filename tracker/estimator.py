"""The pose estimator interface and the machinery every kind shares.

An estimator tracks the robot's pose (x [m], y [m], theta [rad], world frame) from wheel
odometry and pose measurements:

- ``reset(t, pose, cov=None)`` starts it at ``pose`` at time ``t`` [s];
- ``predict_odometry(t, d_phi_left, d_phi_right)`` adds the wheel rotation increments [rad]
  since the previous call (or the reset), ending at time ``t`` [s] (strictly increasing);
- ``update_pose(t_meas, z)`` fuses a pose measurement stamped ``t_meas`` [s] and returns an
  :class:`UpdateOutcome`;
- ``pose``, ``covariance``, the counters ``applied``, ``rejected``, ``late``,
  ``reinitialised`` and ``measurement_timed_out(t)`` report its state.

Until the first ``reset`` an estimator stands at the origin at t = 0 s.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from enum import StrEnum
from typing import Protocol

import numpy as np

from hil import checks
from tracker import mat3
from tracker.errors import TrackerInputError
from tracker.frames import check_pose, check_time, wrap_angle


class UpdateOutcome(StrEnum):
    """What became of a pose measurement."""

    APPLIED = "applied"
    """Fused into the estimate."""
    REJECTED = "rejected"
    """Failed the Mahalanobis gate (an outlier); the estimate is unchanged."""
    LATE = "late"
    """Stamped before the late-measurement horizon (or before the last reset); dropped."""
    REINITIALISED = "reinitialised"
    """The estimate restarted at this measurement after too many consecutive rejections."""


class Estimator(Protocol):
    """A pose estimator (see the module docstring)."""

    kind: str
    applied: int
    rejected: int
    late: int
    reinitialised: int

    def reset(
        self, t: float, pose: tuple[float, float, float], cov: np.ndarray | None = None
    ) -> None: ...

    def predict_odometry(self, t: float, d_phi_left: float, d_phi_right: float) -> None: ...

    def update_pose(
        self,
        t_meas: float,
        z: tuple[float, float, float],
        sigma_xy: float | None = None,
        sigma_theta: float | None = None,
    ) -> UpdateOutcome: ...

    @property
    def pose(self) -> tuple[float, float, float]: ...

    @property
    def covariance(self) -> np.ndarray: ...

    @property
    def time(self) -> float: ...

    def measurement_timed_out(self, t: float) -> bool: ...


class EstimatorBase(ABC):
    """Parameters, time keeping, counters and the measurement timeout shared by every kind.

    Parameters
    ----------
    track_width : float [m]
        Distance L between the wheels (> 0).
    wheel_radius : float [m]
        Wheel radius r (> 0).
    sigma_xy : float [m]
        Default standard deviation of a measured x and y (> 0).
    sigma_theta : float [rad]
        Default standard deviation of a measured heading (> 0).
    timeout : float [s]
        ``measurement_timed_out(t)`` is true once no measurement stamped later than
        ``t - timeout`` was applied (> 0).
    """

    kind = ""

    def __init__(
        self,
        track_width: float,
        wheel_radius: float,
        sigma_xy: float = 0.01,
        sigma_theta: float = 0.02,
        timeout: float = 0.5,
    ) -> None:
        self.track_width = checks.positive("track_width", track_width, "m")
        self.wheel_radius = checks.positive("wheel_radius", wheel_radius, "m")
        self.sigma_xy = checks.positive("sigma_xy", sigma_xy, "m")
        self.sigma_theta = checks.positive("sigma_theta", sigma_theta, "rad")
        self.timeout = checks.positive("timeout", timeout, "s")
        # the default measurement covariance (an immutable Mat3, shared)
        self._R = mat3.diagonal(self.sigma_xy**2, self.sigma_xy**2, self.sigma_theta**2)
        self.reset(0.0, (0.0, 0.0, 0.0))

    # -- lifecycle -------------------------------------------------------------------------

    def reset(
        self, t: float, pose: tuple[float, float, float], cov: np.ndarray | None = None
    ) -> None:
        """Start at ``pose`` (x [m], y [m], theta [rad]) at time ``t`` [s].

        ``cov`` (3, 3) defaults to the measurement covariance diag(sigma_xy^2, sigma_xy^2,
        sigma_theta^2), as when starting from a measurement. The counters restart at zero.
        """
        t = check_time(t, "reset time")
        x, y, theta = check_pose(pose, "initial pose")
        P = self._R if cov is None else mat3.from_array(_covariance(cov))
        self._t = t
        self._t_measured = t
        self.applied = self.rejected = self.late = self.reinitialised = 0
        self._restart((x, y, wrap_angle(theta)), P)

    def _restart(self, x: mat3.Vec3, P: mat3.Mat3) -> None:
        """Set the state and covariance (as :mod:`tracker.mat3` tuples) after a reset."""
        self._x = x
        self._P = P

    @abstractmethod
    def predict_odometry(self, t: float, d_phi_left: float, d_phi_right: float) -> None:
        """Account for the wheel rotation increments [rad] since the previous call, ending at
        ``t`` [s]."""

    @abstractmethod
    def update_pose(
        self,
        t_meas: float,
        z: tuple[float, float, float],
        sigma_xy: float | None = None,
        sigma_theta: float | None = None,
    ) -> UpdateOutcome:
        """Fuse the pose ``z`` (x [m], y [m], theta [rad]) measured at ``t_meas`` [s];
        ``sigma_xy`` [m] and ``sigma_theta`` [rad] override the default noise for it."""

    # -- inputs ----------------------------------------------------------------------------

    def _wheel_travel(self, t: float, d_phi_left: float, d_phi_right: float) -> tuple[float, float]:
        """Validate an odometry input; the rims' travel (ds_l, ds_r) [m]."""
        t = check_time(t, "odometry time")
        if not t > self._t:
            raise TrackerInputError(f"odometry time must increase: got t = {t} s after {self._t} s")
        if not (math.isfinite(d_phi_left) and math.isfinite(d_phi_right)):
            raise TrackerInputError(
                f"wheel increments must be finite [rad], got {d_phi_left!r}, {d_phi_right!r}"
            )
        return self.wheel_radius * d_phi_left, self.wheel_radius * d_phi_right

    def measurement_covariance(
        self, sigma_xy: float | None = None, sigma_theta: float | None = None
    ) -> np.ndarray:
        """R (3, 3) [m^2, m^2, rad^2] for a measurement, defaults from the parameters."""
        return mat3.to_array(self._measurement_covariance(sigma_xy, sigma_theta))

    def _measurement_covariance(
        self, sigma_xy: float | None = None, sigma_theta: float | None = None
    ) -> mat3.Mat3:
        """R as a :mod:`tracker.mat3` matrix."""
        if sigma_xy is None and sigma_theta is None:
            return self._R
        s_xy = self.sigma_xy if sigma_xy is None else checks.positive("sigma_xy", sigma_xy, "m")
        s_th = (
            self.sigma_theta
            if sigma_theta is None
            else checks.positive("sigma_theta", sigma_theta, "rad")
        )
        return mat3.diagonal(s_xy * s_xy, s_xy * s_xy, s_th * s_th)

    # -- queries ---------------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """Estimated (x [m], y [m], theta [rad]), theta in (-pi, pi]."""
        return self._x

    @property
    def covariance(self) -> np.ndarray:
        """Covariance (3, 3) [m^2, m^2, rad^2] of the estimate (a new array)."""
        return mat3.to_array(self._P)

    @property
    def time(self) -> float:
        """Time [s] the estimate refers to: the end of the last odometry increment."""
        return self._t

    def measurement_timed_out(self, t: float) -> bool:
        """True when no measurement stamped within ``timeout`` before ``t`` [s] was applied."""
        return t - self._t_measured > self.timeout


def _covariance(cov: np.ndarray) -> np.ndarray:
    P = np.array(cov, dtype=float)
    if P.shape != (3, 3) or not np.all(np.isfinite(P)):
        raise TrackerInputError(f"covariance must be a finite (3, 3) array, got shape {P.shape}")
    if not np.allclose(P, P.T) or np.any(np.linalg.eigvalsh(P) <= 0.0):
        raise TrackerInputError("covariance must be symmetric positive definite")
    return P
