"""The channels of a run, as Foxglove and PlotJuggler open them, fed from what the run produces.

A :class:`RunView` turns the run's sources - the tracker's trace rows, the plant's true pose and
every CAN frame - into JSON messages on these topics, and hands each to its sinks (an MCAP file,
a live WebSocket server):

========================  ==========================  ==========================================
topic                     schema                      content
========================  ==========================  ==========================================
``/tf``                   foxglove.FrameTransform     world -> robot (true pose) and
                                                      world -> robot_estimate, per tick
``/pose/true``            foxglove.PoseInFrame        the plant's pose, per tracker tick
``/pose/estimate``        foxglove.PoseInFrame        the tracker's estimate, per tick
``/pose/measured``        foxglove.PoseInFrame        each PoseMeasurement frame
``/reference/path``       foxglove.PosesInFrame       the whole reference, once at the start
``/reference/pose``       foxglove.PoseInFrame        the reference at each tick
``/scene``                foxglove.SceneUpdate        robot body and wheels, its estimate's
                                                      outline, obstacles and workspace, once
``/tracking``             diffdrive_hil.Tracking      errors, speeds, setpoints, voltages, flags
``/can/raw``              diffdrive_hil.CanFrame      every frame: id, flags, dlc, data
``/can/<Message>``        diffdrive_hil.can.<Msg>     every frame of a DBC message, decoded
========================  ==========================  ==========================================

Log time is the time of what a message shows (the tick, the frame's timestamp), in ns of the
run's clock: simulated time in lockstep, so the same run gives the same messages. A frame's time
is truncated to the ns, as its BLF log keeps it, so that an export of the log (``hil export``)
gives the messages the run wrote.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol, cast

import can

from hil.can.codec import Codec
from hil.report.trace import TraceRow, TruthRow
from hil.scenario.sections import Scenario
from hil.view import encode, schemas
from hil.view import messages as fx

WORLD, ROBOT, ESTIMATE = "world", "robot", "robot_estimate"

#: The ``/tracking`` fields (the trace's columns) with their units.
TRACKING_FIELDS = {
    "e1": "along-track error in the robot frame [m] (eq. 5)",
    "e2": "cross-track error in the robot frame [m] (eq. 5)",
    "e3": "heading error [rad] (eq. 5)",
    "v_ff": "feedforward speed [m/s]", "omega_ff": "feedforward turn rate [rad/s]",
    "v": "commanded speed [m/s]", "omega": "commanded turn rate [rad/s]",
    "wheel_sp_left": "left wheel setpoint [rad/s]",
    "wheel_sp_right": "right wheel setpoint [rad/s]",
    "wheel_meas_left": "left wheel measured speed [rad/s]",
    "wheel_meas_right": "right wheel measured speed [rad/s]",
    "voltage_left": "left motor voltage [V]", "voltage_right": "right motor voltage [V]",
    "saturated": "1 when a setpoint was clipped", "degraded": "1 when the pose is stale",
    "enabled": "1 while the motor controllers accept commands",
}  # fmt: skip

_TRACKING_SLICE = slice(TraceRow._fields.index("e1"), None)
assert TraceRow._fields[_TRACKING_SLICE] == tuple(TRACKING_FIELDS)

#: Reference poses written into ``/reference/path`` at most.
PATH_POSES = 2000


class Sink(Protocol):
    """Where a run's messages go: channels by topic, then JSON payloads at log times [ns]."""

    def add_channel(self, topic: str, schema: schemas.Schema) -> int: ...

    def write(self, channel: int, log_time: int, payload: bytes) -> None: ...


def _json(message: dict[str, Any]) -> bytes:
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode()


class RunView:
    """The messages of one run on the topics above, written to every sink.

    Parameters
    ----------
    scenario : Scenario
        For the robot's body, the obstacles and the workspace.
    codec : Codec
        The run's bus contract, to decode frames.
    sinks : sequence of Sink
    reference : planner.Trajectory, optional
        The node's reference (a node without the tracker has none).

    The scene and the reference path are published before the first message, at its time.
    """

    def __init__(
        self, scenario: Scenario, codec: Codec, sinks: Sequence[Sink], reference: Any = None
    ) -> None:
        self.scenario, self.codec, self.reference = scenario, codec, reference
        self._begun = False
        self._topics: dict[str, tuple[tuple[Callable[[int, int, bytes], None], int], ...]] = {}
        for topic, schema in self._schemas().items():
            self._topics[topic] = tuple((s.write, s.add_channel(topic, schema)) for s in sinks)
        self._measured = {i.frame_id for i in codec.messages if i.template == "PoseMeasurement"}
        self._tracking = encode.Record(list(TRACKING_FIELDS))
        self._decoders = {
            info.frame_id: (f"/can/{info.name}", encode.Record(info.signals), info.length)
            for info in codec.messages
        }

    def _schemas(self) -> dict[str, schemas.Schema]:
        pose = schemas.POSE_IN_FRAME
        topics = {
            "/tf": schemas.FRAME_TRANSFORM, "/pose/true": pose, "/pose/estimate": pose,
            "/pose/measured": pose, "/reference/path": schemas.POSES_IN_FRAME,
            "/reference/pose": pose, "/scene": schemas.SCENE_UPDATE,
            "/tracking": schemas.tracking_schema(TRACKING_FIELDS), "/can/raw": schemas.CAN_FRAME,
        }  # fmt: skip
        for info in self.codec.messages:
            topics[f"/can/{info.name}"] = schemas.message_schema(info.name, info.units)
        return topics

    def _write(self, topic: str, log_time: int, payload: bytes) -> None:
        if not self._begun:
            self._begin(log_time)
        for write, channel in self._topics[topic]:
            write(channel, log_time, payload)

    def _begin(self, log_time: int) -> None:
        """The scene and, when the node has one, the whole reference, at ``log_time`` [ns]."""
        self._begun = True
        t = log_time * 1e-9
        self._write("/scene", log_time, _json(fx.scene_update(self._scene(t))))
        reference = self.reference
        if reference is not None:
            step = max(1, math.ceil(reference.t.size / PATH_POSES))
            path = encode.poses_in_frame(log_time, WORLD, reference.x[::step].tolist(),
                                         reference.y[::step].tolist(),
                                         reference.theta[::step].tolist())  # fmt: skip
            self._write("/reference/path", log_time, path)

    def trace(self, row: TraceRow) -> None:
        """One tracker tick: poses, transforms, the reference pose and ``/tracking``."""
        ns = fx.nanoseconds(row.t)
        if math.isfinite(row.x + row.y + row.theta):
            self._true_pose(ns, row.x, row.y, row.theta)
        x, y, theta = row.est_x, row.est_y, row.est_theta
        if math.isfinite(x + y + theta):
            self._write("/tf", ns, encode.frame_transform(ns, WORLD, ESTIMATE, x, y, theta))
            self._write("/pose/estimate", ns, encode.pose_in_frame(ns, WORLD, x, y, theta))
        reference = encode.pose_in_frame(ns, WORLD, row.ref_x, row.ref_y, row.ref_theta)
        self._write("/reference/pose", ns, reference)
        tracking = cast(tuple[float, ...], row[_TRACKING_SLICE])
        self._write("/tracking", ns, self._tracking.encode(ns, tracking))

    def truth(self, row: TruthRow) -> None:
        """The plant's pose on a node without the tracker."""
        self._true_pose(fx.nanoseconds(row.t), row.x, row.y, row.theta)

    def _true_pose(self, ns: int, x: float, y: float, theta: float) -> None:
        self._write("/tf", ns, encode.frame_transform(ns, WORLD, ROBOT, x, y, theta))
        self._write("/pose/true", ns, encode.pose_in_frame(ns, WORLD, x, y, theta))

    def frame(self, msg: can.Message, log_time: int | None = None) -> None:
        """One CAN frame: ``/can/raw`` always, decoded on ``/can/<Message>`` when it is a
        classic data frame of the contract with the DBC's length. ``log_time`` [ns] is its time
        as a log holds it (by default its timestamp truncated, as python-can's BLF writer
        keeps it)."""
        ns, frame_id, flags, dlc, data = fx.frame_fields(msg)
        self.frame_fields(ns if log_time is None else log_time, frame_id, flags, dlc, data)

    def frame_fields(
        self,
        ns: int,
        frame_id: int,
        flags: tuple[bool, bool, bool, bool],
        dlc: int,
        data: bytes | bytearray,
    ) -> None:
        """:meth:`frame` of a frame given by its fields: log time [ns], id, (extended, remote,
        fd, error), dlc and data."""
        self._write("/can/raw", ns, encode.can_frame(ns, frame_id, flags, dlc, data))
        if any(flags):
            return
        decoder = self._decoders.get(frame_id)
        if decoder is None or len(data) != decoder[2]:
            return
        topic, record, _ = decoder
        values = self.codec.decode(frame_id, data)[1]
        self._write(topic, ns, record.encode(ns, tuple(values.values())))
        if frame_id in self._measured:
            pose = encode.pose_in_frame(ns, WORLD, values["X"], values["Y"], values["Theta"])
            self._write("/pose/measured", ns, pose)

    def _scene(self, t: float) -> list[dict[str, Any]]:
        """The robot's body and wheels (in its frame), its estimate's outline, and the planning
        problem's obstacles and workspace (in the world)."""
        robot = self.scenario.robot
        r, half_track = robot.wheel_radius, 0.5 * robot.track_width
        length, width, height = robot.chassis_size
        dx, dz = robot.chassis_offset
        body = fx.cube(fx.pose(dx, 0.0, r + dz), (length, width, height), fx.color(0.2, 0.45, 0.8))
        upright = {"x": math.sqrt(0.5), "y": 0.0, "z": 0.0, "w": math.sqrt(0.5)}  # axis along y
        wheels = [
            fx.cylinder({"position": {"x": 0.0, "y": side * half_track, "z": r},
                         "orientation": upright}, (2 * r, 2 * r, robot.wheel_width),
                        fx.color(0.1, 0.1, 0.1))
            for side in (1.0, -1.0)
        ]  # fmt: skip
        outline = fx.cube(fx.pose(dx, 0.0, r + dz), (length, width, height),
                          fx.color(1.0, 0.6, 0.1, 0.35))  # fmt: skip
        entities = [
            fx.entity(t, ROBOT, "robot", True, cubes=[body], cylinders=wheels),
            fx.entity(t, ESTIMATE, "robot_estimate", True, cubes=[outline]),
        ]
        plan = self.scenario.reference.plan
        if self.scenario.reference.kind == "plan":
            pillars = [
                fx.cylinder(fx.pose(x, y, 0.15), (2 * radius, 2 * radius, 0.3),
                            fx.color(0.8, 0.2, 0.2, 0.8))
                for x, y, radius in plan.obstacles
            ]  # fmt: skip
            lines = []
            if plan.workspace is not None:
                x0, y0, x1, y1 = plan.workspace
                corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
                lines.append(fx.line_loop(corners, 0.02, fx.color(0.5, 0.5, 0.5)))
            entities.append(fx.entity(t, WORLD, "obstacles", False, cylinders=pillars, lines=lines))
        return entities
