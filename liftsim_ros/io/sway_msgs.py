"""Building-sway topics: ``/building/sway/displacement``, ``/building/sway/state``, ``/building/sway/estimate``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState

from liftsim_ros.contract import FRAME_BUILDING, PLANES, schema
from liftsim_ros.io.named_vector import Vec, named_values, named_vector_msg
from liftsim_ros.io.ros_time import header, time_to_ns
from liftsim_ros.monitors.resonance import parse_sway_estimate


def sway_displacement_msg(t_ns: int, disp_xy_m: Vec) -> Vector3Stamped:
    """/building/sway/displacement: x in-plane, y out-of-plane (m), z = 0."""
    msg = Vector3Stamped(header=header(t_ns, FRAME_BUILDING))
    msg.vector.x = float(disp_xy_m[0])
    msg.vector.y = float(disp_xy_m[1])
    return msg


def sway_displacement_from_msg(msg: Vector3Stamped) -> tuple[int, tuple[float, float]]:
    return time_to_ns(msg.header.stamp), (float(msg.vector.x), float(msg.vector.y))


def sway_state_msg(t_ns: int, sway23: np.ndarray) -> JointState:
    """/building/sway/state from the (2, 3) array [[S, dS, ddS] in-plane, out-of-plane]."""
    s = np.asarray(sway23, dtype=float).reshape(2, 3)
    return named_vector_msg(t_ns, FRAME_BUILDING, PLANES, s[:, 0], s[:, 1], s[:, 2])


def sway_state_from_msg(msg: JointState) -> tuple[int, np.ndarray]:
    """(t_ns, (2, 3) array) from /building/sway/state; raises ValueError if a plane is missing."""
    out = np.empty((2, 3))
    for k, field in enumerate(("position", "velocity", "effort")):
        vals = named_values(msg, field)
        for p, plane in enumerate(PLANES):
            if plane not in vals:
                raise ValueError(f"/building/sway/state: {field}[{plane}] missing")
            out[p, k] = vals[plane]
    return time_to_ns(msg.header.stamp), out


_ESTIMATE = schema("/building/sway/estimate")
#: the estimate's names in the order they are written
ESTIMATE_NAMES = (
    _ESTIMATE.name("freq_hz", plane=PLANES[0]),
    _ESTIMATE.name("amplitude_m", plane=PLANES[0]),
    _ESTIMATE.name("freq_hz", plane=PLANES[1]),
    _ESTIMATE.name("amplitude_m", plane=PLANES[1]),
    _ESTIMATE.name("valid"),
)


@dataclass(frozen=True)
class SwayEstimateValues:
    """/building/sway/estimate as plain values (freq Hz, amplitude m per plane)."""

    t_ns: int
    freq_hz: tuple[float, float]
    amplitude_m: tuple[float, float]
    valid: bool


def sway_estimate_msg(t_ns: int, freq_hz: Vec, amplitude_m: Vec, valid: bool) -> JointState:
    """An invalid estimate carries zeros and valid = 0 (never a made-up number, and no NaN:
    every value on the wire is finite)."""
    f = [float(x) if valid else 0.0 for x in freq_hz]
    a = [float(x) if valid else 0.0 for x in amplitude_m]
    return named_vector_msg(t_ns, FRAME_BUILDING, ESTIMATE_NAMES, [f[0], a[0], f[1], a[1], 1.0 if valid else 0.0])


def sway_estimate_from_msg(msg: JointState) -> SwayEstimateValues:
    """/building/sway/estimate by the one rule every reader uses
    (:func:`liftsim_ros.monitors.resonance.parse_sway_estimate`: the five names, other well-formed
    names skipped, ``valid`` 0 or 1, finite values >= 0 when valid); raises ConfigError (a ValueError)."""
    est = parse_sway_estimate(list(msg.name), list(msg.position))
    return SwayEstimateValues(time_to_ns(msg.header.stamp), est.freq_hz, est.amplitude_m, est.valid)


__all__ = [
    "ESTIMATE_NAMES",
    "SwayEstimateValues",
    "sway_displacement_from_msg",
    "sway_displacement_msg",
    "sway_estimate_from_msg",
    "sway_estimate_msg",
    "sway_state_from_msg",
    "sway_state_msg",
]
