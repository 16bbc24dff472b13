"""QoS profiles as rosbag2 stores them: ``offered_qos_profiles``.

Since rosbag2 metadata version 9 (Jazzy, Kilted) the policies are written as rmw's string
names (``keep_last``, ``reliable``, ``volatile``, ``automatic``) and durations as
``{sec, nsec}`` mappings; older bags (version ≤ 8) hold the rmw enum integers. Each MCAP
channel carries the profiles as a YAML string in its ``offered_qos_profiles`` metadata entry;
``metadata.yaml`` holds the same list as YAML structure.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from liftsim_ros.errors import BagError, ConfigError
from liftsim_ros.io import yaml_block
from liftsim_ros.timeunits import NS_PER_S

#: rmw's RMW_DURATION_INFINITE, {sec: 9223372036, nsec: 854775807}, in nanoseconds
DURATION_INFINITE_NS = 2**63 - 1
#: rmw's RMW_DURATION_UNSPECIFIED
DURATION_UNSPECIFIED_NS = 0


#: legal string values per policy, index = rmw enum value (for metadata version ≤ 8)
HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = (
    "system_default",
    "automatic",
    "manual_by_node",  # deprecated in rmw, kept so the enum index lines up
    "manual_by_topic",
    "unknown",
    "best_available",
)

#: durations Foxy-era rmw implementations used for "infinite"; read back as infinite
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF), (9223372036, 854775807)}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile. Durations are integer nanoseconds (``*_ns``).

    The defaults are what a default rclpy/rclcpp publisher (depth 10) offers and rosbag2
    records: keep_last 10, reliable, volatile, automatic liveliness, infinite durations.
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (
            ("history", HISTORY),
            ("reliability", RELIABILITY),
            ("durability", DURABILITY),
            ("liveliness", LIVELINESS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ConfigError(f"qos.{name}", value, f"must be one of {', '.join(allowed)}")
        if not isinstance(self.depth, int) or self.depth < 0:
            raise ConfigError("qos.depth", self.depth, "must be an integer ≥ 0")
        for name in ("deadline_ns", "lifespan_ns", "liveliness_lease_duration_ns"):
            value = getattr(self, name)
            if not isinstance(value, int) or not 0 <= value <= DURATION_INFINITE_NS:
                raise ConfigError(f"qos.{name}", value, "must be an integer in [0, 2**63 - 1] ns")

    def to_dict(self) -> dict[str, Any]:
        """The profile as rosbag2 (metadata version 9) lays it out, keys in rosbag2's order."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration_dict(self.deadline_ns),
            "lifespan": _duration_dict(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration_dict(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_dict(cls, item: Mapping[str, Any], source: str = "offered_qos_profiles") -> QosProfile:
        """Parse one profile in metadata version 9 (strings) or ≤ 8 (enum integers) form."""
        try:
            return cls(
                history=_policy(item["history"], HISTORY),
                depth=int(item["depth"]),
                reliability=_policy(item["reliability"], RELIABILITY),
                durability=_policy(item["durability"], DURABILITY),
                deadline_ns=_duration_ns(item["deadline"]),
                lifespan_ns=_duration_ns(item["lifespan"]),
                liveliness=_policy(item["liveliness"], LIVELINESS),
                liveliness_lease_duration_ns=_duration_ns(item["liveliness_lease_duration"]),
                avoid_ros_namespace_conventions=bool(item["avoid_ros_namespace_conventions"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise BagError(f"{source} = {dict(item)!r}: not a rosbag2 QoS profile ({exc!r})") from None


def _duration_dict(ns: int) -> dict[str, int]:
    return {"sec": ns // NS_PER_S, "nsec": ns % NS_PER_S}


def _duration_ns(node: Mapping[str, Any]) -> int:
    sec, nsec = int(node["sec"]), int(node["nsec"])
    if (sec, nsec) in _FOXY_INFINITE:
        return DURATION_INFINITE_NS
    return min(sec * NS_PER_S + nsec, DURATION_INFINITE_NS)


def _policy(value: Any, allowed: tuple[str, ...]) -> str:
    if isinstance(value, bool):
        raise ValueError(f"policy {value!r} is a boolean")
    if isinstance(value, int):
        return allowed[value] if 0 <= value < len(allowed) else "unknown"
    text = str(value).lower()
    return text if text in allowed else "unknown"


def dump_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The channel-metadata string: yaml-cpp's dump of the profile list (``[]`` if empty)."""
    return yaml_block.dump([p.to_dict() for p in profiles])


def qos_profiles_to_list(profiles: Iterable[QosProfile]) -> list[dict[str, Any]]:
    """The profile list as ``metadata.yaml`` (version 9) holds it."""
    return [p.to_dict() for p in profiles]


def parse_qos_profiles(
    value: str | Sequence[Mapping[str, Any]] | None, source: str = "offered_qos_profiles"
) -> tuple[QosProfile, ...]:
    """Profiles from a channel-metadata YAML string or a ``metadata.yaml`` list.

    Raises:
        BagError: the text is not YAML or an entry is not a QoS profile; the message names
            ``source``.
    """
    if value is None or value == "":
        return ()
    items: Any = value
    if isinstance(value, str):
        try:
            items = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise BagError(f"{source} = {value!r}: not YAML ({exc})") from None
    if items is None:
        return ()
    if not isinstance(items, list) or not all(isinstance(i, Mapping) for i in items):
        raise BagError(f"{source} = {value!r}: must be a YAML list of QoS mappings")
    return tuple(QosProfile.from_dict(i, source) for i in items)
