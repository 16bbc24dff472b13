"""sway_operation: a controller prototype acting on the rope risk (see
:mod:`liftsim_ros.monitors.sway_operation` for the policy).

Subscribes ``/twin/risk`` (from both monitors, merged), ``/building/sway/estimate``
(for the floors to avoid: :func:`~liftsim_ros.physics.modes.resonance_map` of the
case at the estimated sway frequencies, then
:func:`~liftsim_ros.physics.modes.floors_to_avoid`) and ``/drive/state``;
publishes ``/drive/speed_limit`` and ``/drive/command`` when the policy decides,
and its status on ``/diagnostics`` (``sway_operation``).

Parameters (``config/sway_operation.yaml``): case ("" = embedded high-rise),
enabled (false: decide and report, publish no commands), normal_speed_m_s
(<= 0: the case's drive v_max), reduced_speed_m_s, restore_after_s, floor_band_m,
at_floor_m, parked_speed_m_s, command_hold_s, the four ``*_level`` thresholds,
min_sway_amplitude_m, map_heights, sway_change_tolerance, decision_rate_hz,
risk_stale_after_s.
"""

from __future__ import annotations

import time
from dataclasses import fields
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.monitors import sway_operation as so
from liftsim_ros.monitors.resonance import parse_sway_estimate
from liftsim_ros.nodes.ros_env import declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.physics.modes import floors_to_avoid, resonance_map

NAME = "sway_operation"


class SwayOperationNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        self.case = load_case_parameter(self)
        d = so.SwayOperationSettings()
        p = declare(self, {f.name: getattr(d, f.name) for f in fields(d)})
        if float(p["normal_speed_m_s"]) <= 0.0:
            p["normal_speed_m_s"] = self.case.scenario.drive.v_max_m_s
        self.op = so.SwayOperation(self.case.installation.floors_m, so.SwayOperationSettings(**p))
        self.q = declare(self, {
            "enabled": True, "min_sway_amplitude_m": 0.01, "map_heights": 60, "sway_change_tolerance": 0.02,
            "decision_rate_hz": 2.0, "risk_stale_after_s": 5.0,
        })  # fmt: skip
        self.risk, self.risk_ns = so.RiskSummary.clear(), 0
        self.car: tuple[float, float] | None = None
        self.map_sway: tuple[float, float] | None = None
        self.map_wall_s = 0.0
        self.last_reason, self.rejected, self.last_rejection = "", 0, ""
        self.pub_speed = self.create_publisher(Float64, "/drive/speed_limit", topic_qos("/drive/speed_limit"))
        self.pub_cmd = self.create_publisher(Float64, "/drive/command", topic_qos("/drive/command"))
        self.pub_diag = self.create_publisher(m.DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self.create_subscription(JointState, "/twin/risk", self.on_risk, topic_qos("/twin/risk"))
        sway_topic = "/building/sway/estimate"
        self.create_subscription(JointState, sway_topic, self.on_sway, topic_qos(sway_topic))
        self.create_subscription(JointTrajectory, "/drive/state", self.on_drive, topic_qos("/drive/state"))
        self.create_timer(1.0 / float(self.q["decision_rate_hz"]), self.decide)

    def _reject(self, topic: str, exc: Exception) -> None:
        self.rejected += 1
        self.last_rejection = f"{topic}: {exc}"

    def on_risk(self, msg: JointState) -> None:
        try:
            self.risk = self.risk.merged(so.parse_risk(list(msg.name), list(msg.position)))
            self.risk_ns = now_ns(self)
        except ConfigError as exc:
            self._reject("/twin/risk", exc)

    def on_drive(self, msg: JointTrajectory) -> None:
        try:
            _, (pos, vel, _, _) = m.drive_state_from_msg(msg)
            self.car = (pos, vel)
        except (ValueError, IndexError) as exc:
            self._reject("/drive/state", exc)

    def on_sway(self, msg: JointState) -> None:
        try:
            s = parse_sway_estimate(list(msg.name), list(msg.position))
        except ConfigError as exc:
            self._reject("/building/sway/estimate", exc)
            return
        if not s.valid or max(s.amplitude_m) < float(self.q["min_sway_amplitude_m"]):
            self.op.set_floors_to_avoid([])
            self.map_sway = None
            return
        tol, old = float(self.q["sway_change_tolerance"]), self.map_sway
        if old is not None and all(abs(a - b) <= tol * b for a, b in zip(s.freq_hz, old, strict=True)):
            return
        wall0 = time.perf_counter()
        rmap = resonance_map(self.case, n_heights=int(self.q["map_heights"]), sway_hz=s.freq_hz)
        self.op.set_floors_to_avoid(floors_to_avoid(rmap, self.case.installation.floors_m, self.op.s.floor_band_m))
        self.map_wall_s, self.map_sway = time.perf_counter() - wall0, s.freq_hz

    def decide(self) -> None:
        t_ns = now_ns(self)
        risk_stale = not self.risk_ns or (t_ns - self.risk_ns) / m.NS_PER_S > float(self.q["risk_stale_after_s"])
        if self.car is not None:
            d = self.op.update(m.ns_to_s(t_ns), self.car[0], self.car[1], self.risk)
            if d.reason:
                self.last_reason = d.reason
                self.get_logger().info(d.reason)
            if bool(self.q["enabled"]):
                if d.speed_limit_m_s is not None:
                    self.pub_speed.publish(m.float64_msg(d.speed_limit_m_s))
                if d.park_target_m is not None:
                    self.pub_cmd.publish(m.float64_msg(d.park_target_m))
        level, msg = m.OK, f"{self.op.mode} operation"
        if self.car is None:
            level, msg = m.STALE, "no drive state"
        elif risk_stale:
            level, msg = m.WARN, f"{self.op.mode} operation; risk summary stale (monitors silent)"
        st = m.diagnostic_status(NAME, level, msg, {
            "mode": self.op.mode, "enabled": str(bool(self.q["enabled"])).lower(),
            "floors_to_avoid_m": ",".join(f"{f:g}" for f in self.op.avoid_m), "park_commands": self.op.commands,
            "max_impact_level": self.risk.max_impact(), "max_resonance_level": self.risk.max_resonance(),
            "last_decision": self.last_reason, "messages_rejected": self.rejected,
            "last_rejection": self.last_rejection, "map_compute_s": self.map_wall_s,
        })  # fmt: skip
        self.pub_diag.publish(m.diagnostics_msg(t_ns, [st]))


def main(args: list[str] | None = None) -> None:
    spin_node(SwayOperationNode, args, "sway_operation")


if __name__ == "__main__":
    main()
