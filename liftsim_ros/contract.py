"""The topic contract: every topic the twin's graph publishes or listens to.

This table is the interface controller prototypes code against; the README's
topic table is generated from it (``liftsim topics``), the batch runner
writes exactly these topics, and the graph test checks the running graph
against it. Plain data: importing it loads no middleware.

Conventions
-----------
- Frames: ``hoistway`` (x = in-plane, y = out-of-plane, z = up from the bottom
  landing, fixed to the building's foundation), ``building`` (machine-room
  level, same axes), ``car`` (the car's IMU; z up).
- ``sensor_msgs/JointState`` is used as a stamped, named float vector: the
  names carry the quantity and its unit (``susp_car/in_plane/f1_hz``).
- Stamps are the publisher's ROS clock (sim time under ``use_sim_time``); the twin
  stamps its outputs with the instant they describe, the clock minus its input delay
  (20 ms by default).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True)
class QoS:
    """A QoS profile in rosbag2's vocabulary (history depth, reliability, durability)."""

    depth: int = 10
    reliability: str = "reliable"  # reliable | best_effort
    durability: str = "volatile"  # volatile | transient_local


SENSOR_QOS = QoS(depth=50, reliability="reliable", durability="volatile")
STATE_QOS = QoS(depth=10)
LATCHED_QOS = QoS(depth=1, durability="transient_local")


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # pkg/msg/Type
    rate: str
    units: str
    frame: str
    qos: QoS
    publisher: str
    description: str


SECTIONS = ("susp_car", "comp_car", "comp_cw", "susp_cw")
PLANES = ("in_plane", "out_of_plane")

#: frame ids (a topic whose frame is "-" carries an empty frame_id)
FRAME_HOISTWAY = "hoistway"
FRAME_BUILDING = "building"
FRAME_CAR = "car"

TOPICS: tuple[Topic, ...] = (
    Topic(
        "/clock",
        "rosgraph_msgs/msg/Clock",
        "100 Hz (sim time)",
        "s",
        "-",
        QoS(depth=1, reliability="best_effort"),
        "batch runner / player / demo clock",
        "simulation time for use_sim_time consumers",
    ),
    Topic(
        "/building/sway/accel",
        "sensor_msgs/msg/Imu",
        "live sensor rate (e.g. 50 Hz)",
        "m/s^2",
        "building",
        SENSOR_QOS,
        "building sensors / zenoh_bridge",
        "top-floor accelerometer: linear_acceleration x in-plane, y out-of-plane (input in live mode)",
    ),
    Topic(
        "/building/sway/displacement",
        "geometry_msgs/msg/Vector3Stamped",
        "50 Hz",
        "m",
        "building",
        SENSOR_QOS,
        "building_sway",
        "machine-room displacement S: x in-plane, y out-of-plane",
    ),
    Topic(
        "/building/sway/state",
        "sensor_msgs/msg/JointState",
        "50 Hz",
        "m, m/s, m/s^2",
        "building",
        SENSOR_QOS,
        "building_sway",
        "names in_plane, out_of_plane; position = S (m), velocity = dS/dt (m/s), effort = d2S/dt2 (m/s^2)",
    ),
    Topic(
        "/building/sway/estimate",
        "sensor_msgs/msg/JointState",
        "1 Hz",
        "Hz, m",
        "building",
        STATE_QOS,
        "building_sway",
        "position[] for names in_plane/freq_hz, in_plane/amplitude_m, out_of_plane/freq_hz, "
        "out_of_plane/amplitude_m, valid (1 or 0; an invalid estimate carries zeros)",
    ),
    Topic(
        "/drive/command",
        "std_msgs/msg/Float64",
        "on demand",
        "m",
        "hoistway",
        STATE_QOS,
        "controllers / operator / sway_operation / policy",
        "target car height (m above the bottom landing), accepted in [0, travel]; the drive replans "
        "smoothly from its current state under the speed limit in force and drops the rest of a scripted "
        "trip; a non-finite or out-of-shaft value is ignored with a WARN on /diagnostics",
    ),
    Topic(
        "/drive/speed_limit",
        "std_msgs/msg/Float64",
        "on demand",
        "m/s",
        "-",
        STATE_QOS,
        "controllers / sway_operation / policy",
        "speed limit (m/s), accepted in [min_speed_limit_m_s (0.1), rated speed]: above the rated speed "
        "capped to it, non-finite or below the minimum ignored (limit unchanged), either with a WARN "
        "saying so; an accepted limit replans the running leg and the rest of a scripted trip and stays "
        "in force for later commands until the next limit (the rated speed lifts it)",
    ),
    Topic(
        "/lift/trip_request",
        "std_msgs/msg/Float64",
        "on demand",
        "m",
        "hoistway",
        STATE_QOS,
        "operator / dispatcher",
        "a trip the dispatcher wants run: target car height (m above the bottom landing, in [0, travel]); "
        "the policy node asks its policy (approve_trip) and sends it to the drive (/drive/speed_limit, "
        "/drive/command) or holds it while the policy says wait or the car is out of service; one request "
        "pending at a time (a newer one replaces it); outside the shaft: ignored with a WARN",
    ),
    Topic(
        "/drive/encoder",
        "sensor_msgs/msg/JointState",
        "live drive rate",
        "m, m/s",
        "hoistway",
        SENSOR_QOS,
        "drive encoder (live mode)",
        "name car: position (m), velocity (m/s); followed instead of planning",
    ),
    Topic(
        "/drive/state",
        "trajectory_msgs/msg/JointTrajectory",
        "100 Hz",
        "m, m/s, m/s^2, m/s^3",
        "hoistway",
        STATE_QOS,
        "drive_profile",
        "joint car; one point: positions = height, velocities, accelerations, effort = jerk",
    ),
    Topic(
        "/drive/plan",
        "trajectory_msgs/msg/JointTrajectory",
        "on every (re)plan, latched",
        "m, m/s, m/s^2, s",
        "hoistway",
        LATCHED_QOS,
        "drive_profile",
        "the whole planned trip: one point per phase boundary (constant jerk between points); "
        "header.stamp = plan start time",
    ),
    Topic(
        "/twin/rope/modal_state",
        "sensor_msgs/msg/JointState",
        "100 Hz",
        "m, m/s",
        "hoistway",
        STATE_QOS,
        "twin",
        "names <section>/<plane>/q<n>_m: position = Galerkin sine amplitude, velocity = its rate",
    ),
    Topic(
        "/twin/rope/envelope",
        "sensor_msgs/msg/JointState",
        "10 Hz",
        "m",
        "hoistway",
        STATE_QOS,
        "twin",
        "per <section>/<plane>: worst_m (largest |V - xi| now), worst_z_m (its height), envelope_m "
        "(running max since start); <section>/radial_m",
    ),
    Topic(
        "/twin/rope/frequencies",
        "sensor_msgs/msg/JointState",
        "10 Hz",
        "Hz",
        "-",
        STATE_QOS,
        "twin",
        "<section>/<plane>/f<n>_hz instantaneous rope frequencies; car_side/<plane>/f<k>_hz coupled; vertical/f<k>_hz",
    ),
    Topic(
        "/twin/car/imu",
        "sensor_msgs/msg/Imu",
        "100 Hz",
        "m/s^2",
        "car",
        SENSOR_QOS,
        "twin",
        "virtual car accelerometer: x in-plane, y out-of-plane, z vertical specific force (includes +g)",
    ),
    Topic(
        "/twin/car/vibration",
        "sensor_msgs/msg/Imu",
        "256 Hz (twin vibration_rate_hz)",
        "m/s^2",
        "car",
        SENSOR_QOS,
        "twin",
        "the car accelerometer of /twin/car/imu on a uniform grid from the integrator's dense output, "
        "for the ISO 18738-1 weightings (> 200 Hz); published in bursts at the twin's rate",
    ),
    Topic(
        "/twin/rope/markers",
        "visualization_msgs/msg/MarkerArray",
        "10 Hz",
        "m",
        "hoistway",
        STATE_QOS,
        "twin",
        "one LINE_STRIP per rope section (displacement magnified, see marker text), car and counterweight cubes",
    ),
    Topic(
        "/twin/forecast",
        "sensor_msgs/msg/JointState",
        "on every new plan",
        "m, s",
        "hoistway",
        LATCHED_QOS,
        "twin",
        "<section>/<plane>/worst_m, .../at_time_s, .../at_car_height_m predicted for the planned trip "
        "under the current sway estimate; header.stamp = the plan's stamp; redone when the estimate moves",
    ),
    Topic(
        "/twin/risk/resonance",
        "sensor_msgs/msg/JointState",
        "1 Hz and on level change",
        "-",
        "-",
        STATE_QOS,
        "resonance_monitor",
        "<section>/<plane>/level for every monitored section and plane, then car_side/<plane>/level "
        "(0 OK, 1 WARN, 2 ERROR); the same names in the same order in every message",
    ),
    Topic(
        "/twin/risk/impact",
        "sensor_msgs/msg/JointState",
        "1 Hz and on level change",
        "m, -",
        "-",
        STATE_QOS,
        "impact_monitor",
        "<section>/margin_m (clearance left, m; < 0 in contact) and <section>/level (0 OK, 1 WARN, 2 ERROR) "
        "for every section with clearances; the same names in the same order in every message",
    ),
    Topic(
        "/twin/ride_quality",
        "sensor_msgs/msg/JointState",
        "on trip end",
        "m/s^2, m/s^3, m/s",
        "-",
        STATE_QOS,
        "ride_quality_monitor",
        "ISO 18738-1 figures of the last trip (names carry units), plus trip_start_s, trip_end_s, "
        "trip_start_height_m, trip_end_height_m, input_rate_hz",
    ),
    Topic(
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        "1 Hz and on level change",
        "-",
        "-",
        STATE_QOS,
        "every node",
        "status of each node and monitor: levels OK/WARN/ERROR/STALE with key-values",
    ),
    Topic(
        "/controller/step",
        "std_msgs/msg/Header",
        "each control period (gated lock-step)",
        "s",
        "-",
        STATE_QOS,
        "controller gate",
        "the gated lock-step clock stands at header.stamp (a multiple of the control period) and waits for "
        "/controller/answer with that stamp before it advances; re-sent while it waits",
    ),
    Topic(
        "/controller/answer",
        "std_msgs/msg/Header",
        "once per /controller/step",
        "s",
        "-",
        STATE_QOS,
        "controllers / policy / example_controller",
        "a controller has acted on the control period header.stamp (publish its actions first); frame_id = "
        "the controller's name (a gate waiting for several controllers counts distinct names)",
    ),
)


#: Transforms (frames documented in :mod:`liftsim_ros.tf`). ``tf2_msgs`` has no wheel for this
#: ROS install, so they are not on DDS: the batch runner and the recorder write them into every
#: bag (from ``/drive/state`` and ``/building/sway/state``) and the Foxglove view serves them.
TF_TOPICS: tuple[Topic, ...] = (
    Topic(
        "/tf",
        "tf2_msgs/msg/TFMessage",
        "with /drive/state (100 Hz)",
        "m",
        "building, hoistway",
        QoS(depth=100),
        "batch runner / recorder / foxglove view",
        "hoistway->car, hoistway->counterweight (drive), building->machine_room (sway)",
    ),
    Topic(
        "/tf_static",
        "tf2_msgs/msg/TFMessage",
        "once, latched",
        "m",
        "building",
        QoS(depth=1, durability="transient_local"),
        "batch runner / recorder / foxglove view",
        "building->hoistway, machine_room->building_accel, car->car_imu",
    ),
)


# ---------------------------------------------------------------------------
# names of the named-vector (JointState) topics
# ---------------------------------------------------------------------------

#: a well-formed name: lower-case words of [a-z0-9_] joined by "/"
WELL_FORMED_NAME = re.compile(r"^[a-z0-9_]+(?:/[a-z0-9_]+)*$")
CAR_SIDE = "car_side"

_PLACEHOLDERS = {
    "section": "(?P<section>" + "|".join(SECTIONS) + ")",
    "plane": "(?P<plane>" + "|".join(PLANES) + ")",
    "n": "(?P<n>[1-9][0-9]*)",
}


class MalformedName(ValueError):
    """A name on a named-vector topic that is not a well-formed name at all."""


@dataclass(frozen=True)
class NamePattern:
    """One kind of name on a topic, e.g. ``{section}/{plane}/worst_m``: ``key`` is its fixed part
    (``worst_m``) that readers and writers refer to; ``{section}``, ``{plane}`` and ``{n}`` (a mode or
    order number from 1) are placeholders."""

    key: str
    template: str
    regex: re.Pattern[str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pat = re.escape(self.template)
        for ph, rx in _PLACEHOLDERS.items():
            pat = pat.replace(re.escape("{" + ph + "}"), rx)
        object.__setattr__(self, "regex", re.compile(f"^{pat}$"))

    def name(self, section: str = "", plane: str = "", n: int = 0) -> str:
        return self.template.format(section=section, plane=plane, n=n)


@dataclass(frozen=True)
class ParsedName:
    """A known name taken apart: its pattern's key and the placeholder values it carries."""

    key: str
    section: str = ""
    plane: str = ""
    n: int = 0


@dataclass(frozen=True)
class NameSchema:
    """The names a named-vector topic may carry.

    Writers build names with :meth:`name`; readers call :meth:`parse`, which returns the
    :class:`ParsedName` of a known name, ``None`` for a well-formed name the schema does not know
    (a newer writer's field, or an unknown section: readers skip it, so adding a name breaks no
    reader) and raises :class:`MalformedName` for anything else.
    """

    topic: str
    patterns: tuple[NamePattern, ...]

    def pattern(self, key: str) -> NamePattern:
        for p in self.patterns:
            if p.key == key:
                return p
        raise KeyError(f"{self.topic}: no name pattern {key!r}")

    def name(self, key: str, section: str = "", plane: str = "", n: int = 0) -> str:
        return self.pattern(key).name(section, plane, n)

    def names(self, key: str, sections: Iterable[str] = ("",), planes: Iterable[str] = ("",),
              n: Iterable[int] = (0,)) -> list[str]:  # fmt: skip
        """Names of one pattern, planes outermost, then sections, then n."""
        p = self.pattern(key)
        return [p.name(s, pl, k) for pl in planes for s in sections for k in n]

    def parse(self, name: str) -> ParsedName | None:
        if not isinstance(name, str) or not WELL_FORMED_NAME.match(name):
            raise MalformedName(f"{self.topic}: name {name!r} is not a well-formed name (lower-case [a-z0-9_] words "
                                "joined by '/')")  # fmt: skip
        for p in self.patterns:
            mt = p.regex.match(name)
            if mt is not None:
                g = mt.groupdict()
                return ParsedName(p.key, g.get("section") or "", g.get("plane") or "", int(g.get("n") or 0))
        return None

    def known(self, names: Sequence[str], values: Sequence[float]) -> list[tuple[ParsedName, str, float]]:
        """(parsed, name, value) of every known name; raises ValueError on a length mismatch or a
        malformed name, skips unknown well-formed names."""
        if len(names) != len(values):
            raise ValueError(f"{self.topic}: {len(names)} names but {len(values)} values")
        out = []
        for name, value in zip(names, values, strict=True):
            parsed = self.parse(name)
            if parsed is not None:
                out.append((parsed, name, float(value)))
        return out


def _schema(topic_name: str, *patterns: tuple[str, str]) -> NameSchema:
    return NameSchema(topic_name, tuple(NamePattern(k, t) for k, t in patterns))


_SECTION_PLANE = "{section}/{plane}/"
SCHEMAS: dict[str, NameSchema] = {
    s.topic: s
    for s in (
        _schema("/building/sway/state", ("plane", "{plane}")),
        _schema(
            "/building/sway/estimate",
            ("freq_hz", "{plane}/freq_hz"), ("amplitude_m", "{plane}/amplitude_m"), ("valid", "valid"),
        ),
        _schema("/drive/encoder", ("car", "car")),
        _schema("/twin/rope/modal_state", ("q_m", _SECTION_PLANE + "q{n}_m")),
        _schema(
            "/twin/rope/envelope",
            ("worst_m", _SECTION_PLANE + "worst_m"), ("worst_z_m", _SECTION_PLANE + "worst_z_m"),
            ("envelope_m", _SECTION_PLANE + "envelope_m"), ("radial_m", "{section}/radial_m"),
        ),
        _schema(
            "/twin/rope/frequencies",
            ("f_hz", _SECTION_PLANE + "f{n}_hz"), ("car_side_hz", CAR_SIDE + "/{plane}/f{n}_hz"),
            ("vertical_hz", "vertical/f{n}_hz"),
        ),
        _schema(
            "/twin/forecast",
            ("worst_m", _SECTION_PLANE + "worst_m"), ("at_time_s", _SECTION_PLANE + "at_time_s"),
            ("at_car_height_m", _SECTION_PLANE + "at_car_height_m"),
        ),
        _schema(
            "/twin/risk/resonance",
            ("level", _SECTION_PLANE + "level"), ("car_side_level", CAR_SIDE + "/{plane}/level"),
        ),
        _schema("/twin/risk/impact", ("margin_m", "{section}/margin_m"), ("level", "{section}/level")),
    )
}  # fmt: skip


def schema(topic_name: str) -> NameSchema:
    """The name schema of a named-vector topic."""
    try:
        return SCHEMAS[topic_name]
    except KeyError:
        raise KeyError(f"topic {topic_name!r} has no name schema in the contract") from None


def topic(name: str) -> Topic:
    for t in TOPICS + TF_TOPICS:
        if t.name == name:
            return t
    raise KeyError(f"topic {name!r} is not in the contract")


def frame_of(topic_name: str) -> str:
    """The frame_id the contract gives a topic ("" where the contract says "-")."""
    f = topic(topic_name).frame
    return "" if f == "-" else f


def markdown_table() -> str:
    """The README table of the contract."""
    rows = ["| topic | type | rate | units | frame | QoS | publisher | content |", "|---|---|---|---|---|---|---|---|"]
    for t in TOPICS:
        q = f"{t.qos.reliability}, {t.qos.durability}, depth {t.qos.depth}"
        rows.append(
            f"| `{t.name}` | `{t.type}` | {t.rate} | {t.units} | {t.frame} | {q} | {t.publisher} | {t.description} |"
        )
    return "\n".join(rows)
