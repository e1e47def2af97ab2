"""The PyBullet world of one robot: a floor and a diff-drive multibody built from parameters.

No URDF: the robot is made with ``createCollisionShape`` / ``createMultiBody`` in its own DIRECT
client. The base link's frame is the axle midpoint (the paper's point T, robot frame x forward,
y left, z up); its inertial frame sits at the chassis centre of mass. The two wheels are
revolute links about the robot's y axis, so a positive joint speed drives forward on both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hil.angles import wrap_angle
from hil.world.bullet import pybullet as p
from hil.world.params import RobotParams
from hil.world.plant_faults import PATCH_RAISE, PATCH_THICKNESS, SlipPatch

GRAVITY = 9.81  # [m/s^2]
_LEFT_WHEEL, _RIGHT_WHEEL = 0, 1  # link (and joint) indices, in the order they are created
_MAX_JOINT_SPEED = 1e4  # [rad/s] PyBullet clamps joint speeds to 100 rad/s by default
# Contact solver settings, measured on this robot with the default 50 iterations:
# - pyramid friction (enableConeFriction=0). With Bullet's cone model the solver converges
#   poorly when the friction force is not along a world axis: from rest the wheels slip on the
#   first steps (up to 1.7x the analytic acceleration at 0.1 V at some headings) and equal
#   wheel speeds drift off a straight line by about 1e-2 rad/m. The price: the friction limit
#   holds per world axis (up to sqrt(2) larger on the diagonals), and Bullet ignores spinning
#   friction with this model (turning on the spot meets no tyre scrub).
# - the solver stops iterating once its residual falls below _SOLVER_RESIDUAL. PyBullet's
#   default (1e-7) leaves a robot at rest creeping by about 1 mm/s; 1e-10 brings that below
#   0.01 mm/s for about the same cost per step.
_SOLVER_RESIDUAL = 1e-10


@dataclass(frozen=True)
class RobotBody:
    """Handles of a built world.

    Attributes
    ----------
    client : int
        The PyBullet physics client (one per world); its owner disconnects it (a plant gives it
        to :mod:`hil.world.world_pool`, which keeps it for the next plant or disconnects it).
    body : int
        The robot's multibody id.
    wheels : tuple (2,) of int
        Joint indices of the (left, right) wheels.
    com_offset : tuple (3,) [m]
        Position of the base link's centre of mass in the robot frame. PyBullet reports the
        base pose at the centre of mass, so the axle midpoint is ``pos - R(q) com_offset``.
    patch : int or None
        The slip patch's body id, None without one.
    """

    client: int
    body: int
    wheels: tuple[int, int]
    com_offset: tuple[float, float, float]
    patch: int | None = None

    def axle_pose(self) -> tuple[float, float, float]:
        """(x, y, theta) of the axle midpoint now [m, m, rad], world frame, theta in (-pi, pi]."""
        (px, py, _), (qx, qy, qz, qw) = p.getBasePositionAndOrientation(
            self.body, physicsClientId=self.client
        )
        # PyBullet reports the base's centre of mass: subtract R(q) c, c the CoM offset
        cx, cy, cz = self.com_offset
        # rotation of c by q: c + 2 w (u x c) + 2 u x (u x c), u = (qx, qy, qz)
        tx = 2.0 * (qy * cz - qz * cy)
        ty = 2.0 * (qz * cx - qx * cz)
        tz = 2.0 * (qx * cy - qy * cx)
        rx = cx + qw * tx + (qy * tz - qz * ty)
        ry = cy + qw * ty + (qz * tx - qx * tz)
        # heading of the robot's x axis projected on the floor
        theta = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return px - rx, py - ry, wrap_angle(theta)


def create_world(
    params: RobotParams,
    dt: float,
    initial_pose: tuple[float, float, float],
    slip_patch: SlipPatch | None = None,
) -> RobotBody:
    """Connect a DIRECT client, build the floor and the robot, and let the robot settle.

    Parameters
    ----------
    params : RobotParams
    dt : float [s]
        Physics period (``fixedTimeStep``, one sub-step).
    initial_pose : tuple (3,) [m, m, rad]
        (x, y, theta) of the axle midpoint in the world frame.
    slip_patch : SlipPatch or None
        A rectangle of floor with its own friction: a static box whose top is
        :data:`~hil.world.plant_faults.PATCH_RAISE` above the floor (so a wheel on it touches it
        alone), built before the robot settles.

    Returns
    -------
    RobotBody
        The robot at rest on the floor, wheel joints at angle 0 and speed 0, the wheel motors
        disabled (no torque until one is commanded). The caller owns the client.
    """
    client = p.connect(p.DIRECT)
    try:
        p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=client)
        p.setPhysicsEngineParameter(
            fixedTimeStep=dt,
            numSubSteps=1,
            deterministicOverlappingPairs=1,
            solverResidualThreshold=_SOLVER_RESIDUAL,
            enableConeFriction=0,
            physicsClientId=client,
        )
        floor = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client),
            physicsClientId=client,
        )
        p.changeDynamics(floor, -1, lateralFriction=params.floor_friction, physicsClientId=client)
        patch = None if slip_patch is None else _create_patch(client, slip_patch)
        body = _create_robot(client, params, initial_pose)
        _settle(client, body, params, dt)
    except BaseException:
        p.disconnect(physicsClientId=client)
        raise
    com = (params.chassis_offset[0], 0.0, params.chassis_offset[1])
    return RobotBody(client, body, (_LEFT_WHEEL, _RIGHT_WHEEL), com, patch)


def _create_patch(client: int, patch: SlipPatch) -> int:
    half_x, half_y = patch.half_extents
    cx, cy = patch.center
    shape = p.createCollisionShape(
        p.GEOM_BOX,
        halfExtents=(half_x, half_y, PATCH_THICKNESS / 2.0),
        physicsClientId=client,
    )
    body = p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=shape,
        basePosition=(cx, cy, PATCH_RAISE - PATCH_THICKNESS / 2.0),
        physicsClientId=client,
    )
    p.changeDynamics(body, -1, lateralFriction=patch.friction, physicsClientId=client)
    return body


def _create_robot(client: int, params: RobotParams, initial_pose: tuple[float, float, float]):
    """The robot's multibody at ``initial_pose``, its inertias and frictions set."""
    body = _create_body(client, params, initial_pose)
    _set_dynamics(client, body, params)
    return body


def _create_body(client: int, params: RobotParams, initial_pose: tuple[float, float, float]):
    """The chassis (box and caster balls) and the two wheel links on revolute joints."""
    r = params.wheel_radius
    cx, cz = params.chassis_offset
    length, width, height = params.chassis_size
    casters = params.casters
    # the chassis box and the caster balls form the base's compound shape; a ball's centre sits
    # radius + clearance above the floor, which is r below the axle
    base_shape = p.createCollisionShapeArray(
        shapeTypes=[p.GEOM_BOX] + [p.GEOM_SPHERE] * len(casters),
        halfExtents=[(length / 2.0, width / 2.0, height / 2.0)] + [(0.0, 0.0, 0.0)] * len(casters),
        radii=[0.0] + [c.radius for c in casters],
        collisionFramePositions=[(cx, 0.0, cz)]
        + [(c.x, c.y, -r + c.radius + c.clearance) for c in casters],
        physicsClientId=client,
    )
    # A sphere of the wheel's radius touches the floor at one point, exactly below the wheel
    # centre: the track width is exactly L and the robot stands on three points (statically
    # determinate wheel loads). A flat cylinder touches along its width at two or more points
    # whose share of the load the solver picks, which makes traction and the track ill-defined.
    wheel_shape = p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=client)
    x, y, theta = initial_pose
    half_track = params.track_width / 2.0
    body = p.createMultiBody(
        baseMass=params.chassis_mass,
        baseCollisionShapeIndex=base_shape,
        basePosition=(x, y, r),
        baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, theta)),
        baseInertialFramePosition=(cx, 0.0, cz),
        linkMasses=[params.wheel_mass] * 2,
        linkCollisionShapeIndices=[wheel_shape] * 2,
        linkVisualShapeIndices=[-1] * 2,
        linkPositions=[(0.0, half_track, 0.0), (0.0, -half_track, 0.0)],
        linkOrientations=[(0.0, 0.0, 0.0, 1.0)] * 2,
        linkInertialFramePositions=[(0.0, 0.0, 0.0)] * 2,
        linkInertialFrameOrientations=[(0.0, 0.0, 0.0, 1.0)] * 2,
        linkParentIndices=[0, 0],
        linkJointTypes=[p.JOINT_REVOLUTE] * 2,
        linkJointAxis=[(0.0, 1.0, 0.0)] * 2,
        physicsClientId=client,
    )
    return body


def _set_dynamics(client: int, body: int, params: RobotParams) -> None:
    """Inertias, frictions and the joint limits; the joints' default velocity motors off."""
    r = params.wheel_radius
    length, width, height = params.chassis_size
    m = params.chassis_mass
    p.changeDynamics(
        body,
        -1,
        localInertiaDiagonal=(
            m * (width**2 + height**2) / 12.0,
            m * (length**2 + height**2) / 12.0,
            m * (length**2 + width**2) / 12.0,
        ),
        lateralFriction=params.caster_friction,
        rollingFriction=0.0,
        spinningFriction=0.0,
        linearDamping=0.0,
        angularDamping=0.0,
        physicsClientId=client,
    )
    mw = params.wheel_mass
    radial = mw * (3.0 * r**2 + params.wheel_width**2) / 12.0
    for wheel in (_LEFT_WHEEL, _RIGHT_WHEEL):
        p.changeDynamics(
            body,
            wheel,
            localInertiaDiagonal=(radial, params.wheel_inertia, radial),
            lateralFriction=params.wheel_friction,
            rollingFriction=params.rolling_friction,
            spinningFriction=0.0,
            jointDamping=0.0,
            physicsClientId=client,
        )
    # body-wide, and PyBullet applies a call carrying it to the base only: keep it on its own
    p.changeDynamics(body, -1, maxJointVelocity=_MAX_JOINT_SPEED, physicsClientId=client)
    # PyBullet drives every revolute joint with a velocity motor by default: switch them off
    p.setJointMotorControlArray(
        body,
        [_LEFT_WHEEL, _RIGHT_WHEEL],
        p.VELOCITY_CONTROL,
        targetVelocities=[0.0, 0.0],
        forces=[0.0, 0.0],
        physicsClientId=client,
    )


def _settle(client: int, body: int, params: RobotParams, dt: float) -> None:
    """Let the contacts take the weight for ``settle_time``, then zero the wheel joints."""
    for _ in range(math.ceil(params.settle_time / dt)):
        p.stepSimulation(physicsClientId=client)
    for wheel in (_LEFT_WHEEL, _RIGHT_WHEEL):
        p.resetJointState(body, wheel, 0.0, 0.0, physicsClientId=client)
