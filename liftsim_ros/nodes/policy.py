"""policy: any study policy (``none``, ``threshold``, ``sway_operation``, ``forecast``) live.

The work is :class:`liftsim_ros.study.live.PolicyHost` (observations, decisions, actions; see
there). Subscribes ``/building/sway/estimate``, ``/building/sway/state`` (the sway RMS),
``/twin/risk/resonance``, ``/twin/risk/impact``, ``/drive/state``, ``/lift/trip_request`` and, with
``use_modal_state``, ``/twin/rope/modal_state``; publishes ``/drive/speed_limit`` and
``/drive/command`` when the policy decides and its mode and decisions on ``/diagnostics``
(``liftsim/policy``).

Gated (``gated: true``, for the lock-step clock of :mod:`liftsim_ros.nodes.controller_gate`): no
decision timer; the node decides on each ``/controller/step`` request and then answers it on
``/controller/answer`` (frame_id = the node's name), so the sim clock waits for each decision.

Parameters (``config/policy.yaml``): case ("" = embedded high-rise), policy (name),
policy_params (YAML mapping text, e.g. ``"{slow_m: 0.08, park_m: 0.15}"``; the ``params`` of a
study file's policy entry), decision_rate_hz (1.0), gated (false), use_modal_state (false),
window_s (60, sway RMS window), at_floor_m (0.05), start_timeout_s (10), requests (double list of
scripted trip requests, m; [] = none), request_dwell_s (5), request_start_delay_s (1).
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.io import messages as m
from liftsim_ros.monitors.sway_operation import RISK_PARSERS
from liftsim_ros.nodes.ros_env import StatusReporter, Ticker, declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.study.live import PolicyHost, RequestScript, parse_policy_params

NAME = "policy"
STEP, ANSWER = "/controller/step", "/controller/answer"
DEFAULTS: dict[str, Any] = {
    "policy": "none", "policy_params": "", "decision_rate_hz": 1.0, "gated": False, "use_modal_state": False,
    "window_s": 60.0, "at_floor_m": 0.05, "start_timeout_s": 10.0, "requests": Parameter.Type.DOUBLE_ARRAY,
    "request_dwell_s": 5.0, "request_start_delay_s": 1.0,
}  # fmt: skip


class PolicyNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        case = load_case_parameter(self)
        p = declare(self, DEFAULTS)
        self.host = PolicyHost(
            case, str(p["policy"]), parse_policy_params(str(p["policy_params"])), window_s=float(p["window_s"]),
            at_floor_m=float(p["at_floor_m"]), start_timeout_s=float(p["start_timeout_s"]),
        )  # fmt: skip
        self.script = RequestScript([float(x) for x in p["requests"]], float(p["request_dwell_s"]),
                                    float(p["request_start_delay_s"]))  # fmt: skip
        self.n_modes = case.scenario.model.n_modes
        self.pubs = {
            t: self.create_publisher(Float64, t, topic_qos(t)) for t in ("/drive/speed_limit", "/drive/command")
        }
        for risk in RISK_PARSERS:
            self.create_subscription(JointState, risk, lambda msg, t=risk: self.on_risk(t, msg), topic_qos(risk))
        sub = self.create_subscription
        sub(JointState, "/building/sway/estimate", self.on_sway_estimate, topic_qos("/building/sway/estimate"))
        sub(JointState, "/building/sway/state", self.on_sway_state, topic_qos("/building/sway/state"))
        sub(JointTrajectory, "/drive/state", self.on_drive, topic_qos("/drive/state"))
        sub(Float64, "/lift/trip_request", self.on_trip_request, topic_qos("/lift/trip_request"))
        if bool(p["use_modal_state"]):
            sub(JointState, "/twin/rope/modal_state", self.on_modal_state, topic_qos("/twin/rope/modal_state"))
        self.gated = bool(p["gated"])
        self.answered_ns = -1
        self.ticker: Ticker | None = None
        if self.gated:
            sub(Header, STEP, self.on_step, topic_qos(STEP))
            self.pub_answer = self.create_publisher(Header, ANSWER, topic_qos(ANSWER))
        else:
            rate = float(p["decision_rate_hz"])
            if not rate > 0:
                from liftsim_ros.errors import ConfigError

                raise ConfigError("decision_rate_hz", rate, "must be > 0 Hz")
            self.ticker = Ticker(self, 1.0 / rate, self.decide)
        self.status = StatusReporter(self, "liftsim/policy", self.report)

    # -- inputs ---------------------------------------------------------------------
    def on_risk(self, topic: str, msg: JointState) -> None:
        self.host.on_risk(topic, list(msg.name), list(msg.position))

    def on_sway_estimate(self, msg: JointState) -> None:
        self.host.on_sway_estimate(now_ns(self), list(msg.name), list(msg.position))

    def on_sway_state(self, msg: JointState) -> None:
        try:
            t_ns, s = m.sway_state_from_msg(msg)
        except ValueError as exc:
            self.host.reject(f"/building/sway/state: {exc}")
            return
        self.host.on_sway_state(t_ns, s)

    def on_drive(self, msg: JointTrajectory) -> None:
        try:
            _, (pos, vel, acc, _) = m.drive_state_from_msg(msg)
        except (ValueError, IndexError) as exc:
            self.host.reject(f"/drive/state: {exc}")
            return
        self.host.on_drive(now_ns(self), pos, vel, acc)

    def on_modal_state(self, msg: JointState) -> None:
        try:
            _, q, v = m.modal_state_from_msg(msg, self.n_modes)
        except ValueError as exc:
            self.host.reject(f"/twin/rope/modal_state: {exc}")
            return
        self.host.on_modal_state(q, v)

    def on_trip_request(self, msg: Float64) -> None:
        self._act(self.host.on_trip_request(now_ns(self), float(msg.data)))

    # -- decisions ----------------------------------------------------------------------
    def _act(self, actions: list[tuple[str, float]]) -> None:
        for topic, value in actions:
            self.pubs[topic].publish(Float64(data=float(value)))
        if actions:
            self.get_logger().info(f"{self.host.last_decision or self.host.mode}: {actions}")
        self.status.check_level()

    def decide(self) -> None:
        t_ns = now_ns(self)
        if t_ns <= 0:
            return
        target = self.script.due(t_ns, self.host)
        if target is not None:
            self._act(self.host.on_trip_request(t_ns, target))
        reason = self.host.reason
        self._act(self.host.decide(t_ns))
        if self.host.reason != reason:
            self.get_logger().info(f"{self.host.mode}: {self.host.reason}")

    def on_step(self, msg: Header) -> None:
        """A gate's control period: decide once per stamp, answer every request (re-sends included)."""
        t_ns = m.time_to_ns(msg.stamp)
        if t_ns > self.answered_ns:
            self.decide()
            self.answered_ns = t_ns
        self.pub_answer.publish(m.header(t_ns, self.get_name()))

    def ready_for(self, t_ns: int) -> bool:
        """Lock-step: the decisions due by ``t_ns`` have run (gated: the gate waits for the answer instead)."""
        return self.ticker is None or self.ticker.caught_up(t_ns)

    def report(self) -> tuple[int, str, dict[str, object]]:
        level, message, values = self.host.status()
        values["gated"] = self.gated
        values["scripted_requests_left"] = len(self.script.targets) - self.script.next
        return level, message, values


def main(args: list[str] | None = None) -> None:
    spin_node(PolicyNode, args, "policy")


if __name__ == "__main__":
    main()
