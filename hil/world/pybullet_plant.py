"""The PyBullet plant: a rigid-body diff-drive robot driven by two DC motors, read by encoders.

Each :meth:`PyBulletPlant.step` reads nothing new from PyBullet before it acts: it computes
both motor torques from the held voltages and the wheel speeds read at the end of the previous
step (back-EMF), issues ONE ``setJointMotorControlArray(TORQUE_CONTROL)``, ONE
``stepSimulation`` and ONE ``getJointStates``. PyBullet sums the torque commands issued between
two steps, so one command per step is what makes the applied torque the computed one.
"""

from __future__ import annotations

import numpy as np

from hil.world import world_pool
from hil.world.bullet import pybullet as p
from hil.world.dc_motor import DcMotor
from hil.world.params import PlantParams
from hil.world.plant_base import PlantBase
from hil.world.plant_faults import PlantFaults, encoder_glitches


class PyBulletPlant(PlantBase):
    """A PyBullet robot in a DIRECT client of its own while it lives (a
    :class:`~hil.world.plant.Plant`): a settled world of the same parameters that an earlier
    plant of the process released (:mod:`hil.world.world_pool`), else one built anew.

    Parameters
    ----------
    params : PlantParams
        Robot bodies, motors and encoders; ``noise_period`` sets the hold time of the input
        noise (``lag_tau`` is not used: the wheels follow the motors' physics).
    dt : float [s]
        Physics period.
    initial_pose : tuple (3,) [m, m, rad]
        (x, y, theta) of the axle midpoint at t = 0, world frame. The robot settles on the
        floor there before t = 0 (see ``RobotParams.settle_time``).
    sigma_wheel : float [rad/s]
        Input noise on the wheel speeds, realised as a voltage disturbance of standard deviation
        ``sigma_wheel * k_e * G`` on each motor (the voltage that moves the no-load speed by
        ``sigma_wheel``), held for ``noise_period``; added before the driver clips to the
        supply. 0 for none.
    rng : numpy.random.Generator or None
        Source of the input noise; needed when ``sigma_wheel > 0``.
    faults : PlantFaults or None
        A slip patch on the floor, a motor voltage drop, glitching encoders
        (:mod:`hil.world.plant_faults`); None for none.
    fault_rng : numpy.random.Generator or None
        Source of the encoder glitches; needed when they are on.

    Notes
    -----
    :meth:`motor_currents` are the armature currents computed for the last step (0 before the
    first). :meth:`encoder_ticks`, :meth:`wheel_speeds` and :meth:`wheel_angles` are the joint
    state read after the last step. Zero volts is a short-circuited armature: the back-EMF
    brakes the wheels. A voltage drop lowers each wheel's
    :class:`~hil.world.dc_motor.DcMotor` supply limit from the first step that starts at or
    after its time.
    """

    def __init__(
        self,
        params: PlantParams,
        dt: float = 1.0 / 1024.0,
        initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        sigma_wheel: float = 0.0,
        rng: np.random.Generator | None = None,
        faults: PlantFaults | None = None,
        fault_rng: np.random.Generator | None = None,
    ) -> None:
        super().__init__(params, dt, initial_pose, sigma_wheel, rng, faults, fault_rng)
        self._motors = (DcMotor(params.motor), DcMotor(params.motor))
        self._slip_steps = 0
        self._voltage: tuple[float | None, float | None] = (0.0, 0.0)
        self._currents = (0.0, 0.0)
        world = world_pool.acquire(
            params.robot, self._dt, self._initial_pose, self._faults.slip_patch
        )
        self._world = world
        self._client = world.client
        self._patch = world.patch
        self._body = world.body
        self._wheels = list(world.wheels)
        self._connected = True
        self._stepping = False

    # -- WheelHardware ------------------------------------------------------------------------

    def motor_currents(self) -> tuple[float, float]:
        """(left, right) armature currents during the last step [A]."""
        return self._currents

    def actuate(
        self, voltage: tuple[float | None, float | None], setpoint: tuple[float, float]
    ) -> None:
        """Hold (left, right) motor ``voltage`` [V] until the next call (None: the driver is
        off, the wheel coasts); ``setpoint`` is ignored."""
        left, right = voltage
        self._voltage = (
            None if left is None else float(left),
            None if right is None else float(right),
        )

    # -- Plant --------------------------------------------------------------------------------

    def step(self) -> None:
        """Advance the physics by one period ``dt``."""
        drop = self._due_voltage_drop()
        if drop is not None:
            for motor in self._motors:
                motor.voltage_max = min(motor.voltage_max, drop.voltage_max)
        v_left, v_right = self._voltage
        if self._noise is not None:
            n_left, n_right = self._noise.at_step(self._steps)
            if v_left is not None:
                v_left += n_left * self._volts_per_speed
            if v_right is not None:
                v_right += n_right * self._volts_per_speed
        w_left, w_right = self._speeds
        i_left, tau_left = self._motors[0].drive(v_left, w_left)
        i_right, tau_right = self._motors[1].drive(v_right, w_right)
        self._currents = (i_left, i_right)
        client = self._client
        self._stepping = True  # until the step is whole: a world left mid-step is not reused
        p.setJointMotorControlArray(
            self._body,
            self._wheels,
            p.TORQUE_CONTROL,
            forces=(tau_left, tau_right),
            physicsClientId=client,
        )
        p.stepSimulation(physicsClientId=client)
        self._stepping = False
        left, right = p.getJointStates(self._body, self._wheels, physicsClientId=client)
        self._angles = (left[0], right[0])
        self._speeds = (left[1], right[1])
        self._steps += 1
        if self._patch is not None:
            contacts = p.getContactPoints(self._patch, self._body, physicsClientId=client)
            self._slip_steps += any(c[4] in self._wheels and c[9] > 0.0 for c in contacts)

    def pose(self) -> tuple[float, float, float]:
        """True (x, y, theta) of the axle midpoint [m, m, rad], world frame, theta in (-pi, pi]."""
        return self._world.axle_pose()

    def fault_counts(self) -> dict[str, int]:
        """Faults that struck so far: encoder jumps, steps with a wheel on the slip patch,
        voltage drops applied."""
        return {
            "encoder_glitches": encoder_glitches(self._encoders),
            "slip_patch_steps": self._slip_steps,
            "motor_voltage_drops": self._voltage_drops,
        }

    def close(self) -> None:
        """Give the world back to :mod:`~hil.world.world_pool` for the next plant of the same
        parameters (disconnected when a step was left unfinished); idempotent."""
        if self._connected:
            self._connected = False
            if self._stepping:
                world_pool.discard(self._world)
            else:
                world_pool.release(self._world)
