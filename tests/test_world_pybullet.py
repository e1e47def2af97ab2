"""The PyBullet plant (DC motors, encoders, rigid bodies), the plant contract over both kinds,
and the physics floor. Every test must leave no physics client connected."""

import math

import numpy as np
import pytest

from hil.errors import ParameterError
from hil.world import robot_body, world_pool
from hil.world.dc_motor import DcMotor
from hil.world.params import DcMotorParams, PlantParams
from hil.world.physics_floor import physics_floor
from hil.world.plant import PLANTS, Plant, make_plant
from hil.world.pybullet_plant import PyBulletPlant

DT = 1.0 / 1024.0
PARAMS = PlantParams()
R, L = PARAMS.robot.wheel_radius, PARAMS.robot.track_width
MOTOR = PARAMS.motor
EMF = MOTOR.k_e * MOTOR.gear_ratio  # [V s/rad] at the wheel


def drive(plant, voltage, seconds):
    plant.actuate(voltage, (0.0, 0.0))
    for _ in range(round(seconds / plant.dt)):
        plant.step()


def heading_change(plant, voltage, seconds, every=16):
    """Drive and return the total (unwrapped) heading change [rad]."""
    plant.actuate(voltage, (0.0, 0.0))
    total, last = 0.0, plant.pose()[2]
    for k in range(round(seconds / plant.dt)):
        plant.step()
        if k % every == 0:
            theta = plant.pose()[2]
            total += math.remainder(theta - last, math.tau)
            last = theta
    theta = plant.pose()[2]
    return total + math.remainder(theta - last, math.tau)


# -- the contract, over both kinds --------------------------------------------------------------


@pytest.mark.parametrize("kind", PLANTS)
def test_plant_contract(kind):
    pose0 = (0.4, -0.3, 2.5)
    with make_plant(kind, PARAMS, DT, pose0) as plant:
        assert isinstance(plant, Plant)
        assert plant.dt == DT
        assert plant.time == 0.0
        x, y, theta = plant.pose()
        assert math.hypot(x - pose0[0], y - pose0[1]) < 1e-4  # settled where it was put
        assert abs(theta - pose0[2]) < 1e-3
        assert plant.encoder_ticks() == (0, 0)
        assert plant.wheel_speeds() == (0.0, 0.0)
        plant.actuate((1.0, 1.0), (4.0, 4.0))
        for _ in range(1024):
            plant.step()
        assert plant.time == 1024 * DT
        ticks = plant.encoder_ticks()
        assert all(isinstance(t, int) and t > 0 for t in ticks)
        assert all(isinstance(c, float) for c in plant.motor_currents())
        assert all(w > 0.0 for w in plant.wheel_speeds())  # positive speed drives forward
        x, y, theta = plant.pose()
        assert -math.pi < theta <= math.pi
        forward = (x - pose0[0]) * math.cos(pose0[2]) + (y - pose0[1]) * math.sin(pose0[2])
        assert forward > 0.05
    plant.close()  # idempotent after the context manager closed it


def test_unknown_plant_kind_is_a_one_line_error_listing_the_kinds():
    with pytest.raises(ParameterError) as info:
        make_plant("mujoco", PARAMS)
    message = str(info.value)
    assert "\n" not in message
    assert "unknown plant type 'mujoco' (expected one of: ideal, pybullet)" in message


@pytest.mark.parametrize("kind", PLANTS)
def test_same_inputs_give_bit_identical_runs(kind):
    def run(seed):
        rng = np.random.default_rng(seed)
        with make_plant(kind, PARAMS, DT, (0.1, 0.2, 0.3), 0.5, rng) as plant:
            out = []
            for k in range(1500):
                volts = 0.5 + 0.3 * math.sin(k / 200.0)
                plant.actuate((volts, 0.6), (5.0 + math.sin(k / 100.0), 6.0))
                plant.step()
                if k % 10 == 0:
                    out.append((*plant.pose(), *plant.encoder_ticks(), *plant.wheel_speeds()))
            return out

    first = run(7)
    assert first == run(7)
    assert first != run(8)


# -- PyBullet plant: motors and wheels ----------------------------------------------------------


def test_one_torque_per_step_accelerates_at_the_analytic_rate():
    # PyBullet sums the torque commands issued between two steps: applied twice, the wheels
    # would accelerate at twice tau / J. Straight-line driving from rest, no slip (0.3 V):
    # J_eq = J_wheel + m r^2 / 2 per wheel, and the back-EMF makes the speed approach the no-load
    # speed as w_k = w_nl (1 - (1 - dt / tau_m)^k) with tau_m = J_eq R / (k_t k_e G^2)
    # (explicit in the speed, as the plant computes each torque from the last speed).
    robot = PARAMS.robot
    J = robot.wheel_inertia + robot.total_mass * R**2 / 2.0
    tau_m = J * MOTOR.resistance / (MOTOR.k_t * MOTOR.k_e * MOTOR.gear_ratio**2)
    volts = 0.3
    w_nl = volts / EMF
    with PyBulletPlant(PARAMS, DT, (0.0, 0.0, 0.7)) as plant:
        plant.actuate((volts, volts), (0.0, 0.0))
        plant.step()
        alpha = MOTOR.gear_ratio * MOTOR.k_t * volts / MOTOR.resistance / J  # tau / J
        for w in plant.wheel_speeds():
            assert w / DT == pytest.approx(alpha, rel=0.02)
        assert plant.motor_currents() == pytest.approx((0.15, 0.15))
        for k in range(2, 300):
            plant.step()
            expected = w_nl * (1.0 - (1.0 - DT / tau_m) ** k)
            for w in plant.wheel_speeds():
                assert w == pytest.approx(expected, rel=0.01)


def test_wheels_reach_the_no_load_speed():
    with PyBulletPlant(PARAMS, DT) as plant:
        drive(plant, (0.5, 0.5), 1.0)
        for w in plant.wheel_speeds():
            assert w == pytest.approx(0.5 / EMF, rel=1e-3)
        assert plant.motor_currents() == pytest.approx((0.0, 0.0), abs=1e-3)


def test_current_limit_caps_the_motor_current():
    limited = PlantParams(motor=DcMotorParams(current_limit=0.1))
    with PyBulletPlant(limited, DT) as plant:
        plant.actuate((12.0, -12.0), (0.0, 0.0))
        for _ in range(200):
            plant.step()
            left, right = plant.motor_currents()
            assert 0.0 < left <= 0.1
            assert -0.1 <= right < 0.0


@pytest.mark.parametrize("theta0", [0.0, 0.3, 1.0, -2.5])
def test_equal_voltages_drive_straight(theta0):
    with PyBulletPlant(PARAMS, DT, (0.0, 0.0, theta0)) as plant:
        turned = heading_change(plant, (0.5, 0.5), 3.0)
        x, y, _ = plant.pose()
    travelled = math.hypot(x, y)
    assert travelled == pytest.approx(R * 0.5 / EMF * 3.0, rel=0.02)
    assert abs(turned) < 2e-3  # rad, over about 0.2 m
    lateral = -x * math.sin(theta0) + y * math.cos(theta0)
    assert abs(lateral) < 1e-3  # m


@pytest.mark.parametrize(
    "voltage", [(1.0, 1.5), (1.5, 1.0), (3.0, 4.0), (-2.0, -1.0)], ids=lambda v: f"{v}"
)
def test_arc_matches_the_wheel_kinematics(voltage):
    # v = r (w_R + w_L) / 2 and omega = r (w_R - w_L) / L from the measured wheel speeds
    with PyBulletPlant(PARAMS, DT, (0.2, -0.1, 0.4)) as plant:
        drive(plant, voltage, 0.5)  # past the start transient
        x0, y0, _ = plant.pose()
        steps, sum_left, sum_right = 1024, 0.0, 0.0
        plant_turn = 0.0
        last = plant.pose()[2]
        for _ in range(steps):
            plant.step()
            w_left, w_right = plant.wheel_speeds()
            sum_left += w_left
            sum_right += w_right
            theta = plant.pose()[2]
            plant_turn += math.remainder(theta - last, math.tau)
            last = theta
        x1, y1, _ = plant.pose()
    seconds = steps * DT
    w_left, w_right = sum_left / steps, sum_right / steps
    omega = plant_turn / seconds
    chord = math.hypot(x1 - x0, y1 - y0)
    arc = chord * (plant_turn / 2.0) / math.sin(plant_turn / 2.0)  # arc length from its chord
    assert omega == pytest.approx(R * (w_right - w_left) / L, rel=0.03)
    assert arc / seconds == pytest.approx(abs(R * (w_right + w_left) / 2.0), rel=0.03)


@pytest.mark.parametrize("theta0", [0.0, 0.7])
def test_four_metres_per_second_squared_of_radial_acceleration_does_not_slide(theta0):
    # the paper's a_rad_max = 4 m/s^2: about 1 m/s on a 0.23 m radius, voltages ramped up
    with PyBulletPlant(PARAMS, DT, (0.0, 0.0, theta0)) as plant:
        for k in range(1024):
            ramp = (k + 1) / 1024
            plant.actuate((4.5 * ramp, 8.8 * ramp), (0.0, 0.0))
            plant.step()
        drive(plant, (4.5, 8.8), 0.5)
        turn, last, speeds = 0.0, plant.pose()[2], []
        for _ in range(512):
            plant.step()
            speeds.append(plant.wheel_speeds())
            theta = plant.pose()[2]
            turn += math.remainder(theta - last, math.tau)
            last = theta
    w_left, w_right = np.mean(speeds, axis=0)
    v, omega = R * (w_right + w_left) / 2.0, R * (w_right - w_left) / L
    assert v * omega > 4.0  # m/s^2
    assert turn / (512 * DT) == pytest.approx(omega, rel=0.01)


def test_a_robot_at_rest_stays_put():
    with PyBulletPlant(PARAMS, DT, (0.3, -0.2, -2.5)) as plant:
        x0, y0, theta0 = plant.pose()
        drive(plant, (0.0, 0.0), 5.0)
        x, y, theta = plant.pose()
    assert math.hypot(x - x0, y - y0) < 1e-4  # m in 5 s
    assert abs(theta - theta0) < 1e-3  # rad


def test_encoders_count_the_wheel_angles_within_one_tick():
    resolution = math.tau / PARAMS.encoder.ticks_per_rev
    with PyBulletPlant(PARAMS, DT) as plant:
        plant.actuate((0.6, -0.4), (0.0, 0.0))
        for _ in range(600):
            plant.step()
            for ticks, angle in zip(plant.encoder_ticks(), plant.wheel_angles(), strict=True):
                assert 0.0 <= angle - ticks * resolution < resolution
        left, right = plant.encoder_ticks()
    assert left > 0 > right


def test_wheel_noise_is_a_voltage_disturbance_that_shifts_the_free_speed():
    # held for 2 s, the disturbance sigma * k_e * G moves the no-load speed by the drawn value
    sigma, seed = 1.0, 4
    draw = np.random.default_rng(seed).normal(0.0, sigma, 2)
    params = PlantParams(noise_period=2.0)
    with PyBulletPlant(params, DT, (0.0, 0.0, 0.0), sigma, np.random.default_rng(seed)) as plant:
        drive(plant, (0.5, 0.5), 1.0)
        speeds = plant.wheel_speeds()
    for w, n in zip(speeds, draw, strict=True):
        assert w == pytest.approx(0.5 / EMF + n, abs=0.02)


def test_a_failed_build_disconnects_its_client(monkeypatch):
    def fail(*args):
        raise RuntimeError("settling failed")

    monkeypatch.setattr(robot_body, "_settle", fail)
    world_pool.clear()  # else a world kept from an earlier test is reused, not built
    with pytest.raises(RuntimeError, match="settling failed"):
        PyBulletPlant(PARAMS, DT)
    # the autouse fixture in conftest.py fails the test if the client stayed connected


# -- the physics floor --------------------------------------------------------------------------


def test_physics_floor_times_the_bare_steps():
    short = physics_floor(PARAMS.robot, DT, 200).seconds
    long = physics_floor(PARAMS.robot, DT, 2000).seconds
    assert 0.0 < short < long


def test_the_floor_of_a_runs_motion_drives_the_run_to_the_bit():
    # a plant turning from an initial pose off the origin; its wheel torques (its motors'
    # model, from the voltages and the speeds before each step), replayed by the floor from
    # the same pose, end at the same pose, bit for bit
    start = (0.2, -0.06, 0.15)
    motor = DcMotor(PARAMS.motor)
    plant = PyBulletPlant(PARAMS, DT, start)
    torques = []
    try:
        for k in range(600):
            voltages = (6.0, 6.0 + 4.0 * math.sin(k / 60.0))
            plant.actuate(voltages, (0.0, 0.0))
            speeds = plant.wheel_speeds()
            torques.append(
                tuple(motor.drive(v, w)[1] for v, w in zip(voltages, speeds, strict=True))
            )
            plant.step()
        end = plant.pose()
    finally:
        plant.close()
    assert math.dist(end[:2], start[:2]) > 0.1  # it drove
    assert physics_floor(PARAMS.robot, DT, 600, torques, start).pose == end
    assert physics_floor(PARAMS.robot, DT, 600, torques).pose != end  # another path


def test_physics_floor_takes_one_torque_pair_per_step():
    assert physics_floor(PARAMS.robot, DT, 3, [(0.01, 0.02)] * 3).seconds > 0.0
    with pytest.raises(ValueError, match="2 torque pairs for 3 steps"):
        physics_floor(PARAMS.robot, DT, 3, [(0.01, 0.02)] * 2)
