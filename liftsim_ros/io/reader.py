"""Read rosbag2 MCAP bags: our own, ``ros2 bag record -s mcap``'s, or any ``ros2``-profile MCAP.

A bag is a directory (files listed by its ``metadata.yaml``, or every ``*.mcap`` in split
order if there is none, as after a killed recording) or a single ``.mcap`` file. Messages
come out as raw CDR in log-time order across all files; :mod:`liftsim_ros.io.cdr` turns
them into rclpy message objects. Files without a usable summary are recovered by a linear
scan with a :class:`BagRecoveryWarning` saying how many bytes were lost; a damaged chunk is
skipped with a warning naming its offset and message count, the rest is read; a
``metadata.yaml`` whose message counts disagree with the files is a warning too (the files
are what is read).
"""

from __future__ import annotations

import heapq
import re
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import NamedTuple

from liftsim_ros.errors import BagError
from liftsim_ros.io.mcap_file import BagRecoveryWarning, DamagedChunk, McapFile
from liftsim_ros.io.metadata import METADATA_FILE, BagMetadata, read_metadata
from liftsim_ros.io.qos import QosProfile, parse_qos_profiles

__all__ = ["BagMessage", "BagReader", "BagRecoveryWarning", "DamagedChunk", "TopicInfo"]

_SPLIT_INDEX = re.compile(r"_(\d+)\.mcap$")


class BagMessage(NamedTuple):
    """One message as stored: ``(topic, type_name, data, log_time_ns, publish_time_ns)``."""

    topic: str
    type_name: str  #: ``pkg/msg/Type``, the channel's schema name ("" if it has none)
    data: bytes  #: CDR bytes including the 4-byte encapsulation header
    log_time_ns: int  #: receive time, ns
    publish_time_ns: int  #: send time, ns


@dataclass(frozen=True)
class TopicInfo:
    """A topic over all files of a bag."""

    name: str
    type_name: str
    message_count: int
    serialization_format: str
    offered_qos_profiles: tuple[QosProfile, ...]
    type_description_hash: str


def _split_order(path: Path) -> tuple[int, str]:
    match = _SPLIT_INDEX.search(path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _bag_files(path: Path) -> tuple[list[Path], BagMetadata | None]:
    if path.is_file():
        return [path], None
    if not path.is_dir():
        raise BagError(f"{path}: no such bag directory or .mcap file")
    if (path / METADATA_FILE).is_file():
        metadata = read_metadata(path)
        where = path / METADATA_FILE
        if metadata.storage_identifier != "mcap":
            raise BagError(f"{where}: storage_identifier = {metadata.storage_identifier!r}: only mcap is read")
        if metadata.compression_mode not in ("", "none", "NONE"):
            raise BagError(
                f"{where}: compression_mode = {metadata.compression_mode!r}: rosbag2 file or "
                "message compression is not supported (MCAP chunk compression is)"
            )
        files = [path / Path(p).name for p in metadata.relative_file_paths]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f"{where}: relative_file_paths names missing files {missing}")
        return files, metadata
    files = sorted(path.glob("*.mcap"), key=_split_order)
    if not files:
        raise BagError(f"{path}: holds neither {METADATA_FILE} nor any .mcap file")
    return files, None


class BagReader:
    """Opens every file of a bag and reads its summaries (or scans files that have none).

    Args:
        path: a bag directory or one ``.mcap`` file.

    Raises:
        BagError: no bag there, a file is not MCAP or is corrupt; names the file and offset.

    Warns:
        BagRecoveryWarning: a file had no summary (a killed recording) and was scanned; a
            chunk is damaged (skipped, at open or while reading); ``metadata.yaml``'s message
            counts disagree with the files.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        paths, self.metadata = _bag_files(self.path)
        self._files: list[McapFile] = []
        try:
            for p in paths:
                self._files.append(McapFile(p))
        except BaseException:
            self.close()
            raise
        if self.metadata is not None:
            self._check_metadata_counts(self.metadata)

    def _check_metadata_counts(self, metadata: BagMetadata) -> None:
        where = self.path / METADATA_FILE
        in_files = {name: t.message_count for name, t in self.topics.items()}
        in_meta = {t.name: n for t, n in metadata.topics}
        if metadata.message_count != self.message_count:
            warnings.warn(
                f"{where}: message_count = {metadata.message_count}, but the files hold {self.message_count} "
                "messages; reading what the files hold",
                BagRecoveryWarning,
                stacklevel=3,
            )
            return
        differ = sorted(n for n in set(in_files) | set(in_meta) if in_files.get(n, 0) != in_meta.get(n, 0))
        if differ:
            name = differ[0]
            warnings.warn(
                f"{where}: topic {name} has message_count = {in_meta.get(name, 0)}, but the files hold "
                f"{in_files.get(name, 0)} ({len(differ)} topics disagree); reading what the files hold",
                BagRecoveryWarning,
                stacklevel=3,
            )

    @property
    def files(self) -> tuple[Path, ...]:
        return tuple(f.path for f in self._files)

    @property
    def recovered(self) -> bool:
        """True if any file was read by a linear scan for lack of a summary."""
        return any(f.recovered for f in self._files)

    @property
    def lost_bytes(self) -> int:
        """Bytes dropped at the ends of truncated files."""
        return sum(f.lost_bytes for f in self._files)

    @property
    def message_count(self) -> int:
        """Messages in the files (less those of damaged chunks found so far)."""
        return sum(f.message_count for f in self._files)

    @property
    def damaged_chunks(self) -> tuple[tuple[Path, DamagedChunk], ...]:
        """Chunks skipped because they cannot be decoded, with their file (found so far)."""
        return tuple((f.path, d) for f in self._files for d in f.damaged_chunks)

    @property
    def start_time_ns(self) -> int | None:
        """Log time of the first message, None for an empty bag."""
        return min((t for f in self._files if (t := f.start_time_ns) is not None), default=None)

    @property
    def end_time_ns(self) -> int | None:
        """Log time of the last message, None for an empty bag."""
        return max((t for f in self._files if (t := f.end_time_ns) is not None), default=None)

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Every topic with its type, total message count, QoS and type hash, in file order."""
        found: dict[str, TopicInfo] = {}
        for f in self._files:
            for cid, channel in f.channels.items():
                count = f.channel_message_counts.get(cid, 0)
                known = found.get(channel.topic)
                if known is not None:
                    found[channel.topic] = TopicInfo(
                        known.name,
                        known.type_name,
                        known.message_count + count,
                        known.serialization_format,
                        known.offered_qos_profiles,
                        known.type_description_hash,
                    )
                    continue
                schema = f.schema_of(channel)
                try:
                    qos = parse_qos_profiles(
                        channel.metadata.get("offered_qos_profiles", ""),
                        f"{f.path}: channel {channel.topic!r} offered_qos_profiles",
                    )
                except BagError as exc:
                    warnings.warn(str(exc), BagRecoveryWarning, stacklevel=2)
                    qos = ()
                found[channel.topic] = TopicInfo(
                    name=channel.topic,
                    type_name=schema.name if schema is not None else "",
                    message_count=count,
                    serialization_format=channel.message_encoding,
                    offered_qos_profiles=qos,
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                )
        return found

    def messages(
        self,
        topics: Iterable[str] | str | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in log-time order over all files.

        Args:
            topics: only these topics (one name or several); None for all.
            start_ns: only messages with ``log_time_ns >= start_ns``.
            end_ns: only messages with ``log_time_ns < end_ns``.

        Raises:
            BagError: a chunk cannot be decoded; names the file and the chunk's byte offset.
        """
        wanted = None
        if topics is not None:
            wanted = frozenset([topics] if isinstance(topics, str) else topics)
        if start_ns is not None and end_ns is not None and end_ns < start_ns:
            raise BagError(f"end_ns = {end_ns}: must not be before start_ns = {start_ns}")
        streams = [self._file_messages(f, wanted, start_ns, end_ns) for f in self._files]
        yield from heapq.merge(*streams, key=lambda m: m.log_time_ns)

    def __iter__(self) -> Iterator[BagMessage]:
        return self.messages()

    @staticmethod
    def _file_messages(
        f: McapFile, topics: frozenset[str] | None, start_ns: int | None, end_ns: int | None
    ) -> Iterator[BagMessage]:
        for channel, schema, message in f.messages(topics, start_ns, end_ns):
            yield BagMessage(
                channel.topic,
                schema.name if schema is not None else "",
                message.data,
                message.log_time,
                message.publish_time,
            )

    def close(self) -> None:
        for f in self._files:
            f.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
