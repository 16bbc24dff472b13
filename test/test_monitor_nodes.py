"""The monitor nodes with real rclpy on an isolated domain: synthetic inputs in, diagnostics and risk out.

Every wait is bounded (spin until a condition holds or a deadline passes) and no
assertion is about timing.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 50)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.io import messages as m
from liftsim_ros.nodes.ros_env import topic_qos

WAIT_S = 8.0
F_SWAY = (0.30, 0.25)


@pytest.fixture(scope="module")
def context() -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


class Probe(Node):
    """Publishes the inputs, records /diagnostics, /twin/risk/* (as <monitor>/<name>) and any other output asked for."""

    def __init__(self, context: Context, extra: dict[str, type] | None = None):
        super().__init__("probe", context=context)
        self.diag: dict[str, Any] = {}  # latest DiagnosticStatus by name
        self.risk: dict[str, float] = {}
        self.got: dict[str, list[Any]] = {}
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, topic_qos("/diagnostics"))
        for risk, prefix in (("/twin/risk/resonance", "resonance/"), ("/twin/risk/impact", "impact/")):
            self.create_subscription(JointState, risk, lambda msg, p=prefix: self._on_risk(p, msg), topic_qos(risk))
        for topic, typ in (extra or {}).items():
            self.got[topic] = []
            self.create_subscription(typ, topic, lambda msg, t=topic: self.got[t].append(msg), topic_qos(topic))
        self.pubs: dict[str, Any] = {}

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            self.diag[st.name] = st

    def _on_risk(self, prefix: str, msg: JointState) -> None:
        self.risk.update({prefix + k: v for k, v in m.named_values(msg).items()})

    def publish(self, topic: str, msg: Any) -> None:
        if topic not in self.pubs:
            self.pubs[topic] = self.create_publisher(type(msg), topic, topic_qos(topic))
        self.pubs[topic].publish(msg)

    def level(self, name: str) -> int | None:
        st = self.diag.get(name)
        return None if st is None else m.level_of(st)

    def values(self, name: str) -> dict[str, str]:
        return m.diagnostic_values(self.diag[name])


def spin_until(nodes: list[Node], cond: Callable[[], bool], timeout_s: float = WAIT_S,
               each: Callable[[], None] | None = None) -> bool:
    ex = SingleThreadedExecutor(context=nodes[0].context)
    for n in nodes:
        ex.add_node(n)
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if each is not None:
                each()
            ex.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return False
    finally:
        for n in nodes:
            ex.remove_node(n)
        ex.shutdown()


def wait_connected(nodes: list[Node], probe: Probe, topics: list[str]) -> None:
    """Until the probe's publishers see a subscriber (discovery is asynchronous)."""
    assert spin_until(nodes, lambda: all(probe.pubs[t].get_subscription_count() > 0 for t in topics))


# ---------------------------------------------------------------------------
# resonance monitor
# ---------------------------------------------------------------------------


def _freq_msg(hz: dict[tuple[str, str], float], default: float = 5.0) -> JointState:
    names, vals = [], []
    for p in PLANES:
        for s in SECTIONS:
            names.append(f"{s}/{p}/f1_hz")
            vals.append(hz.get((s, p), default))
    names += ["vertical/f1_hz"]
    vals += [8.0]
    return m.named_vector_msg(0, "", names, vals)


def _sway_msg(amp: float = 0.5, valid: bool = True) -> JointState:
    return m.sway_estimate_msg(0, F_SWAY, (amp, amp), valid)


@pytest.fixture
def resonance(context: Context) -> Iterator[tuple[Node, Probe]]:
    from liftsim_ros.nodes.resonance_monitor import ResonanceMonitorNode

    node = ResonanceMonitorNode(
        context=context, parameter_overrides=[Parameter("min_dwell_s", value=0.0)]
    )
    probe = Probe(context)
    yield node, probe
    probe.destroy_node()
    node.destroy_node()


def test_resonance_monitor_flags_the_right_section(resonance: tuple[Node, Probe]) -> None:
    node, probe = resonance
    nodes = [node, probe]
    fr = _freq_msg({("comp_car", "in_plane"): F_SWAY[0], ("susp_cw", "out_of_plane"): F_SWAY[1] * 1.06})

    def feed() -> None:
        probe.publish("/building/sway/estimate", _sway_msg())
        probe.publish("/twin/rope/frequencies", fr)

    feed()
    wait_connected(nodes, probe, ["/building/sway/estimate", "/twin/rope/frequencies"])
    name = "resonance_monitor: comp_car/in_plane"
    assert spin_until(nodes, lambda: probe.level(name) == m.ERROR, each=feed)
    assert spin_until(nodes, lambda: probe.level("resonance_monitor: susp_cw/out_of_plane") == m.WARN, each=feed)
    kv = probe.values(name)
    assert kv["kind"] == "primary" and kv["mode"] == "1" and float(kv["sway_freq_hz"]) == pytest.approx(0.30)
    assert probe.level("resonance_monitor: susp_car/in_plane") == m.OK
    assert spin_until(nodes, lambda: probe.risk.get("resonance/comp_car/in_plane/level") == 2.0, each=feed)
    assert probe.risk["resonance/comp_cw/in_plane/level"] == 0.0


def test_resonance_monitor_sway_off_is_ok(resonance: tuple[Node, Probe]) -> None:
    node, probe = resonance
    nodes = [node, probe]
    fr = _freq_msg({("comp_car", "in_plane"): F_SWAY[0]})
    for off in (_sway_msg(amp=0.0), _sway_msg(valid=False)):
        probe.diag.clear()

        def feed(off: JointState = off) -> None:
            probe.publish("/building/sway/estimate", off)
            probe.publish("/twin/rope/frequencies", fr)

        feed()
        wait_connected(nodes, probe, ["/building/sway/estimate", "/twin/rope/frequencies"])
        keys = [f"resonance_monitor: {s}/{p}" for s in SECTIONS for p in PLANES]
        assert spin_until(nodes, lambda keys=keys: all(probe.level(k) == m.OK for k in keys), each=feed)


def test_resonance_monitor_rejects_bad_messages_without_crashing(resonance: tuple[Node, Probe]) -> None:
    node, probe = resonance
    nodes = [node, probe]
    bad_nan = _freq_msg({("comp_car", "in_plane"): math.nan})
    bad_layout = m.named_vector_msg(0, "", ["comp_car/in_plane/First hz", "susp_car/in_plane/f1_hz"], [0.3, 0.2])
    short = JointState(name=["comp_car/in_plane/f1_hz", "comp_car/in_plane/f2_hz"], position=[0.3])
    probe.publish("/twin/rope/frequencies", bad_nan)
    wait_connected(nodes, probe, ["/twin/rope/frequencies"])
    for bad, word in ((bad_nan, "finite frequency"), (bad_layout, "well-formed"), (short, "one value per name")):
        assert spin_until(
            nodes, lambda w=word: w in probe.values("resonance_monitor").get("last_rejection", "")
            if "resonance_monitor" in probe.diag else False,
            each=lambda b=bad: probe.publish("/twin/rope/frequencies", b),
        ), word
        assert probe.level("resonance_monitor") == m.WARN
    # still alive: a good message clears the rejection
    good = _freq_msg({})
    assert spin_until(nodes, lambda: probe.level("resonance_monitor") == m.OK,
                      each=lambda: probe.publish("/twin/rope/frequencies", good))
    assert int(probe.values("resonance_monitor")["messages_rejected"]) >= 3


def test_resonance_monitor_reports_the_next_planned_crossing(resonance: tuple[Node, Probe]) -> None:
    from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip

    node, probe = resonance
    nodes = [node, probe]
    t0 = m.ns_to_s(node.get_clock().now().nanoseconds) + 1.0
    trip = SCurveTrip.plan(0.0, 236.0, DriveLimits(4.0, 1.8, 1.8), t0_s=t0)
    plan = m.plan_msg(m.PlanKnots.of(trip))
    fr = _freq_msg({})

    def feed() -> None:
        probe.publish("/building/sway/estimate", _sway_msg())
        probe.publish("/twin/rope/frequencies", fr)

    probe.publish("/drive/plan", plan)
    feed()
    wait_connected(nodes, probe, ["/drive/plan", "/building/sway/estimate", "/twin/rope/frequencies"])
    name = "resonance_monitor: comp_cw/in_plane"  # thesis case: mode 2 primary near 33 m, ~10 s into the trip
    assert spin_until(nodes, lambda: name in probe.diag and "next_crossing_in_s" in probe.values(name), each=feed)
    kv = probe.values(name)
    assert 0.0 < float(kv["next_crossing_car_height_m"]) < 236.0
    assert 0.0 <= float(kv["next_crossing_in_s"]) < trip.t_end_s - t0 + 1.0
    assert int(probe.values("resonance_monitor")["planned_crossings"]) > 0


# ---------------------------------------------------------------------------
# impact monitor
# ---------------------------------------------------------------------------


def _envelope_msg(disp: dict[str, float], default: float = 0.05) -> JointState:
    w = [[disp.get(s, default) for s in SECTIONS], [0.02] * len(SECTIONS)]
    z = [[100.0] * len(SECTIONS)] * 2
    radial = [math.hypot(w[0][i], w[1][i]) for i in range(len(SECTIONS))]
    import numpy as np

    return m.envelope_msg(0, np.array(w), np.array(z), np.array(w), np.array(radial))


@pytest.fixture
def impact(context: Context) -> Iterator[tuple[Node, Probe]]:
    from liftsim_ros.nodes.impact_monitor import ImpactMonitorNode

    params = [Parameter("min_dwell_s", value=0.0)]
    for s in SECTIONS:
        params += [Parameter(f"clearances.{s}.in_plane_m", value=0.5),
                   Parameter(f"clearances.{s}.out_of_plane_m", value=0.4)]
    node = ImpactMonitorNode(context=context, parameter_overrides=params)
    probe = Probe(context)
    yield node, probe
    probe.destroy_node()
    node.destroy_node()


def test_impact_monitor_levels_margins_and_contacts(impact: tuple[Node, Probe]) -> None:
    node, probe = impact
    nodes = [node, probe]
    msg = _envelope_msg({"comp_cw": 0.52, "susp_car": 0.40})  # contact; 20 % margin

    def feed() -> None:
        probe.publish("/twin/rope/envelope", msg)

    feed()
    wait_connected(nodes, probe, ["/twin/rope/envelope"])
    assert spin_until(nodes, lambda: probe.level("impact_monitor: comp_cw") == m.ERROR, each=feed)
    assert spin_until(nodes, lambda: probe.level("impact_monitor: susp_car") == m.WARN, each=feed)
    assert probe.level("impact_monitor: comp_car") == m.OK
    kv = probe.values("impact_monitor: comp_cw")
    assert float(kv["margin_m"]) == pytest.approx(-0.02) and kv["contacts"] == "1" and kv["direction"] == "in_plane"
    assert spin_until(nodes, lambda: probe.risk.get("impact/comp_cw/level") == 2.0, each=feed)
    assert probe.risk["impact/comp_cw/margin_m"] == pytest.approx(-0.02)
    assert probe.risk["impact/susp_car/level"] == 1.0


def test_impact_monitor_rejects_bad_envelopes(impact: tuple[Node, Probe]) -> None:
    node, probe = impact
    nodes = [node, probe]
    bad = _envelope_msg({"comp_cw": math.nan})
    probe.publish("/twin/rope/envelope", bad)
    wait_connected(nodes, probe, ["/twin/rope/envelope"])
    assert spin_until(nodes, lambda: probe.level("impact_monitor") == m.WARN,
                      each=lambda: probe.publish("/twin/rope/envelope", bad))
    assert "must be finite" in probe.values("impact_monitor")["last_rejection"]
    good = _envelope_msg({})
    assert spin_until(nodes, lambda: probe.level("impact_monitor") == m.OK and probe.level(
        "impact_monitor: comp_cw") == m.OK, each=lambda: probe.publish("/twin/rope/envelope", good))


def test_impact_monitor_refuses_bad_clearances(context: Context) -> None:
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.nodes.impact_monitor import ImpactMonitorNode

    with pytest.raises(ConfigError, match=r"clearances.susp_car.out_of_plane_m = None: is required"):
        ImpactMonitorNode(context=context, parameter_overrides=[Parameter("clearances.susp_car.in_plane_m", value=0.5)])


def test_impact_monitor_reads_installation_clearances_from_a_file(context: Context, tmp_path: Any) -> None:
    from liftsim_ros.nodes.impact_monitor import ImpactMonitorNode

    f = tmp_path / "lift.yaml"
    f.write_text("installation:\n  clearances:\n    comp_cw: {in_plane_m: 0.5, out_of_plane_m: 0.4}\n")
    node = ImpactMonitorNode(context=context, parameter_overrides=[Parameter("clearances_file", value=str(f))])
    try:
        assert node.station.monitor.sections == ("comp_cw",)
    finally:
        node.destroy_node()


# ---------------------------------------------------------------------------
# ride quality monitor
# ---------------------------------------------------------------------------


def test_ride_quality_monitor_publishes_the_figures_at_trip_end(context: Context) -> None:
    import numpy as np

    from liftsim_ros.nodes.ride_quality_monitor import RideQualityMonitorNode
    from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip

    node = RideQualityMonitorNode(context=context)
    probe = Probe(context, {"/twin/ride_quality": JointState})
    nodes = [node, probe]
    try:
        trip = SCurveTrip.plan(0.0, 20.0, DriveLimits(2.5, 1.0, 1.0), t0_s=3.0)
        t = np.arange(0.0, trip.t_end_s + 2.5, 0.01)
        k = [0]

        def feed() -> None:  # a few samples per spin: the subscriber keeps up with the depth-10 queues
            for _ in range(2):
                if k[0] >= t.size:
                    return
                tk = float(t[k[0]])
                p, v, a, j = trip.sample(tk)
                t_ns = m.s_to_ns(tk)
                acc = (0.05 * math.sin(2 * math.pi * tk), 0.0, a)
                probe.publish("/twin/car/vibration", m.car_vibration_msg(t_ns, acc))
                probe.publish("/drive/state", m.drive_state_msg(t_ns, (p, v, a, j)))
                k[0] += 1

        probe.publish("/twin/car/vibration", m.car_vibration_msg(0, (0.0, 0.0, 0.0)))
        probe.publish("/drive/state", m.drive_state_msg(0, (0.0, 0.0, 0.0, 0.0)))
        wait_connected(nodes, probe, ["/twin/car/vibration", "/drive/state"])
        assert spin_until(nodes, lambda: bool(probe.got["/twin/ride_quality"]), timeout_s=40.0, each=feed)
        fig = m.named_values(probe.got["/twin/ride_quality"][0])
        assert fig["v_max_m_s"] == pytest.approx(2.5, rel=1e-3)
        assert fig["trip_end_height_m"] == pytest.approx(20.0)
        assert math.isfinite(fig["max_pk_pk_x_m_s2"]) and fig["max_pk_pk_x_m_s2"] > 0.05
        assert spin_until(nodes, lambda: "ride_quality_monitor" in probe.diag
                          and probe.values("ride_quality_monitor").get("trips") == "1")
    finally:
        probe.destroy_node()
        node.destroy_node()


# ---------------------------------------------------------------------------
# sway operation
# ---------------------------------------------------------------------------


def test_sway_operation_lowers_the_speed_and_parks_at_a_safe_floor(context: Context) -> None:
    from liftsim_ros.nodes.sway_operation import SwayOperationNode

    node = SwayOperationNode(context=context, parameter_overrides=[
        Parameter("reduced_speed_m_s", value=1.5), Parameter("decision_rate_hz", value=10.0)])
    probe = Probe(context, {"/drive/speed_limit": Float64, "/drive/command": Float64})
    nodes = [node, probe]
    try:
        risk = m.impact_risk_msg(0, [("comp_car", 0.1, 1)])

        def feed() -> None:
            probe.publish("/building/sway/estimate", m.sway_estimate_msg(0, (0.30, 0.25), (0.9, 0.35), True))
            probe.publish("/drive/state", m.drive_state_msg(0, (40.0, 0.0, 0.0, 0.0)))
            probe.publish("/twin/risk/impact", risk)

        feed()
        wait_connected(nodes, probe, ["/building/sway/estimate", "/drive/state", "/twin/risk/impact"])
        assert spin_until(nodes, lambda: bool(probe.got["/drive/command"]), each=feed)
        assert spin_until(nodes, lambda: any(x.data == 1.5 for x in probe.got["/drive/speed_limit"]), each=feed)
        target = probe.got["/drive/command"][0].data
        assert 40.0 in node.op.avoid_m and target in (20.0, 60.0) and target not in node.op.avoid_m
        assert spin_until(nodes, lambda: "sway_operation" in probe.diag, each=feed)
        assert "40" in probe.values("sway_operation")["floors_to_avoid_m"].split(",")
        assert len(probe.got["/drive/command"]) == 1  # sent once, then waits for the car
    finally:
        probe.destroy_node()
        node.destroy_node()
