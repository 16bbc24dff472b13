"""drive_profile: the car's S-curve drive, commanded at any time, replanned smoothly.

Parameters (``config/drive_profile.yaml``)
-----------------------------------------
case ("" = embedded), mode (plan | live), floors_m (double list, [] = the case's
floor table; used for ``trips_floors``), start_m (< 0: the case's trip start),
v_max_m_s / a_max_m_s2 / j_max_m_s3 (<= 0: the case's drive), state_rate_hz (100),
trips (double list of stop heights in m after the start, e.g. [236.0, 0.0] for a
bottom-top-bottom round trip; [] = none), trips_floors (integer list of floor indices,
used when trips is empty), dwell_s (dwell at intermediate stops), start_delay_s (the
scripted sequence starts this long after the first clock reading), min_speed_limit_m_s
(0.1: the lowest speed limit accepted; travel / min_speed_limit_m_s must fit a Duration).

The drive's contract (also the contract table's text for these topics)
-----------------------------------------------------------------------
``/drive/speed_limit`` (Float64, m/s):

- accepted in [min_speed_limit_m_s, rated], the rated speed being the drive's own
  v_max_m_s (parameter, else the case's drive);
- above the rated speed: **capped** to it (WARN on /diagnostics: "capped to <rated>");
- non-finite or below min_speed_limit_m_s: **rejected** (WARN "ignored, limit unchanged");
  the limit and the plan stay as they were;
- an accepted limit **persists**: it applies to the running leg (replanned smoothly from
  the current state), to the rest of the scripted trip (its legs are replanned, stops and
  dwells kept) and to every later /drive/command, until the next limit; sending the rated
  speed (or more) lifts it.

``/drive/command`` (Float64, m above the bottom landing):

- accepted in [0, travel]; non-finite or outside: **rejected** (WARN "ignored"), nothing
  is replanned;
- an accepted command **discards the rest of the scripted trip** and goes to the target
  from the current state (position, velocity, acceleration) under the speed limit in force.

Either input is also rejected (WARN, plan unchanged) when the resulting plan would not fit
the message types (a duration or stamp beyond int32 seconds). /drive/state at
state_rate_hz, /drive/plan (latched) on every (re)plan with the whole remaining sequence.
mode live: the state follows /drive/encoder (acceleration by differences), no plan is
published; limits and commands are validated and counted the same way.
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
from liftsim_ros.monitors import input_checks as ic
from liftsim_ros.nodes.ros_env import StatusReporter, Ticker, declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.physics.drive_planner import DrivePlanner
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence

Plan = SCurveTrip | TripSequence | Stationary
DOUBLES, INTS = Parameter.Type.DOUBLE_ARRAY, Parameter.Type.INTEGER_ARRAY


class DriveProfileNode(Node):
    def __init__(self, **kwargs: object):
        super().__init__("drive_profile", **kwargs)  # type: ignore[arg-type]
        case = load_case_parameter(self)
        d = case.scenario.drive
        p = declare(self, {
            "mode": "plan", "floors_m": DOUBLES, "start_m": -1.0, "v_max_m_s": 0.0, "a_max_m_s2": 0.0,
            "j_max_m_s3": 0.0, "state_rate_hz": 100.0, "trips": DOUBLES, "trips_floors": INTS, "dwell_s": 5.0,
            "start_delay_s": 1.0, "min_speed_limit_m_s": 0.1,
        })  # fmt: skip
        self.travel_m = case.installation.geometry.travel_m
        self.floors_m = [float(x) for x in p["floors_m"]] or list(case.installation.floors_m)
        lim = DriveLimits(
            *(
                float(p[k]) if float(p[k]) > 0 else dv
                for k, dv in (("v_max_m_s", d.v_max_m_s), ("a_max_m_s2", d.a_max_m_s2), ("j_max_m_s3", d.j_max_m_s3))
            )
        )
        self.min_speed_limit_m_s = float(p["min_speed_limit_m_s"])
        if not (math.isfinite(self.min_speed_limit_m_s) and 0 < self.min_speed_limit_m_s <= lim.v_max_m_s):
            raise ConfigError("min_speed_limit_m_s", self.min_speed_limit_m_s, f"must be in (0, {lim.v_max_m_s}] m/s")
        if self.travel_m / self.min_speed_limit_m_s > ic.MAX_DURATION_S / 4:
            raise ConfigError("min_speed_limit_m_s", self.min_speed_limit_m_s,
                              "too low: a trip over the travel at it would not fit a Duration")  # fmt: skip
        self.inputs = ic.RejectCounts()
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
        self.capped = 0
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

    def _reject(self, exc: ConfigError | str, code: str = "invalid") -> None:
        """Count and report (WARN for 5 s) an input that was rejected or changed; say what was done."""
        if code == ic.CAPPED:
            self.capped += 1
        else:
            self.rejected += 1
        self.inputs.counts[code] += 1
        self.last_reject = str(exc)
        self._reject_ns = now_ns(self)
        self.get_logger().warning(f"{'capped' if code == ic.CAPPED else 'rejected'}: {exc}")
        self.status.check_level()

    def _plan_fits(self, plan: Plan, field: str) -> bool:
        """A plan's duration and end stamp fit builtin_interfaces (int32 seconds); else rejected (counted)."""
        checks = ((f"{field}: plan duration_s", plan.t_end_s - plan.t0_s), (f"{field}: plan end_s", plan.t_end_s))
        for name, val in checks:
            v = ic.check_duration_s(val, name)
            if not v.accepted:
                self._reject(v.message + "; input ignored, plan unchanged", v.code)
                return False
        return True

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
        v = ic.check_target_m(float(msg.data), self.travel_m)
        if not v.accepted:
            self._reject(v.message, v.code)
            return
        self.inputs.add(v)
        if self.live:
            return
        legs, limits = list(self.planner.legs), self.planner.limits
        plan = self.planner.go(now_ns(self) / m.NS_PER_S, float(v.value))
        if not self._plan_fits(plan, "/drive/command"):
            self.planner.legs, self.planner.limits = legs, limits
            return
        self._publish_plan(plan)

    def on_speed_limit(self, msg: Float64) -> None:
        rated = self.planner.base_limits.v_max_m_s
        v = ic.check_speed_limit(float(msg.data), self.min_speed_limit_m_s, rated)
        if not v.accepted:
            self._reject(v.message, v.code)
            return
        if v.capped:
            self._reject(v.message, ic.CAPPED)
        else:
            self.inputs.add(v)
        if not self.live:
            legs, limits = list(self.planner.legs), self.planner.limits
            plan = self.planner.speed_limit(now_ns(self) / m.NS_PER_S, float(v.value))
            if not self._plan_fits(plan, "/drive/speed_limit"):
                self.planner.legs, self.planner.limits = legs, limits
                return
            self._publish_plan(plan)
        else:
            self.planner.limits = replace(self.planner.base_limits, v_max_m_s=float(v.value))

    def on_encoder(self, msg: JointState) -> None:
        v = ic.check_stamp(msg.header.stamp, "/drive/encoder header.stamp")
        if not v.accepted:
            self._reject(v.message, v.code)
            return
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
            "v_limit_m_s": self.planner.limits.v_max_m_s, "v_rated_m_s": self.planner.base_limits.v_max_m_s,
            "v_limit_min_m_s": self.min_speed_limit_m_s, "capped": self.capped,
        }  # fmt: skip
        values.update(self.inputs.values())
        if now_ns(self) - self._reject_ns < 5 * m.NS_PER_S:
            return m.WARN, self.last_reject, values
        return m.OK, "running", values


def make_node(**kwargs: object) -> DriveProfileNode:
    return DriveProfileNode(**kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(DriveProfileNode, args, "drive_profile")


if __name__ == "__main__":
    main()
