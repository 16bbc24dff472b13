"""The main job end to end, shortened: ``liftsim demo --duration 12`` on the embedded case.

Runs the real command in a subprocess (its own DDS domains, localhost only): both runs
(without, then with sway_operation) must record the graph's topics with the monitors'
statuses, the controller must act in the second run only, and the console must print
the sway, both runs' verdicts and the comparison, all read back from those bags.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import pytest

from liftsim_ros.batch.findings import read_findings
from liftsim_ros.io import BagReader
from liftsim_ros.io.cdr import deserialize

pytestmark = pytest.mark.slow

GRAPH = ("/clock", "/building/sway/state", "/drive/plan", "/drive/state", "/twin/rope/modal_state",
         "/twin/rope/envelope", "/twin/car/imu", "/twin/risk/impact", "/twin/risk/resonance",
         "/diagnostics")  # fmt: skip


def test_short_demo_records_both_runs_and_compares(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(
        [sys.executable, "-m", "liftsim_ros.cli", "demo", "--duration", "12", "--out", str(out),
         "--domain", str(60 + os.getpid() % 40), "--no-report"],
        capture_output=True, text=True, timeout=900, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = proc.stdout
    assert "peak acceleration 3.198 m/s^2" in text  # (2 pi 0.30 Hz)^2 x 0.90 m, the case's in-plane sway
    assert "run 1/2 (without control): 12.0 s simulated" in text
    assert "run 2/2 (with sway_operation): 12.0 s simulated" in text
    limits = {}
    for sub in ("1-no-control", "2-sway-operation"):
        reader = BagReader(out / sub)
        topics = reader.topics
        for name in GRAPH:
            assert name in topics, f"{sub}: {name} not recorded; have {sorted(topics)}"
            assert topics[name].message_count > 0
        # lock-step: the twin publishes a new state on every 100 Hz tick (config/twin.yaml rate_hz; each
        # state once), over the whole 12 s: stamps 10 ms apart, none skipped
        stamps = [deserialize(m.data, m.type_name).header.stamp for m in reader.messages(topics=["/twin/car/imu"])]
        t = [st.sec + 1e-9 * st.nanosec for st in stamps]
        assert t[-1] - t[0] > 11.0
        gaps = [b - a for a, b in itertools.pairwise(t)]
        assert max(gaps) <= 0.01 + 1e-6, f"{sub}: the twin skipped ticks (largest stamp gap {max(gaps):.3f} s)"
        assert len(t) >= 0.95 * 100 * (t[-1] - t[0]), f"{sub}: {len(t)} twin states in {t[-1] - t[0]:.2f} s"
        limits[sub] = [deserialize(m.data, m.type_name).data for m in reader.messages(topics=["/drive/speed_limit"])]
        f = read_findings(out / sub)
        assert f"verdict: {f.verdict()}" in text  # the printed findings are this bag's
    assert limits["1-no-control"] == []
    # the design sway puts a rope against the travelling cable within a second: sway_operation slows the car
    assert limits["2-sway-operation"] and min(limits["2-sway-operation"]) < 4.0
    assert "=== before and after" in text and "contact events (all ropes)" in text
