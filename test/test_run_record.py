"""``liftsim run --record DIR --foxglove 0``: the live graph on wall time with the recorder and
the Foxglove view in the same process; the bag has the drive state and the /tf it implies.
The graph needs a few seconds to start (the twin tabulates its coupled frequencies), hence 20 s."""

from __future__ import annotations

import contextlib
import io
import os
import sys
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import pytest
from ros_fixtures import domain_id

from liftsim_ros.cli import main
from liftsim_ros.io import BagReader


@pytest.mark.slow
def test_run_records_a_bag_with_tf(tmp_path: Path) -> None:
    out = tmp_path / "rec"
    args = ["run", "--duration", "20", "--no-monitors", "--record", str(out), "--foxglove", "0",
            "--domain-id", str(domain_id(__name__)), "--status-every", "3"]  # fmt: skip
    with contextlib.redirect_stdout(io.StringIO()) as text:
        assert main(args) == 0
    assert f"recording to {out}" in text.getvalue()
    with BagReader(out) as reader:
        counts = {name: t.message_count for name, t in reader.topics.items()}
    assert counts["/drive/state"] > 0 and counts["/tf"] == counts["/drive/state"]
    assert counts["/tf_static"] == 1
    assert counts.get("/building/sway/state", 0) > 0
