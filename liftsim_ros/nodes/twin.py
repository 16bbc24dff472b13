"""twin: the rope digital twin, integrated live on the node's ROS clock (wall or sim).

An adapter: the messages come from :class:`liftsim_ros.outputs.twin.TwinOutputs` (the component
the batch runner uses too), the status from :class:`~liftsim_ros.outputs.twin.TwinHealth`, the
forecast request from :func:`~liftsim_ros.outputs.twin.forecast_job`; this node subscribes,
paces the core on its clock, runs the forecast in a worker process and publishes.

Parameters (``config/twin.yaml``)
--------------------------------
case ("" = embedded), rate_hz (100: modal state + car IMU), slow_rate_hz (10: envelope,
frequencies, markers), vibration_rate_hz (256: /twin/car/vibration), method (midpoint:
integrates exactly to "now", never ahead of the inputs received; the modal stepper's 0.1 s
steps would run ahead of a live sway stream), dt_s (0.02, integrator step), forecast_method
(modal: the forecast knows its inputs ahead), n_points (21 per section), input_delay_s (0.02:
the allowance for a sway sample's delivery; the core runs this plus one sway-input period
behind the clock, see below), sway_timeout_s (1.0: older sway input is reported stale and held),
moving_model (true: guides-off model of a travelling car), marker_magnify (10), forecast
(true), estimate_wait_s (3.0), start_ramp_s (< 0: 0 on sim time, 5 s on wall time: the sway
is faded in so a twin started on a swaying building sees no step); health bounds lag_warn_s
(0.1) and lag_error_s (1.0); input bounds max_sway_m (5), max_sway_velocity_m_s (10),
max_sway_acc_m_s2 (50) (a /building/sway/state outside them is dropped and counted);
restart (true: re-initialise after a solver failure), restart_after_s (1.0); forecast_nice (10: the
forecast worker process runs this much nicer, so on a shared core it yields to the tick); nice (0: the node's
thread(s) at this niceness; a negative value, which needs the privilege, gives the 100 Hz tick the
CPU before other work on a shared machine); energy_check
(flag: the live stepper's growth sentinel, :class:`~liftsim_ros.physics.stepper.MidpointStepper`, each
step's energy balance checked after its state is published, flagged steps WARN on the status; reject |
off); on wall time
max_advance_per_tick_s (0.25: a tick integrates at most this much, so a catch-up never holds
the executor; the lag shows instead) and resync_after_s (2.0: further behind, the core is
restarted at the clock from its current state, counted as ``resyncs`` and WARN for 5 s).

The core starts at the second sway sample, when the input's period is known (or after
sway_timeout_s without one).

Each tick (timer at rate_hz) advances the core to min(now − delay, newest sway sample) and
publishes the snapshot stamped with the core's time (the instant the state
describes, on the node's clock); a stamp is never published twice (a tick whose core
did not advance is skipped and counted, ``skipped_stamps``).
The delay is input_delay_s + the sway input's period (:attr:`LiveSway.period_s`, measured
from its stamps: 0.02 s for building_sway's 50 Hz): the sample at or after the target (now −
delay) is then at least input_delay_s old, so on a 100 Hz tick the core has the input of every
instant it integrates to and moves on every tick. (With the delay one input period only, a
50 Hz input delivered one tick late, as the lock-step clock delivers it, left every second tick
clamped to the sample of the tick before: no new state, 50 Hz output.) A late or lost sample
still clamps the target to the newest one: the core never integrates past its sway input. A SimulationError (or any
non-finite output) puts the node in ERROR and stops its outputs; with ``restart`` the core
is re-initialised restart_after_s later, once the sway input is fresh, from the last good
state (finite, bounded, ≥ 1 s old) or, if that failed again within 5 s, from rest (the
status says which) and after 2 s without failure the node is OK again (policy:
:class:`liftsim_ros.monitors.twin_health.Recovery`). Health
(:class:`~liftsim_ros.monitors.twin_health.OutputHealth`): WARN when the output rate over
5 s is below 95 % of rate_hz or the lag exceeds lag_warn_s, ERROR past lag_error_s. On every new
/drive/plan the state is copied and a forecast (:func:`~liftsim_ros.outputs.twin.run_forecast`)
runs in a spawned worker process (a thread would starve the timer of the GIL) under the latest
valid /building/sway/estimate (else the case's harmonic sway), phased to the live sway; the
result is published latched on /twin/forecast.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from liftsim_ros.errors import ConfigError, SimulationError
from liftsim_ros.io import messages as m
from liftsim_ros.levels import WARN
from liftsim_ros.monitors import input_checks as ic
from liftsim_ros.monitors.twin_health import HealthBounds, OutputHealth, Recovery, state_is_good
from liftsim_ros.nodes.outlets import Outlets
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
from liftsim_ros.outputs.twin import (
    TWIN_TOPICS,
    RampedSway,
    StateHold,
    TwinHealth,
    TwinOutputs,
    TwinOutputSettings,
    advance_and_tick,
    estimate_moved,
    forecast_job,
    plan_profile,
    run_forecast,
)
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.twin_core import ForecastResult, LiveSway, PlanProfile, TwinCore

TOPICS = TWIN_TOPICS
_TYPES = {t: MarkerArray if t.endswith("markers") else Imu if t.startswith("/twin/car/") else JointState
          for t in TWIN_TOPICS}  # fmt: skip


def _worker_init(nice: int = 0) -> None:
    """Forecast worker: Ctrl-C goes to the whole process group; the parent stops the worker. ``nice``:
    raise the worker's niceness by this much, so its seconds of CPU per forecast yield a shared core
    to the 100 Hz tick (the forecast is background work; the tick is due every 10 ms)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if nice > 0:
        os.nice(nice)


class TwinNode(Node):
    def __init__(self, **kwargs: object):
        super().__init__("twin", **kwargs)  # type: ignore[arg-type]
        self.case = load_case_parameter(self)
        p = declare(self, {
            "rate_hz": 100.0, "slow_rate_hz": 10.0, "vibration_rate_hz": 256.0, "dt_s": 0.02, "n_points": 21,
            "input_delay_s": 0.02, "sway_timeout_s": 1.0, "moving_model": True, "marker_magnify": 10.0,
            "forecast": True, "estimate_wait_s": 3.0, "start_ramp_s": -1.0, "method": "midpoint",
            "forecast_method": "modal", "lag_warn_s": 0.1, "lag_error_s": 1.0, "max_sway_m": 5.0,
            "max_sway_velocity_m_s": 10.0, "max_sway_acc_m_s2": 50.0, "restart": True, "restart_after_s": 1.0,
            "max_advance_per_tick_s": 0.25, "resync_after_s": 2.0, "forecast_nice": 10,
            "energy_check": "flag", "nice": 0,
        })  # fmt: skip
        self.p = p
        self._set_nice(int(p["nice"]))
        settings = TwinOutputSettings(float(p["rate_hz"]), float(p["slow_rate_hz"]), float(p["marker_magnify"]))
        self.period_ns = settings.period_ns
        self.input_delay_s = float(p["input_delay_s"])
        self.sim_time = uses_sim_time(self)
        # core time = clock − epoch: 0 on sim time (core seconds = clock seconds, as in batch runs);
        # on wall time the start second, so core times stay small and keep full float resolution
        epoch_ns = 0 if self.sim_time else now_ns(self) // m.NS_PER_S * m.NS_PER_S
        self.epoch_ns = epoch_ns
        ramp = float(p["start_ramp_s"])
        self.start_ramp_s = ramp if ramp >= 0 else (0.0 if self.sim_time else 5.0)
        self.health = TwinHealth(mode="live", sway_timeout_s=float(p["sway_timeout_s"]))
        self.outputs = TwinOutputs(self.case, settings, epoch_ns=epoch_ns, health=self.health)
        self.output_health = OutputHealth(HealthBounds(float(p["rate_hz"]), lag_warn_s=float(p["lag_warn_s"]),
                                                       lag_error_s=float(p["lag_error_s"])))  # fmt: skip
        self.recovery = Recovery(retry_every_s=float(p["restart_after_s"]))
        self.resyncs, self.skipped_backlog_s, self._resync_at_s = 0, 0.0, -1e18
        self.dropped: dict[str, int] = {}
        self.health.extra_checks.append(self._health_checks)
        self.health.extra_values.append(self._health_values)
        self._first_tick_ns: int | None = None
        self.sway = LiveSway()
        self.core: TwinCore | None = None
        self.profile: PlanProfile | StateHold | Stationary = Stationary(self.case.scenario.trip.start_m)
        self.have_plan = False
        self.estimate: m.SwayEstimateValues | None = None
        self._forecast_busy = False
        # a forecast that ends in the worker starts the next pending one from the executor (a plan that
        # arrived while it ran would otherwise wait for the next tick, which a lock-step clock withholds)
        self._forecast_done = self.create_guard_condition(self._maybe_forecast)
        self._executor: ProcessPoolExecutor | None = None
        self._unforecast: tuple[int, PlanProfile] | None = None
        self._last_plan: tuple[int, PlanProfile] | None = None
        self._estimate_seen = False
        self._core_t0_s = 0.0
        self._forecast_sway: tuple[tuple[float, float], tuple[float, float]] | None = None  # (freq, amp) used
        self._forecast_out: tuple[int, ForecastResult, str] | None = None

        self.out = Outlets(self, _TYPES)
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

    def _set_nice(self, nice: int) -> None:
        """Run this node's thread (and the threads it starts: its executor's, when it is the first)
        at niceness ``nice`` (< 0 needs the privilege; refused: a warning, the node runs on)."""
        if nice == 0:
            return
        try:
            os.setpriority(os.PRIO_PROCESS, 0, nice)  # Linux: the calling thread
        except OSError as exc:
            self.get_logger().warning(f"nice = {nice}: not applied ({exc})")

    @property
    def error(self) -> str:
        return self.health.error

    @property
    def delay_s(self) -> float:
        """How far (s) the core runs behind the clock: input_delay_s (the delivery allowance) plus
        one sway-input period (measured; 0 before two samples), so the sample at or after the
        core's target has been due for input_delay_s (module docstring)."""
        return self.input_delay_s + (self.sway.period_s or 0.0)

    def core_s(self, t_ns: int) -> float:
        """Core time (s) of a stamp on the node's clock (ns)."""
        return (t_ns - self.epoch_ns) / m.NS_PER_S

    def _drop(self, reason: str) -> None:
        self.health.dropped_inputs += 1
        self.dropped[reason] = self.dropped.get(reason, 0) + 1

    # -- inputs -----------------------------------------------------------------
    def on_sway(self, msg: JointState) -> None:
        try:
            t_ns, s = m.sway_state_from_msg(msg)
        except ValueError:
            self._drop("sway_malformed")
            return
        reason = self._sway_reject(s) or self._stamp_reject(msg.header.stamp, t_ns)
        if reason:
            self._drop(reason)
            return
        self.sway.push(self.core_s(t_ns), s)
        if self.sim_time:  # lock-step: the core reaches the target this sample allows without waiting a tick
            self._advance(now_ns(self))
        # on wall time the tick advances the core: an advance here split each tick's 10 ms into two steps
        # (the sample arrives between ticks), 1.5 steps and checks per tick for the same outputs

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
        try:
            est = m.sway_estimate_from_msg(msg)
        except ConfigError:
            self._drop("estimate_malformed")
            return
        self.estimate = est if est.valid else None
        if not self._estimate_seen:
            self._estimate_seen = True
            self._maybe_forecast()
        # the forecast is "under the current sway estimate": redo it when the estimate moves
        if (
            self.estimate is not None
            and self._last_plan is not None
            and estimate_moved(self._forecast_sway, self.estimate.freq_hz, self.estimate.amplitude_m)
        ):
            self._unforecast = self._last_plan
            self._maybe_forecast()

    def on_drive_state(self, msg: JointTrajectory) -> None:
        if self.have_plan:
            return
        bad = self._time_fields_reject(msg, "/drive/state")
        if bad:
            self._drop(f"drive_state_{bad}")
            return
        try:
            t_ns, st = m.drive_state_from_msg(msg)
        except ValueError:
            self._drop("drive_state_malformed")
            return
        if all(np.isfinite(st)):
            self.profile = StateHold(self.core_s(t_ns), st)
            if self.core is not None:
                self.core.set_profile(self.profile)

    def _time_fields_reject(self, msg: JointTrajectory, topic: str) -> str:
        """"" when the header stamp and every time_from_start are valid Time/Duration values; else the reason."""
        checks = [ic.check_stamp(msg.header.stamp, f"{topic} header.stamp")]
        for i, p in enumerate(msg.points):
            d = p.time_from_start
            checks.append(ic.check_time_fields(d.sec, d.nanosec, f"{topic} points[{i}].time_from_start"))
        bad = next((v for v in checks if not v.accepted), None)
        if bad is None:
            return ""
        self.get_logger().warning(bad.message)
        return bad.code

    def on_plan(self, msg: JointTrajectory) -> None:
        bad = self._time_fields_reject(msg, "/drive/plan")
        if bad:
            self._drop(f"plan_{bad}")
            return
        try:
            self.profile = plan_profile(self.case, m.plan_from_msg(msg, self.epoch_ns))
        except ValueError as exc:
            self._drop("plan_rejected")
            self.get_logger().warning(str(exc))
            return
        if not self.have_plan:  # plans from now on (latched): the /drive/state fallback is not needed
            self.destroy_subscription(self._state_sub)
        self.have_plan = True
        self.health.plans += 1
        if self.core is not None:
            self.core.set_profile(self.profile)
        self._unforecast = (m.time_to_ns(msg.header.stamp), self.profile)
        self._last_plan = self._unforecast
        self._maybe_forecast()

    # -- forecast (worker process) ------------------------------------------------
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

    def _start_forecast(self, plan_ns: int, plan: PlanProfile) -> None:
        assert self.core is not None
        p = self.p
        job, src = forecast_job(self.case, plan, self.core, self.estimate, str(p["forecast_method"]),
                                int(p["n_points"]), bool(p["moving_model"]), sway=self.sway)  # fmt: skip
        self._forecast_sway = (job.sway_freq_hz, job.sway_amp_m) if src == "estimate" else None
        self._forecast_busy = True

        def done(fut: Future[ForecastResult]) -> None:
            try:
                self._forecast_out = (plan_ns, fut.result(), src)
            except BaseException as exc:  # reported, never fatal for the live twin (nor for its executor)
                if self._executor is not None:  # not shutting down
                    self.health.forecast_error = f"{type(exc).__name__}: {exc}"
                    self.get_logger().error(f"forecast failed: {self.health.forecast_error}")
            finally:
                self._forecast_busy = False
                self._forecast_done.trigger()  # wakes the executor: start the plan that came in meanwhile

        self._pool().submit(run_forecast, job).add_done_callback(done)

    def _pool(self) -> ProcessPoolExecutor:
        """One spawned worker process: a forecast costs 1-2 s of CPU, which in a thread would
        starve the 100 Hz timer of the GIL; spawn, as forking a process with DDS threads is unsafe."""
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init,
                initargs=(max(0, int(self.p["forecast_nice"])),),
            )  # fmt: skip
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
        if not self.sim_time:  # wall time: one tick never holds the executor for a long catch-up
            behind = target - self.core.t_s
            if behind > float(self.p["resync_after_s"]):
                self._resync(t_ns, behind)
                return False
            target = min(target, self.core.t_s + float(self.p["max_advance_per_tick_s"]))
        if target <= self.core.t_s:
            return False
        try:
            self.core.advance_to(target)
        except SimulationError as exc:
            self._fail(exc)
            return False
        return True

    def _resync(self, t_ns: int, behind_s: float) -> None:
        """The core fell further behind than resync_after_s (an overloaded machine): restart it at the
        target from its current state (rest if that is not good), skipping the backlog; counted, WARN."""
        old = self.core
        assert old is not None
        st = old.stepper
        good = state_is_good(st.q, st.v)
        self.core = None
        self._start_core(t_ns, st.q.copy() if good else None, st.v.copy() if good else None, ramp_s=0.0)
        assert self.core is not None
        self.core.envelope_m = np.maximum(self.core.envelope_m, old.envelope_m)
        self.resyncs += 1
        self.skipped_backlog_s += behind_s
        self._resync_at_s = self.core_s(t_ns)
        self.get_logger().warning(
            f"core {behind_s:.2f} s behind its inputs (> resync_after_s): restarted at the clock from "
            f"{'its current state' if good else 'rest'}, {behind_s:.2f} s not integrated"
        )
        self.status.check_level()

    def _fail(self, exc: Exception) -> None:
        self.health.error = f"{type(exc).__name__}: {exc}"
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
        self.health.error = ""
        self.recovery.restarted(now_s, source)
        self.output_health.restart(t_ns)
        when = f" (t = {good[0]:.2f} s)" if good is not None else ""
        self.get_logger().warning(f"re-initialised from {source}{when} after: {self.recovery.last_error}")
        self.status.check_level()

    def on_tick(self) -> None:
        t_ns = now_ns(self)
        if t_ns <= 0:
            return
        wall0 = time.perf_counter()
        hs = self.health
        if not self.sim_time:  # how late the timer called this tick (executor queue, GIL), s
            hs.sample("start_late", ((t_ns - self.ticker.t0_ns) % self.period_ns) / m.NS_PER_S)
        if self.error:
            self._maybe_restart(t_ns)
        if self.core is None and not self._start_core(t_ns):
            self._account(t_ns, time.perf_counter() - wall0)
            return
        self._maybe_forecast()
        w = time.perf_counter()
        self._advance(t_ns)
        hs.sample("advance", time.perf_counter() - w)
        core = self.core
        if core is not None and not self.error:
            stamp = self.outputs.stamp_ns(core.t_s)
            if self.output_health.admit(stamp):  # never the same stamp twice: a core that did not move is skipped
                try:
                    w = time.perf_counter()
                    outs = advance_and_tick(core, self.outputs, core.t_s)
                    w2 = time.perf_counter()
                    hs.sample("publish_at", time.time())  # wall clock of the publish (its jitter, at the source)
                    self.out.send(outs)
                    w3 = time.perf_counter()
                    hs.sample("outputs", w2 - w)
                    hs.sample("publish", w3 - w2)
                    core.settle_checks()  # the step's growth check, once its state is out
                    hs.sample("check", time.perf_counter() - w3)
                    self.output_health.sent(stamp, t_ns)
                    self.recovery.keep(core.t_s, core.stepper.q, core.stepper.v)
                except SimulationError as exc:
                    self._fail(exc)
        self._publish_forecast(t_ns)
        self._account(t_ns, time.perf_counter() - wall0)

    def _start_core(
        self, t_ns: int, q0: np.ndarray | None = None, v0: np.ndarray | None = None, ramp_s: float | None = None
    ) -> bool:
        """Start integrating once sway input is there (or sway_timeout_s passed without any);
        q0, v0: a restart's state (None: rest); ramp_s: the sway fade-in (None: start_ramp_s)."""
        if self._first_tick_ns is None:
            self._first_tick_ns = t_ns
        waited_s = (t_ns - self._first_tick_ns) / m.NS_PER_S
        if self.sway.period_s is None and waited_s < float(self.p["sway_timeout_s"]):
            return False  # the delay needs the input's period: two samples
        t0 = max(self.core_s(t_ns) - self.delay_s, 0.0)
        last = self.output_health.last_stamp_ns
        if self.core is None and last is not None:  # a restart: never behind a published stamp
            t0 = max(t0, (last - self.epoch_ns) / m.NS_PER_S)
        ramp = self.start_ramp_s if ramp_s is None else ramp_s
        sway = RampedSway(self.sway, t0, ramp) if ramp > 0 else self.sway
        p = self.p
        self.core = TwinCore(self.case, sway, self.profile, t0, float(p["dt_s"]), int(p["n_points"]),
                             moving=bool(p["moving_model"]), method=str(p["method"]), q0=q0, v0=v0,
                             vibration_rate_hz=float(p["vibration_rate_hz"]),
                             energy_check=str(p["energy_check"]))  # fmt: skip
        self._core_t0_s = t0
        self.output_health.restart(t_ns)
        return True

    def _publish_forecast(self, t_ns: int) -> None:
        out, self._forecast_out = self._forecast_out, None
        if out is not None:
            self.out.send([self.outputs.forecast(t_ns, *out)])

    def _account(self, t_ns: int, compute_s: float) -> None:
        # lag: how far the core is behind what its inputs allow (the clock − delay_s, or the
        # newest sway sample while one is due); waiting for a late sample is input age, not lag
        lag = self._target_s(t_ns) - self.core.t_s if self.core is not None else None
        if self._forecast_busy:  # the tick's cost while the forecast worker computes (the realtime bench's split)
            self.health.sample("compute_during_forecast", compute_s)
        self.health.account(t_ns, lag, compute_s, self.period_ns, wall_clock=not self.sim_time)

    def ready_for(self, t_ns: int) -> bool:
        """Lock-step: the tick for t_ns ran, the core reached t_ns − delay_s, no forecast pending."""
        if not self.ticker.caught_up(t_ns):
            return False
        if self.error or self.core is None:  # failed, or waiting for its first sway input
            return True
        if self._forecast_busy or (
            self._unforecast is not None and bool(self.p["forecast"]) and not self._waiting_for_estimate()
        ):
            return False
        return self.core.t_s >= self._target_s(t_ns) - 1e-9

    # -- status -------------------------------------------------------------------
    def _health_checks(self) -> list[tuple[int, str]]:
        """The live rules on top of :class:`TwinHealth`'s: recovery after a restart, output rate and lag."""
        out: list[tuple[int, str]] = []
        t_ns = now_ns(self)
        if self.recovery.recovering(self.core_s(t_ns)):
            out.append((WARN, f"recovering: re-initialised from {self.recovery.restarted_from} "
                              f"after {self.recovery.last_error}"))  # fmt: skip
        if self.core_s(t_ns) - self._resync_at_s < 5.0:
            lim = float(self.p["resync_after_s"])
            out.append((WARN, f"overloaded: the core fell over {lim:g} s behind and was restarted at the clock "
                              f"({self.resyncs} times, {self.skipped_backlog_s:.1f} s skipped)"))  # fmt: skip
        level, why, _ = self.output_health.grade(t_ns, self.health.lag_s)
        out.append((level, why))
        return out

    def _health_values(self) -> dict[str, object]:
        values: dict[str, object] = {f"dropped_{k}": n for k, n in sorted(self.dropped.items())}
        values.update(self.recovery.values())
        values.update({"resyncs": self.resyncs, "skipped_backlog_s": round(self.skipped_backlog_s, 3)})
        values.update(self.output_health.grade(now_ns(self), self.health.lag_s)[2])
        return values

    def report(self) -> tuple[int, str, dict[str, object]]:
        level, message, values = self.health.status(self.core, self.core_s(now_ns(self)) - self.sway.newest_s,
                                                    self.delay_s)  # fmt: skip
        if self.error and bool(self.p["restart"]):
            message += " (re-initialising when the sway input is fresh)"
        return level, message, values


def make_node(**kwargs: object) -> TwinNode:
    return TwinNode(**kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(TwinNode, args, "twin")


if __name__ == "__main__":
    main()
