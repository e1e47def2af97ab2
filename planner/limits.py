"""Motion limits: the acceleration ellipse (paper sec. VI) plus top speed and wheel rim speed."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from hil.errors import PlanningError


@dataclass(frozen=True)
class Limits:
    """Bounds a planned speed profile must respect (SI units).

    Parameters
    ----------
    a_tang_max : float [m/s^2]
        Tangential acceleration bound, the ellipse's semi-axis along the path (eq. 28-29).
    a_rad_max : float [m/s^2]
        Radial (centripetal) acceleration bound ``v^2 |kappa|``, the other semi-axis.
    v_max : float [m/s]
        Top speed of the geometric centre; ``inf`` for none (the paper has none).
    track_width : float [m]
        Distance L between the wheels, used by the rim-speed limit; 0 disables it.
    v_wheel_max : float [m/s]
        Bound on both wheels' rim speeds ``|v| (1 + |kappa| L / 2)`` (eq. 1); ``inf`` for none.

    The defaults are the paper's measured ellipse (2 and 4 m/s^2) with no speed limits.
    """

    a_tang_max: float = 2.0
    a_rad_max: float = 4.0
    v_max: float = math.inf
    track_width: float = 0.0
    v_wheel_max: float = math.inf

    def __post_init__(self) -> None:
        for name, unit in (("a_tang_max", "m/s^2"), ("a_rad_max", "m/s^2")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise PlanningError(f"{name} must be a finite number > 0 {unit}, got {value}")
        for name in ("v_max", "v_wheel_max"):
            value = getattr(self, name)
            if not value > 0.0:
                raise PlanningError(f"{name} must be > 0 m/s (inf for no limit), got {value}")
        if not (math.isfinite(self.track_width) and self.track_width >= 0.0):
            raise PlanningError(
                f"track_width must be a finite number >= 0 m, got {self.track_width}"
            )

    def speed_cap(self, kappa: np.ndarray) -> np.ndarray:
        """The largest speed squared each sample allows on its own [m^2/s^2].

        Parameters
        ----------
        kappa : ndarray (n,) [1/m]
            Path curvature at the samples.

        Returns
        -------
        ndarray (n,)
            ``min(v_max^2, a_rad_max / |kappa|, (v_wheel_max / (1 + |kappa| L / 2))^2)``,
            ``inf`` where nothing bounds the speed (a straight sample with no speed limits).
        """
        k = np.abs(np.asarray(kappa, dtype=float))
        with np.errstate(divide="ignore"):
            radial = self.a_rad_max / k  # v^2 |kappa| <= a_rad_max (28)
        if math.isfinite(self.v_wheel_max):
            rim = (self.v_wheel_max / (1.0 + 0.5 * self.track_width * k)) ** 2  # v_R, v_L of (1)
            radial = np.minimum(radial, rim)
        return np.minimum(radial, self.v_max**2)

    def as_dict(self) -> dict[str, float | None]:
        """The limits keyed by field name, ``None`` for an absent (infinite) limit (for JSON)."""
        return {
            name: (None if math.isinf(value) else value) for name, value in asdict(self).items()
        }
