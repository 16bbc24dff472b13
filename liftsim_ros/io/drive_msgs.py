"""Drive topics: ``/drive/state``, ``/drive/plan`` (as :class:`PlanKnots`), ``/drive/encoder``, the Float64 commands."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from liftsim_ros.contract import FRAME_HOISTWAY
from liftsim_ros.io.named_vector import Vec, named_values, named_vector_msg
from liftsim_ros.io.ros_time import NS_PER_S, header, ns_to_duration, s_to_ns, time_to_ns

#: the one joint of the drive's trajectory and encoder messages
CAR_JOINT = "car"


def float64_msg(x: float) -> Float64:
    return Float64(data=float(x))


def drive_state_msg(t_ns: int, state: Vec) -> JointTrajectory:
    """/drive/state: joint car, one point (positions = height, velocities, accelerations,
    effort = jerk), time_from_start = 0."""
    p, v, a, j = (float(x) for x in state[:4])
    msg = JointTrajectory(header=header(t_ns, FRAME_HOISTWAY), joint_names=[CAR_JOINT])
    pt = JointTrajectoryPoint(positions=[p], velocities=[v], accelerations=[a], effort=[j])
    msg.points = [pt]
    return msg


def drive_state_from_msg(msg: JointTrajectory) -> tuple[int, tuple[float, float, float, float]]:
    if not msg.points or not msg.points[0].positions:
        raise ValueError("/drive/state: needs one point with a position")
    pt = msg.points[0]

    def first(arr: Any) -> float:
        return float(arr[0]) if len(arr) else 0.0

    return time_to_ns(msg.header.stamp), (
        float(pt.positions[0]),
        first(pt.velocities),
        first(pt.accelerations),
        first(pt.effort),
    )


@dataclass(frozen=True)
class PlanKnots:
    """A drive plan as knots: times (s, same clock as the stamps), pos (m), vel (m/s), acc (m/s^2).

    Between knots the jerk is constant; ``liftsim_ros.physics.twin_core.PlanProfile(*knots)``
    rebuilds the trip exactly.
    """

    t_s: np.ndarray
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    acc_m_s2: np.ndarray

    @classmethod
    def of(cls, profile: Any) -> PlanKnots:
        """Knots of any profile with ``phases`` and ``sample`` (SCurveTrip, TripSequence, PlanProfile)."""
        knots = sorted({t for ph in profile.phases for t in ph[:2]})
        if not knots:
            t0 = float(getattr(profile, "t0_s", 0.0))
            pos = float(profile.sample(t0)[0])
            return cls(np.array([t0]), np.array([pos]), np.zeros(1), np.zeros(1))
        st = np.array([profile.sample(t)[:3] for t in knots], dtype=float)
        return cls(np.array(knots, dtype=float), st[:, 0], st[:, 1], st[:, 2])


def plan_msg(knots: PlanKnots) -> JointTrajectory:
    """/drive/plan: one point per knot; header.stamp = first knot (plan start),
    time_from_start relative to it. Positions, velocities, accelerations per knot;
    effort = jerk of the phase that starts at the knot (0 at the last)."""
    t = np.asarray(knots.t_s, dtype=float)
    t0_ns = s_to_ns(float(t[0]))
    msg = JointTrajectory(header=header(t0_ns, FRAME_HOISTWAY), joint_names=[CAR_JOINT])
    dt = np.diff(t)
    acc = np.asarray(knots.acc_m_s2, dtype=float)
    jerk = np.zeros(t.size)
    if t.size > 1:
        jerk[:-1] = np.where(dt > 0, np.diff(acc) / np.where(dt > 0, dt, 1.0), 0.0)
    pts = []
    for k in range(t.size):
        pts.append(
            JointTrajectoryPoint(
                positions=[float(knots.pos_m[k])],
                velocities=[float(knots.vel_m_s[k])],
                accelerations=[float(acc[k])],
                effort=[float(jerk[k])],
                time_from_start=ns_to_duration(s_to_ns(float(t[k])) - t0_ns),
            )
        )
    msg.points = pts
    return msg


def plan_from_msg(msg: JointTrajectory, epoch_ns: int = 0) -> PlanKnots:
    """Knots from /drive/plan: times in seconds of the stamp clock since ``epoch_ns``
    (0: absolute; a recent epoch keeps full float resolution on wall time)."""
    if not msg.points:
        raise ValueError("/drive/plan: no points")
    t0_ns = time_to_ns(msg.header.stamp) - int(epoch_ns)
    t = np.array([(t0_ns + time_to_ns(p.time_from_start)) / NS_PER_S for p in msg.points])
    pos = np.array([float(p.positions[0]) for p in msg.points])
    vel = np.array([float(p.velocities[0]) if len(p.velocities) else 0.0 for p in msg.points])
    acc = np.array([float(p.accelerations[0]) if len(p.accelerations) else 0.0 for p in msg.points])
    for name, arr in (("time", t), ("positions", pos), ("velocities", vel), ("accelerations", acc)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"/drive/plan: non-finite {name}")
    if np.any(np.diff(t) < 0):
        raise ValueError("/drive/plan: time_from_start must not decrease")
    return PlanKnots(t, pos, vel, acc)


def encoder_msg(t_ns: int, pos_m: float, vel_m_s: float) -> JointState:
    """/drive/encoder: name car, position (m), velocity (m/s)."""
    return named_vector_msg(t_ns, FRAME_HOISTWAY, [CAR_JOINT], [pos_m], [vel_m_s])


def encoder_from_msg(msg: JointState) -> tuple[int, float, float]:
    pos = named_values(msg, "position")
    vel = named_values(msg, "velocity")
    if CAR_JOINT not in pos:
        raise ValueError("/drive/encoder: no joint 'car'")
    return time_to_ns(msg.header.stamp), pos[CAR_JOINT], vel.get(CAR_JOINT, 0.0)


__all__ = [
    "CAR_JOINT",
    "PlanKnots",
    "drive_state_from_msg",
    "drive_state_msg",
    "encoder_from_msg",
    "encoder_msg",
    "float64_msg",
    "plan_from_msg",
    "plan_msg",
]
