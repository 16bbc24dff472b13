"""A full disk (issue 11.6): a clear error at once, the recording finishes what it can and
leaves a readable bag with a valid metadata.yaml whose counts match the files.

ENOSPC is injected into the bag's file object (always), and produced for real on a tiny tmpfs
when this process may mount one (root); otherwise that test is skipped.
"""

from __future__ import annotations

import errno
import os
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
from tmpfs import mounted_tmpfs

from liftsim_ros.errors import BagError
from liftsim_ros.io import BagReader, BagRecoveryWarning, BagWriter, WriterOptions
from liftsim_ros.io.metadata import read_metadata
from liftsim_ros.io.recording import ERROR, Recording, diagnostic_status
from liftsim_ros.io.writer import RESERVE_FILE

MS = 1_000_000


def _payload(i: int, size: int = 200) -> bytes:
    """A Float64-typed CDR-looking payload, incompressible and unique per message."""
    return b"\x00\x01\x00\x00" + i.to_bytes(4, "little") + os.urandom(size)


class DiskFullAfter:
    """File fault: lets ``budget`` bytes through, then every write raises ENOSPC (short writes first)."""

    def __init__(self, budget: int):
        self.budget = budget
        self.raised = 0

    def __call__(self, nbytes: int) -> None:
        if nbytes > self.budget:
            self.raised += 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.budget -= nbytes


def _check_bag(bag_dir: Path, offered: list[bytes]) -> int:
    """metadata.yaml valid and equal to the files; every message there is the one offered, in order."""
    assert not list(bag_dir.glob("*.tmp")) and not (bag_dir / RESERVE_FILE).exists()
    meta = read_metadata(bag_dir)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BagRecoveryWarning)
        with BagReader(bag_dir) as reader:
            got = [m.data for m in reader.messages()]
            assert reader.message_count == meta.message_count
    texts = [str(w.message) for w in caught]
    assert not any("metadata.yaml" in t for t in texts), texts  # the counts agree with the files
    assert len(got) == meta.message_count
    assert got == offered[: len(got)]  # nothing reordered, nothing invented
    assert meta.topics[0][1] == len(got) and meta.files[0].message_count == len(got)
    return len(got)


def test_injected_enospc_is_one_clear_error_and_leaves_a_valid_bag(tmp_path: Path) -> None:
    fault = DiskFullAfter(40_000)
    bag_dir = tmp_path / "full"
    writer = BagWriter(bag_dir, WriterOptions(chunk_size_bytes=4096, compression="none"), fault=fault)
    errors: list[str] = []
    rec = Recording(writer, queue_size=10_000, start=False, on_error=errors.append)
    rec.add_topic("/x", "std_msgs/msg/Float64")
    offered = [_payload(i) for i in range(1000)]
    for i, data in enumerate(offered):
        rec.offer("/x", data, i * MS, i * MS)
        rec.drain_once()
    assert fault.raised >= 1
    assert len(errors) == 1, errors  # reported once, when it happened
    assert "No space left on device" in errors[0] and "disk full" in errors[0] and "recording stopped" in errors[0]
    stats = rec.stats()
    level, message, _ = diagnostic_status(stats)
    assert level == ERROR and "disk full" in message
    with pytest.raises(BagError, match="disk full"):  # the writer refuses more, with the same reason
        writer.write("/x", offered[0], 10**12)
    metadata = rec.close()
    assert metadata is not None and metadata.message_count > 0
    kept = _check_bag(bag_dir, offered)
    assert 0 < kept < stats.written  # the open chunk was lost, the complete ones kept
    assert stats.written + stats.dropped == 1000


def test_enospc_on_finish_still_writes_metadata(tmp_path: Path) -> None:
    """The disk fills while the summary is written: the file is cut back, metadata.yaml is valid."""
    fault = DiskFullAfter(10**9)
    bag_dir = tmp_path / "late"
    writer = BagWriter(bag_dir, WriterOptions(chunk_size_bytes=2048, compression="none"), fault=fault)
    writer.add_topic("/x", "std_msgs/msg/Float64")
    offered = [_payload(i) for i in range(300)]
    for i, data in enumerate(offered):
        writer.write("/x", data, i * MS)
    fault.budget = 0  # the summary cannot be written
    metadata = writer.finish()
    assert writer.failure is not None and "disk full" in writer.failure
    assert metadata.message_count == _check_bag(bag_dir, offered) > 0


def test_flush_failure_is_reported_and_the_bag_finished(tmp_path: Path) -> None:
    fault = DiskFullAfter(10**9)
    writer = BagWriter(tmp_path / "flush", WriterOptions(compression="none"), fault=fault)
    errors: list[str] = []
    clock = [0]
    rec = Recording(writer, start=False, flush_period_ns=1, clock_ns=lambda: clock[0], on_error=errors.append)
    rec.add_topic("/x", "std_msgs/msg/Float64")
    offered = [_payload(i) for i in range(50)]
    for i, data in enumerate(offered[:20]):
        rec.offer("/x", data, i * MS, i * MS)
    rec.drain_once()
    clock[0] += 10
    assert rec.maybe_flush()  # 20 messages durable
    fault.budget = 0
    for i, data in enumerate(offered[20:], start=20):
        rec.offer("/x", data, i * MS, i * MS)
    rec.drain_once()
    clock[0] += 10
    assert not rec.maybe_flush()
    assert len(errors) == 1 and "disk full" in errors[0]
    rec.close()
    assert _check_bag(tmp_path / "flush", offered) == 20


@pytest.fixture
def tiny_tmpfs(tmp_path: Path) -> Iterator[Path]:
    with mounted_tmpfs(tmp_path, "512k") as mnt:
        yield mnt


def test_real_full_tmpfs_leaves_a_readable_bag(tiny_tmpfs: Path) -> None:
    bag_dir = tiny_tmpfs / "rec"
    writer = BagWriter(bag_dir, WriterOptions(chunk_size_bytes=16 * 1024, compression="none"))
    errors: list[str] = []
    rec = Recording(writer, queue_size=100_000, start=False, on_error=errors.append)
    rec.add_topic("/x", "std_msgs/msg/Float64")
    offered = [_payload(i, 1000) for i in range(2000)]  # ~2 MB into 512 kB
    for i, data in enumerate(offered):
        rec.offer("/x", data, i * MS, i * MS)
        if i % 50 == 0:
            rec.drain_once()
    rec.drain_once()
    assert len(errors) == 1 and "No space left on device" in errors[0], errors
    rec.close()
    kept = _check_bag(bag_dir, offered)
    assert kept > 100  # most of the 512 kB holds messages
