"""The physics-only floor: what PyBullet alone costs per step for the plants' robot.

Benchmarks compare the plants and the full loop against it ("<= 1.25x the physics-only
floor"): the same robot and physics rate, constant torques, no motor model, no ECUs, one torque
command, one ``stepSimulation`` and one joint-state read per step.

With the default zero torques the robot stands on its contacts. The cost of a step depends on
the contact state, because the solver stops once it has converged: on this robot driving an arc
costs 10-25 % more than standing or driving straight. Passing the torques a run applied, step by
step, gives the floor of that run's motion (``benchmarks/bench_loop.py`` prints both). A
non-zero constant torque accelerates the robot without bound (no back-EMF here), and the wheels
end up spinning: keep those runs short. Started from the run's initial pose, the floor drives the
run's own path (to the bit: :class:`FloorRun` has the final pose to check it); from
another pose the same torques drive another path, whose contacts cost another amount.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import NamedTuple, cast

from hil.world.bullet import pybullet as p
from hil.world.params import RobotParams
from hil.world.robot_body import create_world


class FloorRun(NamedTuple):
    """What :func:`physics_floor` measured, and where the robot ended."""

    seconds: float
    """Wall time of the steps [s]."""
    pose: tuple[float, float, float]
    """(x, y, theta) of the axle midpoint after the last step [m, m, rad], world frame, as a
    plant's ``pose()`` gives it."""


def physics_floor(
    params: RobotParams,
    dt: float,
    steps: int,
    torques: tuple[float, float] | Sequence[tuple[float, float]] = (0.0, 0.0),
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> FloorRun:
    """Wall time of ``steps`` bare physics steps (building the world not included).

    Parameters
    ----------
    params : RobotParams
        The robot, as the plants build it.
    dt : float [s]
        Physics period.
    steps : int
        Number of steps timed.
    torques : tuple (2,) or sequence of ``steps`` tuples (2,) [N m]
        (left, right) wheel torques commanded every step: one constant pair, or one pair per
        step (the same loop runs either way).
    initial_pose : tuple (3,) [m, m, rad]
        (x, y, theta) of the axle midpoint the robot settles at before the first step, world
        frame: a run's ``robot.initial_pose`` for the floor of its motion.
    """
    if len(torques) == 2 and not isinstance(torques[0], Sequence):
        torques = [cast(tuple[float, float], tuple(torques))] * steps
    if len(torques) != steps:
        raise ValueError(f"physics_floor: {len(torques)} torque pairs for {steps} steps")
    world = create_world(params, dt, initial_pose)
    body, wheels, client = world.body, list(world.wheels), world.client
    try:
        start = time.perf_counter()
        for forces in torques:
            p.setJointMotorControlArray(
                body, wheels, p.TORQUE_CONTROL, forces=forces, physicsClientId=client
            )
            p.stepSimulation(physicsClientId=client)
            p.getJointStates(body, wheels, physicsClientId=client)
        return FloorRun(time.perf_counter() - start, world.axle_pose())
    finally:
        p.disconnect(physicsClientId=client)
