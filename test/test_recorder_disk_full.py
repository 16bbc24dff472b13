"""The recorder node on a full disk (issue 11.6): a clear console error while it runs, then on
SIGINT a finished, readable bag with a valid metadata.yaml, exit status 1, no traceback.

Needs a tiny tmpfs (root may mount one); skipped where mounting is not allowed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import String
from tmpfs import mounted_tmpfs

from liftsim_ros.io import BagReader, BagRecoveryWarning
from liftsim_ros.io.metadata import read_metadata

DOMAIN_ID = 170 + os.getpid() % 30
REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def tiny_tmpfs(tmp_path: Path) -> Iterator[Path]:
    with mounted_tmpfs(tmp_path, "384k", lazy_umount=True) as mnt:
        yield mnt


def test_recorder_on_a_full_disk(tiny_tmpfs: Path) -> None:
    out = tiny_tmpfs / "rec"
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "liftsim_ros.nodes.recorder", "--ros-args", "-p", f"output:={out}",
         "-p", "topics:=[/fill]", "-p", "discovery_period_s:=0.2", "-p", "compression:=none",
         "-p", "chunk_size_bytes:=16384", "-p", "flush_period_s:=0.1", "-p", "tf:=false"],
        env=env, cwd=str(REPO), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)  # type: ignore[union-attr]
    reader.start()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    node = Node(f"filler_{os.getpid()}", context=ctx)
    sent: list[str] = []
    try:
        pub = node.create_publisher(String, "/fill", 1000)
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert pub.get_subscription_count() > 0, "".join(lines)
        for i in range(120):  # ~1.2 MB of incompressible text into 384 kB
            text = f"{i:06d}:" + os.urandom(5000).hex()
            pub.publish(String(data=text))
            sent.append(text)
            time.sleep(0.01)
        deadline = time.monotonic() + 15
        while not any("No space left on device" in ln for ln in lines) and time.monotonic() < deadline:
            time.sleep(0.05)
        error_seen_while_running = any("No space left on device" in ln for ln in lines)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        reader.join(5)
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    output = "".join(lines)
    assert error_seen_while_running, output  # on the console at once, not only at SIGINT
    assert "Traceback" not in output, output
    assert proc.returncode == 1, output
    assert "recorder: error:" in output and "disk full" in output
    meta = read_metadata(out)
    assert not list(out.glob("*.tmp"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BagRecoveryWarning)
        with BagReader(out) as bag:
            got = [m.data for m in bag.messages("/fill")]
    assert not any("metadata.yaml" in str(w.message) for w in caught)
    assert 0 < len(got) == meta.message_count < len(sent)
    from rclpy.serialization import deserialize_message

    texts = [deserialize_message(d, String).data for d in got]
    assert texts == sent[: len(texts)]  # a prefix of what was sent, byte for byte
