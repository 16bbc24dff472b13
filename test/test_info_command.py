"""``liftsim info``: what ``ros2 bag info`` prints, checked against rosbags' reading of the same bag."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import pytest
from rosbags.rosbag2 import Reader

from liftsim_ros.cli import main

SAMPLE = Path(__file__).resolve().parent.parent / "bags" / "sample"


def test_info_table_matches_rosbags(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(SAMPLE)]) == 0
    text = capsys.readouterr().out
    with Reader(SAMPLE) as r:
        total, start, end = r.message_count, r.start_time, r.end_time - 1  # rosbags' end is exclusive
        conns = {c.topic: c for c in r.connections}
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in r.connections}
    fields = dict(line.split(":", 1) for line in text.splitlines() if line and not line.startswith(" "))
    assert fields["Messages"].strip() == str(total)
    assert fields["Duration"].strip() == f"{(end - start) / 1e9:.9f}s"
    assert f"({start // 10**9}.{start % 10**9:09d})" in fields["Start"]
    assert f"({end // 10**9}.{end % 10**9:09d})" in fields["End"]
    assert fields["Storage id"].strip() == "mcap" and fields["ROS Distro"].strip() == "kilted"
    assert fields["Files"].strip() == "sample_0.mcap"
    rows = [line.split("Topic: ", 1)[1] for line in text.splitlines() if "Topic: " in line]
    assert len(rows) == len(conns)
    for row in rows:
        cells = dict(c.split(": ", 1) for c in ("Topic: " + row).split(" | "))
        conn = conns[cells["Topic"]]
        assert cells["Type"] == conn.msgtype
        assert int(cells["Count"]) == conn.msgcount
        assert cells["Serialization Format"] == "cdr"
        q = qos[cells["Topic"]]
        assert cells["QoS"] == f"{q.reliability.name.lower()}, {q.durability.name.lower()}, keep_last {q.depth}"


def test_info_json_and_bad_path(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["info", str(SAMPLE), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["messages"] == sum(t["count"] for t in d["topics"])
    assert d["size_bytes"] == (SAMPLE / "sample_0.mcap").stat().st_size
    assert main(["info", str(tmp_path / "nope")]) != 0
    assert "nope" in capsys.readouterr().err


def test_info_into_a_closed_pipe_is_quiet() -> None:
    """`liftsim info BAG | head -1`: the reader leaves early; no traceback, no "error", status 141."""
    import subprocess

    env = {**os.environ, "AMENT_PREFIX_PATH": sys.prefix}
    proc = subprocess.Popen([sys.executable, "-m", "liftsim_ros.cli", "info", str(SAMPLE)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the first write (head -0; head after its line)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141
    assert "Traceback" not in err and "error" not in err, err
