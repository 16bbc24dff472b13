"""Crashed recordings are recovered chunk by chunk; files that are not MCAP, or are corrupt,
raise BagError naming the file and the byte offset."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
from mcap.reader import make_reader

from liftsim_ros.errors import BagError
from liftsim_ros.io import BagReader, BagRecoveryWarning, BagWriter, WriterOptions
from liftsim_ros.io.cdr import deserialize

MS = 1_000_000


def _clock_cdr(i: int) -> bytes:
    """rosgraph_msgs/Clock in little-endian CDR with clock = (i s, i ns)."""
    return b"\x00\x01\x00\x00" + i.to_bytes(4, "little") + i.to_bytes(4, "little")


def _write_clock_bag(path: Path, n: int, chunk_size_bytes: int = 1024) -> None:
    with BagWriter(path, WriterOptions(chunk_size_bytes=chunk_size_bytes)) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for i in range(n):
            bag.write("/clock", _clock_cdr(i), i * MS)


#: the recorder that gets killed: writes forever, flushing a chunk every 40 messages and
#: reporting on stdout how many messages are on their way to disk
_RECORDER = textwrap.dedent(
    """
    import sys
    from liftsim_ros.io import BagWriter, WriterOptions

    bag = BagWriter(sys.argv[1], WriterOptions(chunk_size_bytes=700))
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    i = 0
    while True:
        for _ in range(40):
            data = b"\\x00\\x01\\x00\\x00" + i.to_bytes(4, "little") + i.to_bytes(4, "little")
            bag.write("/clock", data, i * 1_000_000)
            i += 1
        bag.flush()
        print(i, flush=True)
    """
)


def test_killed_recording_recovers_every_flushed_chunk(tmp_path: Path):
    script = tmp_path / "recorder.py"
    script.write_text(_RECORDER)
    bag_dir = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, str(script), str(bag_dir)], stdout=subprocess.PIPE, text=True)
    flushed = 0
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            flushed = int(line)
            if flushed >= 2000:
                break
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    assert flushed >= 2000
    assert not (bag_dir / "metadata.yaml").exists()  # never finished
    with pytest.warns(BagRecoveryWarning, match=r"killed_0\.mcap: no MCAP footer.*recovered"):
        reader = BagReader(bag_dir)
    with reader:
        assert reader.recovered
        got = list(reader.messages())
        topics = reader.topics
    # everything flushed before the last report is back, in order, with nothing invented
    assert len(got) >= flushed
    assert topics["/clock"].type_name == "rosgraph_msgs/msg/Clock"
    assert topics["/clock"].message_count == len(got)
    assert [m.data for m in got] == [_clock_cdr(i) for i in range(len(got))]
    assert [m.log_time_ns for m in got] == [i * MS for i in range(len(got))]
    assert deserialize(got[-1].data, got[-1].type_name).clock.sec == len(got) - 1


def test_truncated_last_chunk_loses_only_that_chunk(tmp_path: Path):
    bag_dir = tmp_path / "cut"
    _write_clock_bag(bag_dir, 500)
    path = bag_dir / "cut_0.mcap"
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    last = max(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)
    cut_at = last.chunk_start_offset + last.chunk_length // 2
    with path.open("r+b") as f:
        f.truncate(cut_at)
    kept = last.message_start_time // MS  # messages are 1 ms apart from t = 0
    with pytest.warns(BagRecoveryWarning) as record:
        reader = BagReader(bag_dir)
    message = str(record[0].message)
    assert str(path) in message
    assert f"recovered {kept} messages" in message
    lost = cut_at - last.chunk_start_offset
    assert f"the last {lost} bytes (from byte offset {last.chunk_start_offset}" in message
    assert "incomplete CHUNK record" in message
    with reader:
        assert reader.lost_bytes == lost
        assert [m.data for m in reader.messages()] == [_clock_cdr(i) for i in range(kept)]


def test_missing_footer_with_complete_data_loses_nothing(tmp_path: Path):
    bag_dir = tmp_path / "nofooter"
    _write_clock_bag(bag_dir, 300)
    path = bag_dir / "nofooter_0.mcap"
    raw = bytearray(path.read_bytes())
    raw[-8:] = b"\x00" * 8  # break the closing magic: summary unusable, data intact
    path.write_bytes(bytes(raw))
    with pytest.warns(BagRecoveryWarning, match="data section is complete, no messages were lost"):
        reader = BagReader(path)
    with reader:
        assert reader.lost_bytes == 0
        assert [m.data for m in reader.messages()] == [_clock_cdr(i) for i in range(300)]


def test_not_an_mcap_file_names_the_file_and_offset_zero(tmp_path: Path):
    path = tmp_path / "notes.mcap"
    path.write_text("rosbag2_bagfile_information: {}\n")
    with pytest.raises(BagError, match=r"notes\.mcap: byte offset 0: not an MCAP file"):
        BagReader(path)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(BagError, match=r"empty\.mcap: byte offset 0: not an MCAP file: file is empty"):
        BagReader(empty)


def test_garbage_after_the_magic_names_offset_eight(tmp_path: Path):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + bytes(range(7, 250)))
    with pytest.raises(BagError, match=r"garbage\.mcap: byte offset 8: expected a Header record .* found 0x07"):
        BagReader(path)


def _chunk_indexes(path: Path) -> list:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)


def _flip(path: Path, offset: int) -> None:
    raw = bytearray(path.read_bytes())
    raw[offset] ^= 0xFF
    path.write_bytes(bytes(raw))


def _in_chunk(ci) -> list[int]:
    """Indices of the clock messages (1 ms apart from t = 0) a chunk holds."""
    return list(range(ci.message_start_time // MS, ci.message_end_time // MS + 1))


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_one_flipped_byte_loses_only_its_chunk(tmp_path: Path, compression: str):
    bag_dir = tmp_path / "flipped"
    with BagWriter(bag_dir, WriterOptions(chunk_size_bytes=1024, compression=compression)) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for i in range(500):
            bag.write("/clock", _clock_cdr(i), i * MS)
    path = bag_dir / "flipped_0.mcap"
    chunks = _chunk_indexes(path)
    assert len(chunks) >= 5
    victim = chunks[2]
    # one byte in the middle of the chunk's (compressed) records: zstd or the CRC must catch it
    _flip(path, victim.chunk_start_offset + victim.chunk_length // 2)
    lost = _in_chunk(victim)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagRecoveryWarning)  # opening (the summary is intact) warns nothing
        reader = BagReader(bag_dir)
    with reader:
        with pytest.warns(BagRecoveryWarning) as record:
            got = list(reader.messages())
        assert reader.message_count == 500 - len(lost)
        assert reader.topics["/clock"].message_count == 500 - len(lost)
        ((_, damaged),) = reader.damaged_chunks
        with warnings.catch_warnings():  # a second pass (a looping replay) skips it again, silently
            warnings.simplefilter("error", BagRecoveryWarning)
            again = list(reader.messages())
        assert reader.message_count == 500 - len(lost) and len(reader.damaged_chunks) == 1
    message = str(record[0].message)
    assert f"flipped_0.mcap: chunk at byte offset {victim.chunk_start_offset} is damaged" in message
    assert f"its {len(lost)} messages are lost; the other chunks are read" in message
    assert (damaged.offset, damaged.message_count) == (victim.chunk_start_offset, len(lost))
    kept = [i for i in range(500) if i not in lost]
    assert [m.data for m in got] == [_clock_cdr(i) for i in kept]
    assert [m.data for m in again] == [_clock_cdr(i) for i in kept]


def test_replay_continues_past_a_damaged_chunk(tmp_path: Path):
    """The player's schedule over a bag with a damaged chunk plays every other message, in order."""
    from liftsim_ros.io.playback import PlaybackOptions, PlaybackSchedule

    bag_dir = tmp_path / "replayed"
    _write_clock_bag(bag_dir, 400)
    path = bag_dir / "replayed_0.mcap"
    chunks = _chunk_indexes(path)
    victim = chunks[1]
    _flip(path, victim.chunk_start_offset + victim.chunk_length // 2)
    lost = set(_in_chunk(victim))
    with BagReader(bag_dir) as reader, pytest.warns(BagRecoveryWarning, match=f"offset {victim.chunk_start_offset}"):
        assert reader.start_time_ns is not None and reader.end_time_ns is not None
        schedule = PlaybackSchedule(
            lambda topics, start: reader.messages(topics, start_ns=start),
            reader.start_time_ns,
            reader.end_time_ns,
            PlaybackOptions(),
        )
        schedule.start(0)
        played = schedule.due(10**15)
    assert schedule.finished
    assert [m.data for m in played] == [_clock_cdr(i) for i in range(400) if i not in lost]
    assert max(_in_chunk(chunks[-1])) == 399 and played[-1].data == _clock_cdr(399)  # past the damage


def test_damaged_chunk_in_a_file_without_summary_is_skipped_with_its_count(tmp_path: Path):
    bag_dir = tmp_path / "both"
    _write_clock_bag(bag_dir, 500)
    path = bag_dir / "both_0.mcap"
    chunks = _chunk_indexes(path)
    victim = chunks[3]  # not the first: that one holds the Channel record (see the next test)
    _flip(path, victim.chunk_start_offset + victim.chunk_length // 2)
    raw = bytearray(path.read_bytes())
    raw[-8:] = b"\x00" * 8  # no usable summary: the file is scanned
    path.write_bytes(bytes(raw))
    lost = _in_chunk(victim)
    with pytest.warns(BagRecoveryWarning) as record:
        reader = BagReader(path)
    texts = [str(r.message) for r in record]
    assert any(
        f"chunk at byte offset {victim.chunk_start_offset} is damaged" in t
        and f"its {len(lost)} messages are lost" in t
        for t in texts
    ), texts
    assert any(f"recovered {500 - len(lost)} messages in {len(chunks) - 1} chunks" in t for t in texts), texts
    with reader:
        assert [m.data for m in reader.messages()] == [_clock_cdr(i) for i in range(500) if i not in lost]


def test_damaged_first_chunk_without_summary_orphans_are_counted_not_fatal(tmp_path: Path):
    """Without a summary the Channel record lives in the first chunk: if that chunk is damaged
    the later messages cannot be named; they are skipped with a warning, nothing raises."""
    bag_dir = tmp_path / "first"
    _write_clock_bag(bag_dir, 300)
    path = bag_dir / "first_0.mcap"
    chunks = _chunk_indexes(path)
    first = chunks[0]
    _flip(path, first.chunk_start_offset + first.chunk_length // 2)
    raw = bytearray(path.read_bytes())
    raw[-8:] = b"\x00" * 8
    path.write_bytes(bytes(raw))
    kept = 300 - len(_in_chunk(first))
    with pytest.warns(BagRecoveryWarning) as record:
        reader = BagReader(path)
    texts = " | ".join(str(r.message) for r in record)
    assert f"offset {first.chunk_start_offset} is damaged" in texts
    assert f"recovered 0 messages in {len(chunks) - 1} chunks by a linear scan ({kept} more on channels [1]" in texts
    assert "complete apart from 1 damaged chunk(s)" in texts
    with reader, pytest.warns(BagRecoveryWarning, match="its Channel record was in a damaged chunk"):
        assert list(reader.messages()) == []
    assert reader._files[0].orphaned_messages[1] == kept


def test_metadata_count_that_disagrees_with_the_files_is_a_warning(tmp_path: Path):
    bag_dir = tmp_path / "counts"
    _write_clock_bag(bag_dir, 120)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagRecoveryWarning)
        BagReader(bag_dir).close()  # a consistent bag warns nothing
    meta = bag_dir / "metadata.yaml"
    text = meta.read_text()
    assert text.count("message_count: 120") >= 2
    meta.write_text(text.replace("message_count: 120", "message_count: 150"))
    with pytest.warns(BagRecoveryWarning, match=r"metadata\.yaml: message_count = 150, but the files hold 120"):
        reader = BagReader(bag_dir)
    with reader:
        assert len(list(reader.messages())) == 120


def test_missing_bag_and_bad_metadata_are_reported(tmp_path: Path):
    with pytest.raises(BagError, match=r"nowhere: no such bag directory or \.mcap file"):
        BagReader(tmp_path / "nowhere")
    (tmp_path / "hollow").mkdir()
    with pytest.raises(BagError, match=r"holds neither metadata\.yaml nor any \.mcap file"):
        BagReader(tmp_path / "hollow")
    bag_dir = tmp_path / "lost"
    _write_clock_bag(bag_dir, 10)
    (bag_dir / "lost_0.mcap").rename(bag_dir / "renamed.mcap")
    with pytest.raises(BagError, match=r"metadata\.yaml: relative_file_paths names missing"):
        BagReader(bag_dir)
    (bag_dir / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n")
    with pytest.raises(BagError, match=r"metadata\.yaml: key 'topics_with_message_count' missing"):
        BagReader(bag_dir)
