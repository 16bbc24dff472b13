"""drive_profile: the car's S-curve drive, commanded at any time, replanned smoothly.

Parameters (``config/drive_profile.yaml``)
-----------------------------------------
case ("" = embedded), mode (plan | live), floors_m (double list, [] = the case's
floor table; used for ``trips_floors``), start_m (< 0: the case's trip start),
v_max_m_s / a_max_m_s2 / j_max_m_s3 (<= 0: the case's drive), state_rate_hz (100),
trips (double list of stop heights in m after the start, e.g. [236.0, 0.0] for a
bottom-top-bottom round trip; [] = none), trips_floors (integer list of floor indices,
used when trips is empty), dwell_s (dwell at intermediate stops), start_delay_s (the
scripted sequence starts this long after the first clock reading).

Topics: /drive/command (Float64 target height) and /drive/speed_limit (Float64 m/s)
replan from the state at the node's ROS time ("now") with SCurveTrip.plan(v0, a0);
invalid values (non-finite, outside [0, travel], limit <= 0) are rejected and
reported as WARN on /diagnostics. /drive/state at state_rate_hz, /drive/plan
(latched) on every (re)plan with the whole remaining sequence. mode live: the state
follows /drive/encoder (acceleration by differences), no plan is published.
"""

from __future__ import annotations

import math
from dataclasses import replace

from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes.ros_env import StatusReporter, Ticker, declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence

Plan = SCurveTrip | TripSequence | Stationary
DOUBLES, INTS = Parameter.Type.DOUBLE_ARRAY, Parameter.Type.INTEGER_ARRAY


class DrivePlanner:
    """Plain-value drive logic: the current plan as a chain of legs, replanned on demand."""

    def __init__(self, start_m: float, limits: DriveLimits, t0_s: float = 0.0):
        self.base_limits = self.limits = limits
        self.legs: list[SCurveTrip] = []
        self.parked = Stationary(start_m, t0_s)
        self.dwell_s = 0.0

    @property
    def plan(self) -> Plan:
        return TripSequence(self.legs) if len(self.legs) > 1 else (self.legs[0] if self.legs else self.parked)

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        return self.plan.sample(t_s)

    def script(self, t0_s: float, stops_m: list[float], dwell_s: float) -> Plan:
        start = self.sample(t0_s)[0]
        self.dwell_s = dwell_s
        self.legs = TripSequence.through([start, *stops_m], self.limits, dwell_s, t0_s).trips
        return self.plan

    def go(self, t_s: float, target_m: float) -> Plan:
        """Operator/controller command: drop the scripted rest, go to target from the state at t_s."""
        p, v, a, _ = self.sample(t_s)
        self.legs = [SCurveTrip.plan(p, target_m, self.limits, t_s, v, a)]
        return self.plan

    def speed_limit(self, t_s: float, v_max_m_s: float) -> Plan:
        """New speed limit (capped at the drive's own): replan the running leg and the ones after it."""
        self.limits = replace(self.base_limits, v_max_m_s=min(v_max_m_s, self.base_limits.v_max_m_s))
        keep = [leg for leg in self.legs if leg.t_end_s <= t_s]
        todo = [leg for leg in self.legs if leg.t_end_s > t_s]
        new: list[SCurveTrip] = []
        for leg in todo:
            if leg.t0_s <= t_s:
                p, v, a, _ = leg.sample(t_s)
                new.append(SCurveTrip.plan(p, leg.target_m, self.limits, t_s, v, a))
            else:
                prev_end = new[-1].t_end_s + self.dwell_s if new else t_s
                new.append(SCurveTrip.plan(leg.start_m, leg.target_m, self.limits, max(leg.t0_s, prev_end)))
        self.legs = keep[-1:] + new if new else self.legs
        return self.plan


class DriveProfileNode(Node):
    def __init__(self, **kwargs: object):
        super().__init__("drive_profile", **kwargs)  # type: ignore[arg-type]
        case = load_case_parameter(self)
        d = case.scenario.drive
        p = declare(self, {
            "mode": "plan", "floors_m": DOUBLES, "start_m": -1.0, "v_max_m_s": 0.0, "a_max_m_s2": 0.0,
            "j_max_m_s3": 0.0, "state_rate_hz": 100.0, "trips": DOUBLES, "trips_floors": INTS, "dwell_s": 5.0,
            "start_delay_s": 1.0,
        })  # fmt: skip
        self.travel_m = case.installation.geometry.travel_m
        self.floors_m = [float(x) for x in p["floors_m"]] or list(case.installation.floors_m)
        lim = DriveLimits(
            *(
                float(p[k]) if float(p[k]) > 0 else dv
                for k, dv in (("v_max_m_s", d.v_max_m_s), ("a_max_m_s2", d.a_max_m_s2), ("j_max_m_s3", d.j_max_m_s3))
            )
        )
        start = float(p["start_m"]) if float(p["start_m"]) >= 0 else case.scenario.trip.start_m
        self.check_target(start, "start_m")
        self.planner = DrivePlanner(start, lim)
        trips = [float(x) for x in p["trips"]]
        for i in p["trips_floors"] if not trips else []:
            if not 0 <= int(i) < len(self.floors_m):
                raise ConfigError("trips_floors", int(i), f"must be a floor index in [0, {len(self.floors_m) - 1}]")
            trips.append(self.floors_m[int(i)])
        self.trips = [self.check_target(x, "trips") for x in trips]
        self.dwell_s = float(p["dwell_s"])
        self.start_delay_s = float(p["start_delay_s"])
        self.live = str(p["mode"]) == "live"
        self.period_ns = round(m.NS_PER_S / float(p["state_rate_hz"]))
        self.started = False
        self.plans = 0
        self.rejected = 0
        self.last_reject = ""
        self._reject_ns = -(1 << 62)
        self._enc: tuple[int, float, float] | None = None

        self.pub_state = self.create_publisher(JointTrajectory, "/drive/state", topic_qos("/drive/state"))
        self.pub_plan = self.create_publisher(JointTrajectory, "/drive/plan", topic_qos("/drive/plan"))
        self.create_subscription(Float64, "/drive/command", self.on_command, topic_qos("/drive/command"))
        self.create_subscription(Float64, "/drive/speed_limit", self.on_speed_limit, topic_qos("/drive/speed_limit"))
        if self.live:
            self.create_subscription(JointState, "/drive/encoder", self.on_encoder, topic_qos("/drive/encoder"))
        else:
            self.ticker = Ticker(self, self.period_ns / m.NS_PER_S, self.on_tick)
        self.status = StatusReporter(self, "liftsim/drive_profile", self.report)

    def check_target(self, x: float, field: str = "/drive/command") -> float:
        if not math.isfinite(x) or not 0.0 <= x <= self.travel_m:
            raise ConfigError(field, x, f"car outside the shaft: must be a finite height in [0, {self.travel_m}] m")
        return x

    def _reject(self, exc: ConfigError) -> None:
        self.rejected += 1
        self.last_reject = str(exc)
        self._reject_ns = now_ns(self)
        self.get_logger().warning(f"rejected: {exc}")
        self.status.check_level()

    def _publish_plan(self, plan: Plan) -> None:
        self.pub_plan.publish(m.plan_msg(m.PlanKnots.of(plan)))
        self.plans += 1

    def on_tick(self) -> None:
        t_ns = now_ns(self)
        if t_ns <= 0:
            return
        t = t_ns / m.NS_PER_S
        if not self.started:
            self.started = True
            plan = self.planner.script(t + self.start_delay_s, self.trips, self.dwell_s) if self.trips else None
            self._publish_plan(plan or Stationary(self.planner.sample(t)[0], t))
        self.pub_state.publish(m.drive_state_msg(t_ns, self.planner.sample(t)))

    def ready_for(self, t_ns: int) -> bool:
        return self.live or self.ticker.caught_up(t_ns)

    def on_command(self, msg: Float64) -> None:
        try:
            target = self.check_target(float(msg.data))
        except ConfigError as exc:
            self._reject(exc)
            return
        if self.live:
            return
        self._publish_plan(self.planner.go(now_ns(self) / m.NS_PER_S, target))

    def on_speed_limit(self, msg: Float64) -> None:
        v = float(msg.data)
        if not math.isfinite(v) or v <= 0:
            self._reject(ConfigError("/drive/speed_limit", v, "must be a finite speed > 0 m/s"))
            return
        if not self.live:
            self._publish_plan(self.planner.speed_limit(now_ns(self) / m.NS_PER_S, v))

    def on_encoder(self, msg: JointState) -> None:
        try:
            t_ns, pos, vel = m.encoder_from_msg(msg)
        except ValueError as exc:
            self._reject(ConfigError("/drive/encoder", "message", str(exc)))
            return
        acc = 0.0
        if self._enc is not None and t_ns > self._enc[0]:
            acc = (vel - self._enc[2]) / ((t_ns - self._enc[0]) / m.NS_PER_S)
        if math.isfinite(pos) and math.isfinite(vel):
            self._enc = (t_ns, pos, vel)
            self.pub_state.publish(m.drive_state_msg(t_ns, (pos, vel, acc, 0.0)))

    def report(self) -> tuple[int, str, dict[str, object]]:
        t = now_ns(self) / m.NS_PER_S
        pos, vel, _, _ = self.planner.sample(t)
        values: dict[str, object] = {
            "mode": "live" if self.live else "plan", "plans": self.plans, "rejected": self.rejected,
            "last_reject": self.last_reject or "-", "height_m": pos, "velocity_m_s": vel,
            "v_limit_m_s": self.planner.limits.v_max_m_s,
        }  # fmt: skip
        if now_ns(self) - self._reject_ns < 5 * m.NS_PER_S:
            return m.WARN, f"rejected: {self.last_reject}", values
        return m.OK, "running", values


def make_node(**kwargs: object) -> DriveProfileNode:
    return DriveProfileNode(**kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(DriveProfileNode, args, "drive_profile")


if __name__ == "__main__":
    main()
