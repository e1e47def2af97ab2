"""The gain variants of the paper's feedback law (11), selectable by name.

Every variant maps the feedforward inputs (u_r1 [m/s], u_r2 [rad/s]) to the gains
(k1 [1/s], k2 [1/(m s)], k3 [1/s]) of

    v1 = -k1 e1,   v2 = -sign(u_r1) k2 e2 - k3 e3                          (11)

so one control law serves all three. With k1 = k3 = 2 zeta omega_n and
k2 |u_r1| = omega_n^2 - u_r2^2 the linearised closed loop (9) + (11) has the characteristic
polynomial (12) and the poles (17); the ``scheduled`` and ``constant_poles`` variants differ only
in where omega_n comes from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Protocol

from hil import checks


class GainSchedule(Protocol):
    """Gains (k1, k2, k3) of law (11) as a function of the feedforward (u_r1, u_r2)."""

    name: str

    def __call__(self, u_r1: float, u_r2: float) -> tuple[float, float, float]: ...


@dataclass(frozen=True)
class ScheduledGains:
    """Gain scheduling (18)-(19), the default: the poles (17) follow omega_n(t).

    Parameters
    ----------
    zeta : float
        Damping ratio in (0, 1).
    g : float [1/m^2]
        Weight of the tangential speed in omega_n(t)^2 = u_r2^2 + g u_r1^2 (> 0). The default 40
        keeps omega_n(t) within [1.08, 2.07] rad/s on the paper's figure eight (|u_r1| in
        [0.10, 0.33] m/s), around the paper's omega_n = 2: the robot settles to the 100 Hz
        hold's error floor (0.5 mm) within 10 s from 10 cm and 1.1 rad off, with at most
        4.1 rad/s of angular speed at the start. Larger g is stiffer and jerkier.
    """

    zeta: float = 0.6
    g: float = 40.0
    name = "scheduled"

    def __post_init__(self) -> None:
        checks.damping("zeta", self.zeta)
        checks.positive("g", self.g, "1/m^2")

    def __call__(self, u_r1: float, u_r2: float) -> tuple[float, float, float]:
        omega_n = math.sqrt(u_r2 * u_r2 + self.g * u_r1 * u_r1)  # (18)
        k13 = 2.0 * self.zeta * omega_n  # (19): k1 = k3
        k2 = self.g * abs(u_r1)  # (19)
        return k13, k2, k13


@dataclass(frozen=True)
class ConstantPoleGains:
    """Constant poles (15)-(16): the linearised closed loop has the poles (17) at ``omega_n``.

    Parameters
    ----------
    zeta : float
        Damping ratio in (0, 1).
    omega_n : float [rad/s]
        Characteristic frequency (> 0); the paper asks for omega_n >= max |u_r2|.
    u_r1_min : float [m/s]
        Guard of (16) as |u_r1| -> 0 (> 0). Below this speed the divisor of (16) is held at
        ``u_r1_min``, so the lateral stiffness k2 |u_r1| fades linearly to zero with the speed
        instead of k2 growing without bound; the poles are then no longer (17) (at rest the robot
        cannot be steered sideways anyway). Where |u_r2| > omega_n the numerator of (16) would be
        negative (a destabilising k2): it is clamped to zero.
    """

    zeta: float = 0.6
    omega_n: float = 2.0
    u_r1_min: float = 0.05
    name = "constant_poles"

    def __post_init__(self) -> None:
        checks.damping("zeta", self.zeta)
        checks.positive_fields(self, "", omega_n="rad/s", u_r1_min="m/s")

    def __call__(self, u_r1: float, u_r2: float) -> tuple[float, float, float]:
        k13 = 2.0 * self.zeta * self.omega_n  # (15)
        stiffness = max(self.omega_n * self.omega_n - u_r2 * u_r2, 0.0)
        k2 = stiffness / max(abs(u_r1), self.u_r1_min)  # (16), guarded
        return k13, k2, k13


@dataclass(frozen=True)
class LyapunovGains:
    """The Lyapunov-stable variant (20): constant k1, k3 and k2 = k2_bar |u_r1|.

    With these, -sign(u_r1) k2 e2 = -k2_bar u_r1 e2, which is (20), and the function (24)
    V = k2_bar / 2 (e1^2 + e2^2) + e3^2 / 2 does not increase (25).

    Parameters
    ----------
    k1 : float [1/s]
        Gain on the longitudinal error e1 (> 0).
    k2_bar : float [1/m^2]
        Lateral gain (> 0); k2_bar u_r1 e2 is an angular speed.
    k3 : float [1/s]
        Gain on the heading error e3 (> 0).

    The defaults match the scheduled variant's gains at the figure eight's mean speed
    (k1 = k3 = 2 zeta omega_n with zeta = 0.6, omega_n = 2 rad/s; k2_bar = g = 40 1/m^2).
    """

    k1: float = 2.4
    k2_bar: float = 40.0
    k3: float = 2.4
    name = "lyapunov"

    def __post_init__(self) -> None:
        checks.positive_fields(self, "", k1="1/s", k2_bar="1/m^2", k3="1/s")

    def __call__(self, u_r1: float, u_r2: float) -> tuple[float, float, float]:
        return self.k1, self.k2_bar * abs(u_r1), self.k3  # (20)


#: The gain variants by name, as ``controller.gains`` selects them.
GAIN_VARIANTS: dict[str, type[ScheduledGains | ConstantPoleGains | LyapunovGains]] = {
    cls.name: cls for cls in (ScheduledGains, ConstantPoleGains, LyapunovGains)
}


def gain_parameters(variant: str) -> tuple[str, ...]:
    """The parameter names of gain variant ``variant``."""
    return tuple(f.name for f in fields(GAIN_VARIANTS[variant]))
