"""Settled PyBullet worlds kept for reuse within a process.

Building a robot's world takes about 30 ms (a client connected, the floor and the robot built,
``settle_time`` of steps); restoring one saved after it settled takes 0.05 ms. Most of a sweep
run's setup was that build, for a world every replicate of the sweep builds alike.

A plant that closes releases its world here with the snapshot PyBullet saved of it once it had
settled (``saveState``: positions, velocities and contact points). The next plant of this
process built from the same parameters (compared by their ``repr``, so every float to the bit)
gets it back restored to that snapshot (``restoreState``), and its steps are then the same, to
the bit, as those of a world built anew. At most :data:`KEEP` worlds are kept, the most recently
released; an older one is disconnected.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from hil.world.bullet import pybullet as p
from hil.world.params import RobotParams
from hil.world.plant_faults import SlipPatch
from hil.world.robot_body import RobotBody, create_world

#: Idle worlds kept per process (a world of this robot takes about 1 MB).
KEEP = 2

# key -> (world, its settled snapshot); the most recently released last
_idle: OrderedDict[str, tuple[RobotBody, int]] = OrderedDict()
# client -> (key, snapshot) of every world handed out by acquire and not yet released
_lent: dict[int, tuple[str, int]] = {}
# the two maps change together (a Dask worker runs its runs in threads)
_lock = threading.Lock()


def acquire(
    params: RobotParams,
    dt: float,
    initial_pose: tuple[float, float, float],
    slip_patch: SlipPatch | None = None,
) -> RobotBody:
    """A settled world of these parameters (see :func:`~hil.world.robot_body.create_world`):
    a released one restored to its snapshot, else one built anew. Give it back with
    :func:`release`, or :func:`discard` it."""
    key = repr((params, float(dt), tuple(initial_pose), slip_patch))
    with _lock:
        kept = _idle.pop(key, None)
    if kept is not None:
        world, state = kept
        p.restoreState(stateId=state, physicsClientId=world.client)
    else:
        world = create_world(params, dt, initial_pose, slip_patch)
        state = p.saveState(physicsClientId=world.client)
    with _lock:
        _lent[world.client] = (key, state)
    return world


def release(world: RobotBody) -> None:
    """Keep ``world`` (from :func:`acquire`) for the next plant of its parameters; it is
    disconnected when another idle world of the same parameters is kept already, or when it
    is the oldest of more than :data:`KEEP`."""
    with _lock:
        key, state = _lent.pop(world.client)
        unwanted = [world] if key in _idle else []
        if not unwanted:
            _idle[key] = (world, state)
            while len(_idle) > KEEP:
                unwanted.append(_idle.popitem(last=False)[1][0])
    for gone in unwanted:
        p.disconnect(physicsClientId=gone.client)


def discard(world: RobotBody) -> None:
    """Disconnect ``world`` (from :func:`acquire`) rather than keep it: its state is not the
    end of a whole step (a step was interrupted)."""
    with _lock:
        _lent.pop(world.client, None)
    p.disconnect(physicsClientId=world.client)


def idle_clients() -> set[int]:
    """The physics clients of the worlds kept."""
    with _lock:
        return {world.client for world, _ in _idle.values()}


def clear() -> None:
    """Disconnect every world kept."""
    with _lock:
        kept = [world for world, _ in _idle.values()]
        _idle.clear()
    for world in kept:
        p.disconnect(physicsClientId=world.client)
