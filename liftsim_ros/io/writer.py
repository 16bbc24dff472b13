"""Write rosbag2-compatible MCAP bags from raw CDR bytes, without any ROS middleware.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap``, ``<name>_1.mcap``, ... and a
``metadata.yaml``, as ``ros2 bag record -s mcap`` leaves it. Each file has profile ``ros2``,
one ``ros2msg`` schema per type (the full ``.msg`` text with its dependencies), one ``cdr``
channel per topic whose metadata holds ``offered_qos_profiles`` and ``topic_type_hash``, a
``rosbag2`` metadata record (written when the file opens and again when it closes), zstd
chunks with message indexes, and a summary section. Times are integer nanoseconds.

The mcap library's :class:`mcap.writer.Writer` does the record layout; this module wraps it.

A failing disk (``ENOSPC``, ``EIO``, ...) ends writing, not the bag: the failing file is cut
back to its last complete record (so every chunk in it is whole and readable, by a linear
scan since it has no summary), the counts are set back to the messages that file really
holds, :meth:`BagWriter.write` raises one :class:`~liftsim_ros.errors.BagError` saying so
(and again on every later call), and :meth:`BagWriter.finish` still writes a valid
``metadata.yaml``: room for it is held from the start by a small reserve file
(``.metadata.yaml.reserve``, :data:`METADATA_RESERVE_BYTES`) that is removed just before
``metadata.yaml`` is written.
"""

from __future__ import annotations

import errno
import os
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from mcap.writer import LIBRARY_IDENTIFIER as MCAP_LIBRARY_IDENTIFIER
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from liftsim_ros import __version__
from liftsim_ros.errors import BagError, ConfigError
from liftsim_ros.io.metadata import (
    NO_MESSAGES_START_NS,
    BagMetadata,
    FileInformation,
    TopicMetadata,
    write_metadata,
)
from liftsim_ros.io.qos import QosProfile, dump_qos_profiles
from liftsim_ros.io.schemas import (
    MessageDefinition,
    canonical_type_name,
    message_definition,
    type_description_hash,
)

PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
#: the library string in each file's Header record (rosbag2's reads ``libmcap <version>``)
LIBRARY = f"{MCAP_LIBRARY_IDENTIFIER} liftsim_ros.io/{__version__}"
#: rosbag2's MCAP plugin refuses to split files smaller than this
MIN_SPLIT_SIZE_BYTES = 1024
#: bytes a Message record adds to its payload: opcode, length, channel, sequence, two times
_MESSAGE_OVERHEAD_BYTES = 1 + 8 + 2 + 4 + 8 + 8
_UINT64_MAX = 2**64 - 1
#: bytes held on disk for metadata.yaml while a bag is written (ample for hundreds of topics)
METADATA_RESERVE_BYTES = 64 * 1024
RESERVE_FILE = ".metadata.yaml.reserve"
_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


@dataclass(frozen=True)
class WriterOptions:
    """How a bag is written.

    Attributes:
        chunk_size_bytes: uncompressed size at which a chunk is closed (MCAP C++ default 768 KiB).
        compression: chunk compression, ``zstd``, ``lz4`` or ``none``.
        max_file_size_bytes: start a new ``.mcap`` once the current one reaches this size;
            0 never splits by size, else ≥ 1024 (rosbag2's minimum).
        max_file_duration_ns: start a new file once a message's log time is more than this
            after the first message of the current file; 0 never splits by duration.
        ros_distro: written to ``metadata.yaml`` and the ``rosbag2`` record.
        custom_data: free key/value strings for ``metadata.yaml``'s ``custom_data``.
        library: the MCAP Header's library string.
        enable_crcs: write chunk and summary CRCs.
    """

    chunk_size_bytes: int = 768 * 1024
    compression: str = "zstd"
    max_file_size_bytes: int = 0
    max_file_duration_ns: int = 0
    ros_distro: str = "kilted"
    custom_data: Mapping[str, str] = field(default_factory=dict)
    library: str = LIBRARY
    enable_crcs: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.chunk_size_bytes, int) or self.chunk_size_bytes < 1:
            raise ConfigError("chunk_size_bytes", self.chunk_size_bytes, "must be an integer ≥ 1")
        if self.compression not in _COMPRESSION:
            raise ConfigError("compression", self.compression, "must be zstd, lz4 or none")
        size = self.max_file_size_bytes
        if not isinstance(size, int) or (size != 0 and size < MIN_SPLIT_SIZE_BYTES):
            raise ConfigError("max_file_size_bytes", size, f"must be 0 (no split) or ≥ {MIN_SPLIT_SIZE_BYTES}")
        duration = self.max_file_duration_ns
        if not isinstance(duration, int) or duration < 0:
            raise ConfigError("max_file_duration_ns", duration, "must be an integer ≥ 0 (0: none)")
        for key, value in self.custom_data.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise ConfigError(f"custom_data[{key!r}]", value, "keys and values must be str")


@dataclass
class _Topic:
    metadata: TopicMetadata
    definition: MessageDefinition
    message_count: int = 0


@dataclass
class _FileStats:
    path: str
    first_ns: int | None = None
    last_ns: int | None = None
    message_count: int = 0

    def add(self, log_time_ns: int) -> None:
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns, log_time_ns)
        self.last_ns = log_time_ns if self.last_ns is None else max(self.last_ns, log_time_ns)
        self.message_count += 1

    def info(self) -> FileInformation:
        if self.first_ns is None or self.last_ns is None:
            return FileInformation(self.path, NO_MESSAGES_START_NS, 0, 0)
        return FileInformation(self.path, self.first_ns, self.last_ns - self.first_ns, self.message_count)


class _FileStream:
    """The file under the mcap Writer: unbuffered (bytes go to the OS at once), every write whole
    or an OSError (no silent short write), its own position, and a ``truncate`` to cut back to.

    ``fault`` (tests): called with the byte count before each write; it may raise an OSError.
    """

    def __init__(self, path: Path, fault: Callable[[int], None] | None = None):
        self._f = path.open("wb", buffering=0)
        self._pos = 0
        self._fault = fault

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        total = len(view)
        if self._fault is not None:
            self._fault(total)
        while view:
            n = self._f.write(view)
            if not n:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            view = view[n:]
        self._pos += total
        return total

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here: every write already went to the OS."""

    def truncate(self, size: int) -> None:
        os.ftruncate(self._f.fileno(), size)
        self._f.seek(size)
        self._pos = size

    def close(self) -> None:
        self._f.close()


class _McapFile:
    """One open ``.mcap`` file: the mcap Writer, its schema and channel ids, a size estimate, and
    what is durably in it (the messages of complete chunks), to fall back to when a write fails."""

    def __init__(self, path: Path, options: WriterOptions, fault: Callable[[int], None] | None = None):
        self.path = path
        self._stream = _FileStream(path, fault)
        self.failed: OSError | None = None
        self._mcap = McapWriter(
            self._stream,  # type: ignore[arg-type]  # write/tell/flush/close is all it uses
            chunk_size=options.chunk_size_bytes,
            compression=_COMPRESSION[options.compression],
            enable_crcs=options.enable_crcs,
        )
        try:
            self._mcap.start(profile=PROFILE, library=options.library)
        except OSError:
            self._stream.close()
            raise
        self._schema_ids: dict[str, int] = {}
        self.channel_ids: dict[str, int] = {}
        self._stream_pos = self._stream.tell()
        self._pending_bytes = 0
        self._durable_pos = self._stream_pos  # end of the last complete record we know is written
        self._since_durable: list[tuple[str, int]] = []  # (topic, log time) of messages not yet durable

    def add_topic(self, topic: _Topic) -> None:
        meta = topic.metadata
        schema_id = self._schema_ids.get(meta.type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                name=meta.type_name,
                encoding=topic.definition.encoding,
                data=topic.definition.text.encode("utf-8"),
            )
            self._schema_ids[meta.type_name] = schema_id
        self.channel_ids[meta.name] = self._mcap.register_channel(
            topic=meta.name,
            message_encoding=meta.serialization_format,
            schema_id=schema_id,
            metadata={
                "offered_qos_profiles": dump_qos_profiles(meta.offered_qos_profiles),
                "topic_type_hash": meta.type_description_hash,
            },
        )

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, seq: int) -> None:
        """Add one message. Raises OSError when the file fails (then see :meth:`fail`)."""
        self._mcap.add_message(
            channel_id=self.channel_ids[topic],
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=seq,
        )
        self._since_durable.append((topic, log_time_ns))
        pos = self._stream.tell()
        if pos != self._stream_pos:  # a chunk holding this message (and all before) went to the OS
            self._stream_pos, self._pending_bytes = pos, 0
            self._mark_durable()
        else:
            self._pending_bytes += len(data) + _MESSAGE_OVERHEAD_BYTES

    def _mark_durable(self) -> None:
        self._durable_pos = self._stream.tell()
        self._since_durable.clear()

    def fail(self, exc: OSError) -> list[tuple[str, int]]:
        """After a failed write: cut the file back to its last complete record, close it; returns
        the (topic, log time) of the messages lost with the open chunk."""
        self.failed = exc
        lost = list(self._since_durable)
        self._since_durable.clear()
        try:
            self._stream.truncate(self._durable_pos)  # frees the partial chunk's blocks
        except OSError:
            pass  # the file keeps a partial record at its end: a linear scan drops it
        try:
            self._stream.close()
        except OSError:
            pass
        return lost

    def size_bytes(self) -> int:
        """Bytes written so far plus the open chunk's uncompressed size (an upper estimate)."""
        return self._stream_pos + self._pending_bytes

    def add_rosbag2_record(self, metadata: BagMetadata) -> None:
        self._mcap.add_metadata(
            "rosbag2",
            {"serialized_metadata": metadata.serialized(), "ROS_DISTRO": metadata.ros_distro},
        )

    def flush(self) -> None:
        """Close the open chunk and push everything to the operating system."""
        self._mcap.flush()
        self._stream_pos, self._pending_bytes = self._stream.tell(), 0
        self._mark_durable()

    def close(self, metadata: BagMetadata) -> None:
        """Write the rosbag2 record and the summary, close. Raises OSError when the file fails."""
        if self.failed is not None:
            return
        self.add_rosbag2_record(metadata)
        self._mcap.finish()
        self._mark_durable()
        self._stream.close()


def _check_time(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= _UINT64_MAX:
        raise BagError(f"{name} = {value!r}: must be integer nanoseconds in [0, 2**64)")
    return value


class BagWriter:
    """Writes one rosbag2 MCAP bag directory from CDR-serialised messages.

    Example::

        with BagWriter("bags/run1") as bag:
            bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
            bag.write("/clock", cdr_bytes, log_time_ns=stamp_ns)

    Args:
        path: the bag directory; it must not exist yet (rosbag2 never overwrites a bag).
        options: chunking, compression, splitting and metadata options.
        prefixes: install prefixes searched for ``.msg`` files (default: AMENT_PREFIX_PATH
            and sys.prefix).

        fault: (tests) called with the byte count before every write to a ``.mcap`` file; it
            may raise an OSError, as a full disk would.

    A write failure (disk full, I/O error) is a BagError from :meth:`write` naming the file
    and the cause; the bag keeps every complete chunk written before it and :meth:`finish`
    still writes a valid ``metadata.yaml`` with the counts of what the files hold.

    Not safe to share between processes; calls from several threads are serialised.
    """

    def __init__(
        self,
        path: str | Path,
        options: WriterOptions | None = None,
        *,
        prefixes: Sequence[Path] | None = None,
        fault: Callable[[int], None] | None = None,
    ):
        self.options = options if options is not None else WriterOptions()
        self.path = Path(path)
        self._prefixes = prefixes
        self._fault = fault
        if self.path.exists():
            raise BagError(f"{self.path}: bag directory already exists; rosbag2 never overwrites")
        try:
            self.path.mkdir(parents=True)
            (self.path / RESERVE_FILE).write_bytes(bytes(METADATA_RESERVE_BYTES))
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create the bag ({exc.strerror})") from None
        self._lock = threading.Lock()
        self._topics: dict[str, _Topic] = {}
        self._files: list[_FileStats] = []
        self._file: _McapFile | None = None
        self._finished: BagMetadata | None = None
        self._failure: str | None = None
        try:
            self._open_next_file()
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create the bag ({exc.strerror})") from None

    # -- public API ---------------------------------------------------------------------

    def add_topic(
        self,
        name: str,
        type_name: str,
        qos_profiles: Iterable[QosProfile] = (QosProfile(),),
        *,
        serialization_format: str = MESSAGE_ENCODING,
        definition: MessageDefinition | None = None,
        type_hash: str | None = None,
    ) -> None:
        """Declare a topic before writing to it.

        Args:
            name: fully qualified topic name, starting with ``/``.
            type_name: ``pkg/msg/Type``.
            qos_profiles: the QoS the publishers offered (rosbag2 records one per publisher).
            serialization_format: ``cdr`` for ROS 2 messages.
            definition: the schema; default built from the installed ``.msg`` files.
            type_hash: the ``RIHS01_`` hash; default computed from the installed type
                description, ``""`` if none is installed.

        Raises:
            BagError: bad name or type, a topic declared twice with another type, or the
                type's definition cannot be found.
        """
        if not isinstance(name, str) or not name.startswith("/") or len(name) < 2:
            raise BagError(f"topic = {name!r}: must be a fully qualified name starting with '/'")
        full_type = canonical_type_name(type_name)
        with self._lock:
            self._check_open()
            self._check_failure()
            existing = self._topics.get(name)
            if existing is not None:
                if existing.metadata.type_name != full_type:
                    raise BagError(
                        f"topic = {name!r}: already added with type "
                        f"{existing.metadata.type_name!r}, cannot add it as {full_type!r}"
                    )
                return
            if definition is None:
                definition = message_definition(full_type, self._prefixes)
            if type_hash is None:
                type_hash = type_description_hash(full_type, self._prefixes)
            topic = _Topic(
                TopicMetadata(
                    name=name,
                    type_name=full_type,
                    serialization_format=serialization_format,
                    offered_qos_profiles=tuple(qos_profiles),
                    type_description_hash=type_hash,
                ),
                definition,
            )
            assert self._file is not None
            self._file.add_topic(topic)
            self._topics[name] = topic

    def write(
        self,
        topic: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """Write one serialised message.

        Args:
            topic: a topic declared with :meth:`add_topic`.
            data: the CDR bytes exactly as received (encapsulation header included).
            log_time_ns: receive time, ns since the log clock's epoch (MCAP ``log_time``).
            publish_time_ns: send time in ns; default ``log_time_ns``.
            sequence: the publisher's sequence number, 0 if unknown.

        Raises:
            BagError: unknown topic, bad time, or the writer is finished.
        """
        _check_time("log_time_ns", log_time_ns)
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        _check_time("publish_time_ns", publish)
        payload = data if isinstance(data, bytes) else bytes(data)
        with self._lock:
            self._check_open()
            self._check_failure()
            entry = self._topics.get(topic)
            if entry is None:
                raise BagError(f"topic = {topic!r}: not added; call add_topic() before write()")
            try:
                if self._should_split(log_time_ns):
                    self._split()
                assert self._file is not None
                self._file.write(topic, payload, log_time_ns, publish, sequence)
            except OSError as exc:
                self._fail(exc)
            self._files[-1].add(log_time_ns)
            entry.message_count += 1

    @property
    def failure(self) -> str | None:
        """Why writing stopped (disk full, ...), or None while the bag is healthy."""
        return self._failure

    def _check_failure(self) -> None:
        if self._failure is not None:
            raise BagError(self._failure)

    def _fail(self, exc: OSError) -> None:
        """A write to the current file failed: keep what is durable, count it, stop writing."""
        if self._file is not None:
            name = self._file.path
            lost = self._file.fail(exc)
        else:  # a new split file could not be opened
            name, lost = self.path / f"{self.path.name}_{len(self._files)}.mcap", []
        self._file = None
        for topic, _ in lost:
            self._topics[topic].message_count -= 1
        stats = self._files[-1]
        kept = stats.message_count - len(lost)
        if lost:
            times = [t for _, t in lost]
            stats.message_count = kept
            if kept == 0:
                stats.first_ns = stats.last_ns = None
            else:  # log times arrive almost sorted: the durable range ends before the lost ones
                stats.last_ns = min(stats.last_ns or 0, max(min(times) - 1, stats.first_ns or 0))
        what = "disk full" if exc.errno == errno.ENOSPC else "write failed"
        self._failure = (
            f"{name}: {what} ({exc.strerror or exc}); recording stopped. The bag keeps the "
            f"{self._metadata().message_count} messages written before it ({len(lost)} message(s) of the open "
            "chunk lost)"
        )
        raise BagError(self._failure) from None

    def flush(self) -> None:
        """Close the open chunk and hand the bytes to the OS, so a crash after it loses nothing
        written before it (costs compression ratio if called often)."""
        with self._lock:
            if self._file is not None and self._failure is None:
                try:
                    self._file.flush()
                except OSError as exc:
                    self._fail(exc)

    def finish(self) -> BagMetadata:
        """Close the current file (summary, metadata record) and write ``metadata.yaml``.

        After a write failure the failed file stays as it was cut back (no summary: readers scan
        it) and ``metadata.yaml`` holds the counts of what the files really hold. Safe to call
        more than once; later calls return the same metadata.

        Raises:
            BagError: ``metadata.yaml`` cannot be written (the message says why).
        """
        with self._lock:
            if self._finished is not None:
                return self._finished
            if self._file is not None:
                try:
                    self._file.close(self._metadata())
                except OSError as exc:
                    try:
                        self._fail(exc)
                    except BagError:
                        pass  # reported through failure; finish what we can
                self._file = None
            metadata = self._metadata()
            self._finished = metadata
            try:
                (self.path / RESERVE_FILE).unlink(missing_ok=True)  # its room is metadata.yaml's
            except OSError:
                pass
            write_metadata(self.path, metadata)
            return metadata

    @property
    def metadata(self) -> BagMetadata:
        """What ``metadata.yaml`` would hold if the bag were finished now."""
        with self._lock:
            return self._finished if self._finished is not None else self._metadata()

    @property
    def finished(self) -> bool:
        return self._finished is not None

    @property
    def file_paths(self) -> tuple[Path, ...]:
        """The ``.mcap`` files written so far, in order."""
        return tuple(self.path / f.path for f in self._files)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.finish()

    # -- internals ----------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._finished is not None:
            raise BagError(f"{self.path}: writer is finished; open a new BagWriter to write more")

    def _should_split(self, log_time_ns: int) -> bool:
        stats = self._files[-1]
        if stats.message_count == 0 or stats.first_ns is None or self._file is None:
            return False
        size_limit = self.options.max_file_size_bytes
        if size_limit and self._file.size_bytes() >= size_limit:
            return True
        duration_limit = self.options.max_file_duration_ns
        return bool(duration_limit) and log_time_ns - stats.first_ns > duration_limit

    def _split(self) -> None:
        assert self._file is not None
        self._file.close(self._metadata())
        self._file = None
        self._open_next_file()
        for topic in self._topics.values():
            assert self._file is not None
            self._file.add_topic(topic)

    def _open_next_file(self) -> None:
        name = f"{self.path.name}_{len(self._files)}.mcap"
        new = _McapFile(self.path / name, self.options, self._fault)  # OSError: nothing listed
        self._files.append(_FileStats(name))
        self._file = new
        new.add_rosbag2_record(self._metadata())
        new.flush()  # the header and the rosbag2 record are the file's durable start

    def _metadata(self) -> BagMetadata:
        firsts = [f.first_ns for f in self._files if f.first_ns is not None]
        lasts = [f.last_ns for f in self._files if f.last_ns is not None]
        start = min(firsts) if firsts else NO_MESSAGES_START_NS
        duration = max(lasts) - start if lasts else 0
        return BagMetadata(
            starting_time_ns=start,
            duration_ns=duration,
            message_count=sum(f.message_count for f in self._files),
            topics=tuple((t.metadata, t.message_count) for t in self._topics.values()),
            files=tuple(f.info() for f in self._files),
            ros_distro=self.options.ros_distro,
            custom_data=dict(self.options.custom_data),
        )
