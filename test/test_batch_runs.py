"""The batch path end to end: simulate -> bag (ours and rosbags read it), resim bit-exactness,
report PNGs, the vertical-model ride-quality table. Short runs, N = 2 modes."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import pytest
import yaml

from liftsim_ros import contract
from liftsim_ros.batch import bagio
from liftsim_ros.cli import main
from liftsim_ros.io import BagReader, cdr
from liftsim_ros.io import messages as m

CONFIG = Path(__file__).resolve().parent.parent / "config"
DURATION = "13"  # the 20 m trip (from 1 s) has ended and rested: /twin/ride_quality is out
#: what the live graph (building_sway, drive_profile, twin, the three monitors, /clock) publishes
GRAPH_TOPICS = (
    "/clock", "/building/sway/displacement", "/building/sway/state", "/building/sway/estimate", "/drive/state",
    "/drive/plan", "/twin/rope/modal_state", "/twin/car/imu", "/twin/car/vibration", "/twin/rope/envelope",
    "/twin/rope/frequencies", "/twin/rope/markers", "/twin/forecast", "/twin/risk/resonance", "/twin/risk/impact",
    "/twin/ride_quality", "/diagnostics", "/tf", "/tf_static",
)  # fmt: skip
INPUTS = ("/clock", "/building/sway/displacement", "/building/sway/state", "/building/sway/estimate",
          "/drive/state", "/drive/plan")  # fmt: skip


def _write_case(path: Path, edit: dict[str, Any]) -> Path:
    doc = yaml.safe_load((CONFIG / "highrise.yaml").read_text(encoding="utf-8"))
    doc["scenario"]["trip"]["target_m"] = 20.0  # a 20 m trip
    for dotted, value in edit.items():
        node = doc
        *keys, last = dotted.split(".")
        for k in keys:
            node = node[k]
        node[last] = value
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    tmp = tmp_path_factory.mktemp("batch")
    case = _write_case(tmp / "short.yaml", {})
    out = tmp / "bags" / "sim"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["simulate", str(case), "--out", str(out), "--modes", "2", "--duration", DURATION, "--quiet"])
    assert rc == 0
    return out, case, buf.getvalue()


def _raw(path: Path, topics: tuple[str, ...]) -> list[tuple[str, int, bytes]]:
    with BagReader(path) as r:
        return [(msg.topic, msg.log_time_ns, msg.data) for msg in r.messages(topics)]


def test_simulate_summary(sim_bag: tuple[Path, Path, str]) -> None:
    _, _, text = sim_bag
    assert "worst rope displacement relative to the walls" in text
    assert "x real time" in text
    assert "resonance crossings passed" in text
    for sec in contract.SECTIONS:
        assert sec in text
    # default rates: the monitors ran and the 256 Hz car vibration gives the ISO 18738-1 table of the trip
    assert "reached WARN or ERROR" in text
    assert "ISO 18738-1 ride quality" in text and "car vibration at 256 Hz" in text


def test_bag_has_every_graph_topic_with_contract_types_and_sim_stamps(sim_bag: tuple[Path, Path, str]) -> None:
    path, _, _ = sim_bag
    with BagReader(path) as r:
        topics = r.topics
        assert set(topics) == set(GRAPH_TOPICS)
        for name in GRAPH_TOPICS:
            t = contract.topic(name)
            assert topics[name].type_name == t.type
            (q,) = topics[name].offered_qos_profiles
            assert (q.depth, q.reliability, q.durability) == (t.qos.depth, t.qos.reliability, t.qos.durability)
        assert topics["/drive/plan"].message_count == 1
        assert topics["/drive/plan"].offered_qos_profiles[0].durability == "transient_local"
        end_ns = round(float(DURATION) * 1e9)
        assert topics["/clock"].message_count == int(float(DURATION) * 100)
        assert topics["/twin/rope/modal_state"].message_count == int(float(DURATION) * 100)
        assert topics["/building/sway/state"].message_count == int(float(DURATION) * 50)
        assert topics["/twin/rope/envelope"].message_count == int(float(DURATION) * 10)
        last: dict[str, int] = {}
        prev_log = 0
        for msg in r.messages():
            assert msg.log_time_ns >= prev_log
            prev_log = msg.log_time_ns
            assert 0 < msg.log_time_ns <= end_ns
            if msg.topic in ("/tf", "/tf_static"):  # no tf2_msgs Python class here: test_io_interop reads them
                continue
            obj = cdr.deserialize(msg.data, msg.type_name)
            if msg.topic == "/clock":
                assert m.time_to_ns(obj.clock) == msg.log_time_ns
            elif msg.topic == "/twin/rope/markers":
                assert all(m.time_to_ns(mk.header.stamp) == msg.log_time_ns for mk in obj.markers)
            elif msg.topic not in ("/drive/plan", "/twin/forecast"):
                assert m.time_to_ns(obj.header.stamp) == msg.log_time_ns, msg.topic
            if msg.topic != "/diagnostics":  # three nodes' statuses share a stamp
                assert msg.log_time_ns > last.get(msg.topic, -1), msg.topic
            last[msg.topic] = msg.log_time_ns


def test_rosbags_reads_the_bag(sim_bag: tuple[Path, Path, str]) -> None:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path, _, _ = sim_bag
    store = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == set(GRAPH_TOPICS)
        for name, c in conns.items():
            assert c.msgtype == contract.topic(name).type
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        seen: set[str] = set()
        for conn, _t_ns, raw in reader.messages():
            if conn.topic in seen:
                continue
            seen.add(conn.topic)
            store.deserialize_cdr(raw, conn.msgtype)  # strict: the payload is exactly the message
        assert seen == set(GRAPH_TOPICS)
        assert reader.duration > 0


def test_simulate_refuses_an_existing_bag_and_a_bad_config(
    sim_bag: tuple[Path, Path, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, case, _ = sim_bag
    with pytest.raises(SystemExit) as exc:  # a usage error (argparse, exit 2): bags are never overwritten
        main(["simulate", str(case), "--out", str(path), "--quiet"])
    assert exc.value.code == 2
    assert "already exists" in capsys.readouterr().err
    bad = _write_case(tmp_path / "bad.yaml", {"installation.masses.car_kg": -5.0})
    assert main(["simulate", str(bad), "--out", str(tmp_path / "x"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "car_kg" in err and "-5.0" in err


@pytest.mark.slow
def test_resim_copies_inputs_bit_exactly_and_changes_outputs(
    sim_bag: tuple[Path, Path, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, _, _ = sim_bag
    heavy = _write_case(tmp_path / "heavy.yaml", {"installation.masses.car_kg": 12000.0})
    out = tmp_path / "resim"
    assert main(["resim", str(path), "--config", str(heavy), "--out", str(out), "--modes", "2", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "copied unchanged" in text and "worst rope displacement" in text
    assert _raw(out, INPUTS) == _raw(path, INPUTS)
    with BagReader(out) as r:
        assert set(GRAPH_TOPICS) <= set(r.topics)
    old, new = _raw(path, ("/twin/rope/modal_state",)), _raw(out, ("/twin/rope/modal_state",))
    assert [t for _, t, _ in old] == [t for _, t, _ in new]
    assert sum(a[2] != b[2] for a, b in zip(old, new, strict=True)) > 0.9 * len(old)
    # same config: the twin reproduces its own outputs closely (SampledSway spline vs exact sway)
    same = tmp_path / "same"
    assert main(["resim", str(path), "--out", str(same), "--modes", "2", "--quiet", "--no-forecast"]) == 0
    capsys.readouterr()
    with BagReader(path) as r0, BagReader(same) as r1:
        e0 = [m.envelope_from_msg(cdr.deserialize(x.data, x.type_name)) for x in r0.messages("/twin/rope/envelope")]
        e1 = [m.envelope_from_msg(cdr.deserialize(x.data, x.type_name)) for x in r1.messages("/twin/rope/envelope")]
    assert e1[-1].envelope_m == pytest.approx(e0[-1].envelope_m, rel=0.02, abs=1e-3)


def test_report_writes_pngs_and_summary(
    sim_bag: tuple[Path, Path, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, _, _ = sim_bag
    out = tmp_path / "report"
    assert main(["report", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for name in ("displacement", "envelopes", "orbits", "frequencies", "monitors", "ride_quality"):
        png = out / f"{name}.png"
        assert png.is_file() and png.stat().st_size > 10_000, name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "worst m" in text and "levels (worst over the run)" in text
    # the batch run ran the monitors, and the twin's 256 Hz car vibration gives the ISO 18738-1 table
    assert "no monitor levels recorded" not in text
    assert "200 Hz" not in text and "ISO 18738" in text


def test_vertical_model_simulate_prints_ride_quality(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "vert"
    assert main(["simulate", str(CONFIG / "vertical_2to1.yaml"), "--out", str(out), "--quiet", "--rate", "250"]) == 0
    text = capsys.readouterr().out
    assert "ISO 18738-1 ride quality" in text
    assert "Max jerk" in text and "V max" in text
    with BagReader(out) as r:
        assert {"/twin/car/imu", "/drive/state", "/clock", "/drive/plan"} <= set(r.topics)
        assert r.topics["/twin/car/imu"].type_name == "sensor_msgs/msg/Imu"
    assert main(["report", str(out), "--out", str(tmp_path / "rep")]) == 0
    rep = capsys.readouterr().out
    assert "ISO 18738-1 ride quality" in rep
    assert (tmp_path / "rep" / "ride_quality.png").stat().st_size > 10_000


def test_bagio_needs_inputs(tmp_path: Path) -> None:
    from liftsim_ros.errors import BagError

    with bagio.ContractBag(tmp_path / "b") as bag:
        bag.write("/clock", 1, m.clock_msg(1))
    with pytest.raises(BagError, match="no /building/sway/state"):
        bagio.read_inputs(tmp_path / "b")


@pytest.mark.slow
def test_coupled_2to1_case_simulates_and_reports_ride_quality(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """config/midrise_2to1.yaml (seed-001 structure coupled, 2:1 with every fall a section, PI speed
    loop) through the whole batch path: twin, forecast, crossings, bag, report with the ISO table."""
    out = tmp_path / "mid"
    args = ["simulate", str(CONFIG / "midrise_2to1.yaml"), "--out", str(out), "--modes", "2", "--quiet"]
    assert main([*args, "--duration", "12", "--rate", "250"]) == 0
    text = capsys.readouterr().out
    assert "midrise-2to1" in text and "resonance crossings passed" in text
    for sec in contract.SECTIONS:
        assert sec in text
    assert main(["report", str(out), "--out", str(tmp_path / "rep")]) == 0
    rep = capsys.readouterr().out
    assert "ISO 18738-1 ride quality" in rep and "Max acceleration" in rep
