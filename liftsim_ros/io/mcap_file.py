"""Read one MCAP file: from its summary when it has one, else by a linear scan that recovers
every complete chunk of a recording that was killed before it could write its summary.

A chunk that cannot be decoded (CRC mismatch, bad compression, a bad record inside, a
damaged record header) loses only itself: it is skipped with a :class:`BagRecoveryWarning`
naming its byte offset and how many messages it held (from its message indexes, which
lie outside the chunk), and every other chunk is read. ``damaged_chunks`` lists them.

Byte offsets in errors and warnings count from the start of the file. Records are parsed
with the mcap package's record classes; the framing (opcode, length) is checked here so a
truncated or corrupt file is reported with the offset of the first bad record.
"""

from __future__ import annotations

import heapq
import struct
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)
from mcap.stream_reader import breakup_chunk

from liftsim_ros.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
_FOOTER_BODY = struct.Struct("<QQI")
#: Footer record (opcode, length, 20-byte body) plus the closing magic
_TAIL_SIZE = _RECORD_HEAD.size + _FOOTER_BODY.size + len(MAGIC)

MessageTuple = tuple[Channel, "Schema | None", Message]


class BagRecoveryWarning(UserWarning):
    """Data was lost or may be missing: a file had no usable summary and was read by a linear
    scan, a damaged chunk was skipped, or ``metadata.yaml`` disagrees with the files."""


@dataclass(frozen=True)
class DamagedChunk:
    """A chunk that was skipped: where it starts, the messages it held (None: unknown), why."""

    offset: int
    message_count: int | None
    reason: str


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"unknown (0x{opcode:02x})"


@dataclass(frozen=True)
class _DataRef:
    """Where messages live: a Chunk record, or one Message record outside any chunk."""

    offset: int
    start_ns: int
    end_ns: int
    channel_ids: frozenset[int] | None  # None: unknown (no message index)
    message_index_offsets: tuple[tuple[int, int], ...] = ()  # (channel id, MessageIndex offset)


class McapFile:
    """One MCAP file opened for reading.

    Attributes:
        path: the file.
        header: its Header record (``profile``, ``library``).
        schemas, channels: by id, from the summary (or the scan).
        channel_message_counts: messages per channel id.
        metadata_records: every Metadata record (name and key/value map).
        recovered: True if no usable summary was found and the file was read by a scan.
        lost_bytes: bytes at the end of the file that held no complete record.
        damaged_chunks: chunks skipped because they cannot be decoded (found at open by a
            scan, or while reading messages when the summary was used).

    Raises:
        BagError: not an MCAP file, or a record that is complete but cannot be decoded;
            the message names the file and the byte offset.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self._stream: BinaryIO = self.path.open("rb")
        except OSError as exc:
            raise BagError(f"{self.path}: cannot open ({exc.strerror})") from None
        try:
            self.size = self.path.stat().st_size
            self.schemas: dict[int, Schema] = {}
            self.channels: dict[int, Channel] = {}
            self.channel_message_counts: dict[int, int] = {}
            self.metadata_records: list[Metadata] = []
            self.recovered = False
            self.lost_bytes = 0
            self.damaged_chunks: list[DamagedChunk] = []
            self.orphaned_messages: dict[int, int] = {}  # channel id -> messages skipped (no Channel record)
            self._refs: list[_DataRef] = []
            self.header, self._data_start = self._read_header()
            problem = self._read_summary()
            if problem is not None:
                self._scan(problem)
        except BaseException:
            self._stream.close()
            raise

    # -- public -------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        return sum(self.channel_message_counts.values())

    @property
    def start_time_ns(self) -> int | None:
        return min((r.start_ns for r in self._refs), default=None)

    @property
    def end_time_ns(self) -> int | None:
        return max((r.end_ns for r in self._refs), default=None)

    def schema_of(self, channel: Channel) -> Schema | None:
        return self.schemas.get(channel.schema_id) if channel.schema_id else None

    def messages(
        self,
        topics: frozenset[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[MessageTuple]:
        """Messages in log-time order (file order for equal times), ``start_ns ≤ t < end_ns``."""
        wanted = None if topics is None else frozenset(cid for cid, ch in self.channels.items() if ch.topic in topics)
        heap: list[tuple[int, int, int, int, Any]] = []
        counter = 0
        for ref in self._refs:
            if start_ns is not None and ref.end_ns < start_ns:
                continue
            if end_ns is not None and ref.start_ns >= end_ns:
                continue
            if wanted is not None and ref.channel_ids is not None and not ref.channel_ids & wanted:
                continue
            heap.append((ref.start_ns, ref.offset, -1, counter, ref))
            counter += 1
        heapq.heapify(heap)
        while heap:
            _, offset, index, _, item = heapq.heappop(heap)
            if index >= 0:
                yield item
                continue
            records = self._load_data(item)
            if records is None:  # damaged: skipped and reported
                continue
            for i, record in enumerate(records):
                if isinstance(record, Schema):
                    self.schemas.setdefault(record.id, record)
                elif isinstance(record, Channel):
                    self.channels.setdefault(record.id, record)
                elif isinstance(record, Message):
                    channel = self.channels.get(record.channel_id)
                    if channel is None and self.damaged_chunks:  # declared in a damaged chunk
                        self._orphan(record.channel_id)
                        continue
                    if channel is None:
                        raise BagError(
                            f"{self.path}: byte offset {offset}: message on channel "
                            f"{record.channel_id}, which no Channel record declares"
                        )
                    if topics is not None and channel.topic not in topics:
                        continue
                    if start_ns is not None and record.log_time < start_ns:
                        continue
                    if end_ns is not None and record.log_time >= end_ns:
                        continue
                    entry = (channel, self.schema_of(channel), record)
                    heapq.heappush(heap, (record.log_time, offset, i, counter, entry))
                    counter += 1

    def close(self) -> None:
        self._stream.close()

    # -- framing ------------------------------------------------------------------------

    def _error(self, offset: int, rule: str) -> BagError:
        return BagError(f"{self.path}: byte offset {offset}: {rule}")

    def _read_at(self, offset: int, n: int) -> bytes:
        self._stream.seek(offset)
        return self._stream.read(n)

    def _record_at(self, offset: int) -> tuple[int, bytes]:
        """(opcode, body) of the record at ``offset``; BagError if it runs past the end."""
        head = self._read_at(offset, _RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size:
            raise self._error(offset, "record header runs past the end of the file")
        opcode, length = _RECORD_HEAD.unpack(head)
        if offset + _RECORD_HEAD.size + length > self.size:
            raise self._error(offset, f"{_opcode_name(opcode)} record of {length} bytes runs past the end")
        return opcode, self._stream.read(length)

    def _parse(self, offset: int, opcode: int, body: bytes, parse: Callable[..., Any]) -> Any:
        try:
            if opcode == Opcode.MESSAGE:
                return parse(ReadDataStream(BytesIO(body)), len(body))
            return parse(ReadDataStream(BytesIO(body)))
        except Exception as exc:  # the mcap package raises many kinds on bad bytes
            raise self._error(offset, f"{_opcode_name(opcode)} record cannot be decoded ({exc!r})") from None

    def _read_header(self) -> tuple[Header, int]:
        magic = self._read_at(0, len(MAGIC))
        if magic != MAGIC:
            what = "file is empty" if not magic else f"starts with {magic!r}"
            raise self._error(0, f"not an MCAP file: {what}, MCAP files start with {MAGIC!r}")
        offset = len(MAGIC)
        head = self._stream.read(_RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size or head[0] != Opcode.HEADER:
            found = f"0x{head[0]:02x}" if head else "end of file"
            raise self._error(offset, f"expected a Header record (opcode 0x01), found {found}")
        opcode, body = self._record_at(offset)
        header = self._parse(offset, opcode, body, Header.read)
        return header, offset + _RECORD_HEAD.size + len(body)

    # -- summary ------------------------------------------------------------------------

    def _read_summary(self) -> str | None:
        """Load schemas, channels, counts and chunk indexes from the summary section.

        Returns None on success, else why the summary cannot be used.
        """
        if self.size < self._data_start + _TAIL_SIZE:
            return "the file ends before an MCAP footer"
        tail = self._read_at(self.size - _TAIL_SIZE, _TAIL_SIZE)
        opcode, length = _RECORD_HEAD.unpack_from(tail)
        if tail[-len(MAGIC) :] != MAGIC or opcode != Opcode.FOOTER or length != _FOOTER_BODY.size:
            return "no MCAP footer at the end of the file"
        summary_start, _, _ = _FOOTER_BODY.unpack_from(tail, _RECORD_HEAD.size)
        if summary_start == 0:
            return "the file has no summary section"
        footer_offset = self.size - _TAIL_SIZE
        if not self._data_start <= summary_start <= footer_offset:
            return f"the footer's summary offset {summary_start} lies outside the file"
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        stats: Statistics | None = None
        chunk_indexes: list[ChunkIndex] = []
        metadata_indexes: list[MetadataIndex] = []
        offset = summary_start
        try:
            while offset < footer_offset:
                opcode, body = self._record_at(offset)
                if opcode == Opcode.SCHEMA:
                    schema = self._parse(offset, opcode, body, Schema.read)
                    schemas[schema.id] = schema
                elif opcode == Opcode.CHANNEL:
                    channel = self._parse(offset, opcode, body, Channel.read)
                    channels[channel.id] = channel
                elif opcode == Opcode.STATISTICS:
                    stats = self._parse(offset, opcode, body, Statistics.read)
                elif opcode == Opcode.CHUNK_INDEX:
                    chunk_indexes.append(self._parse(offset, opcode, body, ChunkIndex.read))
                elif opcode == Opcode.METADATA_INDEX:
                    metadata_indexes.append(self._parse(offset, opcode, body, MetadataIndex.read))
                offset += _RECORD_HEAD.size + len(body)
        except BagError as exc:
            return f"the summary section is unreadable ({exc})"
        if stats is None or (stats.message_count and not chunk_indexes) or not channels:
            # a complete file whose summary lacks counts, chunk indexes or channels: scan it
            # for them; nothing is lost, so no warning
            self._scan(None)
            return None
        self.schemas, self.channels = schemas, channels
        self.channel_message_counts = dict(stats.channel_message_counts)
        self._refs = [
            _DataRef(
                ci.chunk_start_offset,
                ci.message_start_time,
                ci.message_end_time,
                frozenset(ci.message_index_offsets) if ci.message_index_offsets else None,
                tuple(sorted(ci.message_index_offsets.items())),
            )
            for ci in chunk_indexes
        ]
        for mi in metadata_indexes:
            opcode, body = self._record_at(mi.offset)
            if opcode != Opcode.METADATA:
                raise self._error(mi.offset, f"metadata index points at a {_opcode_name(opcode)}")
            self.metadata_records.append(self._parse(mi.offset, opcode, body, Metadata.read))
        return None

    # -- linear scan --------------------------------------------------------------------

    def _scan(self, problem: str | None) -> None:
        """Read the data section record by record, keeping every complete record."""
        self.schemas, self.channels, self.channel_message_counts = {}, {}, {}
        self.metadata_records, self._refs = [], []
        offset = self._data_start
        complete = False
        stop_reason = ""
        chunks = 0
        # a damaged chunk whose message indexes (after it) are being counted:
        # [offset, reason, messages, True (all indexes read) / False (one unreadable) / None (none seen)]
        pending: list[Any] = []

        def settle() -> None:
            if pending:
                self._report_damaged(pending[0], pending[2] if pending[3] is True else None, pending[1])
                pending.clear()

        while True:
            if offset >= self.size:
                stop_reason = "the file ends without a DataEnd record"
                break
            head = self._read_at(offset, _RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                stop_reason = "an incomplete record header"
                break
            opcode, length = _RECORD_HEAD.unpack(head)
            if offset + _RECORD_HEAD.size + length > self.size:
                stop_reason = f"an incomplete {_opcode_name(opcode)} record ({length} bytes)"
                break
            body = self._stream.read(length)
            if opcode == Opcode.MESSAGE_INDEX and pending:
                try:
                    pending[2] += len(MessageIndex.read(ReadDataStream(BytesIO(body))).records)
                    pending[3] = pending[3] is not False
                except Exception:  # a damaged index: the count is unknown
                    pending[3] = False
                offset += _RECORD_HEAD.size + length
                continue
            settle()
            if opcode == Opcode.CHUNK:
                why = self._scan_chunk(offset, body)
                if why is not None:
                    pending[:] = [offset, why, 0, None]
                else:
                    chunks += 1
            elif opcode == Opcode.MESSAGE:
                msg = self._parse(offset, opcode, body, Message.read)
                self._count(offset, msg.log_time, msg.log_time, [msg])
            elif opcode == Opcode.SCHEMA:
                schema = self._parse(offset, opcode, body, Schema.read)
                self.schemas.setdefault(schema.id, schema)
            elif opcode == Opcode.CHANNEL:
                channel = self._parse(offset, opcode, body, Channel.read)
                self.channels.setdefault(channel.id, channel)
            elif opcode == Opcode.METADATA:
                self.metadata_records.append(self._parse(offset, opcode, body, Metadata.read))
            elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                complete = True
                break
            offset += _RECORD_HEAD.size + length
        settle()
        orphans = {cid: n for cid, n in self.channel_message_counts.items() if cid not in self.channels}
        for cid in orphans:  # declared in a damaged chunk: cannot be named, so not counted as readable
            del self.channel_message_counts[cid]
        if problem is None:
            return
        self.recovered = True
        self.lost_bytes = 0 if complete else self.size - offset
        recovered = f"recovered {self.message_count} messages in {chunks} chunks by a linear scan"
        if orphans:
            recovered += (
                f" ({sum(orphans.values())} more on channels {sorted(orphans)} whose Channel record was in a "
                "damaged chunk cannot be read)"
            )
        if complete and self.damaged_chunks:
            detail = f"the data section is complete apart from {len(self.damaged_chunks)} damaged chunk(s)"
        elif complete:
            detail = "the data section is complete, no messages were lost"
        elif self.lost_bytes == 0:
            detail = (
                f"the file ends after a complete record at byte offset {offset} "
                f"({stop_reason}); messages not yet written when it stopped are lost"
            )
        else:
            detail = (
                f"the last {self.lost_bytes} bytes (from byte offset {offset}: {stop_reason}) "
                "were dropped; messages in them are lost"
            )
        warnings.warn(
            f"{self.path}: {problem} (recording interrupted?); {recovered}; {detail}",
            BagRecoveryWarning,
            stacklevel=4,  # the caller of BagReader(...)
        )

    def _scan_chunk(self, offset: int, body: bytes) -> str | None:
        """Take a chunk's schemas, channels and messages; returns why it is damaged, or None."""
        try:
            chunk = self._parse(offset, Opcode.CHUNK, body, Chunk.read)
            records = self._break_chunk(offset, chunk)
        except BagError as exc:
            return str(exc).split(": ", 2)[-1]
        messages = []
        for record in records:
            if isinstance(record, Schema):
                self.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                self.channels.setdefault(record.id, record)
            elif isinstance(record, Message):
                messages.append(record)
        if messages:
            self._count(
                offset,
                min(m.log_time for m in messages),
                max(m.log_time for m in messages),
                messages,
            )
        return None

    def _count(self, offset: int, start: int, end: int, msgs: list[Message]) -> None:
        ids = frozenset(m.channel_id for m in msgs)
        for m in msgs:
            self.channel_message_counts[m.channel_id] = self.channel_message_counts.get(m.channel_id, 0) + 1
        self._refs.append(_DataRef(offset, start, end, ids))

    def _break_chunk(self, offset: int, chunk: Chunk) -> list[Any]:
        try:
            return list(breakup_chunk(chunk, validate_crc=True))
        except Exception as exc:  # zstd, lz4, CRC and record errors alike
            raise self._error(offset, f"chunk cannot be decoded ({exc!r})") from None

    def _load_data(self, ref: _DataRef) -> list[Any] | None:
        """The records of a chunk (or one message); None if it is damaged (then skipped, and reported
        the first time: a looping playback reads it again)."""
        if any(d.offset == ref.offset for d in self.damaged_chunks):
            return None
        try:
            opcode, body = self._record_at(ref.offset)
            if opcode == Opcode.MESSAGE:
                return [self._parse(ref.offset, opcode, body, Message.read)]
            if opcode != Opcode.CHUNK:
                raise self._error(ref.offset, f"expected a Chunk record, found {_opcode_name(opcode)}")
            return self._break_chunk(ref.offset, self._parse(ref.offset, opcode, body, Chunk.read))
        except BagError as exc:
            counts = self._index_counts(ref)
            for cid, n in (counts or {}).items():  # the summary counted them: they are not readable
                self.channel_message_counts[cid] = max(0, self.channel_message_counts.get(cid, 0) - n)
            self._report_damaged(ref.offset, sum(counts.values()) if counts is not None else None,
                                 str(exc).split(": ", 2)[-1])
            return None

    def _index_counts(self, ref: _DataRef) -> dict[int, int] | None:
        """Messages per channel in a chunk, from its MessageIndex records; None if unknown."""
        if not ref.message_index_offsets:
            return None
        counts: dict[int, int] = {}
        try:
            for cid, offset in ref.message_index_offsets:
                opcode, body = self._record_at(offset)
                if opcode != Opcode.MESSAGE_INDEX:
                    return None
                counts[cid] = len(MessageIndex.read(ReadDataStream(BytesIO(body))).records)
        except Exception:  # a damaged index too: the count is unknown
            return None
        return counts

    def _orphan(self, channel_id: int) -> None:
        """A message on a channel whose Channel record was in a damaged chunk: skipped, counted, warned once."""
        seen = self.orphaned_messages.get(channel_id, 0)
        self.orphaned_messages[channel_id] = seen + 1
        if not seen:
            warnings.warn(
                f"{self.path}: messages on channel {channel_id} are skipped: its Channel record was in a "
                "damaged chunk (topic and type unknown)",
                BagRecoveryWarning,
                stacklevel=3,
            )

    def _report_damaged(self, offset: int, count: int | None, reason: str) -> None:
        self.damaged_chunks.append(DamagedChunk(offset, count, reason))
        held = f"its {count} messages are lost" if count is not None else "the messages it held are lost"
        warnings.warn(
            f"{self.path}: chunk at byte offset {offset} is damaged ({reason}); skipped it, {held}; "
            "the other chunks are read",
            BagRecoveryWarning,
            stacklevel=3,
        )
