"""Shared test configuration: deterministic hypothesis profile, resource-leak checks, and a plan
cache of the session's own (never the user's)."""

import pytest
from can.interfaces import virtual
from helpers import bus_serve
from hypothesis import HealthCheck, settings

from hil.world import world_pool
from hil.world.bullet import pybullet

settings.register_profile(
    "ci",
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci")


@pytest.fixture(autouse=True, scope="session")
def private_plan_cache(tmp_path_factory):
    """Plans cached for this session only, in a temporary directory (the subprocesses the tests
    start inherit it): the suite never writes into the user's cache directory."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HIL_PLAN_CACHE", str(tmp_path_factory.mktemp("plan-cache")))
        yield


@pytest.fixture(autouse=True)
def no_leaked_virtual_channels():
    """Fail a test that leaves a virtual CAN bus open (python-can's channels are process-global)."""
    yield
    with virtual.channels_lock:
        leaked = sorted(map(str, virtual.channels))
        virtual.channels.clear()
    assert not leaked, f"virtual CAN channels left open: {leaked}"


# PyBullet allocates client ids from the lowest free slot; a few hundred covers any leak
_PHYSICS_CLIENT_IDS = range(256)


def _connected_physics_clients() -> set[int]:
    return {
        c
        for c in _PHYSICS_CLIENT_IDS
        if pybullet.getConnectionInfo(physicsClientId=c)["isConnected"]
    }


@pytest.fixture(autouse=True)
def no_leaked_physics_clients():
    """Fail a test that leaves a PyBullet physics client connected (other than the idle worlds
    :mod:`hil.world.world_pool` keeps)."""
    before = _connected_physics_clients()
    yield
    leaked = _connected_physics_clients() - before - world_pool.idle_clients()
    assert not leaked, f"physics clients left connected: {sorted(leaked)}"


@pytest.fixture
def served_bus():
    """``hil bus serve`` on a free port of 127.0.0.1 (:func:`helpers.bus_serve`): its
    ``ws://`` URL and a list for the processes that use it, killed on leaving."""
    with bus_serve() as served:
        yield served


@pytest.fixture
def bus_server(served_bus):
    """The ``ws://`` URL of :func:`served_bus`."""
    return served_bus[0]
