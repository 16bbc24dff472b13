"""resonance_monitor: primary / parametric / 2:1 autoparametric resonance risk per section and plane.

Subscribes ``/twin/rope/frequencies``, ``/building/sway/estimate``, ``/drive/plan``;
publishes ``/diagnostics`` (one status per section/plane, ``resonance_monitor:
<section>/<plane>``, plus the monitor's own ``resonance_monitor`` status) and
``/twin/risk`` (``resonance/<section>/<plane>/level``) at ``publish_rate_hz`` and at
once on a level change. Logic: :mod:`liftsim_ros.monitors.resonance`.

Parameters (``config/resonance_monitor.yaml``): case ("" = embedded high-rise),
warn_band, error_band, warn_exit_band, error_exit_band, min_dwell_s,
min_sway_amplitude_m, kinds, include_car_side, publish_rate_hz, stale_after_s,
sway_stale_after_s, replan_tolerance (relative sway-frequency change that
recomputes the planned crossings).

Bad messages (NaN or negative frequencies, unknown or missing names) are rejected,
counted and named in the monitor's status (WARN until a good one arrives); with
no frequencies for ``stale_after_s`` every section reports STALE.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.monitors import resonance as rz
from liftsim_ros.nodes.ros_env import declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.twin_core import PlanProfile, plan_crossings

NAME = "resonance_monitor"


class ResonanceMonitorNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        self.analyser = FrequencyAnalyser(load_case_parameter(self))
        p = declare(self, {
            "warn_band": 0.10, "error_band": 0.03, "warn_exit_band": 0.12, "error_exit_band": 0.04,
            "min_dwell_s": 2.0, "min_sway_amplitude_m": 0.01, "kinds": list(rz.KINDS), "include_car_side": True,
            "publish_rate_hz": 1.0, "stale_after_s": 3.0, "sway_stale_after_s": 5.0, "replan_tolerance": 0.02,
            "publish_on_input": False,
        })  # fmt: skip
        self.p = p
        self.monitor = rz.ResonanceMonitor(rz.ResonanceSettings(
            float(p["warn_band"]), float(p["error_band"]), float(p["warn_exit_band"]), float(p["error_exit_band"]),
            float(p["min_dwell_s"]), float(p["min_sway_amplitude_m"]), tuple(p["kinds"]),
            bool(p["include_car_side"]),
        ))  # fmt: skip
        self.freqs: rz.RopeFrequencies | None = None
        self.freqs_ns = 0
        self.sway, self.sway_ns = rz.SwayEstimate.off(), 0
        self.plan: PlanProfile | None = None
        self.plan_sway: tuple[float, float] | None = None
        self.statuses: list[rz.ResonanceStatus] = []
        self.counts = {"frequencies": 0, "rejected": 0, "crossings": 0}
        self.last_rejection, self.last_rejected = "", False
        self.crossings_wall_s = 0.0
        self.pub_diag = self.create_publisher(m.DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self.pub_risk = self.create_publisher(JointState, "/twin/risk", topic_qos("/twin/risk"))
        q = topic_qos
        self.create_subscription(JointState, "/twin/rope/frequencies", self.on_freqs, q("/twin/rope/frequencies"))
        self.create_subscription(JointState, "/building/sway/estimate", self.on_sway, q("/building/sway/estimate"))
        self.create_subscription(JointTrajectory, "/drive/plan", self.on_plan, q("/drive/plan"))
        self.create_timer(1.0 / float(p["publish_rate_hz"]), self.publish)

    # -- input -----------------------------------------------------------------
    def _reject(self, topic: str, exc: Exception) -> None:
        self.counts["rejected"] += 1
        self.last_rejection = f"{topic}: {exc}"
        self.get_logger().warning(f"rejected {self.last_rejection}", throttle_duration_sec=5.0)

    def on_freqs(self, msg: JointState) -> None:
        try:
            self.freqs = rz.parse_frequencies(list(msg.name), list(msg.position))
        except ConfigError as exc:
            self.last_rejected = True
            self._reject("/twin/rope/frequencies", exc)
            self.publish()
            return
        self.last_rejected = False
        self.freqs_ns = now_ns(self)
        self.counts["frequencies"] += 1
        self.evaluate()

    def on_sway(self, msg: JointState) -> None:
        try:
            self.sway = rz.parse_sway_estimate(list(msg.name), list(msg.position))
            self.sway_ns = now_ns(self)
        except ConfigError as exc:
            self._reject("/building/sway/estimate", exc)
            return
        self.update_crossings()

    def on_plan(self, msg: JointTrajectory) -> None:
        try:
            k = m.plan_from_msg(msg)
            self.plan = PlanProfile(k.t_s, k.pos_m, k.vel_m_s, k.acc_m_s2)
        except (ValueError, IndexError) as exc:
            self._reject("/drive/plan", exc)
            return
        self.plan_sway = None
        self.update_crossings()

    def update_crossings(self) -> None:
        """Planned crossings for the current sway (recomputed when it moves by > replan_tolerance)."""
        s = self.sway
        if self.plan is None or not self.plan.moving or not s.valid or min(s.freq_hz) <= 0.0:
            self.monitor.clear_plan()
            self.plan_sway = None
            return
        tol = float(self.p["replan_tolerance"])
        old = self.plan_sway
        if old is not None and all(abs(a - b) <= tol * b for a, b in zip(s.freq_hz, old, strict=True)):
            return
        wall0 = time.perf_counter()
        cr = plan_crossings(self.plan, self.analyser, s.freq_hz)  # absolute times (the plan's clock)
        self.crossings_wall_s = time.perf_counter() - wall0
        self.monitor.set_plan_crossings(0.0, cr)
        self.counts["crossings"] = len(cr)
        self.plan_sway = s.freq_hz

    # -- evaluation and output ---------------------------------------------------
    def _sway_now(self, t_ns: int) -> rz.SwayEstimate:
        fresh = self.sway_ns and (t_ns - self.sway_ns) / m.NS_PER_S <= float(self.p["sway_stale_after_s"])
        return self.sway if fresh else rz.SwayEstimate.off()

    def evaluate(self) -> None:
        t_ns = now_ns(self)
        assert self.freqs is not None
        self.statuses = self.monitor.update(m.ns_to_s(t_ns), self.freqs, self._sway_now(t_ns))
        if bool(self.p["publish_on_input"]) or any(st.changed for st in self.statuses):
            self.publish()

    def publish(self) -> None:
        t_ns = now_ns(self)
        stale = not self.freqs_ns or (t_ns - self.freqs_ns) / m.NS_PER_S > float(self.p["stale_after_s"])
        out = []
        if stale or not self.statuses:
            for sec, plane in self.monitor.keys:
                out.append(m.diagnostic_status(f"{NAME}: {sec}/{plane}", m.STALE, "no rope frequencies"))
        else:
            for st in self.statuses:
                out.append(m.diagnostic_status(
                    f"{NAME}: {st.key}", st.level, rz.status_message(st), dict(rz.status_values(st))
                ))  # fmt: skip
            names = [f"resonance/{st.key}/level" for st in self.statuses]
            self.pub_risk.publish(m.named_vector_msg(t_ns, "", names, [float(st.level) for st in self.statuses]))
        sway = self._sway_now(t_ns)
        level, msg = (m.STALE, "no rope frequencies") if stale else (m.OK, "ok")
        if self.last_rejected:
            level, msg = m.WARN, "last frequencies message rejected"
        out.append(m.diagnostic_status(NAME, level, msg, {
            "frequencies_received": self.counts["frequencies"], "messages_rejected": self.counts["rejected"],
            "last_rejection": self.last_rejection, "sway_valid": str(sway.valid).lower(),
            "sway_freq_in_plane_hz": sway.freq_hz[0], "sway_freq_out_of_plane_hz": sway.freq_hz[1],
            "sway_amplitude_in_plane_m": sway.amplitude_m[0], "sway_amplitude_out_of_plane_m": sway.amplitude_m[1],
            "planned_crossings": self.counts["crossings"], "crossings_compute_s": self.crossings_wall_s,
        }))  # fmt: skip
        self.pub_diag.publish(m.diagnostics_msg(t_ns, out))


def main(args: list[str] | None = None) -> None:
    spin_node(ResonanceMonitorNode, args, "resonance_monitor")


if __name__ == "__main__":
    main()
