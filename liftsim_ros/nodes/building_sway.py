"""building_sway: the machine-room sway S(t) the twin is driven by.

Parameters (``config/building_sway.yaml``)
-----------------------------------------
case (str, "" = embedded high-rise), source (harmonic | stochastic | live | replay;
"" = the case's sway kind), rate_hz (50, synthetic output rate), estimate_rate_hz (1);
harmonic overrides amp_in_plane_m, freq_in_plane_hz, amp_out_of_plane_m,
freq_out_of_plane_hz (< 0: from the case), ramp_s; stochastic record_s (600);
live: sensor_rate_hz (50: the integrator's rate; the sensor may run at any rate from 1 Hz
to 10 kHz), highpass_hz (0.05), max_abs_m_s2 (5), max_gap_s (0.5), stale_after_s (2),
max_future_s (0.25: stamps further ahead of the node's clock are rejected);
replay: replay_topic, max_displacement_m (5); estimate window_s (60).

Sources
-------
- harmonic / stochastic: sampled at the node's ROS time t (absolute seconds of the
  clock, so a forecast built from the same parameters is in phase). The harmonic
  estimate is the source's own frequency and amplitude (exact, valid).
- live: ``/building/sway/accel`` samples are validated (SampleValidator: stamp fields
  (int32 sec, nanosec < 1e9), stamps ahead of the clock, NaN, inf, magnitude,
  backwards/duplicate stamps, gaps), put on the integrator's grid at sensor_rate_hz
  (Resampler: box average of a fast stream, band-limited interpolation of a slow one),
  integrated drift-free (AccelToDisplacement) and published at sensor_rate_hz, stamped
  with the grid time (k / sensor_rate_hz on the sensor's clock).
  Rejected samples are counted per reason and reported on /diagnostics (WARN for 2 s
  after a reject). With no accepted sample for stale_after_s the node is STALE:
  nothing is published on displacement/state and the estimate says valid = 0.
- replay: recorded machine-room displacement (Vector3Stamped) arriving on
  ``replay_topic`` (the player remaps the bag's ``/building/sway/displacement``
  there) is validated the same way (magnitude in m) and republished with velocity
  and acceleration by finite differences. If the player publishes
  ``/building/sway/*`` itself, do not run this node.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.monitors.sway_estimate import AccelToDisplacement, Resampler, SampleValidator, SwayEstimator
from liftsim_ros.nodes.ros_env import StatusReporter, Ticker, declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.physics.sway import HarmonicSway, StochasticSway

SOURCES = ("harmonic", "stochastic", "live", "replay")


class _Differentiator:
    """(t_ns, d_x, d_y) -> (2, 3) [[S, dS, ddS] per plane] by backward differences."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._t: int | None = None
        self._d = np.zeros(2)
        self._v = np.zeros(2)

    def update(self, t_ns: int, d: np.ndarray) -> np.ndarray:
        v, a = np.zeros(2), np.zeros(2)
        if self._t is not None and t_ns > self._t:
            dt = (t_ns - self._t) / m.NS_PER_S
            v = (d - self._d) / dt
            a = (v - self._v) / dt
        self._t, self._d, self._v = t_ns, d.copy(), v
        return np.column_stack([d, v, a])


class BuildingSwayNode(Node):
    def __init__(self, **kwargs: object):
        super().__init__("building_sway", **kwargs)  # type: ignore[arg-type]
        case = load_case_parameter(self)
        spec = case.scenario.sway
        p = declare(self, {
            "source": "", "rate_hz": 50.0, "estimate_rate_hz": 1.0,
            "amp_in_plane_m": -1.0, "freq_in_plane_hz": -1.0, "amp_out_of_plane_m": -1.0,
            "freq_out_of_plane_hz": -1.0, "ramp_s": 0.0, "record_s": 600.0,
            "sensor_rate_hz": 50.0, "highpass_hz": 0.05, "max_abs_m_s2": 5.0, "max_gap_s": 0.5,
            "stale_after_s": 2.0, "max_future_s": 0.25, "replay_topic": "/replay/building/sway/displacement",
            "max_displacement_m": 5.0, "window_s": 60.0,
        })  # fmt: skip
        self.source = str(p["source"]) or (spec.kind if spec.kind in SOURCES else "harmonic")
        if self.source not in SOURCES:
            raise ConfigError("building_sway.source", self.source, f"must be one of {SOURCES}")
        self.period_ns = round(m.NS_PER_S / float(p["rate_hz"]))
        self.published = 0
        self._last_reject_ns = -(1 << 62)
        self.last_reject = ""
        self.stale = self.source in ("live", "replay")

        def pick(name: str, default: float) -> float:
            v = float(p[name])
            return v if v >= 0 else default

        if self.source == "harmonic":
            self.synth: HarmonicSway | StochasticSway | None = HarmonicSway(
                pick("amp_in_plane_m", spec.in_plane.amplitude_m),
                pick("freq_in_plane_hz", spec.in_plane.freq_hz),
                pick("amp_out_of_plane_m", spec.out_of_plane.amplitude_m),
                pick("freq_out_of_plane_hz", spec.out_of_plane.freq_hz),
                ramp_s=float(p["ramp_s"]),
            )
        elif self.source == "stochastic":
            self.synth = StochasticSway.of_spec(spec, float(p["record_s"]))
        else:
            self.synth = None
        limit = float(p["max_abs_m_s2"] if self.source == "live" else p["max_displacement_m"])
        self.validator = SampleValidator(
            limit, float(p["max_gap_s"]), float(p["stale_after_s"]), float(p["max_future_s"])
        )
        self.resampler = Resampler(float(p["sensor_rate_hz"]))
        self.integrator = AccelToDisplacement(float(p["sensor_rate_hz"]), float(p["highpass_hz"]))
        self.estimator = SwayEstimator(window_s=float(p["window_s"]))
        self.diff = _Differentiator()

        self.pub_disp = self.create_publisher(
            Vector3Stamped, "/building/sway/displacement", topic_qos("/building/sway/displacement")
        )
        self.pub_state = self.create_publisher(JointState, "/building/sway/state", topic_qos("/building/sway/state"))
        self.pub_est = self.create_publisher(
            JointState, "/building/sway/estimate", topic_qos("/building/sway/estimate")
        )
        if self.source == "live":
            self.create_subscription(Imu, "/building/sway/accel", self.on_accel, topic_qos("/building/sway/accel"))
        elif self.source == "replay":
            self.create_subscription(
                Vector3Stamped, str(p["replay_topic"]), self.on_replay, topic_qos("/building/sway/displacement")
            )
        if self.synth is not None:
            self.ticker: Ticker | None = Ticker(self, self.period_ns / m.NS_PER_S, self.on_tick)
        else:
            self.ticker = None
            self.create_timer(0.1, self.on_watchdog)
        self.create_timer(1.0 / float(p["estimate_rate_hz"]), self.on_estimate)
        self.status = StatusReporter(self, "liftsim/building_sway", self.report)

    # -- synthetic -----------------------------------------------------------
    def on_tick(self) -> None:
        t_ns = now_ns(self)
        if t_ns <= 0 or self.synth is None:
            return
        s = self.synth.sample(t_ns / m.NS_PER_S)
        self._publish(t_ns, s)
        if self.source == "stochastic":
            self.estimator.update(t_ns, float(s[0, 0]), float(s[1, 0]))

    def ready_for(self, t_ns: int) -> bool:
        """Lock-step: every tick due at or before t_ns has run (synthetic sources)."""
        return self.ticker is None or self.ticker.caught_up(t_ns)

    # -- live / replay -----------------------------------------------------------
    def _validate(self, stamp: object, x: float, y: float) -> int | None:
        """The sample's stamp (int ns) if it is accepted, else None (rejected, counted, reported)."""
        v = self.validator.check_fields(stamp.sec, stamp.nanosec)  # type: ignore[attr-defined]
        t_ns = m.time_to_ns(stamp)
        if v is None:
            v = self.validator.check(t_ns, x, y, now_ns(self))
        if v.resync:
            self.resampler.reset()
            self.integrator.reset()
            self.estimator.reset()
            self.diff.reset()
        if not v.accepted:
            self.last_reject = f"{v.code}: {v.reason}"
            self._last_reject_ns = now_ns(self)
            self.status.check_level()
            return None
        if self.stale:
            self.stale = False
            self.status.check_level()
        return t_ns

    def on_accel(self, msg: Imu) -> None:
        a = msg.linear_acceleration
        t_ns = self._validate(msg.header.stamp, float(a.x), float(a.y))
        if t_ns is not None:
            for g_ns, ax, ay in self.resampler.push(t_ns, float(a.x), float(a.y)):
                self._accepted(g_ns, np.array(self.integrator.update(g_ns, ax, ay)))

    def on_replay(self, msg: Vector3Stamped) -> None:
        v = msg.vector
        t_ns = self._validate(msg.header.stamp, float(v.x), float(v.y))
        if t_ns is not None:
            self._accepted(t_ns, np.array([float(v.x), float(v.y)]))

    def _accepted(self, t_ns: int, d: np.ndarray) -> None:
        self._publish(t_ns, self.diff.update(t_ns, d))
        self.estimator.update(t_ns, float(d[0]), float(d[1]))

    def on_watchdog(self) -> None:
        if not self.stale and self.validator.is_stale(now_ns(self)):
            self.stale = True
            self.resampler.reset()
            self.integrator.reset()
            self.estimator.reset()
            self.diff.reset()
            self.status.check_level()

    # -- outputs -------------------------------------------------------------------
    def _publish(self, t_ns: int, s: np.ndarray) -> None:
        self.pub_disp.publish(m.sway_displacement_msg(t_ns, s[:, 0]))
        self.pub_state.publish(m.sway_state_msg(t_ns, s))
        self.published += 1

    def on_estimate(self) -> None:
        t_ns = now_ns(self)
        if t_ns <= 0:
            return
        if isinstance(self.synth, HarmonicSway):
            h = self.synth
            self.pub_est.publish(m.sway_estimate_msg(t_ns, h.dominant_freq_hz, (h.amp_v_m, h.amp_w_m), True))
            return
        est = self.estimator.estimate()
        ok = est.valid and not self.stale
        self.pub_est.publish(
            m.sway_estimate_msg(t_ns, (est.x.freq_hz, est.y.freq_hz), (est.x.amplitude_m, est.y.amplitude_m), ok)
        )
        self.estimate_valid = ok

    def report(self) -> tuple[int, str, dict[str, object]]:
        counts = self.validator.counts
        values: dict[str, object] = {
            "source": self.source,
            "published": self.published,
            "accepted": counts["ok"],
            "rejected": self.validator.rejected,
        }
        values.update({f"rejected_{k}": n for k, n in counts.items() if k != "ok"})
        values["last_reject"] = self.last_reject or "-"
        recent = now_ns(self) - self._last_reject_ns < 2 * m.NS_PER_S
        if self.stale:
            values["state"] = "STALE"
            return m.STALE, "no accepted sway sample: displacement not published, estimate invalid", values
        settling = self.source == "live" and not self.integrator.settled
        values["state"] = "SETTLING" if settling else "RUNNING"
        if recent:
            return m.WARN, f"rejected sample(s): {self.last_reject}", values
        if settling:
            return m.WARN, "double integrator settling (displacement has a start-up transient)", values
        return m.OK, "running", values


def make_node(**kwargs: object) -> BuildingSwayNode:
    return BuildingSwayNode(**kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(BuildingSwayNode, args, "building_sway")


if __name__ == "__main__":
    main()
