"""twin: the rope digital twin, integrated live on the node's ROS clock (wall or sim).

Parameters (``config/twin.yaml``)
--------------------------------
case ("" = embedded), rate_hz (100: modal state + car IMU), slow_rate_hz (10: envelope,
frequencies, markers), method (midpoint: integrates exactly to "now", never ahead of the
inputs received; the modal stepper's 0.1 s steps would run ahead of a live sway stream),
dt_s (0.02, integrator step), forecast_method (modal: the forecast knows its inputs ahead), n_points (21 per section),
input_delay_s (0.02: the core runs this far behind the clock so each step has the sway
samples around it; one sway-sample period), sway_timeout_s (1.0: older sway input is
reported stale and held), moving_model (true: guides-off model of a travelling car),
marker_magnify (10), forecast (true), start_ramp_s (< 0: 0 on sim time, 5 s on wall time:
the sway is faded in so a twin started on a swaying building sees no step); health bounds
lag_warn_s (0.1) and lag_error_s (1.0); input bounds max_sway_m (5), max_sway_velocity_m_s (10),
max_sway_acc_m_s2 (50) (a /building/sway/state outside them is dropped and counted);
restart (true: re-initialise after a solver failure), restart_after_s (1.0).

The core starts at the first sway sample (or after sway_timeout_s without one).

Each tick (timer at rate_hz) advances the core to min(now − input_delay_s, newest sway
sample) and publishes the snapshot stamped with the core's time (the instant the state
describes, on the node's clock); a stamp is never published twice (a tick whose core
did not advance is skipped and counted, ``skipped_stamps``). A SimulationError (or any
non-finite output) puts the node in ERROR and stops its outputs; with ``restart`` the core
is re-initialised restart_after_s later, once the sway input is fresh, from the last good
state (finite, bounded, ≥ 1 s old) or, if that failed again within 5 s, from rest (the
status says which) and after 2 s without failure the node is OK again (policy:
:class:`liftsim_ros.monitors.twin_health.Recovery`). Health
(:class:`~liftsim_ros.monitors.twin_health.OutputHealth`): WARN when the output rate over
5 s is below 95 % of rate_hz or the lag exceeds lag_warn_s, ERROR past lag_error_s. On every new
/drive/plan the state is copied and a forecast (:func:`run_forecast`) runs in a spawned
worker process (a thread would starve the timer of the GIL) under the latest valid
/building/sway/estimate (else the case's harmonic sway), phased to the live sway; the
result is published latched on /twin/forecast. Coupled car-side and vertical
frequencies are tabulated over the travel at start-up (1 m grid) and interpolated.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from liftsim_ros.errors import NonFiniteStateError, SimulationError
from liftsim_ros.io import messages as m
from liftsim_ros.monitors import input_checks as ic
from liftsim_ros.monitors.twin_health import HealthBounds, OutputHealth, Recovery, worst_level
from liftsim_ros.nodes.ros_env import (
    StatusReporter,
    Ticker,
    declare,
    load_case_parameter,
    now_ns,
    spin_node,
    topic_qos,
    uses_sim_time,
)
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.sway import HarmonicSway
from liftsim_ros.physics.twin_core import ForecastResult, LiveSway, PlanProfile, TwinCore, TwinSnapshot, forecast_trip

TOPICS = ("/twin/rope/modal_state", "/twin/car/imu", "/twin/rope/envelope", "/twin/rope/frequencies",
          "/twin/rope/markers", "/twin/forecast")  # fmt: skip


class StateHold:
    """Fallback drive profile from /drive/state: the last state, extrapolated ≤ 0.1 s at constant acceleration."""

    def __init__(self, t_s: float, state: tuple[float, float, float, float]):
        self.t, self.st = t_s, state

    t_end_s = property(lambda self: self.t)
    phases = property(lambda self: [])

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        p, v, a, _ = self.st
        tau = min(max(t_s - self.t, 0.0), 0.1)
        return (p + v * tau + 0.5 * a * tau * tau, v + a * tau, a, 0.0)


@dataclass(frozen=True)
class ForecastJob:
    """Everything a forecast needs, picklable for the worker process."""

    case: LiftCase
    knots: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    t0_s: float
    q: np.ndarray
    v: np.ndarray
    method: str
    n_points: int
    moving: bool
    sway_freq_hz: tuple[float, float]
    sway_amp_m: tuple[float, float]
    sway_now: np.ndarray  # (2, 3) the live sway at t0_s, to phase the harmonic estimate


def _worker_init() -> None:
    """Forecast worker: Ctrl-C goes to the whole process group; the parent stops the worker."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _estimate_moved(
    used: tuple[tuple[float, float], tuple[float, float]] | None,
    freq_hz: tuple[float, float],
    amp_m: tuple[float, float],
    rel: float = 0.1,
    abs_m: float = 0.02,
) -> bool:
    """True when a sway estimate differs from the one the last forecast used (or that used the case's sway)."""
    if used is None:
        return True
    (f0, a0) = used
    for i in range(2):
        if abs(freq_hz[i] - f0[i]) > rel * max(abs(f0[i]), 1e-3) or abs(amp_m[i] - a0[i]) > max(abs_m, rel * a0[i]):
            return True
    return False


def run_forecast(job: ForecastJob) -> ForecastResult:
    """The planned trip under the harmonic sway estimate, from the live state, phased to the live sway.

    :func:`~liftsim_ros.physics.twin_core.forecast_trip` (0.1 s output steps, worst |V − ξ|
    with when and where) with the sway's phases set so that S(t0), dS/dt(t0) match the live sway
    (TwinCore.forecast uses phase 0 at t = 0, which on wall time starts with a step) and
    with the live twin's ``moving`` model. If the modal stepper refuses a step (it does near
    a slack rope) the forecast is redone with the midpoint stepper, which then either gets
    through or raises the SlackRopeError that is the forecast's answer.
    """
    wall0 = time.perf_counter()
    try:
        return _forecast(job, job.method, wall0)
    except SimulationError:
        if job.method == "midpoint":
            raise
        return _forecast(job, "midpoint", wall0)  # the modal stepper refuses steps near slack: retry


def _forecast(job: ForecastJob, method: str, wall0: float) -> ForecastResult:
    plan = PlanProfile(*job.knots)
    f = [max(float(x), 1e-3) for x in job.sway_freq_hz]
    w = [2.0 * np.pi * x for x in f]
    ph = [float(np.arctan2(w[p] * job.sway_now[p, 0], job.sway_now[p, 1])) - w[p] * job.t0_s for p in range(2)]
    sway = HarmonicSway(job.sway_amp_m[0], f[0], job.sway_amp_m[1], f[1], ph[0] % (2 * np.pi), ph[1] % (2 * np.pi))
    return forecast_trip(
        job.case, sway, plan, job.t0_s, plan.t_end_s + 5.0, job.q.copy(), job.v.copy(), job.n_points, job.moving,
        method=method, sway_freq_hz=(f[0], f[1]), sway_amp_m=(job.sway_amp_m[0], job.sway_amp_m[1]),
    )  # fmt: skip


class RampedSway:
    """A sway source faded in over ramp_s from t0_s (C² quintic), so a twin started on a building
    already swaying does not see a step: S·r, (S·r)', (S·r)'' with r(0) = 0, r(1) = 1."""

    def __init__(self, inner: LiveSway, t0_s: float, ramp_s: float):
        self.inner, self.t0_s, self.ramp_s = inner, t0_s, ramp_s

    def sample(self, t_s: float) -> np.ndarray:
        s = self.inner.sample(t_s)
        x = (t_s - self.t0_s) / self.ramp_s if self.ramp_s > 0 else 1.0
        if x >= 1.0:
            return s
        x = max(x, 0.0)
        r = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
        r1 = 30.0 * x * x * (1.0 - x) ** 2 / self.ramp_s
        r2 = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x * x) / self.ramp_s**2
        out = np.empty_like(s)
        out[:, 0] = r * s[:, 0]
        out[:, 1] = r1 * s[:, 0] + r * s[:, 1]
        out[:, 2] = r2 * s[:, 0] + 2.0 * r1 * s[:, 1] + r * s[:, 2]
        return out


class TwinNode(Node):
    def __init__(self, **kwargs: object):
        super().__init__("twin", **kwargs)  # type: ignore[arg-type]
        self.case = load_case_parameter(self)
        p = declare(self, {
            "rate_hz": 100.0, "slow_rate_hz": 10.0, "dt_s": 0.02, "n_points": 21, "input_delay_s": 0.02,
            "sway_timeout_s": 1.0, "moving_model": True, "marker_magnify": 10.0, "forecast": True,
            "estimate_wait_s": 3.0,
            "start_ramp_s": -1.0, "method": "midpoint", "forecast_method": "modal",
            "lag_warn_s": 0.1, "lag_error_s": 1.0, "max_sway_m": 5.0, "max_sway_velocity_m_s": 10.0,
            "max_sway_acc_m_s2": 50.0, "restart": True, "restart_after_s": 1.0,
        })  # fmt: skip
        self.p = p
        self.period_ns = round(m.NS_PER_S / float(p["rate_hz"]))
        self.slow_every = max(1, round(float(p["rate_hz"]) / float(p["slow_rate_hz"])))
        self.delay_s = float(p["input_delay_s"])
        self.sim_time = uses_sim_time(self)
        # core time = clock − epoch: 0 on sim time (core seconds = clock seconds, as in batch runs);
        # on wall time the start second, so core times stay small and keep full float resolution
        self.epoch_ns = 0 if self.sim_time else now_ns(self) // m.NS_PER_S * m.NS_PER_S
        ramp = float(p["start_ramp_s"])
        self.start_ramp_s = ramp if ramp >= 0 else (0.0 if self.sim_time else 5.0)
        self._first_tick_ns: int | None = None
        self.sway = LiveSway()
        self.core: TwinCore | None = None
        self.profile: PlanProfile | StateHold | Stationary = Stationary(self.case.scenario.trip.start_m)
        self.have_plan = False
        self.error = ""
        self.estimate: m.SwayEstimateValues | None = None
        self.ticks = self.missed = self.plans = self.forecasts = self.dropped_inputs = 0
        self.lag_s = self.lag_max_s = self.compute_max_s = self.compute_sum_s = 0.0
        self.health = OutputHealth(HealthBounds(float(p["rate_hz"]), lag_warn_s=float(p["lag_warn_s"]),
                                                lag_error_s=float(p["lag_error_s"])))  # fmt: skip
        self.recovery = Recovery(retry_every_s=float(p["restart_after_s"]))
        self.dropped: dict[str, int] = {}
        self._prev_tick_ns: int | None = None
        self._forecast_busy = False
        self._executor: ProcessPoolExecutor | None = None
        self.forecast_error = ""
        self._unforecast: tuple[int, PlanProfile] | None = None
        self._last_plan: tuple[int, PlanProfile] | None = None
        self._estimate_seen = False
        self._core_t0_s = 0.0
        self._forecast_sway: tuple[tuple[float, float], tuple[float, float]] | None = None  # (freq, amp) used
        self._forecast_out: tuple[int, ForecastResult, str] | None = None
        self.last_forecast: tuple[int, ForecastResult, str] | None = None
        self._tabulate_coupled()

        self.pubs = {t: self.create_publisher(MarkerArray if t.endswith("markers") else
                                              Imu if t.endswith("imu") else JointState, t, topic_qos(t))
                     for t in TOPICS}  # fmt: skip
        self.create_subscription(JointState, "/building/sway/state", self.on_sway, topic_qos("/building/sway/state"))
        self.create_subscription(
            JointState, "/building/sway/estimate", self.on_estimate, topic_qos("/building/sway/estimate")
        )
        self.create_subscription(JointTrajectory, "/drive/plan", self.on_plan, topic_qos("/drive/plan"))
        self._state_sub = self.create_subscription(
            JointTrajectory, "/drive/state", self.on_drive_state, topic_qos("/drive/state")
        )
        self.ticker = Ticker(self, self.period_ns / m.NS_PER_S, self.on_tick)
        self.status = StatusReporter(self, "liftsim/twin", self.report)
        if bool(p["forecast"]):
            self._pool().submit(int)  # start the worker process now, not at the first plan

    def core_s(self, t_ns: int) -> float:
        """Core time (s) of a stamp on the node's clock (ns)."""
        return (t_ns - self.epoch_ns) / m.NS_PER_S

    def _tabulate_coupled(self) -> None:
        a = FrequencyAnalyser(self.case)
        self._h = np.linspace(
            0.0, self.case.installation.geometry.travel_m, int(self.case.installation.geometry.travel_m) + 1
        )
        self._car_side = np.array([a.car_side_hz(float(h), 4) for h in self._h])  # (n, 2, 4)
        self._vert = np.array([a.vertical_hz(float(h)) for h in self._h])  # (n, 3)

    # -- inputs -----------------------------------------------------------------
    def on_sway(self, msg: JointState) -> None:
        try:
            t_ns, s = m.sway_state_from_msg(msg)
        except ValueError:
            self.dropped_inputs += 1
            return
        reason = self._sway_reject(s) or self._stamp_reject(msg.header.stamp, t_ns)
        if reason:
            self.dropped_inputs += 1
            self.dropped[reason] = self.dropped.get(reason, 0) + 1
            return
        self.sway.push(self.core_s(t_ns), s)
        self._advance(now_ns(self))

    def _stamp_reject(self, stamp: object, t_ns: int) -> str:
        """"" for a usable stamp; else the reason: invalid fields, or ahead of the clock (never adopted)."""
        v = ic.check_stamp(stamp, "/building/sway/state header.stamp")
        if v.accepted:
            v = ic.check_not_future(t_ns, now_ns(self), round(0.25 * m.NS_PER_S))
        return "" if v.accepted else f"sway_{v.code}"

    def _sway_reject(self, s: np.ndarray) -> str:
        """"" for a usable sway state (2, 3) [S, dS, ddS]; else the reason code it is dropped for."""
        if not np.all(np.isfinite(s)):
            return "sway_non_finite"
        for k, name in enumerate(("max_sway_m", "max_sway_velocity_m_s", "max_sway_acc_m_s2")):
            if np.max(np.abs(s[:, k])) > float(self.p[name]):
                return f"sway_above_{name}"
        return ""

    def on_estimate(self, msg: JointState) -> None:
        est = m.sway_estimate_from_msg(msg)
        self.estimate = est if est.valid else None
        if not self._estimate_seen:
            self._estimate_seen = True
            self._maybe_forecast()
        # the forecast is "under the current sway estimate": redo it when the estimate moves
        if (
            self.estimate is not None
            and self._last_plan is not None
            and _estimate_moved(self._forecast_sway, self.estimate.freq_hz, self.estimate.amplitude_m)
        ):
            self._unforecast = self._last_plan
            self._maybe_forecast()

    def on_drive_state(self, msg: JointTrajectory) -> None:
        if self.have_plan:
            return
        try:
            t_ns, st = m.drive_state_from_msg(msg)
        except ValueError:
            self.dropped_inputs += 1
            return
        if all(np.isfinite(st)):
            self.profile = StateHold(self.core_s(t_ns), st)
            if self.core is not None:
                self.core.set_profile(self.profile)

    def on_plan(self, msg: JointTrajectory) -> None:
        try:
            k = m.plan_from_msg(msg, self.epoch_ns)
            travel = self.case.installation.geometry.travel_m
            if np.any(k.pos_m < -1e-6) or np.any(k.pos_m > travel + 1e-6):
                raise ValueError(f"/drive/plan: heights outside [0, {travel}] m")
        except ValueError as exc:
            self.dropped_inputs += 1
            self.get_logger().warning(str(exc))
            return
        self.profile = PlanProfile(k.t_s, k.pos_m, k.vel_m_s, k.acc_m_s2)
        if not self.have_plan:  # plans from now on (latched): the /drive/state fallback is not needed
            self.destroy_subscription(self._state_sub)
        self.have_plan = True
        self.plans += 1
        if self.core is not None:
            self.core.set_profile(self.profile)
        self._unforecast = (m.time_to_ns(msg.header.stamp), self.profile)
        self._last_plan = self._unforecast
        self._maybe_forecast()

    def _waiting_for_estimate(self) -> bool:
        """Hold the first forecast until building_sway's first estimate (at most estimate_wait_s of clock)."""
        if self._estimate_seen or self.core is None:
            return False
        return self.core.t_s - self._core_t0_s < float(self.p["estimate_wait_s"])

    def _maybe_forecast(self) -> None:
        """Forecast the newest plan not yet forecast (once the core runs and the worker is free)."""
        if self._unforecast is None or self.core is None or self.error or self._forecast_busy:
            return
        if self._waiting_for_estimate():
            return
        if bool(self.p["forecast"]):
            self._start_forecast(*self._unforecast)
        self._unforecast = None

    # -- forecast (worker process) ------------------------------------------------
    def _start_forecast(self, plan_ns: int, plan: PlanProfile) -> None:
        assert self.core is not None
        st = self.core.stepper
        if self.estimate is not None:
            f, a, src = self.estimate.freq_hz, self.estimate.amplitude_m, "estimate"
        else:
            sp = self.case.scenario.sway
            f = (sp.in_plane.freq_hz, sp.out_of_plane.freq_hz)
            a = (sp.in_plane.amplitude_m, sp.out_of_plane.amplitude_m)
            src = "case"
        self._forecast_sway = (tuple(f), tuple(a)) if src == "estimate" else None  # type: ignore[assignment]
        job = ForecastJob(self.case, (plan.t, plan.p, plan.v, plan.a), st.t_s, st.q.copy(), st.v.copy(),
                          str(self.p["forecast_method"]), int(self.p["n_points"]), bool(self.p["moving_model"]),
                          f, a, self.sway.sample(st.t_s))  # fmt: skip
        self._forecast_busy = True

        def done(fut: Future[ForecastResult]) -> None:
            try:
                self._forecast_out = (plan_ns, fut.result(), src)
            except BaseException as exc:  # reported, never fatal for the live twin (nor for its executor)
                if self._executor is not None:  # not shutting down
                    self.forecast_error = f"{type(exc).__name__}: {exc}"
                    self.get_logger().error(f"forecast failed: {self.forecast_error}")
            finally:
                self._forecast_busy = False

        self._pool().submit(run_forecast, job).add_done_callback(done)

    def _pool(self) -> ProcessPoolExecutor:
        """One spawned worker process: a forecast costs 1-2 s of CPU, which in a thread would
        starve the 100 Hz timer of the GIL; spawn, as forking a process with DDS threads is unsafe."""
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init
            )
        return self._executor

    def destroy_node(self) -> None:
        """Stop the forecast worker at once (a running forecast is abandoned), then the node."""
        pool, self._executor = self._executor, None
        if pool is not None:
            procs = list(getattr(pool, "_processes", {}).values())  # no public way to stop a running job
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
                proc.join(timeout=2.0)
        super().destroy_node()

    # -- integration --------------------------------------------------------------
    def _target_s(self, t_ns: int) -> float:
        target = self.core_s(t_ns) - self.delay_s
        newest = self.sway.newest_s
        if target - newest < float(self.p["sway_timeout_s"]):
            target = min(target, newest)
        return target

    def _advance(self, t_ns: int) -> bool:
        """Advance the core towards the target; True if it moved (a new state to publish)."""
        if self.core is None or self.error:
            return False
        target = self._target_s(t_ns)
        if target <= self.core.t_s:
            return False
        try:
            self.core.advance_to(target)
        except SimulationError as exc:
            self._fail(exc)
            return False
        return True

    def _fail(self, exc: Exception) -> None:
        self.error = f"{type(exc).__name__}: {exc}"
        self.recovery.failed(self.core_s(now_ns(self)), self.error)
        self.get_logger().error(self.error)
        self.status.check_level()

    def _maybe_restart(self, t_ns: int) -> None:
        """After a failure: re-initialise the core (last good state, else rest) once the sway input is fresh."""
        now_s = self.core_s(t_ns)
        if not (bool(self.p["restart"]) and self.recovery.may_retry(now_s)):
            return
        if now_s - self.sway.newest_s > float(self.p["sway_timeout_s"]) + self.delay_s:
            return  # inputs not good yet: stay in ERROR
        source, good = self.recovery.restart_from(now_s)
        old = self.core
        self.core = None
        q0, v0 = (good[1], good[2]) if good is not None else (None, None)
        self._start_core(t_ns, q0, v0, ramp_s=0.0 if good is not None else None)
        assert self.core is not None
        if old is not None:
            self.core.envelope_m = np.maximum(self.core.envelope_m, old.envelope_m)
        self.error = ""
        self.recovery.restarted(now_s, source)
        self.health.restart(t_ns)
        when = f" (t = {good[0]:.2f} s)" if good is not None else ""
        self.get_logger().warning(f"re-initialised from {source}{when} after: {self.recovery.last_error}")
        self.status.check_level()

    def on_tick(self) -> None:
        t_ns = now_ns(self)
        if t_ns <= 0:
            return
        wall0 = time.perf_counter()
        if self.error:
            self._maybe_restart(t_ns)
        if self.core is None and not self._start_core(t_ns):
            self._account(t_ns, time.perf_counter() - wall0)
            return
        self._maybe_forecast()
        self._advance(t_ns)
        core = self.core
        if core is not None and not self.error:
            stamp = self.epoch_ns + m.s_to_ns(core.t_s)
            if self.health.admit(stamp):  # never the same stamp twice: a core that did not move is skipped
                try:
                    self._publish(core.snapshot())
                    self.health.sent(stamp, t_ns)
                    self.recovery.keep(core.t_s, core.stepper.q, core.stepper.v)
                except SimulationError as exc:
                    self._fail(exc)
        self._publish_forecast()
        self._account(t_ns, time.perf_counter() - wall0)

    def _start_core(
        self, t_ns: int, q0: np.ndarray | None = None, v0: np.ndarray | None = None, ramp_s: float | None = None
    ) -> bool:
        """Start integrating once sway input is there (or sway_timeout_s passed without any);
        q0, v0: a restart's state (None: rest); ramp_s: the sway fade-in (None: start_ramp_s)."""
        if self._first_tick_ns is None:
            self._first_tick_ns = t_ns
        waited_s = (t_ns - self._first_tick_ns) / m.NS_PER_S
        if self.sway.newest_s == -np.inf and waited_s < float(self.p["sway_timeout_s"]):
            return False
        t0 = max(self.core_s(t_ns) - self.delay_s, 0.0)
        if self.core is None and self.health.last_stamp_ns is not None:  # a restart: never behind a published stamp
            t0 = max(t0, (self.health.last_stamp_ns - self.epoch_ns) / m.NS_PER_S)
        ramp = self.start_ramp_s if ramp_s is None else ramp_s
        sway = RampedSway(self.sway, t0, ramp) if ramp > 0 else self.sway
        self.core = TwinCore(
            self.case,
            sway,
            self.profile,
            t0,
            float(self.p["dt_s"]),
            int(self.p["n_points"]),
            moving=bool(self.p["moving_model"]),
            method=str(self.p["method"]),
            q0=q0,
            v0=v0,
        )
        self._core_t0_s = t0
        self.health.restart(t_ns)
        return True

    def _publish(self, s: TwinSnapshot) -> None:
        assert self.core is not None
        for arr in (s.modal, s.modal_rate, s.worst_m, s.car_acc_m_s2, s.abs_m):
            if not np.all(np.isfinite(arr)):
                raise NonFiniteStateError(f"non-finite twin output at t = {self.core.t_s:.3f} s")
        stamp = self.epoch_ns + m.s_to_ns(self.core.t_s)
        self.pubs["/twin/rope/modal_state"].publish(m.modal_state_msg(stamp, s.modal, s.modal_rate))
        g = self.case.installation.gravity_m_s2
        self.pubs["/twin/car/imu"].publish(m.car_imu_msg(stamp, s.car_acc_m_s2, g))
        self.ticks += 1
        if self.ticks % self.slow_every:
            return
        h = float(np.clip(s.car[0], self._h[0], self._h[-1]))
        cs = np.array([[np.interp(h, self._h, self._car_side[:, p, k]) for k in range(4)] for p in range(2)])
        vz = np.array([np.interp(h, self._h, self._vert[:, k]) for k in range(3)])
        env = self.core.envelope_m.max(axis=2)
        self.pubs["/twin/rope/envelope"].publish(m.envelope_msg(stamp, s.worst_m, s.worst_z_m, env, s.radial_m))
        self.pubs["/twin/rope/frequencies"].publish(m.frequencies_msg(stamp, s.freq_hz, cs, vz))
        cw = self.core.shaft.cw_height_m(h)
        self.pubs["/twin/rope/markers"].publish(
            m.rope_markers_msg(stamp, s.z_m, s.abs_m, h, cw, float(self.p["marker_magnify"]))
        )

    def _publish_forecast(self) -> None:
        out, self._forecast_out = self._forecast_out, None
        if out is None:
            return
        plan_ns, r, _ = out
        at_time_s = r.at_time_s + self.epoch_ns / m.NS_PER_S  # absolute, on the stamp clock
        self.pubs["/twin/forecast"].publish(m.forecast_msg(plan_ns, r.worst_m, at_time_s, r.at_car_height_m))
        self.forecasts += 1
        self.last_forecast = out

    def _account(self, t_ns: int, compute_s: float) -> None:
        period_s = self.period_ns / m.NS_PER_S
        if self.core is not None:
            # lag: how far the core is behind what its inputs allow (the clock − input_delay_s, or the
            # newest sway sample while one is due); waiting for a late sample is input age, not lag
            self.lag_s = max(0.0, self._target_s(t_ns) - self.core.t_s)
            self.lag_max_s = max(self.lag_max_s, self.lag_s)
        self.compute_max_s = max(self.compute_max_s, compute_s)
        self.compute_sum_s += compute_s
        missed = self.lag_s > period_s
        if not self.sim_time:  # wall-clock deadlines: the tick overran, or ticks were skipped
            missed = missed or compute_s > period_s
            if self._prev_tick_ns is not None and t_ns - self._prev_tick_ns > 1.5 * self.period_ns:
                missed = True
        self.missed += int(missed)
        self._prev_tick_ns = t_ns

    def ready_for(self, t_ns: int) -> bool:
        """Lock-step: the tick for t_ns ran, the core reached t_ns − input_delay_s, no forecast pending."""
        if not self.ticker.caught_up(t_ns):
            return False
        if self.error or self.core is None:  # failed, or waiting for its first sway input
            return True
        if self._forecast_busy or (
            self._unforecast is not None and bool(self.p["forecast"]) and not self._waiting_for_estimate()
        ):
            return False
        return self.core.t_s >= self._target_s(t_ns) - 1e-9

    def report(self) -> tuple[int, str, dict[str, object]]:
        st = self.core.stepper if self.core is not None else None
        t_now = self.core_s(now_ns(self))
        sway_age = t_now - self.sway.newest_s
        values: dict[str, object] = {
            "t_s": self.core.t_s if self.core else 0.0, "lag_s": self.lag_s, "lag_max_s": self.lag_max_s,
            "missed_deadlines": self.missed, "ticks": self.ticks, "compute_max_ms": 1e3 * self.compute_max_s,
            "steps": st.stats.steps if st else 0, "rejected_steps": st.stats.rejected if st else 0,
            "integrator": st.status if st else "not started", "sway_age_s": sway_age,
            "plans": self.plans, "forecasts": self.forecasts, "dropped_inputs": self.dropped_inputs,
        }  # fmt: skip
        if self.forecast_error:
            values["forecast_error"] = self.forecast_error
        if self.last_forecast is not None:
            values["forecast_wall_s"] = self.last_forecast[1].wall_s
            values["forecast_sway"] = self.last_forecast[2]
        values.update({f"dropped_{k}": n for k, n in sorted(self.dropped.items())})
        values.update(self.recovery.values())
        if self.error:
            retry = " (re-initialising when the sway input is fresh)" if bool(self.p["restart"]) else ""
            return m.ERROR, f"integration stopped, no state published: {self.error}{retry}", values
        if self.core is None:
            return m.STALE, "waiting for the clock", values
        # the status is the worst of its parts (integrator, input, output health)
        parts: list[tuple[int, str]] = []
        if self.recovery.recovering(t_now):
            parts.append((m.WARN, f"recovering: re-initialised from {self.recovery.restarted_from} "
                                  f"after {self.recovery.last_error}"))  # fmt: skip
        if sway_age > float(self.p["sway_timeout_s"]) + self.delay_s:
            parts.append((m.WARN, "sway input stale: holding the last sample"))
        level, why, hv = self.health.grade(now_ns(self), self.lag_s)
        values.update(hv)
        if level != m.OK:
            parts.append((level, why))
        if not parts:
            return m.OK, "running", values
        worst = worst_level(lv for lv, _ in parts)
        return worst, "; ".join(w for lv, w in parts if lv == worst), values


def make_node(**kwargs: object) -> TwinNode:
    return TwinNode(**kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(TwinNode, args, "twin")


if __name__ == "__main__":
    main()
