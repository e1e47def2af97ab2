"""Fuzz every ECU with 100,000 frames through a lockstep bus while ticking it: random ids
(11-bit and extended), lengths 0-8 and payloads; remote, error and CAN FD frames; and
mutations of valid frames (a bit flipped, the length changed, an old alive counter replayed).

No exception escapes; every frame is accepted, ignored or rejected under one reason, and the
stateless reasons are counted exactly; the motor ECU's voltages stay within +-voltage_max and
its setpoints within +-wheel_speed_max at every tick; the tracker's wheel commands stay finite
and within its limit; the sensor keeps sending its poses on time.
"""

import math

import can
import numpy as np
from helpers import FirstOrderWheels, tracker_within

from hil.can.bus import lockstep_bus
from hil.can.codec import Codec
from hil.can.e2e import COUNTER_MODULO, frame_crc
from hil.ecus.motor import MotorEcu
from hil.scenario.loader import load_scenario
from hil.sim.node import make_plant_of, make_sensor, make_tracker

CODEC = Codec()
SCENARIO = load_scenario("paper-fig4")
FIRMWARE = SCENARIO.firmware
FRAMES = 100_000
PER_TICK = 25  # frames between two ticks: 4000 ticks at 1 kHz
DT = 1.0 / 1000.0
KNOWN = {info.frame_id for info in CODEC.messages}


def valid_payload(rng, info, counter):
    """A correct payload of message ``info``: random in-range signal values, the alive counter
    and CRC of the E2E profile when protected."""
    signals = {}
    for name in info.signals:
        lo, hi = CODEC.limits(info.name, name)
        signals[name] = float(rng.uniform(lo, hi)) if hi - lo > 1 else int(rng.integers(lo, hi + 1))
    if info.name == "EStop":
        signals["Active"] = int(rng.random() < 0.2)  # mostly clears, so the motor drives
    if info.protected:
        signals["AliveCounter"], signals["Crc"] = counter, 0
    data = bytearray(CODEC.encode(info.name, signals))
    if info.protected:
        data[-1] = frame_crc(info.frame_id, data)
    return bytes(data)


def payload_pool(rng, messages, variants=8):
    """Per message name and alive counter, ``variants`` valid payloads."""
    return {
        info.name: [
            [valid_payload(rng, info, counter) for _ in range(variants)]
            for counter in range(COUNTER_MODULO)
        ]
        for info in messages
    }


def fuzz_frames(rng, messages, n):
    """``n`` frames: a sixth each of random frames, wrong frame types, valid frames in
    sequence, valid frames with one bit flipped, valid frames of another length, and valid
    frames replaying an old alive counter (of the DBC ``messages`` given; random frames only
    when there are none)."""
    pool = payload_pool(rng, messages)
    counters = dict.fromkeys(pool, 0)
    kinds = rng.integers(0, 6, n) if messages else rng.integers(0, 2, n)
    extended = rng.random(n) < 0.1
    ids = np.where(extended, rng.integers(0, 1 << 29, n), rng.integers(0, 0x800, n)).tolist()
    known_ids = rng.choice(sorted(KNOWN), n).tolist()
    lengths = rng.integers(0, 9, n).tolist()
    picks = rng.integers(0, max(len(messages), 1), n).tolist()
    variants = rng.integers(0, 8, n).tolist()
    replays = rng.integers(1, 8, n).tolist()  # an old counter, 1..7 frames back
    bits = rng.integers(0, 64, n).tolist()
    flavours = rng.integers(0, 3, n).tolist()
    random_bytes = rng.bytes(8 * n)
    frames = []
    for k, kind in enumerate(kinds.tolist()):
        t = (k // PER_TICK) * DT
        noise = random_bytes[8 * k : 8 * k + 8]
        if kind == 0:
            frames.append(can.Message(timestamp=t, arbitration_id=ids[k],
                                      is_extended_id=bool(extended[k]),
                                      data=noise[: lengths[k]]))  # fmt: skip
            continue
        if kind == 1:
            flavour = flavours[k]
            frames.append(can.Message(
                timestamp=t, arbitration_id=known_ids[k], is_extended_id=False,
                is_remote_frame=flavour == 0, is_error_frame=flavour == 1, is_fd=flavour == 2,
                data=b"" if flavour == 0 else noise,
            ))  # fmt: skip
            continue
        info = messages[picks[k]]
        counter = counters[info.name]
        if kind == 5:
            counter = (counter - replays[k]) % COUNTER_MODULO
        else:
            counters[info.name] = (counter + 1) % COUNTER_MODULO
        data = bytearray(pool[info.name][counter][variants[k]])
        if kind == 3:
            data[bits[k] // 8] ^= 1 << (bits[k] % 8)
        elif kind == 4:
            length = lengths[k] % 8
            data = data[:length] if bits[k] % 2 else data + noise[: 1 + length % 4]
        frames.append(can.Message(timestamp=t, arbitration_id=info.frame_id,
                                  is_extended_id=False, data=bytes(data)))  # fmt: skip
    return frames


def expected_counts(frames, node):
    """The counts the ECU of DBC ``node`` must reach for the reasons that need no state."""
    rx = {info.frame_id: info for info in CODEC.messages if node in info.receivers}
    out = {"frame_type": 0, "unknown_id": 0, "ignored": 0, "length": 0, "crc": 0}
    for m in frames:
        if m.is_remote_frame or m.is_error_frame or m.is_fd:
            out["frame_type"] += 1
        elif m.is_extended_id or m.arbitration_id not in KNOWN:
            out["unknown_id"] += 1
        elif m.arbitration_id not in rx:
            out["ignored"] += 1
        elif len(m.data) != rx[m.arbitration_id].length:
            out["length"] += 1
        elif rx[m.arbitration_id].protected and frame_crc(m.arbitration_id, m.data) != m.data[-1]:
            out["crc"] += 1
    return out


def feed(channel, ecu_of_bus, frames, after_tick):
    """Build the ECU on a lockstep bus, send ``frames`` to it PER_TICK at a time, tick it at
    1 kHz, call ``after_tick(ecu, now)``; return the ECU."""
    with lockstep_bus(channel) as ecu_bus, lockstep_bus(channel) as raw:
        ecu = ecu_of_bus(ecu_bus)
        for k, start in enumerate(range(0, len(frames), PER_TICK)):
            for msg in frames[start : start + PER_TICK]:
                raw.send(msg)
            now = k * DT
            ecu.tick(now)
            after_tick(ecu, now)
    return ecu


def check_accounting(ecu, frames, node):
    expected = expected_counts(frames, node)
    accepted = sum(ecu.received.values())
    assert accepted + sum(ecu.rejected.values()) + ecu.ignored == len(frames)
    assert ecu.ignored == expected.pop("ignored")
    for reason, count in expected.items():
        assert ecu.rejected[reason] == count, reason
    assert ecu.rejected["decode"] == 0  # a payload of the right length always decodes
    return accepted


def messages_of(node):
    return [info for info in CODEC.messages if node in info.receivers]


def test_fuzz_the_motor_ecu(request):
    rng = np.random.default_rng(61)
    frames = fuzz_frames(rng, messages_of("MOTOR"), FRAMES)
    wheels = FirstOrderWheels()

    def limits(motor, now):
        wheels.advance(DT)
        assert all(abs(v) <= FIRMWARE.voltage_max for v in motor.voltages)
        assert all(abs(s) <= FIRMWARE.wheel_speed_max for s in motor.setpoints)
        assert wheels.voltage == motor.voltages and wheels.setpoint == motor.setpoints

    motor = feed(
        request.node.name, lambda bus: MotorEcu(bus, CODEC, wheels, FIRMWARE), frames, limits
    )
    accepted = check_accounting(motor, frames, "MOTOR")
    assert accepted > FRAMES // 10
    assert motor.rejected["counter_repeated"] > 0 and motor.rejected["counter_stale"] > 0
    # the limits were reached, not just respected
    assert motor.controller.commands_clamped > 0 and motor.controller.estops > 0


def test_fuzz_the_tracker_ecu(request):
    rng = np.random.default_rng(62)
    frames = fuzz_frames(rng, messages_of("TRACKER"), FRAMES)

    tracker = feed(request.node.name, lambda bus: make_tracker(SCENARIO, bus, CODEC), frames,
                   tracker_within(FIRMWARE.wheel_speed_max))  # fmt: skip
    accepted = check_accounting(tracker, frames, "TRACKER")
    assert accepted > FRAMES // 10 and tracker.initialised
    assert tracker.rejected["counter_repeated"] > 0 and tracker.rejected["counter_stale"] > 0
    assert tracker.sent["WheelSpeedCmd"] == FRAMES // PER_TICK


def test_fuzz_the_sensor_ecu(request):
    # the sensor receives nothing: every frame is ignored or rejected, and it keeps its rate
    rng = np.random.default_rng(63)
    frames = fuzz_frames(rng, [], FRAMES)
    with make_plant_of(SCENARIO) as plant:
        sensor = feed(request.node.name, lambda bus: make_sensor(SCENARIO, bus, CODEC, plant),
                      frames, lambda ecu, now: None)  # fmt: skip
    check_accounting(sensor, frames, "SENSOR")
    assert sum(sensor.received.values()) == 0
    seconds = FRAMES // PER_TICK * DT
    assert sensor.sent["PoseMeasurement"] == math.ceil(seconds * SCENARIO.sensor.rate_hz)
