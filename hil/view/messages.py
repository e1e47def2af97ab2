"""Foxglove messages as plain dicts (JSON-ready): planar poses, transforms and the scene.

Every pose is planar: (x, y) [m] in the frame's xy plane and the heading theta [rad] about z.
Times are [s] on the run's clock (simulated time in lockstep), written as ``{sec, nsec}``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from hil.view.schemas import PRIMITIVE_KINDS

Message = dict[str, Any]


def nanoseconds(t: float) -> int:
    """``t`` [s] as whole nanoseconds (0 for a negative time: MCAP's clock starts at 0)."""
    return max(0, round(t * 1e9))


def frame_nanoseconds(t: float) -> int:
    """A frame's time ``t`` [s] as whole nanoseconds, truncated as python-can's BLF writer
    keeps it (0 for a negative time)."""
    return max(0, int(t * 1e9))


def frame_fields(msg: Any) -> tuple[int, int, tuple[bool, bool, bool, bool], int, bytes]:
    """What a view takes of a CAN frame (a ``can.Message``): its :func:`frame_nanoseconds`,
    id, flags (extended, remote, fd, error), dlc and data."""
    flags = (msg.is_extended_id, msg.is_remote_frame, msg.is_fd, msg.is_error_frame)
    return frame_nanoseconds(msg.timestamp), msg.arbitration_id, flags, msg.dlc, bytes(msg.data)


def timestamp(t: float) -> dict[str, int]:
    sec, nsec = divmod(nanoseconds(t), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def pose(x: float, y: float, theta: float, z: float = 0.0) -> Message:
    """A pose at (x, y, z) [m] turned by theta [rad] about z."""
    half = 0.5 * theta
    return {
        "position": {"x": x, "y": y, "z": z},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)},
    }


def color(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


def cube(at: Message, size: Sequence[float], rgba: dict[str, float]) -> Message:
    """A box of ``size`` (x, y, z) [m] centred at pose ``at``."""
    return {"pose": at, "size": dict(zip("xyz", size, strict=True)), "color": rgba}


def cylinder(at: Message, size: Sequence[float], rgba: dict[str, float]) -> Message:
    """A cylinder along the z axis of pose ``at``, of ``size`` (diameter x, diameter y,
    height) [m]."""
    return {
        "pose": at,
        "size": dict(zip("xyz", size, strict=True)),
        "bottom_scale": 1.0,
        "top_scale": 1.0,
        "color": rgba,
    }


def line_loop(
    points: Iterable[tuple[float, float]], thickness: float, rgba: dict[str, float]
) -> Message:
    """A closed polyline through (x, y) points [m], ``thickness`` [m] wide."""
    return {
        "type": 1,  # LINE_LOOP
        "pose": pose(0.0, 0.0, 0.0),
        "thickness": thickness,
        "scale_invariant": False,
        "points": [{"x": x, "y": y, "z": 0.0} for x, y in points],
        "color": rgba,
        "colors": [],
        "indices": [],
    }


def entity(t: float, frame: str, name: str, locked: bool, **primitives: list[Message]) -> Message:
    """A ``foxglove.SceneEntity`` that lasts until replaced; ``primitives`` by kind (``cubes``,
    ``cylinders``, ``lines``, ...), the others empty. ``locked`` entities follow their frame."""
    unknown = set(primitives) - set(PRIMITIVE_KINDS)
    if unknown:
        raise ValueError(f"unknown primitive kinds {sorted(unknown)}")
    return {
        "timestamp": timestamp(t),
        "frame_id": frame,
        "id": name,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": locked,
        "metadata": [],
        **{kind: primitives.get(kind, []) for kind in PRIMITIVE_KINDS},
    }


def scene_update(entities: list[Message]) -> Message:
    """``foxglove.SceneUpdate`` adding (or replacing) ``entities``."""
    return {"deletions": [], "entities": entities}
