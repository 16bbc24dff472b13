"""Every topic codec of :mod:`liftsim_ros.contract` in one namespace (``from liftsim_ros.io import messages as m``).

The codecs live in one module per topic family; this module only gathers them, so a
node or the batch runner reads ``m.envelope_msg`` without knowing which family it is in.
Conventions at this I/O edge: time is integer nanoseconds ``t_ns`` (library code works
in float seconds); arrays are indexed ``[plane, section, mode]``; ``sensor_msgs/JointState``
is a stamped, named float vector whose readers look values up by name; diagnostic levels
are the plain ints of :mod:`liftsim_ros.levels` in library code.
"""

from __future__ import annotations

from liftsim_ros.contract import FRAME_BUILDING, FRAME_CAR, FRAME_HOISTWAY, frame_of
from liftsim_ros.io.diagnostics_msgs import (
    LEVEL_CONSTANTS,
    DiagnosticArray,
    DiagnosticStatus,
    diagnostic_status,
    diagnostic_values,
    diagnostics_msg,
    level_const,
    level_of,
)
from liftsim_ros.io.drive_msgs import (
    CAR_JOINT,
    PlanKnots,
    drive_state_from_msg,
    drive_state_msg,
    encoder_from_msg,
    encoder_msg,
    float64_msg,
    plan_from_msg,
    plan_msg,
)
from liftsim_ros.io.imu_msgs import (
    GRAVITY_M_S2,
    building_accel_msg,
    car_imu_msg,
    car_vibration_msg,
    imu_from_msg,
    imu_msg,
)
from liftsim_ros.io.named_vector import (
    Vec,
    grid,
    named_values,
    named_vector_msg,
    per_section_plane,
    plane_section_grids,
)
from liftsim_ros.io.risk_msgs import (
    impact_risk_msg,
    resonance_risk_msg,
    ride_quality_msg,
)
from liftsim_ros.io.ros_time import (
    NS_PER_S,
    clock_msg,
    header,
    ns_to_duration,
    ns_to_s,
    ns_to_time,
    s_to_ns,
    time_to_ns,
)
from liftsim_ros.io.sway_msgs import (
    ESTIMATE_NAMES,
    SwayEstimateValues,
    sway_displacement_from_msg,
    sway_displacement_msg,
    sway_estimate_from_msg,
    sway_estimate_msg,
    sway_state_from_msg,
    sway_state_msg,
)
from liftsim_ros.io.twin_msgs import (
    MARKER_NS,
    SECTION_X_M,
    EnvelopeValues,
    ForecastValues,
    FrequencyValues,
    envelope_from_msg,
    envelope_msg,
    forecast_from_msg,
    forecast_msg,
    frequencies_from_msg,
    frequencies_msg,
    modal_names,
    modal_state_from_msg,
    modal_state_msg,
    rope_markers_msg,
)
from liftsim_ros.levels import ERROR, LEVEL_NAMES, OK, STALE, WARN

__all__ = [
    "CAR_JOINT",
    "ERROR",
    "ESTIMATE_NAMES",
    "FRAME_BUILDING",
    "FRAME_CAR",
    "FRAME_HOISTWAY",
    "GRAVITY_M_S2",
    "LEVEL_CONSTANTS",
    "LEVEL_NAMES",
    "MARKER_NS",
    "NS_PER_S",
    "OK",
    "SECTION_X_M",
    "STALE",
    "WARN",
    "DiagnosticArray",
    "DiagnosticStatus",
    "EnvelopeValues",
    "ForecastValues",
    "FrequencyValues",
    "PlanKnots",
    "SwayEstimateValues",
    "Vec",
    "building_accel_msg",
    "car_imu_msg",
    "car_vibration_msg",
    "clock_msg",
    "diagnostic_status",
    "diagnostic_values",
    "diagnostics_msg",
    "drive_state_from_msg",
    "drive_state_msg",
    "encoder_from_msg",
    "encoder_msg",
    "envelope_from_msg",
    "envelope_msg",
    "float64_msg",
    "forecast_from_msg",
    "forecast_msg",
    "frame_of",
    "frequencies_from_msg",
    "frequencies_msg",
    "grid",
    "header",
    "impact_risk_msg",
    "imu_from_msg",
    "imu_msg",
    "level_const",
    "level_of",
    "modal_names",
    "modal_state_from_msg",
    "modal_state_msg",
    "named_values",
    "named_vector_msg",
    "ns_to_duration",
    "ns_to_s",
    "ns_to_time",
    "per_section_plane",
    "plan_from_msg",
    "plan_msg",
    "plane_section_grids",
    "resonance_risk_msg",
    "ride_quality_msg",
    "rope_markers_msg",
    "s_to_ns",
    "sway_displacement_from_msg",
    "sway_displacement_msg",
    "sway_estimate_from_msg",
    "sway_estimate_msg",
    "sway_state_from_msg",
    "sway_state_msg",
    "time_to_ns",
]
