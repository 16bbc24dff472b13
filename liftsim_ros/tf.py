"""The twin's coordinate frames and their transforms (``/tf``, ``/tf_static``), without a middleware.

Frames (REP-105 style: one tree, z up, x in-plane, y out-of-plane, all axes parallel)
-------------------------------------------------------------------------------------
- ``building``: fixed; the *rest* position of the machine-room level (height H =
  ``installation.building.height_m`` above the bottom landing) on the hoistway axis. Root of
  the tree (a fixed frame for RViz / Foxglove). Sway vectors (``/building/sway/*``) are
  expressed in it.
- ``hoistway``: fixed to the foundation, origin at the bottom landing on the car's rope line;
  ``building → hoistway`` is static, translation (0, 0, −H). Rope markers, the drive state and
  the plan are in it.
- ``machine_room``: the swaying machine room, ``building → machine_room`` = (S_x, S_y, 0) with
  S the measured (or simulated) machine-room displacement of ``/building/sway/state``.
- ``building_accel``: the top-floor accelerometer, static identity child of ``machine_room``.
- ``car``: ``hoistway → car`` = (0, 0, h), h the car height of ``/drive/state`` (the car's
  lateral motion on its guides is not in TF; the markers show it).
- ``car_imu``: the virtual car accelerometer, static identity child of ``car``.
- ``counterweight``: ``hoistway → counterweight`` = (x_cw, 0, z_cw(h)) with z_cw from the
  shaft geometry and x_cw the markers' counterweight rope line.

``tf2_msgs`` has no wheel for this ROS install, so ``tf2_msgs/msg/TFMessage``
(``geometry_msgs/TransformStamped[] transforms``) is CDR-encoded here by hand
(:func:`tf_message_cdr`; the tests compare it with rosbags' and rclpy's encodings), and its ``.msg`` definition and type
description are vendored (:data:`liftsim_ros.io.schemas.VENDORED_PREFIX`), so bags and the
Foxglove view carry it with a proper ``ros2msg`` schema and RIHS01 hash. Nothing here publishes
on DDS: the transforms are *recorded* (batch runner, recorder) and *served* (Foxglove view),
computed by :class:`TfTracker` from the drive state and sway messages.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.geometry import ShaftGeometry

TF_TYPE = "tf2_msgs/msg/TFMessage"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
FRAME_BUILDING = "building"
FRAME_HOISTWAY = "hoistway"
FRAME_MACHINE_ROOM = "machine_room"
FRAME_BUILDING_ACCEL = "building_accel"
FRAME_CAR = "car"
FRAME_CAR_IMU = "car_imu"
FRAME_COUNTERWEIGHT = "counterweight"
#: x of the counterweight's rope line in ``hoistway`` (the markers' ``comp_cw`` / ``susp_cw`` x)
CW_X_M = 1.6
#: topics whose messages move the dynamic frames
DRIVE_TOPIC = "/drive/state"
SWAY_TOPIC = "/building/sway/state"


@dataclass(frozen=True)
class Transform:
    """``parent → child``: translation (m) and rotation quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation_m: tuple[float, float, float]
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class FrameGeometry:
    """What the transforms need from a case: machine-room height and the counterweight's height law."""

    machine_room_height_m: float
    travel_m: float
    cw_offset_m: float

    @classmethod
    def of(cls, case: LiftCase) -> FrameGeometry:
        geo = case.installation.geometry
        return cls(float(case.installation.building.height_m), float(geo.travel_m), float(geo.cw_offset_m))

    def cw_height_m(self, car_height_m: float) -> float:
        """Counterweight height (m above the bottom landing), as :meth:`ShaftGeometry.cw_height_m`."""
        return self.travel_m - car_height_m + self.cw_offset_m


def static_transforms(geo: FrameGeometry) -> list[Transform]:
    """``/tf_static``: building → hoistway, machine_room → building_accel, car → car_imu."""
    return [
        Transform(FRAME_BUILDING, FRAME_HOISTWAY, (0.0, 0.0, -geo.machine_room_height_m)),
        Transform(FRAME_MACHINE_ROOM, FRAME_BUILDING_ACCEL, (0.0, 0.0, 0.0)),
        Transform(FRAME_CAR, FRAME_CAR_IMU, (0.0, 0.0, 0.0)),
    ]


def dynamic_transforms(geo: FrameGeometry, car_height_m: float, sway_xy_m: tuple[float, float]) -> list[Transform]:
    """``/tf``: hoistway → car, hoistway → counterweight, building → machine_room."""
    h = float(car_height_m)
    return [
        Transform(FRAME_HOISTWAY, FRAME_CAR, (0.0, 0.0, h)),
        Transform(FRAME_HOISTWAY, FRAME_COUNTERWEIGHT, (CW_X_M, 0.0, geo.cw_height_m(h))),
        Transform(FRAME_BUILDING, FRAME_MACHINE_ROOM, (float(sway_xy_m[0]), float(sway_xy_m[1]), 0.0)),
    ]


_TIME = struct.Struct("<iI")
_TRANSFORM = struct.Struct("<7d")


def tf_message_cdr(t_ns: int, transforms: list[Transform]) -> bytes:
    """CDR bytes of a ``tf2_msgs/msg/TFMessage`` (every transform stamped ``t_ns``), exactly
    as rclpy's typesupport puts them on the wire: ``uint32`` count, then per
    ``geometry_msgs/TransformStamped`` the header (``int32 sec``, ``uint32 nanosec``, frame id),
    the child frame id and translation + rotation (7 ``float64``, aligned to 8)."""
    from liftsim_ros.io.cdr import CDR_LE_HEADER, align, encode_string

    buf = bytearray(CDR_LE_HEADER)
    buf.extend(struct.pack("<I", len(transforms)))
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    for tr in transforms:
        align(buf, 4)
        buf.extend(_TIME.pack(sec, nsec))
        encode_string(buf, tr.parent)
        encode_string(buf, tr.child)
        align(buf, 8)
        buf.extend(_TRANSFORM.pack(*tr.translation_m, *tr.rotation))
    return bytes(buf)


class TfTracker:
    """Turns the drive-state and sway stream into TF messages (CDR bytes), for any sink.

    :meth:`on_sway` keeps the latest machine-room displacement; :meth:`on_drive` returns the
    messages to write now: ``/tf_static`` once (the first time), then ``/tf`` with the car,
    the counterweight and the machine room. :meth:`feed` does the same from a topic's CDR.
    """

    def __init__(self, geo: FrameGeometry):
        self.geo = geo
        self.sway_xy_m = (0.0, 0.0)
        self.static_sent = False

    @classmethod
    def for_case(cls, case: LiftCase) -> TfTracker:
        ShaftGeometry(case.installation.geometry)  # (validates the geometry the heights come from)
        return cls(FrameGeometry.of(case))

    def on_sway(self, sway_xy_m: tuple[float, float]) -> None:
        self.sway_xy_m = (float(sway_xy_m[0]), float(sway_xy_m[1]))

    def _static(self, t_ns: int) -> list[tuple[str, bytes]]:
        if self.static_sent:
            return []
        self.static_sent = True
        return [(TOPIC_TF_STATIC, tf_message_cdr(t_ns, static_transforms(self.geo)))]

    def on_drive(self, t_ns: int, car_height_m: float) -> list[tuple[str, bytes]]:
        """(topic, CDR) to write at ``t_ns``: ``/tf_static`` the first time, and ``/tf``."""
        out = self._static(t_ns)
        out.append((TOPIC_TF, tf_message_cdr(t_ns, dynamic_transforms(self.geo, car_height_m, self.sway_xy_m))))
        return out

    def feed(self, topic: str, data: bytes) -> list[tuple[str, bytes]]:
        """The same from a recorded/received CDR message of :data:`DRIVE_TOPIC` or :data:`SWAY_TOPIC`
        (other topics: nothing). A message that does not decode gives nothing."""
        if topic not in (DRIVE_TOPIC, SWAY_TOPIC):
            return []
        from liftsim_ros.errors import BagError
        from liftsim_ros.io.cdr import deserialize

        try:
            msg: Any = deserialize(data, "trajectory_msgs/msg/JointTrajectory" if topic == DRIVE_TOPIC
                                   else "sensor_msgs/msg/JointState")  # fmt: skip
        except BagError:
            return []
        t_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        if topic == SWAY_TOPIC:
            if len(msg.position) >= 2:
                self.on_sway((msg.position[0], msg.position[1]))
            return []
        if not msg.points or not len(msg.points[0].positions):
            return []
        return self.on_drive(t_ns, float(msg.points[0].positions[0]))


def tf_topics() -> dict[str, Any]:
    """``{topic: QoS}`` of the TF topics in the contract's vocabulary (for bag writers)."""
    from liftsim_ros import contract

    return {TOPIC_TF: contract.QoS(depth=100), TOPIC_TF_STATIC: contract.QoS(depth=1, durability="transient_local")}
