"""One scenario, two transports (issue 10.2): ``liftsim simulate``'s batch runner and the lock-step
live graph (what ``liftsim demo`` runs) write bags of the same shape, and the monitors find the same
episodes.

A short trip (0 -> 30 m, the thesis case's sway, 14 s of sim time). The batch bag and the recorder's
bag must hold the same topics (the recorder's ``/rosout`` and ``/parameter_events`` aside), and the
resonance and impact monitors' WARN/ERROR episodes (:func:`~liftsim_ros.batch.findings.read_findings`) must match in
monitor, rope, level and time: start and end within one publish period (1 s) — the live graph runs the
twin 20 ms behind its clock and its monitor timers are not aligned to whole seconds.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import pytest
import yaml
from ros_fixtures import domain_id

from liftsim_ros.batch.bagio import KEY_CASE_YAML, ContractBag
from liftsim_ros.batch.findings import read_findings
from liftsim_ros.batch.runner import BatchOptions, simulate
from liftsim_ros.commands.demo import NODES, config_dir
from liftsim_ros.io import BagReader
from liftsim_ros.physics.config import default_case_path, load_lift_case

pytestmark = pytest.mark.slow

DURATION_S = 14.0
TARGET_M = 30.0
PERIOD_S = 1.0  # the monitors' publish period
LIVE_ONLY = {"/rosout", "/parameter_events"}


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("shape")
    doc = yaml.safe_load(Path(default_case_path()).read_text(encoding="utf-8"))
    doc["scenario"]["trip"].update({"kind": "trip", "start_m": 0.0, "target_m": TARGET_M})
    case_path = tmp / "short.yaml"
    case_path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    case = load_lift_case(str(case_path))

    batch = tmp / "batch"
    with ContractBag(batch, {KEY_CASE_YAML: case_path.read_text(encoding="utf-8")}) as bag:
        simulate(case, BatchOptions(duration_s=DURATION_S), bag.write)

    live = tmp / "live"
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from rclpy.parameter import Parameter

    from liftsim_ros.nodes.graph import Graph, LockstepClock
    from liftsim_ros.nodes.recorder import Recorder

    cfg = config_dir()
    files = [str(cfg / f"{n}.yaml") for n in NODES if (cfg / f"{n}.yaml").is_file()]
    params: dict[str, dict[str, Any]] = {
        "building_sway": {"case": str(case_path)},
        "drive_profile": {"case": str(case_path), "trips": [TARGET_M], "start_delay_s": 1.0},
        "twin": {"case": str(case_path)},
        "resonance_monitor": {"case": str(case_path)},
        "impact_monitor": {"clearances_file": str(case_path)},
    }
    with Graph(NODES, use_sim_time=True, params=params, param_files=files, domain_id=domain_id(__name__)) as g:
        rec = Recorder(output=str(live), context=g.context, parameter_overrides=[Parameter("use_sim_time", value=True)])
        g.add_node(rec)
        clock = LockstepClock(g, dt_s=0.01)
        try:
            clock.run_until(DURATION_S)
        finally:
            rec.finish()
            clock.close()
    return batch, live


def _topics(path: Path) -> set[str]:
    with BagReader(path) as r:
        return set(r.topics)


def test_batch_and_live_bags_have_the_same_topics(bags: tuple[Path, Path]) -> None:
    batch, live = bags
    assert _topics(batch) == _topics(live) - LIVE_ONLY
    # the monitors ran in both, and the trip's ISO 18738-1 figures came out of the 256 Hz car vibration
    assert {"/twin/risk/resonance", "/twin/risk/impact", "/twin/car/vibration", "/twin/ride_quality"} <= _topics(batch)


def test_ride_quality_from_the_car_vibration_in_both(bags: tuple[Path, Path]) -> None:
    from liftsim_ros.batch.bagio import read_topic
    from liftsim_ros.io import messages as m

    rates = []
    for path in bags:
        with BagReader(path) as r:
            figs = [m.named_values(msg) for _, msg in read_topic(r, "/twin/ride_quality")]
        assert len(figs) == 1, path
        rates.append(figs[0]["input_rate_hz"])
        assert math.isfinite(figs[0]["max_acceleration_m_s2"])
    assert rates[0] == pytest.approx(256.0, rel=1e-6) and rates[1] == pytest.approx(256.0, rel=1e-3)


def _episodes(path: Path) -> list[tuple[str, int, float, float]]:
    """(monitor: rope, level, t0, t1) of the run's episodes within the scenario's sim time (the live graph's
    nodes may still report once after the lock-step clock stopped, stamped on the wall clock); t1 is NaN for
    an episode still open at the end (its end is where the recording stopped, not a finding)."""
    f = read_findings(path)
    eps = [(f"impact: {e.section}", e.level, e.t0_s, e.t1_s, e.ongoing) for e in f.impact]
    eps += [(f"resonance: {e.rope}/{e.plane}", e.level, e.t0_s, e.t1_s, e.ongoing) for e in f.resonance]
    ended = DURATION_S - PERIOD_S  # an episode ending in the last period may be open in the other run
    return sorted((n, lv, t0, math.nan if (ongoing or t1 >= ended) else t1)
                  for n, lv, t0, t1, ongoing in eps if t0 <= DURATION_S)  # fmt: skip


def test_monitor_episodes_match(bags: tuple[Path, Path]) -> None:
    batch, live = bags
    eb, el = _episodes(batch), _episodes(live)
    print("\nbatch episodes:", eb, "\nlive episodes: ", el)
    assert eb, "the thesis sway drives the ropes to the walls: there must be episodes to compare"
    assert [e[:2] for e in eb] == [e[:2] for e in el], f"episodes differ in monitor, rope or level:\n{eb}\n{el}"
    for b, li in zip(eb, el, strict=True):
        assert abs(b[2] - li[2]) <= PERIOD_S + 1e-9, ("start", b, li)
        assert math.isnan(b[3]) == math.isnan(li[3]), ("one ended, the other did not", b, li)
        assert math.isnan(b[3]) or abs(b[3] - li[3]) <= PERIOD_S + 1e-9, ("end", b, li)
