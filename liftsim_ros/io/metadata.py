"""rosbag2's bag metadata (``metadata.yaml``, version 9) as plain data, written and read.

The same mapping, without the ``rosbag2_bagfile_information`` key, is the
``serialized_metadata`` entry of the ``rosbag2`` metadata record inside each MCAP file.
Times are integer nanoseconds: ``starting_time_ns`` since the epoch of the log clock,
``duration_ns`` from the first to the last message's log time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from liftsim_ros.errors import BagError
from liftsim_ros.io import yaml_block
from liftsim_ros.io.qos import QosProfile, parse_qos_profiles, qos_profiles_to_list

METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
STORAGE_IDENTIFIER = "mcap"
#: rosbag2's starting_time before the first message: std::chrono::nanoseconds::max()
NO_MESSAGES_START_NS = 2**63 - 1


@dataclass(frozen=True)
class TopicMetadata:
    """One topic: name, ``pkg/msg/Type``, ``cdr``, offered QoS and ``RIHS01_`` hash."""

    name: str
    type_name: str
    serialization_format: str = "cdr"
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ""


@dataclass(frozen=True)
class FileInformation:
    """One storage file of the bag; ``path`` is relative to the bag directory."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """Everything ``metadata.yaml`` holds."""

    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[tuple[TopicMetadata, int], ...]
    files: tuple[FileInformation, ...]
    ros_distro: str
    custom_data: Mapping[str, str] = field(default_factory=dict)
    compression_format: str = ""
    compression_mode: str = ""
    storage_identifier: str = STORAGE_IDENTIFIER
    version: int = METADATA_VERSION

    @property
    def relative_file_paths(self) -> tuple[str, ...]:
        return tuple(f.path for f in self.files)

    def to_dict(self) -> dict[str, Any]:
        """The mapping under ``rosbag2_bagfile_information``, keys in rosbag2's order."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": topic.name,
                        "type": topic.type_name,
                        "serialization_format": topic.serialization_format,
                        "offered_qos_profiles": qos_profiles_to_list(topic.offered_qos_profiles),
                        "type_description_hash": topic.type_description_hash,
                    },
                    "message_count": count,
                }
                for topic, count in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": list(self.relative_file_paths),
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                    "duration": {"nanoseconds": f.duration_ns},
                    "message_count": f.message_count,
                }
                for f in self.files
            ],
            "custom_data": dict(self.custom_data) if self.custom_data else None,
            "ros_distro": self.ros_distro,
        }

    def serialized(self) -> str:
        """The ``serialized_metadata`` text of the MCAP ``rosbag2`` metadata record."""
        return yaml_block.dump(self.to_dict())

    def to_yaml(self) -> str:
        """The text of ``metadata.yaml``, laid out as rosbag2 (yaml-cpp) writes it."""
        return yaml_block.dump({"rosbag2_bagfile_information": self.to_dict()}) + "\n"


def write_metadata(bag_dir: Path, metadata: BagMetadata) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (temporary file, then rename).

    Raises:
        BagError: it cannot be written (disk full, permissions); no temporary file is left.
    """
    path = bag_dir / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    try:
        tmp.write_text(metadata.to_yaml(), "utf-8")
        tmp.replace(path)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise BagError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    return path


def _get(node: Mapping[str, Any], key: str, source: str) -> Any:
    if not isinstance(node, Mapping) or key not in node:
        raise BagError(f"{source}: key {key!r} missing; rosbag2 metadata version 9 requires it")
    return node[key]


def parse_metadata(document: Mapping[str, Any], source: str) -> BagMetadata:
    """A :class:`BagMetadata` from the mapping under ``rosbag2_bagfile_information``.

    Accepts version 4 to 9 (older versions lack some keys, which then take defaults).

    Raises:
        BagError: a required key is missing or malformed; the message names ``source``.
    """
    version = int(_get(document, "version", source))
    if version > METADATA_VERSION:
        raise BagError(f"{source}: version = {version}: newer than {METADATA_VERSION}")
    topics = []
    for i, entry in enumerate(_get(document, "topics_with_message_count", source) or []):
        where = f"{source}: topics_with_message_count[{i}]"
        tm = _get(entry, "topic_metadata", where)
        qos = tm.get("offered_qos_profiles", "")
        topics.append(
            (
                TopicMetadata(
                    name=str(_get(tm, "name", where)),
                    type_name=str(_get(tm, "type", where)),
                    serialization_format=str(_get(tm, "serialization_format", where)),
                    offered_qos_profiles=parse_qos_profiles(qos, f"{where}.offered_qos_profiles"),
                    type_description_hash=str(tm.get("type_description_hash", "") or ""),
                ),
                int(_get(entry, "message_count", where)),
            )
        )
    paths: Sequence[str] = _get(document, "relative_file_paths", source) or []
    files = []
    for i, entry in enumerate(document.get("files") or []):
        where = f"{source}: files[{i}]"
        files.append(
            FileInformation(
                path=str(_get(entry, "path", where)),
                starting_time_ns=int(_get(entry, "starting_time", where)["nanoseconds_since_epoch"]),
                duration_ns=int(_get(entry, "duration", where)["nanoseconds"]),
                message_count=int(_get(entry, "message_count", where)),
            )
        )
    if not files:  # version < 5: only relative_file_paths
        files = [FileInformation(str(p), 0, 0, 0) for p in paths]
    return BagMetadata(
        starting_time_ns=int(_get(document, "starting_time", source)["nanoseconds_since_epoch"]),
        duration_ns=int(_get(document, "duration", source)["nanoseconds"]),
        message_count=int(_get(document, "message_count", source)),
        topics=tuple(topics),
        files=tuple(files),
        ros_distro=str(document.get("ros_distro", "") or ""),
        custom_data={str(k): str(v) for k, v in (document.get("custom_data") or {}).items()},
        compression_format=str(document.get("compression_format", "") or ""),
        compression_mode=str(document.get("compression_mode", "") or ""),
        storage_identifier=str(_get(document, "storage_identifier", source)),
        version=version,
    )


def read_metadata(bag_dir: Path) -> BagMetadata:
    """Parse ``bag_dir/metadata.yaml``.

    Raises:
        BagError: the file is missing, not YAML, or not rosbag2 metadata; names the file.
    """
    path = bag_dir / METADATA_FILE
    try:
        document = yaml.safe_load(path.read_text("utf-8"))
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise BagError(f"{path}: not YAML ({exc})") from None
    if not isinstance(document, Mapping) or "rosbag2_bagfile_information" not in document:
        raise BagError(f"{path}: top-level key 'rosbag2_bagfile_information' missing")
    return parse_metadata(document["rosbag2_bagfile_information"], str(path))
