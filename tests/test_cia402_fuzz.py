"""Fuzz the cia402 profile: 100,000 frames at each drive node and 100,000 at the tracker's master,
through a lockstep bus while ticking: random frames, wrong frame types, and CANopen frames made
to be nearly right (SDO requests of every command specifier to the objects of our EDS, RPDOs and
SYNCs of any length, NMT commands, heartbeats, TPDOs, EMCYs, SDO responses).

No exception escapes; the frames the ECU base refuses without state are counted exactly (frame
type, unknown id, ignored); every refusal is under a known reason, and each CANopen reason
occurs; the drives stay safe at every tick: voltages within +-voltage_max, the wheel setpoints
within the motor's limit and max profile velocity never beyond it; the master's wheel commands
stay finite and within their limit.
"""

import struct

import can
import numpy as np
from helpers import FirstOrderWheels, tracker_within

from hil.can.bus import lockstep_bus
from hil.ecus.base import REJECTION_REASONS
from hil.ecus.drives.cia402_objects import object_dictionary
from hil.scenario.loader import load_scenario
from hil.sim.node import bus_contract, make_motor, make_tracker

SCENARIO = load_scenario("cia402")
CODEC = bus_contract(SCENARIO)
NODES = SCENARIO.drive.nodes
FRAMES = 100_000  # per node
PER_TICK = 25
DT = 0.001
KNOWN = {info.frame_id for info in CODEC.messages}
INDICES = sorted(object_dictionary(NODES[0]).indices)
CONTROLWORDS = (0x00, 0x02, 0x06, 0x07, 0x0F, 0x80, 0x10F, 0x8F)


SPECIFIERS = (0x23, 0x27, 0x2B, 0x2F, 0x22, 0x21, 0x40, 0x60, 0x70, 0x00, 0x10, 0x01, 0x80,
              0xA0, 0xC0, 0xE0)  # fmt: skip


def sdo_request(rng, node):
    """An SDO request to ``node``: any command specifier, an object of our EDS (or not); one in
    five sets a mode the drive runs, so that it drives now and then."""
    if rng.random() < 0.2:
        mode = int(rng.choice([3, 9]))
        return 0x600 + node, struct.pack("<BHBi", 0x2F, 0x6060, 0, mode)
    command = int(rng.choice([*SPECIFIERS, int(rng.integers(256))]))
    index = int(rng.choice(INDICES)) if rng.random() < 0.9 else int(rng.integers(0x10000))
    subindex = int(rng.integers(0, 10))
    data = struct.pack("<BHB", command, index, subindex) + rng.bytes(4)
    return 0x600 + node, data if rng.random() < 0.9 else data[: int(rng.integers(9))]


def rpdo(rng, node):
    target = int(rng.choice([0, 600, -600, 10**6, -(2**31), int(rng.integers(-(2**31), 2**31))]))
    data = struct.pack("<Hi", int(rng.choice([*CONTROLWORDS, int(rng.integers(65536))])), target)
    return 0x200 + node, data if rng.random() < 0.8 else rng.bytes(int(rng.integers(9)))


def broadcast(rng, node):
    kind = rng.integers(3)
    if kind == 0:  # NMT
        # mostly start (resets are rare: a reset drive takes a while to drive again)
        command = int(rng.choice([0x01] * 20 + [0x02, 0x80, 0x81, 0x82, int(rng.integers(256))]))
        target = int(rng.choice([0, node, int(rng.integers(128))]))
        data = bytes((command, target))
        return 0x000, data if rng.random() < 0.9 else rng.bytes(int(rng.integers(9)))
    if kind == 1:  # SYNC, mostly empty
        return 0x080, b"" if rng.random() < 0.8 else rng.bytes(int(rng.integers(9)))
    return 0x77F, bytes((int(rng.choice([0x05, 0x7F, int(rng.integers(256))])),))


def drive_frames(rng, node, n):
    """``n`` frames at drive ``node``, stamped a tick per PER_TICK."""
    frames = []
    for k in range(n):
        t = (k // PER_TICK) * DT
        kind = int(rng.integers(6))
        if kind == 0:
            extended = rng.random() < 0.1
            frame_id = int(rng.integers(1 << 29 if extended else 0x800))
            frames.append(can.Message(timestamp=t, arbitration_id=frame_id,
                                      is_extended_id=bool(extended),
                                      data=rng.bytes(int(rng.integers(9)))))  # fmt: skip
            continue
        if kind == 1:
            flavour = int(rng.integers(3))
            frames.append(can.Message(
                timestamp=t, arbitration_id=int(rng.choice([0x600 + node, 0x200 + node, 0x080])),
                is_extended_id=False, is_remote_frame=flavour == 0, is_error_frame=flavour == 1,
                is_fd=flavour == 2, data=b"" if flavour == 0 else rng.bytes(8),
            ))  # fmt: skip
            continue
        make = (sdo_request, sdo_request, rpdo, broadcast)[kind - 2]
        frame_id, data = make(rng, node)
        frames.append(can.Message(timestamp=t, arbitration_id=frame_id, is_extended_id=False,
                                  data=data))  # fmt: skip
    return frames


def feed(channel, ecu_of_bus, frames, after_tick):
    """The ECU on a lockstep bus, fed ``frames`` PER_TICK a tick at 1 kHz."""
    with lockstep_bus(channel) as ecu_bus, lockstep_bus(channel) as raw:
        ecu = ecu_of_bus(ecu_bus)
        for k, start in enumerate(range(0, len(frames), PER_TICK)):
            for msg in frames[start : start + PER_TICK]:
                raw.send(msg)
            now = k * DT
            ecu.tick(now)
            after_tick(ecu, now)
            while raw.recv(timeout=0.0) is not None:
                pass
    return ecu


def stateless_counts(frames, node):
    """What the ECU base of DBC node ``node`` counts of ``frames`` without any state."""
    rx = {info.frame_id for info in CODEC.messages if node in info.receivers}
    out = {"frame_type": 0, "unknown_id": 0, "ignored": 0}
    for m in frames:
        if m.is_remote_frame or m.is_error_frame or m.is_fd:
            out["frame_type"] += 1
        elif m.is_extended_id or m.arbitration_id not in KNOWN:
            out["unknown_id"] += 1
        elif m.arbitration_id not in rx:
            out["ignored"] += 1
    return out


def test_fuzz_both_drive_nodes(request):
    rng = np.random.default_rng(402)
    per_node = [drive_frames(rng, node, FRAMES) for node in NODES]
    frames = [f for pair in zip(*per_node, strict=True) for f in pair]  # interleaved by tick
    for k, msg in enumerate(frames):
        msg.timestamp = (k // (2 * PER_TICK)) * DT
    wheels = FirstOrderWheels()
    firmware = SCENARIO.firmware
    highest = {"velocity": 0.0, "voltage": 0.0}

    def safe(motor, now):
        wheels.advance(DT)
        for drive in motor.wheels:
            assert drive.max_velocity <= drive.config.velocity_max
            assert abs(drive.demand) <= drive.max_velocity
            assert abs(drive.wheel_setpoint) <= firmware.wheel_speed_max * (1 + 1e-9)
            voltage = 0.0 if drive.voltage is None else drive.voltage
            assert abs(voltage) <= firmware.voltage_max
            highest["velocity"] = max(highest["velocity"], abs(drive.wheel_setpoint))
            highest["voltage"] = max(highest["voltage"], abs(voltage))

    def build(bus):
        return make_motor(SCENARIO, bus, CODEC, wheels)

    motor = feed(request.node.name, build, [*frames], lambda ecu, now: safe(ecu, now))
    expected = stateless_counts(frames, "MOTOR")
    assert motor.ignored == expected.pop("ignored")
    for reason, count in expected.items():
        assert motor.rejected[reason] == count, reason
    assert set(motor.rejected) <= set(REJECTION_REASONS)
    for reason in ("length", "value", "state", "mode", "unsupported"):
        assert motor.rejected[reason] > 0, reason
    assert sum(motor.received.values()) > len(frames) // 2
    # it did drive, and was refused much: the limits were reached, not just respected
    assert highest["velocity"] > 1.0 and highest["voltage"] > 1.0
    assert sum(d.targets_clamped for d in motor.wheels) > 0
    print(
        f"fuzz drives: {len(frames)} frames, rejected {dict(motor.rejected)}, "
        f"ignored {motor.ignored}, EMCY {motor.sent['Node16_EMCY']}+{motor.sent['Node17_EMCY']}"
    )


def master_frames(rng, n):
    """``n`` frames at the master: the drives' frames nearly right, poses, noise."""
    names = [info.name for info in CODEC.messages if "TRACKER" in info.receivers]
    frames = []
    for k in range(n):
        t = (k // PER_TICK) * DT
        name = names[int(rng.integers(len(names)))]
        info = CODEC.info(name)
        if rng.random() < 0.2:
            data = rng.bytes(int(rng.integers(9)))
        elif name.endswith("TPDO1"):
            data = struct.pack("<Hi", int(rng.choice([0x0237, 0x0231, 0x0250, 0x0208,
                                                      int(rng.integers(65536))])),
                               int(rng.integers(-(2**31), 2**31)))  # fmt: skip
        elif name.endswith("TPDO2"):
            data = struct.pack("<iHb", int(rng.integers(-(2**31), 2**31)),
                               int(rng.choice([0, 0x8130, int(rng.integers(65536))])),
                               int(rng.integers(-128, 128)))  # fmt: skip
        elif name.endswith("Heartbeat"):
            data = bytes((int(rng.choice([0x00, 0x05, 0x7F, int(rng.integers(256))])),))
        else:
            data = rng.bytes(info.length)
        frames.append(can.Message(timestamp=t, arbitration_id=info.frame_id,
                                  is_extended_id=False, data=data))  # fmt: skip
    return frames


def test_fuzz_the_master(request):
    rng = np.random.default_rng(403)
    frames = master_frames(rng, FRAMES)

    tracker = feed(request.node.name, lambda bus: make_tracker(SCENARIO, bus, CODEC), frames,
                   tracker_within(SCENARIO.firmware.wheel_speed_max))  # fmt: skip
    expected = stateless_counts(frames, "TRACKER")
    assert tracker.ignored == expected.pop("ignored")
    assert set(tracker.rejected) <= set(REJECTION_REASONS)
    assert tracker.rejected["length"] > 0 and tracker.sent["SYNC"] == FRAMES // PER_TICK
    master = tracker.drive
    assert master.emcies  # every EMCY heard is kept
    print(
        f"fuzz master: {len(frames)} frames, rejected {dict(tracker.rejected)}, "
        f"phases {[d.phase.value for d in master.drives]}"
    )
