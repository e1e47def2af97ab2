"""Helpers shared by the test modules (test modules import from here, never from each other).

- :class:`FirstOrderWheels`: a first-order DC-motor wheel pair with quantised encoders (a
  ``WheelHardware``) for the firmware tests. Typical robot: 12 V motor, R = 2 ohm,
  k_t = k_e = 0.01 N m/A, gear 20:1, wheel radius 0.03 m, 1.5 kg robot. Per wheel, with J the
  inertia reflected to the wheel (half the robot's mass at the rim, ~7e-4 kg m^2) and no
  inductance or friction::

      J dω/dt = G k_t (V - G k_e ω) / R   =>   dω/dt = (K V - ω) / τ,
      K = 1 / (G k_e) = 5 rad/s per V,   τ = J R / (G k)^2 ≈ 35 ms,

  integrated exactly over each step, so tests can check it against the solution.
- :func:`lockstep_node`, :func:`run_tasks`, :func:`probe`, :func:`logged`: the runner's whole
  robot on a private lockstep channel, run with extra probe tasks, and a log read back decoded.
- :func:`simulate`: a controller in closed loop with the ideal unicycle of eq. (1) (RK4, the
  control held between ticks).
- :func:`foxglove_schema`: Foxglove's own JSON Schema of a message type (``tests/data/foxglove``).
- :func:`hil_limited`: the real ``hil`` command in a subprocess whose address space is limited
  (hostile input cannot take the machine down, even when a bound is lost).
- :class:`FakeClock`, :class:`ListBus`: a clock always on time and a bus that keeps what it is
  sent (the players' tests).
- :func:`tracker_within`: a check, after each tick of a fuzzed tracker, that its commands stay
  finite and within the wheel-speed limit.
- :func:`start_hil`, :func:`stop_hil`, :class:`PoseSource`: the real ``hil`` command in the
  background, stopped as Ctrl-C stops it, and a pose sensor on a real-time bus (the
  interoperability tests; their ``bus_server`` fixture is in ``conftest.py``).
- :func:`cpu_contention`: why other processes may have kept this one off the CPUs just now
  (the real-time tests skip, rather than fail, a timing bound missed then).
"""

import json
import math
import os
import resource
import signal
import subprocess
import sys
import threading
import time
import uuid
from contextlib import ExitStack, contextmanager
from pathlib import Path

import can
import numpy as np

from hil.can.bus import lockstep_bus
from hil.can.codec import Codec
from hil.sim.clock import SimClock
from hil.sim.node import ROLES, build_node
from hil.sim.scheduler import PeriodicTask, Scheduler

CODEC = Codec()


class FirstOrderWheels:
    """Two first-order wheels with quantised encoders, implementing ``WheelHardware``; a
    voltage of None (the driver off) passes no current, and the wheel coasts at its speed."""

    def __init__(self, tau=0.035, gain=5.0, ticks_per_rev=40960, resistance=2.0, ke=0.01, gear=20):
        self.tau, self.gain, self.ticks_per_rev = tau, gain, ticks_per_rev
        self.resistance, self.ke, self.gear = resistance, ke, gear
        self.omega = [0.0, 0.0]  # [rad/s]
        self.angle = [0.0, 0.0]  # [rad]
        self.voltage = (0.0, 0.0)
        self.setpoint = (0.0, 0.0)
        self.actuations = 0

    def encoder_ticks(self):
        return tuple(math.floor(a / (2 * math.pi) * self.ticks_per_rev) for a in self.angle)

    def motor_currents(self):
        return tuple(
            0.0 if v is None else (v - self.ke * self.gear * w) / self.resistance
            for v, w in zip(self.voltage, self.omega, strict=True)
        )

    def actuate(self, voltage, setpoint):
        self.voltage, self.setpoint = tuple(voltage), tuple(setpoint)
        self.actuations += 1

    def advance(self, h):
        decay = math.exp(-h / self.tau)
        for i in range(2):
            if self.voltage[i] is None:  # coasting: no torque, no friction in this model
                self.angle[i] += self.omega[i] * h
                continue
            target = self.gain * self.voltage[i]
            self.angle[i] += target * h + (self.omega[i] - target) * self.tau * (1 - decay)
            self.omega[i] = target + (self.omega[i] - target) * decay


@contextmanager
def lockstep_node(scenario, frames_path=None):
    """The runner's whole robot on a private lockstep channel, and a factory of more buses on
    it (everything closed on exit)."""
    channel = f"faults-run-{uuid.uuid4().hex}"
    with ExitStack() as stack:

        def open_bus():
            return lockstep_bus(channel)

        def extra_bus():
            return stack.enter_context(open_bus())

        yield build_node(scenario, ROLES, open_bus, stack, frames_path), extra_bus


def run_tasks(node, duration, *extra):
    """Run the node's tasks and ``extra`` ones (PeriodicTask) for ``duration`` [s]."""
    Scheduler(SimClock(), node.tasks() + list(extra)).run(duration)
    node.drain(0.0)


def probe(name, rate_hz, fn):
    """A task that runs after every other task of its instant."""
    return PeriodicTask(name, rate_hz, fn, priority=100)


def logged(path):
    """(name, signals, timestamp, frame) of every frame in a log."""
    out = []
    for msg in can.LogReader(path):
        name, signals = CODEC.decode(msg.arbitration_id, msg.data)
        out.append((name, signals, msg.timestamp, msg))
    return out


def unicycle(q, u):
    """Eq. (1): d(x, y, theta)/dt for the inputs u = (v, omega)."""
    return np.array([u[0] * math.cos(q[2]), u[0] * math.sin(q[2]), u[1]])


def rk4_step(q, h, inputs):
    """One RK4 step of eq. (1); ``inputs(t_offset, q)`` gives (v, omega)."""
    k1 = unicycle(q, inputs(0.0, q))
    k2 = unicycle(q + h / 2 * k1, inputs(h / 2, q + h / 2 * k1))
    k3 = unicycle(q + h / 2 * k2, inputs(h / 2, q + h / 2 * k2))
    k4 = unicycle(q + h * k3, inputs(h, q + h * k3))
    return q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate(controller, reference, pose0, duration=30.0, rate_hz=100.0, noise=None, rng=None):
    """Closed loop with the control held between ticks.

    ``noise`` = (sigma_v [m/s], sigma_omega [rad/s], sigma_xy [m], sigma_theta [rad]) adds
    Gaussian input noise to the applied (v, omega) and output noise to the pose the controller
    sees. Returns times (n,), true poses (n, 3) and the controller outputs.
    """
    h = 1.0 / rate_hz
    n = round(duration * rate_hz)
    q = np.array(pose0, dtype=float)
    times, poses, outputs = [], [], []
    for k in range(n + 1):
        t = k * h
        seen = q if noise is None else q + rng.normal(0.0, [noise[2], noise[2], noise[3]])
        out = controller.compute(t, tuple(seen), reference)
        u = (out.v, out.omega)
        if noise is not None:
            u = u + rng.normal(0.0, noise[:2])
        times.append(t)
        poses.append(q)
        outputs.append(out)
        q = rk4_step(q, h, lambda _dt, _q, u=u: u)
    return np.array(times), np.array(poses), outputs


#: The address space a hostile-input run of ``hil`` may take [bytes]: the command itself needs
#: about 300 MiB (numpy, scipy, matplotlib, cantools loaded).
HOSTILE_MEMORY = 768 << 20


def hil_limited(*args, cwd, memory=HOSTILE_MEMORY, timeout=60):
    """Run ``python -m hil ARGS`` in ``cwd`` with its address space limited to ``memory`` bytes
    (RLIMIT_AS, so an unbounded read fails there instead of exhausting the machine); the
    CompletedProcess, text output captured. ``timeout`` [s] only guards against a hang."""

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout, preexec_fn=limit)  # fmt: skip


def one_error_line(done):
    """The one line a user error leaves on stderr (exit code 2, no traceback)."""
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


def foxglove_schema(title):
    """Foxglove's own JSON Schema of ``title`` (``foxglove.PoseInFrame``), from tests/data."""
    name = title.removeprefix("foxglove.")
    return json.loads((Path(__file__).parent / "data" / "foxglove" / f"{name}.json").read_text())


def cpu_contention():
    """Why other processes may have kept this one off the CPUs just now, or None: the kernel's
    CPU pressure (share of the last 10 s some runnable task waited for a CPU), else the load."""
    try:
        with open("/proc/pressure/cpu") as f:
            some = dict(kv.split("=") for kv in f.readline().split()[1:])
        if float(some["avg10"]) >= 10.0:
            return f"CPUs contended: tasks waited for one {some['avg10']} % of the last 10 s"
        return None
    except OSError:
        load = os.getloadavg()[0]
        return f"machine saturated: load {load:.1f}" if load >= os.cpu_count() else None


def start_hil(*args):
    """``hil ARGS`` in the background, its output piped."""
    return subprocess.Popen([sys.executable, "-m", "hil", *args], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip


def stop_hil(proc, timeout=20.0):
    """Stop ``proc`` as Ctrl-C does (if it still runs); its exit code, stdout and stderr."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


@contextmanager
def bus_serve():
    """``hil bus serve`` on a free loopback port: yields its ``ws://`` URL and a list for the
    processes that use it; whatever still runs on leaving is killed (the server last)."""
    server = start_hil("bus", "serve", "--port", "0")
    procs = []
    try:
        url = server.stdout.readline().strip()
        assert url.startswith("ws://127.0.0.1:"), url
        yield url, procs
    finally:
        for proc in (*procs, server):
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def wait_until(ready, proc, what, timeout=60.0):
    """Poll ``ready()`` until true; fails when ``proc`` exits first or ``timeout`` [s] passes."""
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"exited {proc.returncode} before {what}"
        assert time.monotonic() < deadline, f"never {what}"
        time.sleep(0.02)


class PoseSource(threading.Thread):
    """Stands for a pose sensor: PoseMeasurement at 30 Hz at a fixed pose (E2E protected), on a
    remote bus at ``url``."""

    def __init__(self, url):
        super().__init__(daemon=True)
        from hil.ecus.base import Ecu

        class Sensor(Ecu):
            node = "SENSOR"

            def tick(self, now):
                self.send("PoseMeasurement", {"X": 0.0, "Y": -0.06, "Theta": 0.15}, now)

        self.bus = can.Bus(interface="remote", channel=url)
        self.ecu = Sensor(self.bus, Codec(), 30.0)
        self.running = True

    def run(self):
        while self.running:
            self.ecu.tick(time.time())
            time.sleep(1 / 30)


class Cia402Bench:
    """The cia402 motor controller (two CANopen nodes) on a first-order wheel pair, a master's
    bus to talk to it with raw frames, ticked at 1 kHz (``scenario``: a cia402 one)."""

    def __init__(self, channel, scenario):
        from hil.sim.node import bus_contract, make_motor

        self.codec = bus_contract(scenario)
        self.wheels = FirstOrderWheels()
        self.server_bus = lockstep_bus(channel)
        self.host = lockstep_bus(channel)
        self.server = make_motor(scenario, self.server_bus, self.codec, self.wheels)
        self.now = 0.0
        self.heard: list[can.Message] = []

    def send(self, frame_id, data=b""):
        self.host.send(can.Message(arbitration_id=frame_id, is_extended_id=False,
                                   data=bytes(data), timestamp=self.now))  # fmt: skip

    def run(self, seconds, feed=None):
        """Tick for ``seconds``; ``feed(now)`` before each tick."""
        for _ in range(max(1, round(seconds * 1000))):
            if feed is not None:
                feed(self.now)
            self.server.tick(self.now)
            self.wheels.advance(0.001)
            self.now = round(self.now + 0.001, 9)
            while (msg := self.host.recv(timeout=0.0)) is not None:
                self.heard.append(msg)

    def frames(self, frame_id):
        return [m for m in self.heard if m.arbitration_id == frame_id]

    def close(self):
        self.server_bus.shutdown()
        self.host.shutdown()


class FakeClock:
    """Records the deadlines it is asked to wait for; it is always exactly on time."""

    def __init__(self):
        self.deadlines = []

    def start(self):
        pass

    def wait_until(self, t):
        self.deadlines.append(t)
        return t


class ListBus(can.BusABC):
    """A bus that keeps what it is sent; refuses frames with id ``refuse``."""

    def __init__(self, refuse=None):
        super().__init__(channel="list")
        self.sent = []
        self.refuse = refuse
        self._is_shutdown = True  # nothing to release

    def send(self, msg, timeout=None):
        if msg.arbitration_id == self.refuse:
            raise can.CanError("bus off")
        self.sent.append(msg)

    def _recv_internal(self, timeout):
        return None, False


def tracker_within(limit):
    """A check for after each tick of a tracker ECU: its last wheel commands are finite and
    within ``limit`` [rad/s], its pose estimate finite."""

    def check(tracker, now):
        sample = tracker.last
        if sample is not None:
            wheels = (sample.wheel_left, sample.wheel_right)
            assert all(math.isfinite(w) and abs(w) <= limit * (1 + 1e-12) for w in wheels)
            assert all(map(math.isfinite, sample.estimate))

    return check
