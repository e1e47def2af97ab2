"""Settled worlds reused within a process (hil.world.world_pool): a plant on a reused world
steps to the bit as one on a world built anew, and only whole, idle worlds are kept."""

import dataclasses

import numpy as np
import pytest

from hil.world import world_pool
from hil.world.bullet import pybullet as p
from hil.world.params import PlantParams
from hil.world.plant_faults import PlantFaults, SlipPatch
from hil.world.pybullet_plant import PyBulletPlant

DT = 1.0 / 1024.0
PARAMS = PlantParams()
POSE = (0.3, -0.2, 0.7)


@pytest.fixture(autouse=True)
def empty_pool():
    world_pool.clear()
    yield
    world_pool.clear()


def connected(client: int) -> bool:
    return p.getConnectionInfo(physicsClientId=client)["isConnected"]


def plant_of(faults=None, seed=3, params=PARAMS, pose=POSE) -> PyBulletPlant:
    return PyBulletPlant(params, DT, pose, 0.3, np.random.default_rng(seed), faults)


def history(plant: PyBulletPlant, steps: int = 1500) -> list:
    """Every step's wheel angles, speeds, currents and pose, under changing voltages."""
    rows = []
    for k in range(steps):
        plant.actuate((4.0 + 3.0 * np.sin(k / 97.0), 5.0 - 2.0 * np.cos(k / 61.0)), (0.0, 0.0))
        plant.step()
        rows.append((plant.wheel_angles(), plant.wheel_speeds(), plant.motor_currents(),
                     plant.pose(), plant.encoder_ticks()))  # fmt: skip
    return rows


@pytest.mark.parametrize(
    "faults", [None, PlantFaults(slip_patch=SlipPatch(0.2, -0.5, 0.6, 0.5, 0.1))],
    ids=["floor", "slip patch"],
)  # fmt: skip
def test_a_reused_world_steps_to_the_bit_as_a_new_one(faults):
    with plant_of(faults) as plant:
        new = history(plant)
        client = plant._client
    assert world_pool.idle_clients() == {client}
    for _ in range(2):  # reused twice: each run starts from the settled snapshot
        with plant_of(faults) as plant:
            assert plant._client == client
            assert plant.time == 0.0 and plant.encoder_ticks() == (0, 0)
            assert history(plant) == new
    world_pool.clear()
    with plant_of(faults) as plant:  # and a world built anew again agrees
        assert history(plant) == new


def test_a_world_is_reused_only_for_the_same_parameters():
    with plant_of() as plant:
        first = plant._client
    robot = dataclasses.replace(PARAMS.robot, wheel_friction=0.9)
    changes = [
        {"params": dataclasses.replace(PARAMS, robot=robot)},
        {"pose": (0.3, -0.2, 0.7000000000000001)},  # one ulp of heading
    ]
    for change in changes:
        with plant_of(**change) as plant:
            assert plant._client != first
    # two poses that differ by the sign of a zero, which PyBullet may see: not the same
    with plant_of(pose=(0.3, -0.2, -0.0)) as a:
        negative = a._client
    with plant_of(pose=(0.3, -0.2, 0.0)) as b:
        assert b._client != negative
    assert world_pool.idle_clients() >= {negative, b._client}


def test_at_most_keep_worlds_are_kept_the_most_recent():
    plants = [plant_of(pose=(0.1 * k, 0.0, 0.0)) for k in range(world_pool.KEEP + 1)]
    clients = [plant._client for plant in plants]
    for plant in plants:
        plant.close()
    assert world_pool.idle_clients() == set(clients[1:])
    assert not connected(clients[0])
    with plant_of(pose=(0.0, 0.0, 0.0)) as first, plant_of(pose=(0.0, 0.0, 0.0)) as twin:
        pair = {first._client, twin._client}  # two alive at once: the second is built anew
    assert len(pair) == 2
    assert len(world_pool.idle_clients() & pair) == 1  # and one world is kept per parameters
    assert sum(map(connected, pair)) == 1
    world_pool.clear()
    assert not any(map(connected, clients))


def test_a_world_left_mid_step_is_not_reused(monkeypatch):
    plant = plant_of()
    client = plant._client

    def interrupted(**kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(p, "stepSimulation", interrupted)
    with pytest.raises(KeyboardInterrupt):
        plant.step()
    monkeypatch.undo()
    plant.close()
    assert not connected(client)
    assert world_pool.idle_clients() == set()
