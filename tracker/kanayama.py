"""Baseline: Kanayama's tracking law (Kanayama, Kimura, Miyazaki, Noguchi, ICRA 1990).

    v     = v_r cos e3 + k_x e1
    omega = omega_r + v_r k_y e2 + |v_r| k_theta sin e3

with the error (e1, e2, e3) of the paper's eq. (5). The original uses v_r k_theta sin e3,
which assumes v_r > 0; with |v_r| the Lyapunov function
V = (e1^2 + e2^2) / 2 + (1 - cos e3) / k_y has dV/dt = -k_x e1^2 - |v_r| k_theta sin^2 e3 / k_y
in both driving directions. Its heading gain vanishes with v_r, so on a pure rotation segment
only the feedforward omega_r acts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hil import checks
from planner.trajectory import Trajectory
from tracker.control import ControlOutput
from tracker.frames import check_pose, check_time, tracking_error


@dataclass
class KanayamaController:
    """Kanayama's law (see the module docstring).

    Parameters
    ----------
    k_x : float [1/s]
        Longitudinal gain (> 0).
    k_y : float [1/m^2]
        Lateral gain (> 0).
    k_theta : float [1/m]
        Heading gain (> 0). The defaults are Kanayama's (10 1/s, 6.4e-3 1/cm^2, 0.16 1/cm in
        SI), critically damped (k_y = k_theta^2 / 4) about a straight line.
    """

    k_x: float = 10.0
    k_y: float = 64.0
    k_theta: float = 16.0
    kind = "kanayama"

    def __post_init__(self) -> None:
        checks.positive_fields(self, "", k_x="1/s", k_y="1/m^2", k_theta="1/m")

    def compute(
        self, t: float, pose: tuple[float, float, float], reference: Trajectory
    ) -> ControlOutput:
        """The inputs (v, omega) at time ``t`` [s] for the robot at ``pose`` [m, m, rad]."""
        pose = check_pose(pose)
        ref = reference.at(check_time(t, "control time"))
        e1, e2, e3 = tracking_error(pose, ref.x, ref.y, ref.theta)
        v_ff = ref.v * math.cos(e3)
        omega_fb = ref.v * self.k_y * e2 + abs(ref.v) * self.k_theta * math.sin(e3)
        return ControlOutput(
            v=v_ff + self.k_x * e1,
            omega=ref.omega + omega_fb,
            v_ff=v_ff,
            omega_ff=ref.omega,
            e1=e1,
            e2=e2,
            e3=e3,
            ref=ref,
        )

    def reset(self) -> None:
        """Nothing to forget: the law is static."""
