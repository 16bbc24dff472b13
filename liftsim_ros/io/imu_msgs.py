"""Accelerometer topics (``sensor_msgs/Imu``): ``/building/sway/accel`` and the virtual car IMU ``/twin/car/imu``."""

from __future__ import annotations

from sensor_msgs.msg import Imu

from liftsim_ros.contract import FRAME_BUILDING, FRAME_CAR
from liftsim_ros.io.named_vector import Vec
from liftsim_ros.io.ros_time import header, time_to_ns

#: standard gravity added to the virtual car accelerometer's z (specific force)
GRAVITY_M_S2 = 9.81


def imu_msg(t_ns: int, acc_m_s2: Vec, frame_id: str) -> Imu:
    """An Imu carrying linear acceleration only (orientation and rates marked unknown)."""
    msg = Imu(header=header(t_ns, frame_id))
    msg.linear_acceleration.x = float(acc_m_s2[0])
    msg.linear_acceleration.y = float(acc_m_s2[1])
    msg.linear_acceleration.z = float(acc_m_s2[2]) if len(acc_m_s2) > 2 else 0.0
    oc = [0.0] * 9
    oc[0] = -1.0
    msg.orientation_covariance = oc
    msg.angular_velocity_covariance = oc
    return msg


def imu_from_msg(msg: Imu) -> tuple[int, tuple[float, float, float]]:
    a = msg.linear_acceleration
    return time_to_ns(msg.header.stamp), (float(a.x), float(a.y), float(a.z))


def building_accel_msg(t_ns: int, a_x: float, a_y: float) -> Imu:
    """/building/sway/accel (frame building): x in-plane, y out-of-plane (m/s^2)."""
    return imu_msg(t_ns, (a_x, a_y, 0.0), FRAME_BUILDING)


def car_imu_msg(t_ns: int, car_acc_m_s2: Vec, gravity_m_s2: float = GRAVITY_M_S2) -> Imu:
    """/twin/car/imu from the twin's car acceleration (in-plane, out-of-plane, vertical):
    z is the vertical specific force, acceleration + g."""
    a = [float(x) for x in car_acc_m_s2]
    return imu_msg(t_ns, (a[0], a[1], a[2] + gravity_m_s2), FRAME_CAR)



def car_vibration_msg(t_ns: int, car_acc_m_s2: Vec, gravity_m_s2: float = GRAVITY_M_S2) -> Imu:
    """/twin/car/vibration: one sample of the car accelerometer on the twin's vibration grid
    (as /twin/car/imu: z is the vertical specific force)."""
    return car_imu_msg(t_ns, car_acc_m_s2, gravity_m_s2)


__all__ = [
    "GRAVITY_M_S2",
    "building_accel_msg",
    "car_imu_msg",
    "car_vibration_msg",
    "imu_from_msg",
    "imu_msg",
]
