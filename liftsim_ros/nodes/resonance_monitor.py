"""resonance_monitor: primary / parametric / 2:1 autoparametric resonance risk per section and plane.

Subscribes ``/twin/rope/frequencies``, ``/building/sway/estimate``, ``/drive/plan``;
publishes ``/diagnostics`` (one status per section/plane, ``resonance_monitor:
<section>/<plane>``, plus the monitor's own ``resonance_monitor`` status) and
``/twin/risk/resonance`` (``<section>/<plane>/level``) at ``publish_rate_hz`` and at
once on a level change. The work is :class:`liftsim_ros.outputs.monitors.ResonanceStation`
(logic: :mod:`liftsim_ros.monitors.resonance`); this node only subscribes and publishes.

Parameters (``config/resonance_monitor.yaml``): case ("" = embedded high-rise),
warn_band, error_band, warn_exit_band, error_exit_band, min_dwell_s,
min_sway_amplitude_m, kinds, include_car_side, publish_rate_hz, stale_after_s,
sway_stale_after_s, replan_tolerance (relative sway-frequency change that
recomputes the planned crossings), publish_on_input.

Bad messages (NaN or negative frequencies, malformed or missing names) are rejected,
counted and named in the monitor's status (WARN until a good one arrives); names the
contract does not know are skipped; with no frequencies for ``stale_after_s`` every
section reports STALE.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.io import messages as m
from liftsim_ros.nodes.outlets import Outlets
from liftsim_ros.nodes.ros_env import declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.outputs.monitors import ResonanceStation
from liftsim_ros.physics.modes import FrequencyAnalyser

NAME = ResonanceStation.NAME


class ResonanceMonitorNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        analyser = FrequencyAnalyser(load_case_parameter(self))
        self.station = ResonanceStation(analyser, declare(self, ResonanceStation.DEFAULTS))
        self.out = Outlets(self, {"/diagnostics": m.DiagnosticArray, "/twin/risk/resonance": JointState})
        q = topic_qos
        self.create_subscription(JointState, "/twin/rope/frequencies", self.on_freqs, q("/twin/rope/frequencies"))
        self.create_subscription(JointState, "/building/sway/estimate", self.on_sway, q("/building/sway/estimate"))
        self.create_subscription(JointTrajectory, "/drive/plan", self.on_plan, q("/drive/plan"))
        self.create_timer(self.station.period_ns / m.NS_PER_S, self.publish)

    def on_freqs(self, msg: JointState) -> None:
        self.out.send(self.station.on_frequencies(now_ns(self), list(msg.name), list(msg.position)))

    def on_sway(self, msg: JointState) -> None:
        self.out.send(self.station.on_sway_estimate(now_ns(self), list(msg.name), list(msg.position)))

    def on_plan(self, msg: JointTrajectory) -> None:
        try:
            knots: m.PlanKnots | Exception = m.plan_from_msg(msg)
        except (ValueError, IndexError) as exc:
            knots = exc
        self.out.send(self.station.on_plan(now_ns(self), knots))

    def publish(self) -> None:
        self.out.send(self.station.publish(now_ns(self)))


def main(args: list[str] | None = None) -> None:
    spin_node(ResonanceMonitorNode, args, NAME)


if __name__ == "__main__":
    main()
