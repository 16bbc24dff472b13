"""Twin output topics: ``/twin/rope/modal_state``, ``/twin/rope/envelope``, ``/twin/rope/frequencies``,
``/twin/forecast`` and ``/twin/rope/markers``. Arrays are indexed ``[plane, section, ...]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from liftsim_ros.contract import FRAME_HOISTWAY, PLANES, SECTIONS, NameSchema, frame_of, schema
from liftsim_ros.io.named_vector import grid, named_values, named_vector_msg, per_section_plane, plane_section_grids
from liftsim_ros.io.ros_time import header, time_to_ns

_MODAL = schema("/twin/rope/modal_state")
_ENVELOPE = schema("/twin/rope/envelope")
_FREQUENCIES = schema("/twin/rope/frequencies")
_FORECAST = schema("/twin/forecast")


def modal_names(n_modes: int) -> list[list[list[str]]]:
    """names[plane][section][mode] = '<section>/<plane>/q<n>_m'."""
    return [[[_MODAL.name("q_m", s, p, n + 1) for n in range(n_modes)] for s in SECTIONS] for p in PLANES]


def modal_state_msg(t_ns: int, modal: np.ndarray, modal_rate: np.ndarray) -> JointState:
    """/twin/rope/modal_state from modal amplitudes and rates, shape (2, 4, N)."""
    q = np.asarray(modal, dtype=float)
    names = [n for plane in modal_names(q.shape[2]) for sec in plane for n in sec]
    return named_vector_msg(t_ns, FRAME_HOISTWAY, names, q.reshape(-1), np.asarray(modal_rate, dtype=float).reshape(-1))


def modal_state_from_msg(msg: JointState, n_modes: int) -> tuple[int, np.ndarray, np.ndarray]:
    names = modal_names(n_modes)
    pos, vel = named_values(msg), named_values(msg, "velocity")
    return (
        time_to_ns(msg.header.stamp),
        np.array([grid(pos, plane) for plane in names]),
        np.array([grid(vel, plane) for plane in names]),
    )


@dataclass(frozen=True)
class EnvelopeValues:
    """/twin/rope/envelope as arrays: worst_m, worst_z_m, envelope_m (2, 4); radial_m (4,)."""

    t_ns: int
    worst_m: np.ndarray
    worst_z_m: np.ndarray
    envelope_m: np.ndarray
    radial_m: np.ndarray


def envelope_msg(
    t_ns: int, worst_m: np.ndarray, worst_z_m: np.ndarray, envelope_m: np.ndarray, radial_m: np.ndarray
) -> JointState:
    """/twin/rope/envelope. ``envelope_m`` is the running max per plane and section, shape
    (2, 4) (reduce TwinCore.envelope_m over its points axis first)."""
    names, vals = plane_section_grids(
        _ENVELOPE, (("worst_m", worst_m), ("worst_z_m", worst_z_m), ("envelope_m", envelope_m))
    )
    names += [_ENVELOPE.name("radial_m", s) for s in SECTIONS]
    vals += [float(x) for x in np.asarray(radial_m, dtype=float).reshape(-1)]
    return named_vector_msg(t_ns, FRAME_HOISTWAY, names, vals)


def _grids(msg: JointState, schema: NameSchema, keys: tuple[str, ...]) -> list[np.ndarray]:
    """The (2 planes, 4 sections) arrays of ``{section}/{plane}/<key>`` names (NaN where absent)."""
    v = named_values(msg)
    return [grid(v, per_section_plane(schema, key)) for key in keys]


def envelope_from_msg(msg: JointState) -> EnvelopeValues:
    v = named_values(msg)
    radial = np.array([v.get(_ENVELOPE.name("radial_m", s), math.nan) for s in SECTIONS])
    worst, worst_z, env = _grids(msg, _ENVELOPE, ("worst_m", "worst_z_m", "envelope_m"))
    return EnvelopeValues(time_to_ns(msg.header.stamp), worst, worst_z, env, radial)


@dataclass(frozen=True)
class FrequencyValues:
    """/twin/rope/frequencies: rope_hz (2, 4, N); car_side_hz (2, K); vertical_hz (M,)."""

    t_ns: int
    rope_hz: np.ndarray
    car_side_hz: np.ndarray
    vertical_hz: np.ndarray


def frequencies_msg(
    t_ns: int, rope_hz: np.ndarray, car_side_hz: np.ndarray | None = None, vertical_hz: np.ndarray | None = None
) -> JointState:
    """/twin/rope/frequencies: ``<section>/<plane>/f<n>_hz``, ``car_side/<plane>/f<k>_hz``,
    ``vertical/f<k>_hz`` (the last two omitted when None)."""
    f = np.asarray(rope_hz, dtype=float)
    names = _FREQUENCIES.names("f_hz", SECTIONS, PLANES, range(1, f.shape[2] + 1))
    vals = [float(x) for x in f.reshape(-1)]
    if car_side_hz is not None:
        c = np.asarray(car_side_hz, dtype=float)
        names += _FREQUENCIES.names("car_side_hz", planes=PLANES, n=range(1, c.shape[1] + 1))
        vals += [float(x) for x in c.reshape(-1)]
    if vertical_hz is not None:
        vz = np.asarray(vertical_hz, dtype=float).reshape(-1)
        names += _FREQUENCIES.names("vertical_hz", n=range(1, vz.size + 1))
        vals += [float(x) for x in vz]
    return named_vector_msg(t_ns, frame_of("/twin/rope/frequencies"), names, vals)


def frequencies_from_msg(msg: JointState) -> FrequencyValues:
    """The arrays of /twin/rope/frequencies (names the schema does not know are skipped; a
    missing mode is NaN)."""
    rope: dict[tuple[int, int, int], float] = {}
    car: dict[tuple[int, int], float] = {}
    vert: dict[int, float] = {}
    for parsed, _, value in _FREQUENCIES.known(list(msg.name), list(msg.position)):
        if parsed.key == "f_hz":
            rope[(PLANES.index(parsed.plane), SECTIONS.index(parsed.section), parsed.n)] = value
        elif parsed.key == "car_side_hz":
            car[(PLANES.index(parsed.plane), parsed.n)] = value
        else:
            vert[parsed.n] = value
    n = max((k[2] for k in rope), default=0)
    kc = max((k[1] for k in car), default=0)
    kv = max(vert, default=0)
    r = np.array([[[rope.get((p, i, k), math.nan) for k in range(1, n + 1)] for i in range(len(SECTIONS))]
                  for p in range(2)])  # fmt: skip
    c = np.array([[car.get((p, k), math.nan) for k in range(1, kc + 1)] for p in range(2)]).reshape(2, kc)
    v = np.array([vert.get(k, math.nan) for k in range(1, kv + 1)])
    return FrequencyValues(time_to_ns(msg.header.stamp), r, c, v)


@dataclass(frozen=True)
class ForecastValues:
    """/twin/forecast: worst_m, at_time_s (s, stamp clock), at_car_height_m (m), shapes (2, 4);
    ``t_ns`` = the plan's start (its /drive/plan stamp)."""

    t_ns: int
    worst_m: np.ndarray
    at_time_s: np.ndarray
    at_car_height_m: np.ndarray


def forecast_msg(t_ns: int, worst_m: np.ndarray, at_time_s: np.ndarray, at_car_height_m: np.ndarray) -> JointState:
    """/twin/forecast (latched): ``<section>/<plane>/worst_m``, ``.../at_time_s`` (absolute, seconds
    of the stamp clock), ``.../at_car_height_m``; header.stamp = the plan's start."""
    names, vals = plane_section_grids(
        _FORECAST, (("worst_m", worst_m), ("at_time_s", at_time_s), ("at_car_height_m", at_car_height_m))
    )
    return named_vector_msg(t_ns, FRAME_HOISTWAY, names, vals)


def forecast_from_msg(msg: JointState) -> ForecastValues:
    worst, at_t, at_h = _grids(msg, _FORECAST, ("worst_m", "at_time_s", "at_car_height_m"))
    return ForecastValues(time_to_ns(msg.header.stamp), worst, at_t, at_h)


#: nominal x position (m, hoistway frame) of each rope section in the marker display
SECTION_X_M = {"susp_car": 0.0, "comp_car": 0.0, "comp_cw": 1.6, "susp_cw": 1.6}
_SECTION_COLOUR = {
    "susp_car": (0.9, 0.2, 0.2),
    "comp_car": (0.9, 0.6, 0.1),
    "comp_cw": (0.2, 0.5, 0.9),
    "susp_cw": (0.2, 0.8, 0.4),
}
MARKER_NS = "liftsim_ropes"


def rope_markers_msg(
    t_ns: int,
    z_m: np.ndarray,
    abs_m: np.ndarray,
    car_height_m: float,
    cw_height_m: float,
    magnify: float = 10.0,
) -> MarkerArray:
    """/twin/rope/markers: one LINE_STRIP per section (ids 0..3) with points
    (x0 + magnify·V, magnify·W, z), V, W the rope displacement in the foundation-fixed
    hoistway frame; car (id 10) and counterweight (id 11) CUBEs; a TEXT marker (id 20)
    naming the magnification. ``z_m`` (4, n), ``abs_m`` (2, 4, n)."""
    z = np.asarray(z_m, dtype=float)
    d = np.asarray(abs_m, dtype=float)
    hdr = header(t_ns, FRAME_HOISTWAY)
    markers = []
    for i, sec in enumerate(SECTIONS):
        m = Marker(header=hdr, ns=MARKER_NS, id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.scale.x = 0.05
        r, g, b = _SECTION_COLOUR[sec]
        m.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
        x0 = SECTION_X_M[sec]
        m.points = [
            Point(x=x0 + magnify * float(d[0, i, k]), y=magnify * float(d[1, i, k]), z=float(z[i, k]))
            for k in range(z.shape[1])
        ]
        markers.append(m)
    for mid, x0, h, (r, g, b) in ((10, 0.0, car_height_m, (0.7, 0.7, 0.7)), (11, 1.6, cw_height_m, (0.4, 0.4, 0.4))):
        m = Marker(header=hdr, ns=MARKER_NS, id=mid, type=Marker.CUBE, action=Marker.ADD)
        m.pose.position.x = x0
        m.pose.position.z = float(h)
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = 1.2, 1.2, 2.5
        m.color = ColorRGBA(r=r, g=g, b=b, a=0.8)
        markers.append(m)
    t = Marker(header=hdr, ns=MARKER_NS, id=20, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD)
    t.pose.position.x = 0.8
    t.pose.position.z = float(np.max(z)) + 3.0
    t.pose.orientation.w = 1.0
    t.scale.z = 2.0
    t.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    t.text = f"rope displacement x{magnify:g}"
    markers.append(t)
    return MarkerArray(markers=markers)


__all__ = [
    "MARKER_NS",
    "SECTION_X_M",
    "EnvelopeValues",
    "ForecastValues",
    "FrequencyValues",
    "envelope_from_msg",
    "envelope_msg",
    "forecast_from_msg",
    "forecast_msg",
    "frequencies_from_msg",
    "frequencies_msg",
    "modal_names",
    "modal_state_from_msg",
    "modal_state_msg",
    "rope_markers_msg",
]
