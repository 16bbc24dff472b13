"""``liftsim info <bag>``: what ``ros2 bag info`` prints, for any rosbag2 MCAP bag (ours or not).

Files, bag size, storage id, ROS distro, duration, start and end (local time and seconds
since the epoch), message count, and one line per topic with type, count and serialization
format, followed by the offered QoS (reliability, durability, history depth) that
``ros2 bag info`` keeps in ``metadata.yaml``. ``--json`` prints the same as one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

NAME = "info"
HELP = "what 'ros2 bag info' prints: files, size, duration, start, end, messages, topics, QoS"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", help="bag directory (with or without metadata.yaml) or one .mcap file")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of the table")


def _size(n: int) -> str:
    """Bytes as ``ros2 bag info`` shows them (B, KiB, MiB, GiB)."""
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024.0 or unit == "GiB":
            return f"{n} B" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1024.0
    return f"{n} B"  # unreachable


def _stamp(t_ns: int) -> str:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return time.strftime("%b %d %Y %H:%M:%S", time.localtime(sec)) + f".{nsec:09d} ({sec}.{nsec:09d})"


def _qos(q: Any) -> dict[str, Any]:
    return {"reliability": q.reliability, "durability": q.durability, "history": q.history, "depth": q.depth}


def describe(path: str | Path) -> dict[str, Any]:
    """The bag's summary as plain data (what :func:`run` prints)."""
    from liftsim_ros.io import BagReader

    with BagReader(path) as reader:
        files = [Path(f) for f in reader.files]
        start, end = reader.start_time_ns, reader.end_time_ns
        meta = reader.metadata
        topics = []
        for info in sorted(reader.topics.values(), key=lambda t: t.name):
            topics.append(
                {
                    "topic": info.name,
                    "type": info.type_name,
                    "count": info.message_count,
                    "serialization_format": info.serialization_format,
                    "qos": [_qos(q) for q in info.offered_qos_profiles],
                }
            )
        return {
            "files": [f.name for f in files],
            "size_bytes": sum(f.stat().st_size for f in files),
            "storage_id": meta.storage_identifier if meta is not None else "mcap",
            "ros_distro": meta.ros_distro if meta is not None else "",
            "start_ns": start,
            "end_ns": end,
            "duration_ns": (end - start) if start is not None and end is not None else 0,
            "messages": reader.message_count,
            "topics": topics,
            "recovered": reader.recovered,
        }


def _qos_text(q: dict[str, Any]) -> str:
    """``reliable, volatile, keep_last 10``; a history DDS discovery left unknown is left out."""
    text = f"{q['reliability']}, {q['durability']}"
    return text + (f", {q['history']} {q['depth']}" if q["history"] in ("keep_last", "keep_all") else "")


def format_info(d: dict[str, Any]) -> str:
    label = "{:<19}".format
    lines = [
        label("Files:") + ("\n" + " " * 19).join(d["files"]),
        label("Bag size:") + _size(d["size_bytes"]),
        label("Storage id:") + d["storage_id"],
        label("ROS Distro:") + (d["ros_distro"] or "-"),
        label("Duration:") + f"{d['duration_ns'] / 1e9:.9f}s",
        label("Start:") + (_stamp(d["start_ns"]) if d["start_ns"] is not None else "-"),
        label("End:") + (_stamp(d["end_ns"]) if d["end_ns"] is not None else "-"),
        label("Messages:") + str(d["messages"]),
    ]
    rows = []
    for t in d["topics"]:
        qos = "; ".join(_qos_text(q) for q in t["qos"]) or "-"
        rows.append(
            f"Topic: {t['topic']} | Type: {t['type']} | Count: {t['count']} | "
            f"Serialization Format: {t['serialization_format']} | QoS: {qos}"
        )
    lines.append(label("Topic information:") + ("\n" + " " * 19).join(rows or ["-"]))
    if d["recovered"]:
        lines.append("(recovered: the bag was not closed cleanly; counts are of the readable chunks)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    d = describe(args.bag)
    print(json.dumps(d, indent=2) if args.json else format_info(d))
    return 0
