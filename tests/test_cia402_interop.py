"""CiA 402 interoperability in real time over the loopback bus server (python-can-remote), against
code nobody here wrote: ``canopen``'s ``BaseNode402`` masters drive ``hil node sim`` on the cia402
profile, and ``hil node tracker`` drives two ``canopen.LocalNode`` drives the test builds from our
EDS.

canopen's periodic helpers run on python-can's ``send_periodic``, which python-can-remote 0.3
serves badly (``modify_data`` raises), so the masters' cycle (RPDO1, then SYNC, every 10 ms) and
heartbeat run on a small thread here, as a CANopen master's cycle would.
"""

import json
import math
import threading
import time

import canopen
import numpy as np
import pytest
from helpers import PoseSource, cpu_contention, start_hil, stop_hil

from hil.report.trace import read_trace

pytestmark = pytest.mark.slow

CIA402 = ["--set", "drive.protocol=cia402"]
NODES = (16, 17)
MASTER = 127  # the drives' commissioned consumer: 3 x 100 ms
EDS = str(__import__("hil.can", fromlist=["x"]).__path__[0] + "/cia402_drive.eds")


class Cycle(threading.Thread):
    """A master's cycle: every ``period`` each RPDO1 of ``nodes``, a SYNC, and (while
    ``beating``) the master's heartbeat every 100 ms."""

    def __init__(self, network, nodes, period=0.01):
        super().__init__(daemon=True)
        self.network, self.nodes, self.period = network, nodes, period
        self.running = self.beating = True
        self.error = None

    def run(self):
        beat = 0.0
        try:
            while self.running:
                for node in self.nodes:
                    node.rpdo[1].transmit()
                self.network.sync.transmit()
                if self.beating and time.monotonic() >= beat:
                    self.network.send_message(0x700 + MASTER, [0x05])
                    beat = time.monotonic() + 0.1
                time.sleep(self.period)
        except Exception as exc:  # reported by the test
            self.error = exc


def _settled_velocity(node, seconds=0.5):
    """The mean velocity actual [rpm] over ``seconds``."""
    samples = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        samples.append(node.tpdo_values[0x606C])
        time.sleep(0.01)
    return sum(samples) / len(samples)


def test_canopen_basenode402_masters_drive_the_simulated_robot(bus_server, tmp_path):
    # this master waits for the drives' heartbeats before it sends: no start handshake
    sim = start_hil("node", "sim", "default", "--interface", "remote", "--channel", bus_server,
                    *CIA402, "--set", "drive.watchdog_timeout=0.5", "--duration", "60",
                    "--out", str(tmp_path / "sim"), "--wait", "0")  # fmt: skip
    network = canopen.Network()
    network.connect(interface="remote", channel=bus_server)
    cycle = None
    results = {}
    try:
        nodes = [canopen.BaseNode402(n, EDS) for n in NODES]
        for node in nodes:
            # canopen waits 0.2 s for a TPDO (one comes every 10 ms SYNC): patience for a
            # machine whose other processes hold the CPUs for a moment
            node.TIMEOUT_CHECK_TPDO = 2.0
            network.add_node(node)
        # the drives boot when the node starts: wait for their heartbeats (0x1017: 100 ms)
        for node in nodes:
            node.nmt.wait_for_heartbeat(timeout=30.0)
            node.nmt.state = "PRE-OPERATIONAL"
            node.setup_402_state_machine()
        cycle = Cycle(network, nodes)
        cycle.start()
        for node in nodes:
            node.nmt.state = "OPERATIONAL"
        time.sleep(0.1)
        for node in nodes:
            node.op_mode = "PROFILED VELOCITY"
            node.state = "OPERATION ENABLED"
        results["nmt"] = [node.nmt.wait_for_heartbeat(1.0) for node in nodes]
        results["modes"] = [node.op_mode for node in nodes]
        results["states"] = [node.state for node in nodes]
        for node in nodes:
            node.rpdo_pointers[0x60FF].raw = 600  # [rpm] of the motor: 3.14 rad/s of the wheel
        time.sleep(1.5)
        results["velocities"] = [_settled_velocity(node) for node in nodes]
        cycle.beating = False  # the master's heartbeat stops: the drives' consumers trip
        for node in nodes:
            node.emcy.wait(0x8130, timeout=2.0)
        time.sleep(0.5)  # the fault reaction ramps down
        results["faulted"] = [node.state for node in nodes]
        results["emcy"] = [[e.code for e in node.emcy.active] for node in nodes]
        results["error_codes"] = [node.sdo[0x603F].raw for node in nodes]
        cycle.beating = True
        for node in nodes:
            node.reset_from_fault()
        results["recovered"] = [node.state for node in nodes]
        results["cleared"] = [node.emcy.active for node in nodes]
        time.sleep(1.0)
        results["recovered_velocities"] = [_settled_velocity(node) for node in nodes]
        for node in nodes:
            node.rpdo_pointers[0x60FF].raw = 0
            node.state = "SWITCH ON DISABLED"
    finally:
        if cycle is not None:
            cycle.running = False
            cycle.join(2.0)
        network.disconnect()
        code, out, err = stop_hil(sim)
    assert "Traceback" not in err, err
    assert code == 130 and "watchdog tripped 2 times, first at" in out, out + err
    assert cycle.error is None, cycle.error
    assert results["nmt"] == ["OPERATIONAL"] * 2
    assert results["modes"] == ["PROFILED VELOCITY"] * 2
    assert results["states"] == ["OPERATION ENABLED"] * 2
    assert results["velocities"] == [pytest.approx(600, rel=0.05)] * 2
    assert results["faulted"] == ["FAULT"] * 2
    assert results["emcy"] == [[0x8130]] * 2 and results["error_codes"] == [0x8130] * 2
    assert results["recovered"] == ["OPERATION ENABLED"] * 2 and results["cleared"] == [[], []]
    assert results["recovered_velocities"] == [pytest.approx(600, rel=0.05)] * 2
    # the simulated robot drove straight ahead at 600 rpm of the motor (gear 20, 3 cm wheels)
    truth = read_trace(tmp_path / "sim" / "truth.csv")
    speed = np.hypot(np.diff(truth["x"]), np.diff(truth["y"])) / np.diff(truth["t"])
    expected = 600 / 60 / 20 * 2 * math.pi * 0.03  # [m/s]
    moving = speed[speed > 0.5 * expected]
    assert moving.size > 50  # over a second of it, at the 50 Hz of truth.csv
    assert np.median(moving) == pytest.approx(expected, rel=0.05)
    summary = json.loads((tmp_path / "sim" / "summary.json").read_text())
    assert summary["firmware"]["watchdog_trips"] == 2  # one lost heartbeat per drive


class LocalDrive:
    """A minimal CiA 402 drive of the test's own: ``canopen``'s ``LocalNode`` from our EDS (its
    SDO server answers the master), RPDO1 decoded by canopen, a state machine on the
    controlword (shutdown, switch on + enable operation, disable voltage, fault reset), TPDO1
    and TPDO2 on every SYNC (velocity actual = the target while enabled, the position its
    integral), a boot-up after an NMT reset and a heartbeat every 0x1017 ms on a thread.
    The canopen NMT slave's heartbeat (a periodic task python-can-remote cannot update) is
    left out."""

    SOD, RTSO, OE = 0x0250, 0x0231, 0x0237  # statuswords (remote bit set)

    def __init__(self, network, node_id):
        self.network = network
        self.node = node = canopen.LocalNode(node_id, EDS)
        network.add_node(node)
        network.unsubscribe(0, node.nmt.on_command)
        node._write_callbacks.remove(node.nmt.on_write)  # its heartbeat thread
        network.subscribe(0, self.on_nmt)
        network.subscribe(0x80, self.on_sync)
        node.rpdo.read()
        node.tpdo.read()
        node.rpdo[1].add_callback(self.on_rpdo)
        self.nmt = 0x7F
        self.statusword = self.SOD
        self.target = 0  # [rpm]
        self.position = 0.0  # [increments]
        self.last_sync = None
        self.states, self.targets = set(), []
        self.running = True
        self.beat = threading.Thread(target=self._heartbeat, daemon=True)
        self.beat.start()

    def on_nmt(self, can_id, data, timestamp):
        command, node = data[0], data[1]
        if node not in (0, self.node.id):
            return
        if command in (0x81, 0x82):
            self.nmt = 0x7F
            self.network.send_message(0x700 + self.node.id, [0x00])  # boot-up
        elif command == 0x01:
            self.nmt = 0x05

    def on_rpdo(self, pdo):
        word, target = pdo["Controlword"].raw, pdo["Target velocity"].raw
        sw = self.statusword
        if word & 0x82 == 0x00:
            sw = self.SOD
        elif word & 0x87 == 0x06 and sw in (self.SOD, self.RTSO, self.OE):
            sw = self.RTSO
        elif word & 0x8F == 0x0F and sw in (self.RTSO, self.OE):
            sw = self.OE
        self.statusword = sw
        self.target = target if sw == self.OE else 0
        self.states.add(sw)
        self.targets.append(self.target)

    def on_sync(self, can_id, data, timestamp):
        if self.nmt != 0x05:
            return
        if self.last_sync is not None:  # 2048 increments per motor turn (40960 / gear 20)
            self.position += self.target / 60 * 2048 * (timestamp - self.last_sync)
        self.last_sync = timestamp
        tpdo1, tpdo2 = self.node.tpdo[1], self.node.tpdo[2]
        tpdo1["Statusword"].raw = self.statusword
        tpdo1["Velocity actual value"].raw = self.target
        tpdo2["Position actual value"].raw = round(self.position)
        tpdo2["Error code"].raw = 0
        tpdo2["Modes of operation display"].raw = self.node.sdo[0x6060].raw
        tpdo1.transmit()
        tpdo2.transmit()

    def _heartbeat(self):
        while self.running:
            period = self.node.sdo[0x1017].raw / 1000
            if period:
                self.network.send_message(0x700 + self.node.id, [self.nmt])
            time.sleep(period or 0.05)


def test_our_tracker_masters_two_canopen_local_nodes_built_from_our_eds(bus_server, tmp_path):
    network = canopen.Network()
    network.connect(interface="remote", channel=bus_server)
    drives = [LocalDrive(network, node) for node in NODES]
    poses = PoseSource(bus_server)
    poses.start()
    try:
        tracker = start_hil("node", "tracker", "default", "--interface", "remote", "--channel",
                            bus_server, *CIA402, "--duration", "6",
                            "--out", str(tmp_path))  # fmt: skip
        tracker.wait(timeout=60.0)  # its --duration
        code, _, err = stop_hil(tracker)
        time.sleep(0.1)  # the last RPDO and SYNC arrive
        configured = [{i: d.node.sdo[i].raw for i in (0x6060, 0x1017, 0x607F)} for d in drives]
        consumer = [d.node.sdo[0x1016][1].raw for d in drives]
        final = [d.statusword for d in drives]
    finally:
        poses.running = False
        for d in drives:
            d.running = False
        poses.join(1.0)
        poses.bus.shutdown()
        network.disconnect()
    assert code == 0, err
    for d, settings in zip(drives, configured, strict=True):
        assert settings == {0x6060: 3, 0x1017: 100, 0x607F: 9549}  # pv, 100 ms, 50 rad/s
        assert d.OE in d.states  # it reached OPERATION ENABLED
        assert max(abs(t) for t in d.targets) > 60  # [rpm] and commanded it to move
    assert consumer == [MASTER << 16 | 300] * 2  # it asked to be watched: 3 heartbeats
    assert final == [LocalDrive.RTSO] * 2  # shutdown at the end
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["bus"]["rejected"] == {}
    degraded = summary["tracker"]["degraded_fraction"]
    if degraded >= 0.05 and (contention := cpu_contention()) is not None:
        pytest.skip(f"{contention}: the tracker was degraded {degraded:.1%} of its ticks")
    assert degraded < 0.05
